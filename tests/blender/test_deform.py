"""Deforming objects (deform.py): subdivision shading that follows armatures, shape keys
and deformers, frame by frame, against the ideal.

The ideal is the static run on a copy of the cage deformed the same way (same
settings): what subdivision shading of the posed character is.  Blender 4.5+
sets the subdivided normals in Geometry Nodes and must match it (positions
within 1e-4 of the diagonal, normals median <= 0.1 deg, p99 <= 1 deg); Blender
4.2 - 4.4 keep the rest normals in tangent space, which turn with the surface
(median <= 3 deg).  The three cases of the issue: a cylinder with a two-bone
armature bent 90 degrees, a UV sphere with a shape key at 1.0, Suzanne inside a
lattice.
"""

import math
import os
import subprocess
import sys

import bpy  # before numpy

import numpy as np
import pytest
from bpy_helpers import NEW_CUSTOM_NORMALS, add_cube, run, select_only

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs"))
from _rig import add_rigged_cylinder  # noqa: E402  (shared with the export test and the figure)
from _rig import mesh_arrays as rig_arrays  # noqa: E402

pytestmark = pytest.mark.usefixtures("clean_scene")

#: Position error allowed, as a share of the bounding box's diagonal.
POSITION_TOLERANCE = 1e-4


# --- scenes ---------------------------------------------------------------------------

def add_sphere_with_shape_key():
    """A UV sphere with a shape key (a bulge and a wave) at 1.0."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    obj = bpy.context.object
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name="Bulge")
    co = np.empty(len(key.data) * 3, np.float32)
    key.data.foreach_get("co", co)
    co = co.reshape(-1, 3)
    co[:, 0] *= 1.0 + 0.6 * np.clip(co[:, 2], 0, None)
    co[:, 1] += 0.3 * np.sin(3 * co[:, 2])
    key.data.foreach_set("co", co.ravel())
    key.value = 1.0
    return obj


def add_suzanne_in_a_lattice():
    """Suzanne inside a 3x3x3 lattice whose points are bent and sheared."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.object
    lattice = bpy.data.lattices.new("Lattice")
    lattice.points_u = lattice.points_v = lattice.points_w = 3
    holder = bpy.data.objects.new("Lattice", lattice)
    bpy.context.collection.objects.link(holder)
    holder.scale = (3, 2.5, 2.5)
    for point in lattice.points:
        x, y, z = point.co
        point.co_deform = (x * (1 + 0.5 * z), y + 0.25 * x * x, z + 0.3 * x)
    obj.modifiers.new("Lattice", 'LATTICE').object = holder
    select_only(obj)
    return obj


CASES = {"armature": add_rigged_cylinder, "shape key": add_sphere_with_shape_key,
         "lattice": add_suzanne_in_a_lattice}


# --- measuring ------------------------------------------------------------------------

def evaluated(obj):
    """Positions, corner normals and corner vertices of the object as evaluated."""
    return rig_arrays(obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data)


def ideal(obj, **settings):
    """The static run on a copy of the cage deformed as ``obj``'s deformers have it now."""
    from subdivision_shading import deform
    modifier = deform.modifier_of(obj)
    modifier.show_viewport = False
    try:
        mesh = bpy.data.meshes.new_from_object(
            obj.evaluated_get(bpy.context.evaluated_depsgraph_get()))
    finally:
        modifier.show_viewport = True
    copy = bpy.data.objects.new("Ideal", mesh)
    bpy.context.collection.objects.link(copy)
    active = bpy.context.view_layer.objects.active
    select_only(copy)
    run(deform_mode='STATIC', **settings)
    positions, normals, cv = evaluated(copy)
    bpy.data.objects.remove(copy)
    select_only(active)
    return positions, normals, cv


def compare(obj, **settings):
    """``(position error / diagonal, median deg, p99 deg)`` of ``obj`` against the ideal."""
    got_p, got_n, got_cv = evaluated(obj)
    want_p, want_n, want_cv = ideal(obj, **settings)
    np.testing.assert_array_equal(got_cv, want_cv)
    diagonal = np.linalg.norm(want_p.max(axis=0) - want_p.min(axis=0))
    cos = np.sum(got_n * want_n, axis=1) / (np.linalg.norm(got_n, axis=1)
                                           * np.linalg.norm(want_n, axis=1))
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return (float(np.abs(got_p - want_p).max() / diagonal), float(np.median(angle)),
            float(np.percentile(angle, 99)))


def assert_follows(obj, **settings):
    position, median, p99 = compare(obj, **settings)
    assert position <= POSITION_TOLERANCE
    if NEW_CUSTOM_NORMALS:
        assert median <= 0.1 and p99 <= 1.0, (median, p99)
    else:  # tangent-space rest normals turning with the surface
        assert median <= 3.0, (median, p99)


