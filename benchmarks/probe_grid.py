"""How fast could Catmull-Clark's regular regions be in numpy as grids? A ceiling, measured.

Runs in the bpy module (``.venv/bin/python benchmarks/probe_grid.py``): it needs
Blender's Suzanne only, the engine itself is numpy.

After one level of Catmull-Clark every face is a quad, and the inside of each
of those quads stays regular (valence 4, no crease) on every later level.  An
engine could store each such quad's points as a grid with a one-point apron
(its neighbours' nearest row and column) and refine it by slices, not by
gathers: Catmull-Clark on a regular grid is the tensor product of the cubic
B-spline's curve masks (even points (1, 6, 1) / 8, odd points (1, 1) / 2;
Alexa & Boubekeur 2008, §2, and the masks of their Figure 2), and its limit is
the tensor product of (1, 4, 1) / 6.  The engine's level tables compute the
same points by gathers (:class:`.catmull_clark.QuadMask`,
:class:`.limit.LimitMask`).

This script times, on Suzanne's level-1 quads refined to ``--levels`` (5: the
issue's 504k faces), three columns (the positions) through:

* *grid*: the slices alone, grid axes first and the quads' columns last (the
  fastest of the layouts tried: long contiguous rows), plus what such an
  engine must add at the least: each level's apron copied in from the
  neighbouring grids (here a gather of that many points), and the limit
  points laid out as (V, 3) in the grids' own order.  No extraordinary
  corner, crease or boundary is fixed up, so the grid engine's real cost is
  higher than this.
* *engine*: the same levels' tables (``plan.levels[1:]``) and the limit
  (``plan.limit_stencils().position``) of the engine as it is.

Each is the median of ``--rounds`` runs, taking turns.  Speed is measured here
only; no test times anything.
"""

import argparse
import os
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import bpy  # first, as the bpy module asks

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_blender  # noqa: E402


def refine_axis(a, axis):
    """One level of the cubic B-spline's curve masks along ``axis`` of a grid with a
    one-point apron: ``m`` points in, ``2 m - 3`` out (the new apron included)."""
    m = a.shape[axis]

    def at(s):
        return (slice(None),) * axis + (s,)

    shape = list(a.shape)
    shape[axis] = 2 * m - 3
    out = np.empty(shape)
    even = out[at(slice(1, None, 2))]  # the old inner points: (1, 6, 1) / 8
    np.add(a[at(slice(0, -2))], a[at(slice(2, None))], out=even)
    even += 6.0 * a[at(slice(1, -1))]
    even *= 0.125
    odd = out[at(slice(0, None, 2))]  # between two old points: (1, 1) / 2
    np.add(a[at(slice(0, -1))], a[at(slice(1, None))], out=odd)
    odd *= 0.5
    return out


def limit_axis(a, axis):
    """The limit's curve mask (1, 4, 1) / 6 along ``axis`` (the apron drops off)."""

    def at(s):
        return (slice(None),) * axis + (s,)

    out = np.add(a[at(slice(0, -2))], a[at(slice(2, None))])
    out += 4.0 * a[at(slice(1, -1))]
    out *= 1.0 / 6.0
    return out


