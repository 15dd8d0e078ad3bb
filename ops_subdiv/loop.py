"""Loop subdivision (Loop 1987), with boundaries.

Masks (``K`` = valence, ``beta(K) = (5/8 - (3/8 + cos(2 pi / K) / 4) ** 2) / K``,
Loop's original choice)::

    interior edge point        interior vertex          boundary edge   boundary vertex
          1/8                  beta --- beta
         /   \\                 /  \\    /  \\
      3/8 --- 3/8          beta -- 1-K*beta -- beta    1/2 --- 1/2    1/8 -- 3/4 -- 1/8
         \\   /                 \\  /    \\  /
          1/8                  beta --- beta

Boundary edges use the two-point rule and boundary vertices the cubic B-spline
rule along the boundary curve, so a boundary is refined as a curve on its own
(normals too: Alexa & Boubekeur 2008, Fig. 3).  Creased edges follow the same rules
(:mod:`.creases`).  Vertices in no face stay where they are.

Reference: C. Loop, *Smooth subdivision surfaces based on triangles*,
Master's thesis, University of Utah, 1987.
"""

import numpy as np

from .clock import NO_CLOCK
from .creases import UncreasedVertices, VertexMix
from .refinement import triangle_split
from .stencils import StencilBuilder, TablelessMap, kept
from .topology import both_sides


def loop_beta(valence):
    """Loop's original weight of each neighbour of an interior vertex.

    Parameters
    ----------
    valence : int or (n,) int array
        ``K >= 1``.

    Returns
    -------
    float or (n,) float
        ``beta(K)``; 1/16 for the regular ``K = 6``.
    """
    k = np.asarray(valence, dtype=np.float64)
    return (5.0 / 8.0 - (3.0 / 8.0 + 0.25 * np.cos(2.0 * np.pi / k)) ** 2) / k


def refine(topo, edge_sharpness=None, vertex_sharpness=None, clock=NO_CLOCK):
    """One level of Loop subdivision, with semi-sharp creases.

    Parameters
    ----------
    topo : Topology
        A triangle mesh (``V`` vertices, ``E`` edges); :meth:`.schemes.Scheme.refine`
        checks that every face is a triangle.
    edge_sharpness : (E,) float, optional
        Crease sharpness of every edge (see :mod:`.creases`; Hoppe et al.
        1994 and Biermann, Levin & Zorin 2000 for the crease rules of Loop).
    vertex_sharpness : (V,) float, optional
        Corner sharpness of every vertex.
    clock : Clock, optional
        Times the split as ``'topology'`` and the masks as ``'stencils'``
        (:mod:`.clock`).

    Returns
    -------
    Refinement
        ``stencil`` is the ``(V + E, V)`` Loop map: rows ``0..V-1`` the
        updated old vertices, rows ``V..V+E-1`` the edge points in edge order.
    """
    with clock("topology"):
        level = triangle_split(topo)
    with clock("stencils"):
        mix = VertexMix(topo, edge_sharpness, vertex_sharpness)
        if not mix.creased and topo.n_faces:
            level.stencil = TriangleMask(topo, mix)  # no table: the masks applied as they are
        else:
            level.stencil = level_table(topo, mix)
        mix.pass_down(level, topo)
    return level


def level_table(topo, mix):
    """The Loop map of one level as a table (the masks of the module's docstring).

    Parameters
    ----------
    topo : Topology
        The coarse level, triangles (``V`` vertices, ``E`` edges).
    mix : VertexMix
        Its vertices' rules and edges' crease weights.

    Returns
    -------
    StencilTable
        ``(V + E, V)``: updated old vertices, then edge points in edge order;
        laid out in row blocks for threads.
    """
    v, e = topo.n_verts, topo.n_edges
    b = StencilBuilder(v + e, v)

    # vertices: Loop's smooth mask where the rule is smooth (or a dart); the
    # crease rule (the boundary curve rule along two creased edges) and corners
    cs = mix.smooth
    smooth = cs > 0
    beta = np.zeros(v)
    beta[smooth] = loop_beta(topo.valence[smooth])
    iv = np.flatnonzero(smooth)
    b.add(iv, iv, cs[iv] * (1.0 - topo.valence[iv] * beta[iv]))
    for src, dst in ((topo.edges[:, 0], topo.edges[:, 1]), (topo.edges[:, 1], topo.edges[:, 0])):
        src, dst = kept(smooth[src], src, dst)
        b.add(src, dst, cs[src] * beta[src])
    mix.add_crease_and_corner_masks(b, topo)

    # edge points: 3/8, 3/8, 1/8, 1/8 inside, the midpoint on boundaries and creases
    rows = v + np.arange(e)
    w = mix.edge_weight
    opp = topo.edge_opposite_verts()
    ends = (1.0 - w) * 0.375 + w * 0.5
    b.add(rows, topo.edges[:, 0], ends)
    b.add(rows, topo.edges[:, 1], ends)
    rows, opp, w = kept(w < 1.0, rows, opp, w)
    wing = (1.0 - w) * 0.125
    b.add(rows, opp[:, 0], wing)
    b.add(rows, opp[:, 1], wing)
    return b.build(blocks=True)  # applied: laid out for threads now


class TriangleMask(TablelessMap):
    """The Loop map of a level without creases, applied without a table.

    Without creases every vertex takes one mask whole
    (:class:`.creases.UncreasedVertices`): :meth:`apply` forms every edge
    point as 3/8 of its ends and 1/8 of the two vertices across it (the
    midpoint on a boundary) and every smooth vertex as ``1 - K beta(K)`` of
    itself and ``beta(K)`` of each neighbour, from the connectivity, per
    column.  That is the table's map (:func:`level_table`) without its table
    of about 4.5 entries per refined vertex (at 1.5M faces out, 3.6M entries,
    86 MB).  The values agree with the table's to rounding and are the same
    whatever the thread count; the table is built on first read of its
    entries (:class:`.stencils.TablelessMap`).

    Parameters
    ----------
    topo : Topology
        Triangles.
    mix : VertexMix
        Without creases (``mix.creased`` False).
    """

    def __init__(self, topo, mix):
        v, e = topo.n_verts, topo.n_edges
        self.n_rows, self.n_cols = v + e, v
        self._work = 4 * e
        self._parts = (topo, mix)
        # -1 across a boundary: the edge's midpoint (its row is overwritten)
        self._across = both_sides(topo.edge_opposite_verts())
        self._vertices = UncreasedVertices(topo, mix, lambda n: 1.0 - n * loop_beta(n),
                                           loop_beta)

    def _whole_table(self):
        return level_table(*self._parts)

    def _column(self, x, out):
        v = self.n_cols
        edge_points = out[v:]
        ring = self._vertices.ends(x, edge_points)
        self._vertices.into(x, ring, out[:v])
        del ring  # before the wings: a column's work arrays, one per thread
        boundary = self._vertices.boundary_edges
        mid = 0.5 * edge_points[boundary]
        edge_points *= 0.375
        o0, o1 = self._across
        wings = x[o0]
        wings += x[o1]
        wings *= 0.125
        edge_points += wings
        edge_points[boundary] = mid
