"""Limit positions and exact limit normals: one more stencil table at the finest level.

Catmull-Clark and Loop surfaces are the limits of their refinements.  A vertex
of level ``k`` converges to a point that an affine *limit mask* of its one-ring
gives directly, and the surface's two tangents there are two more masks of the
same ring (the eigenvectors of the subdivision matrix: Halstead, Kass & DeRose
1993; Biermann, Levin & Zorin 2000 at creases and boundaries).  The masks are
those of OpenSubdiv's ``Sdc::Scheme`` (``assign*LimitMask`` and
``assign*LimitTangentMasks``), which ``Far::PrimvarRefiner::Limit`` applies;
the tests check this module against it.

Position masks, ``n`` the vertex's faces (its valence inside)::

    Catmull-Clark smooth   vertex n / (n + 5), each edge neighbour 4 / (n (n + 5)),
                           each face's opposite corner 1 / (n (n + 5));
                           n = 4: 1/36 [1 4 1; 4 16 4; 1 4 1]
    Loop smooth            vertex 1 - n chi, each neighbour chi,
                           chi = 1 / (n + 3 / (8 beta(n))) (Loop 1987, beta of :mod:`.loop`);
                           n = 6: 1/2 and 1/12
    crease and boundary    2/3 of the vertex, 1/6 of each neighbour along the crease
                           (the limit of the cubic B-spline curve rule)
    corner                 the vertex itself

The vertex's rule (smooth, crease, corner: :mod:`.creases`) is the one of the
finest level, as OpenSubdiv's: an edge whose sharpness has not decayed to 0 by
then counts as a crease.  Boundary edges are infinitely sharp; with
``boundary_smooth='PRESERVE_CORNERS'`` a boundary vertex of one face is a
corner.  Vertices in no face stay.  One departure from OpenSubdiv: a smooth
Catmull-Clark vertex of two faces takes the general mask (n = 2), which is
where refinement takes it (and where Blender's modifier puts it), while
``Far::PrimvarRefiner::Limit`` leaves it in place.

The subdivided normals of Alexa & Boubekeur (2008, §3) are a field refined with
the same masks as positions, so its limit is given by the same limit mask
(:func:`.pipeline.evaluate` then normalizes, or takes the spherical average of
§3).  The surface normals that the blend of §4.2 mixes in are the exact
normals of the limit surface, ``normalize(t1 x t2)`` from the two tangent
masks (:meth:`LimitStencils.surface_normals`), where the paper's Fig. 2 and 5
used the normals of the refined mesh.

Modified Butterfly interpolates: its vertices already lie on its surface, so
it has no limit step (:data:`LIMIT_SCHEMES`).
"""

from functools import cached_property, lru_cache

import numpy as np

from . import stencils, threads
from .creases import CORNER, CREASE, SHARPNESS_INFINITE, SMOOTH, vertex_rules
from .loop import loop_beta
from .normals import normalize, vertex_normals_at
from .refinement import uniform_face_size
from .schemes import SCHEMES
from .stencils import StencilBuilder, table_from_pieces
from .topology import COUNT, INDEX, Topology

#: The schemes whose vertices move to a limit (Butterfly interpolates).
LIMIT_SCHEMES = ("LOOP", "CATMULL_CLARK")


def finest_face_size(scheme):
    """int: the size of every face a level of ``scheme`` refines to (3 for the
    schemes of triangles, 4 for Catmull-Clark's quads)."""
    return SCHEMES[scheme].refined_face_size


def finest_sharpness(levels):
    """Edge and vertex sharpness left at the finest level (None without creases).

    Parameters
    ----------
    levels : list of Refinement
        As :func:`.schemes.refine_all` returns them.

    Returns
    -------
    edge_sharpness : (E,) float or None
    vertex_sharpness : (V,) float or None
    """
    last = levels[-1]
    return (getattr(last, "child_edge_sharpness", None),
            getattr(last, "child_vertex_sharpness", None))


def limit_rules(topo, scheme, boundary_smooth="ALL", edge_sharpness=None,
                vertex_sharpness=None):
    """The limit rule of every vertex and which edges are sharp.

    Parameters
    ----------
    topo : Topology
        The finest level (quads for Catmull-Clark, triangles for Loop).
    scheme : {'LOOP', 'CATMULL_CLARK'}
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
        Catmull-Clark's boundary rule (Loop ignores it).
    edge_sharpness, vertex_sharpness : (E,), (V,) float, optional
        Sharpness left at this level (:func:`finest_sharpness`).

    Returns
    -------
    rule : (V,) int8
        ``SMOOTH`` (a dart too), ``CREASE`` or ``CORNER`` of :mod:`.creases`.
    sharp : (E,) bool
        Boundary edges and edges with sharpness above 0.
    """
    sharp = topo.boundary_edge.copy()
    if edge_sharpness is not None:
        sharp |= np.asarray(edge_sharpness) > 0
    vs = np.zeros(topo.n_verts) if vertex_sharpness is None else np.array(
        vertex_sharpness, dtype=np.float64)
    vs[topo.vert_face_count == 0] = np.inf  # loose vertices stay
    if scheme == "CATMULL_CLARK" and boundary_smooth == "PRESERVE_CORNERS":
        vs[topo.boundary_vert & (topo.vert_face_count == 1)] = np.inf
    rule = vertex_rules(topo, np.where(sharp, np.inf, 0.0), vs)
    return rule, sharp


