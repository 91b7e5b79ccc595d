#!/usr/bin/env bash
# Runs aislib's benchmarks and the PyTorch reference alternately (A B A B ..., PAIRS pairs) and
# prints the median ratio aislib / reference for training throughput and batch-1 latency, then
# the figures that have no reference (GEMM peak, GFLOP/s, DBA, STL1 + NPSS, peak RSS).
#
#   bench/run.sh [BUILD_DIR=build] [PAIRS=5] [STEPS=6]
#
# Environment: THREADS (0 = all cores), WARMUP, PRECISION (fp32 | bf16: aislib's GEMM precision;
# the reference stays fp32; bench/precision_ab.sh compares aislib's two precisions).
#
# Needs a build with -DAISLIB_BUILD_BENCH=ON (targets bench_train bench_infer bench_eval).
# The machine is shared: the load average is printed with every figure; compare ratios, not times.
set -euo pipefail
BUILD=${1:-build}
PAIRS=${2:-5}
STEPS=${3:-6}
WARMUP=${WARMUP:-2}
THREADS=${THREADS:-0}
PRECISION=${PRECISION:-fp32}
PY=${PY:-/usr/bin/python3}
HERE=$(cd "$(dirname "$0")" && pwd)
export OPENBLAS_NUM_THREADS=1
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

value() {  # value NAME < lines: the value= of the BENCH line NAME
  awk -v n="$1" '$1 == "BENCH" && $2 == n { sub("value=", "", $3); print $3 }'
}

echo "# $(date -u +%FT%TZ) $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), threads=${THREADS}, precision=${PRECISION}"
"$BUILD/bench/bench_train" --export "$WORK/data" --hours 0.1 2>/dev/null

train_ratios=()
train_cpu_ratios=()
infer_ratios=()
for ((i = 1; i <= PAIRS; i++)); do
  a=$("$BUILD/bench/bench_train" --steps "$STEPS" --warmup "$WARMUP" --no-peak --threads "$THREADS" \
        --precision "$PRECISION" 2>/dev/null)
  b=$("$PY" "$HERE/reference/ais_bilstm.py" train --data "$WORK/data" --steps "$STEPS" --warmup "$WARMUP" \
        --threads "$THREADS")
  wa=$(value train_windows_per_s <<<"$a")
  wb=$(value train_windows_per_s <<<"$b")
  ca=$(value train_step_cpu_ms <<<"$a")
  cb=$(value train_step_cpu_ms <<<"$b")
  ia=$("$BUILD/bench/bench_infer" --iters 20 --threads "$THREADS" --shot-minutes 1 \
         --precision "$PRECISION" 2>/dev/null)
  ib=$("$PY" "$HERE/reference/ais_bilstm.py" infer --iters 20 --threads "$THREADS")
  la=$(value infer_latency_b1_ms <<<"$ia")
  lb=$(value infer_latency_b1_ms <<<"$ib")
  train_ratios+=("$(awk -v a="$wa" -v b="$wb" 'BEGIN { print a / b }')")
  train_cpu_ratios+=("$(awk -v a="$ca" -v b="$cb" 'BEGIN { print b / a }')")
  infer_ratios+=("$(awk -v a="$la" -v b="$lb" 'BEGIN { print b / a }')")
  echo "pair $i: train aislib $wa vs reference $wb windows/s (CPU ms/step $ca vs $cb);" \
       "b1 latency aislib $la vs reference $lb ms;" \
       "load $(cut -d' ' -f1 /proc/loadavg)"
done

median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
echo "BENCH train_speedup_vs_reference value=$(median "${train_ratios[@]}") unit=ratio pairs=$PAIRS"
echo "BENCH train_cpu_time_speedup_vs_reference value=$(median "${train_cpu_ratios[@]}") unit=ratio pairs=$PAIRS"
echo "BENCH infer_speedup_vs_reference value=$(median "${infer_ratios[@]}") unit=ratio pairs=$PAIRS"

# Figures without a reference (one run each).
"$BUILD/bench/bench_train" --steps "$STEPS" --warmup "$WARMUP" --threads "$THREADS" \
  --precision "$PRECISION" 2>/dev/null | grep '^BENCH'
"$BUILD/bench/bench_infer" --threads "$THREADS" --precision "$PRECISION" 2>/dev/null | grep '^BENCH'
"$BUILD/bench/bench_eval" --threads "$THREADS" 2>/dev/null | grep '^BENCH'