def helper_data():
    """Names of the add-on's helper objects, meshes and node groups."""
    return (sorted(o.name for o in bpy.data.objects if "(subdivision shading" in o.name),
            sorted(m.name for m in bpy.data.meshes if "(subdivision shading" in m.name),
            sorted(g.name for g in bpy.data.node_groups if g.name.startswith("Subdivision")))


# --- following the deformation --------------------------------------------------------

@pytest.mark.parametrize("case", sorted(CASES))
def test_the_deforming_result_is_the_subdivision_of_the_deformed_cage(addon, case):
    obj = CASES[case]()
    cage = obj.data
    run(levels=2, deform_mode='FOLLOW')
    assert obj.data == cage and len(cage.polygons) < 1000  # the cage is left as it was
    assert [m.type for m in obj.modifiers][-1] == 'NODES'
    assert_follows(obj, levels=2)


def test_the_result_follows_an_animated_bone_frame_by_frame(addon):
    obj = add_rigged_cylinder(bend=0.0)
    bone = bpy.data.objects["Rig"].pose.bones["upper"]
    for frame, angle in ((1, 0.0), (10, 90.0)):
        bone.rotation_euler = (math.radians(angle), 0, 0)
        bone.keyframe_insert("rotation_euler", frame=frame)
    run(levels=2, deform_mode='FOLLOW')
    seen = []
    for frame in (1, 4, 10):
        bpy.context.scene.frame_set(frame)
        seen.append(evaluated(obj)[0].copy())
        assert_follows(obj, levels=2)
    assert np.abs(seen[0] - seen[2]).max() > 1.0  # the top really moved


@pytest.mark.parametrize("settings", [
    dict(levels=2, normal_level=1), dict(levels=3, normal_level=2), dict(levels=2, normal_level=2),
    dict(levels=1), dict(levels=2, geometry='FLAT'), dict(levels=2, normal_weighting='AREA'),
    dict(levels=2, normal_weighting='UNIFORM')], ids=repr)
def test_other_settings_follow_too(addon, settings):
    obj = add_suzanne_in_a_lattice()
    run(deform_mode='FOLLOW', **settings)
    assert_follows(obj, **settings)


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_triangle_schemes_follow(addon, scheme):
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2)
    obj = bpy.context.object
    obj.modifiers.new("Twist", 'SIMPLE_DEFORM').angle = math.radians(60)
    run(levels=2, scheme=scheme, deform_mode='FOLLOW')
    assert_follows(obj, levels=2, scheme=scheme)


@pytest.mark.parametrize("normal_level", [0, 1])
def test_sharp_edges_keep_their_own_normals_per_corner(addon, normal_level):
    obj = add_rigged_cylinder()
    mesh = obj.data
    edges = np.empty(len(mesh.edges) * 2, np.int32)
    mesh.edges.foreach_get("vertices", edges)
    edges = edges.reshape(-1, 2)
    rim = (edges < 24).all(axis=1) | (edges >= 16 * 24).all(axis=1)  # the caps' rims
    mesh.attributes.new("sharp_edge", 'BOOLEAN', 'EDGE').data.foreach_set("value", rim)
    run(levels=2, normal_level=normal_level, deform_mode='FOLLOW')
    assert_follows(obj, levels=2, normal_level=normal_level)


def test_a_blend_follows_with_the_meshs_own_surface_normals(addon):
    # the surface normals of the blend are Blender's normals of the subdivided mesh; on
    # the limit surface the static run uses its exact normals, a little different
    obj = add_rigged_cylinder()
    run(levels=2, blend_factor=0.5, deform_mode='FOLLOW')
    position, median, p99 = compare(obj, levels=2, blend_factor=0.5)
    assert position <= POSITION_TOLERANCE and median <= (0.2 if NEW_CUSTOM_NORMALS else 3.0)


def test_the_output_keeps_no_helper_attribute(addon):
    obj = add_suzanne_in_a_lattice()
    run(levels=2, deform_mode='FOLLOW')
    mesh = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    assert not [a.name for a in mesh.attributes if a.name.startswith("subdivision_shading")]
    assert "UVMap" in mesh.uv_layers


# --- which objects follow ---------------------------------------------------------------

def test_static_subdivides_the_mesh_itself(addon):
    obj = add_rigged_cylinder()
    run(levels=1, deform_mode='STATIC')
    assert [m.type for m in obj.modifiers] == ['ARMATURE']
    assert obj.subdivision_shading.cage != obj.data and len(obj.data.polygons) > 400
    assert helper_data() == ([], [], [])


def test_auto_is_the_default_so_a_rigged_object_follows(addon):
    obj = add_rigged_cylinder()
    run(levels=1)
    assert obj.subdivision_shading.deform_mode == 'AUTO'
    assert [m.type for m in obj.modifiers] == ['ARMATURE', 'NODES']
    assert obj.subdivision_shading.cage == obj.data  # the mesh stays the cage
    assert_follows(obj, levels=1)


