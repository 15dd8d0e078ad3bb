"""Vertex normals, and weighted averages of normals on the sphere.

Surface normals are computed from the geometry of a mesh (Alexa & Boubekeur
2008 suggest "the angle-weighted average of incident faces normals", §3, and
found normals computed from the mesh to work well, §4.1).  Subdivided normals
are weighted combinations of coarser normals with the weights of a stencil
table, either linear-then-normalized or the spherical average of Buss &
Fillmore (2001) that the paper describes in §3.  :func:`normal_warnings`
words the fallbacks for the result's warnings.
"""

import numpy as np

from .refinement import uniform_face_size
from .stencils import CORNER_BLOCK, row_sums
from .topology import Topology

NORMAL_WEIGHTING = ("ANGLE", "AREA", "UNIFORM")
FALLBACK_NORMAL = np.array([0.0, 0.0, 1.0])


def _row_norms(v):
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def normalize(vectors, fallback=FALLBACK_NORMAL, in_place=False):
    """Scale rows to unit length; rows of zero (or non-finite) length get ``fallback``.

    Parameters
    ----------
    vectors : (n, 3) float
    in_place : bool
        Scale ``vectors`` itself when it is a float64 array (a caller's own
        temporary): no new (n, 3) array, which matters for large meshes
        (a fresh array costs its allocation and first touch).

    Returns
    -------
    (n, 3) float64
    """
    v = np.asarray(vectors, dtype=np.float64)
    length = _row_norms(v)
    ok = length > 1e-300  # False for NaN too
    if not ok.all():
        length[~ok] = 1.0
    out = v if in_place and v is vectors else None
    out = np.divide(v, length[:, None], out=out)
    if not ok.all():
        out[~ok] = fallback
    return out


def _columns(positions):
    """x, y, z of (n, 3) points as three contiguous float64 arrays.

    The normal computations below work on separate coordinate arrays: 1-D
    gathers and arithmetic are several times faster than on (n, 3) rows.
    """
    p = np.asarray(positions, dtype=np.float64)
    return tuple(np.ascontiguousarray(p[:, k]) for k in range(3))


def _cross(a, b):
    a0, a1, a2 = a
    b0, b1, b2 = b
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def _diff(xyz, i, j):
    """Coordinates of p[i] - p[j]."""
    return tuple(c[i] - c[j] for c in xyz)


def _face_area_columns(topo, xyz):
    """Vector area of every face (direction = normal, length = area), as columns.

    Triangles use ``(p1 - p0) x (p2 - p0) / 2``, quads the diagonals
    ``(p2 - p0) x (p3 - p1) / 2``, other polygons Newell's sum about the face
    centroid; all three equal the vector area of the polygon.
    """
    size = uniform_face_size(topo)
    if size is not None:
        return tuple(0.5 * c for c in _cross(*_face_sides(topo.corner_verts.reshape(-1, size),
                                                          xyz)))
    starts, cf, sizes = topo.face_offsets[:-1], topo.corner_face, topo.face_sizes
    rel = tuple(c[topo.corner_verts] for c in xyz)
    rel = tuple(c - (np.add.reduceat(c, starts) / sizes)[cf] for c in rel)
    nxt = tuple(c[topo.corner_next] for c in rel)
    return tuple(0.5 * np.add.reduceat(c, starts) for c in _cross(rel, nxt))


def _face_sides(q, xyz):
    """The two vectors whose cross product is twice the vector area of each face ``q``
    (F, 3 or 4): a triangle's sides ``p1 - p0`` and ``p2 - p0``, a quad's diagonals
    ``p2 - p0`` and ``p3 - p1``; as columns, made in place (a triangle's ``p0`` gathered
    once)."""
    sa, ea, sb, eb = (0, 1, 0, 2) if q.shape[1] == 3 else (0, 2, 1, 3)
    a, b = [], []
    for c in xyz:
        start = c[q[:, sa]]
        side = c[q[:, ea]]
        side -= start
        a.append(side)
        side = c[q[:, eb]]
        side -= start if sb == sa else c[q[:, sb]]
        b.append(side)
    return a, b


def _triangle_edges(topo, xyz):
    """Edge vectors ``p1 - p0``, ``p2 - p1``, ``p0 - p2`` of every triangle, as columns.

    Each corner's position is gathered once (contiguous index arrays).
    """
    q = topo.corner_verts.reshape(-1, 3)
    corners = [tuple(c[np.ascontiguousarray(q[:, j])] for c in xyz) for j in range(3)]
    return tuple(tuple(b - a for a, b in zip(corners[i], corners[(i + 1) % 3]))
                 for i in range(3))


