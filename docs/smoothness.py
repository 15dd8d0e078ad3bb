"""A number for how smooth a normal field is near irregular vertices (numpy only).

For every edge (i, j) of a mesh with unit vertex normals n, the *normal rate*
is the angle between n_i and n_j divided by the edge length: how fast the
normal turns along that edge, in radians per unit length (on a sphere of
radius R it is 1/R on every edge).  The *ring rate* of a vertex v is the
largest normal rate over the edges of its 2-ring, that is the edges that touch
v or one of its neighbours (in general: a vertex at most k - 1 edges from v).
The *irregularity ratio* of an irregular vertex is its ring rate divided by
the median ring rate over all vertices of the mesh.  Near 1, the normals turn
no faster around the irregular vertex than around a typical vertex; shading
artifacts show up as ratios well above 1.

:func:`ring_rates` gives the ring rate of every vertex, :func:`irregularity_ratios`
the ratio of every irregular vertex and :func:`irregular_smoothness` their
median, the one number per mesh and normal field.
"""

import numpy as np


def edge_normal_rates(positions, edges, normals):
    """Angle between the normals at the two ends of every edge, per unit length.

    Parameters
    ----------
    positions : (V, 3) float
    edges : (E, 2) int
    normals : (V, 3) float
        Unit vertex normals.

    Returns
    -------
    (E,) float64
        Radians per unit length; 0 for edges of zero length.
    """
    p = np.asarray(positions, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    a, b = n[e[:, 0]], n[e[:, 1]]
    # atan2(|a x b|, a.b) is accurate for small angles, where arccos is not
    angle = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    length = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    rates = np.zeros(e.shape[0])
    ok = length > 0
    rates[ok] = angle[ok] / length[ok]
    return rates


def ring_rates(positions, edges, normals, rings=2):
    """Largest normal rate over the edges of every vertex's k-ring.

    Parameters
    ----------
    positions : (V, 3) float
    edges : (E, 2) int
    normals : (V, 3) float
    rings : int
        k >= 1: the k-ring's edges are those touching a vertex at most
        k - 1 edges away (k = 1: the edges at the vertex itself).

    Returns
    -------
    (V,) float64
        0 for vertices on no edge.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    rates = edge_normal_rates(positions, e, normals)
    best = np.zeros(len(positions))
    np.maximum.at(best, e[:, 0], rates)
    np.maximum.at(best, e[:, 1], rates)
    for _ in range(rings - 1):  # widen by one ring: take the neighbours' values
        grown = best.copy()
        np.maximum.at(grown, e[:, 0], best[e[:, 1]])
        np.maximum.at(grown, e[:, 1], best[e[:, 0]])
        best = grown
    return best


def irregularity_ratios(positions, edges, normals, irregular, rings=2):
    """Ring rate of each irregular vertex over the median ring rate of all vertices.

    Parameters
    ----------
    positions, edges, normals : as for :func:`ring_rates`
    irregular : (V,) bool
        Which vertices to report.
    rings : int

    Returns
    -------
    (S,) float64
        One ratio per irregular vertex, in vertex order (empty if none).
        The median is taken over vertices on at least one edge.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    rates = ring_rates(positions, e, normals, rings)
    used = np.zeros(len(positions), dtype=bool)
    used[e.ravel()] = True
    median = np.median(rates[used]) if used.any() else 0.0
    chosen = rates[np.asarray(irregular, dtype=bool)]
    return chosen / median if median > 0 else np.full(chosen.size, np.inf)


def irregular_smoothness(positions, edges, normals, irregular, rings=2):
    """Median of :func:`irregularity_ratios` (NaN when there is no irregular vertex)."""
    ratios = irregularity_ratios(positions, edges, normals, irregular, rings)
    return float(np.median(ratios)) if ratios.size else float("nan")