def grid_run(columns, levels, rng, parts=None):
    """Seconds of the grid engine's least work (see the module's docstring) on
    ``columns`` grids (quads x 3), by phase into ``parts``; returns the limit."""
    clock = time.perf_counter
    parts = {} if parts is None else parts
    g = rng.random((4, 4, columns))  # level 1: each quad's 2 x 2 points and the apron
    for _ in range(levels - 1):
        start = clock()
        g = refine_axis(refine_axis(g, 0), 1)
        middle = clock()
        # the apron (4 m - 4 points a grid) copied in from the neighbours: a gather
        m = g.shape[0]
        ring = np.concatenate([np.arange(m), np.arange(m) + m * (m - 1),
                               np.arange(1, m - 1) * m, np.arange(1, m - 1) * m + m - 1])
        flat = g.reshape(m * m, columns)
        flat[ring] = flat[ring][:, rng.permutation(columns)]
        end = clock()
        parts["refine"] = parts.get("refine", 0.0) + middle - start
        parts["apron"] = parts.get("apron", 0.0) + end - middle
    start = clock()
    limit = limit_axis(limit_axis(g, 0), 1)
    middle = clock()
    # a grid owns its points but its last row and column; (V, 3) in the grids' order
    out = np.ascontiguousarray(limit[:-1, :-1].reshape(-1, 3, columns // 3).transpose(2, 0, 1))
    parts["limit"] = middle - start
    parts["to_vertices"] = clock() - middle
    return out.reshape(-1, 3)


def grid_threads(columns, levels, rng, pool):
    """Seconds of :func:`grid_run` twice in a row, and twice side by side on two threads
    (numpy lets go of the interpreter lock in slice arithmetic: how far does it scale?)."""
    start = time.perf_counter()
    grid_run(columns, levels, rng)
    grid_run(columns, levels, rng)
    serial = time.perf_counter() - start
    start = time.perf_counter()
    for f in [pool.submit(grid_run, columns, levels, np.random.default_rng(k))
              for k in range(2)]:
        f.result()
    return serial, time.perf_counter() - start


def engine_run(plan, p1):
    """Seconds for the engine's positions from level 1 on and their limit."""
    start = time.perf_counter()
    p = p1
    for level in plan.levels[1:]:
        p = level.stencil.apply(p)
    refine = time.perf_counter() - start
    p = plan.limit_stencils().position.apply(p)
    return refine, time.perf_counter() - start - refine, p.shape[0]


def main(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--threads", type=int, default=0, help="engine threads (0: every core)")
    args = ap.parse_args(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = bench_blender.import_addon()
    engine = addon.ops_subdiv
    engine.threads.set_max_threads(args.threads)
    mesh = bench_blender.load_mesh("suzanne")
    n = len(mesh.vertices)
    positions = np.empty(n * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    corner_verts = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corner_verts)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    offsets = np.append(starts, corner_verts.size)
    settings = engine.Settings(scheme="CATMULL_CLARK", levels=args.levels)
    plan = engine.Plan(n, corner_verts, offsets, settings, None, None, None)
    p1 = plan.levels[0].stencil.apply(positions.reshape(-1, 3).astype(np.float64))
    n_quads = corner_verts.size  # level 1: one quad per corner of the input
    rng = np.random.default_rng(0)
    pool = ThreadPoolExecutor(2)
    grid, eng_refine, eng_limit, serial, side = [], [], [], [], []
    phases = []
    for _ in range(args.rounds):
        parts = {}
        start = time.perf_counter()
        points = grid_run(3 * n_quads, args.levels, rng, parts).shape[0]
        grid.append(time.perf_counter() - start)
        phases.append(parts)
        r, lim, verts = engine_run(plan, p1)
        eng_refine.append(r)
        eng_limit.append(lim)
        a, b = grid_threads(3 * n_quads, args.levels, rng, pool)
        serial.append(a)
        side.append(b)
    med = statistics.median
    part = {k: med(p[k] for p in phases) for k in phases[0]}
    print(f"Catmull-Clark, Suzanne's {n_quads} level-1 quads to level {args.levels} "
          f"({verts:,} vertices; the grids own {points:,} points), three columns, "
          f"median of {args.rounds} (engine threads: {engine.threads.max_threads()}):")
    print("| | refine, levels 2 on (s) | apron | limit | to (V, 3) | all (s) |")
    print("|---|---|---|---|---|---|")
    print(f"| engine (tables) | {med(eng_refine):.4f} | | {med(eng_limit):.4f} | | "
          f"{med(a + b for a, b in zip(eng_refine, eng_limit)):.4f} |")
    print(f"| grids, least work | {part['refine']:.4f} | {part['apron']:.4f} | "
          f"{part['limit']:.4f} | {part['to_vertices']:.4f} | {med(grid):.4f} |")
    print(f"engine / grids: {med(a + b for a, b in zip(eng_refine, eng_limit)) / med(grid):.2f}x")
    print(f"grids twice in a row {med(serial):.4f} s, side by side on two threads "
          f"{med(side):.4f} s: {med(serial) / med(side):.2f}x")


if __name__ == "__main__":
    main(sys.argv)
