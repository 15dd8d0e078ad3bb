"""Face-varying data (UV maps) with Catmull-Clark smoothing inside UV islands.

A UV map is stored per face corner.  Corners at the same vertex with equal
values form one *face-varying vertex*; where the values differ across an
edge, that edge is a *seam*.  Blender's Subdivision Surface modifier offers
several rules for UVs (``uv_smooth``); two are implemented here, with the
modifier's names:

* ``'NONE'``: linear interpolation inside every coarse face (the corner
  stencils of :mod:`.refinement`);
* ``'PRESERVE_BOUNDARIES'`` (Blender's default; OpenSubdiv's "linear
  boundaries"): the scheme's masks (Catmull-Clark, or Loop) inside each UV
  island, linear along its boundaries.  In the islands' interior, face points are centroids, edge
  points take 1/4 of both ends and of both face points, and vertex points
  take ``(n - 2)/n`` of themselves plus ``1/n^2`` of every neighbour and
  face point.  On seams and mesh boundaries, edge points are midpoints (one
  per side of a seam) and vertices keep their value.

Every level derives the child's face-varying vertices from the parent's, the
way :mod:`.refinement` derives the connectivity.
"""

import numpy as np

from . import stencils
from .loop import loop_beta
from .refinement import uniform_face_size
from .topology import COUNT, INDEX

#: the dtype of face-varying vertex numbers (``ids``): a level has fewer than
#: twice as many as its corners, so any mesh Blender can hold fits, and the
#: finest level's, one per output corner, take half the bytes of an index
ID = np.int32

UV_SMOOTH = ("NONE", "PRESERVE_BOUNDARIES")


def fvar_ids(corner_verts, values):
    """Number the face-varying vertices: corners at one vertex with equal values.

    Parameters
    ----------
    corner_verts : (C,) int
    values : (C, k) float

    Returns
    -------
    ids : (C,) int32 (:data:`ID`)
    per_id : (n,) int
        One corner of every face-varying vertex.
    """
    rows = np.concatenate([corner_verts[:, None].astype(np.float64), values], axis=1)
    _, first, ids = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    return ids.ravel().astype(ID), first


def smooth_level(topo, ids, values, rough=None):
    """One Catmull-Clark level of face-varying values with linear boundaries.

    Parameters
    ----------
    topo : Topology
        The parent mesh (any polygons).
    ids : (C,) int
        Face-varying vertex of every parent corner.
    values : (n, k) float
        Value of every face-varying vertex.
    rough : (r,) int, optional
        The parent's seam and boundary half-edges (:func:`_rough_half_edges`,
        which finds them when not given).

    Returns
    -------
    child_ids : (4 C,) int32 (:data:`ID`)
        Face-varying vertex of every child corner (quad split numbering).
    child_values : (n', k) float
        Some entries may be unused (the second side of a smooth edge).
    child_rough : (r',) int
        The child's seam and boundary half-edges (:func:`child_rough`).
    """
    # each per-corner temporary is dropped after its last use (at the finest level they
    # are the largest arrays of a run)
    prv, twin = topo.corner_prev, topo.corner_twin
    n_ids, width = values.shape
    val = _gather_rows(values, ids)                    # per corner
    val_next = _next_per_corner(topo, val)
    m = uniform_face_size(topo)
    if m is not None:  # every face has m corners (each level after the first): no gathers
        per_face = val.reshape(-1, m, width)
        centroid = per_face[:, 0] + per_face[:, 1]
        for k in range(2, m):
            centroid += per_face[:, k]
        centroid /= values.dtype.type(m)
        corner_centroid = np.repeat(centroid, m, axis=0)
    else:
        size = topo.face_sizes[:, None].astype(values.dtype)
        centroid = np.add.reduceat(val, topo.face_offsets[:-1], axis=0) / size
        corner_centroid = centroid[topo.corner_face]

    # smooth half-edges carry the same values on both sides; a vertex touched by
    # a seam or a boundary keeps its value
    if rough is None:
        rough = _rough_half_edges(topo, ids)
    rough_vert = _rough_vertices(topo, rough)

    # vertex points (one per parent face-varying vertex): (n - 2)/n of itself plus
    # 1/n^2 of every neighbour and face point, where no seam or boundary touches it
    inner = ~rough_vert[topo.corner_verts]
    n = topo.valence[topo.corner_verts].astype(values.dtype)
    share = val_next + corner_centroid
    share *= (inner.astype(values.dtype) / (n * n))[:, None]  # 0 at rough corners
    sums = np.empty_like(values)
    for k in range(width):
        sums[:, k] = np.bincount(ids, weights=share[:, k], minlength=n_ids)
    del share
    first = _first_corner(ids, n_ids)
    smooth_id = inner[first]
    nv = n[first]
    del inner, n
    vert_val = np.where(smooth_id[:, None], ((nv - 2) / nv)[:, None] * values + sums, values)

    # edge points: one slot per half-edge; a smooth edge's two sides share one.  Inside,
    # 1/2 of the midpoint and 1/4 of both face points; on seams and boundaries the midpoint
    edge_val = val + val_next
    del val, val_next
    edge_val *= 0.5
    opposite = twin.copy()
    opposite[rough] = rough  # any valid corner where not smooth
    inside = _gather_rows(corner_centroid, opposite)
    del opposite
    inside += corner_centroid
    del corner_centroid
    inside *= 0.25
    inside += 0.5 * edge_val
    inside[rough] = edge_val[rough]
    edge_val = inside
    slot = topo.edge_corners[topo.corner_edge, 0]  # the edge's first half where smooth
    slot[rough] = rough

    # child corners: (vertex, edge of c, face, edge of prev c), as in refinement.quad_split
    child = np.empty((topo.n_corners, 4), dtype=ID)
    child[:, 0] = ids
    child[:, 1] = n_ids + slot
    child[:, 2] = n_ids + topo.n_corners + topo.corner_face
    child[:, 3] = n_ids + slot[prv]
    # slots of the second half of smooth edges stay unused: no compaction (sorting) needed
    return (child.ravel(), np.concatenate([vert_val, edge_val, centroid]),
            child_rough(topo, rough, "QUADS"))


