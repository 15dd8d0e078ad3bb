"""Vertex normals, and weighted averages of normals on the sphere.

Surface normals are computed from the geometry of a mesh (paper §4.1: "the
angle-weighted average of incident face normals" works well).  Subdivided
normals are weighted combinations of coarser normals with the weights of a
stencil table, either linear-then-normalized or the spherical average of
Buss & Fillmore (2001) that the paper describes in §3.
"""

import numpy as np

NORMAL_WEIGHTING = ("ANGLE", "AREA", "UNIFORM")
FALLBACK_NORMAL = np.array([0.0, 0.0, 1.0])


def normalize(vectors, fallback=FALLBACK_NORMAL):
    """Scale rows to unit length; rows of zero (or non-finite) length get ``fallback``.

    Parameters
    ----------
    vectors : (n, 3) float

    Returns
    -------
    (n, 3) float64
    """
    v = np.asarray(vectors, dtype=np.float64)
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    ok = np.isfinite(length) & (length > 1e-300)
    out = np.empty_like(v)
    out[ok] = v[ok] / length[ok, None]
    out[~ok] = fallback
    return out


def face_normals(topo, positions):
    """Area vectors of every face (Newell's method): direction = normal, length = area.

    Parameters
    ----------
    topo : Topology
    positions : (V, 3) float

    Returns
    -------
    (F, 3) float64
        The vector area ``0.5 * sum(p_i x p_{i+1})`` of each face.
    """
    p = np.asarray(positions, dtype=np.float64)
    a = p[topo.corner_verts]
    b = p[topo.corner_verts[topo.corner_next]]
    # centre each face to keep the cross products well conditioned
    centre = np.add.reduceat(a, topo.face_offsets[:-1], axis=0) / topo.face_sizes[:, None]
    ca = a - centre[topo.corner_face]
    cb = b - centre[topo.corner_face]
    return 0.5 * np.add.reduceat(np.cross(ca, cb), topo.face_offsets[:-1], axis=0)


def corner_angles(topo, positions):
    """The interior angle of every face corner, in radians.

    Returns
    -------
    (C,) float64
    """
    p = np.asarray(positions, dtype=np.float64)
    here = p[topo.corner_verts]
    u = p[topo.corner_verts[topo.corner_next]] - here
    w = p[topo.corner_verts[topo.corner_prev]] - here
    cross = np.linalg.norm(np.cross(u, w), axis=1)
    return np.arctan2(cross, np.einsum("ij,ij->i", u, w))


def vertex_normals(topo, positions, weighting="ANGLE"):
    """Unit vertex normals from the incident faces.

    Parameters
    ----------
    topo : Topology
    positions : (V, 3) float
    weighting : {'ANGLE', 'AREA', 'UNIFORM'}
        ``'ANGLE'``: unit face normals weighted by the corner angle (what
        Blender uses); ``'AREA'``: face normals weighted by face area;
        ``'UNIFORM'``: the plain mean of unit face normals.

    Returns
    -------
    (V, 3) float64
        Vertices with no face (or a degenerate neighbourhood) get +Z.
    """
    area = face_normals(topo, positions)
    if weighting == "AREA":
        per_corner = area[topo.corner_face]
    else:
        unit = normalize(area, fallback=np.zeros(3))[topo.corner_face]
        if weighting == "ANGLE":
            per_corner = unit * corner_angles(topo, positions)[:, None]
        elif weighting == "UNIFORM":
            per_corner = unit
        else:
            raise ValueError(f"unknown normal weighting {weighting!r}")
    out = np.zeros((topo.n_verts, 3))
    for k in range(3):
        out[:, k] = np.bincount(topo.corner_verts, weights=per_corner[:, k],
                                minlength=topo.n_verts)
    return normalize(out)


def linear_average(table, normals):
    """Subdivided normals by the linear rule: ``n' = normalize(S n)``.

    Parameters
    ----------
    table : StencilTable
    normals : (table.n_cols, 3) float

    Returns
    -------
    (table.n_rows, 3) float64
    """
    return normalize(table.apply(normals))


def _log_map(base, points):
    """Tangent vectors at ``base`` pointing to ``points`` with length = geodesic angle.

    Rows of ``points`` opposite to ``base`` have no defined direction and map to zero.
    """
    cos = np.clip(np.einsum("ij,ij->i", base, points), -1.0, 1.0)
    tangent = points - cos[:, None] * base
    sin = np.sqrt(np.einsum("ij,ij->i", tangent, tangent))
    angle = np.arctan2(sin, cos)
    scale = np.divide(angle, sin, out=np.ones_like(sin), where=sin > 1e-12)
    return tangent * scale[:, None]


def _exp_map(base, tangent):
    """Walk from ``base`` along the great circle of ``tangent`` by its length."""
    length = np.sqrt(np.einsum("ij,ij->i", tangent, tangent))
    direction = np.divide(tangent, length[:, None], out=np.zeros_like(tangent),
                          where=length[:, None] > 0)
    return normalize(np.cos(length)[:, None] * base + np.sin(length)[:, None] * direction)


def spherical_residual(table, normals, averages):
    """Length of ``sum_i w_i log_n(n_i)`` for each row: zero at the spherical average.

    This is the fixed-point condition of Buss & Fillmore's average (the paper's
    §3: the weighted combination of the normals mapped into the exponential map
    at ``n`` reproduces ``n``).

    Returns
    -------
    (table.n_rows,) float64
    """
    rows = table.row_ids
    logs = _log_map(averages[rows], np.asarray(normals, dtype=np.float64)[table.indices])
    s = np.add.reduceat(logs * table.weights[:, None], table.offsets[:-1], axis=0)
    return np.sqrt(np.einsum("ij,ij->i", s, s))


def spherical_average(table, normals, tolerance=1e-7, max_iterations=20):
    """Weighted spherical averages of normals (Buss & Fillmore 2001; paper §3).

    For every row of ``table`` the iteration of the paper runs on all rows at
    once:

    1. start from the normalized linear combination;
    2. map the row's normals into the tangent plane at the current estimate
       (exponential map, eq. 2);
    3. combine them there with the row's weights;
    4. map the result back onto the sphere;
    5. repeat until the estimate moves by less than ``tolerance`` radians,
       or for ``max_iterations`` steps.

    Parameters
    ----------
    table : StencilTable
        Rows of weights (affine: each row sums to one; weights may be negative).
    normals : (table.n_cols, 3) float
        Unit normals.
    tolerance : float
        Stop moving a row once its update is below this angle (radians).
    max_iterations : int

    Returns
    -------
    averages : (table.n_rows, 3) float64
    iterations : int
        The number of iterations the slowest row needed.
    """
    normals = np.asarray(normals, dtype=np.float64)
    n = linear_average(table, normals)
    active = np.arange(table.n_rows)
    counts = np.diff(table.offsets)
    # rows with a single entry are exact already
    active = active[counts[active] > 1]
    iterations = 0
    while active.size and iterations < max_iterations:
        iterations += 1
        starts = table.offsets[active]
        lens = counts[active]
        ent = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(lens.sum())
        row_of = np.repeat(np.arange(active.size), lens)
        logs = _log_map(n[active][row_of], normals[table.indices[ent]])
        seg = np.concatenate(([0], np.cumsum(lens)[:-1]))
        step = np.add.reduceat(logs * table.weights[ent, None], seg, axis=0)
        new = _exp_map(n[active], step)
        moved = np.arccos(np.clip(np.einsum("ij,ij->i", new, n[active]), -1.0, 1.0))
        n[active] = new
        active = active[moved > tolerance]
    return n, iterations
