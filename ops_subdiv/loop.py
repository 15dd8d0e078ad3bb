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
rule along the boundary curve (as in the paper's Fig. 3), so a boundary is
refined as a curve on its own.  Vertices in no face stay where they are.

Reference: C. Loop, *Smooth subdivision surfaces based on triangles*,
Master's thesis, University of Utah, 1987.
"""

import numpy as np

from .errors import SubdivisionError, first_indices
from .refinement import triangle_split
from .stencils import StencilBuilder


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


def require_triangles(topo, scheme_name):
    """Raise :class:`SubdivisionError` unless every face is a triangle."""
    bad = topo.face_sizes != 3
    if bad.any():
        raise SubdivisionError(
            f"{scheme_name} subdivision needs triangles: {int(bad.sum())} of "
            f"{topo.n_faces} faces have more corners (faces {first_indices(bad)}); "
            "triangulate the mesh first")


def add_boundary_curve_rule(builder, topo, rows=None):
    """Cubic B-spline rule 1/8, 3/4, 1/8 for every boundary vertex.

    Parameters
    ----------
    builder : StencilBuilder
    topo : Topology
    rows : (V,) bool, optional
        The boundary vertices to give the rule; all of them by default.
    """
    on = topo.boundary_vert if rows is None else rows
    verts = np.flatnonzero(on)
    builder.add(verts, verts, 0.75)
    a, b = topo.edges[topo.boundary_edge].T
    for src, dst in ((a, b), (b, a)):
        take = on[src]
        builder.add(src[take], dst[take], 0.125)


def refine(topo):
    """One level of Loop subdivision.

    Parameters
    ----------
    topo : Topology
        A triangle mesh (``V`` vertices, ``E`` edges).

    Returns
    -------
    Refinement
        ``stencil`` is the ``(V + E, V)`` Loop map: rows ``0..V-1`` the
        updated old vertices, rows ``V..V+E-1`` the edge points in edge order.

    Raises
    ------
    SubdivisionError
        If a face is not a triangle.
    """
    require_triangles(topo, "Loop")
    level = triangle_split(topo)
    v, e = topo.n_verts, topo.n_edges
    b = StencilBuilder(v + e, v)

    interior = (~topo.boundary_vert) & (topo.valence > 0)
    beta = np.zeros(v)
    beta[interior] = loop_beta(topo.valence[interior])
    iv = np.flatnonzero(interior)
    b.add(iv, iv, 1.0 - topo.valence[iv] * beta[iv])
    for src, dst in ((topo.edges[:, 0], topo.edges[:, 1]), (topo.edges[:, 1], topo.edges[:, 0])):
        take = interior[src]
        b.add(src[take], dst[take], beta[src[take]])
    add_boundary_curve_rule(b, topo)
    loose = np.flatnonzero(topo.valence == 0)
    b.add(loose, loose, 1.0)

    rows = v + np.arange(e)
    inner = ~topo.boundary_edge
    opp = topo.edge_opposite_verts()
    b.add(rows[inner], topo.edges[inner, 0], 0.375)
    b.add(rows[inner], topo.edges[inner, 1], 0.375)
    b.add(rows[inner], opp[inner, 0], 0.125)
    b.add(rows[inner], opp[inner, 1], 0.125)
    bnd = topo.boundary_edge
    b.add(rows[bnd], topo.edges[bnd, 0], 0.5)
    b.add(rows[bnd], topo.edges[bnd, 1], 0.5)

    level.stencil = b.build()
    return level