class LimitStencils:
    """The limit masks of one finest level.

    Parameters
    ----------
    topo : Topology
        The finest level.
    scheme : {'LOOP', 'CATMULL_CLARK'}
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
    edge_sharpness, vertex_sharpness : (E,), (V,) float, optional
        Sharpness left at this level.

    Attributes
    ----------
    position : LimitMask
        ``(V, V)``: the limit point of every vertex from the level's vertices
        (applied like a stencil table, without building one).
    rule : (V,) int8
        Every vertex's rule (:func:`limit_rules`).
    tangents : TangentMasks
        The two tangent masks (built on first use, see :meth:`surface_normals`).

    Notes
    -----
    The masks of the finest level's rule are exact where that rule stays for
    ever: smooth vertices without sharp edges, creases, corners.  A *dart*
    (one infinitely sharp edge) and a vertex whose semi-sharp sharpness has
    not decayed by the finest level change their masks level by level, so
    their rows are found by refining on: the vertex's own ring of faces is
    refined with the scheme until its sharpness is 0 (each step a small
    matrix, :func:`ring_matrix`), and then takes the smooth masks, or, for
    a dart, the eigenvectors of its ring's subdivision matrix (the limit is
    the dominant left eigenvector, the tangents the two subdominant ones).
    OpenSubdiv's ``Limit()`` takes the finest level's masks there instead;
    Blender's modifier, whose patches isolate these vertices, agrees with
    the refined-on rows as its quality rises.
    """

    def __init__(self, topo, scheme, boundary_smooth="ALL", edge_sharpness=None,
                 vertex_sharpness=None, levels=0):
        if scheme not in LIMIT_SCHEMES:
            raise ValueError(f"{scheme} has no limit masks (it interpolates)")
        self.topo, self.scheme, self.boundary_smooth = topo, scheme, boundary_smooth
        self.rule, self.sharp = limit_rules(topo, scheme, boundary_smooth, edge_sharpness,
                                            vertex_sharpness)
        # sharpness from OpenSubdiv's infinite (10) on never decays to 0
        self._infinite = SHARPNESS_INFINITE - levels
        self._edge_sharpness, self._vertex_sharpness = edge_sharpness, vertex_sharpness
        self.position = LimitMask(self)

    @cached_property
    def corner_ring(self):
        """Every corner's two ring vertices: the next corner's vertex (an edge
        neighbour of the corner's vertex) and, for quads, the opposite corner's
        (None for Loop).

        Returns
        -------
        after, opposite : (C,) int
            Made by shifting the corners inside their faces when all faces have
            the scheme's size (no gather), else through ``corner_next``.
        """
        topo = self.topo
        cv = topo.corner_verts
        size = finest_face_size(self.scheme)
        if uniform_face_size(topo) == size:
            faces = cv.reshape(-1, size)
            after = np.empty_like(faces)
            after[:, :-1], after[:, -1] = faces[:, 1:], faces[:, 0]
            opposite = None
            if size == 4:
                opposite = np.empty_like(faces)
                opposite[:, :2], opposite[:, 2:] = faces[:, 2:], faces[:, :2]
                opposite = opposite.ravel()
            return after.ravel(), opposite
        nxt = topo.corner_next
        return cv[nxt], (cv[nxt[nxt]] if size == 4 else None)

    # -- darts and semi-sharp vertices: refined on ---------------------------
    @cached_property
    def refined_on(self):
        """The vertices whose rows come from refining their ring on (see the Notes).

        Returns
        -------
        verts : (k,) int
        ring : (k, m) int
            Each vertex's ring in OpenSubdiv's order: the vertex, its edge
            neighbours by rank, then (Catmull-Clark) its faces' opposite
            corners; -1 past a smaller ring's end.
        masks : (3, k, m) float
            Position, first and second tangent weights of the ring.
        one_plane : (k,) bool
            Whether the tangents are the surface's (not on an interior crease,
            whose two sides keep the finest level's tangents).
        """
        topo = self.topo
        empty = (np.zeros(0, dtype=INDEX), np.zeros((0, 1), dtype=INDEX), np.zeros((3, 0, 1)),
                 np.zeros(0, dtype=bool))
        if self._edge_sharpness is None and self._vertex_sharpness is None:
            return empty
        inf = self._infinite
        es = (np.zeros(topo.n_edges) if self._edge_sharpness is None
              else np.asarray(self._edge_sharpness, dtype=np.float64))
        vs = (np.zeros(topo.n_verts) if self._vertex_sharpness is None
              else np.asarray(self._vertex_sharpness, dtype=np.float64))
        es = np.where(topo.boundary_edge | (es >= inf), np.inf, es)
        ends = topo.edges.ravel()
        n_inf = np.bincount(ends, weights=np.repeat(np.isinf(es), 2), minlength=topo.n_verts)
        n_semi = np.bincount(ends, weights=np.repeat((es > 0) & np.isfinite(es), 2),
                             minlength=topo.n_verts)
        semi_v = (vs > 0) & (vs < inf)
        # smooth, a dart or a crease in the end (no corner), but not settled here
        boundary = topo.boundary_vert
        candidates = (vs < inf) & (n_inf <= 2) & (topo.vert_face_count > 0) & (
            (n_semi > 0) | semi_v | ((n_inf == 1) & ~boundary))
        if self.scheme == "CATMULL_CLARK" and self.boundary_smooth == "PRESERVE_CORNERS":
            candidates &= ~(boundary & (topo.vert_face_count == 1))  # pinned: they stay
        if not candidates.any():
            return empty
        candidates &= self._ring_walk[2]  # one fan
        verts = np.flatnonzero(candidates)
        if verts.size == 0:
            return empty
        rank, _ = self.rings
        cv, nxt, prv = topo.corner_verts, topo.corner_next, topo.corner_prev
        c = np.flatnonzero(candidates[cv])
        c = c[np.lexsort((rank[c], cv[c]))]  # by vertex, then counter-clockwise
        n = topo.vert_face_count[verts]
        on_boundary = boundary[verts]
        n_edges = n + on_boundary
        cc = self.scheme == "CATMULL_CLARK"
        width = 1 + int(n_edges.max()) + (int(n.max()) if cc else 0)
        ring = np.full((verts.size, width), -1, dtype=INDEX)
        ring[:, 0] = verts
        start = np.concatenate([[0], np.cumsum(n)[:-1]])
        place = np.arange(c.size) - np.repeat(start, n)
        row = np.repeat(np.arange(verts.size), n)
        ring[row, 1 + place] = cv[nxt[c]]
        last = c[start + n - 1]
        ring[on_boundary, 1 + n[on_boundary]] = cv[prv[last[on_boundary]]]
        if cc:
            ring[row, 1 + np.repeat(n_edges, n) + place] = cv[nxt[nxt[c]]]
        edge_r = np.full((verts.size, int(n_edges.max())), np.inf)
        edge_r[row, place] = es[topo.corner_edge[c]]  # a boundary's last edge: infinite
        vert_r = vs[verts]
        masks = np.zeros((3, verts.size, width))
        one_plane = np.zeros(verts.size, dtype=bool)
        keys = {}
        for i in range(verts.size):
            key = (int(n[i]), bool(on_boundary[i]), tuple(edge_r[i, :n_edges[i]].tolist()),
                   float(vert_r[i]))
            keys.setdefault(key, []).append(i)
        for (faces, at_boundary, sharpness, vertex), rows in keys.items():
            m, plane = refined_on_masks(self.scheme, faces, at_boundary, sharpness, vertex,
                                        self.boundary_smooth)
            masks[:, rows, :m.shape[1]] = m[:, None, :]
            one_plane[rows] = plane
        return verts, ring, masks, one_plane

    # -- tangents and normals ----------------------------------------------
    @cached_property
    def rings(self):
        """Every corner's place around its vertex, counter-clockwise as in OpenSubdiv.

        Returns
        -------
        rank : (C,) int
            ``i`` of the corner's face in its vertex's ring: face ``i`` lies
            between edge ``i`` (its corner's outgoing edge) and edge ``i + 1``
            (its incoming edge); a boundary vertex starts at its leading
            boundary edge.
        first : (V,) int
            The corner of rank 0 of every vertex (-1 for a vertex in no face).
        """
        return self._ring_walk[:2]

    @cached_property
    def _ring_walk(self):
        return corner_ranks(self.topo)

    @cached_property
    def tangent_rule(self):
        """The rule of the tangent masks: :attr:`rule`, but the corner masks where
        the faces around a vertex are not one fan (:func:`corner_ranks`) and at
        a smooth Catmull-Clark vertex of two faces (as OpenSubdiv has it), and
        smooth (one tangent plane) where the rows are refined on and give one."""
        disk = self._ring_walk[2]
        if self.scheme == "CATMULL_CLARK":  # two faces: the smooth tangents cancel out
            disk = disk & ~((self.rule == SMOOTH) & (self.topo.vert_face_count == 2))
        rule = np.where(disk, self.rule, CORNER).astype(np.int8)
        verts, _, _, one_plane = self.refined_on
        rule[verts[one_plane]] = SMOOTH  # one tangent plane, from the refined-on rows
        return rule

    @cached_property
    def tangents(self):
        """:class:`TangentMasks`: the two tangent masks (OpenSubdiv's; refined on at
        darts and semi-sharp vertices)."""
        ring, t1, t2 = self._tangent_tables()
        return TangentMasks(ring, with_refined_rows(t1, self.refined_on, 1),
                            with_refined_rows(t2, self.refined_on, 2))

    @cached_property
    def _second_sector(self):
        """Interior crease vertices and the second tangent of their other side."""
        return self._other_side_table()

    @cached_property
    def _sector_corners(self):
        """For the corners of crease vertices: sector (0 or 1), place in it and its size."""
        topo, rule = self.topo, self.tangent_rule
        rank, _ = self.rings
        c = np.flatnonzero(rule[topo.corner_verts] == CREASE)
        vert = topo.corner_verts[c]
        n = topo.vert_face_count
        lead_sharp = self.sharp[topo.corner_edge[c]]
        # the two crease edges of an interior vertex: the smallest and largest rank
        # of a corner whose outgoing edge is sharp (a boundary vertex: 0 and n)
        a = np.full(topo.n_verts, np.iinfo(INDEX).max, dtype=INDEX)
        bmax = np.full(topo.n_verts, -1, dtype=INDEX)
        np.minimum.at(a, vert[lead_sharp], rank[c][lead_sharp])
        np.maximum.at(bmax, vert[lead_sharp], rank[c][lead_sharp])
        boundary = topo.boundary_vert
        b_end = np.where(boundary, n, bmax)
        r = rank[c]
        first_side = (r >= a[vert]) & (r < b_end[vert])
        sector = np.where(first_side, 0, 1).astype(np.int8)
        size_first = b_end - a
        start = np.where(first_side, a[vert], b_end[vert])
        size = np.where(first_side, size_first[vert], n[vert] - size_first[vert])
        place = (r - start) % n[vert]
        return c, sector, place, size

    def _tangent_tables(self):
        topo, rule, scheme = self.topo, self.tangent_rule, self.scheme
        v = topo.n_verts
        cv, nxt, prv = topo.corner_verts, topo.corner_next, topo.corner_prev
        rank, _ = self.rings
        cc = scheme == "CATMULL_CLARK"

        # smooth: tan1 = sum cos(i theta) (edge i) [+ face weights]; tan2 = tan1 turned
        # back one face (Catmull-Clark) or the sines (Loop): assignSmoothLimitTangentMasks.
        # Both masks read the same ring, so its entries are kept once, per corner, with
        # two weights each (the refined-on rows are left to the tables below)
        smooth = rule == SMOOTH
        verts, _, _, one_plane = self.refined_on
        smooth[verts[one_plane]] = False
        ring = _smooth_ring(topo, smooth, rank, scheme, self.corner_ring)

        t1, t2 = StencilBuilder(v, v), StencilBuilder(v, v)

        # crease (first sector): along the crease and across it into the sector
        c, sector, place, size = self._sector_corners
        one = sector == 0
        self._add_crease(t1, t2, c[one], place[one], size[one])

        # corners: the two edges of the first face (OpenSubdiv's corner masks)
        rows = np.flatnonzero(rule == CORNER)
        _, first = self.rings
        rows = rows[first[rows] >= 0]
        fc = first[rows]
        scale = 1.0 if cc else 3.0
        for builder, other in ((t1, cv[nxt[fc]]), (t2, cv[prv[fc]])):
            builder.add(rows, rows, -scale)
            builder.add(rows, other, scale)
        return ring, t1.build(), t2.build()

    def _add_crease(self, t1, t2, c, place, size, rows=None):
        """Crease tangent masks of the sectors that the corners ``c`` lie in.

        ``place`` is each corner's face in its sector (0 = the face after the
        leading crease edge) and ``size`` the sector's number of faces; rows
        are the corners' vertices unless ``rows`` says otherwise.
        """
        topo, cc = self.topo, self.scheme == "CATMULL_CLARK"
        cv, nxt, prv = topo.corner_verts, topo.corner_next, topo.corner_prev
        vert = cv[c]
        rows = vert if rows is None else rows
        lead, last = place == 0, place == size - 1
        along = 0.5 if cc else 1.5
        if t1 is not None:
            t1.add(rows[lead], cv[nxt[c[lead]]], along)    # leading crease edge
            t1.add(rows[last], cv[prv[c[last]]], -along)   # trailing crease edge
        e_w, f_w, trail_w, v_w = crease_tangent_weights(cc, place, size)
        t2.add(rows, cv[nxt[c]], e_w)
        if cc:
            t2.add(rows, cv[nxt[nxt[c]]], f_w)
        t2.add(rows[last], cv[prv[c[last]]], trail_w[last])
        t2.add(rows[lead], vert[lead], v_w[lead])

    def _other_side_table(self):
        """The second tangent of the other side of every interior crease vertex.

        OpenSubdiv gives the tangents of the sector after the first crease edge;
        the other side has its own plane (the crease is a tangent discontinuity).
        """
        c, sector, place, size = self._sector_corners
        two = sector == 1
        verts = np.unique(self.topo.corner_verts[c[two]])
        row_of = np.full(self.topo.n_verts, -1, dtype=INDEX)
        row_of[verts] = np.arange(verts.size, dtype=INDEX)
        t2 = StencilBuilder(verts.size, self.topo.n_verts)
        self._add_crease(None, t2, c[two], place[two], size[two],
                         rows=row_of[self.topo.corner_verts[c[two]]])
        return verts, t2.build()

    def surface_normals(self, positions, normal_topo=None, where=None):
        """Exact unit normals of the limit surface at the vertices of this level.

        ``normalize(t1 x t2)`` from the tangent masks.  Where the surface has
        no single tangent plane, each face corner takes the normal of its side
        and a vertex the normalized sum of its sides': the two sides of an
        interior crease (each ``t1 x t2`` of its own sector, each side counted
        once), and corners (each face corner the normal of its two edges, the
        tangents of the two crease curves that end there: exact for a corner
        of one face).  With sharp edges (``normal_topo``) each fan sums only
        its own sides, so a fan bounded by creases gets its one-sided normal.

        Parameters
        ----------
        positions : (V, 3) float
            This level's (refined, not limit) positions: the masks act on them.
        normal_topo : Topology, optional
            The mesh cut along sharp edges (:mod:`.sharp`): one normal per
            fan; its corners are this level's corners.
        where : (V_n,) int, optional
            This level's vertex under every vertex of ``normal_topo``.

        Returns
        -------
        normals : (V_n, 3) float64
            Per vertex of ``normal_topo`` (or of this level).
        undefined : int
            Vertices whose tangents are parallel or zero (degenerate
            geometry): they take the angle-weighted normal of their faces.
        """
        topo = self.topo
        p = np.asarray(positions, dtype=np.float64)
        t1, t2 = self.tangents.apply(p)
        whole = np.cross(t1, t2)
        # parallel or vanishing tangents: degenerate geometry around the vertex
        size = np.einsum("ij,ij->i", t1, t1) * np.einsum("ij,ij->i", t2, t2)
        flat = ~(np.einsum("ij,ij->i", whole, whole) > 1e-24 * size) | ~(size > 0)
        whole = normalize(whole, in_place=True)
        if normal_topo is None:
            normal_topo, where = topo, np.arange(topo.n_verts, dtype=INDEX)
        out, bad = whole[where], flat[where]
        rule = self.tangent_rule
        special = (rule == CORNER) | ((rule == CREASE) & ~topo.boundary_vert)
        split = special[where] & (normal_topo.vert_face_count > 0)  # loose: +Z
        if split.any():  # per face corner: the normal of the corner's side
            cv = topo.corner_verts
            c = np.flatnonzero(special[cv])
            corner_n = whole[cv[c]]
            weight = np.ones(c.size)
            cs, sector, _, size = self._sector_corners
            row = np.full(topo.n_corners, -1, dtype=INDEX)
            row[cs] = np.arange(cs.size, dtype=INDEX)
            crease = row[c] >= 0
            weight[crease] = 1.0 / size[row[c][crease]]  # each side of a crease counts once
            verts, t2b = self._second_sector
            if verts.size:  # the other side of interior creases: (-t1) x t2'
                other = normalize(np.cross(t2b.apply(p), t1[verts]))
                two = crease.copy()
                two[crease] = sector[row[c][crease]] == 1
                corner_n[two] = other[np.searchsorted(verts, cv[c[two]])]
            at_corner = rule[cv[c]] == CORNER
            k = c[at_corner]
            corner_n[at_corner] = normalize(np.cross(p[cv[topo.corner_next[k]]] - p[cv[k]],
                                                     p[cv[topo.corner_prev[k]]] - p[cv[k]]))
            summed = np.zeros((normal_topo.n_verts, 3))
            target = normal_topo.corner_verts[c]
            for axis in range(3):
                summed[:, axis] = np.bincount(target, weights=weight * corner_n[:, axis],
                                              minlength=normal_topo.n_verts)
            length = np.sqrt(np.einsum("ij,ij->i", summed, summed))
            out[split] = summed[split] / np.maximum(length[split], 1e-300)[:, None]
            bad[split] = ~(length[split] > 1e-9)
        bad &= normal_topo.vert_face_count > 0  # a loose vertex has no normal to find
        if bad.any():  # a few vertices: the normals of their own faces
            out[bad], _ = vertex_normals_at(normal_topo, p[where], np.flatnonzero(bad), "ANGLE")
        return out, int(np.count_nonzero(bad))


