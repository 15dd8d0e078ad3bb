"""Take any polygon soup as Blender's Subdivision Surface modifier takes it, and say what is odd.

Blender's modifier (OpenSubdiv) subdivides every face it is given, and so do
we: :func:`clean` only drops faces with fewer than three corners (they have
no area and Blender cannot store them).  Everything else is kept, connected,
and refined by OpenSubdiv's rules (see :mod:`.topology` and
:func:`.creases.nonmanifold_corners`):

* **non-manifold edges** (three or more faces, two faces that run through
  them the same way, i.e. opposite windings, or used twice by one face) are
  refined as infinitely sharp creases: their edge points are midpoints, and
  the surfaces on each side meet along them;
* **non-manifold vertices** (several fans of faces meeting at one vertex,
  "bowties", and the ends of non-manifold edges) stay in place as corners,
  except in the middle of a chain of edges shared by three or more sheets,
  which follows the crease;
* **back-to-back faces** (the same corners in the opposite order) are an
  ordinary closed, two-sided sheet; **duplicate faces** (the same corners in
  the same order) are joined by non-manifold edges;
* **repeated corners** (a quad written ``4 3 5 5``) make degenerate faces
  with a degenerate edge ``(5, 5)``, kept as Blender keeps them.

The warnings say what was found, so the user can repair the mesh if the
result is not what they expected.  :func:`cut_along` cuts a mesh along marked
edges (the sharp edges of the normal field, :mod:`.sharp`).
"""

from dataclasses import dataclass, field

import numpy as np

from .creases import nonmanifold_corners
from .errors import SubdivisionError, first_indices
from .topology import INDEX, Topology, check_arrays, corner_fans, group_sorted, smallest_linked


@dataclass
class Cleaned:
    """A mesh ready for the schemes, with its :class:`~ops_subdiv.topology.Topology`.

    Attributes
    ----------
    n_verts : int
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    topology : Topology
        Connectivity of these faces.
    vertex_origin : (V,) int or None
        The input vertex of every vertex; None (vertices are never copied:
        the field stays for the callers that map through it).
    corner_origin : (C,) int or None
        The input corner of every corner; None when no corner was removed.
    face_origin : (F,) int or None
        The input face of every face; None when no face was removed.
    warnings : list of str
        One sentence per kind of change or oddity found.
    """

    n_verts: int
    corner_verts: np.ndarray
    face_offsets: np.ndarray
    topology: Topology = None
    vertex_origin: np.ndarray = None
    corner_origin: np.ndarray = None
    face_origin: np.ndarray = None
    warnings: list = field(default_factory=list)


def _faces_of(face_offsets):
    sizes = np.diff(face_offsets)
    return sizes, np.repeat(np.arange(sizes.size, dtype=INDEX), sizes)


def _drop_faces(cv, fo, drop):
    """Remove whole faces.

    Returns the new corner_verts, face_offsets, and the kept corners and faces.
    """
    sizes, cf = _faces_of(fo)
    kept = np.flatnonzero(~drop[cf])
    new_fo = np.zeros(np.count_nonzero(~drop) + 1, dtype=INDEX)
    np.cumsum(sizes[~drop], out=new_fo[1:])
    return cv[kept], new_fo, kept, np.flatnonzero(~drop)


def _repeated_rows(rows, n):
    """Rows equal to an earlier row, for (k, m) integers in [0, n).

    Pairs of columns are packed into one int64 key while ``n * n`` fits,
    and the keys are sorted together (stable: the first of equal rows is
    the earliest), several times faster than ``np.unique(axis=0)``.

    Returns
    -------
    (k,) bool
    """
    m = rows.shape[1]
    step = 2 if n <= 2**31 else 1
    keys = [rows[:, j] * n + rows[:, j + 1] if step == 2 and j + 1 < m else rows[:, j]
            for j in range(0, m, step)]
    order = np.lexsort(keys[::-1])  # the first key sorts first
    same = np.ones(max(rows.shape[0] - 1, 0), dtype=bool)
    for key in keys:
        s = key[order]
        same &= s[1:] == s[:-1]
    out = np.zeros(rows.shape[0], dtype=bool)
    out[order[1:][same]] = True
    return out


