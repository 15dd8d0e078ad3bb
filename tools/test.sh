#!/usr/bin/env bash
# Run the whole test suite: the engine tier (tests/engine) without Blender, then
# both tiers on every supported Blender, bpy 5.3 (newest, Python 3.13) and bpy
# 4.2 LTS (oldest, Python 3.11), each in its own virtual environment (made on
# demand by tools/setup_env.sh).
#
#   bash tools/test.sh [pytest args]             everything
#   BLENDER=5.3 bash tools/test.sh -k butterfly   one Blender version (both tiers)
#   BLENDER=engine bash tools/test.sh             only tests/engine, with numpy alone
#   bash tools/test.sh tests/blender/test_cli.py  some test files only
#
# Some tests compare with OpenSubdiv through a small C++ oracle (tests/oracle), whose
# compiler and library tools/setup_oracle.sh installs first (apt, as root).
# tests/engine needs numpy, pytest and hypothesis only: .venv-engine has no bpy
# installed, so an import of bpy on that path fails the run.  tests/blender runs
# through the bpy module.  Each tier runs in its own pytest process.  Extra
# arguments go to pytest; paths under tests/ pick the files (each tier runs the
# paths under its folder).  The exit code is non-zero if any run fails.
set -uo pipefail
cd "$(dirname "$0")/.."
engine_paths=() blender_paths=() args=()
for arg in "$@"; do
    case "$arg" in
        tests/engine*) engine_paths+=("$arg") ;;
        tests/blender*) blender_paths+=("$arg") ;;
        tests|tests/) engine_paths+=(tests/engine) blender_paths+=(tests/blender) ;;
        *) args+=("$arg") ;;
    esac
done
if [ "${#engine_paths[@]}" -eq 0 ] && [ "${#blender_paths[@]}" -eq 0 ]; then
    engine_paths=(tests/engine) blender_paths=(tests/blender)
fi
status=0
# the OpenSubdiv oracle of some tests (tests/oracle: Debian's libosd-dev and g++; never the
# product): installed once, like the virtual environments
if ! bash tools/setup_oracle.sh >&2; then
    echo "=== tools/setup_oracle.sh failed: the oracle tests will fail ===" >&2
    status=1
fi
run_tier() {  # run_tier VERSION TITLE PYTEST-ARGS...
    local version=$1 title=$2; shift 2
    local py
    echo "=== $title ===" >&2
    if ! py=$(bash tools/setup_env.sh "$version"); then
        echo "=== $version: environment set-up failed ===" >&2
        status=1
        return
    fi
    "$py" -m pytest "$@" || status=1
}
for version in ${BLENDER:-engine 5.3 4.2}; do
    if [ "${#engine_paths[@]}" -gt 0 ]; then
        if [ "$version" = engine ]; then
            run_tier engine "tests/engine without Blender (numpy, pytest, hypothesis)" \
                "${engine_paths[@]}" "${args[@]}"
        else
            run_tier "$version" "tests/engine with bpy $version's numpy" \
                "${engine_paths[@]}" "${args[@]}"
        fi
    fi
    if [ "$version" != engine ] && [ "${#blender_paths[@]}" -gt 0 ]; then
        run_tier "$version" "tests/blender on bpy $version" "${blender_paths[@]}" "${args[@]}"
    fi
done
exit $status
