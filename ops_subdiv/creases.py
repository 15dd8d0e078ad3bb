"""Semi-sharp creases: the rule of every vertex and how masks blend (DeRose,
Kass & Truong 1998; the rules OpenSubdiv implements, shared by Catmull-Clark
and Loop).

Every edge has a sharpness ``s`` (0 = smooth; boundaries are infinitely
sharp) and every vertex one too; an edge with ``s > 0`` is *creased*.  Per level:

* an edge point of sharpness ``s`` is ``w`` times the midpoint plus
  ``1 - w`` times the scheme's smooth point, ``w = min(s, 1)``;
* a vertex follows the *smooth* rule (0 or 1 creased edges: a dart), the
  *crease* rule (2 creased edges: 3/4 of itself, 1/8 of each neighbour along
  them), or the *corner* rule (more, or a vertex sharpness > 0: it stays);
* where the rule changes from this level to the next, the two masks are
  blended with the mean sharpness of what turns smooth, clamped to 1;
* the children's sharpness is one less ("uniform" creasing).

Boundary and non-manifold edges are infinitely sharp (they have no twin), and
so are non-manifold vertices (:func:`nonmanifold_corners`), as OpenSubdiv
makes them.
"""

from functools import cached_property

import numpy as np

SMOOTH, CREASE, CORNER = 0, 1, 2

#: OpenSubdiv's infinite sharpness (``Sdc::Crease::SHARPNESS_INFINITE``), the
#: most Blender's crease 1.0 gives.
SHARPNESS_INFINITE = 10.0


def nonmanifold_corners(topo):
    """Non-manifold vertices that become corners (OpenSubdiv's rule).

    Every non-manifold vertex is made infinitely sharp except on an interior
    non-manifold crease: exactly two non-manifold edges, no boundary edge and
    more faces than edges (three or more sheets along one chain of edges),
    where it takes the crease rule along the two non-manifold edges
    (``Far::TopologyRefinerFactoryBase::prepareComponentTagsAndSharpness``).

    Parameters
    ----------
    topo : Topology

    Returns
    -------
    (V,) bool
    """
    nm = topo.nonmanifold_vert
    if not nm.any():
        return nm
    v = topo.n_verts
    nm_edges = np.bincount(topo.edges[topo.nonmanifold_edge].ravel(), minlength=v)
    one_face = np.bincount(topo.edges[topo.edge_face_count == 1].ravel(), minlength=v)
    crease = (nm_edges == 2) & (one_face == 0) & (topo.vert_face_count > topo.valence)
    return nm & ~crease


def crease_sharpness(topo, vertex_origin, creases, two_edge_vertices=False,
                     vertex_sharpness=None):
    """Per-edge and per-vertex sharpness of ``topo`` from the input's creases.

    Non-manifold edges need none (they have no twin and are refined as
    boundaries); non-manifold vertices get an infinite sharpness where
    :func:`nonmanifold_corners` says so, which their children keep.

    Parameters
    ----------
    topo : Topology
        The mesh the sharpness is for (``V`` vertices, ``E`` edges).
    vertex_origin : (V,) int or None
        The input vertex under every vertex of ``topo`` (None: the same
        numbering).
    creases : tuple or None
        ``(pairs, edge_sharpness, vertex_sharpness)`` in the input's
        numbering, checked (:func:`.plan.as_creases`): vertex pairs (S, 2)
        of crease edges, their sharpness (S,), and a sharpness per input
        vertex or None.
    two_edge_vertices : bool
        Blender's rule for Catmull-Clark (its modifier's topology refiner
        factory): a vertex with exactly two edges adds the smaller of their
        crease sharpness to its own, up to :data:`SHARPNESS_INFINITE`, so a
        plane whose border edges are creased keeps its corners.
    vertex_sharpness : (V,) float, optional
        The vertex sharpness to use as it is (one computed by this function
        for another mesh over the same vertices, e.g. the mesh the normals
        are cut from); the rules above are then not applied again.

    Returns
    -------
    edge_sharpness : (E,) float64 or None
        None (both are) when there are no creases and no vertex is made a corner.
    vertex_sharpness : (V,) float64 or None
    """
    corners = nonmanifold_corners(topo) if vertex_sharpness is None else None
    if creases is None and (vertex_sharpness is None or not np.any(vertex_sharpness)) and (
            corners is None or not corners.any()):
        return None, None
    es = np.zeros(topo.n_edges)
    vs = np.zeros(topo.n_verts)
    if creases is not None:
        pairs, edge_values, vertex_values = creases
        hit = topo.find_edges(pairs, vertex_origin)
        es[hit >= 0] = np.asarray(edge_values, dtype=np.float64)[hit[hit >= 0]]
        if vertex_values is not None:
            origin = np.arange(topo.n_verts) if vertex_origin is None else vertex_origin
            vs = np.asarray(vertex_values, dtype=np.float64)[origin]
    if vertex_sharpness is not None:
        return es, np.asarray(vertex_sharpness, dtype=np.float64)
    if two_edge_vertices and creases is not None:
        two = (topo.valence == 2) & (vs < SHARPNESS_INFINITE)
        if two.any():
            smaller = np.full(topo.n_verts, np.inf)
            np.minimum.at(smaller, topo.edges.ravel(), np.repeat(es, 2))
            vs[two] = np.minimum(vs[two] + smaller[two], SHARPNESS_INFINITE)
    vs[corners] = np.inf
    return es, vs


