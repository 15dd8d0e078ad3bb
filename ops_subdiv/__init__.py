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

Modules, each importing only those listed before it (and :mod:`.errors`,
:mod:`.clock`, :mod:`.threads`, the shared thread pool: ``threads.set_max_threads``
caps it, and :mod:`.pages`, numpy's huge-page advice off for the largest runs): :mod:`.topology` (connectivity from flat arrays),
:mod:`.cleanup` (any polygon soup checked as Blender takes it, with warnings),
:mod:`.stencils` (the sparse linear maps), :mod:`.refinement` (child
connectivity), :mod:`.creases` (semi-sharp crease rules), :mod:`.loop`,
:mod:`.butterfly`, :mod:`.catmull_clark` (the masks), :mod:`.schemes` (one
record per scheme, and refinement level by level), :mod:`.normals` (surface
normals, spherical averages), :mod:`.settings` (what to compute),
:mod:`.facevarying` (UV maps smoothed inside their islands), :mod:`.sharp`
(the mesh cut along sharp edges, for the normals), :mod:`.plan` (every
level's tables for one topology), :mod:`.result` (the refined mesh and the
blend of its normals), :mod:`.pipeline` (:func:`subdivide`, :func:`evaluate`).
"""

from .errors import SubdivisionError
from .pipeline import evaluate, subdivide
from .plan import Plan
from .result import SubdivisionResult
from .schemes import SCHEMES, Scheme, irregular_vertices
from .settings import CHOICES, Settings
from .stencils import StencilTable
from .topology import Topology

__all__ = ["subdivide", "Plan", "evaluate", "Settings", "SubdivisionError", "SubdivisionResult",
           "StencilTable", "Topology", "irregular_vertices", "CHOICES", "SCHEMES", "Scheme"]
