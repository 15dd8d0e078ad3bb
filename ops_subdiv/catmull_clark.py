"""Catmull-Clark subdivision (Catmull & Clark 1978), any polygons, with boundaries.

Masks for a face of ``m`` corners and an interior vertex of valence ``n``
(``n`` edges and ``n`` faces)::

    face point          interior edge point               interior vertex
    1/m at each         1/4 at each end, plus each        (n - 2) / n at the vertex,
    corner              face's point with 1/4             1/n**2 at each neighbour,
                        (i.e. 1/(4 m) at its corners)     each face's point with 1/n

    boundary edge point      boundary vertex ('ALL')     corner ('PRESERVE_CORNERS')
    1/2 --- 1/2              1/8 -- 3/4 -- 1/8            1 (stays put)

Boundaries follow the cubic B-spline curve rules (normals on boundaries:
Alexa & Boubekeur 2008, Fig. 3).  With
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

from .clock import NO_CLOCK
from .creases import VertexMix
from .errors import SubdivisionError
from .refinement import face_corner_pairs, quad_split, uniform_face_size
from .stencils import StencilBuilder, kept

BOUNDARY_SMOOTH = ("ALL", "PRESERVE_CORNERS")


def refine(topo, boundary_smooth="ALL", edge_sharpness=None, vertex_sharpness=None,
           clock=NO_CLOCK):
    """One level of Catmull-Clark subdivision, with semi-sharp creases.

    Parameters
    ----------
    topo : Topology
        Any polygon mesh (``V`` vertices, ``E`` edges, ``F`` faces).
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
        Boundary corners (vertices with one face) smoothed, or kept in place.
    edge_sharpness : (E,) float, optional
        Crease sharpness of every edge (0 = smooth; OpenSubdiv's units: an
        edge of sharpness ``s`` stays a crease for ``s`` levels).
    vertex_sharpness : (V,) float, optional
        Corner sharpness of every vertex.
    clock : Clock, optional
        Times the split as ``'topology'`` and the masks as ``'stencils'``
        (:mod:`.clock`).

    Returns
    -------
    Refinement
        ``stencil`` is the ``(V + E + F, V)`` Catmull-Clark map: updated old
        vertices, then edge points in edge order, then face points.  With
        sharpness, ``child_edge_sharpness`` and ``child_vertex_sharpness``
        hold the child level's (uniform rule: one less per level).

    Raises
    ------
    SubdivisionError
        If ``boundary_smooth`` is not one of :data:`BOUNDARY_SMOOTH`.

    Notes
    -----
    Semi-sharp creases (DeRose, Kass & Truong 1998, as in OpenSubdiv):

    * an edge point of sharpness ``s`` is ``w`` times the midpoint plus
      ``1 - w`` times the smooth point, ``w = min(s, 1)``;
    * a vertex takes the smooth (0 or 1 creased edges: dart), crease (2: 3/4
      of itself, 1/8 of each neighbour along them) or corner (more, or a
      vertex sharpness > 0: it stays) rule; where the rule changes from this
      level to the next, the two masks are blended with the mean sharpness of
      what turns smooth (clamped to 1).
    """
    if boundary_smooth not in BOUNDARY_SMOOTH:
        raise SubdivisionError(
            f"boundary_smooth must be one of {', '.join(BOUNDARY_SMOOTH)}; got {boundary_smooth!r}")
    with clock("topology"):
        level = quad_split(topo)
    with clock("stencils"):
        v, e, f = topo.n_verts, topo.n_edges, topo.n_faces
        cv, ce = topo.corner_verts, topo.corner_edge
        b = StencilBuilder(v + e + f, v)
        inv_m = 1.0 / topo.face_sizes[topo.corner_face]  # per corner: 1 / size of its face
        pinned = (topo.boundary_vert & (topo.vert_face_count == 1)
                  if boundary_smooth == "PRESERVE_CORNERS" else None)
        mix = VertexMix(topo, edge_sharpness, vertex_sharpness, pinned)

        # face points: the centroid
        b.add(v + e + topo.corner_face, cv, inv_m)

        # edge points.  Smooth interior: 1/4 of each end plus 1/4 of each face point;
        # the ends' share of the face points is folded into their weight, so every
        # coarse vertex appears once: ends 1/4 + 1/(4 m0) + 1/(4 m1), the other
        # corners of face i 1/(4 m_i).  Boundary: the midpoint.  Creases: blended.
        inner = ~topo.boundary_edge
        w = mix.edge_weight
        rows = v + np.arange(e)
        ec = topo.edge_corners
        inv_m0 = inv_m[ec[:, 0]]
        inv_m1 = np.where(inner, inv_m[np.maximum(ec[:, 1], 0)], 0.0)
        ends = (1.0 - w) * 0.25 * (1.0 + inv_m0 + inv_m1) + w * 0.5
        b.add(rows, topo.edges[:, 0], ends)
        b.add(rows, topo.edges[:, 1], ends)
        pc, pd, pm = face_corner_pairs(topo, first=2)
        edge = ce[pc]
        edge, pd, pm = kept(inner[edge] & (w[edge] < 1.0), edge, pd, pm)
        if mix.creased:
            b.add(v + edge, cv[pd], (1.0 - w[edge]) * 0.25 / pm)
        else:  # w = 0 inside; one scalar weight when every face has the same size
            b.add(v + edge, cv[pd], 0.25 / (uniform_face_size(topo) or pm))

        # vertices: smooth, crease and corner masks in the proportions of `mix`
        # smooth part, for interior vertices of valence n: (n - 2)/n of itself,
        # 1/n^2 of each neighbour and of each face point, folded as for edges
        n = topo.valence.astype(np.float64)
        cs = mix.smooth
        iv = np.flatnonzero(cs > 0)
        face_share = np.bincount(cv, weights=inv_m, minlength=v)
        b.add(iv, iv, cs[iv] * ((n[iv] - 2.0) / n[iv] + face_share[iv] / n[iv] ** 2))
        along = 1.0 + inv_m0 + inv_m1
        for src, dst in ((topo.edges[:, 0], topo.edges[:, 1]), (topo.edges[:, 1], topo.edges[:, 0])):
            src, dst, share = kept(cs[src] > 0, src, dst, along)
            b.add(src, dst, cs[src] * share / n[src] ** 2)
        pc, pd, pm = face_corner_pairs(topo, first=2, skip_end=1)
        owner = cv[pc]
        owner, pd, pm = kept(cs[owner] > 0, owner, pd, pm)
        b.add(owner, cv[pd], cs[owner] / (n[owner] ** 2 * pm))

        mix.add_crease_and_corner_masks(b, topo)

        level.stencil = b.build(blocks=True)  # applied: laid out for threads now
        mix.pass_down(level, topo)
    return level
