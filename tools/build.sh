#!/usr/bin/env bash
# Build the extension zip dist/<id>-<version>.zip with Blender's own extension
# tool (blender_ext.py, shipped inside the bpy wheel of the project's venv).
#
#   bash tools/build.sh [5.3|4.2]     (venv of that bpy, default 5.3)
#   PYTHON_BIN=/path/to/python bash tools/build.sh   (any Python with bpy)
#
# Validates the manifest, builds, lists the zip's files (on stderr) and fails if
# a development file got in (tests/, benchmarks/, docs/, tools/, out/, dist/,
# .venv*, .git*, __pycache__, *.pyc, requirements files, *.blend1).  The zip's
# path is the last line on stdout.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ -n "${PYTHON_BIN:-}" ]; then
    PY=$PYTHON_BIN
else
    PY=$(bash tools/setup_env.sh "$@" | tail -n 1)
fi

# Find the bpy package without importing it (importing bpy starts Blender).
BPY_DIR=$("$PY" -c "import importlib.util, os; print(os.path.dirname(importlib.util.find_spec('bpy').origin))")
shopt -s nullglob
found=("$BPY_DIR"/*/scripts/addons_core/bl_pkg/cli/blender_ext.py)
shopt -u nullglob
if [ "${#found[@]}" -ne 1 ]; then
    echo "build: expected one blender_ext.py under $BPY_DIR/*/scripts/addons_core/bl_pkg/cli/, found ${#found[@]}" >&2
    exit 1
fi
EXT=${found[0]}
echo "build: $EXT" >&2

"$PY" "$EXT" validate . >&2

NAME=$("$PY" -c "import tomllib; m = tomllib.load(open('blender_manifest.toml', 'rb')); print(f\"{m['id']}-{m['version']}\")")
mkdir -p dist
ZIP=dist/$NAME.zip
rm -f "$ZIP"
"$PY" "$EXT" build --source-dir . --output-dir dist >&2
if [ ! -f "$ZIP" ]; then
    echo "build: $ZIP was not made" >&2
    exit 1
fi

"$PY" - "$ZIP" >&2 <<'EOF'
import fnmatch
import os
import sys
import zipfile

TOP_FOLDERS = ("tests", "benchmarks", "docs", "tools", "out", "dist")
ANY_PART = (".venv*", ".git*", "__pycache__")
FILE_NAMES = ("*.pyc", "requirements*.txt", "*.blend1")

zip_path = sys.argv[1]
with zipfile.ZipFile(zip_path) as archive:
    infos = archive.infolist()
bad = []
for info in infos:
    print(f"{info.file_size:10d}  {info.filename}")
    parts = info.filename.rstrip("/").split("/")
    if (parts[0] in TOP_FOLDERS
            or any(fnmatch.fnmatch(part, pattern) for part in parts for pattern in ANY_PART)
            or any(fnmatch.fnmatch(parts[-1], pattern) for pattern in FILE_NAMES)):
        bad.append(info.filename)
print(f"{len(infos)} files, {os.path.getsize(zip_path)} bytes: {zip_path}")
if bad:
    print("build: files that must not be in the package (see [build] "
          "paths_exclude_pattern in blender_manifest.toml):", file=sys.stderr)
    for name in bad:
        print(f"  {name}", file=sys.stderr)
    sys.exit(1)
EOF

echo "$ZIP"
