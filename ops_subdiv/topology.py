"""Mesh connectivity from flat arrays in Blender's layout.

A polygon mesh is given the way Blender stores it: ``corner_verts`` (one vertex
index per face corner, faces one after another) and ``face_offsets`` (where each
face's corners start, plus the total number of corners at the end).  Everything
else -- edges, edge-face adjacency, boundaries, valences, the rotation around a
vertex -- is derived here with sorting and counting, never with a Python loop
over elements.

Half-edge convention: corner ``c`` stands for the directed edge from
``corner_verts[c]`` to ``corner_verts[corner_next[c]]`` inside its face.

Any polygon soup is accepted, as Blender's Subdivision Surface modifier (through
OpenSubdiv) accepts it: an edge is every distinct vertex pair (a degenerate pair
``(v, v)`` included), and an edge that is not *manifold* -- shared by more than
two faces, by two faces that run through it the same way, twice by one face, or
degenerate -- gets no twin, like a boundary edge.  The schemes refine both as
boundaries (infinitely sharp), and non-manifold vertices are made corners
(:func:`.creases.crease_sharpness`): OpenSubdiv's rules
(``Far::TopologyRefinerFactory``, ``Vtr::Level::completeTopologyFromFaceVertices``).
"""

from functools import cached_property

import numpy as np

from .errors import SubdivisionError, first_indices

INDEX = np.int64

#: Blender's index dtype (corners, faces, edges and corner edges of a mesh)
WRITTEN_INDEX = np.int32

#: the index dtype of every refined level (its corners, edges, faces and what is
#: derived from them): Blender's, half the bytes of :data:`INDEX`.  A level has at
#: most as many elements as the finest, which Blender holds, so every index fits;
#: and the output writes the finest level's arrays as they are, with no converted
#: copies.  numpy widens int32 indices inside each gather, a small part of its time
LEVEL_INDEX = WRITTEN_INDEX

#: the dtype of every level's per-vertex and per-edge counts (valences, face counts):
#: half of an index's bytes, and any count a mesh Blender can hold fits
COUNT = np.int32


def both_sides(pairs):
    """The two columns of a per-edge pair, a missing second side filled by the first.

    Parameters
    ----------
    pairs : (E, 2) int
        Something of each side of every edge (its corners, faces, opposite
        vertices), -1 for the second side of an edge that has none (a boundary).

    Returns
    -------
    first, second : (E,) int
        Contiguous; ``second`` is ``first`` where the edge has no second side,
        so a gather through it is valid everywhere (the tableless maps overwrite
        or fold away those rows).
    """
    return (np.ascontiguousarray(pairs[:, 0]),
            np.where(pairs[:, 1] >= 0, pairs[:, 1], pairs[:, 0]))


def group_sorted(keys):
    """Group equal integer keys by sorting (the idea of trimesh's ``group_rows``).

    Parameters
    ----------
    keys : (n,) int

    Returns
    -------
    order : (n,) int
        A stable sort of ``keys``.
    starts : (g,) int
        Where each group of equal keys starts in ``keys[order]``.
    group : (n,) int
        The group of every key, in the original order.
    """
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    first = np.empty(sorted_keys.size, dtype=bool)
    first[:1] = True
    first[1:] = sorted_keys[1:] != sorted_keys[:-1]
    group = np.empty(keys.size, dtype=INDEX)
    group[order] = np.cumsum(first) - 1
    return order, np.flatnonzero(first), group


def corner_fans(corner_verts, corner_next, corner_twin, cut=None):
    """The fan of every corner: corners at one vertex joined through twinned edges.

    Corner ``c`` (at ``v``) and the corner at ``v`` after its twin half-edge
    share an edge; the fans are found by propagating the smallest corner
    index through these links (with pointer jumping), all vectorized.

    Parameters
    ----------
    corner_verts, corner_next, corner_twin : (C,) int
        As :class:`Topology` has them (``corner_twin`` -1 where there is no twin).
    cut : (C,) bool, optional
        Half-edges (by their first corner) that separate fans even where the
        edge has a twin; an edge is cut if either of its half-edges is marked.

    Returns
    -------
    (C,) int
        Every corner's fan, named by the fan's smallest corner: corners at
        the same vertex with the same value lie in one fan.
    """
    twin = corner_twin
    if cut is not None:
        joined = twin >= 0
        blocked = joined & (cut | cut[np.where(joined, twin, 0)])
        twin = np.where(blocked, -1, twin)
    c = np.flatnonzero(twin >= 0)
    return smallest_linked(corner_verts.size, c, corner_next[twin[c]])


