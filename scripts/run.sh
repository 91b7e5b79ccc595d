#!/usr/bin/env bash
# The main job: sets up, builds, then runs the default experiment end to end on generated
# production-style data (train AIS-BiLSTM and a direct-synthesis Bi-LSTM briefly, evaluate them
# and the SLERP and spline baselines on the Algo, Rand and Prod sets, print the table).
# Extra arguments are passed to `ais` instead (e.g. scripts/run.sh inspect ../shared/data/lafan1).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Only the `ais` tool: the tests, the benchmarks and the Python module are the test command's.
"$here/scripts/build.sh" release ais >/dev/null
export OPENBLAS_NUM_THREADS=1
if [ $# -gt 0 ]; then
  exec "$here/build/apps/ais" "$@"
fi
cd "$here"
exec "$here/build/apps/ais" run experiments/default.yaml --runs-dir runs --results-dir results
