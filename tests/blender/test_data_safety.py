"""The cage and the operator never lose the artist's data (issue 15, cases 6, 8-16).

Every edit of a subdivided result is refused (not only positions and faces);
another mesh given to the object, or a cage used as another object's mesh, is
never overwritten or deleted; Restore keeps names and fake users; vertex groups
with reserved names are refused before anything is written; shape-key animation
survives a run; a failed write or a Live change leaves every mesh as it was; a
run with nothing to change writes nothing; Butterfly's overflow is refused; a
Mirror modifier's seam is warned about; the size estimate counts the data.
"""

import bpy  # before numpy

import numpy as np
import pytest
import bpy_helpers
from bpy_helpers import (
    add_cube,
    add_mesh_object,
    positions,
    select_only,
    snapshot,
    assert_untouched,
)

pytestmark = pytest.mark.usefixtures("clean_scene")


def run(**props):
    """The operator, on the static result: these meshes have shape keys, which the
    default ``deform_mode`` ('AUTO') would follow, keeping the mesh as the cage."""
    props.setdefault("deform_mode", 'STATIC')
    return bpy_helpers.run(**props)


def run_expect_error(**props):
    """:func:`bpy_helpers.run_expect_error` on the static result (see :func:`run`)."""
    props.setdefault("deform_mode", 'STATIC')
    return bpy_helpers.run_expect_error(**props)

EDITED = "was edited after Subdivision Shading"


def last_reports():
    from subdivision_shading import run as run_module
    return run_module.LAST_RUN.reports


# --- 8. every edit of the result is refused --------------------------------------------

def edit_uv(obj):
    obj.data.uv_layers.active.data[0].uv = (0.123, 0.456)


def edit_material_index(obj):
    obj.data.materials.append(bpy.data.materials.new("Red"))
    obj.data.materials.append(bpy.data.materials.new("Blue"))
    obj.data.polygons[3].material_index = 1


def edit_material_slot(obj):
    obj.data.materials.append(bpy.data.materials.new("Paint"))


def edit_weights(obj):
    obj.vertex_groups["Weights"].add([5], 0.25, 'REPLACE')


def edit_colours(obj):
    obj.data.color_attributes["Paint"].data[7].color = (1.0, 0.0, 0.0, 1.0)


def edit_seam(obj):
    obj.data.edges[4].use_seam = True


def edit_sharp(obj):
    obj.data.edges[4].use_edge_sharp = True


def edit_crease(obj):
    crease = obj.data.attributes.get("crease_edge") or obj.data.attributes.new(
        "crease_edge", 'FLOAT', 'EDGE')
    crease.data[4].value = 0.8


def edit_shape_key(obj):
    obj.data.shape_keys.key_blocks["Up"].data[3].co.z += 0.5


def edit_new_vertex_group(obj):
    obj.vertex_groups.new(name="Added")


EDITS = [edit_uv, edit_material_index, edit_material_slot, edit_weights, edit_colours,
         edit_seam, edit_sharp, edit_crease, edit_shape_key, edit_new_vertex_group]


def cube_with_data():
    """A cube with a colour attribute, a vertex group and shape keys."""
    obj = add_cube()
    obj.data.color_attributes.new("Paint", 'FLOAT_COLOR', 'CORNER')
    obj.vertex_groups.new(name="Weights").add([0, 1, 2], 1.0, 'REPLACE')
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="Up").data[0].co.z += 1.0
    obj.subdivision_shading.deform_mode = 'STATIC'  # Live and Apply: the static result
    return obj


@pytest.mark.parametrize("edit", EDITS, ids=lambda edit: edit.__name__[5:])
def test_an_edit_of_the_result_is_refused(addon, edit):
    obj = cube_with_data()
    run(levels=1)
    edit(obj)
    before = snapshot(obj.data)
    message = run_expect_error(levels=2)
    assert EDITED in message and "Restore Cage" in message and "Keep Result" in message
    assert_untouched(obj.data, before)


@pytest.mark.parametrize("edit", [edit_uv, edit_weights, edit_colours],
                         ids=lambda edit: edit.__name__[5:])