def ring_size(scheme, faces, boundary):
    """(edges, m): a ring's edges and its number of vertices (:func:`_ring_mesh`)."""
    edges = faces + (1 if boundary else 0)
    return edges, 1 + edges + (faces if scheme == "CATMULL_CLARK" else 0)


def _ring_mesh(scheme, faces, boundary):
    """The faces of a vertex's ring, in OpenSubdiv's order: vertex 0, its edge
    neighbours ``1..n_e`` (a boundary vertex has one edge more than faces, the
    first and last on the boundary), then (Catmull-Clark) its faces' opposite
    corners."""
    edges, n_verts = ring_size(scheme, faces, boundary)
    i = np.arange(faces)
    lead, trail = 1 + i, 1 + (i + 1) % edges
    zero = np.zeros(faces, dtype=INDEX)
    if scheme == "CATMULL_CLARK":
        quads = np.stack([zero, lead, 1 + edges + i, trail], axis=1)
        return n_verts, quads.ravel(), np.arange(0, 4 * faces + 1, 4)
    tris = np.stack([zero, lead, trail], axis=1)
    return n_verts, tris.ravel(), np.arange(0, 3 * faces + 1, 3)


@lru_cache(maxsize=4096)
def ring_matrix(scheme, faces, boundary, sharpness, vertex_sharpness, boundary_smooth="ALL"):
    """One level of the scheme on an interior vertex's ring: the ring after from the ring before.

    The ring (:func:`_ring_mesh`) maps onto itself: the vertex, the edge points
    of its edges and (Catmull-Clark) the face points of its faces are the next
    level's ring, and they depend on the ring alone.

    Parameters
    ----------
    scheme : {'LOOP', 'CATMULL_CLARK'}
    faces : int
        The vertex's faces.
    boundary : bool
        Whether the vertex is on a boundary (one edge more than faces).
    sharpness : tuple of float
        The sharpness of edge ``i`` (vertex 0 to ``i + 1``); ``inf`` for infinite.
    vertex_sharpness : float
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}

    Returns
    -------
    (m, m) float64
    """
    n_verts, cv, fo = _ring_mesh(scheme, faces, boundary)
    edges = ring_size(scheme, faces, boundary)[0]
    topo = Topology(n_verts, cv, fo)
    es = np.zeros(topo.n_edges)
    spokes = topo.find_edges(np.stack([np.zeros(edges, dtype=INDEX), 1 + np.arange(edges)], 1))
    es[spokes >= 0] = np.asarray(sharpness, dtype=np.float64)[spokes[spokes >= 0]]
    vs = np.zeros(n_verts)
    vs[0] = vertex_sharpness
    level = SCHEMES[scheme].refine(topo, boundary_smooth, es, vs)
    edge_of = np.full(edges, -1, dtype=INDEX)
    edge_of[spokes[spokes >= 0]] = np.flatnonzero(spokes >= 0)
    child = [0, *(n_verts + edge_of)]
    if scheme == "CATMULL_CLARK":
        child += list(n_verts + topo.n_edges + np.arange(faces))
    table = level.stencil
    dense = np.zeros((table.n_rows, table.n_cols))
    np.add.at(dense, (table.rows, table.cols), table.weights)
    return dense[child]


