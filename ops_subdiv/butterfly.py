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
  of its own (normals too: Alexa & Boubekeur 2008, Fig. 3).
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

from .clock import NO_CLOCK
from .creases import VertexMix
from .errors import SubdivisionError, first_indices
from .refinement import triangle_split
from .stencils import StencilBuilder, TablelessMap, kept
from .topology import INDEX, LEVEL_INDEX, both_sides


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


def _add_wings(b, topo, rows, half, hard, scale):
    """The four -1/16 wing terms of an 8-point stencil, reflecting missing wings.

    For half-edge ``h`` = (a -> b) in triangle (a, b, c) the wings lie across
    (b, c) and (c, a); across a boundary or a crease (``hard``) the wing is
    the reflection ``p + q - r``.
    """
    cv, nxt, prv, twin = topo.corner_verts, topo.corner_next, topo.corner_prev, topo.corner_twin
    for side in (nxt[half], prv[half]):
        far = twin[side]
        ok = (far >= 0) & ~hard[topo.corner_edge[side]]
        rows_ok, far_ok, scale_ok = kept(ok, rows, far, scale)
        b.add(rows_ok, cv[prv[far_ok]], -scale_ok / 16.0)
        # missing wing across the boundary edge (p, q) of triangle (p, q, r):
        # w = p + q - r, with r the vertex of the triangle off that edge
        miss = ~ok
        if not miss.any():
            continue
        p, q, r = cv[side[miss]], cv[nxt[side[miss]]], cv[prv[side[miss]]]
        b.add(rows[miss], p, -scale[miss] / 16.0)
        b.add(rows[miss], q, -scale[miss] / 16.0)
        b.add(rows[miss], r, scale[miss] / 16.0)


def _chain_neighbours(topo, hard):
    """For every vertex on exactly two hard edges (boundaries, creases), their far ends.

    Returns
    -------
    count : (V,) int
    first, second : (V,) int
        The two neighbours along the chain (-1 where ``count != 2``).
    """
    a, c = topo.edges[hard, 0], topo.edges[hard, 1]
    src, dst = np.concatenate([a, c]), np.concatenate([c, a])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    count = np.bincount(src, minlength=topo.n_verts)
    start = np.searchsorted(src, np.arange(topo.n_verts))
    two = count == 2
    first = np.full(topo.n_verts, -1, dtype=INDEX)
    second = np.full(topo.n_verts, -1, dtype=INDEX)
    first[two] = dst[start[two]]
    second[two] = dst[start[two] + 1]
    return count, first, second


def _add_four_point(b, topo, rows, edges, hard, scale, corner):
    """The 4-point curve rule -1/16, 9/16, 9/16, -1/16 along hard edges (a, b).

    The outer points are each end's other hard neighbour; an end that is not
    on exactly two hard edges (a chain's end, a corner) or is a ``corner``
    (a non-manifold vertex) is extrapolated linearly (2a - b), which keeps
    the rule affine.
    """
    count, first, second = _chain_neighbours(topo, hard)
    for near, far in ((edges[:, 0], edges[:, 1]), (edges[:, 1], edges[:, 0])):
        on_chain = (count[near] == 2) & ~corner[near]
        other = np.where(first[near] == far, second[near], first[near])
        b.add(rows, near, 9.0 / 16.0 * scale)
        t = on_chain
        b.add(rows[t], other[t], -1.0 / 16.0 * scale[t])
        # extrapolated outer point 2 near - far
        x = ~on_chain
        b.add(rows[x], near[x], -2.0 / 16.0 * scale[x])
        b.add(rows[x], far[x], 1.0 / 16.0 * scale[x])


def _add_extraordinary(b, topo, rows, starts, scale):
    """The one-ring stencil of each start half-edge's origin, times ``scale``."""
    cv, nxt = topo.corner_verts, topo.corner_next
    valence = topo.valence[cv[starts]]
    b.add(rows, cv[starts], 0.75 * scale)
    for k in np.unique(valence):
        sel = valence == k
        s = extraordinary_weights(k)
        fan = _fans(topo, starts[sel], k)
        for j in range(k):
            b.add(rows[sel], cv[nxt[fan[:, j]]], s[j] * scale[sel])


