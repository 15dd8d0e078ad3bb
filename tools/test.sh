#!/usr/bin/env bash
# Run the whole test suite on every supported Blender: bpy 5.3 (newest, Python
# 3.13) and bpy 4.2 LTS (oldest, Python 3.11), each in its own virtual
# environment (made on demand by tools/setup_env.sh).
#
#   bash tools/test.sh [pytest args]            both versions
#   BLENDER=5.3 bash tools/test.sh -k butterfly  one version
#   bash tools/test.sh tests/test_cli.py -q      some test files only
#
# Extra arguments go to pytest (the folder tests/ unless a path under it is given).  The exit code is non-zero if any version fails.
set -uo pipefail
cd "$(dirname "$0")/.."
targets=(tests)
for arg in "$@"; do
    case "$arg" in tests/*) targets=() ;; esac
done
status=0
for version in ${BLENDER:-5.3 4.2}; do
    echo "=== tests on bpy $version ===" >&2
    if ! PY=$(bash tools/setup_env.sh "$version"); then
        echo "=== bpy $version: environment set-up failed ===" >&2
        status=1
        continue
    fi
    "$PY" -m pytest "${targets[@]}" "$@" || status=1
done
exit $status