def refined_on_masks(scheme, faces, boundary, sharpness, vertex_sharpness,
                     boundary_smooth="ALL"):
    """Limit and tangent masks of a vertex's ring, refined on until its rule settles.

    The ring is refined with :func:`ring_matrix` until every finite sharpness
    is 0.  Then the vertex is smooth (the closed-form masks), a dart (one
    infinitely sharp edge: the left eigenvectors of its ring matrix,
    eigenvalue 1 for the limit, the two largest below for the tangents,
    oriented so that ``t1 x t2`` faces the way the faces wind) or on a crease
    (two infinitely sharp edges: the curve's limit 1/6, 2/3, 1/6 and
    OpenSubdiv's crease tangents of the sector after the first crease edge).

    Parameters
    ----------
    scheme, faces, boundary, sharpness, vertex_sharpness, boundary_smooth
        As for :func:`ring_matrix`.

    Returns
    -------
    masks : (3, m) float64
        Position, first and second tangent weights of the ring.
    one_plane : bool
        Whether the tangents give the surface's one tangent plane (not so on
        an interior crease: two sides).
    """
    r = np.asarray(sharpness, dtype=np.float64)
    vs = float(vertex_sharpness)
    edges, m = ring_size(scheme, faces, boundary)
    cc = scheme == "CATMULL_CLARK"
    chain = np.eye(m)
    while np.any((r > 0) & np.isfinite(r)) or 0 < vs < np.inf:
        chain = ring_matrix(scheme, faces, boundary, tuple(r.tolist()), vs, boundary_smooth) @ chain
        r = np.where(np.isfinite(r), np.maximum(r - 1.0, 0.0), r)
        vs = max(vs - 1.0, 0.0) if np.isfinite(vs) else vs
    i = np.arange(faces)
    final = np.zeros((3, m))
    sharp = np.flatnonzero(np.isinf(r))
    one_plane = True
    if vs == np.inf or sharp.size > 2:  # a corner: it stays, tangents along its first face
        final[0, 0] = 1.0
        scale = 1.0 if cc else 3.0
        final[1, [0, 1]] = -scale, scale
        final[2, [0, 1 + (1 % edges)]] = -scale, scale
        one_plane = faces == 1
    elif sharp.size == 2:  # a crease: the curve's limit and OpenSubdiv's crease tangents
        a, b = sharp
        final[0, [0, 1 + a, 1 + b]] = 2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0
        along = 0.5 if cc else 1.5
        final[1, 1 + a], final[1, 1 + b] = along, -along
        k = b - a
        place = np.arange(k)
        e_w, f_w, trail_w, v_w = crease_tangent_weights(cc, place, np.full(k, k))
        final[2, 1 + a + place] += e_w
        if cc:
            final[2, 1 + edges + a + place] += f_w
        final[2, 1 + b] += trail_w[-1]
        final[2, 0] += v_w[0]
        one_plane = boundary
    elif sharp.size == 0:  # smooth from here on: the closed-form masks
        n = float(faces)
        if cc:
            f = 1.0 / 36.0 if faces == 4 else 1.0 / (n * (n + 5.0))
            e = 1.0 / 9.0 if faces == 4 else 4.0 * f
            final[0] = [1.0 - n * (e + f), *[e] * faces, *[f] * faces]
        else:
            e = 1.0 / 12.0 if faces == 6 else 1.0 / (n + 3.0 / (8.0 * loop_beta(faces)))
            final[0] = [1.0 - n * e, *[e] * faces]
        if cc and faces == 2:  # the smooth tangents cancel out: the corner masks
            final[1, [0, 1]], final[2, [0, 2]] = (-1.0, 1.0), (-1.0, 1.0)
        else:
            for k, second in ((1, False), (2, True)):
                edge, face = smooth_tangent_weights(scheme, i, np.full(faces, faces), second)
                final[k, 1:1 + faces] = edge
                if face is not None:
                    final[k, 1 + faces:] = face
    else:  # a dart: the eigenvectors of its ring matrix
        ring = ring_matrix(scheme, faces, boundary, tuple(r.tolist()), vs, boundary_smooth).T
        values, vectors = np.linalg.eig(ring)
        order = np.argsort(-np.abs(values))
        one = vectors[:, order[0]].real
        final[0] = one / one.sum()
        # the left invariant plane of the two subdominant eigenvalues: the null space of
        # (S - l2)(S - l3), real for a real pair, a double value or a complex pair alike
        l2, l3 = values[order[1]], values[order[2]]
        square = ring @ ring - (l2 + l3).real * ring + (l2 * l3).real * np.eye(m)
        final[1], final[2] = np.linalg.svd(square)[2][-2:]
        # orient t1 x t2 along +z for the ring laid out counter-clockwise in the plane
        angle = 2 * np.pi * i / faces
        flat = np.zeros((m, 3))
        flat[1:1 + faces, 0], flat[1:1 + faces, 1] = np.cos(angle), np.sin(angle)
        if cc:
            flat[1 + faces:, 0] = 1.4 * np.cos(angle + np.pi / faces)
            flat[1 + faces:, 1] = 1.4 * np.sin(angle + np.pi / faces)
        if np.cross(final[1] @ flat, final[2] @ flat)[2] < 0:
            final[2] = -final[2]
    return final @ chain, one_plane