def _fans(topo, starts, k):
    """The half-edges out of each start's vertex (valence ``k``), in turn from the start.

    Returns
    -------
    (n, k) int
        Column ``j`` is :meth:`.topology.Topology.rotate` applied ``j`` times to
        ``starts``: the vertex's one-ring in order is ``corner_verts[corner_next[fan]]``.

    Raises
    ------
    SubdivisionError
        If the faces around one of the vertices do not form a single fan.
    """
    centre = topo.corner_verts[starts]
    fan = np.empty((starts.size, k), dtype=INDEX)
    h = starts
    for j in range(k):
        if np.any(h < 0):
            raise SubdivisionError(
                "non-manifold mesh: the faces around vertex(es) "
                f"{first_indices(np.unique(centre[h < 0]))} do not form one fan")
        fan[:, j] = h
        h = topo.rotate(h)
    if np.any(h != starts):
        raise SubdivisionError(
            "non-manifold mesh: the faces around vertex(es) "
            f"{first_indices(np.unique(centre[h != starts]))} form more than one fan")
    return fan


class ExtraordinaryEdges:
    """The edge points at extraordinary vertices, added onto a :class:`ButterflyMask`'s
    columns without a table.

    Every edge of an extraordinary vertex ``c`` of valence ``K`` takes 3/4 of
    ``c`` and the weights ``s_i`` of ``c``'s one-ring from the edge's far end
    on (the module's docstring).  The ``K`` edges of ``c`` share one ring, each
    starting it at its own far end, so their points are the ring's values
    times a ``K x K`` circulant matrix of the ``s_i``.  Kept per vertex: its
    ring and its edges' rows (``2 K`` int32), where a table of its edges holds
    ``K (K + 1)`` entries of 12 bytes or more and is built through a
    :class:`.stencils.StencilBuilder`'s pieces (the largest arrays a Butterfly
    run made on Spot at 94k faces).  An edge with two extraordinary ends takes
    half of each end's stencil.  These vertices keep their number at every
    level (the new vertices are regular), as do their edges.

    Parameters
    ----------
    topo : Topology
        Triangles.
    extra : (V,) bool
        The extraordinary vertices (:func:`_extraordinary`), none on a hard edge.

    Raises
    ------
    SubdivisionError
        If the faces around one of them do not form a single fan.
    """

    __slots__ = ("_groups",)

    def __init__(self, topo, extra):
        cv, v = topo.corner_verts, topo.n_verts
        centre = np.flatnonzero(extra)
        some_corner = np.empty(v, dtype=INDEX)
        some_corner[cv] = np.arange(cv.size, dtype=INDEX)
        valence = topo.valence[centre]
        self._groups = []
        for k in np.unique(valence).tolist():
            c = centre[valence == k]
            fan = _fans(topo, some_corner[c], k)
            ring = cv[topo.corner_next[fan]].astype(LEVEL_INDEX)
            rows = (v + topo.corner_edge[fan]).astype(LEVEL_INDEX)
            turn = np.arange(k)
            # [m, j]: the weight of ring vertex m in the point of edge j (ring vertex j)
            weights = extraordinary_weights(k)[(turn[:, None] - turn[None, :]) % k]
            self._groups.append((c.astype(LEVEL_INDEX), ring, rows, weights, extra[ring]))

    def add_to(self, values, out):
        """``out += E @ values`` on these edges' rows (``E`` their stencils), as
        :meth:`.stencils.FewRows.add_to`."""
        for a in range(1 if values.ndim == 1 else values.shape[1]):
            column = values if values.ndim == 1 else values[:, a]
            target = out if out.ndim == 1 else out[:, a]
            for centre, ring, rows, weights, half in self._groups:
                around = column[ring]
                points = around @ weights  # [n, j] = sum over m of ring m's weight in edge j
                points += 0.75 * column[centre][:, None]
                points[half] *= 0.5
                # an edge with two such ends comes twice; flat, np.add.at is 5x as fast as
                # with the (n, K) rows (17 against 92 us for 1464 vertices of valence 4)
                np.add.at(target, rows.ravel(), points.ravel())


