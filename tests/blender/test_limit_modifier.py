"""The limit surface against Blender's own Subdivision Surface modifier.

With ``use_limit_surface=True`` the modifier evaluates OpenSubdiv's patches at
the refined vertices; its ``quality`` is the patches' isolation level around
extraordinary features.  Measured (largest distance over the bounding-box
diagonal, levels 1-3; the engine's limit is exact):

* smooth meshes, both boundary rules: about 1e-7 (float32) once ``quality`` is
  at least ``levels``; 2e-3..4e-2 below that;
* a boundary corner of one face with ``boundary_smooth='ALL'``: 4e-3 at quality
  1, a quarter of that per quality, 4e-6 at 6;
* semi-sharp creases: about 1e-7 from quality 3 on;
* darts (an infinitely sharp edge ending inside the surface): 1e-3..1e-2 at
  quality 1, half of that per quality, 2e-4 (cube) and 3e-5 (Suzanne) at 6.

The tests use the highest quality, 6.  Vertex orders differ, so vertices are
matched by nearest neighbour both ways.
"""

import bpy  # before numpy

import numpy as np
import pytest
from mathutils.kdtree import KDTree

from bpy_helpers import (add_cube, creased_primitive, data_object, mesh_arrays, positions,
                         primitive, run, select_only, subsurf_uv_difference)
from subdivision_shading.ops_subdiv import subdivide

QUALITY = 6



def modifier_positions(obj, levels, quality=QUALITY, limit=True, creases=False,
                       boundary_smooth="ALL"):
    mod = obj.modifiers.new("limit", 'SUBSURF')
    mod.levels, mod.quality, mod.use_limit_surface = levels, quality, limit
    mod.use_creases, mod.boundary_smooth = creases, boundary_smooth
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    out = positions(evaluated.to_mesh()).astype(np.float64)
    evaluated.to_mesh_clear()
    obj.modifiers.remove(mod)
    return out


def gap(ours, theirs):
    """Largest nearest-neighbour distance, both ways."""
    def one_way(a, b):
        tree = KDTree(len(b))
        for i, co in enumerate(b):
            tree.insert(co, i)
        tree.balance()
        return max(tree.find(co)[2] for co in a)
    assert ours.shape == theirs.shape
    return max(one_way(ours, theirs), one_way(theirs, ours))


MESHES = {
    "cube": lambda: primitive("cube"),
    "suzanne": lambda: primitive("monkey"),       # open, triangles, a vertex of two faces
    "grid": lambda: primitive("grid"),            # open, four corners of one face
    "cylinder": lambda: primitive("cylinder"),    # 32-gon caps
    "hexaSphere": lambda: data_object("hexaSphere.obj"),
    "mixedFaring": lambda: data_object("mixedFaring.obj"),
}


def tolerance(name, boundary_smooth):
    # Blender's patches approximate a one-face boundary corner in 'ALL' (see above)
    return 1e-5 if name == "grid" and boundary_smooth == "ALL" else 5e-7


# levels per mesh: Blender's patches at quality 6 around hexaSphere's 882 face points
# and the matching in Python make the larger cases slow
LEVELS = {"cube": (1, 2, 3), "suzanne": (1, 2, 3), "grid": (1, 2, 3), "cylinder": (1, 2),
          "hexaSphere": (1,), "mixedFaring": (1, 2)}


@pytest.mark.parametrize("boundary_smooth", ["ALL", "PRESERVE_CORNERS"])
@pytest.mark.parametrize("name, levels", [(name, levels) for name in MESHES
                                          for levels in LEVELS[name]])
def test_limit_positions_match_blenders_modifier(clean_scene, name, levels, boundary_smooth):
    obj = MESHES[name]()
    p, cv, fo = mesh_arrays(obj.data)
    ours = subdivide(p, cv, fo, levels=levels, boundary_smooth=boundary_smooth)
    theirs = modifier_positions(obj, levels, boundary_smooth=boundary_smooth)
    diag = np.linalg.norm(np.ptp(p, axis=0))
    assert gap(ours.positions, theirs) / diag < tolerance(name, boundary_smooth)
    if name != "grid":  # a flat regular grid's limit points are its refined points
        # the limit is not the refinement: the comparison has something to see
        refined = modifier_positions(obj, levels, limit=False, boundary_smooth=boundary_smooth)
        assert gap(ours.positions, refined) / diag > 1e-4


def crease_setup(kind, crease, every=3):
    """A primitive with every ``every``-th edge and every 5th vertex creased by ``crease``,
    and those creases as OpenSubdiv sharpness (Blender's crease c is sharpness 10 c^2)."""
    obj, edges, values, corners = creased_primitive(kind, crease, every)
    return obj, (edges, 10.0 * values.astype(float) ** 2, 10.0 * corners.astype(float) ** 2)