def test_an_edit_of_the_result_stops_live(addon, edit):
    obj = cube_with_data()
    settings = obj.subdivision_shading
    settings.levels = 1
    settings.live = True
    edit(obj)
    before = snapshot(obj.data)
    settings.levels = 2
    assert settings.status.startswith("Error: ") and EDITED in settings.status
    assert_untouched(obj.data, before)


def test_an_edit_after_a_rerun_on_a_deformed_cage_is_refused(addon):
    obj = cube_with_data()
    run(levels=1)
    obj.subdivision_shading.cage.vertices[0].co.x += 0.2
    run(levels=1)  # positions only: the data's digest is kept from the checked one
    run(levels=1, blend_factor=0.5)
    edit_colours(obj)
    assert EDITED in run_expect_error(levels=2)


def test_reruns_on_a_deformed_cage_keep_one_uv_map(addon):
    obj = add_cube()
    run(levels=1)
    for _ in range(3):
        obj.subdivision_shading.cage.vertices[0].co.x += 0.1
        run(levels=1)
    assert [layer.name for layer in obj.data.uv_layers] == ["UVMap"]  # was UVMap.001, ...


def test_reruns_on_a_deformed_cage_keep_each_vertex_group_once(addon):
    obj = add_cube()
    obj.vertex_groups.new(name="Weights").add([0, 1, 2], 1.0, 'REPLACE')
    obj.vertex_groups.new(name="More").add([3], 0.5, 'REPLACE')
    run(levels=1)
    for _ in range(2):
        obj.subdivision_shading.cage.vertices[0].co.x += 0.1
        run(levels=1)
    assert [group.name for group in obj.vertex_groups] == ["Weights", "More"]  # was .001 ...


def test_the_edited_uv_survives_the_refused_run(addon):
    obj = cube_with_data()
    run(levels=1)
    edit_uv(obj)
    run_expect_error(levels=2)
    assert tuple(obj.data.uv_layers.active.data[0].uv) == pytest.approx((0.123, 0.456))


def test_entering_and_leaving_edit_mode_is_no_edit(addon):
    obj = cube_with_data()
    run(levels=1)
    bpy.ops.object.mode_set(mode='EDIT')
    bpy.ops.object.mode_set(mode='OBJECT')
    run(levels=2)
    assert len(obj.data.polygons) == 96


def test_the_viewport_colours_are_no_edit(addon):
    obj = add_cube()
    run(levels=1, visualize='BLEND_WEIGHTS')
    from subdivision_shading import visualize
    visualize.write_normal_angle(obj.data)
    run(levels=2)
    assert len(obj.data.polygons) == 96


def test_a_saved_and_reopened_result_is_no_edit(addon, tmp_path):
    cube_with_data()
    run(levels=1)
    path = str(tmp_path / "saved.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    select_only(bpy.data.objects["Cube"])
    run(levels=2)
    assert len(bpy.data.objects["Cube"].data.polygons) == 96


def test_animated_shape_key_values_are_no_edit(addon):
    obj = cube_with_data()
    run(levels=1)
    obj.data.shape_keys.key_blocks["Up"].value = 0.7  # a slider moved (or animated)
    run(levels=2)
    assert len(obj.data.polygons) == 96


# --- 9. another mesh given to the object ---------------------------------------------

def test_another_mesh_given_to_the_object_is_not_overwritten(addon):
    obj = add_cube()
    run(levels=1)
    other = bpy.data.meshes.new("Other")
    other.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [], [(0, 1, 2, 3)])
    obj.data = other
    message = run_expect_error(levels=2)
    assert "now has the mesh 'Other'" in message
    assert len(other.polygons) == 1


