"""The operator with numpy's huge-page advice as it comes and with it off, taking turns.

Runs in the bpy module::

    .venv/bin/python benchmarks/bench_pages.py CATMULL_CLARK:suzanne:6 CATMULL_CLARK:suzanne:5

For each case (``SCHEME:mesh:level``, meshes as in ``bench_blender.py``) it times the
operator end to end (a full first run of the result cache) ``--rounds`` times with
numpy's advice on (as numpy sets it at import: the engine turns it off itself for runs
of more than 4M output corners, ``ops_subdiv/pages.py``) and off for the whole run,
the two taking turns, and prints the first run and the median, best and worst of the
others.  On Linux only; elsewhere numpy gives no advice and the two are the same.

Speed is measured here only; the tests never time anything.
"""

import argparse
import os
import statistics
import sys

import bpy  # noqa: F401  (first, as the bpy module asks)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_blender  # noqa: E402


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="+", help="SCHEME:mesh:level, e.g. CATMULL_CLARK:suzanne:6")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = bench_blender.import_addon()
    switch = addon.ops_subdiv.pages._switch()
    if switch is None:
        print("this numpy has no huge-page switch: nothing to compare")
        return
    print(f"numpy {addon.ops_subdiv.pages.np.__version__}; "
          f"THP defrag: {_read('/sys/kernel/mm/transparent_hugepage/defrag')}")
    for case in args.cases:
        scheme, mesh, level = case.split(":")
        base = bench_blender.load_mesh(mesh)
        times = {True: [], False: []}
        for _ in range(args.rounds):
            for advice in (True, False):
                before = switch(advice)
                try:
                    times[advice].append(bench_blender.run_ours(addon, base, scheme, int(level))[0])
                finally:
                    switch(before)
        for advice, label in ((True, "as it comes"), (False, "off")):
            t = times[advice]
            rest = t[1:] or t
            print(f"{case:28s} advice {label:12s} first {t[0]:.3f} s, median {statistics.median(rest):.3f}"
                  f", best {min(rest):.3f}, worst {max(rest):.3f}")


def _read(path):
    try:
        with open(path, encoding="ascii") as f:
            return f.read().strip()
    except OSError:
        return "unknown"


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
