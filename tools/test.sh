#!/usr/bin/env bash
# Run the whole test suite in the project's virtual environment (made on demand).
# Extra arguments go to pytest, e.g. bash tools/test.sh -k butterfly
set -euo pipefail
cd "$(dirname "$0")/.."
PY=$(bash tools/setup_env.sh)
exec "$PY" -m pytest tests "$@"
