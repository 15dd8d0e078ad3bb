"""Modified Butterfly subdivision (Zorin, Schröder & Sweldens 1996), with boundaries.

An interpolating scheme: old vertices keep their positions exactly, and a new
vertex is inserted on every edge ``(a, b)``.

Regular edge (neither end an extraordinary interior vertex), the 8-point
stencil; ``c``, ``d`` are the vertices across the edge and ``w`` the wing
vertices across the triangles' other edges::

        w ---- c ---- w               a, b : 1/2
         \\   /  \\   /                c, d : 1/8
          \\ /    \\ /                 w    : -1/16 (four of them)
           a ---- b
          / \\    / \\
         /   \\  /   \\
        w ---- d ---- w

Extraordinary end ``a`` of valence ``K`` (interior, ``K != 6``): ``a`` takes
3/4 and its ordered one-ring ``s_0 = b, s_1, ..., s_{K-1}`` takes

* ``K = 3``: 5/12, -1/12, -1/12
* ``K = 4``: 3/8, 0, -1/8, 0
* ``K >= 5``: ``(1/4 + cos(2 pi j / K) + cos(4 pi j / K) / 2) / K``

and if both ends are extraordinary the edge point is the mean of the two
stencils.

Boundaries (our rules, chosen to stay affine and interpolating):

* A **boundary edge** uses the 4-point curve rule -1/16, 9/16, 9/16, -1/16
  over its neighbours along the boundary, so a boundary is refined as a curve
  of its own (paper Fig. 3).
* An **interior edge touching the boundary** uses the extraordinary stencil
  of an end that is an extraordinary *interior* vertex (its one-ring is
  complete); otherwise the 8-point stencil, where a wing vertex that does not
  exist (its edge is a boundary edge) is replaced by the reflection of the
  triangle's third vertex across that edge, ``w = p + q - r`` for the
  boundary edge ``(p, q)`` of triangle ``(p, q, r)``.  On a regular planar
  grid this is exactly the missing vertex, so the rule keeps the 8-point
  stencil's polynomial reproduction there.

Reference: D. Zorin, P. Schröder, W. Sweldens, *Interpolating subdivision
for meshes with arbitrary topology*, SIGGRAPH 1996.
"""

import numpy as np

from .errors import SubdivisionError, first_indices
from .loop import require_triangles
from .refinement import triangle_split
from .stencils import StencilBuilder
from .topology import INDEX


def extraordinary_weights(valence):
    """Weights ``s_j`` of the one-ring of an extraordinary end (centre 3/4).

    Parameters
    ----------
    valence : int
        ``K >= 3``.

    Returns
    -------
    (K,) float
        ``s_0`` belongs to the edge's other end; they sum to 1/4.
    """
    k = int(valence)
    if k == 3:
        return np.array([5.0, -1.0, -1.0]) / 12.0
    if k == 4:
        return np.array([3.0 / 8.0, 0.0, -1.0 / 8.0, 0.0])
    j = np.arange(k)
    return (0.25 + np.cos(2 * np.pi * j / k) + 0.5 * np.cos(4 * np.pi * j / k)) / k


def _add_wings(b, topo, rows, half):
    """The four -1/16 wing terms of an 8-point stencil, reflecting missing wings.

    For half-edge ``h`` = (a -> b) in triangle (a, b, c) the wings lie across
    (b, c) and (c, a).
    """
    cv, nxt, prv, twin = topo.corner_verts, topo.corner_next, topo.corner_prev, topo.corner_twin
    for side in (nxt[half], prv[half]):
        far = twin[side]
        ok = far >= 0
        b.add(rows[ok], cv[prv[far[ok]]], -1.0 / 16.0)
        # missing wing across the boundary edge (p, q) of triangle (p, q, r):
        # w = p + q - r, with r the vertex of the triangle off that edge
        miss = ~ok
        p, q, r = cv[side[miss]], cv[nxt[side[miss]]], cv[prv[side[miss]]]
        b.add(rows[miss], p, -1.0 / 16.0)
        b.add(rows[miss], q, -1.0 / 16.0)
        b.add(rows[miss], r, 1.0 / 16.0)


def _add_extraordinary(b, topo, rows, starts, scale):
    """The one-ring stencil of each start half-edge's origin, times ``scale``."""
    cv, nxt = topo.corner_verts, topo.corner_next
    centre = cv[starts]
    valence = topo.valence[centre]
    b.add(rows, centre, 0.75 * scale)
    cur = starts.copy()
    for k in np.unique(valence):
        sel = valence == k
        s = extraordinary_weights(k)
        h = cur[sel]
        for j in range(k):
            if np.any(h < 0):
                bad = centre[sel][h < 0]
                raise SubdivisionError(
                    "non-manifold mesh: the faces around vertex(es) "
                    f"{first_indices(np.unique(bad))} do not form one fan")
            b.add(rows[sel], cv[nxt[h]], s[j] * scale[sel])
            h = topo.rotate(h)
        if np.any(h != cur[sel]):
            bad = centre[sel][h != cur[sel]]
            raise SubdivisionError(
                "non-manifold mesh: the faces around vertex(es) "
                f"{first_indices(np.unique(bad))} form more than one fan")


def refine(topo):
    """One level of modified Butterfly subdivision.

    Parameters
    ----------
    topo : Topology
        A triangle mesh (``V`` vertices, ``E`` edges).

    Returns
    -------
    Refinement
        ``stencil`` is the ``(V + E, V)`` map: identity rows for the old
        vertices, then the edge points in edge order.

    Raises
    ------
    SubdivisionError
        If a face is not a triangle, or the faces around an extraordinary
        vertex do not form a single fan.
    """
    require_triangles(topo, "Butterfly")
    level = triangle_split(topo)
    v, e = topo.n_verts, topo.n_edges
    b = StencilBuilder(v + e, v)
    b.add(np.arange(v), np.arange(v), 1.0)
    rows = v + np.arange(e, dtype=INDEX)
    cv = topo.corner_verts

    # boundary edges: 4-point rule along the boundary
    bnd = np.flatnonzero(topo.boundary_edge)
    h = topo.edge_corners[bnd, 0]  # the boundary half-edge a -> b
    a, bb = cv[h], cv[topo.corner_next[h]]
    bnext = np.full(v, -1, dtype=INDEX)
    bprev = np.full(v, -1, dtype=INDEX)
    bnext[a], bprev[bb] = bb, a
    b.add(rows[bnd], a, 9.0 / 16.0)
    b.add(rows[bnd], bb, 9.0 / 16.0)
    b.add(rows[bnd], bprev[a], -1.0 / 16.0)
    b.add(rows[bnd], bnext[bb], -1.0 / 16.0)

    # interior edges
    inner = np.flatnonzero(~topo.boundary_edge)
    h0, h1 = topo.edge_corners[inner, 0], topo.edge_corners[inner, 1]
    extra = (~topo.boundary_vert) & (topo.valence != 6)
    x0, x1 = extra[cv[h0]], extra[cv[h1]]
    regular = ~(x0 | x1)
    r = rows[inner[regular]]
    for h in (h0[regular], h1[regular]):
        b.add(r, cv[h], 0.5)
        b.add(r, cv[topo.corner_prev[h]], 0.125)
        _add_wings(b, topo, r, h)
    both = x0 & x1
    for x, hh in ((x0, h0), (x1, h1)):
        scale = np.where(both[x], 0.5, 1.0)
        _add_extraordinary(b, topo, rows[inner[x]], hh[x], scale)

    level.stencil = b.build()
    return level
