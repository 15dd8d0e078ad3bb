#!/usr/bin/env bash
# Loop and Butterfly: our engine against libigl and VTK, each in its own process.
# Usage: bash benchmarks/run_libs.sh [--repeats N]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=$(bash tools/setup_env.sh)
if [ ! -x .venv-libs/bin/python ]; then
    "$("$PY" -c 'import sys; print(sys._base_executable)')" -m venv .venv-libs
fi
.venv-libs/bin/python -m pip install --quiet --disable-pip-version-check -r benchmarks/requirements-libs.txt
ours=$(mktemp); libs=$(mktemp)
"$PY" benchmarks/bench_libs.py --ours "$@" > "$ours"
.venv-libs/bin/python benchmarks/bench_libs.py --libs "$@" > "$libs"
"$PY" - "$ours" "$libs" <<'PYEOF'
import json, sys
rows = [json.loads(l) for f in sys.argv[1:] for l in open(f) if l.strip()]
igl = {(r["mesh"], r["levels"]): r["seconds"] for r in rows if r["tool"] == "igl.loop"}
print("| tool | mesh, levels | faces out | seconds | / igl.loop |")
print("|---|---|---|---|---|")
for key in sorted({(r["mesh"], r["levels"]) for r in rows}):
    for r in sorted((r for r in rows if (r["mesh"], r["levels"]) == key), key=lambda r: r["tool"]):
        print(f"| {r['tool']} | {r['mesh']} {r['levels']} | {r['faces']:,} | {r['seconds']:.3f} | "
              f"{r['seconds'] / igl[key]:.2f} |")
PYEOF
rm -f "$ours" "$libs"
