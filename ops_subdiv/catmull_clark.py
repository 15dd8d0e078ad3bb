"""Catmull-Clark subdivision (Catmull & Clark 1978), any polygons, with boundaries.

Masks for a face of ``m`` corners and an interior vertex of valence ``n``
(``n`` edges and ``n`` faces)::

    face point          interior edge point               interior vertex
    1/m at each         1/4 at each end, plus each        (n - 2) / n at the vertex,
    corner              face's point with 1/4             1/n**2 at each neighbour,
                        (i.e. 1/(4 m) at its corners)     each face's point with 1/n

    boundary edge point      boundary vertex ('ALL')     corner ('PRESERVE_CORNERS')
    1/2 --- 1/2              1/8 -- 3/4 -- 1/8            1 (stays put)

Boundaries follow the cubic B-spline curve rules (paper Fig. 3).  With
``boundary_smooth='ALL'`` (Blender's default) every boundary vertex takes the
curve rule; with ``'PRESERVE_CORNERS'`` a boundary vertex with only one face
(two boundary edges meeting at a corner) is kept in place, as Blender's
Subdivision Surface modifier does with the same setting.  The result is an
all-quad mesh; the face point of every non-quad face becomes an extraordinary
vertex.

Reference: E. Catmull and J. Clark, *Recursively generated B-spline surfaces
on arbitrary topological meshes*, Computer-Aided Design 10(6), 1978.
"""

import numpy as np

from .errors import SubdivisionError
from .loop import add_boundary_curve_rule
from .refinement import face_corner_pairs, quad_split
from .stencils import StencilBuilder

BOUNDARY_SMOOTH = ("ALL", "PRESERVE_CORNERS")


def refine(topo, boundary_smooth="ALL"):
    """One level of Catmull-Clark subdivision.

    Parameters
    ----------
    topo : Topology
        Any polygon mesh (``V`` vertices, ``E`` edges, ``F`` faces).
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}

    Returns
    -------
    Refinement
        ``stencil`` is the ``(V + E + F, V)`` Catmull-Clark map: updated old
        vertices, then edge points in edge order, then face points.
    """
    if boundary_smooth not in BOUNDARY_SMOOTH:
        raise SubdivisionError(
            f"boundary_smooth must be one of {', '.join(BOUNDARY_SMOOTH)}; got {boundary_smooth!r}")
    level = quad_split(topo)
    v, e, f = topo.n_verts, topo.n_edges, topo.n_faces
    cv, ce = topo.corner_verts, topo.corner_edge
    b = StencilBuilder(v + e + f, v)
    inv_m = 1.0 / topo.face_sizes[topo.corner_face]  # per corner: 1 / size of its face

    # face points: the centroid
    b.add(v + e + topo.corner_face, cv, inv_m)

    # edge points.  Interior: 1/4 of each end plus 1/4 of each face point; the
    # ends' share of the face points is folded into their weight, so every
    # coarse vertex appears once: ends 1/4 + 1/(4 m0) + 1/(4 m1), the other
    # corners of face i 1/(4 m_i).  Boundary: the midpoint.
    inner = ~topo.boundary_edge
    rows = v + np.arange(e)
    ec = topo.edge_corners
    inv_m0 = inv_m[ec[:, 0]]
    inv_m1 = np.where(inner, inv_m[np.maximum(ec[:, 1], 0)], 0.0)
    ends = np.where(inner, 0.25 * (1.0 + inv_m0 + inv_m1), 0.5)
    b.add(rows, topo.edges[:, 0], ends)
    b.add(rows, topo.edges[:, 1], ends)
    pc, pd, pm = face_corner_pairs(topo, first=2)
    take = inner[ce[pc]]
    b.add(rows[ce[pc[take]]], cv[pd[take]], 0.25 / pm[take])

    # interior vertices of valence n: (n - 2)/n of itself, 1/n^2 of each
    # neighbour and 1/n^2 of each face point, folded the same way: itself
    # (n - 2)/n + sum_f 1/(n^2 m_f); a neighbour 1/n^2 (1 + 1/m0 + 1/m1) over
    # the two faces of their edge; a corner of face f not next to the vertex
    # 1/(n^2 m_f).
    n = topo.valence.astype(np.float64)
    interior = (~topo.boundary_vert) & (topo.valence > 0)
    iv = np.flatnonzero(interior)
    face_share = np.bincount(cv, weights=inv_m, minlength=v)
    b.add(iv, iv, (n[iv] - 2.0) / n[iv] + face_share[iv] / n[iv] ** 2)
    along = 1.0 + inv_m0 + inv_m1
    for src, dst in ((topo.edges[:, 0], topo.edges[:, 1]), (topo.edges[:, 1], topo.edges[:, 0])):
        t = interior[src]
        b.add(src[t], dst[t], along[t] / n[src[t]] ** 2)
    pc, pd, pm = face_corner_pairs(topo, first=2, skip_end=1)
    owner = cv[pc]
    t = interior[owner]
    b.add(owner[t], cv[pd[t]], 1.0 / (n[owner[t]] ** 2 * pm[t]))

    # boundary vertices and corners
    smooth = topo.boundary_vert.copy()
    if boundary_smooth == "PRESERVE_CORNERS":
        corner = topo.boundary_vert & (topo.vert_face_count == 1)
        smooth &= ~corner
        cv = np.flatnonzero(corner)
        b.add(cv, cv, 1.0)
    add_boundary_curve_rule(b, topo, smooth)
    loose = np.flatnonzero(topo.valence == 0)
    b.add(loose, loose, 1.0)

    level.stencil = b.build()
    return level