def _duplicate_faces(topo):
    """(F,) bool: faces with the same vertex set as an earlier face of the same size."""
    dup = np.zeros(topo.n_faces, dtype=bool)
    n = max(topo.n_verts, 1)
    for faces, rows in topo.sorted_face_rows:
        dup[faces[_repeated_rows(rows, n)]] = True
    return dup


def _describe(topo, face_names, warnings):
    """Warnings for what is not a clean manifold (all of it is kept)."""
    repeating = topo.repeating_face
    if repeating.any():
        warnings.append(f"{int(repeating.sum())} face(s) use a vertex more than once "
                        f"(faces {first_indices(face_names[repeating])}): kept as "
                        "degenerate faces, as Blender's modifier keeps them")
    dup = _duplicate_faces(topo)
    if dup.any():
        warnings.append(f"{int(dup.sum())} duplicate face(s) (faces "
                        f"{first_indices(face_names[dup])}) use the same vertices as "
                        "another face: kept, as Blender's modifier keeps them")
    nm = topo.nonmanifold_edge & (topo.edges[:, 0] != topo.edges[:, 1])
    if not nm.any() and not topo.nonmanifold_vert.any():
        return
    a = topo.corner_verts
    count = topo.edge_face_count
    parts = []
    over = nm & (count > 2)
    if over.any():
        parts.append(f"{int(over.sum())} edge(s) shared by more than two faces")
    pair = nm & (count == 2)
    if pair.any():
        # the two half-edges of every such edge, side by side once sorted by edge
        halves = np.flatnonzero(pair[topo.corner_edge])
        halves = halves[np.argsort(topo.corner_edge[halves], kind="stable")]
        first, second = halves[0::2], halves[1::2]
        same_face = topo.corner_face[first] == topo.corner_face[second]
        flipped = int(np.count_nonzero(~same_face & (a[first] == a[second])))
        if flipped:
            parts.append(f"{flipped} edge(s) between faces of opposite winding "
                         "(recalculate normals to join them smoothly)")
        if same_face.any():
            parts.append(f"{int(same_face.sum())} edge(s) used twice by one face")
    corners = nonmanifold_corners(topo)
    if not parts and not corners.any():
        return  # only the degenerate edges of repeated corners, reported above
    text = "non-manifold mesh kept connected, as Blender's modifier keeps it"
    if parts:
        text += f": {'; '.join(parts)}, refined as sharp creases"
    if corners.any():
        text += (f"{';' if parts else ':'} {int(corners.sum())} vertex(es) where it is not "
                 f"manifold kept in place as corners (vertices {first_indices(corners)})")
    warnings.append(text)


def clean(n_verts, corner_verts, face_offsets):
    """Check a polygon mesh, drop faces of fewer than three corners, and build its topology.

    Parameters
    ----------
    n_verts : int
    corner_verts : (C,) int
    face_offsets : (F + 1,) int

    Returns
    -------
    Cleaned

    Raises
    ------
    SubdivisionError
        If the arrays are malformed or no face is left.
    """
    check_arrays(n_verts, corner_verts, face_offsets)
    cv = np.ascontiguousarray(corner_verts, dtype=INDEX)
    fo = np.ascontiguousarray(face_offsets, dtype=INDEX)
    warnings = []
    face_origin = np.arange(fo.size - 1, dtype=INDEX)
    corner_origin = None
    small = np.diff(fo) < 3
    if small.any():
        warnings.append(f"dropped {int(small.sum())} face(s) with fewer than 3 corners "
                        f"(faces {first_indices(small)})")
        cv, fo, corner_origin, face_origin = _drop_faces(cv, fo, small)
    if fo.size == 1:
        raise SubdivisionError("the mesh has no faces to subdivide")
    topo = Topology(n_verts, cv, fo)
    _describe(topo, face_origin, warnings)
    return Cleaned(
        n_verts=int(n_verts), corner_verts=cv, face_offsets=fo, topology=topo,
        corner_origin=corner_origin, face_origin=None if corner_origin is None else face_origin,
        warnings=warnings)