def smallest_linked(n, a, b):
    """Connected groups of ``n`` items linked in pairs ``(a[k], b[k])``.

    The smallest item is propagated along the links, with pointer jumping,
    until nothing changes (all vectorized).

    Returns
    -------
    (n,) int
        Every item's group, named by the group's smallest item.
    """
    label = np.arange(n, dtype=INDEX)
    if len(a) == 0:
        return label
    while True:
        before = label.copy()
        np.minimum.at(label, a, label[b])
        np.minimum.at(label, b, label[a])
        label = label[label]
        if np.array_equal(label, before):
            return label


def several_fans(n_verts, corner_verts, fan):
    """(V,) bool: vertices whose corners lie in more than one fan."""
    smallest = np.full(n_verts, corner_verts.size, dtype=INDEX)
    np.minimum.at(smallest, corner_verts, fan)
    out = np.zeros(n_verts, dtype=bool)
    out[corner_verts[smallest[corner_verts] != fan]] = True
    return out


def check_arrays(n_verts, corner_verts, face_offsets):
    """Raise :class:`SubdivisionError` unless the arrays describe polygons at all."""
    cv, fo = np.asarray(corner_verts), np.asarray(face_offsets)
    if cv.ndim != 1 or fo.ndim != 1 or fo.size < 1:
        raise SubdivisionError(
            "corner_verts and face_offsets must be 1-D arrays "
            f"(got shapes {cv.shape} and {fo.shape})")
    if fo[0] != 0 or fo[-1] != cv.size or np.any(np.diff(fo) < 0):
        raise SubdivisionError(
            "face_offsets must rise from 0 to the number of corners "
            f"({cv.size}); got {int(fo[0])} ... {int(fo[-1])}")
    if cv.size and (cv.min() < 0 or cv.max() >= n_verts):
        bad = (cv < 0) | (cv >= n_verts)
        raise SubdivisionError(
            f"{int(bad.sum())} corner(s) name a vertex outside 0..{n_verts - 1} "
            f"(corners {first_indices(bad)})")


