"""The engine's Catmull-Clark against Blender's own Subdivision Surface modifier.

Blender's modifier (OpenSubdiv) with ``use_limit_surface=False`` and
``use_creases=False`` computes the same uniform refinement we do; its vertex
order differs, so vertices are matched by nearest neighbour.
"""

import bpy
import numpy as np
import pytest
from mathutils.kdtree import KDTree


from bpy_helpers import (creased_primitive, data_object, mesh_arrays, primitive,
                         subsurf_arrays, subsurf_uv_difference)
from subdivision_shading.ops_subdiv import subdivide



def blender_subsurf(obj, levels, boundary_smooth):
    return subsurf_arrays(obj, levels, use_limit_surface=False, use_creases=False,
                          boundary_smooth=boundary_smooth)




MESHES = {
    "cube": lambda: primitive("cube"),                                 # closed quads
    "suzanne": lambda: primitive("monkey"),                            # quads + tris, open
    "grid": lambda: primitive("grid"),                                 # open, 4 corners
    "cylinder": lambda: primitive("cylinder"),                         # 32-gon caps
    "hexaSphere": lambda: data_object("hexaSphere.obj"),             # n-gons only
    "mixedFaring": lambda: data_object("mixedFaring.obj"),           # open, mixed n-gons
    "catmark_fvar_bound1": lambda: data_object("catmark_fvar_bound1.obj"),
    "hand_lowres": lambda: data_object("hand_lowres.obj"),           # open triangles
}


def max_mismatch(ours, theirs):
    tree = KDTree(theirs.shape[0])
    for i, co in enumerate(theirs):
        tree.insert(co, i)
    tree.balance()
    return max(tree.find(co)[2] for co in ours)


@pytest.mark.parametrize("boundary_smooth", ["ALL", "PRESERVE_CORNERS"])
@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("name", list(MESHES))
def test_catmull_clark_positions_match_blenders_subsurf(clean_scene, name, levels, boundary_smooth):
    obj = MESHES[name]()
    p, cv, fo = mesh_arrays(obj.data)
    ours = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=levels,
                     boundary_smooth=boundary_smooth, use_limit_surface=False)
    bp, bcv, bfo = blender_subsurf(obj, levels, boundary_smooth)
    assert ours.positions.shape == bp.shape
    assert ours.n_faces == bfo.size - 1
    diag = np.linalg.norm(p.max(0) - p.min(0))
    assert max_mismatch(ours.positions, bp) / diag < 1e-6
    assert max_mismatch(bp, ours.positions) / diag < 1e-6


def test_boundary_smooth_settings_give_different_corners(clean_scene):
    obj = primitive("grid")
    p, cv, fo = mesh_arrays(obj.data)
    a = subdivide(p, cv, fo, levels=1, boundary_smooth="ALL").positions
    b = subdivide(p, cv, fo, levels=1, boundary_smooth="PRESERVE_CORNERS").positions
    assert np.abs(a - b).max() > 1e-3



@pytest.mark.parametrize("uv_smooth", ["PRESERVE_BOUNDARIES", "NONE"])
@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("name", ["catmark_fvar_bound1.obj", "spot_control_mesh.obj"])
def test_catmull_clark_uvs_match_blenders_subsurf(clean_scene, name, levels, uv_smooth):
    obj, p, cv, fo, uv = data_object(name, uv=True)
    ours = subdivide(p, cv, fo, levels=levels, use_limit_surface=False)
    our_uv = ours.interpolate_corners(uv, uv_smooth)
    worst = subsurf_uv_difference(obj, ours, our_uv, levels, use_limit_surface=False,
                                  use_creases=False, uv_smooth=uv_smooth)
    assert worst < 1e-5


def test_uv_smooth_modes_differ_inside_uv_islands(clean_scene):
    _, p, cv, fo, uv = data_object("spot_control_mesh.obj", uv=True)
    r = subdivide(p, cv, fo, levels=2)
    gap = np.abs(r.interpolate_corners(uv, "PRESERVE_BOUNDARIES") - r.interpolate_corners(uv))
    assert gap.max() > 1e-3


@pytest.mark.parametrize("crease", [1.0, 0.5, 0.3])
@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("kind", ["cube", "monkey"])
def test_catmull_clark_creases_match_blenders_subsurf(clean_scene, kind, levels, crease):
    obj, pairs, values, corners = creased_primitive(kind, crease)
    p, cv, fo = mesh_arrays(obj.data)
    # Blender's crease c is OpenSubdiv sharpness 10 c^2
    ours = subdivide(p, cv, fo, levels=levels, use_limit_surface=False,
                     creases=(pairs, 10.0 * values.astype(float) ** 2, 10.0 * corners ** 2))
    mod = obj.modifiers.new("oracle", "SUBSURF")
    mod.levels, mod.use_limit_surface, mod.use_creases = levels, False, True
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    bp = mesh_arrays(evaluated.to_mesh())[0]
    evaluated.to_mesh_clear()
    diag = np.linalg.norm(p.max(0) - p.min(0))
    assert max_mismatch(ours.positions, bp) / diag < 1e-6
    smooth = subdivide(p, cv, fo, levels=levels, use_limit_surface=False).positions
    assert np.abs(smooth - ours.positions).max() / diag > 1e-3  # the creases matter