def vertex_rules(topo, edge_sharpness, vertex_sharpness):
    """The rule of every vertex: SMOOTH (or dart), CREASE or CORNER.

    Parameters
    ----------
    topo : Topology
        ``V`` vertices, ``E`` edges.
    edge_sharpness : (E,) float
        Boundaries included (infinite).
    vertex_sharpness : (V,) float

    Returns
    -------
    (V,) int8
    """
    # the sharp edges' ends only (mostly few: boundaries, creases), not every edge weighed
    count = np.bincount(topo.edges[np.asarray(edge_sharpness) > 0].ravel(),
                        minlength=topo.n_verts)
    rule = np.full(topo.n_verts, SMOOTH, dtype=np.int8)
    rule[count == 2] = CREASE
    rule[(count > 2) | (vertex_sharpness > 0)] = CORNER
    return rule


class VertexMix:
    """How much of each rule's mask every vertex takes at one level.

    Parameters
    ----------
    topo : Topology
    edge_sharpness : (E,) float or None
    vertex_sharpness : (V,) float or None
    pinned : (V,) bool, optional
        Vertices that must stay (boundary corners with ``'PRESERVE_CORNERS'``).

    Attributes
    ----------
    coef : (V, 3) float
        Weight of the smooth, crease and corner masks.
    edge_weight : (E,) float
        ``w`` of every edge point: 1 on boundaries and full creases.
    creased : bool
        Whether any edge or vertex has a sharpness (else ``edge_weight`` is 1
        on boundaries and 0 elsewhere, and every vertex takes one mask whole).
    """

    def __init__(self, topo, edge_sharpness=None, vertex_sharpness=None, pinned=None):
        v, e = topo.n_verts, topo.n_edges
        es = np.zeros(e) if edge_sharpness is None else np.asarray(edge_sharpness, float)
        vs = np.zeros(v) if vertex_sharpness is None else np.asarray(vertex_sharpness, float)
        es_all = np.where(topo.boundary_edge, np.inf, es)
        vs_all = vs.copy()
        vs_all[topo.valence == 0] = np.inf  # loose vertices stay
        if pinned is not None:
            vs_all[pinned] = np.inf
        self._edge_sharpness, self._vertex_sharpness = edge_sharpness, vertex_sharpness
        self.creased = edge_sharpness is not None or vertex_sharpness is not None
        if not self.creased:
            self._without_creases(topo, es_all, vs_all)
            return
        self.edge_weight = np.where(topo.boundary_edge, 1.0, np.minimum(es, 1.0))
        es_next, vs_next = np.maximum(es_all - 1.0, 0.0), np.maximum(vs_all - 1.0, 0.0)
        self.rule = vertex_rules(topo, es_all, vs_all)
        rule_next = vertex_rules(topo, es_next, vs_next)
        turned = (es_all > 0) & (es_next <= 0)
        ends = topo.edges.ravel()
        total = np.bincount(ends, weights=np.repeat(np.where(turned, es_all, 0.0), 2),
                            minlength=v)
        count = np.bincount(ends, weights=np.repeat(turned, 2), minlength=v)
        vturn = (vs_all > 0) & (vs_next <= 0)
        total += np.where(vturn, vs_all, 0.0)
        count += vturn
        frac = np.minimum(np.divide(total, count, out=np.zeros(v), where=count > 0), 1.0)
        coef = np.zeros((v, 3))
        same = self.rule == rule_next
        idx = np.arange(v)
        coef[idx[same], self.rule[same]] = 1.0
        np.add.at(coef, (idx[~same], self.rule[~same]), frac[~same])
        np.add.at(coef, (idx[~same], rule_next[~same]), 1.0 - frac[~same])
        self.coef = coef
        self._es_all, self._es_next = es_all, es_next

    def _without_creases(self, topo, es_all, vs_all):
        """The rules without creases: every sharpness is 0 or infinite (boundaries,
        loose and pinned vertices), so no rule changes at the next level and every
        vertex takes one mask whole.  The weights follow from the rules and the
        boundary edges, and are made only when read (a level's table: the
        tableless maps read the rules alone): a (V, 3) and two (E,) float64
        arrays less kept with every level's map."""
        if topo.boundary_edge.any() or vs_all.any():
            self.rule = vertex_rules(topo, es_all, vs_all)
        else:  # closed, nothing pinned: all smooth
            self.rule = np.full(topo.n_verts, SMOOTH, dtype=np.int8)
        self._boundary_edge = topo.boundary_edge

    # without creases, from the rules and the boundary edges (a creased mix sets its own)
    @cached_property
    def coef(self):
        coef = np.zeros((self.rule.size, 3))
        coef[np.arange(self.rule.size), self.rule] = 1.0
        return coef

    @cached_property
    def edge_weight(self):
        return np.where(self._boundary_edge, 1.0, 0.0)

    @cached_property
    def _es_all(self):
        return np.where(self._boundary_edge, np.inf, 0.0)

    @cached_property
    def _es_next(self):
        return self._es_all

    @property
    def smooth(self):
        """(V,) weight of the scheme's smooth vertex mask."""
        return self.coef[:, SMOOTH]

    def add_crease_and_corner_masks(self, builder, topo):
        """Add the crease and corner parts of every vertex mask to ``builder``."""
        cc = self.coef[:, CREASE]
        rows = np.flatnonzero(cc > 0)
        builder.add(rows, rows, 0.75 * cc[rows])
        for src, dst in ((topo.edges[:, 0], topo.edges[:, 1]),
                         (topo.edges[:, 1], topo.edges[:, 0])) if rows.size else ():
            # the creased edges of the level whose rule is the crease rule
            sharp = np.where(self.rule[src] == CREASE, self._es_all > 0, self._es_next > 0)
            t = (cc[src] > 0) & sharp
            builder.add(src[t], dst[t], 0.125 * cc[src[t]])
        ck = self.coef[:, CORNER]
        rows = np.flatnonzero(ck > 0)
        builder.add(rows, rows, ck[rows])

    def pass_down(self, level, topo):
        """Store the children's sharpness on ``level`` (one less per level)."""
        if self._edge_sharpness is None and self._vertex_sharpness is None:
            return
        es = (np.zeros(topo.n_edges) if self._edge_sharpness is None
              else np.asarray(self._edge_sharpness, float))
        vs = (np.zeros(topo.n_verts) if self._vertex_sharpness is None
              else np.asarray(self._vertex_sharpness, float))
        n_inner = level.topology.n_edges - 2 * topo.n_edges
        level.child_edge_sharpness = np.concatenate(
            [np.repeat(np.maximum(es - 1.0, 0.0), 2), np.zeros(n_inner)])
        level.child_vertex_sharpness = np.concatenate(
            [np.maximum(vs - 1.0, 0.0), np.zeros(level.topology.n_verts - topo.n_verts)])


