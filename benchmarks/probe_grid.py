"""Catmull-Clark's positions as per-quad grids: a working prototype, checked and timed
against the engine's level tables and limit.

Runs with numpy alone (``.venv-engine/bin/python benchmarks/probe_grid.py``).

After one level of Catmull-Clark every face is a quad, and on every later level
the inside of each of those quads stays regular: valence 4 and no crease.  An
engine could keep each level-1 quad's points as a grid with a one-point apron
(its neighbours' nearest row and column) and refine it with slices instead of
gathers.  On a regular grid Catmull-Clark is the tensor product of the cubic
B-spline's curve masks: even points (1, 6, 1) / 8 and odd points (1, 1) / 2
(Alexa & Boubekeur 2008, §2, and the masks of their Figure 2).  Its limit is the
tensor product of (1, 4, 1) / 6.  This prototype does, per level:

1. the slices, on all grids at once: grid axes first, then the quads' three
   columns (long contiguous rows, the fastest layout tried);
2. the extraordinary grid corners (valence n != 4): ``(n - 2) / n v + 1 / n**2``
   times the sum of its edge neighbours and new face points, gathered from the
   n grids around it;
3. every apron copied in from the neighbouring grids: one flat gather for the
   edge rows, one for the diagonal points.

The limit is the slices plus the extraordinary corners'
``(n**2 v + 4 E + F) / (n (n + 5))``.  Only closed meshes are handled: no
boundaries, no creases, no UV maps and no normals.  A full engine would still
need those, and they would cost it more.

For each mesh the script first checks the grids' points against the engine's,
matching them by position, and stops if they differ by more than 1e-12.  Then it
times both, taking turns (median of ``--rounds``):
- *refine*: levels 2 and up (grids: ``run``; engine: ``plan.levels[1:]``);
- *limit*: grids: ``limit``; engine: ``plan.limit_stencils().position``.

Speed is measured here only; no test times anything.
"""

import argparse
import os
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tools"))
from objfile import read_obj  # noqa: E402
from ops_subdiv import Plan, Settings, threads  # noqa: E402

DATA = os.path.join(ROOT, "tests", "data")
#: (mesh, levels): closed meshes with extraordinary vertices (valences 3 to 7)
CASES = [("spot_control_mesh.obj", 5), ("spot_control_mesh.obj", 6),
         ("hexaSphere.obj", 5), ("spot_quadrangulated.obj", 4)]


def edge_coords(k, t, d, s):
    """Grid (i, j) of the point ``t`` along a quad's edge ``k`` (corner k to k + 1), ``d``
    inward, on a grid of ``s`` segments (corners at (0, 0), (0, s), (s, s), (s, 0))."""
    if k == 0:
        return d, t
    if k == 1:
        return t, s - d
    if k == 2:
        return s - d, s - t
    return s - t, d