def smooth_limit_weights(face_count, scheme):
    """The smooth limit mask's weights, per vertex, of its face count ``n``.

    Parameters
    ----------
    face_count : (V,) int
    scheme : {'LOOP', 'CATMULL_CLARK'}

    Returns
    -------
    vertex, edge, face : (V,) float
        The vertex's own weight and that of each edge neighbour and (Catmull-
        Clark; zeros for Loop) each face's opposite corner; meaningless for a
        vertex in no face, which is no SMOOTH row.
    """
    n = np.asarray(face_count).astype(np.float64)
    if scheme == "CATMULL_CLARK":
        # Halstead et al. 1993; OpenSubdiv's Scheme<CATMARK>::assignSmoothLimitMask
        with np.errstate(divide="ignore", invalid="ignore"):  # n = 0: a vertex in no
            face_w = 1.0 / (n * (n + 5.0))                   # face, not a SMOOTH row
            face_w[n == 4] = 1.0 / 36.0
            edge_w = np.where(n == 4, 1.0 / 9.0, 4.0 * face_w)
            vert_w = np.where(n == 4, 4.0 / 9.0, 1.0 - n * (edge_w + face_w))
    else:  # Loop 1987: chi = 1 / (n + 3 / (8 beta))
        with np.errstate(divide="ignore", invalid="ignore"):
            edge_w = 1.0 / (n + 3.0 / (8.0 * loop_beta(np.maximum(n, 1))))
        edge_w[n == 6] = 1.0 / 12.0
        vert_w = np.where(n == 6, 0.5, 1.0 - n * edge_w)
        face_w = np.zeros_like(n)
    return vert_w, edge_w, face_w


def limit_position_table(topo, scheme, rule, sharp, smooth=True):
    """The limit positions' table of a level (the masks of the module docstring).

    Parameters
    ----------
    topo : Topology
    scheme : {'LOOP', 'CATMULL_CLARK'}
    rule : (V,) int8
    sharp : (E,) bool
        As :func:`limit_rules` returns them.
    smooth : bool
        Include the smooth rows (else only the creases' and corners').

    Returns
    -------
    StencilTable
    """
    v = topo.n_verts
    b = StencilBuilder(v, v)
    if smooth:
        cv, nxt = topo.corner_verts, topo.corner_next
        vert_w, edge_w, face_w = smooth_limit_weights(topo.vert_face_count, scheme)
        rows = np.flatnonzero(rule == SMOOTH)
        b.add(rows, rows, vert_w[rows])
        c = np.flatnonzero(rule[cv] == SMOOTH)
        b.add(cv[c], cv[nxt[c]], edge_w[cv[c]])  # each corner's leading edge: every edge once
        if scheme == "CATMULL_CLARK":
            b.add(cv[c], cv[nxt[nxt[c]]], face_w[cv[c]])  # the quad's opposite corner
    # crease: the cubic B-spline curve's limit, 1/6, 2/3, 1/6
    rows = np.flatnonzero(rule == CREASE)
    b.add(rows, rows, 2.0 / 3.0)
    for src, dst in ((topo.edges[:, 0], topo.edges[:, 1]), (topo.edges[:, 1], topo.edges[:, 0])):
        take = sharp & (rule[src] == CREASE)
        b.add(src[take], dst[take], 1.0 / 6.0)
    rows = np.flatnonzero(rule == CORNER)
    b.add(rows, rows, 1.0)
    return b.build(blocks=smooth)  # the whole table is applied: laid out for threads


