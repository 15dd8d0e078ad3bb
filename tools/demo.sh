#!/usr/bin/env bash
# The main job, headless: Suzanne with subdivision shading -> out/suzanne_subdivision_shading.blend
# Options go to tools/demo.py, e.g. bash tools/demo.sh --scheme LOOP --render out/suzanne.png
set -euo pipefail
cd "$(dirname "$0")/.."
PY=$(bash tools/setup_env.sh)
exec "$PY" tools/demo.py "$@"
