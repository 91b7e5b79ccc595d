#!/usr/bin/env bash
# Runs the C++ tests of the Debug ASan+UBSan build (build-asan/, from `scripts/build.sh asan`).
# Every test runs except the slow ones below, which repeat code paths other tests cover and would
# take much of CI's time limit under ASan (docs/security.md). Extra arguments go to
# Catch2 (e.g. "[bvh]").
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$here/build-asan/tests/aislib_tests"
[ -x "$bin" ] || { echo "error: $bin is missing; run scripts/build.sh asan first" >&2; exit 1; }
export OPENBLAS_NUM_THREADS=1 AISLIB_LOG="${AISLIB_LOG:-warn}"
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1}"
export LSAN_OPTIONS="suppressions=$here/tests/sanitizers/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
slow=(
  "SIGKILL mid-run then --resume gives the weights of an uninterrupted run"
  "BVH read -> write -> read round trip for every .bvh under the data folder"
  # Long runs of code that the first steps already exercise (12-28 s each under ASan):
  "SLERP beats Zero-V at every gap on the subject-5 windows as in the official figures"
  "ais run with --list then --task then --collect then --jobs gives one table"
  "CondMDI learns x0 and its samplers reproduce the conditioning keyposes"
  "Δ-Interpolator and CITL learn: in-between L1 falls well below its start"
)
if [ "$#" -gt 0 ]; then
  exec "$bin" "$@"
fi
# Catch2 v2 ORs separate exclusions, so the tests to run go through a file of names instead
# (with , [ ] * ~ " and \ escaped: unescaped, a comma splits a name even in -f files).
list="$here/build-asan/asan_tests.txt"
{ "$bin" --list-test-names-only || true; } | sed '/^$/d' | grep -vxF -f <(printf '%s\n' "${slow[@]}") |
  sed 's/[],[\\*~"]/\\&/g' >"$list"
start=$(date +%s)
"$bin" -f "$list"
echo "ASan+UBSan tests: $(wc -l <"$list") test cases in $(( $(date +%s) - start )) s"
