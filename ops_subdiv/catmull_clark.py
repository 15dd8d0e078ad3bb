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
from .creases import UncreasedVertices, VertexMix
from .errors import SubdivisionError
from .refinement import face_corner_pairs, quad_split, uniform_face_size
from .stencils import StencilBuilder, TablelessMap, kept, scratch
from .topology import both_sides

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
        pinned = (topo.boundary_vert & (topo.vert_face_count == 1)
                  if boundary_smooth == "PRESERVE_CORNERS" else None)
        mix = VertexMix(topo, edge_sharpness, vertex_sharpness, pinned)
        if not mix.creased and uniform_face_size(topo) == 4:
            level.stencil = QuadMask(topo, mix)  # no table: the masks applied as they are
        else:
            level.stencil = level_table(topo, mix)
        mix.pass_down(level, topo)
    return level


def level_table(topo, mix):
    """The Catmull-Clark map of one level as a table (the masks of the module's docstring).

    Parameters
    ----------
    topo : Topology
        The coarse level (``V`` vertices, ``E`` edges, ``F`` faces).
    mix : VertexMix
        Its vertices' rules and edges' crease weights.

    Returns
    -------
    StencilTable
        ``(V + E + F, V)``: updated old vertices, then edge points in edge
        order, then face points; laid out in row blocks for threads.
    """
    v, e, f = topo.n_verts, topo.n_edges, topo.n_faces
    cv, ce = topo.corner_verts, topo.corner_edge
    b = StencilBuilder(v + e + f, v)
    inv_m = 1.0 / topo.face_sizes[topo.corner_face]  # per corner: 1 / size of its face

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
    return b.build(blocks=True)  # applied: laid out for threads now


class QuadMask(TablelessMap):
    """The Catmull-Clark map of an all-quad level without creases, applied without a table.

    Every level after the first is all quads, and without creases every vertex
    takes one mask whole (:class:`.creases.UncreasedVertices`).
    :meth:`apply` forms the masks from the connectivity, per column: every
    face point is the mean of its four corners, every edge point 1/4 of its
    ends and of its two face points (the midpoint on a boundary), every
    smooth vertex ``(n - 2) / n`` of itself and ``1 / n**2`` of its edge
    neighbours and face points.  That is the table's map (:func:`level_table`)
    with the face points summed once instead of folded into every row, so no
    table of about 6 entries per refined vertex is built or kept: at 500k
    faces out, 3.1M entries, 75 MB, and 0.13-0.17 s to build.  The values
    agree with the table's to rounding (the sums are formed in another order)
    and are the same whatever the thread count.  The table is built on first
    read of its entries (:class:`.stencils.TablelessMap`: the spherical
    average, the deforming result's gathers).

    Parameters
    ----------
    topo : Topology
        All quads.
    mix : VertexMix
        Without creases (``mix.creased`` False).
    """

    def __init__(self, topo, mix):
        v, e = topo.n_verts, topo.n_edges
        self.n_rows, self.n_cols = v + e + topo.n_faces, v
        self._work = 3 * topo.n_corners
        self._parts = (topo, mix)
        self._corner_verts = topo.corner_verts
        # a quad's corners are 4 f .. 4 f + 3 (-1 stays -1: no second face)
        self._edge_faces = both_sides(topo.edge_corners >> 2)
        self._vertices = UncreasedVertices(topo, mix, lambda n: (n - 2.0) / n,
                                           lambda n: 1.0 / (n * n))

    def _whole_table(self):
        return level_table(*self._parts)

    def _column(self, x, out):
        v, cv = self.n_cols, self._corner_verts
        f0, f1 = self._edge_faces
        e = f0.size
        face_points = out[v + e:]
        corners = np.take(x, cv, out=scratch(cv.size), mode="clip").reshape(-1, 4)
        # three adds of strided columns: np.add.reduce along rows of 4 takes 3.5x as long
        # (8.1 against 2.3 ms for 504k faces), for the same sums in the same order
        np.add(corners[:, 0], corners[:, 1], out=face_points)
        face_points += corners[:, 2]
        face_points += corners[:, 3]
        face_points *= 0.25
        edge_points = out[v:v + e]
        ring = self._vertices.ends(x, edge_points)
        # the vertices: their edge neighbours and face points, weighed
        faces = cv.reshape(-1, 4)
        for i in range(4):  # every face's point to its four vertices, no repeated copy
            ring += np.bincount(faces[:, i], weights=face_points, minlength=v)
        self._vertices.into(x, ring, out[:v])
        # the edge points last: their ends' sum is in place, their face points are done
        boundary = self._vertices.boundary_edges
        mid = 0.5 * edge_points[boundary]
        edge_points += face_points[f0]
        edge_points += face_points[f1]
        edge_points *= 0.25
        edge_points[boundary] = mid
