"""The subdivision schemes, one record each (as OpenSubdiv's ``Sdc::Scheme``
and ``Sdc::SchemeTypeTraits`` do).

A :class:`Scheme` holds what the rest of the engine knows about a scheme: its
name (the value of ``Settings.scheme``), its label for messages, the faces its
masks need, the valences of its regular vertices, how many faces subdivision
makes, and the function that builds one level (:mod:`.loop`,
:mod:`.butterfly`, :mod:`.catmull_clark`).  :data:`SCHEMES` has them by name;
:func:`refine_all` refines a mesh level by level with one of them.
"""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import butterfly, catmull_clark, loop
from .clock import NO_CLOCK
from .refinement import require_triangles


@dataclass(frozen=True)
class Scheme:
    """One subdivision scheme.

    Attributes
    ----------
    name : str
        ``'LOOP'``, ``'BUTTERFLY'`` or ``'CATMULL_CLARK'``: the value of
        ``Settings.scheme``.
    label : str
        The name in messages: ``"Loop"``, ``"Butterfly"``, ``"Catmull-Clark"``.
    needs_triangles : bool
        Whether every face must be a triangle (Loop, Butterfly); Catmull-Clark
        takes any polygons.
    regular_valence : (int, int)
        Valence of a regular vertex inside and on the boundary: ``(6, 4)``
        for the triangle schemes, ``(4, 3)`` for Catmull-Clark.
    build_level : callable
        ``build_level(topo, boundary_smooth, edge_sharpness, vertex_sharpness,
        clock) -> Refinement``: the scheme module's ``refine``
        (``boundary_smooth`` is read by Catmull-Clark only), without the face
        check of :meth:`refine`.
    """

    name: str
    label: str
    needs_triangles: bool
    regular_valence: tuple
    build_level: Callable = field(repr=False, compare=False)

    @property
    def refined_face_size(self):
        """int: the size of every face a level refines to (3 for the schemes of
        triangles, 4 for Catmull-Clark's quads)."""
        return 3 if self.needs_triangles else 4

    def refine(self, topo, boundary_smooth="ALL", edge_sharpness=None, vertex_sharpness=None,
               clock=NO_CLOCK):
        """One level of this scheme.

        Parameters
        ----------
        topo : Topology
            The mesh to refine (``V`` vertices, ``E`` edges).
        boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
            Catmull-Clark's boundary rule (:func:`.catmull_clark.refine`).
        edge_sharpness : (E,) float, optional
            Crease sharpness of every edge (:mod:`.creases`).
        vertex_sharpness : (V,) float, optional
            Corner sharpness of every vertex.
        clock : Clock, optional
            Times the split as ``'topology'`` and the masks as ``'stencils'``.

        Returns
        -------
        Refinement

        Raises
        ------
        SubdivisionError
            If the scheme needs triangles and a face is not one, or the
            scheme's own checks fail.
        """
        if self.needs_triangles:
            require_triangles(topo, self.label)
        return self.build_level(topo, boundary_smooth, edge_sharpness, vertex_sharpness, clock)

    def faces_after(self, n_faces, n_corners, levels):
        """Number of faces after ``levels`` levels, without subdividing.

        Parameters
        ----------
        n_faces : int
            Faces of the input mesh.
        n_corners : int
            Face corners of the input mesh.
        levels : int
            ``>= 1``.

        Returns
        -------
        int
            Catmull-Clark makes one quad per corner, then 4 per quad; Loop and
            Butterfly make 4 triangles per triangle, after triangulation
            (``n_corners - 2 * n_faces`` triangles).
        """
        if self.needs_triangles:
            return (n_corners - 2 * n_faces) * 4 ** levels
        return n_corners * 4 ** (levels - 1)

    def corners_after(self, n_faces, n_corners, levels):
        """Number of face corners after ``levels`` levels (:meth:`faces_after` times 3 for
        the schemes of triangles, 4 for Catmull-Clark's quads); ``n_corners`` for 0 levels."""
        if levels < 1:
            return n_corners
        return self.faces_after(n_faces, n_corners, levels) * self.refined_face_size


#: The schemes by name, in the order of the operator's menu.
SCHEMES = {scheme.name: scheme for scheme in (
    Scheme("LOOP", "Loop", needs_triangles=True, regular_valence=(6, 4),
           build_level=lambda topo, boundary_smooth, es, vs, clock: loop.refine(
               topo, es, vs, clock=clock)),
    Scheme("BUTTERFLY", "Butterfly", needs_triangles=True, regular_valence=(6, 4),
           build_level=lambda topo, boundary_smooth, es, vs, clock: butterfly.refine(
               topo, es, vs, clock=clock)),
    Scheme("CATMULL_CLARK", "Catmull-Clark", needs_triangles=False, regular_valence=(4, 3),
           build_level=lambda topo, boundary_smooth, es, vs, clock: catmull_clark.refine(
               topo, boundary_smooth, es, vs, clock=clock)),
)}


def refine_all(topo, scheme, levels, boundary_smooth="ALL", edge_sharpness=None,
               vertex_sharpness=None, clock=NO_CLOCK):
    """Refine ``levels`` times, carrying crease sharpness down.

    Parameters
    ----------
    topo : Topology
        The mesh to refine (``V`` vertices, ``E`` edges).
    scheme : {'LOOP', 'BUTTERFLY', 'CATMULL_CLARK'}
        A key of :data:`SCHEMES`.
    levels : int
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
        Catmull-Clark's boundary rule.
    edge_sharpness : (E,) float, optional
        Crease sharpness of the edges of ``topo``.
    vertex_sharpness : (V,) float, optional
        Corner sharpness of the vertices of ``topo``.
    clock : Clock, optional

    Returns
    -------
    list of Refinement
        One per level, coarsest first.
    """
    record = SCHEMES[scheme]
    out = []
    for _ in range(levels):
        level = record.refine(topo, boundary_smooth, edge_sharpness, vertex_sharpness, clock)
        out.append(level)
        edge_sharpness = getattr(level, "child_edge_sharpness", None)
        vertex_sharpness = getattr(level, "child_vertex_sharpness", None)
        topo = level.topology
    return out


def irregular_vertices(topo, scheme):
    """Extraordinary vertices for ``scheme``'s face type.

    A vertex is regular with the valences of :attr:`Scheme.regular_valence`
    (6 inside and 4 on the boundary for the triangle schemes, 4 and 3 for
    Catmull-Clark); vertices in no face are not counted as irregular.

    Parameters
    ----------
    topo : Topology
    scheme : {'LOOP', 'BUTTERFLY', 'CATMULL_CLARK'}

    Returns
    -------
    (V,) bool
    """
    inside, border = SCHEMES[scheme].regular_valence
    regular = np.where(topo.boundary_vert, border, inside)
    return (topo.valence != regular) & (topo.valence > 0)


__all__ = ["Scheme", "SCHEMES", "refine_all", "irregular_vertices"]