def _triangle_angles(edges, twice_area):
    """The three corner angles of every triangle, per corner (3F,).

    At every corner of a triangle ``|e1 x e2|`` is twice its area, so only
    the dot products of the two edges at the corner are new.
    """
    e01, e12, e20 = edges
    out = np.empty((twice_area.size, 3))
    # the angle at corner i lies between its outgoing edge and its reversed incoming one
    for i, (outgoing, incoming) in enumerate(((e01, e20), (e12, e01), (e20, e12))):
        dot = -(outgoing[0] * incoming[0] + outgoing[1] * incoming[1]
                + outgoing[2] * incoming[2])
        out[:, i] = np.arctan2(twice_area, dot)
    return out.ravel()


def _corner_angle_columns(topo, xyz):
    """The interior angle of every face corner, in radians."""
    a = topo.corner_verts
    d = _diff(xyz, a[topo.corner_next], a)  # each corner's outgoing edge
    back = tuple(-c[topo.corner_prev] for c in d)  # and its incoming edge, reversed
    cx, cy, cz = _cross(d, back)
    dot = d[0] * back[0] + d[1] * back[1] + d[2] * back[2]
    return np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)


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
        See :func:`vertex_normals_checked` for vertices without a normal.
    """
    return vertex_normals_checked(topo, positions, weighting)[0]


def _quad_corners(topo, xyz):
    """The positions of every quad's four corners, as columns: four (x, y, z) of (F,).

    Each corner is gathered once, and the angle and area formulas below read
    its neighbours in the face from these (no per-corner next/previous links).
    """
    q = topo.corner_verts.reshape(-1, 4)
    return [tuple(c[np.ascontiguousarray(q[:, j])] for c in xyz) for j in range(4)]


def _quad_angles(corners):
    """The four corner angles of every quad, per corner (4F,)."""
    out = np.empty((corners[0][0].size, 4))
    for j in range(4):
        here = corners[j]
        d = tuple(a - b for a, b in zip(corners[(j + 1) % 4], here))     # outgoing edge
        back = tuple(a - b for a, b in zip(corners[(j - 1) % 4], here))  # incoming, reversed
        cx, cy, cz = _cross(d, back)
        dot = d[0] * back[0] + d[1] * back[1] + d[2] * back[2]
        out[:, j] = np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)
    return out.ravel()


def _corner_sums(topo, area, angle):
    out = np.empty((topo.n_verts, 3))
    size = uniform_face_size(topo)
    cf = None if size is not None else topo.corner_face
    for k in range(3):
        if size is not None:  # every face has `size` corners: repeat, no gather
            w = np.repeat(area[k], size)
            if angle is not None:
                w *= angle
        else:
            w = area[k][cf] if angle is None else area[k][cf] * angle
        out[:, k] = np.bincount(topo.corner_verts, weights=w, minlength=topo.n_verts)
    return out


def vertex_normals_checked(topo, positions, weighting="ANGLE"):
    """Vertex normals, and how many vertices have none.

    A vertex whose weighted sum vanishes (all its faces have zero area, or
    their normals cancel) falls back to the area-weighted sum, then to +Z.

    Returns
    -------
    normals : (V, 3) float64
    undefined : int
        Vertices in some face that got the +Z fallback.
    """
    normals, undefined = _vertex_normals(topo, positions, weighting)
    return normals, int(np.count_nonzero(undefined))


def _vertex_normals(topo, positions, weighting):
    """:func:`vertex_normals_checked`, with the (V,) bool mask of the vertices
    that got the +Z fallback."""
    if weighting not in NORMAL_WEIGHTING:
        raise ValueError(f"unknown normal weighting {weighting!r}")
    xyz = _columns(positions)
    size = uniform_face_size(topo)
    if size == 3:  # one gather per corner serves the areas and the angles
        edges = _triangle_edges(topo, xyz)
        area = tuple(-0.5 * c for c in _cross(edges[0], edges[2]))  # (p1-p0) x (p2-p0) / 2
    elif size == 4:  # likewise
        corners = _quad_corners(topo, xyz)
        diagonals = (tuple(a - b for a, b in zip(corners[2], corners[0])),
                     tuple(a - b for a, b in zip(corners[3], corners[1])))
        area = tuple(0.5 * c for c in _cross(*diagonals))
    else:
        area = _face_area_columns(topo, xyz)
    unit = area
    if weighting != "AREA":
        length = np.sqrt(area[0] ** 2 + area[1] ** 2 + area[2] ** 2)
        scale = np.divide(1.0, length, out=np.zeros_like(length), where=length > 1e-300)
        unit = tuple(c * scale for c in area)
    angle = None
    if weighting == "ANGLE":
        angle = (_triangle_angles(edges, 2.0 * length) if size == 3
                 else _quad_angles(corners) if size == 4
                 else _corner_angle_columns(topo, xyz))
    sums = _corner_sums(topo, unit, angle)
    length = np.sqrt(np.einsum("ij,ij->i", sums, sums))
    undefined = np.zeros(topo.n_verts, dtype=bool)
    if not np.all(length > 1e-300):  # rare: zero-area faces, or vertices in no face
        used = topo.vert_face_count > 0
        weak = np.flatnonzero(used & ~(length > 1e-300))
        if weak.size and weighting != "AREA":
            sums[weak] = _corner_sums(topo, area, None)[weak]
            length[weak] = np.sqrt(np.einsum("ij,ij->i", sums[weak], sums[weak]))
        undefined = used & ~(length > 1e-300)
    return normalize(sums), undefined


def vertex_normals_at(topo, positions, verts, weighting="ANGLE"):
    """:func:`vertex_normals_checked` of a few vertices only.

    The normals of ``verts`` from their own faces: the faces around them are
    taken out as a small mesh, whose sums are those of the whole mesh at
    these vertices (the same faces, corners in the same order), so a fallback
    for a handful of vertices does not cost a pass over millions of faces.

    Parameters
    ----------
    topo : Topology
    positions : (V, 3) float
    verts : (k,) int
    weighting : {'ANGLE', 'AREA', 'UNIFORM'}

    Returns
    -------
    normals : (k, 3) float64
    undefined : int
        Of ``verts``, those in some face that got the +Z fallback.
    """
    verts = np.asarray(verts, dtype=np.int64)
    wanted = np.zeros(topo.n_verts, dtype=bool)
    wanted[verts] = True
    faces = np.unique(topo.corner_face[wanted[topo.corner_verts]])
    sizes = topo.face_sizes[faces]
    offsets = np.concatenate(([0], np.cumsum(sizes)))
    corners = np.repeat(topo.face_offsets[faces] - offsets[:-1], sizes) + np.arange(offsets[-1])
    used, local = np.unique(topo.corner_verts[corners], return_inverse=True)
    small = Topology(used.size, local.ravel(), offsets)
    normals, undefined = _vertex_normals(small, np.asarray(positions)[used], weighting)
    at = np.searchsorted(used, verts)
    return normals[at], int(np.count_nonzero(undefined[at]))


def _heaviest_entry_normal(table, normals, rows):
    """For each of ``rows``, the normal of its entry with the largest weight."""
    take = np.flatnonzero(np.isin(table.rows, rows))
    order = np.lexsort((-table.weights[take], table.rows[take]))
    r = table.rows[take][order]
    first = np.ones(r.size, dtype=bool)
    first[1:] = r[1:] != r[:-1]
    pick = dict(zip(r[first].tolist(), table.cols[take][order][first].tolist()))
    return np.asarray(normals)[[pick[int(x)] for x in rows]]


def linear_average(table, normals, count_fallbacks=False):
    """Subdivided normals by the linear rule: ``n' = normalize(S n)``.

    Where the weighted sum vanishes (normals that cancel out, e.g. the two
    sides of a thin sheet), the row takes the normal of its heaviest entry.

    Parameters
    ----------
    table : StencilTable
    normals : (table.n_cols, 3) float
    count_fallbacks : bool
        Also return how many rows fell back.

    Returns
    -------
    (table.n_rows, 3) float64, and the fallback count if asked
    """
    out = table.apply(normals)
    length = _row_norms(out)
    gone = np.flatnonzero(~(length > 1e-9))  # NaN too
    length[gone] = 1.0
    out /= length[:, None]  # in place: the sum is not needed any more
    if gone.size:
        out[gone] = normalize(_heaviest_entry_normal(table, normals, gone))
    return (out, int(gone.size)) if count_fallbacks else out


def opposed_rows(table, normals, averages):
    """Rows whose mask holds a normal more than 90 degrees from the row's average.

    The paper (§4.1) asks that the normals in a mask's support lie in a common
    hemisphere for the spherical average to be well defined; this checks the
    hemisphere centred on the linear average (a sufficient test).

    Returns
    -------
    (table.n_rows,) bool
    """
    n, a = _columns(normals), _columns(averages)
    cols, rows = table.cols, table.rows
    dots = n[0][cols] * a[0][rows] + n[1][cols] * a[1][rows] + n[2][cols] * a[2][rows]
    bad = np.zeros(table.n_rows, dtype=bool)
    bad[table.rows[(dots < -1e-9) & (table.weights != 0)]] = True  # equator: still fine
    return bad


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


def spherical_average(table, normals, tolerance=1e-6, max_iterations=20):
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

    Rows still moving keep iterating; converged rows are left alone.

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
    # rows with a single entry are exact already
    moving = table.entry_counts() > 1
    rows, cols, weights = table.rows, table.cols, table.weights
    iterations = 0
    while iterations < max_iterations:
        take = moving[rows]
        if not take.any():
            break
        iterations += 1
        rows, cols, weights = rows[take], cols[take], weights[take]
        logs = _log_map(n[rows], normals[cols])
        step = row_sums(rows, logs * weights[:, None], table.n_rows)
        active = np.flatnonzero(moving)
        new = _exp_map(n[active], step[active])
        moved = np.arccos(np.clip(np.einsum("ij,ij->i", new, n[active]), -1.0, 1.0))
        n[active] = new
        moving[active[moved <= tolerance]] = False
    return n, iterations


def normal_warnings(n_opposed=0, n_cancelled=0, undefined=0):
    """What the normal computation had to fall back on, as sentences.

    Parameters
    ----------
    n_opposed : int
        Spherical averages that kept the linear average (:func:`opposed_rows`).
    n_cancelled : int
        Subdivided normals that cancelled out (:func:`linear_average`).
    undefined : int
        Vertex normals that point along +Z (:func:`vertex_normals_checked`).

    Returns
    -------
    list of str
        One sentence per count above 0, in this order: undefined, cancelled,
        opposed.
    """
    out = []
    if undefined:
        out.append(f"{undefined} vertex normal(s) could not be defined (only zero-area faces "
                   "around them); they point along +Z")
    if n_cancelled:
        out.append(f"{n_cancelled} subdivided normal(s) cancelled out (the normals in their "
                   "mask point opposite ways) and took the normal of their heaviest mask "
                   "vertex: raise Normal Level to start from a finer mesh's normals")
    if n_opposed:
        out.append(f"{n_opposed} spherical average(s) kept the linear average: the normals in "
                   "their mask lie more than 90 degrees from their mean, so they share no "
                   "hemisphere around it (paper §4.1); raise Normal Level to start from a "
                   "finer mesh's normals")
    return out


def flipped_faces(base, base_positions, fine, face_origin, positions):
    """Faces of the finest level whose normal points against their base face's.

    Butterfly interpolates, and on closed bumps its edge points overshoot so
    far that refined faces turn inside out (the reference implementation does
    the same: it is the scheme); renderers and game engines that cull back
    faces then show holes.

    Parameters
    ----------
    base : Topology
        The base mesh (level 0).
    base_positions : (V, 3) float
    fine : Topology
        The finest level.
    face_origin : (F',) int
        The base face under every face of ``fine`` (:attr:`.plan.Plan.face_origin`).
    positions : (V', 3) float
        Positions of the finest level.

    Returns
    -------
    int
        The number of fine faces whose vector area has a negative dot product
        with their base face's.  Counted a block of fine faces at a time
        (:data:`.stencils.CORNER_BLOCK` corners): at 1.5M faces out the
        whole-level arrays of areas and gathered base areas were 72 MB, the
        largest a Butterfly run made.
    """
    if fine is base:
        return 0
    coarse = _face_area_columns(base, _columns(base_positions))
    xyz = _columns(positions)  # views when column-major (a level's positions are)
    size = uniform_face_size(fine)
    if size is None:  # not refined by a scheme: one block
        return _count_against(_face_area_columns(fine, xyz), coarse, face_origin)
    q, faces = fine.corner_verts.reshape(-1, size), CORNER_BLOCK // size
    # twice the vector areas (the sign is all that counts), of one block at a time
    return sum(_count_against(_cross(*_face_sides(q[a:a + faces], xyz)), coarse,
                              face_origin[a:a + faces]) for a in range(0, q.shape[0], faces))


def _count_against(fine, coarse, origin):
    """How many of the ``fine`` vector areas point against their ``coarse`` ones."""
    dot = sum(f * c[origin] for f, c in zip(fine, coarse))
    return int(np.count_nonzero(dot < 0))


def flipped_warning(n_flipped, n_faces, scheme_label="Butterfly"):
    """The warning for :func:`flipped_faces` (an empty list when none flipped).

    Parameters
    ----------
    n_flipped, n_faces : int
    scheme_label : str

    Returns
    -------
    list of str
    """
    if not n_flipped:
        return []
    return [f"{scheme_label} turned {n_flipped} of {n_faces} faces inside out (their normals "
            "point against their input face's), which back-face culling shows as holes: use "
            "Loop, or a lower level"]
