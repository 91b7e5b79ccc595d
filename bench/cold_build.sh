#!/usr/bin/env bash
# The first build on a new machine (issue 23): a fresh clone at REV with an empty ccache, timed
# through `scripts/build.sh release [TARGET...]` (packages already installed), then a warm rebuild
# after a one-line code change to one library source (ccache filled by the cold build). The change
# is code, not a comment: ccache hashes the preprocessed source, so a comment-only change would be
# a cache hit. Appends one markdown row to OUT (default results/cold_build.md, written with its
# header when missing).
#
#   bench/cold_build.sh REV [TARGET...]         # e.g. bench/cold_build.sh HEAD ais
#
# Run it on a quiet machine: both cores build, and the load is recorded beside the times.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
rev="${1:?usage: bench/cold_build.sh REV [TARGET...]}"
shift
out="${OUT:-$here/results/cold_build.md}"
work="$(mktemp -d /tmp/aislib_cold_build.XXXXXX)"
trap 'rm -rf "$work"' EXIT
sha="$(git -C "$here" rev-parse "$rev")"
git clone -q --no-local "$here" "$work/aislib"
git -C "$work/aislib" checkout -q "$sha"
export CCACHE_DIR="$work/ccache"
load_start="$(cut -d' ' -f1 /proc/loadavg)"
t0=$(date +%s.%N)
"$work/aislib/scripts/build.sh" release "$@" > "$work/cold.log" 2>&1
t1=$(date +%s.%N)
objects=$(grep -c "Building CXX object" "$work/cold.log" || true)
# One library source changed by a line of code: what a developer's edit-build loop waits for.
echo "[[maybe_unused]] static const int aislib_cold_build_change = 1;" >> "$work/aislib/aislib/src/eval/metrics.cpp"
t2=$(date +%s.%N)
"$work/aislib/scripts/build.sh" release "$@" > "$work/warm.log" 2>&1
t3=$(date +%s.%N)
warm_objects=$(grep -c "Building CXX object" "$work/warm.log" || true)
load_end="$(cut -d' ' -f1 /proc/loadavg)"
unity="$(grep -sE '^CMAKE_UNITY_BUILD:[A-Z]+=ON' "$work/aislib/build/CMakeCache.txt" || true)"
targets="${*:-every target}"
if [ ! -f "$out" ]; then
  {
    echo "### The first build on a new machine"
    echo
    echo "<!-- written by bench/cold_build.sh: do not edit by hand -->"
    echo "- written by: \`bench/cold_build.sh REV [TARGET...]\`, one row per call"
    echo "- revision: $(git -C "$here" rev-parse HEAD)$( [ -n "$(git -C "$here" status --porcelain -uno)" ] && echo -dirty)"
    echo "- machine: $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), host $(hostname)"
    echo
    echo "Each row: \`bench/cold_build.sh REV [TARGET...]\` on $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), host $(hostname):"
    echo "a fresh clone, an empty ccache, \`scripts/build.sh release [TARGET...]\` with the packages installed;"
    echo "then the same command after a one-line code change to aislib/src/eval/metrics.cpp (ccache warm)."
    echo
    echo "| revision | targets | unity build | cold | objects | warm, one file changed | objects | load (start, end) | date |"
    echo "|---|---|---|---|---|---|---|---|---|"
  } > "$out"
fi
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { print b - a }'; }
printf '| %s | %s | %s | %.0f s | %s | %.1f s | %s | %s, %s | %s |\n' "${sha:0:7}" "$targets" \
  "$([ -n "$unity" ] && echo yes || echo no)" "$(elapsed "$t0" "$t1")" "$objects" "$(elapsed "$t2" "$t3")" \
  "$warm_objects" "$load_start" "$load_end" "$(date -u +%FT%TZ)" >> "$out"
tail -1 "$out"