def refine(topo, edge_sharpness=None, vertex_sharpness=None, clock=NO_CLOCK):
    """One level of modified Butterfly subdivision.

    Parameters
    ----------
    topo : Topology
        A triangle mesh (``V`` vertices, ``E`` edges); :meth:`.schemes.Scheme.refine`
        checks that every face is a triangle.
    edge_sharpness : (E,) float, optional
        Crease sharpness of every edge (:mod:`.creases`).  An edge of
        sharpness >= 1 is refined like a boundary (the 4-point rule along its
        crease chain) and wings are reflected across it; a fractional edge
        blends the 4-point and the smooth point by its sharpness.
    vertex_sharpness : (V,) float, optional
        Corner sharpness of every vertex: Butterfly interpolates, so a
        finite one changes nothing here; it is passed down to the child
        level.  An infinite one (a non-manifold vertex) ends crease chains
        and is no extraordinary end: its edges take the 8-point stencil.
    clock : Clock, optional
        Times the split as ``'topology'`` and the masks as ``'stencils'``
        (:mod:`.clock`).

    Returns
    -------
    Refinement
        ``stencil`` is the ``(V + E, V)`` map: identity rows for the old
        vertices, then the edge points in edge order; a :class:`ButterflyMask`
        (no table) without creases, else the table of :func:`level_table`.

    Raises
    ------
    SubdivisionError
        If the faces around an extraordinary vertex do not form a single fan.
    """
    with clock("topology"):
        level = triangle_split(topo)
    with clock("stencils"):
        creased = edge_sharpness is not None or vertex_sharpness is not None
        if not creased and topo.n_faces:
            level.stencil = ButterflyMask(topo)  # no table: the stencils applied as they are
        else:
            level.stencil = level_table(topo, edge_sharpness, vertex_sharpness)
        if creased:
            VertexMix(topo, edge_sharpness, vertex_sharpness).pass_down(level, topo)
    return level


def _extraordinary(topo, hard, corner):
    """(V,) bool: the interior vertices whose edges take the one-ring stencil
    (valence ``K != 6``, ``K >= 3``, on no hard edge and no ``corner``).

    A closed fan of two faces (back-to-back faces) has no K-stencil (K >= 3).
    """
    hard_count = np.bincount(topo.edges[hard].ravel(), minlength=topo.n_verts)
    return (hard_count == 0) & (topo.valence != 6) & (topo.valence >= 3) & ~corner


def level_table(topo, edge_sharpness=None, vertex_sharpness=None, edges=None):
    """The Butterfly map of one level as a table (the stencils of the module's docstring).

    Parameters
    ----------
    topo : Topology
        The coarse level, triangles (``V`` vertices, ``E`` edges).
    edge_sharpness, vertex_sharpness : optional
        As for :func:`refine`.
    edges : (E,) bool, optional
        Only the points of these edges, and no vertex rows (every other row
        is empty): the part of a :class:`ButterflyMask` that keeps a table.

    Returns
    -------
    StencilTable
        ``(V + E, V)``: identity rows for the old vertices, then the edge
        points in edge order; laid out in row blocks for threads.

    Raises
    ------
    SubdivisionError
        If the faces around an extraordinary vertex do not form a single fan.
    """
    v, e = topo.n_verts, topo.n_edges
    b = StencilBuilder(v + e, v)
    if edges is None:
        b.add(np.arange(v), np.arange(v), 1.0)
    rows = v + np.arange(e, dtype=INDEX)
    cv = topo.corner_verts
    es = np.zeros(e) if edge_sharpness is None else np.asarray(edge_sharpness, dtype=np.float64)
    hard = topo.boundary_edge | (es >= 1.0)
    w = np.where(topo.boundary_edge, 1.0, np.minimum(es, 1.0))
    # non-manifold vertices (infinitely sharp, :mod:`.creases`) end crease
    # chains and have no one-ring of their own
    corner = (np.zeros(v, dtype=bool) if vertex_sharpness is None
              else np.isinf(vertex_sharpness))
    chosen = (lambda i: i) if edges is None else (lambda i: i[edges[i]])

    # boundary and crease edges: the 4-point rule along their chain
    crease = chosen(np.flatnonzero(w > 0))
    _add_four_point(b, topo, rows[crease], topo.edges[crease], hard, w[crease], corner)

    # smooth (and partly creased) interior edges
    inner = chosen(np.flatnonzero(w < 1.0))
    keep = 1.0 - w[inner]
    h0, h1 = topo.edge_corners[inner, 0], topo.edge_corners[inner, 1]
    extra = _extraordinary(topo, hard, corner)
    x0, x1 = extra[cv[h0]], extra[cv[h1]]
    regular = ~(x0 | x1)
    r = rows[inner[regular]]
    for h in (h0[regular], h1[regular]):
        b.add(r, cv[h], 0.5 * keep[regular])
        b.add(r, cv[topo.corner_prev[h]], 0.125 * keep[regular])
        _add_wings(b, topo, r, h, hard, keep[regular])
    both = x0 & x1
    for x, hh in ((x0, h0), (x1, h1)):
        scale = np.where(both[x], 0.5, 1.0) * keep[x]
        _add_extraordinary(b, topo, rows[inner[x]], hh[x], scale)
    # applied: laid out for threads now (the small table of a ButterflyMask is sorted by
    # row instead: stencils.FewRows)
    return b.build(blocks=edges is None)


