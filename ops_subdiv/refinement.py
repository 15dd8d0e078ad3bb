"""The connectivity of one refinement step, shared by the schemes.

Two splits cover the three schemes:

* :func:`triangle_split` (Loop, modified Butterfly): every triangle becomes
  four; a new vertex sits on every edge.  :func:`require_triangles` is the
  check those schemes need first.
* :func:`quad_split` (Catmull-Clark): every n-gon becomes n quads; a new
  vertex sits on every edge and in every face.

Numbering of the refined vertices: the ``V`` old vertices first, then one
per edge in the order of :attr:`Topology.edges`, then (quad split) one per
face.  Each split also derives the child's connectivity from the parent's
(no sorting), and offers the *linear* stencil of the same connectivity (old
vertices stay, edge vertices at midpoints, face vertices at centroids), used
for ``geometry='FLAT'`` (paper Fig. 8) and for linear blend weights (§4.2),
and the corner stencil that carries face-varying data (UV maps) linearly to
the child corners.
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import SubdivisionError, first_indices
from .stencils import StencilBuilder, StencilTable, kept
from .topology import COUNT, INDEX, LEVEL_INDEX, Topology


@dataclass
class Refinement:
    """One subdivision level: the child mesh and the maps onto it.

    Attributes
    ----------
    parent : Topology
        The mesh that was refined.
    topology : Topology
        The child mesh's connectivity, derived from the parent's without
        sorting.
    face_parent : (F',) int or None
        The parent face of each child face; None where every parent face's
        children are numbered in a row, as many for each (the triangle split:
        4 f .. 4 f + 3), which needs no array.
    split : {'TRIANGLES', 'QUADS'}
        Which split made the child.
    stencil : StencilTable, TablelessMap or None
        Child vertices from parent vertices by the scheme's masks (filled
        in by the scheme module): a table, or for a level without creases
        (every scheme's) the same map applied without one
        (:class:`.stencils.TablelessMap`).
    new_irregular : (V',) bool
        Child vertices created by this step that are extraordinary (the
        face points of non-quad faces in Catmull-Clark).

    The linear vertex table and the corner table are built on first use
    (:attr:`linear`, :attr:`corners`), since many runs need neither.
    """

    parent: Topology
    topology: Topology
    face_parent: np.ndarray
    split: str
    stencil: StencilTable = None
    new_irregular: np.ndarray = None

    @property
    def n_verts(self):
        """int: vertices of the child mesh."""
        return self.topology.n_verts

    @property
    def corner_verts(self):
        """(C',) int: the child mesh's ``corner_verts``."""
        return self.topology.corner_verts

    @property
    def face_offsets(self):
        """(F' + 1,) int: the child mesh's ``face_offsets``."""
        return self.topology.face_offsets

    @cached_property
    def linear(self):
        """StencilTable: child vertices by linear interpolation on the parent
        faces (old vertices stay, edge points at midpoints, face points at
        centroids)."""
        return _linear_table(self.parent, self.split == "QUADS")

    def carry_corners(self, values):
        """Per-corner values of the parent carried to the child corners (linear).

        Uniform triangle and quad parents use the split's formulas directly;
        other polygons go through :attr:`corners`.

        Parameters
        ----------
        values : (C,) or (C, k) array

        Returns
        -------
        (C',) or (C', k) float64
        """
        v = np.asarray(values, dtype=np.float64)
        topo = self.parent
        size = uniform_face_size(topo)
        if size is None:
            return self.corners.apply(v)
        here, nxt, prev = v, v[topo.corner_next], v[topo.corner_prev]
        if self.split == "QUADS":
            centre = v.reshape((-1, size) + v.shape[1:]).mean(axis=1)[topo.corner_face]
            out = np.stack([here, 0.5 * (here + nxt), centre, 0.5 * (prev + here)], axis=1)
            return out.reshape((-1,) + v.shape[1:])
        mid_next, mid_prev = 0.5 * (here + nxt), 0.5 * (prev + here)
        tri = np.stack([here, mid_next, mid_prev], axis=1).reshape((-1, 3, 3) + v.shape[1:])
        centre = mid_next.reshape((-1, 1, 3) + v.shape[1:])
        return np.concatenate([tri, centre], axis=1).reshape((-1,) + v.shape[1:])

    @cached_property
    def corners(self):
        """StencilTable: child corners from parent corners, linear inside each
        parent face (for face-varying data such as UV maps)."""
        return (_quad_corner_table if self.split == "QUADS" else _triangle_corner_table)(
            self.parent)


def require_triangles(topo, label):
    """Raise :class:`SubdivisionError` unless every face is a triangle.

    Parameters
    ----------
    topo : Topology
    label : str
        The scheme's name in the message (:attr:`.schemes.Scheme.label`).

    Raises
    ------
    SubdivisionError
        If a face has more than three corners.
    """
    bad = topo.face_sizes != 3
    if bad.any():
        raise SubdivisionError(
            f"{label} subdivision needs triangles: {int(bad.sum())} of "
            f"{topo.n_faces} faces have more corners (faces {first_indices(bad)}); "
            "triangulate the mesh first")


def uniform_face_size(topo):
    """The face size when every face has it and it is 3 or 4, else None.

    Parameters
    ----------
    topo : Topology

    Returns
    -------
    int or None
    """
    if topo.uniform_size is not None:  # a refined level: known without its face sizes
        return topo.uniform_size if topo.n_faces and topo.uniform_size in (3, 4) else None
    sizes = topo.face_sizes
    if sizes.size and sizes[0] in (3, 4) and np.all(sizes == sizes[0]):
        return int(sizes[0])
    return None


def face_corner_pairs(topo, first=0, skip_end=0):
    """Pairs of corners (c, d) in the same face, by offset around the face.

    ``d`` is the corner ``k`` steps after ``c`` (``k = 0`` is ``c`` itself,
    ``k = 1`` its next corner, ``k = m - 1`` its previous one in a face of
    ``m`` corners) for ``k`` from ``first`` to ``m - 1 - skip_end``.

    Parameters
    ----------
    topo : Topology
    first, skip_end : int
        E.g. ``(0, 0)``: every corner of the face; ``(2, 0)``: all but the
        half-edge's own two ends; ``(2, 1)``: the corners not next to ``c``.

    Returns
    -------
    c, d : (sum over corners of m - first - skip_end,) int
    size : same shape, int
        The size ``m`` of the face the pair lies in.
    """
    m = uniform_face_size(topo)
    if m is not None:  # every face has m corners: the pairs follow a fixed pattern
        steps = np.arange(first, m - skip_end, dtype=INDEX)
        c = np.repeat(np.arange(topo.n_corners, dtype=INDEX), steps.size)
        within = (np.arange(m, dtype=INDEX)[:, None] + steps) % m  # (m, k): d's place in the face
        d = (np.arange(0, topo.n_corners, m, dtype=INDEX)[:, None, None] + within).ravel()
        return c, d, np.full(c.size, m, dtype=INDEX)
    sizes = topo.face_sizes[topo.corner_face]
    count = sizes - first - skip_end
    start = topo.face_offsets[topo.corner_face]
    c = np.repeat(np.arange(topo.n_corners, dtype=INDEX), count)
    block = np.repeat(np.cumsum(count) - count, count)
    k = first + np.arange(c.size, dtype=INDEX) - block
    m = sizes[c]
    d = start[c] + (c - start[c] + k) % m
    return c, d, m


def _half(topo, edge, vert, end=False):
    """Child edge index of the half of parent ``edge`` that ends at ``vert``.

    Parent edge ``e`` = (a, b) splits into child edges ``2e`` = (a, mid) and
    ``2e + 1`` = (b, mid).  A degenerate edge (a, a) has both halves at a:
    the half a half-edge leaves by is ``2e``, the one it ends by (``end``)
    ``2e + 1``.
    """
    other = vert != topo.edges[edge, 0]
    if end:
        other |= topo.edges[edge, 0] == topo.edges[edge, 1]
    return 2 * edge + other


def _halves(topo):
    """The 2E child edges of the split parent edges, as sorted pairs."""
    mid = topo.n_verts + np.arange(topo.n_edges, dtype=LEVEL_INDEX)
    halves = np.empty((topo.n_edges, 2, 2), dtype=LEVEL_INDEX)
    halves[:, :, 0] = topo.edges
    halves[:, :, 1] = mid[:, None]
    return halves.reshape(-1, 2)


def _half_edge_corners(topo, start_child, end_child):
    """Child corners on the split parent edges.

    Each parent half-edge ``h`` (a -> b) becomes two child half-edges: from a
    to the midpoint (child corner ``start_child[h]``) and from the midpoint
    to b (child corner ``end_child[h]``).  The halves of an edge without a
    twin (boundary or non-manifold) keep only its first half-edge's corners,
    and no twin either.

    Returns
    -------
    (2E, 2) int
        The child corners of every half, -1 where a half has no twin.
    """
    h = np.arange(topo.n_corners, dtype=INDEX)
    e = topo.corner_edge
    ec = topo.edge_corners
    col = (h != ec[e, 0]).astype(INDEX)
    stored = (h == ec[e, 0]) | (h == ec[e, 1])
    h, e, col = kept(stored, h, e, col)
    start_child, end_child = kept(stored, start_child, end_child)
    out = np.full((2 * topo.n_edges, 2), -1, dtype=LEVEL_INDEX)
    out[_half(topo, e, topo.corner_verts[h]), col] = start_child
    out[_half(topo, e, topo.corner_verts[topo.corner_next[h]], end=True), col] = end_child
    return out


def _child_boundary_edges(topo):
    """Which edges of the split mesh have no twin: the two halves of every parent
    edge without one (:func:`_half_edge_corners` gives them none), never an
    inner edge (one per parent corner, inside a parent face)."""
    return np.concatenate([np.repeat(topo.boundary_edge, 2),
                           np.zeros(topo.n_corners, dtype=bool)])


def _linear_table(topo, with_face_points):
    v, e = topo.n_verts, topo.n_edges
    n_rows = v + e + (topo.n_faces if with_face_points else 0)
    b = StencilBuilder(n_rows, v)
    b.add(np.arange(v), np.arange(v), 1.0)
    rows = v + np.arange(e, dtype=INDEX)
    b.add(rows, topo.edges[:, 0], 0.5)
    b.add(rows, topo.edges[:, 1], 0.5)
    if with_face_points:
        b.add(v + e + topo.corner_face, topo.corner_verts,
              1.0 / topo.face_sizes[topo.corner_face])
    return b.build()


def _triangle_corner_table(topo):
    f = topo.n_faces
    prev, nxt = topo.corner_prev, topo.corner_next
    c = np.arange(topo.n_corners, dtype=INDEX).reshape(f, 3)
    rows = np.arange(f * 12, dtype=INDEX).reshape(f, 4, 3)
    b = StencilBuilder(4 * topo.n_corners, topo.n_corners)
    b.add(rows[:, :3, 0], c, 1.0)
    for r, (p, q) in ((rows[:, :3, 1], (c, nxt[c])), (rows[:, :3, 2], (prev[c], c)),
                      (rows[:, 3, :], (c, nxt[c]))):
        b.add(r, p, 0.5)
        b.add(r, q, 0.5)
    return b.build()


def _quad_corner_table(topo):
    n = topo.n_corners
    c = np.arange(n, dtype=INDEX)
    rows = np.arange(4 * n, dtype=INDEX).reshape(n, 4)
    b = StencilBuilder(4 * n, n)
    b.add(rows[:, 0], c, 1.0)
    b.add(rows[:, 1], c, 0.5)
    b.add(rows[:, 1], topo.corner_next, 0.5)
    pc, pd, size = face_corner_pairs(topo)
    b.add(rows[pc, 2], pd, 1.0 / size)
    b.add(rows[:, 3], topo.corner_prev, 0.5)
    b.add(rows[:, 3], c, 0.5)
    return b.build()


def triangle_split(topo):
    """Split every triangle into four (Loop and Butterfly connectivity).

    ::

              v2                      child faces of triangle (v0, v1, v2)
             /  \\                     (v0, e01, e20), (v1, e12, e01),
          e20 -- e12                  (v2, e20, e12), (e01, e12, e20)
           / \\  / \\
         v0 - e01 - v1

    Parameters
    ----------
    topo : Topology
        A triangle mesh.

    Returns
    -------
    Refinement
        With ``stencil`` unset.
    """
    v, f = topo.n_verts, topo.n_faces
    ce, prev, nxt = topo.corner_edge, topo.corner_prev, topo.corner_next
    c = np.arange(topo.n_corners, dtype=INDEX).reshape(f, 3)
    # per-corner arrays seen per triangle (views, not gathers)
    verts3, edge3 = topo.corner_verts.reshape(f, 3), ce.reshape(f, 3)
    prev_edge3 = ce[prev].reshape(f, 3)

    child = np.empty((f, 4, 3), dtype=LEVEL_INDEX)
    child[:, :3, 0] = verts3
    child[:, :3, 1] = v + edge3
    child[:, :3, 2] = v + prev_edge3
    child[:, 3, :] = child[:, :3, 1]

    cverts = child.ravel()
    e2 = 2 * topo.n_edges
    cedge = np.empty((f, 4, 3), dtype=LEVEL_INDEX)
    cedge[:, :3, 0] = _half(topo, edge3, verts3)
    cedge[:, :3, 1] = e2 + c
    cedge[:, :3, 2] = _half(topo, prev_edge3, verts3, end=True)
    cedge[:, 3, :] = e2 + nxt.reshape(f, 3)
    # inner edge 2E + c joins the midpoints of c's two edges
    inner = np.empty((topo.n_corners, 2), dtype=LEVEL_INDEX)
    np.minimum(ce[prev], ce, out=inner[:, 0])
    np.maximum(ce[prev], ce, out=inner[:, 1])
    inner += v

    # each holds only the parent, which the plan keeps anyway
    def efc():
        return topo.edge_face_count

    derive = dict(
        valence=lambda: np.concatenate([topo.valence, 2 + 2 * efc()], dtype=COUNT),
        vert_face_count=lambda: np.concatenate([topo.vert_face_count, 3 * efc()], dtype=COUNT),
        boundary_vert=lambda: np.concatenate([topo.boundary_vert, topo.boundary_edge]),
        edge_face_count=lambda: np.concatenate(
            [np.repeat(efc(), 2), np.full(topo.n_corners, 2, dtype=COUNT)], dtype=COUNT),
        boundary_edge=lambda: _child_boundary_edges(topo))

    def derive_corners():
        allc = np.arange(topo.n_corners, dtype=INDEX)
        in_face = allc + allc // 3  # child face of corner c's corner triangle
        prev, nxt = topo.corner_prev, topo.corner_next
        inner_corners = np.stack([3 * in_face + 1,
                                  3 * (4 * (allc // 3) + 3) + (prev - 3 * (allc // 3))], axis=1)
        return np.concatenate([_half_edge_corners(topo, 3 * in_face, 3 * (nxt + nxt // 3) + 2),
                               inner_corners], dtype=LEVEL_INDEX)

    child_topo = Topology.from_parts(
        n_verts=v + topo.n_edges, corner_verts=cverts, face_size=3,
        edges=np.concatenate([_halves(topo), inner]), corner_edge=cedge.ravel(), derive=derive,
        derive_corners=derive_corners)

    return Refinement(
        parent=topo,
        topology=child_topo,
        face_parent=None,  # face f's children are 4 f .. 4 f + 3
        split="TRIANGLES",
        new_irregular=np.zeros(v + topo.n_edges, dtype=bool),
    )


def quad_split(topo):
    """Split every n-gon into n quads (Catmull-Clark connectivity).

    ::

         v3 ------ e23 ------ v2      corner c of face f at vertex v gives the
          |         |          |      quad (v, e(c -> next), f, e(prev -> c));
         e30 ------ f ------- e12     child faces are numbered like the parent
          |         |          |      corners
         v0 ------ e01 ------ v1

    Parameters
    ----------
    topo : Topology

    Returns
    -------
    Refinement
        With ``stencil`` unset; ``new_irregular`` marks the face points of
        non-quad faces.
    """
    v, e, f, n = topo.n_verts, topo.n_edges, topo.n_faces, topo.n_corners
    ce, prev = topo.corner_edge, topo.corner_prev
    c = np.arange(n, dtype=INDEX)

    child = np.empty((n, 4), dtype=LEVEL_INDEX)
    child[:, 0] = topo.corner_verts
    child[:, 1] = v + ce
    child[:, 2] = v + e + topo.corner_face
    child[:, 3] = v + ce[prev]

    irregular = np.zeros(v + e + f, dtype=bool)
    irregular[v + e:] = topo.face_sizes != 4

    cedge = np.empty((n, 4), dtype=LEVEL_INDEX)
    cedge[:, 0] = _half(topo, ce, topo.corner_verts)
    cedge[:, 1] = 2 * e + c
    cedge[:, 2] = 2 * e + prev
    cedge[:, 3] = _half(topo, ce[prev], topo.corner_verts, end=True)
    # inner edge 2E + c joins the face point to the midpoint of c's edge
    inner = np.empty((n, 2), dtype=LEVEL_INDEX)
    inner[:, 0] = v + ce
    inner[:, 1] = v + e + topo.corner_face

    # each holds only the parent, which the plan keeps anyway
    def efc():
        return topo.edge_face_count

    derive = dict(
        valence=lambda: np.concatenate([topo.valence, 2 + efc(), topo.face_sizes], dtype=COUNT),
        vert_face_count=lambda: np.concatenate([topo.vert_face_count, 2 * efc(), topo.face_sizes],
                                               dtype=COUNT),
        boundary_vert=lambda: np.concatenate([topo.boundary_vert, topo.boundary_edge,
                                              np.zeros(f, dtype=bool)]),
        edge_face_count=lambda: np.concatenate([np.repeat(efc(), 2), np.full(n, 2, dtype=COUNT)],
                                               dtype=COUNT),
        boundary_edge=lambda: _child_boundary_edges(topo))

    def derive_corners():
        c, nxt = np.arange(n, dtype=INDEX), topo.corner_next
        return np.concatenate([_half_edge_corners(topo, 4 * c, 4 * nxt + 3),
                               np.stack([4 * c + 1, 4 * nxt + 2], axis=1)], dtype=LEVEL_INDEX)

    child_topo = Topology.from_parts(
        n_verts=v + e + f, corner_verts=child.ravel(), face_size=4,
        edges=np.concatenate([_halves(topo), inner]), corner_edge=cedge.ravel(), derive=derive,
        derive_corners=derive_corners)
    return Refinement(
        parent=topo,
        topology=child_topo,
        # child faces are numbered like the parent corners: the parent's own corner faces
        face_parent=topo.corner_face.astype(LEVEL_INDEX, copy=False),
        split="QUADS",
        new_irregular=irregular,
    )
