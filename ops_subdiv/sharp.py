"""Sharp edges: a piecewise smooth normal field.

The positions are refined on the whole mesh, but the *normals* are refined on
the mesh cut along the sharp edges: every vertex gets one copy per fan of
faces between sharp edges, each copy gets its own base normal from its own
faces, and the scheme's boundary rules run along the cuts.  Each side of a
sharp edge so keeps its own, subdivided normals, while the smooth parts get
subdivision shading (the idea of Zhou, Boonstra & Kosinka 2023, *Subdivision
Shading for Catmull-Clark and Loop Subdivision Surfaces with Semi-Sharp
Creases*, for sharp edges).  The children of sharp edges stay sharp.

Both refinements number their corners the same way, so a corner of the cut
mesh is a corner of the whole mesh at every level; :class:`CutMesh` keeps,
per level, which vertex of the whole mesh each cut vertex sits on.
"""

import numpy as np

from .cleanup import cut_along
from .clock import NO_CLOCK
from .creases import crease_sharpness
from .schemes import refine_all
from .topology import INDEX, Topology


def sharp_half_edges(base, vertex_origin, sharp_edges):
    """Mark the half-edges of ``base`` that lie on input sharp edges.

    Parameters
    ----------
    base : Topology
        The cleaned base mesh.
    vertex_origin : (V,) int or None
        Input vertex of every base vertex.
    sharp_edges : (S, 2) int
        Vertex pairs of the input mesh.

    Returns
    -------
    (C,) bool
    """
    return base.find_edges(sharp_edges, vertex_origin)[base.corner_edge] >= 0


def _compose(first, second):
    """Vertex map ``second`` followed by ``first`` (either may be None = identity)."""
    if first is None:
        return second
    return first[second]


class CutMesh:
    """The mesh cut along sharp edges, with its own levels for the normal field.

    Parameters
    ----------
    plan : Plan
        The plan of the whole mesh (its levels are already built).
    cut : (C,) bool
        Sharp half-edges of ``plan.base``.
    settings : Settings
        Its ``scheme``, ``levels`` and ``boundary_smooth``: those of ``plan``.
    clock : Clock, optional
        Times the cut mesh's levels as ``'topology'`` and ``'stencils'``.

    Attributes
    ----------
    base : Topology
        The cut base mesh: one vertex per fan of faces between sharp edges.
    levels : list of Refinement
        The cut mesh's levels, with the creases of ``plan`` (looked up through
        the whole base mesh's vertices).
    to_plain : list of (V_cut,) int
        Per level (0 = base), the whole mesh's vertex under each cut vertex.
    sharp_edges : (E,) bool
        Sharp edges of the whole mesh's finest level.
    """

    def __init__(self, plan, cut, settings, clock=NO_CLOCK):
        base = plan.base
        cv, origin = cut_along(base.n_verts, base.corner_verts, base.face_offsets, cut)
        if origin is None:
            origin = np.arange(base.n_verts, dtype=INDEX)
        self.base = Topology(origin.size, cv, base.face_offsets)
        whole_vs = plan.base_vertex_sharpness
        es, vs = crease_sharpness(self.base, _compose(plan.cleaned.vertex_origin, origin),
                                  plan.input_creases,
                                  vertex_sharpness=None if whole_vs is None else whole_vs[origin])
        self.levels = refine_all(self.base, settings.scheme, settings.levels,
                                 settings.boundary_smooth, es, vs, clock)
        self.to_plain = [origin]
        for whole, level in zip(plan.levels, self.levels):
            topo = level.topology
            m = np.empty(topo.n_verts, dtype=INDEX)
            m[: self.to_plain[-1].size] = self.to_plain[-1]  # old vertices keep their place
            m[topo.corner_verts] = whole.topology.corner_verts
            self.to_plain.append(m)
        sharp = np.zeros(base.n_edges, dtype=bool)
        sharp[base.corner_edge[cut]] = True
        for whole in plan.levels:
            n_inner = whole.topology.n_edges - 2 * sharp.size
            sharp = np.concatenate([np.repeat(sharp, 2), np.zeros(n_inner, dtype=bool)])
        self.sharp_edges = sharp

    @property
    def final(self):
        """Topology of the cut mesh's finest level."""
        return self.levels[-1].topology if self.levels else self.base

    def topology(self, depth):
        """Topology of the cut mesh's level ``depth``.

        Parameters
        ----------
        depth : int
            0 = the cut base mesh.

        Returns
        -------
        Topology
        """
        return self.base if depth == 0 else self.levels[depth - 1].topology


#: The share of the edges between two faces that, marked sharp, makes a mesh
#: look like an import with one normal per face (:func:`faceted_warning`).
FACETED_SHARE = 0.75


def faceted_warning(n_verts, corner_verts, face_offsets, sharp_edges, share=FACETED_SHARE,
                    least=100):
    """The warning for a mesh whose sharp edges only come from per-face file normals.

    An OBJ or PLY written with one normal per face (many scans and exports)
    is imported with nearly every edge marked sharp; kept sharp, the result
    is shaded almost faceted, which is rarely what the user wants.

    Parameters
    ----------
    n_verts : int
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    sharp_edges : (S, 2) int or None
        The vertex pairs marked sharp.
    share : float
        The share of the edges between two faces that must be sharp.
    least : int
        Meshes with fewer edges between two faces are not judged (a cube
        whose every edge is sharp on purpose).

    Returns
    -------
    str or None
        The message (what was seen and what to do), or None.
    """
    if sharp_edges is None or len(sharp_edges) == 0:
        return None
    topo = Topology(n_verts, corner_verts, face_offsets)
    inner = topo.edge_face_count >= 2
    n_inner = int(inner.sum())
    n_sharp = int(np.count_nonzero(inner & (topo.find_edges(sharp_edges) >= 0)))
    if n_inner < least or n_sharp < share * n_inner:
        return None
    return (f"{n_sharp} of the {n_inner} edges between two faces are marked sharp, as an "
            "import with one normal per face marks them, so the result is shaded almost "
            "faceted: for smooth shading turn off Use Sharp Edges, or clear the sharp edges "
            "first (Object > Shade Smooth with Keep Sharp Edges off)")