def _copy_per_fan(n_verts, cv, fan):
    """One vertex per fan: the first fan of a vertex keeps it, the others get copies.

    Returns
    -------
    new_cv : (C,) int
    origin : (V',) int or None
        The original vertex of every vertex (None when nothing was copied).
    """
    # a fan is named by its smallest corner: one fan per vertex (the usual
    # case) when every corner's fan is the smallest at its vertex
    smallest = np.full(n_verts, cv.size, dtype=INDEX)
    np.minimum.at(smallest, cv, fan)
    if np.array_equal(smallest[cv], fan):
        return cv, None
    order, starts, group = group_sorted(cv * max(cv.size, 1) + fan)
    group_vert = cv[order[starts]]
    first_of_vert = np.ones(starts.size, dtype=bool)
    first_of_vert[1:] = group_vert[1:] != group_vert[:-1]
    extra = np.flatnonzero(~first_of_vert)
    if extra.size == 0:
        return cv, None
    new_id = group_vert.copy()
    new_id[extra] = n_verts + np.arange(extra.size, dtype=INDEX)
    origin = np.concatenate([np.arange(n_verts, dtype=INDEX), group_vert[extra]])
    return new_id[group], origin


def cut_along(n_verts, corner_verts, face_offsets, cut):
    """Copy vertices so that the marked half-edges become boundaries.

    Used for sharp edges: the normal field is refined on the mesh cut along
    them, so each side keeps its own normals.  A vertex on a marked edge gets
    one copy per fan of faces between marked (or non-manifold, or boundary)
    edges; a vertex on no marked edge stays whole, even where separate fans
    meet (a non-manifold vertex keeps one normal).

    Parameters
    ----------
    n_verts : int
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    cut : (C,) bool
        Half-edges (by their first corner) to cut along; an edge is cut if
        either of its half-edges is marked.

    Returns
    -------
    corner_verts : (C,) int
    vertex_origin : (V',) int or None
    """
    topo = Topology(n_verts, corner_verts, face_offsets)
    cv, cut = topo.corner_verts, np.asarray(cut, dtype=bool)
    fan = corner_fans(cv, topo.corner_next, topo.corner_twin, cut)
    on_cut = np.zeros(topo.n_verts, dtype=bool)
    on_cut[cv[cut]] = True
    on_cut[cv[topo.corner_next[cut]]] = True
    whole = ~on_cut[cv]
    if whole.any():
        smallest = np.full(topo.n_verts, cv.size, dtype=INDEX)
        np.minimum.at(smallest, cv[whole], np.flatnonzero(whole))
        fan = np.where(whole, smallest[cv], fan)
    return _copy_per_fan(topo.n_verts, cv, fan)


@dataclass
class Joined:
    """A mesh whose coincident vertices were joined (:func:`join_coincident`).

    Attributes
    ----------
    positions : (V', 3) float64
        One vertex per group of coincident input vertices, at the position of
        the group's first vertex; groups keep the order of their first
        vertices, so a mesh where nothing was joined keeps its numbering.
    corner_verts : (C,) int
        The input's corners, renumbered (the corners and faces are unchanged).
    face_offsets : (F + 1,) int
    sharp_edges : (S, 2) int
        The joined edges (where two pieces of the input met): vertex pairs to
        keep sharp, so the result shades as the split input did.
    vertex_map : (V,) int
        The joined vertex of every input vertex (positions[vertex_map] is
        every input vertex's new position).
    kept : (V',) int
        The input vertex each joined vertex stands for (its group's first):
        per-vertex data of the input is ``data[kept]``.
    n_joined : int
        Input vertices that were joined to an earlier one.
    """

    positions: np.ndarray
    corner_verts: np.ndarray
    face_offsets: np.ndarray
    sharp_edges: np.ndarray
    vertex_map: np.ndarray
    kept: np.ndarray
    n_joined: int