def test_restore_keeps_another_mesh_given_to_the_object(addon, tmp_path):
    obj = add_cube()
    run(levels=1)
    other = bpy.data.meshes.new("Other")
    other.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [], [(0, 1, 2, 3)])
    obj.data = other
    bpy.ops.object.subdivision_shading_restore_cage()
    assert (obj.data.name, len(obj.data.polygons)) == ("Cube", 6)
    assert bpy.data.meshes.get("Other") is not None and len(other.polygons) == 1
    path = str(tmp_path / "kept.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    assert "Other" in bpy.data.meshes  # kept in the file, not dropped as an orphan
    assert sorted(bpy.data.meshes.keys()) == ["Cube", "Other"]


# --- 10. a cage used as another object's mesh --------------------------------------------

def test_a_cage_used_as_another_object_s_mesh_is_not_overwritten(addon):
    first = add_cube("First")
    run(levels=1)
    the_cage = first.subdivision_shading.cage
    second = bpy.data.objects.new("Second", the_cage)
    bpy.context.collection.objects.link(second)
    select_only(second)
    message = run_expect_error(levels=2)
    assert "the cage (original mesh) of 'First'" in message
    assert len(the_cage.polygons) == 6
    select_only(first)
    run(levels=2)
    assert len(first.data.polygons) == 96  # from the 6-face cage, no compounding
    bpy.ops.object.subdivision_shading_restore_cage()
    assert len(first.data.polygons) == 6


# --- 11. Restore keeps fake users and names ------------------------------------------

def test_restore_keeps_the_fake_user_and_the_name_and_leaves_no_orphan(addon):
    obj = add_cube()
    obj.data.use_fake_user = True  # e.g. a mesh kept as an asset
    run(levels=2)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert (obj.data.name, len(obj.data.polygons), obj.data.use_fake_user) == ("Cube", 6, True)
    assert [mesh.name for mesh in bpy.data.meshes] == ["Cube"]


def test_restore_without_a_fake_user_gives_none(addon):
    obj = add_cube()
    run(levels=2)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert not obj.data.use_fake_user and "subdivision_shading_fake_user" not in obj.data


# --- 12. reserved vertex-group names: refused before anything is written -------------

@pytest.mark.parametrize("name", ["position", "custom_normal", "UVMap", ".hidden",
                                  "material_index", "Paint"])
def test_a_vertex_group_with_a_reserved_name_is_refused_before_writing(addon, name):
    good = add_cube("Good")
    bad = add_cube("Bad")
    bad.data.color_attributes.new("Paint", 'FLOAT_COLOR', 'CORNER')
    bad.vertex_groups.new(name=name).add([0, 1], 1.0, 'REPLACE')
    select_only(good, bad)
    before_good, before_bad = snapshot(good.data), snapshot(bad.data)
    message = run_expect_error(levels=1)
    assert f"the vertex group '{name}'" in message and "Rename the vertex group" in message
    assert_untouched(good.data, before_good)
    assert_untouched(bad.data, before_bad)
    assert good.subdivision_shading.cage is None and bad.subdivision_shading.cage is None
    assert [group.name for group in bad.vertex_groups] == [name]


def test_a_vertex_group_next_to_an_attribute_keeps_both(addon):
    obj = add_cube()
    obj.vertex_groups.new(name="Weights").add([0, 1, 2, 3], 0.5, 'REPLACE')
    run(levels=1)
    assert [group.name for group in obj.vertex_groups] == ["Weights"]
    assert "__subdivision_shading_group__" not in obj.data.attributes


# --- 13. shape-key animation ----------------------------------------------------------

def animated_keys(relative=True):
    obj = add_cube()
    obj.shape_key_add(name="Basis")
    up = obj.shape_key_add(name="Up")
    up.data[0].co.z += 1.0
    key = obj.data.shape_keys
    key.use_relative = relative
    driver = up.driver_add("slider_max").driver
    driver.expression = "1.5"
    up.value = 0.25
    up.keyframe_insert("value", frame=1)
    up.value = 0.75
    up.keyframe_insert("value", frame=10)
    return obj


def test_shape_key_drivers_and_keyframes_survive_a_run(addon):
    obj = animated_keys()
    run(levels=1)
    run(levels=2)
    animation = obj.data.shape_keys.animation_data
    assert [fcurve.data_path for fcurve in animation.drivers] == ['key_blocks["Up"].slider_max']
    assert animation.drivers[0].driver.expression == "1.5"
    assert animation.action is not None
    bpy.context.scene.frame_set(10)
    assert obj.data.shape_keys.key_blocks["Up"].value == pytest.approx(0.75)
    assert len(bpy.data.shape_keys) == 2  # the result's and the cage's, no leftover copy


def test_absolute_shape_keys_stay_absolute(addon):
    obj = animated_keys(relative=False)
    run(levels=1)
    assert obj.data.shape_keys.use_relative is False


# --- 14. Live and failed writes: everything as it was; handlers settle ----------------

def failing_write(monkeypatch, after_writes=0):
    """Make the write of the mesh number ``after_writes`` raise half-way (its faces written)."""
    from subdivision_shading import mesh_io
    real, calls = mesh_io.write_mesh, []

    def write_mesh(mesh, output, owner, final_normals=None, keep=None):
        calls.append(mesh.name)
        if len(calls) > after_writes:
            mesh_io._write_topology(mesh, output)
            raise RuntimeError("disk on fire")
        return real(mesh, output, owner, final_normals, keep)
    monkeypatch.setattr(mesh_io, "write_mesh", write_mesh)
    return calls


def test_a_failed_write_puts_every_mesh_back(addon, monkeypatch):
    first, second = cube_with_data(), add_cube("Second")
    select_only(first, second)
    run(levels=1)
    before = {obj.name: (snapshot(obj.data), obj.data.name, obj.subdivision_shading.cage.name,
                         [k.name for k in obj.data.shape_keys.key_blocks]
                         if obj.data.shape_keys else [])
              for obj in (first, second)}
    failing_write(monkeypatch, after_writes=1)
    message = run_expect_error(levels=2)
    assert "Could not write" in message and "disk on fire" in message
    for obj in (first, second):
        shot, name, cage_name, keys = before[obj.name]
        obj = bpy.data.objects[obj.name]
        assert_untouched(obj.data, shot)
        assert (obj.data.name, obj.subdivision_shading.cage.name) == (name, cage_name)
        assert ([k.name for k in obj.data.shape_keys.key_blocks]
                if obj.data.shape_keys else []) == keys
    assert sorted(mesh.name for mesh in bpy.data.meshes) == [
        "Cube", "Cube (cage)", "Cube.001", "Cube.001 (cage)"]
    monkeypatch.undo()
    run(levels=2)  # and the next run works
    assert len(bpy.data.objects["Second"].data.polygons) == 96


def test_a_failed_first_write_leaves_no_cage(addon, monkeypatch):
    obj = add_cube()
    before = snapshot(obj.data)
    failing_write(monkeypatch)
    run_expect_error(levels=1)
    assert_untouched(obj.data, before)
    assert obj.subdivision_shading.cage is None
    assert [mesh.name for mesh in bpy.data.meshes] == ["Cube"]


def test_a_live_change_whose_write_fails_leaves_the_mesh_and_shows_the_error(addon, capfd,
                                                                               monkeypatch):
    obj = add_cube()
    settings = obj.subdivision_shading
    settings.levels = 1
    settings.live = True
    before = snapshot(obj.data)
    failing_write(monkeypatch)
    settings.levels = 2
    assert settings.status.startswith("Error: Could not write 'Cube'")
    assert_untouched(obj.data, before)
    assert "Traceback" not in capfd.readouterr().err


def test_a_live_change_in_edit_mode_says_it_was_not_applied(addon):
    obj = add_cube()
    run(levels=1)
    obj.subdivision_shading.live = True
    bpy.ops.object.mode_set(mode='EDIT')
    obj.subdivision_shading.levels = 3
    assert obj.subdivision_shading.status.startswith("Not applied: 'Cube' is in Edit Mode")


def test_a_run_with_nothing_to_change_writes_nothing(addon):
    from subdivision_shading import mesh_io
    add_cube()
    run(levels=2)
    writes = []
    real = mesh_io.write_mesh
    mesh_io.write_mesh = lambda *args, **kw: writes.append(1) or real(*args, **kw)
    try:
        assert run(levels=2) == {'FINISHED'}
        assert writes == []
        run(levels=2, blend_factor=0.5)  # a blend change writes again
        assert writes == [1]
    finally:
        mesh_io.write_mesh = real


@pytest.mark.parametrize("with_groups", [False, True], ids=["plain", "vertex_groups"])
def test_a_run_with_nothing_to_change_leaves_the_depsgraph_settled(addon, with_groups):
    # so a depsgraph_update_post handler that runs the operator settles
    obj = add_cube()
    if with_groups:
        obj.vertex_groups.new(name="Weights").add([0, 1], 1.0, 'REPLACE')
    bpy_helpers.run(levels=2)  # the default Auto both times (the stored settings stay)
    bpy.context.view_layer.update()
    fired = []

    def handler(_scene, _depsgraph):
        fired.append(1)
    bpy.app.handlers.depsgraph_update_post.append(handler)
    try:
        # no keyword arguments: on Blender 4.2 setting an operator property that has
        # an update callback is itself a depsgraph update (levels=2 is the default; a
        # cube has no deformers, so the default Auto is the static result)
        bpy_helpers.run()
        bpy.context.view_layer.update()
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(handler)
    assert fired == [] and len(obj.data.polygons) == 96


# --- 15. Butterfly's overflow ----------------------------------------------------------

def test_butterfly_overflow_near_the_float_limit_is_refused(addon):
    obj = add_cube()
    obj.data.vertices.foreach_set("co", (positions(obj.data) * 3.0e38).ravel())
    obj.data.update()
    before = snapshot(obj.data)
    message = run_expect_error(scheme='BUTTERFLY', levels=3)
    assert "beyond Blender's largest coordinate" in message and "scale the mesh down" in message
    assert_untouched(obj.data, before)


# --- 16. a Mirror modifier's seam -------------------------------------------------------

def half_cube_with_mirror():
    """The x >= 0 half of a cube (open at x = 0) with a Mirror modifier on x."""
    vertices = [(0, -1, -1), (1, -1, -1), (1, 1, -1), (0, 1, -1),
                (0, -1, 1), (1, -1, 1), (1, 1, 1), (0, 1, 1)]
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6)]
    obj = add_mesh_object("Half", vertices, faces)
    modifier = obj.modifiers.new("mirror", 'MIRROR')
    modifier.use_mirror_merge = True
    return obj