def smooth_level_triangles(topo, ids, values, rough=None):
    """One Loop level of face-varying values with linear boundaries.

    Inside an island, vertices take Loop's ``(1 - K beta)`` and ``beta`` mask
    and edge points 3/8, 3/8, 1/8, 1/8; on seams and boundaries, edge points
    are midpoints (one per side) and vertices keep their value.

    Parameters and returns as :func:`smooth_level`, for a triangle mesh and
    the child numbering of :func:`.refinement.triangle_split`.
    """
    n_c = topo.n_corners
    nxt, prv, twin = topo.corner_next, topo.corner_prev, topo.corner_twin
    val = values[ids]
    if rough is None:
        rough = _rough_half_edges(topo, ids)
    smooth, rough_vert = _smooth_half_edges(topo, rough)

    n_ids = values.shape[0]
    vert_val = values.copy()
    inner = ~rough_vert[topo.corner_verts]
    k = topo.valence[topo.corner_verts]
    beta = np.zeros(n_c)
    beta[inner] = loop_beta(k[inner])
    sums = np.zeros_like(values)
    for j in range(values.shape[1]):
        sums[:, j] = np.bincount(ids[inner], weights=(beta * val[nxt][:, j])[inner],
                                 minlength=n_ids)
    first = _first_corner(ids, n_ids)
    present = np.zeros(n_ids, dtype=bool)
    present[ids[inner]] = True
    done = np.flatnonzero(present)
    kb = (topo.valence[topo.corner_verts[first[done]]]
          * loop_beta(topo.valence[topo.corner_verts[first[done]]]))
    vert_val[done] = (1.0 - kb)[:, None] * values[done] + sums[done]

    edge_val = 0.5 * (val + val[nxt])
    s = np.flatnonzero(smooth)
    edge_val[s] = 0.375 * (val[s] + val[nxt[s]]) + 0.125 * (val[prv[s]] + val[prv[twin[s]]])
    slot = np.arange(n_c, dtype=INDEX)
    slot[s] = topo.edge_corners[topo.corner_edge[s], 0]

    c = np.arange(n_c, dtype=INDEX).reshape(-1, 3)
    child = np.empty((c.shape[0], 4, 3), dtype=ID)
    child[:, :3, 0] = ids[c]
    child[:, :3, 1] = n_ids + slot[c]
    child[:, :3, 2] = n_ids + slot[prv[c]]
    child[:, 3, :] = n_ids + slot[c]
    return (child.ravel(), np.concatenate([vert_val, edge_val]),
            child_rough(topo, rough, "TRIANGLES"))