def with_refined_rows(table, refined_on, which):
    """``table`` with the rows of ``refined_on`` (:attr:`LimitStencils.refined_on`)
    replaced: ``which`` 0 for the positions, 1 and 2 for the tangents."""
    verts, ring, masks, one_plane = refined_on
    if which:  # an interior crease keeps the finest level's two sides
        verts, ring, masks = verts[one_plane], ring[one_plane], masks[:, one_plane]
    if verts.size == 0:
        return table
    keep = np.ones(table.n_rows, dtype=bool)
    keep[verts] = False
    take = keep[table.rows]
    used = ring >= 0
    rows = np.broadcast_to(verts[:, None], ring.shape)[used]
    # the positions' table is applied (laid out for threads now); the tangents' maybe not
    return table_from_pieces([table.rows[take], rows], [table.cols[take], ring[used]],
                             [table.weights[take], masks[which][used]],
                             table.n_rows, table.n_cols, None if which == 0 else 1)


class LimitMask(stencils.TablelessMap):
    """The limit positions' mask of a level (``(V, V)``), applied without a table.

    A smooth vertex's limit is ``w_v v + w_e (sum of edge neighbours) + w_f (sum
    of opposite corners)`` with weights of its face count only
    (:func:`smooth_limit_weights`), and on the finest level of
    Catmull-Clark (quads) or Loop (triangles) every corner's next corner is an
    edge neighbour of its vertex and, in a quad, the corner after it the
    opposite one, each once.  So :meth:`apply` gathers the corners' values a
    block of faces at a time (:data:`.stencils.CORNER_BLOCK` corners, a work
    array that stays in the cache), turns them in place into their ring
    values from their face's corners (the next corner; Catmull-Clark: four
    times it plus the opposite corner; :func:`_ring_in_faces`), adds them per
    vertex (``np.add.at``, in the corners' order) and weighs: no table of 9
    entries per vertex is built or kept (at 500k faces that table is 4.5M
    entries, 100 MB), and no per-corner array either (the
    tangent masks make theirs, :attr:`LimitStencils.corner_ring`, when a
    blend first needs them).  Creases, corners and the refined-on rows (few)
    are a small table on top.  The whole table (:attr:`table`) is built on
    first use, for the callers that read the entries (the spherical average,
    the deforming result's gathers) and where the faces are not all quads or
    all triangles (no level refined).

    Same interface as :class:`.stencils.StencilTable` (``apply``, ``rows``,
    ``cols``, ``weights``, ``nnz``, ``blocks``, ``entry_counts``, ``row``).
    """

    # np.add.at holds the interpreter lock: two threads on two columns took 10.9 ms
    # against 4.6 ms in one (Loop, hand level 3, three columns)
    _holds_gil = True

    def __init__(self, limit):
        # what the whole table is made of, not the LimitStencils (which holds the mask:
        # a cycle would keep a plan of hundreds of MB alive until the garbage collector)
        topo = limit.topo
        self._parts = (topo, limit.scheme, limit.rule, limit.sharp, limit.refined_on)
        self._corner_verts = topo.corner_verts
        self.n_rows = self.n_cols = topo.n_verts
        self._work = topo.n_corners
        size = finest_face_size(limit.scheme)
        from_ring = topo.n_faces > 0 and uniform_face_size(topo) == size
        self._ring = None
        if from_ring:
            smooth = limit.rule == SMOOTH
            verts = limit.refined_on[0]
            smooth[verts] = False  # refined on: rows of their own
            # the weights depend on the face count n alone: a table over the counts
            # present, row 0 zeros (for the vertices that are not smooth; every smooth
            # vertex is in a face), and each vertex its row (int32; two float64 weights
            # per vertex would be 8 MB at 500k faces, kept with the plan)
            counts = topo.vert_face_count
            n = np.arange(int(counts.max(initial=0)) + 1)
            vert_w, edge_w, face_w = smooth_limit_weights(np.maximum(n, 1), limit.scheme)
            # Catmull-Clark's edge weight is 4 face weights for every n: one weight per
            # vertex on (4 x next corner + opposite corner); Loop's on the next corner
            ring_w = face_w if size == 4 else edge_w
            vert_w[0] = ring_w[0] = 0.0
            row = np.where(smooth, counts, 0).astype(COUNT)
            # most rows share one face count (4 on a refined quad mesh, 6 on triangles):
            # those are weighed by two numbers, the others (few: extraordinary, boundary,
            # creased) by their rows; at 2M faces the per-row weights took 19 ms a column
            # against 4 (each product is the same)
            common = int(np.bincount(row).argmax()) if row.size else 0
            odd = np.flatnonzero(row != common).astype(INDEX)
            self._ring = (vert_w, ring_w, row, common,
                          odd if odd.size <= row.size // 4 else None)
            self._face_size = size
            self._set_rest(with_refined_rows(
                limit_position_table(topo, limit.scheme, limit.rule, limit.sharp, smooth=False),
                limit.refined_on, 0))

    def _whole_table(self):
        topo, scheme, rule, sharp, refined_on = self._parts
        return with_refined_rows(limit_position_table(topo, scheme, rule, sharp), refined_on, 0)

    def apply(self, values):
        """The limit of per-vertex values (:meth:`StencilTable.apply`).

        Parameters
        ----------
        values : (V,) or (V, k) array

        Returns
        -------
        (V,) or (V, k) float64 array
            Column-major for (V, k), as a table's.
        """
        if self._ring is None:
            return self.table.apply(values)
        return super().apply(values)  # the ring per column, creases and corners on top

    def _column(self, x, out):
        # per face, every corner's ring value from its face's corners (Catmull-Clark: 4 x
        # the next corner + the opposite corner; Loop: the next one), made in place of the
        # gathered corners (one small work array a thread), then added per vertex
        vert_w, ring_w, row, common, odd = self._ring
        cv = self._corner_verts
        sums = np.zeros(self.n_rows)
        block = stencils.CORNER_BLOCK  # whole faces; the block's work array stays in the cache
        for a in range(0, cv.size, block):
            corners = cv[a:a + block]
            ring = np.take(x, corners, out=stencils.scratch(corners.size), mode="clip")
            _ring_in_faces(ring, self._face_size)
            np.add.at(sums, corners, ring)  # in the corners' order, as bincount adds
        if odd is None:  # many face counts: each row its weights
            np.multiply(sums, ring_w[row], out=out)  # indexing: take would copy the int32 rows
            out += vert_w[row] * x
            return
        np.multiply(sums, ring_w[common], out=out)
        for a in range(0, x.size, block):  # the own term through a work array in the cache
            own = np.multiply(x[a:a + block], vert_w[common],
                              out=stencils.scratch(min(block, x.size - a)))
            out[a:a + block] += own
        at = row[odd]
        out[odd] = sums[odd] * ring_w[at] + x[odd] * vert_w[at]


def _ring_in_faces(at, size):
    """Turn every face's gathered corner values into its corners' ring values, in place.

    ``at`` holds the values at the corners of faces of ``size`` corners, face
    after face.  Afterwards corner ``i`` of a face holds, for quads (Catmull-
    Clark), 4 x corner ``i + 1`` + corner ``i + 2``; for triangles (Loop),
    corner ``i + 1`` (indices modulo the face size).  Two (one) copies of a
    corner per face are the only temporaries.
    """
    corner = [at[i::size] for i in range(size)]  # views, one per corner of the faces
    if size == 3:
        first = corner[0].copy()
        corner[0][:] = corner[1]
        corner[1][:] = corner[2]
        corner[2][:] = first
        return
    first, second = corner[0].copy(), corner[1].copy()
    for i, (nxt, opposite) in enumerate(((corner[1], corner[2]), (corner[2], corner[3]),
                                          (corner[3], first), (first, second))):
        np.multiply(nxt, 4.0, out=corner[i])
        corner[i] += opposite


def _smooth_ring(topo, smooth, rank, scheme, corner_ring):
    """The entries of the smooth tangent masks, per corner, and their weights.

    Every corner is an entry (its vertex's row, its leading edge neighbour and,
    Catmull-Clark, its face's opposite corner: the ring arrays themselves, no
    copies); a corner's weights are a row of a small table of the distinct
    ``(rank mod n, n)`` pairs (:func:`_turn_table`), a last row of zeros for
    the corners of vertices that are not ``smooth``.

    Returns
    -------
    tuple
        ``(rows, edge, face, at, weights)``: each corner's vertex, ring
        vertices (``face`` None for Loop), row of the weight table, and the
        table's (4, m) weights, edge and face in the first tangent, then in
        the second (:func:`smooth_tangent_weights`; Loop's face rows are 0).
    """
    cv = topo.corner_verts
    after, opposite = corner_ring
    n = topo.vert_face_count[cv]
    use = smooth[cv]
    n[~use] = 1  # no weights: the zero row below
    at, table_i, table_n = _turn_table(rank, n)
    weights = np.zeros((4, table_i.size + 1))
    for k, second in ((0, False), (1, True)):
        e_w, f_w = _smooth_tangent_weights(scheme, table_i, table_n, second)
        weights[2 * k, :-1] = e_w
        if f_w is not None:
            weights[2 * k + 1, :-1] = f_w
    at[~use] = table_i.size
    return cv, after, opposite, at, weights


class TangentMasks:
    """The two tangent masks of a level, applied together.

    The smooth vertices' masks read the same ring (each corner's leading edge
    neighbour and, for Catmull-Clark, its face's opposite corner) with two
    weights, so those entries are gathered once for both tangents, from the
    level's ring arrays (:attr:`LimitStencils.corner_ring`); the weights are
    a small table of the distinct (rank, face count) pairs, each corner its
    row (at 500k faces 16 MB of rows instead of 64 MB of weights).  Creases,
    corners and the refined-on rows (a few) are two ordinary stencil tables
    added on top.

    Parameters
    ----------
    ring : tuple
        ``(rows, edge, face, at, weights)`` of :func:`_smooth_ring`.
    first, second : StencilTable
        The other rows of the two masks.
    """

    def __init__(self, ring, first, second):
        self.rows, self.edge, self.face, self.at, self.weights = ring
        self.first, self.second = first, second
        self.n_rows = first.n_rows

    def apply(self, positions):
        """The two tangents at every vertex.

        Parameters
        ----------
        positions : (V, 3) float

        Returns
        -------
        t1, t2 : (V, 3) float64
        """
        p = np.asarray(positions, dtype=np.float64)
        out = [np.empty((self.n_rows, 3)), np.empty((self.n_rows, 3))]
        w, at = self.weights, self.at

        def axis(a):  # work arrays, not fresh ones (:func:`.stencils.scratch`)
            column = np.ascontiguousarray(p[:, a])
            size = self.rows.size
            at_edge = np.take(column, self.edge, out=stencils.scratch(size), mode="clip")
            at_face = None if self.face is None else np.take(
                column, self.face, out=stencils.scratch(size, slot=1), mode="clip")
            share, term = stencils.scratch(size, slot=2), stencils.scratch(size, slot=3)
            for k in range(2):
                np.take(w[2 * k], at, out=share, mode="clip")  # each corner's weight
                share *= at_edge
                if at_face is not None:
                    np.take(w[2 * k + 1], at, out=term, mode="clip")
                    term *= at_face
                    share += term
                out[k][:, a] = np.bincount(self.rows, weights=share, minlength=self.n_rows)

        threads.run_sized(axis, range(3), self.rows.size * 3, stencils.MIN_ENTRIES_PER_THREAD)
        for k, table in enumerate((self.first, self.second)):
            if table.nnz:
                out[k] += table.apply(p)
        return out[0], out[1]


def corner_ranks(topo):
    """Every corner's rank around its vertex, counter-clockwise (see :attr:`LimitStencils.rings`).

    Parameters
    ----------
    topo : Topology

    Returns
    -------
    rank : (C,) int
    first : (V,) int
    disk : (V,) bool
        Vertices whose faces form one fan, walked once from ``first``: a disk
        inside, a half-disk on a boundary.  Non-manifold vertices (several
        fans, a twin-less edge inside the fan, a vertex twice in a face) are
        not, and their ranks mean nothing.
    """
    twin, prv = topo.corner_twin, topo.corner_prev
    cv = topo.corner_verts
    c_all = np.arange(topo.n_corners, dtype=INDEX)
    first = np.full(topo.n_verts, -1, dtype=INDEX)
    first[cv[::-1]] = c_all[::-1]  # some corner of an interior vertex
    starts = twin < 0  # a boundary vertex starts at its outgoing boundary half-edge
    first[cv[starts]] = c_all[starts]
    rank = np.zeros(topo.n_corners, dtype=INDEX)
    seen = np.zeros(topo.n_corners, dtype=INDEX)
    count = topo.vert_face_count
    disk = count > 0
    verts = np.flatnonzero(disk)
    cur = first[verts]
    seen[cur] += 1
    step = 0
    while verts.size:
        step += 1
        keep = count[verts] > step
        verts, cur = verts[keep], cur[keep]
        cur = twin[prv[cur]]  # the next face counter-clockwise (Topology.rotate)
        lost = cur < 0
        if lost.any():  # the fan ended before the vertex's last face
            disk[verts[lost]] = False
            verts, cur = verts[~lost], cur[~lost]
        lost = cv[cur] != verts
        if lost.any():
            disk[verts[lost]] = False
            verts, cur = verts[~lost], cur[~lost]
        rank[cur] = step
        seen[cur] += 1  # one corner per vertex: no index twice in one step
    # every corner of a disk vertex seen exactly once
    disk[cv[seen != 1]] = False
    return rank, first, disk


# (numerator, denominator, cos, sin) of the turns i / n = num / den that the
# regular masks use: exact values, as OpenSubdiv's special cases have them
_EXACT_TURNS = ((0, 1, 1.0, 0.0), (1, 4, 0.0, 1.0), (1, 2, -1.0, 0.0), (3, 4, 0.0, -1.0),
                (1, 6, 0.5, np.sqrt(3.0) / 2), (1, 3, -0.5, np.sqrt(3.0) / 2),
                (2, 3, -0.5, -np.sqrt(3.0) / 2), (5, 6, 0.5, -np.sqrt(3.0) / 2))


def _turn(i, n, sine=False):
    """cos (or sin) of 2 pi i / n, exact at quarter and sixth turns."""
    n = np.asarray(n, dtype=INDEX)
    i = np.asarray(i, dtype=INDEX) % n
    out = (np.sin if sine else np.cos)(2.0 * np.pi * i / n)
    for num, den, cos, sin in _EXACT_TURNS:
        out = np.where(i * den == num * n, sin if sine else cos, out)
    return out


def _turn_table(i, n):
    """Every entry's place in a table of the distinct ``(i mod n, n)`` pairs.

    The masks of a smooth vertex depend only on its face count and the rank of
    the entry: a mesh of millions of corners has a few dozen distinct pairs
    (mostly ``n = 4`` or ``6``), so the trigonometry can run on a small table
    and every corner cost one gather.

    Parameters
    ----------
    i, n : (k,) int
        Ranks and face counts (``n >= 1``).

    Returns
    -------
    at : (k,) int
        Each entry's row of the table.
    table_i, table_n : (m,) int
        The table's pairs, ``i`` reduced modulo ``n``.
    """
    n = np.asarray(n, dtype=INDEX)
    i = np.asarray(i, dtype=INDEX) % n
    present = np.flatnonzero(np.bincount(n))  # the face counts that occur
    start = np.zeros(present[-1] + 1, dtype=INDEX)
    start[present] = np.cumsum(present) - present
    table_n = np.repeat(present, present)
    table_i = np.arange(table_n.size, dtype=INDEX) - np.repeat(start[present], present)
    return start[n] + i, table_i, table_n


def _per_turn(weights, i, n):
    """``weights(i, n)``, worked out once per distinct ``(i mod n, n)`` and gathered
    (:func:`_turn_table`).  The table's entries are computed by the same formula
    from the same reduced ``i``, so the values are those of the formula applied to
    every entry."""
    n = np.asarray(n, dtype=INDEX)
    if n.size < 4096 or n.min() < 1:  # small: the formula itself
        return weights(np.asarray(i, dtype=INDEX) % np.maximum(n, 1), n)
    at, table_i, table_n = _turn_table(i, n)  # reduces i itself
    return tuple(None if w is None else w[at] for w in weights(table_i, table_n))


def smooth_tangent_weights(scheme, i, n, second=False):
    """Weights of edge ``i`` (and face ``i``) in a tangent mask of a smooth vertex.

    Catmull-Clark (OpenSubdiv, after Halstead et al. 1993): edge ``4 cos(i t)``,
    face ``(cos(i t) + cos((i + 1) t)) / (4 lambda - 1)`` with ``t = 2 pi / n``
    and ``lambda`` the subdominant eigenvalue
    ``5/16 + (cos t + cos(t/2) sqrt(2 (9 + cos t))) / 16``; the second tangent
    is the first turned back by one face (``i - 1``).  Loop: edge ``cos(i t)``
    and ``sin(i t)``.

    Parameters
    ----------
    scheme : {'LOOP', 'CATMULL_CLARK'}
    i, n : (k,) int
        Ranks (taken modulo ``n``) and face counts.
    second : bool
        The second tangent (else the first).

    Returns
    -------
    edge, face : (k,) float
        ``face`` is None for Loop.
    """
    return _per_turn(lambda i, n: _smooth_tangent_weights(scheme, i, n, second), i, n)


def _smooth_tangent_weights(scheme, i, n, second):
    """:func:`smooth_tangent_weights`, computed for every entry."""
    if scheme != "CATMULL_CLARK":
        return _turn(i, n, sine=second), None
    i = np.asarray(i, dtype=INDEX) - (1 if second else 0)
    theta = 2.0 * np.pi / n
    lam = 5.0 / 16.0 + (np.cos(theta) + np.cos(theta / 2) * np.sqrt(2.0 * (9.0 + np.cos(theta)))) / 16.0
    with np.errstate(divide="ignore", invalid="ignore"):  # n = 2 (lambda 1/4): unused
        face_scale = np.where(n == 4, 1.0, 1.0 / (4.0 * lam - 1.0))
        return 4.0 * _turn(i, n), face_scale * (_turn(i, n) + _turn(i + 1, n))


def crease_tangent_weights(cc, place, size):
    """The cross-crease tangent mask of a sector of ``size`` faces (OpenSubdiv's).

    Catmull-Clark: the uniform B-spline cross tangent for two faces, Biermann,
    Levin & Zorin (2000) for more, the mean of the two edges for one.  Loop:
    OpenSubdiv's scaled masks for 1, 2, 3 and more faces.

    Parameters
    ----------
    cc : bool
        Catmull-Clark (else Loop).
    place : (k,) int
        Each corner's face in its sector: edge ``place`` is the face's leading
        edge (0 = the leading crease edge).
    size : (k,) int

    Returns
    -------
    edge : (k,) float
        Weight of the corner's leading edge neighbour.
    face : (k,) float
        Weight of the face's opposite corner (Catmull-Clark).
    trail : (k,) float
        Weight of the trailing crease edge neighbour (read where ``place == size - 1``).
    vertex : (k,) float
        Weight of the vertex (read where ``place == 0``).
    """
    j = np.asarray(place, dtype=np.float64)
    k = np.asarray(size, dtype=np.float64)
    theta = np.pi / k
    if cc:
        denom = 1.0 / (k * (3.0 + np.cos(theta)))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = (np.cos(theta) + 1.0) / np.sin(theta)
        ends = -r * (1.0 + 2.0 * np.cos(theta)) * denom
        edge = np.where(j == 0, ends, 4.0 * np.sin(j * theta) * denom)
        face = (np.sin(j * theta) + np.sin((j + 1) * theta)) * denom
        vertex = 4.0 * r * (np.cos(theta) - 1.0) * denom
        two, one = k == 2, k == 1
        edge = np.where(two, np.where(j == 0, -1.0 / 6.0, 4.0 / 6.0), edge)
        face = np.where(two, 1.0 / 6.0, face)
        vertex = np.where(two, -4.0 / 6.0, vertex)
        trail = np.where(two, -1.0 / 6.0, ends)
        edge, face = np.where(one, 3.0, edge), np.where(one, 0.0, face)
        trail, vertex = np.where(one, 3.0, trail), np.where(one, -6.0, vertex)
        return edge, face, trail, vertex
    root3 = np.sqrt(3.0)
    ends = -3.0 * np.sin(theta)
    edge = np.where(j == 0, ends, -6.0 * (np.cos(theta) - 1.0) * np.sin(j * theta))
    vertex = np.zeros_like(k)
    trail = ends
    three, two, one = k == 3, k == 2, k == 1
    edge = np.where(three, np.where(j == 0, -root3 / 2.0, root3), edge)
    trail = np.where(three, -root3 / 2.0, trail)
    vertex = np.where(three, -root3, vertex)
    edge = np.where(two, np.where(j == 0, 0.0, 3.0), edge)
    trail, vertex = np.where(two, 0.0, trail), np.where(two, -3.0, vertex)
    edge, trail, vertex = np.where(one, 3.0, edge), np.where(one, 3.0, trail), np.where(one, -6.0, vertex)
    return edge, np.zeros_like(edge), trail, vertex


__all__ = ["LIMIT_SCHEMES", "LimitStencils", "LimitMask", "TangentMasks", "finest_face_size",
           "finest_sharpness", "limit_rules", "limit_position_table", "smooth_limit_weights",
           "with_refined_rows", "corner_ranks", "smooth_tangent_weights",
           "crease_tangent_weights"]
