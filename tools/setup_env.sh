#!/usr/bin/env bash
# Make (or reuse) a virtual environment for one Blender version, with the
# Python that its bpy module needs and the pinned packages of its requirements.
#
#   bash tools/setup_env.sh [5.3|4.2|engine]   (default 5.3; prints the venv's python last)
#
#   5.3     .venv         Python 3.13  requirements-test.txt      (newest supported)
#   4.2     .venv-42      Python 3.11  requirements-test-4.2.txt  (oldest supported, LTS)
#   engine  .venv-engine  Python 3.13  requirements-engine.txt    (no bpy: tests/engine)
#
# PYTHON=/path/to/python overrides the interpreter used to create the venv.
set -euo pipefail
cd "$(dirname "$0")/.."
BLENDER=${1:-5.3}
case "$BLENDER" in
    5.3) VENV=${VENV:-.venv}; REQ=requirements-test.txt; PYVER=3.13 ;;
    4.2) VENV=${VENV:-.venv-42}; REQ=requirements-test-4.2.txt; PYVER=3.11 ;;
    engine) VENV=${VENV:-.venv-engine}; REQ=requirements-engine.txt; PYVER=3.13 ;;
    *) echo "setup_env: unknown Blender version '$BLENDER' (use 5.3, 4.2 or engine)" >&2; exit 2 ;;
esac

find_python() {
    if [ -n "${PYTHON:-}" ]; then echo "$PYTHON"; return; fi
    if command -v pyenv >/dev/null 2>&1; then
        local v
        v=$(pyenv versions --bare 2>/dev/null | grep -E "^${PYVER//./\\.}(\.[0-9]+)?\$" | sort -V | tail -n 1 || true)
        if [ -n "$v" ]; then echo "$(pyenv root)/versions/$v/bin/python"; return; fi
    fi
    if command -v "python$PYVER" >/dev/null 2>&1; then command -v "python$PYVER"; return; fi
    echo "setup_env: no Python $PYVER found for bpy $BLENDER (install it with pyenv, or set PYTHON=/path/to/python$PYVER)" >&2
    exit 1
}

if [ ! -x "$VENV/bin/python" ]; then
    PY=$(find_python)
    echo "setup_env: creating $VENV with $PY" >&2
    "$PY" -m venv "$VENV"
fi
stamp="$VENV/.requirements.sha"
want=$(sha256sum "$REQ" | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ" >&2
    echo "$want" > "$stamp"
fi
echo "$VENV/bin/python"
