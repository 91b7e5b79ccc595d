#!/usr/bin/env bash
# A whole sweep in fp32 against the same sweep in bf16 (issue 23), alternating in one run on this
# machine: PAIRS pairs of `ais run EXPERIMENT scale=quick 'experiment.seeds=[0,1,2]' --jobs 2`,
# A B A B ..., each from empty run directories (nothing reused), then the median ratio of the
# wall times. The sweep includes everything a user waits for: data, training, validation, the
# evaluation of every run and the table.
#
#   bench/sweep_ab.sh [BUILD_DIR=build] [PAIRS=2] [EXPERIMENT=experiments/table_a_heads.yaml]
#                     [OUT=results/sweep_ab.md]
#
# Run directories go under $SWEEP_DIR (default runs/sweep_ab) and are deleted before each sweep.
# The machine is shared: each row carries the load; read the ratios, which alternate.
set -euo pipefail
BUILD=${1:-build}
PAIRS=${2:-2}
EXPERIMENT=${3:-experiments/table_a_heads.yaml}
OUT=${4:-results/sweep_ab.md}
SWEEP_DIR=${SWEEP_DIR:-runs/sweep_ab}
export OPENBLAS_NUM_THREADS=1
here=$(cd "$(dirname "$0")/.." && pwd)
revision="$(git -C "$here" rev-parse HEAD)$([ -n "$(git -C "$here" status --porcelain -uno)" ] && echo -dirty || true)"

median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
load() { cut -d' ' -f1 /proc/loadavg; }
mmss() { awk -v s="$1" 'BEGIN { printf "%d min %02d s", s / 60, s % 60 }'; }

rows=()
ratios=()
for ((i = 1; i <= PAIRS; i++)); do
  declare -A wall
  for p in fp32 bf16; do
    dir="$SWEEP_DIR/$p"
    rm -rf "$dir"
    start_load=$(load)
    t0=$(date +%s.%N)
    "$BUILD/apps/ais" run "$EXPERIMENT" scale=quick 'experiment.seeds=[0,1,2]' "train.precision=$p" \
      --jobs 2 -q --runs-dir "$dir/runs" --results-dir "$dir/results" >/dev/null
    wall[$p]=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
    recorded=$(grep -ho '"precision": *"[a-z0-9]*"' "$dir"/runs/*/quick/*/seed*/meta.json | sort | uniq -c | awk '{ printf "%s%s x %s", (NR > 1 ? ", " : ""), $1, $3 }' | tr -d '"')
    rows+=("| $i | $p | ${wall[$p]} | $(mmss "${wall[$p]}") | $recorded | $start_load | $(load) |")
    echo "pair $i: $p ${wall[$p]} s (load $(load))" >&2
  done
  ratios+=("$(awk -v a="${wall[fp32]}" -v b="${wall[bf16]}" 'BEGIN { printf "%.3f", a / b }')")
  unset wall
done
{
  echo "### A whole quick sweep, fp32 against bf16, alternating"
  echo
  echo "<!-- written by bench/sweep_ab.sh: do not edit by hand -->"
  echo "- written by: \`bench/sweep_ab.sh $*\`"
  echo "- revision: $revision"
  echo "- machine: $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); avx512_bf16: $(grep -qm1 avx512_bf16 /proc/cpuinfo && echo yes || echo no)), host $(hostname)"
  echo "- date: $(date -u +%FT%TZ)"
  echo
  echo "Each sweep: \`ais run $EXPERIMENT scale=quick 'experiment.seeds=[0,1,2]' train.precision=P --jobs 2 -q\` from empty run directories; wall time from start to the written table."
  echo
  echo "| pair | precision | wall (s) | wall | precision recorded (meta.json) | load at start | load at end |"
  echo "|---|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
  echo
  echo "- **sweep wall time, fp32 / bf16:** median $(median "${ratios[@]}")x (pairs: ${ratios[*]})"
} >"$OUT"
cat "$OUT"
