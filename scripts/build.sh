#!/usr/bin/env bash
# Configures and builds aislib. Usage: scripts/build.sh [release|asan] [TARGET...] (default
# release, every target; scripts/run.sh builds only `ais`, the main job's one).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
preset="${1:-release}"
shift $(( $# > 0 ? 1 : 0 ))
targets=()
for t in "$@"; do targets+=(--target "$t"); done
"$here/scripts/setup.sh"
export CCACHE_BASEDIR="$here"
jobs="${AISLIB_BUILD_JOBS:-$(nproc)}"
case "$preset" in
  # A unity build, as the asan preset: most of a Release object's cost is torch's headers, which a
  # unity file of 8 sources parses once (docs/performance.md, "The first build": cold and warm times).
  # AISLIB_UNITY=0 turns it off (one object per source; bench/cold_build.sh measures both).
  release) dir="$here/build"
           flags=(-DCMAKE_BUILD_TYPE=Release -DAISLIB_BUILD_PYTHON=ON
                  -DCMAKE_UNITY_BUILD="$([ "${AISLIB_UNITY:-1}" = 0 ] && echo OFF || echo ON)"
                  -DCMAKE_UNITY_BUILD_BATCH_SIZE=8) ;;
  # A unity build: the cost of a Debug ASan object is mostly torch's headers and the template
  # code they instantiate, which a unity file pays once for several sources (cold: 377 s on 2 cores,
  # docs/security.md). No precompiled header: its .gch differs per checkout, so ccache would miss.
  asan) dir="$here/build-asan"
        flags=(-DCMAKE_BUILD_TYPE=Debug -DAISLIB_SANITIZE=ON -DAISLIB_BUILD_PYTHON=OFF -DAISLIB_PCH=OFF
               -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=8)
        # With -g ccache also hashes the working directory; without that a clone at another path
        # reuses the objects of the sources built on their own (only the debug info's
        # compilation directory differs).
        export CCACHE_NOHASHDIR=1 ;;
  *) echo "unknown preset '$preset' (known: release, asan)" >&2; exit 2 ;;
esac
cmake -S "$here" -B "$dir" -DPython_EXECUTABLE=/usr/bin/python3 "${flags[@]}" >/dev/null
cmake --build "$dir" -j "$jobs" "${targets[@]}"
