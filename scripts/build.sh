#!/usr/bin/env bash
# Configures and builds aislib. Usage: scripts/build.sh [release|asan] (default release).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
preset="${1:-release}"
"$here/scripts/setup.sh"
export CCACHE_BASEDIR="$here"
jobs="${AISLIB_BUILD_JOBS:-$(nproc)}"
case "$preset" in
  release) dir="$here/build"; flags=(-DCMAKE_BUILD_TYPE=Release -DAISLIB_BUILD_PYTHON=ON) ;;
  # No precompiled header: a .gch is rebuilt in every checkout, so with one ccache misses on every
  # file of a fresh clone (CI); without, a warm cache serves them all.
  asan) dir="$here/build-asan"; flags=(-DCMAKE_BUILD_TYPE=Debug -DAISLIB_SANITIZE=ON -DAISLIB_BUILD_PYTHON=OFF -DAISLIB_PCH=OFF) ;;
  *) echo "unknown preset '$preset' (known: release, asan)" >&2; exit 2 ;;
esac
cmake -S "$here" -B "$dir" -DPython_EXECUTABLE=/usr/bin/python3 "${flags[@]}" >/dev/null
cmake --build "$dir" -j "$jobs"