class ButterflyMask(TablelessMap):
    """The Butterfly map of a level without creases, applied without a table.

    The old vertices stay (identity rows).  An interior edge ``(a, b)`` with
    no extraordinary end takes the 8-point stencil, which :meth:`apply` forms
    from sums over the mesh instead of gathering its 8 points: with ``S(e)``
    the sum of the two vertices across edge ``e`` (for a boundary edge, of
    its own two ends) and ``T(f)`` the sum of ``S`` over the three edges of
    triangle ``f``, the four wings of ``(a, b)`` add up to ``T(f_0) + T(f_1)
    - 2 S(a, b) - 2 (a + b)`` over its two triangles, so the stencil is::

        5/8 (a + b) + 1/4 S(a, b) - 1/16 (T(f_0) + T(f_1))

    A wing across a boundary edge ``(p, q)`` of triangle ``(p, q, r)`` comes
    out as ``S(p, q) - r = p + q - r``: the reflected wing of the module's
    boundary rule.  Boundary edges (the 4-point rule) and edges with an
    extraordinary end (the one-ring stencil) are few after the first level:
    the boundary edges keep a small table (:func:`level_table` of those edges
    only), and the edges at extraordinary vertices their rings
    (:class:`ExtraordinaryEdges`).

    That is the map of the whole table (8 entries per regular edge point; on
    Spot at 375k faces out, 1.17M entries, 28 MB, of which the edges at
    extraordinary vertices are 133k) without building it.  The values
    agree with the table's to rounding and are the same whatever the thread
    count; the whole table is built on first read of its entries
    (:class:`.stencils.TablelessMap`).

    Parameters
    ----------
    topo : Topology
        Triangles, without creases.

    Raises
    ------
    SubdivisionError
        If the faces around an extraordinary vertex do not form a single fan.
    """

    def __init__(self, topo):
        v, e = topo.n_verts, topo.n_edges
        self.n_rows, self.n_cols = v + e, v
        self._work = 8 * e
        self._topo = topo
        boundary = topo.boundary_edge
        extra = _extraordinary(topo, boundary, np.zeros(v, dtype=bool))
        ends = topo.edges
        special = boundary | extra[ends[:, 0]] | extra[ends[:, 1]]
        # the boundary edges' 4-point rule as a small table, the extraordinary ends without
        self._set_rest(level_table(topo, edges=boundary), ExtraordinaryEdges(topo, extra))
        self._special = np.flatnonzero(special)
        self._boundary = np.flatnonzero(boundary)
        self._ends = ends
        # a boundary edge has one side: its S is its ends' sum, its row special
        self._across = both_sides(topo.edge_opposite_verts())
        # triangles are stored face after face: corner c is in face c // 3 (-1 stays -1)
        self._faces = both_sides(topo.edge_corners // 3)
        self._corner_edge = topo.corner_edge

    def _whole_table(self):
        return level_table(self._topo)

    def _column(self, x, out):
        v = self.n_cols
        out[:v] = x
        # the edge points are summed in place, one work array of one edge or face value
        # each at a time (one set per thread): first S, then its sum T over each face
        points = out[v:]
        ends = self._ends
        o0, o1 = self._across
        points[:] = x[o0]
        points += x[o1]
        boundary = self._boundary
        points[boundary] = x[ends[boundary, 0]] + x[ends[boundary, 1]]
        ce = self._corner_edge
        per_face = points[ce[0::3]]
        per_face += points[ce[1::3]]
        per_face += points[ce[2::3]]
        per_face *= 1.0 / 16.0
        points *= 0.25
        for faces in self._faces:
            points -= per_face[faces]
        del per_face
        for end in (ends[:, 0], ends[:, 1]):
            near = x[end]
            near *= 0.625
            points += near
            del near
        points[self._special] = 0.0  # the rows apply adds: the small table's, the rings'
