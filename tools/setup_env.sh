#!/usr/bin/env bash
# Make (or reuse) the project's virtual environment .venv with a Python that
# bpy 5.3 supports (3.13) and the pinned packages of requirements-test.txt.
# Usage: bash tools/setup_env.sh        (prints the venv's python path last)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
REQ=requirements-test.txt

find_python() {
    if [ -n "${PYTHON:-}" ]; then echo "$PYTHON"; return; fi
    if command -v pyenv >/dev/null 2>&1; then
        local v
        v=$(pyenv versions --bare 2>/dev/null | grep -E '^3\.13(\.[0-9]+)?$' | sort -V | tail -n 1 || true)
        if [ -n "$v" ]; then echo "$(pyenv root)/versions/$v/bin/python"; return; fi
    fi
    for c in python3.13; do
        if command -v "$c" >/dev/null 2>&1; then command -v "$c"; return; fi
    done
    echo "setup_env: no Python 3.13 found (install it with pyenv, or set PYTHON=/path/to/python3.13)" >&2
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