def test_auto_leaves_an_object_without_deformers_static(addon):
    cube = add_cube()
    run(levels=1)
    assert len(cube.modifiers) == 0 and len(cube.data.polygons) == 24
    assert helper_data() == ([], [], [])


def test_auto_follows_only_an_object_that_deforms(addon):
    cube = add_cube()
    run(levels=1, deform_mode='AUTO')
    assert len(cube.modifiers) == 0 and len(cube.data.polygons) == 24
    obj = add_sphere_with_shape_key()
    run(levels=1, deform_mode='AUTO')
    assert obj.subdivision_shading.cage == obj.data and obj.modifiers[-1].type == 'NODES'


def test_the_modifier_goes_after_the_deformers_and_before_the_rest(addon):
    obj = add_rigged_cylinder()
    obj.modifiers.new("Bevel", 'BEVEL')
    run(levels=1, deform_mode='FOLLOW')
    assert [m.type for m in obj.modifiers] == ['ARMATURE', 'NODES', 'BEVEL']


# --- the workflow -----------------------------------------------------------------------

def test_running_again_rebuilds_in_place_and_static_removes_it(addon):
    obj = add_rigged_cylinder()
    run(levels=2, deform_mode='FOLLOW')
    first = helper_data()
    run(levels=1, deform_mode='FOLLOW')
    assert helper_data() == first and len(obj.modifiers) == 2
    assert_follows(obj, levels=1)
    run(levels=1, deform_mode='STATIC')
    assert helper_data() == ([], [], []) and [m.type for m in obj.modifiers] == ['ARMATURE']
    assert obj.subdivision_shading.cage is not None and obj.subdivision_shading.cage != obj.data


def test_a_static_result_gives_way_to_its_cage(addon):
    obj = add_rigged_cylinder()
    run(levels=1)
    original = obj.subdivision_shading.cage
    run(levels=2, deform_mode='FOLLOW')
    assert obj.data.name == "Cylinder" and len(obj.data.polygons) == len(original.polygons)
    assert_follows(obj, levels=2)


def test_restore_cage_removes_the_modifier_and_its_helpers(addon):
    obj = add_rigged_cylinder()
    before = evaluated(obj)[0].copy()  # the deformed cage
    run(levels=2, deform_mode='FOLLOW')
    bpy.ops.object.subdivision_shading_restore_cage()
    assert [m.type for m in obj.modifiers] == ['ARMATURE']
    assert helper_data() == ([], [], [])
    np.testing.assert_array_equal(evaluated(obj)[0], before)


def test_edit_cage_then_finish_follows_the_edited_cage(addon):
    obj = add_rigged_cylinder()
    run(levels=2, deform_mode='FOLLOW')
    bpy.ops.object.subdivision_shading_edit_cage()
    assert obj.mode == 'EDIT'
    bpy.ops.mesh.select_all(action='SELECT')
    bpy.ops.transform.resize(value=(1.5, 1.5, 1.0))
    bpy.ops.object.subdivision_shading_edit_cage()  # Finish
    assert obj.mode == 'OBJECT' and obj.modifiers[-1].type == 'NODES'
    assert_follows(obj, levels=2)
    assert evaluated(obj)[0][:, 0].max() > 0.7  # the wider cage


def test_live_follows_a_changed_setting(addon):
    obj = add_rigged_cylinder()
    props = obj.subdivision_shading
    props.deform_mode = 'FOLLOW'
    props.live = True
    assert obj.modifiers[-1].type == 'NODES'
    props.normal_level = 1
    assert "Error" not in props.status
    assert_follows(obj, levels=2, normal_level=1)
    props.blend_factor = 0.5  # only the blend factor: the tree is kept, its value changed
    props.blend_factor = 0.25
    position, median, _ = compare(obj, levels=2, normal_level=1, blend_factor=0.25)
    assert position <= POSITION_TOLERANCE and median <= (0.2 if NEW_CUSTOM_NORMALS else 3.0)


def test_the_redo_panels_settings_reach_the_modifier(addon):
    # the redo panel runs the operator again with the changed settings on the same object
    obj = add_sphere_with_shape_key()
    run(levels=1, deform_mode='FOLLOW')
    run(levels=2, deform_mode='FOLLOW', scheme='CATMULL_CLARK', normal_level=1)
    assert obj.subdivision_shading.levels == 2 and obj.subdivision_shading.deform_mode == 'FOLLOW'
    assert_follows(obj, levels=2, normal_level=1)