def _close_pairs(p, tolerance):
    """Pairs (i, j) of points at most ``tolerance`` apart (all of them), vectorized:
    sorted along a generic unit direction (on which no two points of a grid
    tie), each point is compared with its successors while they are within
    ``tolerance`` along it (a pair that close is as close along any direction)."""
    direction = np.array([0.5773502691896258 + 0.0123, 0.5773502691896258 - 0.0456,
                          0.5773502691896258 + 0.0789])
    key = p @ (direction / np.linalg.norm(direction))
    order = np.argsort(key, kind="stable")
    q, key = p[order], key[order]
    pairs = []
    k = 1
    alive = np.arange(q.shape[0] - 1)
    while alive.size:
        alive = alive[alive + k < q.shape[0]]
        alive = alive[key[alive + k] - key[alive] <= tolerance]
        near = np.linalg.norm(q[alive + k] - q[alive], axis=1) <= tolerance
        pairs.append(np.stack([order[alive[near]], order[alive[near] + k]], axis=1))
        k += 1
    return np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=INDEX)


#: Largest angle (degrees) between the two sides' corner normals at a joined
#: edge's ends that still counts as one smooth surface (a seam a file split
#: for its UVs alone, not for a hard edge).
SEAM_ANGLE = 2.0


def _union(n, pairs):
    """Per vertex, the smallest vertex it is joined to through ``pairs`` (transitively)."""
    pairs = np.asarray(pairs, dtype=INDEX).reshape(-1, 2)
    return smallest_linked(n, pairs[:, 0], pairs[:, 1])


@dataclass
class _JoinedEdges:
    """The half-edges of a mesh renumbered by ``label``, grouped by edge."""

    lo: np.ndarray  # (C,) the renumbered smaller end of every half-edge
    order: np.ndarray
    starts: np.ndarray
    group: np.ndarray  # (C,) the edge of every half-edge
    seam: np.ndarray  # (G,) edges made of half-edges of different input edges
    lo_of_group: np.ndarray  # (G,)
    hi_of_group: np.ndarray  # (G,)

    def copy_pairs(self, cv, nxt, label):
        """Input vertex pairs to join: the ends of every half-edge on a seam with the
        same ends of its seam's first half-edge."""
        on = self.seam[self.group]
        h = np.flatnonzero(on)
        first = self.order[self.starts][self.group[h]]
        pairs = []
        # the input vertex at the smaller (renumbered) end, and at the other end
        lo_in = np.where(label[cv] == self.lo, cv, cv[nxt])
        hi_in = np.where(label[cv] == self.lo, cv[nxt], cv)
        for ends in (lo_in, hi_in):
            pairs.append(np.stack([ends[h], ends[first]], axis=1))
        return np.concatenate(pairs)


def _joined_edges(label, cv, nxt):
    new_cv = label[cv]
    m = max(int(label.max()) + 1 if label.size else 1, 1)
    lo, hi = np.minimum(new_cv, new_cv[nxt]), np.maximum(new_cv, new_cv[nxt])
    old_lo, old_hi = np.minimum(cv, cv[nxt]), np.maximum(cv, cv[nxt])
    order, starts, group = group_sorted(lo * m + hi)
    old_key = old_lo * max(label.size, 1) + old_hi
    key_min = np.full(starts.size, np.iinfo(INDEX).max)
    key_max = np.full(starts.size, np.iinfo(INDEX).min)
    np.minimum.at(key_min, group, old_key)
    np.maximum.at(key_max, group, old_key)
    lo_g, hi_g = lo[order[starts]], hi[order[starts]]
    seam = (key_min != key_max) & (lo_g != hi_g)
    return _JoinedEdges(lo, order, starts, group, seam, lo_g, hi_g)


def _same_normals(normals, new_cv, nxt, joined, seam_angle):
    """Per joined edge: whether every half-edge on it has, at each of the edge's
    two ends, a corner normal within ``seam_angle`` of the first half-edge's."""
    if normals.shape != (new_cv.size, 3):
        raise SubdivisionError(
            f"corner_normals must have shape ({new_cv.size}, 3); got {normals.shape}")
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    unit = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    corner = np.arange(new_cv.size, dtype=INDEX)
    lo = joined.lo
    at_lo = np.where(new_cv == lo, corner, nxt)  # the half-edge's corner at each end
    at_hi = np.where(new_cv == lo, nxt, corner)
    first = joined.order[joined.starts][joined.group]  # its edge's first half-edge
    cos = np.cos(np.radians(seam_angle))
    worst = np.full(joined.starts.size, np.inf)
    for ends in (at_lo, at_hi):
        np.minimum.at(worst, joined.group, np.einsum("ij,ij->i", unit[ends], unit[ends[first]]))
    return worst >= cos


