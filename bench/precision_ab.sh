#!/usr/bin/env bash
# fp32 against bf16 GEMMs (issue 23), alternating in one run on this machine: PAIRS pairs of
# `bench_train` (the paper's shapes, training step) and `bench_infer` (batch-1 latency, 224
# frames) in each precision, A B A B ..., then the median ratios and each precision's fraction of
# its own GEMM peak (bf16's: oneDNN's bf16 GEMM at 2048^3, as fp32's is BLAS at 2048^3).
#
#   bench/precision_ab.sh [BUILD_DIR=build] [PAIRS=3] [STEPS=6] [OUT=results/precision_ab.md]
#
# Environment: THREADS (default 2), WARMUP (default 2); AISLIB_BF16_PANELS=0 sends the bf16
# recurrent products to oneDNN instead of aislib's panel kernels (an A/B of the two). Needs
# -DAISLIB_BUILD_BENCH=ON. The machine is shared: each row carries the load; read the ratios,
# which alternate, not the times.
set -euo pipefail
BUILD=${1:-build}
PAIRS=${2:-3}
STEPS=${3:-6}
OUT=${4:-results/precision_ab.md}
WARMUP=${WARMUP:-2}
THREADS=${THREADS:-2}
export OPENBLAS_NUM_THREADS=1
here=$(cd "$(dirname "$0")/.." && pwd)
revision="$(git -C "$here" rev-parse HEAD)$([ -n "$(git -C "$here" status --porcelain -uno)" ] && echo -dirty || true)"

value() {  # value NAME < lines: the value= of the BENCH line NAME
  awk -v n="$1" '$1 == "BENCH" && $2 == n { sub("value=", "", $3); print $3 }'
}
median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
load() { cut -d' ' -f1 /proc/loadavg; }

rows=()
train_ratios=()
infer_ratios=()
declare -A fraction
for ((i = 1; i <= PAIRS; i++)); do
  declare -A step lat frac
  for p in fp32 bf16; do
    t=$("$BUILD/bench/bench_train" --steps "$STEPS" --warmup "$WARMUP" --threads "$THREADS" \
          --precision "$p" 2>/dev/null)
    step[$p]=$(value train_step_median_ms <<<"$t")
    frac[$p]=$(value train_step_fraction_of_peak <<<"$t")
    peak=$(value gemm_peak_gflops <<<"$t")
    l=$("$BUILD/bench/bench_infer" --iters 30 --threads "$THREADS" --shot-minutes 1 \
          --precision "$p" 2>/dev/null)
    lat[$p]=$(value infer_latency_b1_ms <<<"$l")
    rows+=("| $i | $p | ${step[$p]} | $peak | ${frac[$p]} | ${lat[$p]} | $(load) |")
    fraction[$p]="${fraction[$p]:-} ${frac[$p]}"
  done
  train_ratios+=("$(awk -v a="${step[fp32]}" -v b="${step[bf16]}" 'BEGIN { print a / b }')")
  infer_ratios+=("$(awk -v a="${lat[fp32]}" -v b="${lat[bf16]}" 'BEGIN { print a / b }')")
  echo "pair $i: step fp32 ${step[fp32]} ms, bf16 ${step[bf16]} ms; b1 fp32 ${lat[fp32]} ms, bf16 ${lat[bf16]} ms; load $(load)" >&2
  unset step lat frac
done
# shellcheck disable=SC2086
{
  echo "### fp32 against bf16 GEMMs, alternating"
  echo
  echo "<!-- written by bench/precision_ab.sh: do not edit by hand -->"
  echo "- written by: \`bench/precision_ab.sh $*\` (THREADS=$THREADS WARMUP=$WARMUP$([ -n "${AISLIB_BF16_PANELS:-}" ] && echo " AISLIB_BF16_PANELS=$AISLIB_BF16_PANELS"))"
  echo "- revision: $revision"
  echo "- machine: $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); avx512_bf16: $(grep -qm1 avx512_bf16 /proc/cpuinfo && echo yes || echo no)), host $(hostname)"
  echo "- date: $(date -u +%FT%TZ)"
  echo
  echo "Training step at the paper's shapes (batch 16, 224 frames, D = 596, Bi-LSTM 2 x (256 + 256), AIS head of width 256), median of $STEPS steps after $WARMUP warm-up; batch-1 latency of one 224-frame window, median of 30."
  echo
  echo "| pair | precision | training step (ms) | GEMM peak, same precision (GFLOP/s) | fraction of that peak | batch-1 latency (ms) | load |"
  echo "|---|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
  echo
  echo "- **training step, fp32 / bf16:** median $(median "${train_ratios[@]}")x (pairs: ${train_ratios[*]})"
  echo "- **batch-1 latency, fp32 / bf16:** median $(median "${infer_ratios[@]}")x (pairs: ${infer_ratios[*]})"
  echo "- **fraction of its own GEMM peak:** fp32 median $(median ${fraction[fp32]}), bf16 median $(median ${fraction[bf16]})"
} >"$OUT"
cat "$OUT"
