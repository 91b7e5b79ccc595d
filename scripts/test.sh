#!/usr/bin/env bash
# Runs every test: sets up, builds, then the C++ tests (ctest), the Python tests (pytest) and the
# C++ tests again under ASan+UBSan. Prints the time of each stage (CI has a 30-minute budget).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
stage() { echo "== test.sh: $1 done at ${SECONDS} s"; }
"$here/scripts/build.sh" release
stage "release build"
export OPENBLAS_NUM_THREADS=1 AISLIB_LOG="${AISLIB_LOG:-warn}"
if [ ! -d "$here/../shared/data" ]; then
  echo "error: ../shared/data is missing beside the checkout ($here/../shared/data); the data tests need it" >&2
  exit 1
fi
# ctest runs one test per core, so each test gets one torch thread ("0 = all cores" reads
# OMP_NUM_THREADS); the tests of the threaded paths set their own thread counts.
(cd "$here/build" && OMP_NUM_THREADS=1 ctest --output-on-failure -j "$(nproc)")
stage ctest
if compgen -G "$here/tests/python/test_*.py" >/dev/null; then
  PYTHONPATH="$here/build/python${PYTHONPATH:+:$PYTHONPATH}" /usr/bin/python3 -m pytest -q "$here/tests/python"
  stage pytest
fi
# Then the Debug ASan+UBSan configuration (build-asan/, a unity build) runs the C++ tests again:
# all but two slow end-to-end tests (scripts/test_asan.sh lists them; docs/security.md says why).
# AISLIB_ASAN=0 skips it for a quick local run.
if [ "${AISLIB_ASAN:-1}" != 0 ]; then
  "$here/scripts/build.sh" asan
  stage "ASan+UBSan build"
  "$here/scripts/test_asan.sh"
  stage "ASan+UBSan tests"
fi