def join_coincident(positions, corner_verts, face_offsets, tolerance=0.0, corner_normals=None,
                    seam_angle=SEAM_ANGLE):
    """Join vertices at the same position, keeping the joined edges sharp.

    Meshes split along their hard edges (what glTF, PLY and many game
    exporters store: a vertex per normal, so a cube is six separate quads)
    come apart when each piece is subdivided alone.  Joining the coincident
    vertices first makes the pieces one surface again; the edges along which
    they were joined are returned as sharp edges (:func:`.pipeline.subdivide`'s
    ``sharp_edges``), so the normals stay split there and the result shades
    as the input did.  Only copies along an edge that two pieces share are
    joined: vertices that merely touch at a point (Suzanne's eyes on its
    head, a bowtie of two separate quads) stay apart.  Blender's modifier
    does not join them: this is an option of ours.

    Parameters
    ----------
    positions : (V, 3) float
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    tolerance : float
        Largest distance between two vertices that are joined (0: only
        vertices at exactly the same position).  Groups are joined
        transitively (a chain of close vertices becomes one).
    corner_normals : (C, 3) float, optional
        The input's shading normal of every corner (a file's normals).  A
        joined edge is kept sharp only where the two sides' normals differ by
        more than ``seam_angle`` at one of its ends: pieces split for their
        UVs alone (the same normal on both sides) are joined smooth.  Without
        them every joined edge is kept sharp (each piece was shaded alone).
    seam_angle : float
        Degrees, see ``corner_normals``.

    Returns
    -------
    Joined

    Raises
    ------
    SubdivisionError
        If the arrays are malformed or a position is not finite.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or not np.isfinite(p).all():
        raise SubdivisionError(f"positions must be finite with shape (V, 3); got {p.shape}")
    check_arrays(p.shape[0], corner_verts, face_offsets)
    cv = np.ascontiguousarray(corner_verts, dtype=INDEX)
    fo = np.ascontiguousarray(face_offsets, dtype=INDEX)
    n = p.shape[0]
    sizes = np.diff(fo)
    nxt = np.arange(1, cv.size + 1, dtype=INDEX)
    nxt[fo[1:][sizes > 0] - 1] = fo[:-1][sizes > 0]
    # 1. every vertex with the vertices at its position; 2. of those, only the
    # copies joined along an edge that two pieces share (vertices that merely
    # touch, like Suzanne's eyes on its head, stay apart, as in Blender)
    pairs = _close_pairs(p, float(tolerance))
    if not pairs.size:  # nothing coincides (most meshes): nothing to join, no edge to look at
        every = np.arange(n)
        return Joined(positions=p.copy(), corner_verts=cv.astype(every.dtype), face_offsets=fo,
                      sharp_edges=np.zeros((0, 2), dtype=every.dtype), vertex_map=every,
                      kept=every.copy(), n_joined=0)
    coincident = _union(n, pairs)
    edges = _joined_edges(coincident, cv, nxt)
    label = _union(n, edges.copy_pairs(cv, nxt, coincident)) if edges.seam.any() else (
        np.arange(n, dtype=INDEX))
    first = label == np.arange(n)
    new_index = np.cumsum(first) - 1
    vertex_map = new_index[label]
    new_cv = vertex_map[cv]
    joined = _joined_edges(vertex_map, cv, nxt)
    seam = joined.seam
    if corner_normals is not None and seam.any():
        seam &= ~_same_normals(np.asarray(corner_normals, dtype=np.float64), new_cv, nxt,
                               joined, seam_angle)
    sharp = np.stack([joined.lo_of_group[seam], joined.hi_of_group[seam]], axis=1)
    return Joined(positions=p[first], corner_verts=new_cv, face_offsets=fo,
                  sharp_edges=sharp, vertex_map=vertex_map, kept=np.flatnonzero(first),
                  n_joined=int(n - first.sum()))
