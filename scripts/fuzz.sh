#!/usr/bin/env bash
# Fuzzes one reader with libFuzzer: scripts/fuzz.sh TARGET SECONDS [extra libFuzzer flags]
#   TARGET: bvh | curves | config | checkpoint
# Builds the release library (build/, for the uninstrumented rest of aislib) and the fuzz target
# (build-fuzz/, clang, -fsanitize=fuzzer,address,undefined), seeds a corpus from ../shared/data
# and experiments/ (trimmed copies under build-fuzz/, never committed), then fuzzes for SECONDS.
# The working corpus persists in build-fuzz/corpus/TARGET; findings land in
# build-fuzz/artifacts/TARGET/ and make the script fail. A minimised finding belongs in
# tests/fuzz_regressions/TARGET/ (the Catch2 test [reliability] replays every file there).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target="${1:?usage: scripts/fuzz.sh bvh|curves|config|checkpoint SECONDS [libFuzzer flags]}"
seconds="${2:?usage: scripts/fuzz.sh TARGET SECONDS}"
shift 2
case "$target" in
  bvh | curves | config | checkpoint) ;;
  *) echo "unknown fuzz target '$target' (known: bvh, curves, config, checkpoint)" >&2; exit 2 ;;
esac
data="$here/../shared/data"
[ -d "$data" ] || { echo "error: $data is missing (the seed corpora come from it)" >&2; exit 1; }
export CCACHE_BASEDIR="$here" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
jobs="${AISLIB_BUILD_JOBS:-2}"

# 1. The release library (uninstrumented rest of aislib) and the instrumented fuzz target.
#    AISLIB_FUZZ_NO_BUILD=1 skips this (to run several targets at once from one build).
fuzz="$here/build-fuzz"
if [ -z "${AISLIB_FUZZ_NO_BUILD:-}" ]; then
if [ ! -f "$here/build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$here/build" -DPython_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$here/build" -j "$jobs" --target aislib >/dev/null
if [ ! -f "$fuzz/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$fuzz" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=Debug \
    -DAISLIB_BUILD_FUZZ=ON -DPython_EXECUTABLE=/usr/bin/python3 \
    -DAISLIB_FUZZ_BASE_LIB="$here/build/aislib/libaislib.a" >/dev/null
fi
cmake --build "$fuzz" -j "$jobs" --target "fuzz_$target" >/dev/null
fi
bin="$fuzz/tests/fuzz/fuzz_$target"

# 2. Seeds: small, valid files of every flavour the shared data holds.
seeds="$fuzz/seeds/$target"
rm -rf "$seeds" && mkdir -p "$seeds"
case "$target" in
  bvh | curves)
    /usr/bin/python3 "$here/tests/fuzz/make_seeds.py" "$target" "$data" "$seeds" ;;
  config)
    cp "$here"/experiments/*.yaml "$seeds/" ;;
  checkpoint)
    AISLIB_FUZZ_WRITE_SEEDS="$seeds" "$bin" >/dev/null 2>&1 ;;
esac
# Earlier findings are seeds too: each must keep failing cleanly.
if compgen -G "$here/tests/fuzz_regressions/$target/*" >/dev/null; then
  cp "$here/tests/fuzz_regressions/$target/"* "$seeds/"
fi

# 3. Fuzz. Bounded per input: 10 s, 2 GiB RSS, 1 GiB per allocation.
corpus="$fuzz/corpus/$target"
artifacts="$fuzz/artifacts/$target"
mkdir -p "$corpus" "$artifacts"
case "$target" in
  config) max_len=4096 ;;
  checkpoint) max_len=65536 ;;
  *) max_len=16384 ;;
esac
dict=()
[ -f "$here/tests/fuzz/$target.dict" ] && dict=(-dict="$here/tests/fuzz/$target.dict")
log="$fuzz/fuzz_$target.log"
set +e
ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=0:abort_on_error=1" \
UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
  "$bin" "$corpus" "$seeds" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
  -malloc_limit_mb=1024 -max_len="$max_len" -artifact_prefix="$artifacts/" -print_final_stats=1 \
  "${dict[@]}" "$@" 2>&1 | tee "$log" | grep -E "^#[0-9]+ +(INITED|DONE)|ERROR|SUMMARY|Test unit|stat::" || true
rc=${PIPESTATUS[0]}
set -e
files=$(find "$corpus" -type f | wc -l)
bytes=$(du -sb "$corpus" | cut -f1)
echo "fuzz_$target: exit $rc after ${seconds}s; corpus $files files, $bytes bytes; log $log"
exit "$rc"
