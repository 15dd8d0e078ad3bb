"""The engine's Catmull-Clark against Blender's own Subdivision Surface modifier.

Blender's modifier (OpenSubdiv) with ``use_limit_surface=False`` and
``use_creases=False`` computes the same uniform refinement we do; its vertex
order differs, so vertices are matched by nearest neighbour.
"""

import bpy
import numpy as np
import pytest
from mathutils.kdtree import KDTree

from meshes import read_obj
from objfile import faces_of
from subdivision_shading.ops_subdiv import subdivide


def mesh_arrays(mesh):
    n_v, n_c, n_f = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
    p = np.empty(3 * n_v, np.float32)
    mesh.attributes["position"].data.foreach_get("vector", p)
    cv = np.empty(n_c, np.int32)
    mesh.attributes[".corner_vert"].data.foreach_get("value", cv)
    start = np.empty(n_f, np.int32)
    mesh.polygons.foreach_get("loop_start", start)
    return p.reshape(-1, 3).astype(np.float64), cv, np.append(start, n_c)


def blender_subsurf(obj, levels, boundary_smooth):
    mod = obj.modifiers.new("oracle", "SUBSURF")
    mod.levels = levels
    mod.use_limit_surface = False
    mod.use_creases = False
    mod.boundary_smooth = boundary_smooth
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    out = mesh_arrays(evaluated.to_mesh())
    evaluated.to_mesh_clear()
    obj.modifiers.remove(mod)
    return out


def obj_from_file(name):
    p, cv, fo = read_obj(name)
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(p.tolist(), [], faces_of(cv, fo))
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def primitive(kind):
    getattr(bpy.ops.mesh, f"primitive_{kind}_add")()
    return bpy.context.object


MESHES = {
    "cube": lambda: primitive("cube"),                                 # closed quads
    "suzanne": lambda: primitive("monkey"),                            # quads + tris, open
    "grid": lambda: primitive("grid"),                                 # open, 4 corners
    "cylinder": lambda: primitive("cylinder"),                         # 32-gon caps
    "hexaSphere": lambda: obj_from_file("hexaSphere.obj"),             # n-gons only
    "mixedFaring": lambda: obj_from_file("mixedFaring.obj"),           # open, mixed n-gons
    "catmark_fvar_bound1": lambda: obj_from_file("catmark_fvar_bound1.obj"),
    "hand_lowres": lambda: obj_from_file("hand_lowres.obj"),           # open triangles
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
                     boundary_smooth=boundary_smooth)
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
