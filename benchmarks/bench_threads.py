"""The operator with 1, 2, ... engine threads, interleaved in one process, against Blender.

Runs in the bpy module (``.venv/bin/python benchmarks/bench_threads.py``).  For
each round and each thread count (``--threads 1,2``) it times the operator end
to end (``ours``, the result cache cleared: a full run with normals and UVs),
Blender's limit-surface evaluate of the same mesh (``limit``), and one run of
the operator's steps phase by phase (``bench_blender.one_run``).  The thread
counts take turns within every round, so a machine that gets busier or
quieter during the run slows them alike.  It prints the median and the best of
the rounds, then each phase's median per thread count, its speed-up, the
share of it that runs in parallel by Amdahl's law from the two counts
(``p = (1 - t_n / t_1) / (1 - 1 / n)``), and the time that share projects for
8 and 16 threads (``t_1 (1 - p + p / N)``).  Last, a ceiling: the one-thread run with
everything but the write perfectly parallel on this machine's cores.

Speed is measured here only; the tests never time anything.
"""

import argparse
import os
import statistics
import sys

import bpy  # noqa: F401  (first, as the bpy module asks)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_blender  # noqa: E402

PHASES = ["read", "topology", "stencils", "limit_stencils", "positions", "normals", "limit",
          "blend", "build_output", "write"]
LEVELS = {"100k": 4, "500k": 5, "2M": 6}


def amdahl(t1, tn, n):
    """The parallel share p of a phase that took ``t1`` on one thread and ``tn`` on ``n``."""
    if t1 <= 0:
        return 0.0
    return min(1.0, max(0.0, (1.0 - tn / t1) / (1.0 - 1.0 / n)))


def main(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="500k", choices=sorted(LEVELS))
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    counts = [int(n) for n in args.threads.split(",")]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = bench_blender.import_addon()
    pool = addon.ops_subdiv.threads
    levels = LEVELS[args.size]
    base = bench_blender.load_mesh("suzanne")
    load = os.getloadavg()
    print(f"Blender {bpy.app.version_string}, {os.cpu_count()} cores, Catmull-Clark Suzanne "
          f"level {levels}, {args.rounds} rounds; load average before "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}", file=sys.stderr)
    ours = {n: [] for n in counts}
    limit = {n: [] for n in counts}
    phases = {n: [] for n in counts}
    faces = 0
    for _ in range(args.rounds):
        for n in counts:
            pool.set_max_threads(n)
            t, faces = bench_blender.run_ours(addon, base, "CATMULL_CLARK", levels)
            ours[n].append(t)
            limit[n].append(bench_blender.run_blender(base, levels, "limit"))
            timings = {}
            bench_blender.one_run(addon, base, "CATMULL_CLARK", levels, timings)
            phases[n].append(timings)
    pool.set_max_threads(None)
    load = os.getloadavg()
    print(f"\nCatmull-Clark, Suzanne {levels}, {faces:,} faces; load average after "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print("\n| threads | ours (s), median | best | Blender limit, median | best | "
          "ours / limit (medians) | (bests) |")
    print("|---|---|---|---|---|---|---|")
    for n in counts:
        mo, bo = statistics.median(ours[n]), min(ours[n])
        ml, bl = statistics.median(limit[n]), min(limit[n])
        print(f"| {n} | {mo:.3f} | {bo:.3f} | {ml:.3f} | {bl:.3f} | {mo / ml:.2f} | "
              f"{bo / bl:.2f} |")
    med = {n: {p: statistics.median(t.get(p, 0.0) for t in phases[n]) for p in PHASES}
           for n in counts}
    one, top = counts[0], counts[-1]
    print(f"\nPhases, median of {args.rounds} (s); speed-up and parallel share p from "
          f"{one} and {top} threads; projected for 8 and 16 threads:")
    print("| phase | " + " | ".join(f"{n} thread{'s' if n > 1 else ''}" for n in counts)
          + " | speed-up | p | 8 threads | 16 threads |")
    print("|---|" + "---|" * (len(counts) + 4))
    totals = {n: 0.0 for n in counts}
    projected = {8: 0.0, 16: 0.0}
    for p in PHASES:
        t1, tn = med[one][p], med[top][p]
        share = amdahl(t1, tn, top / one) if top > one else 0.0
        for n in counts:
            totals[n] += med[n][p]
        row = {N: t1 * (1 - share + share * one / N) for N in projected}
        for N in projected:
            projected[N] += row[N]
        print(f"| {p} | " + " | ".join(f"{med[n][p]:.3f}" for n in counts)
              + f" | {t1 / tn if tn else 0:.2f}x | {share:.2f} | {row[8]:.3f} | {row[16]:.3f} |")
    print("| sum | " + " | ".join(f"{totals[n]:.3f}" for n in counts)
          + f" | {totals[one] / totals[top]:.2f}x | "
          f"{amdahl(totals[one], totals[top], top / one):.2f} | {projected[8]:.3f} | "
          f"{projected[16]:.3f} |")
    mo = {n: statistics.median(ours[n]) for n in counts}
    share = amdahl(mo[one], mo[top], top / one) if top > one else 0.0
    ml = statistics.median(limit[top])
    print("| operator end to end (ours) | " + " | ".join(f"{mo[n]:.3f}" for n in counts)
          + f" | {mo[one] / mo[top]:.2f}x | {share:.2f} | "
          + " | ".join(f"{mo[one] * (1 - share + share * one / N):.3f}" for N in (8, 16))
          + " |")
    print("\nWith more than one thread the limit tables are built beside the positions and "
          "normals: 'limit_stencils' overlaps them and 'limit' includes the wait, so the "
          "phases' sum exceeds the run's time; the end-to-end row is the wall clock. "
          f"Blender's limit (median, {top} threads of ours): {ml:.3f} s.")
    # a ceiling: everything but the write (Blender's foreach_set, one thread) perfectly
    # parallel on the machine's cores; no share of a run scales better than that
    cores = os.cpu_count() or 1
    write = med[one]["write"]
    best = write + (mo[one] - write) / cores
    print(f"Ceiling: with everything but the write ({write:.3f} s) perfectly parallel on "
          f"this machine's {cores} cores, the run would take {best:.3f} s, "
          f"{best / ml:.2f}x Blender's limit.")
    bpy.data.meshes.remove(base)
    addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
