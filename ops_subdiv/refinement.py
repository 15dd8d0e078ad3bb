"""The connectivity of one refinement step, shared by the schemes.

Two splits cover the three schemes:

* :func:`triangle_split` (Loop, modified Butterfly): every triangle becomes
  four; a new vertex sits on every edge.
* :func:`quad_split` (Catmull-Clark): every n-gon becomes n quads; a new
  vertex sits on every edge and in every face.

Numbering of the refined vertices: the ``V`` old vertices first, then one
per edge in the order of :attr:`Topology.edges`, then (quad split) one per
face.  Each split also returns the *linear* stencil of the same
connectivity (old vertices stay, edge vertices at midpoints, face vertices at
centroids), used for ``geometry='FLAT'`` (paper Fig. 8) and for linear blend
weights (§4.2), and the corner stencil that carries face-varying data
(UV maps) linearly to the child corners.
"""

from dataclasses import dataclass

import numpy as np

from .stencils import StencilBuilder, StencilTable
from .topology import INDEX


@dataclass
class Refinement:
    """One subdivision level: the child mesh and the maps onto it.

    Attributes
    ----------
    n_verts : int
        Number of child vertices.
    corner_verts : (C', ) int
    face_offsets : (F' + 1, ) int
    face_parent : (F', ) int
        The parent face of each child face.
    corners : StencilTable
        Child corners from parent corners (linear, for face-varying data).
    linear : StencilTable
        Child vertices from parent vertices by linear interpolation.
    stencil : StencilTable or None
        Child vertices from parent vertices by the scheme's masks (filled
        in by the scheme module).
    new_irregular : (V', ) bool
        Child vertices created by this step that are extraordinary (the
        face points of non-quad faces in Catmull-Clark).
    """

    n_verts: int
    corner_verts: np.ndarray
    face_offsets: np.ndarray
    face_parent: np.ndarray
    corners: StencilTable
    linear: StencilTable
    stencil: StencilTable = None
    new_irregular: np.ndarray = None


def face_corner_pairs(topo):
    """Every ordered pair of corners (c, d) that lie in the same face.

    Returns
    -------
    c, d : (sum of n_f**2,) int
        Corner pairs; ``d`` runs over all corners of ``c``'s face,
        ``c`` itself included.
    size : same shape, int
        The size of the face the pair lies in.
    """
    sizes = topo.face_sizes[topo.corner_face]
    start = topo.face_offsets[topo.corner_face]
    local = np.arange(topo.n_corners, dtype=INDEX) - start
    c = np.repeat(np.arange(topo.n_corners, dtype=INDEX), sizes)
    # k-th partner of c: 0..size-1, laid out with a running index per block
    block = np.repeat(np.cumsum(sizes) - sizes, sizes)
    k = np.arange(c.size, dtype=INDEX) - block
    d = start[c] + (local[c] + k) % sizes[c]
    return c, d, sizes[c]


def _edge_midpoints(builder, topo, first_row):
    rows = first_row + np.arange(topo.n_edges, dtype=INDEX)
    builder.add(rows, topo.edges[:, 0], 0.5)
    builder.add(rows, topo.edges[:, 1], 0.5)