def test_a_saved_file_follows_after_reopening(addon, tmp_path):
    obj = add_rigged_cylinder(bend=30.0)
    run(levels=2, deform_mode='FOLLOW')
    path = str(tmp_path / "rigged.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["Cylinder"]
    bpy.data.objects["Rig"].pose.bones["upper"].rotation_euler = (math.radians(90), 0, 0)
    select_only(obj)
    assert_follows(obj, levels=2)


EVALUATE_WITHOUT_THE_EXTENSION = """
import sys, bpy, numpy as np
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
bpy.data.objects["Rig"].pose.bones["upper"].rotation_euler = (1.2, 0, 0)
mesh = bpy.data.objects["Cylinder"].evaluated_get(bpy.context.evaluated_depsgraph_get()).data
n = np.empty(len(mesh.loops) * 3, np.float32)
mesh.corner_normals.foreach_get("vector", n)
np.save(sys.argv[2], n.reshape(-1, 3))
"""


def test_a_saved_file_follows_without_the_extension(addon, tmp_path):
    # a render farm opens the file with a Blender that has no Subdivision Shading
    obj = add_rigged_cylinder(bend=0.0)
    run(levels=2, deform_mode='FOLLOW')
    path, out = str(tmp_path / "farm.blend"), str(tmp_path / "normals.npy")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    env = dict(os.environ, PYTHONPATH="")
    done = subprocess.run([sys.executable, "-c", EVALUATE_WITHOUT_THE_EXTENSION, path, out],
                          capture_output=True, text=True, timeout=120, env=env)
    assert os.path.exists(out), done.stderr[-2000:]
    bpy.data.objects["Rig"].pose.bones["upper"].rotation_euler = (1.2, 0, 0)
    np.testing.assert_allclose(np.load(out), evaluated(obj)[1], atol=1e-5)
    assert_follows(obj, levels=2)


def test_an_obj_export_applies_the_deforming_result(addon, tmp_path):
    obj = add_rigged_cylinder()
    run(levels=2, deform_mode='FOLLOW')
    path = tmp_path / "posed.obj"
    bpy.ops.wm.obj_export(filepath=str(path), export_selected_objects=True, export_normals=True,
                          export_uv=False, export_materials=False, apply_modifiers=True)
    vertices, normals, corners = [], [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("vn "):
            normals.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            corners += [int(part.split("/")[-1]) - 1 for part in line.split()[1:]]
    got_p, got_n, _ = evaluated(obj)
    assert len(vertices) == len(got_p)
    exported = np.array(normals)[corners]  # the exporter writes y-up: compare lengths of angles
    want = np.linalg.norm(got_n, axis=1)
    assert exported.shape == got_n.shape and np.allclose(np.linalg.norm(exported, axis=1), want,
                                                         atol=1e-3)
    # the exporter turns z-up into y-up: (x, y, z) -> (x, z, -y)
    turned = np.stack([got_n[:, 0], got_n[:, 2], -got_n[:, 1]], axis=1)
    assert np.median(np.abs(exported - turned).max(axis=1)) < 1e-3


# --- bad input --------------------------------------------------------------------------

def test_a_modifier_that_changes_the_vertex_count_shows_the_rest_result_with_a_message(
        addon, capfd):
    from subdivision_shading import deform
    obj = add_rigged_cylinder()
    run(levels=2, deform_mode='FOLLOW')
    rest = evaluated(obj)  # the good result
    decimate = obj.modifiers.new("Decimate", 'DECIMATE')
    decimate.ratio = 0.5
    with bpy.context.temp_override(object=obj, active_object=obj):
        bpy.ops.object.modifier_move_to_index(modifier="Decimate", index=0)
    got_p, got_n, got_cv = evaluated(obj)  # no crash, and a result of the same faces
    np.testing.assert_array_equal(got_cv, rest[2])
    message = deform.problem(obj)
    assert message is not None and "'Decimate'" in message and "vertex" in message
    capfd.readouterr()
    run(levels=2, deform_mode='FOLLOW')  # a run says so too
    assert "'Decimate'" in capfd.readouterr().out
    obj.modifiers.remove(obj.modifiers["Decimate"])
    assert deform.problem(obj) is None
    assert_follows(obj, levels=2)


# --- Keep Result on a following object ---------------------------------------------------

def test_keep_result_is_greyed_out_on_an_object_that_follows(addon):
    add_rigged_cylinder()
    run(levels=1, deform_mode='FOLLOW')
    assert not bpy.ops.object.subdivision_shading_keep_result.poll()


def test_keep_result_leaves_a_following_object_as_it_is(addon):
    following = add_rigged_cylinder()
    run(levels=1, deform_mode='FOLLOW')
    static = add_cube("Static")
    run(levels=1)
    select_only(static, following)
    bpy.ops.object.subdivision_shading_keep_result()
    assert static.subdivision_shading.cage is None  # kept
    assert following.subdivision_shading.cage == following.data  # still follows
    assert [m.type for m in following.modifiers][-1] == 'NODES'