def child_rough(topo, rough, split):
    """The child level's seam and boundary half-edges, from the parent's ``rough``.

    A child half-edge is rough exactly when it is a half of a rough parent
    half-edge: a smooth parent edge gives both sides one edge point (one
    slot) and the halves of its two sides join the same face-varying
    vertices, a rough one gives each side its own, and the edges inside a
    parent face join corners of that face alone, which its child faces
    share.  So the child's list is the parent's, split: no pass over the
    child's corners and none of the child's twins (which the finest level
    would otherwise derive and keep: 32 MB at 500k faces).

    Parameters
    ----------
    topo : Topology
        The parent level.
    rough : (r,) int
        Its rough half-edges (:func:`_rough_half_edges`; repeats allowed).
    split : {'QUADS', 'TRIANGLES'}
        The child numbering: :func:`.refinement.quad_split` or
        :func:`.refinement.triangle_split`.

    Returns
    -------
    (2 r,) int
        Child corners: the half from each rough half-edge's start, then the
        half to its end.
    """
    nxt = _next_corners(topo, rough)
    if split == "QUADS":  # child corner 4c leaves c's vertex, 4 next(c) + 3 enters next(c)'s
        return np.concatenate([4 * rough, 4 * nxt + 3])
    # triangles: corner c's child triangle is c + c // 3; its corner 0 leaves c's
    # vertex, corner 2 of next(c)'s enters next(c)'s vertex
    return np.concatenate([3 * (rough + rough // 3), 3 * (nxt + nxt // 3) + 2])


def _smooth_half_edges(topo, rough):
    """Half-edges whose twin carries the same values at both ends (all but
    ``rough``), and the vertices touched by a seam or a boundary."""
    smooth = np.ones(topo.n_corners, dtype=bool)
    smooth[rough] = False
    return smooth, _rough_vertices(topo, rough)


def _rough_vertices(topo, rough):
    """(V,) bool: the vertices at an end of a ``rough`` half-edge (a seam or a boundary)."""
    rough_vert = np.zeros(topo.n_verts, dtype=bool)
    rough_vert[topo.corner_verts[rough]] = True
    rough_vert[topo.corner_verts[_next_corners(topo, rough)]] = True
    return rough_vert


def _rough_half_edges(topo, ids):
    """The half-edges (corners) without a twin that carries the same
    face-varying vertices at both ends: seams, boundaries (some twice).

    Block by block, with no per-corner temporaries: ``c`` fails where it has
    no twin or the face-varying vertex at its end differs from the one across
    the edge (at the twin's corner); the test at its start is the twin's, so
    the twins of the few that fail fail too (twins pair up both ways).
    """
    twin = topo.corner_twin
    m = uniform_face_size(topo)
    parts = []
    for a in range(0, ids.size, _BLOCK):
        b = min(a + _BLOCK, ids.size)
        t = twin[a:b]
        # twin -1 (a boundary) reads the last entry: any value, failing by t < 0 anyway
        ends = ids[topo.corner_next[a:b]] if m is None else _next_in_faces(ids[a:b], m)
        fails = ends != ids[t]
        fails |= t < 0
        parts.append(np.flatnonzero(fails) + a)
    rough = np.concatenate(parts) if parts else np.zeros(0, dtype=INDEX)
    seen = twin[rough]
    return np.concatenate([rough, seen[seen >= 0]])


def _next_corners(topo, corners, m=None):
    """The next corner of each of ``corners`` inside its face: arithmetic where every
    face has ``m`` corners (:func:`.refinement.uniform_face_size`, found if not
    given), without deriving ``corner_next``."""
    m = uniform_face_size(topo) if m is None else m
    if m is None:
        return topo.corner_next[corners]
    nxt = corners + 1
    nxt[nxt % m == 0] -= m
    return nxt


def _next_per_corner(topo, values):
    """``values[topo.corner_next]`` for per-corner values (a shift inside each
    face when every face has the same size: no gather)."""
    m = uniform_face_size(topo)
    return values[topo.corner_next] if m is None else _next_in_faces(values, m)


def _next_in_faces(values, m):
    """Per-corner values of whole faces of ``m`` corners, each moved to the
    corner before it: ``values[corner_next]`` as one shifted copy and a fix of
    every face's last corner."""
    out = np.empty_like(values)
    out[:-1] = values[1:]
    out[m - 1::m] = values[::m]
    return out


def _gather_rows(values, index):
    """``values[index]`` for a C-contiguous (n, 2) float32 array: gathered as one
    8-byte word per row, several times faster than a row gather."""
    if values.dtype == np.float32 and values.ndim == 2 and values.shape[1] == 2:
        words = np.ascontiguousarray(values).view(np.int64).ravel()
        # indexing, not np.take: np.take first copies an int32 index (an ID) as int64
        return words[index].view(np.float32).reshape(-1, 2)
    return values[index]


def _first_corner(ids, n):
    """One corner of every face-varying vertex."""
    out = np.zeros(n, dtype=INDEX)
    out[ids] = np.arange(ids.size, dtype=INDEX)
    return out


_BLOCK = stencils.CORNER_BLOCK  # corners or face-varying vertices per block


def limit_level(topo, ids, values, rough=None):
    """Face-varying values moved to their limit, with linear boundaries.

    Inside an island a value takes the scheme's smooth limit mask over its
    face-varying ring (:mod:`.limit`): Catmull-Clark ``n/(n+5)`` of itself,
    ``4/(n(n+5))`` per edge neighbour and ``1/(n(n+5))`` per opposite
    corner, i.e. ``(n^2 v + 4 E + F)/(n(n+5))`` with ``E`` and ``F`` the sums
    of the values at its corners' next and opposite corners (1/36 [1 4 1;
    4 16 4; 1 4 1] for ``n = 4``); Loop ``1 - n chi`` of itself and ``chi =
    1/(n + 3/(8 beta(n)))`` per neighbour (1/12 for ``n = 6``).  ``n`` is the
    face-varying vertex's corner count, its vertex's valence inside an
    island.  On seams and boundaries values already stay where they are,
    which is their limit: a face-varying vertex with a corner at an end of a
    seam or boundary half-edge (:func:`_rough_half_edges`) keeps its value.  Blender's
    modifier with ``use_limit_surface`` evaluates UV maps at the limit too.

    Block by block, without per-corner arrays: one pass over the corners
    finds the seams and boundaries (unless ``rough`` gives them), one accumulates ``4 E + F`` (or ``E``) per
    face-varying vertex (both columns of a UV map at once, as one complex
    column), and one counts every face-varying vertex's corners.

    Parameters
    ----------
    topo : Topology
        The finest level (quads or triangles).
    ids : (C,) int
    values : (n, k) float
    rough : (r,) int, optional
        Its seam and boundary half-edges (:func:`child_rough`); found by
        :func:`_rough_half_edges` when not given.

    Returns
    -------
    (n, k) float, the same dtype as ``values``
    """
    n_ids, width = values.shape
    m = uniform_face_size(topo)
    # two columns (a UV map) as one complex column: one gather and one sum for both
    pair = width == 2 and values.dtype in (np.float32, np.float64)
    columns = ([np.ascontiguousarray(values).view(np.result_type(values.dtype, 1j)).ravel()]
               if pair else [values[:, k] for k in range(width)])
    if rough is None:
        rough = _rough_half_edges(topo, ids)
    sums = [_ring_sums(topo, ids, col, m, n_ids) for col in columns]
    # every face-varying vertex's corners: np.add.at, as np.bincount would first copy
    # the ids as int64 (16 MB at 500k faces); both hold the interpreter lock, so no thread
    # (a one of the count's own dtype: a Python int takes numpy's slow path, 20x slower)
    count = np.zeros(n_ids, dtype=COUNT)
    np.add.at(count, ids, COUNT(1))
    if pair:
        sums = [sums[0].real, sums[0].imag]
    # seams, boundaries and unused slots keep their values: weighed as a count of 0,
    # 1 x itself + 0 x its ring (a gather and a scatter of their rows took 41 ms at 2M
    # faces), which is exact where the ring's sum is finite
    count[ids[rough]] = 0
    count[ids[_next_corners(topo, rough, m)]] = 0
    finite = bool(np.isfinite(values).all())
    # the weights per corner count (valence), from tables over the counts present
    n = np.arange(int(count.max(initial=0)) + 1, dtype=np.float64)
    n[0] = 1.0  # ids that keep their values: any finite weight, replaced below
    if m == 4:
        ring_w = 1.0 / (n * (n + 5.0))
        own_w = n / (n + 5.0)
    else:
        ring_w = 1.0 / (n + 3.0 / (8.0 * loop_beta(n)))
        ring_w[6:7] = 1.0 / 12.0
        own_w = 1.0 - n * ring_w
    own_w[0], ring_w[0] = 1.0, 0.0
    out = np.empty_like(values)
    term = np.empty(min(_BLOCK, n_ids))
    for a in range(0, n_ids, _BLOCK):
        b = min(a + _BLOCK, n_ids)
        c = count[a:b]
        own, ring = own_w.take(c), ring_w.take(c)
        block = values[a:b].astype(np.float64)
        for k in range(width):
            limit = block[:, k]
            limit *= own
            limit += np.multiply(ring, sums[k][a:b], out=term[:b - a])
        out[a:b] = block
    if not finite:  # a NaN or infinity in a ring would reach the values that keep theirs
        keep = np.flatnonzero(count == 0)
        out[keep] = values[keep]
    return out


def _ring_sums(topo, ids, column, m, n_ids):
    """Per face-varying vertex, over its corners: 4 times the value at the next
    corner plus the one at the opposite corner (quads, ``m = 4``), else the
    value at the next corner, for a column of per-id values (real or complex:
    two columns); float64 (complex128), block by block (a shift inside each
    face where all have ``m`` corners, gathers through ``corner_next`` where
    they differ: ``m`` None).  ``np.add.at`` adds in the order ``np.bincount``
    does, without a per-corner array of weights."""
    wide = np.result_type(column.dtype, np.float64)
    sums = np.zeros(n_ids, dtype=wide)
    for a in range(0, ids.size, _BLOCK):
        b = min(a + _BLOCK, ids.size)
        if m is None:
            s = column[ids[topo.corner_next[a:b]]].astype(wide, copy=False)
        else:
            g = column[ids[a:b]].astype(wide, copy=False)
            s = _next_in_faces(g, m)
        if m == 4:  # times 4 (by additions: exact, also for complex), plus the opposite corner
            s += s
            s += s
            s4, g4 = s.reshape(-1, 4), g.reshape(-1, 4)
            for j in range(4):
                s4[:, j] += g4[:, j ^ 2]
        np.add.at(sums, ids[a:b], s)
    return sums


def smooth_corners(plan, corner_values, single=False, limit=False):
    """Carry per-corner values through every level of a Catmull-Clark or Loop
    plan with ``'PRESERVE_BOUNDARIES'``.

    Parameters
    ----------
    plan : Plan
    corner_values : (C_in, k) float
        Per input corner.
    single : bool
        Compute in float32, the precision Blender stores UV maps in (and
        OpenSubdiv, behind Blender's modifier, computes them in): about 1.6x
        faster on large meshes, within 3e-7 of float64 for values in [0, 1].
    limit : bool
        Move the values to their limit at the finest level (:func:`limit_level`).

    Returns
    -------
    (C, k) float64 (float32 with ``single``), per corner of the finest level
    """
    v = np.asarray(plan.per_corner(np.asarray(corner_values, dtype=np.float64)))
    squeeze = v.ndim == 1
    if squeeze:
        v = v[:, None]
    topo = plan.base
    ids, first = fvar_ids(topo.corner_verts, v)
    values = v[first].astype(np.float32 if single else np.float64)
    rough = None  # the base's seams found from its corners, every level's from its parent's
    for level in plan.levels:
        step = smooth_level if level.split == "QUADS" else smooth_level_triangles
        ids, values, rough = step(topo, ids, values, rough)
        topo = level.topology
    if limit:
        values = limit_level(topo, ids, values, rough)
    out = _gather_rows(values, ids)
    return out[:, 0] if squeeze else out


__all__ = ["UV_SMOOTH", "fvar_ids", "smooth_level", "child_rough", "limit_level",
           "smooth_corners"]
