"""What the output mesh is written from (mesh_io.MeshOutput)."""

import bpy  # noqa: F401  (before numpy)
import numpy as np

from meshes import read_obj
from subdivision_shading import mesh_io
from subdivision_shading.ops_subdiv import subdivide


def test_the_output_writes_the_finest_levels_connectivity_without_copies():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    result = subdivide(p, cv, fo, levels=2)
    out = mesh_io.MeshOutput(result=result, material_index=None, uv_maps=[], normals=None,
                             blend_weights=None)
    # the engine keeps them in Blender's int32: foreach_set reads them as they are
    for written, kept in ((out.corner_verts, result.corner_verts), (out.edges, result.edges),
                          (out.corner_edges, result.corner_edges),
                          (out.loop_starts, result.face_offsets)):
        assert written.dtype == np.int32 and np.shares_memory(written, kept)