def triangle_split(topo):
    """Split every triangle into four (Loop and Butterfly connectivity).

    ::

              v2                      child faces of triangle (v0, v1, v2)
             /  \\                     (v0, e01, e20), (v1, e12, e01),
          e20 -- e12                  (v2, e20, e12), (e01, e12, e20)
           / \\  / \\
         v0 - e01 - v1

    Parameters
    ----------
    topo : Topology
        A triangle mesh.

    Returns
    -------
    Refinement
        With ``stencil`` unset.
    """
    v, f = topo.n_verts, topo.n_faces
    ce, prev, nxt = topo.corner_edge, topo.corner_prev, topo.corner_next
    c = np.arange(topo.n_corners, dtype=INDEX).reshape(f, 3)

    child = np.empty((f, 4, 3), dtype=INDEX)
    child[:, :3, 0] = topo.corner_verts[c]
    child[:, :3, 1] = v + ce[c]
    child[:, :3, 2] = v + ce[prev[c]]
    child[:, 3, :] = v + ce[c]

    corners = StencilBuilder(4 * topo.n_corners, topo.n_corners)
    rows = np.arange(f * 12, dtype=INDEX).reshape(f, 4, 3)
    corners.add(rows[:, :3, 0], c, 1.0)
    corners.add(rows[:, :3, 1], c, 0.5)
    corners.add(rows[:, :3, 1], nxt[c], 0.5)
    corners.add(rows[:, :3, 2], prev[c], 0.5)
    corners.add(rows[:, :3, 2], c, 0.5)
    corners.add(rows[:, 3, :], c, 0.5)
    corners.add(rows[:, 3, :], nxt[c], 0.5)

    linear = StencilBuilder(v + topo.n_edges, v)
    linear.add(np.arange(v), np.arange(v), 1.0)
    _edge_midpoints(linear, topo, v)

    return Refinement(
        n_verts=v + topo.n_edges,
        corner_verts=child.ravel(),
        face_offsets=np.arange(0, 12 * f + 1, 3, dtype=INDEX),
        face_parent=np.repeat(np.arange(f, dtype=INDEX), 4),
        corners=corners.build(),
        linear=linear.build(),
        new_irregular=np.zeros(v + topo.n_edges, dtype=bool),
    )


def quad_split(topo):
    """Split every n-gon into n quads (Catmull-Clark connectivity).

    ::

         v3 ------ e23 ------ v2      corner c of face f at vertex v gives the
          |         |          |      quad (v, e(c -> next), f, e(prev -> c));
         e30 ------ f ------- e12     child faces are numbered like the parent
          |         |          |      corners
         v0 ------ e01 ------ v1

    Parameters
    ----------
    topo : Topology

    Returns
    -------
    Refinement
        With ``stencil`` unset; ``new_irregular`` marks the face points of
        non-quad faces.
    """
    v, e, f, n = topo.n_verts, topo.n_edges, topo.n_faces, topo.n_corners
    ce, prev, nxt = topo.corner_edge, topo.corner_prev, topo.corner_next
    c = np.arange(n, dtype=INDEX)

    child = np.empty((n, 4), dtype=INDEX)
    child[:, 0] = topo.corner_verts
    child[:, 1] = v + ce
    child[:, 2] = v + e + topo.corner_face
    child[:, 3] = v + ce[prev]

    rows = np.arange(4 * n, dtype=INDEX).reshape(n, 4)
    corners = StencilBuilder(4 * n, n)
    corners.add(rows[:, 0], c, 1.0)
    corners.add(rows[:, 1], c, 0.5)
    corners.add(rows[:, 1], nxt, 0.5)
    pc, pd, psize = face_corner_pairs(topo)
    corners.add(rows[pc, 2], pd, 1.0 / psize)
    corners.add(rows[:, 3], prev, 0.5)
    corners.add(rows[:, 3], c, 0.5)

    linear = StencilBuilder(v + e + f, v)
    linear.add(np.arange(v), np.arange(v), 1.0)
    _edge_midpoints(linear, topo, v)
    linear.add(v + e + topo.corner_face, topo.corner_verts,
               1.0 / topo.face_sizes[topo.corner_face])

    irregular = np.zeros(v + e + f, dtype=bool)
    irregular[v + e:] = topo.face_sizes != 4
    return Refinement(
        n_verts=v + e + f,
        corner_verts=child.ravel(),
        face_offsets=np.arange(0, 4 * n + 1, 4, dtype=INDEX),
        face_parent=topo.corner_face.copy(),
        corners=corners.build(),
        linear=linear.build(),
        new_irregular=irregular,
    )