def test_a_mirror_modifier_seam_is_warned_about(addon):
    half_cube_with_mirror()
    run(levels=2)
    warnings = [text for level, text in last_reports() if level == 'WARNING']
    assert any("Mirror modifier" in text and "4 boundary vertices on the mirror plane" in text
               for text in warnings)


def test_a_mirror_away_from_the_boundary_is_not_warned_about(addon):
    obj = add_cube()
    obj.modifiers.new("mirror", 'MIRROR')  # a closed cube: no seam
    run(levels=1)
    assert not any("Mirror modifier" in text for _, text in last_reports())


# --- 6. the size estimate counts the data a run carries ---------------------------------

def test_the_size_estimate_counts_corner_colours(addon, monkeypatch):
    from subdivision_shading import preferences
    obj = add_cube()
    for index in range(32):
        obj.data.color_attributes.new(f"Colour{index}", 'FLOAT_COLOR', 'CORNER')
    monkeypatch.setattr(preferences, "max_output_faces", lambda _context: 30_000)
    before = snapshot(obj.data)
    message = run_expect_error(levels=6)  # 24,576 faces: under the limit, plain
    assert "about 24,576 faces at 6 levels" in message
    assert "with its attributes, UV maps, vertex groups and shape keys" in message
    assert_untouched(obj.data, before)


def test_the_size_estimate_of_a_plain_mesh_is_unchanged(addon, monkeypatch):
    from subdivision_shading import preferences
    add_cube()
    monkeypatch.setattr(preferences, "max_output_faces", lambda _context: 30_000)
    assert run(levels=6) == {'FINISHED'}


def test_the_estimate_matches_the_measured_memory(addon):
    from subdivision_shading import messages
    plain = messages.run_bytes(500_000)
    colours = messages.run_bytes(500_000, messages.carried_values(corner=32 * 4))
    groups = messages.run_bytes(500_000, messages.carried_values(groups=128))
    # measured (issue 15): 0.36 GB plain, 2.4 GB with 32 corner colours, 5x with 128 groups
    assert 1.8e9 < colours - plain + 0.36e9 < 3.0e9
    assert 4 < (groups - plain + 0.36e9) / 0.36e9 < 6.5
