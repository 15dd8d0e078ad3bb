"""Subdivision shading engine: numpy only, no Blender.

Alexa & Boubekeur, *Subdivision Shading*, ACM TOG 27(5), 2008: vertex normals
are subdivided with the same masks as vertex positions (Loop, modified
Butterfly, Catmull-Clark), which hides the shading artifacts of subdivision
surfaces around irregular vertices.

Entry point::

    from ops_subdiv import subdivide
    result = subdivide(positions, corner_verts, face_offsets,
                       scheme="LOOP", levels=3, normal_level=1)
    result.positions, result.corner_verts, result.face_offsets, result.normals

Modules: :mod:`.cleanup` (any polygon soup made manifold, with warnings),
:mod:`.topology` (connectivity from flat arrays), :mod:`.stencils` (the
sparse linear maps), :mod:`.refinement` (child connectivity), :mod:`.loop`,
:mod:`.butterfly`, :mod:`.catmull_clark` (the masks), :mod:`.facevarying`
(UV maps smoothed inside their islands), :mod:`.normals` (surface normals,
spherical averages), :mod:`.pipeline` (plans, level by level).
"""

from .errors import SubdivisionError
from .pipeline import Plan, SubdivisionResult, evaluate, irregular_vertices, subdivide
from .settings import CHOICES, Settings
from .stencils import StencilTable
from .topology import Topology

__all__ = ["subdivide", "Plan", "evaluate", "Settings", "SubdivisionError", "SubdivisionResult",
           "StencilTable", "Topology", "irregular_vertices", "CHOICES"]
