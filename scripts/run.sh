#!/usr/bin/env bash
# The main job on the bundled data: sets up, builds, then inspects every dataset in ../shared/data.
# Extra arguments are passed to `ais` instead (e.g. scripts/run.sh inspect ../shared/data/lafan1).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/build.sh" release >/dev/null
export OPENBLAS_NUM_THREADS=1
data="$here/../shared/data"
if [ $# -gt 0 ]; then
  exec "$here/build/apps/ais" "$@"
fi
if [ ! -d "$data" ]; then
  echo "error: the bundled data is missing: expected $data" >&2
  exit 1
fi
exec "$here/build/apps/ais" inspect "$data/lafan1" "$data/quaternius" "$data/bandai_namco" "$data/cmu_assimp"
