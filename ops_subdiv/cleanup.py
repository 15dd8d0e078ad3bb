"""Turn any polygon soup into a mesh the schemes can refine, and say what changed.

Subdivision needs every edge to join at most two faces with opposite
windings, and the faces around every vertex to form one fan.  Real meshes
(scans, game exports, half-finished models) break these rules; instead of
refusing them, :func:`clean` works around each problem where the method is
still well defined, and describes each change in a warning:

* **repeated vertices** in a row inside a face are merged; a face left with
  fewer than three corners is dropped (it has no area to subdivide);
* **duplicate faces** (the same vertices as an earlier face) are dropped;
* **non-manifold edges** (three or more faces), **inconsistent windings**
  (two faces that run through their shared edge the same way) and
  **non-manifold vertices** (several fans of faces meeting at one vertex,
  "bowties") are *cut*: every vertex gets one copy per fan of faces that are
  joined through proper two-face edges.  Each piece is then an ordinary
  manifold surface, refined with the boundary rules along the cut, and the
  copies stay at the same position in the result.

Everything is vectorized; the fans are found by propagating the smallest
corner index through the links between corners that share a proper edge.
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import SubdivisionError, first_indices
from .topology import INDEX, check_arrays, group_sorted


@dataclass
class Cleaned:
    """A mesh ready for :class:`~ops_subdiv.topology.Topology`.

    Attributes
    ----------
    n_verts : int
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    vertex_origin : (V,) int or None
        The input vertex of every vertex (copies made by cuts come after the
        input vertices); None when no vertex was copied.
    corner_origin : (C,) int or None
        The input corner of every corner; None when no corner was removed.
    face_origin : (F,) int or None
        The input face of every face; None when no face was removed.
    warnings : list of str
        One sentence per kind of change.
    edge_groups : tuple or None
        :func:`~ops_subdiv.topology.group_sorted` of these corners' edge keys,
        found while looking for fans, for the Topology to reuse (None when
        vertices were copied, which changes the keys).
    """

    n_verts: int
    corner_verts: np.ndarray
    face_offsets: np.ndarray
    vertex_origin: np.ndarray = None
    corner_origin: np.ndarray = None
    face_origin: np.ndarray = None
    warnings: list = field(default_factory=list)
    edge_groups: tuple = None


def _faces_of(face_offsets):
    sizes = np.diff(face_offsets)
    return sizes, np.repeat(np.arange(sizes.size, dtype=INDEX), sizes)


def _next_corner(face_offsets, sizes):
    """Next corner in the same face (faces may be empty while cleaning)."""
    n = int(face_offsets[-1])
    nxt = np.arange(1, n + 1, dtype=INDEX)
    last = face_offsets[1:] - 1
    nxt[last[sizes > 0]] = face_offsets[:-1][sizes > 0]
    return nxt


def _keep_corners(cv, fo, keep):
    """Keep the marked corners (faces stay, possibly smaller).

    Returns the new corner_verts, face_offsets and the kept corner indices.
    """
    sizes, cf = _faces_of(fo)
    kept = np.flatnonzero(keep)
    new_fo = np.zeros(sizes.size + 1, dtype=INDEX)
    np.cumsum(np.bincount(cf[kept], minlength=sizes.size), out=new_fo[1:])
    return cv[kept], new_fo, kept


def _drop_faces(cv, fo, drop):
    """Remove whole faces.

    Returns the new corner_verts, face_offsets, and the kept corners and faces.
    """
    sizes, cf = _faces_of(fo)
    kept = np.flatnonzero(~drop[cf])
    new_fo = np.zeros(np.count_nonzero(~drop) + 1, dtype=INDEX)
    np.cumsum(sizes[~drop], out=new_fo[1:])
    return cv[kept], new_fo, kept, np.flatnonzero(~drop)


def _merge_repeats(cv, fo, warnings):
    """Merge runs of the same vertex inside a face (a face of one vertex keeps none)."""
    sizes, cf = _faces_of(fo)
    repeated = cv == cv[_next_corner(fo, sizes)]
    if not repeated.any():
        return cv, fo, None
    faces = np.unique(cf[repeated])
    warnings.append(f"merged repeated vertices in {faces.size} face(s) "
                    f"(faces {first_indices(faces)})")
    return _keep_corners(cv, fo, ~repeated)


def _drop_small(cv, fo, warnings, face_names):
    small = np.diff(fo) < 3
    if not small.any():
        return cv, fo, None, None
    warnings.append(f"dropped {int(small.sum())} face(s) with fewer than 3 distinct corners "
                    f"(faces {first_indices(face_names[small])})")
    return _drop_faces(cv, fo, small)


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


def _drop_duplicates(cv, fo, warnings, face_names):
    """Faces with the same vertex set as an earlier face of the same size."""
    sizes, _ = _faces_of(fo)
    dup = np.zeros(sizes.size, dtype=bool)
    n = int(cv.max(initial=0)) + 1
    for m in np.unique(sizes):
        faces = np.flatnonzero(sizes == m)
        rows = np.sort(cv[fo[faces][:, None] + np.arange(m)], axis=1)
        dup[faces[_repeated_rows(rows, n)]] = True
    if not dup.any():
        return cv, fo, None, None
    warnings.append(f"dropped {int(dup.sum())} duplicate face(s) "
                    f"(faces {first_indices(face_names[dup])})")
    return _drop_faces(cv, fo, dup)


def _fans(n_verts, cv, fo, cut=None):
    """The fan of every corner; count the edge problems that cut fans.

    ``cut`` (C,) bool, optional, marks half-edges (by their first corner) that
    separate fans even where the edge is proper (sharp edges).

    Returns
    -------
    fan : (C,) int
        Every corner's fan, named by the fan's smallest corner: corners at
        the same vertex with the same value lie in one fan.
    nonmanifold_edges, inconsistent_edges : int
    edge_groups : tuple
        ``group_sorted`` of the edge keys ``min * max(n_verts, 1) + max`` of
        every half-edge, as :class:`~ops_subdiv.topology.Topology` makes them.
    """
    sizes, _ = _faces_of(fo)
    nxt = _next_corner(fo, sizes)
    a, b = cv, cv[nxt]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    edge_groups = group_sorted(lo * max(n_verts, 1) + hi)
    order, starts, edge = edge_groups
    count = np.bincount(edge)
    # a proper edge has two half-edges running opposite ways
    first = order[starts]
    second = order[np.minimum(starts + 1, order.size - 1)]
    two = count == 2
    opposite = two & (a[first] == b[second])
    twin = np.full(cv.size, -1, dtype=INDEX)
    twin[first[opposite]] = second[opposite]
    twin[second[opposite]] = first[opposite]
    if cut is not None:
        joined = twin >= 0
        blocked = joined & (cut | cut[np.where(joined, twin, 0)])
        twin[blocked] = -1
    # corner c (at v) and the corner at v after its twin half-edge share an edge
    c = np.flatnonzero(twin >= 0)
    d = nxt[twin[c]]
    fan = np.arange(cv.size, dtype=INDEX)
    while True:
        before = fan.copy()
        np.minimum.at(fan, c, fan[d])
        np.minimum.at(fan, d, fan[c])
        fan = fan[fan]
        if np.array_equal(fan, before):
            break
    return (fan, int(np.count_nonzero(count > 2)), int(np.count_nonzero(two & ~opposite)),
            edge_groups)


def _copy_per_fan(n_verts, cv, fan):
    """One vertex per fan: the first fan of a vertex keeps it, the others get copies.

    Returns
    -------
    new_cv : (C,) int
    origin : (V',) int or None
        The original vertex of every vertex (None when nothing was copied).
    copied : (k,) int
        The vertices that were copied.
    """
    # a fan is named by its smallest corner: one fan per vertex (the usual
    # case) when every corner's fan is the smallest at its vertex
    smallest = np.full(n_verts, cv.size, dtype=INDEX)
    np.minimum.at(smallest, cv, fan)
    if np.array_equal(smallest[cv], fan):
        return cv, None, np.zeros(0, dtype=INDEX)
    order, starts, group = group_sorted(cv * max(cv.size, 1) + fan)
    group_vert = cv[order[starts]]
    first_of_vert = np.ones(starts.size, dtype=bool)
    first_of_vert[1:] = group_vert[1:] != group_vert[:-1]
    extra = np.flatnonzero(~first_of_vert)
    if extra.size == 0:
        return cv, None, extra
    new_id = group_vert.copy()
    new_id[extra] = n_verts + np.arange(extra.size, dtype=INDEX)
    origin = np.concatenate([np.arange(n_verts, dtype=INDEX), group_vert[extra]])
    return new_id[group], origin, np.unique(group_vert[extra])


def cut_along(n_verts, corner_verts, face_offsets, cut):
    """Copy vertices so that the marked half-edges become boundaries.

    Used for sharp edges: the normal field is refined on the mesh cut along
    them, so each side keeps its own normals.

    Parameters
    ----------
    n_verts : int
    corner_verts : (C,) int
        A manifold mesh (see :func:`clean`).
    face_offsets : (F + 1,) int
    cut : (C,) bool
        Half-edges (by their first corner) to cut along; an edge is cut if
        either of its half-edges is marked.

    Returns
    -------
    corner_verts : (C,) int
    vertex_origin : (V',) int or None
    """
    cv = np.asarray(corner_verts, dtype=INDEX)
    fo = np.asarray(face_offsets, dtype=INDEX)
    fan = _fans(n_verts, cv, fo, np.asarray(cut, dtype=bool))[0]
    new_cv, origin, _ = _copy_per_fan(n_verts, cv, fan)
    return new_cv, origin


def _cut_fans(n_verts, cv, fo, warnings):
    """Corners with one vertex per fan, the vertex origins (None: no copies), and
    the edge grouping of the corners when they are unchanged (else None)."""
    fan, bad_edges, flipped, edge_groups = _fans(n_verts, cv, fo)
    new_cv, origin, copied = _copy_per_fan(n_verts, cv, fan)
    if origin is None:
        return cv, None, edge_groups
    parts = []
    if bad_edges:
        parts.append(f"{bad_edges} edge(s) shared by more than two faces")
    if flipped:
        parts.append(f"{flipped} edge(s) between faces of opposite winding "
                     "(recalculate normals to join them)")
    causes = f" at {'; '.join(parts)}" if parts else ""
    warnings.append(f"non-manifold mesh cut into manifold pieces{causes}: {copied.size} "
                    f"vertex(es) where separate fans of faces meet were split "
                    f"(vertices {first_indices(copied)})")
    return new_cv, origin, None


def clean(n_verts, corner_verts, face_offsets):
    """Make a polygon mesh manifold, recording how to map data back.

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
    corner_origin = np.arange(cv.size, dtype=INDEX)
    face_origin = np.arange(fo.size - 1, dtype=INDEX)

    cv, fo, kept = _merge_repeats(cv, fo, warnings)
    if kept is not None:
        corner_origin = corner_origin[kept]
    for step in (_drop_small, _drop_duplicates):
        cv, fo, kept, faces = step(cv, fo, warnings, face_origin)
        if kept is not None:
            corner_origin, face_origin = corner_origin[kept], face_origin[faces]
    if fo.size == 1:
        raise SubdivisionError("the mesh has no faces to subdivide")
    cv, vertex_origin, edge_groups = _cut_fans(n_verts, cv, fo, warnings)
    n_out = n_verts if vertex_origin is None else vertex_origin.size
    changed = corner_origin.size != len(corner_verts)
    return Cleaned(
        n_verts=n_out, corner_verts=cv, face_offsets=fo, vertex_origin=vertex_origin,
        corner_origin=corner_origin if changed else None,
        face_origin=face_origin if face_origin.size != len(face_offsets) - 1 else None,
        warnings=warnings, edge_groups=edge_groups)