class UncreasedVertices:
    """The vertex points of a level without creases, applied without a table.

    Without creases every vertex takes one mask whole (:class:`VertexMix`):
    the scheme's smooth mask (``self_weight`` of itself, ``ring_weight`` of
    each edge neighbour and, for Catmull-Clark, face point), the boundary
    curve's (3/4 of itself, 1/8 of each neighbour along the boundary; paper
    Fig. 3) or a corner's (it stays).

    Parameters
    ----------
    topo : Topology
    mix : VertexMix
        Without creases (``mix.creased`` False).
    self_weight, ring_weight : callable
        The smooth mask's weights from the valences of the smooth vertices.
    """

    def __init__(self, topo, mix, self_weight, ring_weight):
        smooth = mix.rule == SMOOTH
        n = topo.valence[smooth]
        self.self_weight = np.where(mix.rule == CREASE, 0.75, 1.0)
        self.self_weight[smooth] = self_weight(n)
        self.ring_weight = np.zeros(topo.n_verts)
        self.ring_weight[smooth] = ring_weight(n)
        self._crease = np.flatnonzero(mix.rule == CREASE)
        self._edges = topo.edges
        #: (B,) int: the level's boundary edges (their points are midpoints too)
        self.boundary_edges = np.flatnonzero(topo.boundary_edge)
        self._boundary = topo.edges[self.boundary_edges]

    def ends(self, x, pair):
        """Every edge's two ends' sum and every vertex's sum over its edge neighbours.

        Parameters
        ----------
        x : (V,) float
        pair : (E,) float
            Overwritten with the sum of ``x`` at each edge's two ends.

        Returns
        -------
        ring : (V,) float
            Per vertex, the sum of ``x`` over its edge neighbours (a new array, for
            :meth:`into` to add to and consume).
        """
        # one end's values at a time (with bincount's int64 copy of the ends, the
        # largest work arrays of a column, one set per thread; contiguous copies of the
        # ends, kept or made per column, would be faster but raise a run's peak: Loop's
        # Spot level 2 from 2.95x to 3.02-3.09x its output)
        edges = self._edges
        far = x[edges[:, 1]]
        ring = np.bincount(edges[:, 0], weights=far, minlength=x.size)
        pair[:] = far
        del far
        near = x[edges[:, 0]]
        ring += np.bincount(edges[:, 1], weights=near, minlength=x.size)
        pair += near
        return ring

    def into(self, x, ring, out):
        """The vertex points of ``x`` (V,) into ``out`` (V,).

        ``ring`` (V,) holds, per vertex, the sum of what its smooth mask weighs
        with ``ring_weight``; it is overwritten.
        """
        np.multiply(ring, self.ring_weight, out=out)
        out += self.self_weight * x
        if self._crease.size:  # the boundary curve: 1/8 of each neighbour along it
            b = self._boundary
            along = (np.bincount(b[:, 0], weights=x[b[:, 1]], minlength=x.size)
                     + np.bincount(b[:, 1], weights=x[b[:, 0]], minlength=x.size))
            out[self._crease] += 0.125 * along[self._crease]