class Grids:
    """The level-1 quads of a closed mesh as grids, and their gathers per grid size."""

    def __init__(self, topo):
        if not (topo.face_sizes == 4).all() or (topo.corner_twin < 0).any():
            raise ValueError("the prototype takes closed meshes only (no boundary edge)")
        self.topo = topo
        self.nq = topo.n_faces
        corners = np.arange(topo.n_corners)
        twin = topo.corner_twin
        self.f, self.k = corners // 4, corners % 4
        self.g, self.kt = twin // 4, twin % 4
        odd = np.flatnonzero(topo.valence[topo.corner_verts] != 4)
        odd = odd[np.argsort(topo.corner_verts[odd], kind="stable")]
        verts = topo.corner_verts[odd]
        self.odd = odd  # the extraordinary vertices' corners, vertex by vertex
        self.odd_quad = odd // 4
        self.odd_starts = np.flatnonzero(np.r_[True, verts[1:] != verts[:-1]])
        self.odd_n = np.diff(np.r_[self.odd_starts, verts.size])
        self.odd_group = np.repeat(np.arange(self.odd_starts.size), self.odd_n)
        self._maps = {}
        self._buffers = {}

    def buffer(self, shape, slot):
        """A work array kept from run to run (fresh memory is slow to touch here)."""
        key = (tuple(shape), slot)
        if key not in self._buffers:
            self._buffers[key] = np.empty(shape)
        return self._buffers[key]

    def at(self, s, where, apron=True):
        """Flat point index, per extraordinary corner, of the point ``where`` = (t, d) along
        its corner's edge, on a grid of ``s`` segments with its apron (else without one)."""
        m, shift = (s + 3, 1) if apron else (s + 1, 0)
        out = np.empty(self.odd.size, np.int64)
        k = self.odd % 4
        for kk in range(4):
            i, j = edge_coords(kk, *where, s)
            out[k == kk] = (i + shift) * m + j + shift
        return out

    def around(self, grid, s, ring):
        """Per extraordinary vertex of a ``grid`` of ``s`` segments: its value, the sum of
        ``ring`` (per corner) over its corners, and its valence, as (n, 1) floats."""
        first = self.odd_starts
        v = grid.reshape(-1, 3, self.nq)[self.at(s, (0, 0))[first], :, self.odd_quad[first]]
        sums = np.zeros((first.size, 3))
        np.add.at(sums, self.odd_group, ring)
        return v, sums, self.odd_n[:, None].astype(np.float64)

    def apron(self, s):
        """(destination, source) flat indices into a (m, m, 3, nq) grid array: the edge
        rows, then the diagonal points (read from the neighbours' synced rows)."""
        key = ("apron", s)
        if key in self._maps:
            return self._maps[key]
        m, nq, t = s + 3, self.nq, np.arange(s + 1)
        channel = np.arange(3)[:, None, None]
        passes = []
        for along, inward, t_src, d_src in ((t, -1, s - t, 1),
                                            (np.array([-1]), -1, np.array([s + 1]), 1)):
            dst, src = [], []
            for k in range(4):
                for kk in range(4):
                    sel = (self.k == k) & (self.kt == kk)
                    i, j = edge_coords(k, along, inward, s)
                    i2, j2 = edge_coords(kk, t_src, d_src, s)
                    p_dst = (np.asarray(i) + 1) * m + np.asarray(j) + 1
                    p_src = (np.asarray(i2) + 1) * m + np.asarray(j2) + 1
                    # (channel, quad, point) for both: the same order on each side
                    dst.append(((p_dst[None, None, :] * 3 + channel) * nq
                                + self.f[sel][None, :, None]).ravel())
                    src.append(((p_src[None, None, :] * 3 + channel) * nq
                                + self.g[sel][None, :, None]).ravel())
            passes.append((np.concatenate(dst), np.concatenate(src)))
        self._maps[key] = passes
        return passes

    def sync(self, grid, s):
        flat = grid.reshape(-1)
        for dst, src in self.apron(s):
            flat[dst] = flat[src]


def _refine_axis(grids, a, axis, slot):
    """One level of the curve masks along ``axis``: ``m`` points in, ``2 m - 3`` out."""
    def at(sl):
        return (slice(None),) * axis + (sl,)

    m = a.shape[axis]
    shape = list(a.shape)
    shape[axis] = 2 * m - 3
    out = grids.buffer(shape, slot)
    even = out[at(slice(1, None, 2))]  # the old inner points: (1, 6, 1) / 8
    np.add(a[at(slice(0, -2))], a[at(slice(2, None))], out=even)
    middle = a[at(slice(1, -1))]
    even += np.multiply(middle, 6.0, out=grids.buffer(middle.shape, "six"))
    even *= 0.125
    odd = out[at(slice(0, None, 2))]  # between two old points: (1, 1) / 2
    np.add(a[at(slice(0, -1))], a[at(slice(1, None))], out=odd)
    odd *= 0.5
    return out


def run(grids, p1, levels):
    """Level-1 positions (V, 3) to ``levels``: the grids (m, m, 3, nq) and their size s."""
    topo, nq, s = grids.topo, grids.nq, 1
    g = grids.buffer((4, 4, 3, nq), "level 1")
    corner_verts = topo.corner_verts.reshape(-1, 4)
    for k in range(4):
        i, j = edge_coords(k, 0, 0, s)
        g[i + 1, j + 1] = p1[corner_verts[:, k]].T
    grids.sync(g, s)
    for _ in range(levels - 1):
        m, parent = s + 3, g
        g = _refine_axis(grids, _refine_axis(grids, g.reshape(m, m, 3 * nq), 0, "a"), 1, "b")
        s_new = 2 * s
        g = g.reshape(s_new + 3, s_new + 3, 3, nq)
        # the extraordinary corners, from the parent's points and the new face points
        f = grids.odd_quad
        ring = (parent.reshape(-1, 3, nq)[grids.at(s, (1, 0)), :, f]
                + g.reshape(-1, 3, nq)[grids.at(s_new, (1, 1)), :, f])
        v, sums, n = grids.around(parent, s, ring)
        g.reshape(-1, 3, nq)[grids.at(s_new, (0, 0)), :, f] = (
            (n - 2.0) / n * v + sums / (n * n))[grids.odd_group]
        s = s_new
        grids.sync(g, s)
    return g, s