class Topology:
    """Connectivity of a polygon mesh.

    Parameters
    ----------
    n_verts : int
        Number of vertices; vertices used by no face are allowed (loose).
    corner_verts : (C,) int array
        Vertex index of each face corner.
    face_offsets : (F + 1,) int array
        ``face_offsets[f]`` is the first corner of face ``f``;
        ``face_offsets[-1] == C``.
    edge_groups : tuple, optional
        :func:`group_sorted` of the edge keys ``min * max(n_verts, 1) + max``
        of every corner's half-edge, when the caller has it already (the
        clean-up does): the sort is not done twice.

    Attributes
    ----------
    face_sizes : (F,) int
    corner_face : (C,) int
        Face of each corner.
    corner_next, corner_prev : (C,) int
        Next / previous corner in the same face.
    edges : (E, 2) int
        Unique undirected edges, each row sorted (``edges[:, 0] <= edges[:, 1]``;
        equal for a degenerate edge, the pair of a face's repeated corner);
        rows are in lexicographic order for a mesh built from arrays, in the
        refinement's own order for a refined level (:meth:`from_parts`).
    corner_edge : (C,) int
        Edge of the half-edge that starts at each corner.
    edge_face_count : (E,) int
        Number of half-edges (face corners) on each edge: 1 on a boundary, 2
        inside, more on a non-manifold edge.
    edge_corners : (E, 2) int
        The half-edges (corners) of each edge; the second is -1 where the
        edge has no twin (a boundary or a non-manifold edge).
    corner_twin : (C,) int
        The opposite half-edge in the neighbouring face, -1 where there is none.
    boundary_edge : (E,) bool
        Edges without a twin: boundary edges and non-manifold edges, both
        refined as boundaries (infinitely sharp).
    nonmanifold_edge : (E,) bool
        Edges shared by more than two faces, by two faces that run through
        them the same way, twice by one face, or degenerate.
    nonmanifold_vert : (V,) bool
        Vertices on a non-manifold edge, used twice by one face, or where
        several fans of faces meet (computed on first use, as are
        :attr:`repeating_face` and :attr:`sorted_face_rows`).
    boundary_vert : (V,) bool
        Vertices on an edge without a twin.
    valence : (V,) int
        Number of edges at each vertex (a degenerate edge counts twice).
    vert_face_count : (V,) int
        Number of face corners at each vertex.

    Raises
    ------
    SubdivisionError
        On malformed arrays and faces with fewer than 3 corners.
    """

    #: the index dtype of what is derived on first use (a refined level's: LEVEL_INDEX)
    _index = INDEX
    #: the size of every face where a refined level says so (else None: see
    #: :func:`.refinement.uniform_face_size`)
    uniform_size = None

    def __init__(self, n_verts, corner_verts, face_offsets, edge_groups=None):
        self.n_verts = int(n_verts)
        self.corner_verts = np.ascontiguousarray(corner_verts, dtype=INDEX)
        self.face_offsets = np.ascontiguousarray(face_offsets, dtype=INDEX)
        self._check_arrays()
        self.face_sizes = np.diff(self.face_offsets)
        self.n_faces = self.face_sizes.size
        self.n_corners = self.corner_verts.size
        self._build_corner_links()
        self._build_edges(edge_groups)
        self._build_vertex_counts()

    # -- construction -----------------------------------------------------
    def _check_arrays(self):
        check_arrays(self.n_verts, self.corner_verts, self.face_offsets)
        small = np.diff(self.face_offsets) < 3
        if small.any():
            raise SubdivisionError(
                f"{int(small.sum())} face(s) have fewer than 3 corners "
                f"(faces {first_indices(small)})")

    def _build_corner_links(self):
        self.corner_face = np.repeat(np.arange(self.n_faces, dtype=INDEX), self.face_sizes)
        self.corner_next, self.corner_prev = self._corner_links()

    def _corner_links(self):
        """Next and previous corner of every corner inside its face."""
        fo, n = self.face_offsets, self.n_corners
        nxt = np.arange(1, n + 1, dtype=self._index)
        nxt[fo[1:] - 1] = fo[:-1]
        prv = np.arange(-1, n - 1, dtype=self._index)
        prv[fo[:-1]] = fo[1:] - 1
        return nxt, prv

    def _build_edges(self, groups=None):
        a = self.corner_verts
        b = a[self.corner_next]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        if groups is None:
            groups = group_sorted(lo * max(self.n_verts, 1) + hi)
        order, starts, corner_edge = groups
        count = np.diff(np.append(starts, order.size))
        first = order[starts]
        edges = np.stack([lo[first], hi[first]], axis=1)
        # a manifold edge: two half-edges running opposite ways in two faces
        second = order[np.minimum(starts + 1, order.size - 1)]
        face = self.corner_face
        twinned = ((count == 2) & (a[first] == b[second]) & (face[first] != face[second])
                   & (edges[:, 0] != edges[:, 1]))
        edge_corners = np.full((edges.shape[0], 2), -1, dtype=INDEX)
        edge_corners[:, 0] = first
        edge_corners[twinned, 1] = second[twinned]
        c0, c1 = first[twinned], second[twinned]
        twin = np.full(self.n_corners, -1, dtype=INDEX)
        twin[c0], twin[c1] = c1, c0

        self.edges = edges
        self.corner_edge = corner_edge
        self.edge_face_count = count.astype(COUNT)
        self.edge_corners = edge_corners
        self.corner_twin = twin
        self.boundary_edge = ~twinned
        self.nonmanifold_edge = ~twinned & ((count > 1) | (edges[:, 0] == edges[:, 1]))

    def _build_vertex_counts(self):
        v = self.n_verts
        self.valence = np.bincount(self.edges.ravel(), minlength=v).astype(COUNT)
        self.vert_face_count = np.bincount(self.corner_verts, minlength=v).astype(COUNT)
        self.boundary_vert = np.bincount(self.edges[self.boundary_edge].ravel(),
                                         minlength=v) > 0

    @classmethod
    def from_parts(cls, n_verts, corner_verts, face_size, edges, corner_edge, derive,
                   derive_corners):
        """A topology whose edges are already known (a refined level).

        No sorting and no checks: the caller guarantees a consistent mesh
        whose faces all have ``face_size`` corners.  Edge rows are sorted
        pairs but need not be in lexicographic order (nor unique: the halves
        of a degenerate edge join the same two vertices).

        ``derive`` maps each of ``valence``, ``vert_face_count``,
        ``boundary_vert``, ``edge_face_count`` and ``boundary_edge`` to a
        function that makes it, and ``derive_corners()`` makes the
        ``edge_corners``; each is called on first use of what it gives: a
        level that is refined further needs them all, the finest level only
        what its limit masks read (the face counts and the boundary edges:
        not the valences nor the edge face counts, 6 MB at 500k faces) and
        the corners only for what walks its edges (twins: UV smoothing, the
        tangent masks), as one array of two corners per edge is as large as
        the edges.
        """
        self = cls.__new__(cls)
        self.n_verts = int(n_verts)
        self.corner_verts = corner_verts
        n = corner_verts.size
        self.n_corners, self.n_faces = n, n // face_size
        self.face_offsets = np.arange(0, n + 1, face_size, dtype=LEVEL_INDEX)
        self.edges, self.corner_edge = edges, corner_edge
        self._index = LEVEL_INDEX  # of what is derived on first use
        self.uniform_size = int(face_size)  # no (F,) array of face sizes needed to know it
        self._derive, self._derive_corners = derive, derive_corners
        # the per-corner links, twins and edge flags are computed on first use too
        return self

    def _derived(self, name):
        return self._derive.pop(name)()  # let go of what the function holds

    @cached_property
    def edge_corners(self):
        out = self._derive_corners().astype(self._index, copy=False)
        self._derive_corners = None
        return out

    @cached_property
    def valence(self):
        return self._derived("valence")

    @cached_property
    def vert_face_count(self):
        return self._derived("vert_face_count")

    @cached_property
    def edge_face_count(self):
        return self._derived("edge_face_count")

    @cached_property
    def boundary_vert(self):
        return self._derived("boundary_vert")

    @cached_property
    def face_sizes(self):
        return np.diff(self.face_offsets)

    @cached_property
    def corner_face(self):
        return np.repeat(np.arange(self.n_faces, dtype=self._index), self.face_sizes)

    @cached_property
    def _links(self):
        return self._corner_links()

    @cached_property
    def corner_next(self):
        return self._links[0]

    @cached_property
    def corner_prev(self):
        return self._links[1]

    @cached_property
    def boundary_edge(self):
        return self._derived("boundary_edge")  # a refined level's (the others set it when built)

    @cached_property
    def corner_twin(self):
        ec = self.edge_corners
        twin = np.full(self.n_corners, -1, dtype=self._index)
        inner = ec[:, 1] >= 0
        twin[ec[inner, 0]] = ec[inner, 1]
        twin[ec[inner, 1]] = ec[inner, 0]
        return twin

    @cached_property
    def nonmanifold_edge(self):
        return ((self.edge_corners[:, 1] < 0)
                & ((self.edge_face_count > 1) | (self.edges[:, 0] == self.edges[:, 1])))

    @cached_property
    def nonmanifold_vert(self):
        cv = self.corner_verts
        out = several_fans(self.n_verts, cv, corner_fans(cv, self.corner_next, self.corner_twin))
        out[self.edges[self.nonmanifold_edge].ravel()] = True
        # a vertex used twice by one face (a figure-eight polygon)
        faces = np.flatnonzero(self.repeating_face)
        if faces.size:
            in_face = np.repeat(self.repeating_face, self.face_sizes)
            order, starts, _ = group_sorted(self.corner_face[in_face] * max(self.n_verts, 1)
                                            + cv[in_face])
            twice = np.diff(np.append(starts, order.size)) > 1
            out[cv[in_face][order[starts[twice]]]] = True
        return out

    @cached_property
    def sorted_face_rows(self):
        """The faces of each size with their vertices sorted.

        Returns
        -------
        list of (faces (k,) int, rows (k, m) int)
            One entry per face size ``m``.
        """
        out = []
        for m in np.unique(self.face_sizes):
            faces = np.flatnonzero(self.face_sizes == m)
            rows = np.sort(self.corner_verts[self.face_offsets[faces][:, None] + np.arange(m)],
                           axis=1)
            out.append((faces, rows))
        return out

    @cached_property
    def repeating_face(self):
        """(F,) bool: faces that use some vertex more than once."""
        out = np.zeros(self.n_faces, dtype=bool)
        for faces, rows in self.sorted_face_rows:
            out[faces] = np.any(rows[:, 1:] == rows[:, :-1], axis=1)
        return out

    # -- derived quantities -----------------------------------------------
    @property
    def n_edges(self):
        return self.edges.shape[0]

    def edge_opposite_verts(self):
        """The vertex across each edge in each of its triangles.

        Returns
        -------
        (E, 2) int
            For each edge, the vertex opposite it in each of its faces
            (triangles only; -1 where the edge has no second face).
        """
        ec = self.edge_corners
        opp = np.full(ec.shape, -1, dtype=self._index)
        has = ec >= 0
        opp[has] = self.corner_verts[self.corner_prev[ec[has]]]
        return opp

    def rotate(self, corners):
        """Turn half-edges around their start vertex by one face.

        For a corner ``c`` at vertex ``v`` this returns the corner at ``v`` in
        the face across the edge that enters ``v`` in ``c``'s face, or -1 where
        that edge is a boundary.  Repeating it visits the one-ring of ``v`` in
        order, which is what the Butterfly scheme needs.

        Parameters
        ----------
        corners : (k,) int

        Returns
        -------
        (k,) int
        """
        corners = np.asarray(corners, dtype=INDEX)
        out = np.full(corners.shape, -1, dtype=INDEX)
        ok = corners >= 0
        out[ok] = self.corner_twin[self.corner_prev[corners[ok]]]
        return out

    def find_edges(self, pairs, vertex_origin=None):
        """Which of the given vertex pairs each edge is (-1 for none).

        Parameters
        ----------
        pairs : (S, 2) int
            Vertex pairs, in the numbering that ``vertex_origin`` maps to.
        vertex_origin : (V,) int, optional
            The numbering of ``pairs`` for every vertex of this topology.

        Returns
        -------
        (E,) int
        """
        pairs = np.asarray(pairs, dtype=INDEX).reshape(-1, 2)
        origin = np.arange(self.n_verts, dtype=INDEX) if vertex_origin is None else vertex_origin
        a, b = origin[self.edges[:, 0]], origin[self.edges[:, 1]]
        n = int(max(origin.max(initial=0), pairs.max(initial=0))) + 1
        keys = np.minimum(a, b) * n + np.maximum(a, b)
        wanted = np.minimum(pairs[:, 0], pairs[:, 1]) * n + np.maximum(pairs[:, 0], pairs[:, 1])
        if wanted.size == 0:
            return np.full(self.n_edges, -1, dtype=INDEX)
        order = np.argsort(wanted, kind="stable")
        pos = np.clip(np.searchsorted(wanted[order], keys), 0, wanted.size - 1)
        return np.where(wanted[order][pos] == keys, order[pos], -1)