@pytest.mark.parametrize("crease", [0.5, 0.3])
@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("kind", ["cube", "monkey"])
def test_semi_sharp_creases_match_blenders_modifier(clean_scene, kind, levels, crease):
    # sharpness 2.5 outlasts levels 1 and 2: the engine refines those vertices on
    obj, creases = crease_setup(kind, crease)
    p, cv, fo = mesh_arrays(obj.data)
    ours = subdivide(p, cv, fo, levels=levels, creases=creases)
    theirs = modifier_positions(obj, levels, creases=True)
    diag = np.linalg.norm(np.ptp(p, axis=0))
    assert gap(ours.positions, theirs) / diag < 5e-7


@pytest.mark.parametrize("levels", [1, 2])
@pytest.mark.parametrize("kind", ["cube", "monkey"])
def test_blenders_modifier_approaches_the_exact_limit_at_darts(clean_scene, kind, levels):
    # crease 1.0 is infinitely sharp: edges of it ending inside the surface are
    # darts, which Blender's patches approximate better with every quality
    obj, creases = crease_setup(kind, 1.0)
    p, cv, fo = mesh_arrays(obj.data)
    ours = subdivide(p, cv, fo, levels=levels, creases=creases).positions
    diag = np.linalg.norm(np.ptp(p, axis=0))
    gaps = [gap(ours, modifier_positions(obj, levels, quality=q, creases=True)) / diag
            for q in (4, 5, 6)]
    assert gaps[2] < 0.6 * gaps[1] < 0.36 * gaps[0]
    assert gaps[2] < 3e-4


@pytest.mark.parametrize("limit", [True, False])
def test_the_operator_puts_the_cube_where_the_modifier_does(clean_scene, addon, limit):
    obj = add_cube()
    expected = modifier_positions(obj, 2, limit=limit)
    run(levels=2, use_limit_surface=limit)
    assert gap(positions(obj.data).astype(np.float64), expected) < 2e-6


def test_the_limit_setting_is_on_by_default_and_stored_on_the_object(clean_scene, addon):
    obj = add_cube()
    assert obj.subdivision_shading.use_limit_surface is True
    rna = bpy.ops.object.subdivision_shading.get_rna_type()
    assert rna.properties["use_limit_surface"].default is True
    run(levels=1, use_limit_surface=False)
    assert obj.subdivision_shading.use_limit_surface is False


def test_shape_keys_follow_the_positions_to_the_limit(clean_scene, addon):
    obj = add_cube()
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name="Up")
    up = np.empty(8 * 3, np.float32)
    key.data.foreach_get("co", up)
    key.data.foreach_set("co", (up.reshape(-1, 3) + [0.0, 0.0, 0.5]).ravel())
    select_only(obj)
    run(levels=2)
    blocks = obj.data.shape_keys.key_blocks
    basis = np.empty(len(obj.data.vertices) * 3, np.float32)
    blocks["Basis"].data.foreach_get("co", basis)
    np.testing.assert_allclose(basis.reshape(-1, 3), positions(obj.data), atol=1e-6)
    moved = np.empty_like(basis)
    blocks["Up"].data.foreach_get("co", moved)
    np.testing.assert_allclose(moved.reshape(-1, 3) - basis.reshape(-1, 3),
                               np.tile([0.0, 0.0, 0.5], (len(obj.data.vertices), 1)), atol=1e-6)



@pytest.mark.parametrize("uv_smooth", ["PRESERVE_BOUNDARIES", "NONE"])
@pytest.mark.parametrize("levels", [1, 2])
@pytest.mark.parametrize("name", ["catmark_fvar_bound1.obj", "spot_control_mesh.obj"])
def test_uvs_on_the_limit_match_blenders_modifier(clean_scene, name, levels, uv_smooth):
    # the modifier evaluates UV maps at the limit too (inside islands; linear seams stay)
    obj, p, cv, fo, uv = data_object(name, uv=True)
    ours = subdivide(p, cv, fo, levels=levels)
    our_uv = ours.interpolate_corners(uv, uv_smooth)
    worst = subsurf_uv_difference(obj, ours, our_uv, levels, quality=QUALITY,
                                  use_limit_surface=True, use_creases=False, uv_smooth=uv_smooth)
    assert worst < 1e-6
    if uv_smooth == "PRESERVE_BOUNDARIES":  # and the limit moved them: something to see
        refined = subdivide(p, cv, fo, levels=levels, use_limit_surface=False)
        assert np.abs(refined.interpolate_corners(uv, uv_smooth) - our_uv).max() > 1e-4