def limit(grids, g, s):
    """The limit of a level's grids: (s + 1, s + 1, 3, nq), the apron dropped."""
    m, nq = s + 3, grids.nq
    out = g.reshape(m, m, 3 * nq)
    for axis, slot in ((0, "la"), (1, "lb")):
        def at(sl, axis=axis):
            return (slice(None),) * axis + (sl,)
        middle = out[at(slice(1, -1))]
        result = grids.buffer(middle.shape, slot)
        np.add(out[at(slice(0, -2))], out[at(slice(2, None))], out=result)
        result += np.multiply(middle, 4.0, out=grids.buffer(middle.shape, "four" + slot))
        result *= 1.0 / 6.0
        out = result
    out = out.reshape(s + 1, s + 1, 3, nq)
    f = grids.odd_quad
    flat = g.reshape(-1, 3, nq)
    ring = 4.0 * flat[grids.at(s, (1, 0)), :, f] + flat[grids.at(s, (1, 1)), :, f]
    v, sums, n = grids.around(g, s, ring)
    out.reshape(-1, 3, nq)[grids.at(s, (0, 0), apron=False), :, f] = (
        (n * n * v + sums) / (n * (n + 5.0)))[grids.odd_group]
    return out


def engine_of(points, x):
    """Every grid point's engine vertex, matched by position (rounded; a second
    rounding grid, offset by part of a step, where a value sat on a step's edge)."""
    for offset in (0.0, 0.5, 0.25, 0.75):
        key = np.floor(points * 1e6 + offset).astype(np.int64)
        ek = np.floor(x * 1e6 + offset).astype(np.int64)
        uk, inv = np.unique(key, axis=0, return_inverse=True)
        ue, einv = np.unique(ek, axis=0, return_inverse=True)
        if uk.shape == ue.shape == x.shape and (uk == ue).all():
            vert = np.empty(x.shape[0], np.int64)
            vert[einv.ravel()] = np.arange(x.shape[0])
            return vert[inv.ravel()]
    raise AssertionError("the grids' points are not the engine's vertices")


def as_points(grid):
    """(s + 1, s + 1, 3, nq) to (nq (s + 1)^2, 3)."""
    return np.ascontiguousarray(grid.transpose(3, 0, 1, 2)).reshape(-1, 3)


def one_case(name, levels, rounds):
    p, cv, fo = read_obj(os.path.join(DATA, name))
    plan = Plan(len(p), cv, fo, Settings(levels=levels), None, None, None)
    p1 = plan.levels[0].stencil.apply(p.astype(np.float64))
    grids = Grids(plan.levels[0].topology)

    def engine_refine():
        x = p1
        for level in plan.levels[1:]:
            x = level.stencil.apply(x)
        return x

    x = engine_refine()
    x_limit = plan.limit_stencils().position.apply(x)
    g, s = run(grids, p1, levels)
    points = as_points(g[1:-1, 1:-1])
    vert = engine_of(points, x)
    refined = np.abs(points - x[vert]).max()
    limited = np.abs(as_points(limit(grids, g, s)) - x_limit[vert]).max()
    if max(refined, limited) > 1e-12:
        raise AssertionError(f"{name}: the grids differ from the engine by {refined}, {limited}")
    times = {"grid refine": [], "grid limit": [], "engine refine": [], "engine limit": []}
    for _ in range(rounds):
        start = time.perf_counter()
        g, s = run(grids, p1, levels)
        middle = time.perf_counter()
        limit(grids, g, s)
        end = time.perf_counter()
        times["grid refine"].append(middle - start)
        times["grid limit"].append(end - middle)
        start = time.perf_counter()
        y = engine_refine()
        middle = time.perf_counter()
        plan.limit_stencils().position.apply(y)
        end = time.perf_counter()
        times["engine refine"].append(middle - start)
        times["engine limit"].append(end - middle)
    med = {k: statistics.median(v) for k, v in times.items()}
    pairs = [(med[f"engine {part}"], med[f"grid {part}"]) for part in ("refine", "limit")]
    pairs.append((pairs[0][0] + pairs[1][0], pairs[0][1] + pairs[1][1]))  # both
    cells = [f"{e * 1e3:.1f} / {g * 1e3:.1f} ({e / g:.2f}x)" for e, g in pairs]
    print(f"| {name} | {levels} | {grids.nq:,} | {int(grids.odd_starts.size):,} | "
          f"{x.shape[0]:,} | {max(refined, limited):.0e} | " + " | ".join(cells) + " |")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--threads", type=int, default=1,
                    help="the engine's threads (the grids use one; 0: every core)")
    args = ap.parse_args(argv[1:])
    threads.set_max_threads(args.threads)
    print("Catmull-Clark positions (three columns), engine / grids in ms, median of "
          f"{args.rounds}; the grids on one thread, the engine on {threads.max_threads()}")
    print("| mesh | levels | level-1 quads | extraordinary vertices | vertices out | "
          "largest difference | refine (levels 2 on) | limit | both |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, levels in CASES:
        one_case(name, levels, args.rounds)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
