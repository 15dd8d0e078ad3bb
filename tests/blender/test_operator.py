"""Tests of the Blender side: operator, property group, mesh reading and writing.

The ``addon`` fixture (tests/blender/conftest.py) imports the package as
``subdivision_shading`` and registers it; ``clean_scene`` (used by every
test here) resets Blender to an empty factory scene before each test.

Headless, an operator that reports an ERROR raises ``RuntimeError`` with
the report text, and WARNING / INFO reports are printed to stdout, so
errors are checked with ``pytest.raises`` and other reports with ``capfd``.
"""

import bpy  # before numpy

import numpy as np
import pytest
from bpy_helpers import (  # noqa: F401
    NEW_CUSTOM_NORMALS,
    FakeLayout,
    add_cube,
    add_mesh_object,
    select_only,
    positions,
    corner_verts,
    face_offsets,
    corner_normals,
    assert_normals_close,
    uv_values,
    snapshot,
    assert_untouched,
    engine_result,
    run,
    run_expect_error,
)

pytestmark = pytest.mark.usefixtures("clean_scene")


def fan_of_three_faces():
    """Three triangles on one edge (0, 1): not manifold."""
    vertices = [(0, 0, 0), (1, 0, 0), (0.5, 1, 0), (0.5, -1, 0), (0.5, 0, 1)]
    faces = [(0, 1, 2), (1, 0, 3), (0, 1, 4)]
    return vertices, faces


# --- interface ---------------------------------------------------------------------

SETTING_NAMES = (
    "scheme", "levels", "normal_level", "normal_weighting", "averaging",
    "spherical_tolerance", "spherical_iterations", "blend_source",
    "blend_attribute", "blend_interpolation", "blend_factor", "use_limit_surface",
    "boundary_smooth", "uv_smooth", "use_creases", "use_sharp_edges", "join_split_vertices",
    "geometry", "store_blend_weights",
    "visualize",
)


def test_operator_has_the_fixed_property_names(addon):
    rna = bpy.ops.object.subdivision_shading.get_rna_type()
    assert set(SETTING_NAMES) <= set(rna.properties.keys())


def test_property_group_has_the_fixed_property_names(addon):
    obj = add_cube()
    rna = obj.subdivision_shading.bl_rna
    assert set(SETTING_NAMES) <= set(rna.properties.keys())


def test_every_engine_setting_is_a_property(addon):
    from subdivision_shading.ops_subdiv import Settings
    from subdivision_shading.names import SETTING_NAMES
    assert set(Settings.names()) <= set(SETTING_NAMES)


def test_property_defaults_give_engine_defaults(addon):
    from subdivision_shading.ops_subdiv import Settings
    from subdivision_shading.run import settings_from
    obj = add_cube()
    got, default = settings_from(obj.subdivision_shading), Settings()
    for name in Settings.names():  # float properties are stored as float32
        expected = getattr(default, name)
        if isinstance(expected, float):
            expected = pytest.approx(expected, rel=1e-6)
        assert getattr(got, name) == expected, name


def test_manifest_id_and_tagline_are_valid(addon):
    import tomllib
    from pathlib import Path
    manifest = tomllib.loads(
        (Path(addon.__file__).parent / "blender_manifest.toml").read_text())
    assert manifest["id"] == "subdivision_shading"
    assert len(manifest["tagline"]) <= 64
    assert manifest["tagline"][-1].isalnum()


# --- results -------------------------------------------------------------------------

def test_cube_catmull_clark_level_1_gives_24_faces(addon):
    obj = add_cube()
    assert run(scheme='CATMULL_CLARK', levels=1) == {'FINISHED'}
    assert len(obj.data.polygons) == 24


def test_result_faces_are_all_smooth(addon):
    obj = add_cube()
    run(levels=1)
    smooth = np.empty(len(obj.data.polygons), dtype=bool)
    obj.data.polygons.foreach_get("use_smooth", smooth)
    assert smooth.all()


def test_result_has_custom_normals(addon):
    obj = add_cube()
    run(levels=1)
    assert obj.data.has_custom_normals


def test_written_mesh_is_valid(addon):
    obj = add_cube()
    run(levels=2)
    assert not obj.data.validate(verbose=False)


def test_written_edges_match_engine_edges(addon):
    obj = add_cube()
    expected = engine_result(obj.data, levels=2)
    run(levels=2)
    assert len(obj.data.edges) == len(expected.edges)


def test_positions_and_faces_equal_engine_result(addon):
    obj = add_cube()
    expected = engine_result(obj.data, levels=2)
    run(levels=2)
    np.testing.assert_allclose(positions(obj.data), expected.positions, atol=1e-6)
    np.testing.assert_array_equal(corner_verts(obj.data), expected.corner_verts)
    np.testing.assert_array_equal(face_offsets(obj.data), expected.face_offsets)


def test_corner_normals_equal_engine_normals(addon):
    # exact floats on Blender 4.5+; 4.2-4.4 store them compressed (about 0.5 deg)
    obj = add_cube()
    expected = engine_result(obj.data, levels=2, normal_level=1)
    run(levels=2, normal_level=1)
    assert_normals_close(corner_normals(obj.data), expected.normals[expected.corner_verts])


def plain_vertex_normals(mesh):
    """Blender's own vertex normals of a copy of the mesh without custom normals."""
    offsets = face_offsets(mesh)
    faces = [list(face) for face in np.split(corner_verts(mesh), offsets[1:-1])]
    plain = bpy.data.meshes.new("plain")
    plain.from_pydata(positions(mesh).tolist(), [], faces)
    values = np.empty(len(plain.vertices) * 3, dtype=np.float32)
    plain.vertex_normals.foreach_get("vector", values)
    bpy.data.meshes.remove(plain)
    return values.reshape(-1, 3)


def test_blend_factor_zero_gives_the_surface_normals(addon):
    obj = add_cube()
    run(levels=2, blend_factor=0.0, use_limit_surface=False)  # the refined faces' normals
    expected = plain_vertex_normals(obj.data)[corner_verts(obj.data)]
    np.testing.assert_allclose(corner_normals(obj.data), expected, atol=1e-5)


def test_flat_geometry_keeps_positions_on_the_cube(addon):
    obj = add_cube()
    run(levels=2, geometry='FLAT')
    assert np.allclose(np.abs(positions(obj.data)).max(axis=1), 1.0, atol=1e-6)


def test_loop_on_cube_gives_48_triangles(addon):
    obj = add_cube()
    run(scheme='LOOP', levels=1)
    assert len(obj.data.polygons) == 48
    assert all(face.loop_total == 3 for face in obj.data.polygons)


def test_loop_on_cube_reports_the_triangulation(addon, capfd):
    add_cube()
    run(scheme='LOOP', levels=1)
    assert "Triangulated 6 faces of 'Cube' for Loop" in capfd.readouterr().out


def test_loop_does_not_triangulate_a_triangle_mesh(addon, capfd):
    obj = add_mesh_object("Tet", [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)],
                          [(0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)])
    run(scheme='LOOP', levels=1)
    assert "Triangulated" not in capfd.readouterr().out
    assert len(obj.data.polygons) == 16


def test_butterfly_on_cube_keeps_the_input_vertices(addon):
    obj = add_cube()
    before = positions(obj.data).copy()
    run(scheme='BUTTERFLY', levels=1)
    np.testing.assert_allclose(positions(obj.data)[:len(before)], before, atol=1e-6)


def test_material_indices_follow_parent_faces(addon):
    obj = add_cube()
    mesh = obj.data
    for name in ("A", "B"):
        mesh.materials.append(bpy.data.materials.new(name))
    parent = np.array([face.index % 2 for face in mesh.polygons], dtype=np.int32)
    mesh.polygons.foreach_set("material_index", parent)
    expected = engine_result(mesh, levels=2)
    run(levels=2)
    got = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("material_index", got)
    np.testing.assert_array_equal(got, parent[expected.face_origin])


def test_materials_and_mesh_name_are_kept(addon):
    obj = add_cube()
    mesh = obj.data
    mesh.materials.append(bpy.data.materials.new("A"))
    run(levels=1)
    assert obj.data == mesh and mesh.name == "Cube"
    assert [m.name for m in mesh.materials] == ["A"]


def test_material_indices_survive_triangulation(addon):
    obj = add_cube()
    mesh = obj.data
    mesh.polygons.foreach_set("material_index", np.arange(6, dtype=np.int32))
    run(scheme='LOOP', levels=1)
    got = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("material_index", got)
    np.testing.assert_array_equal(np.bincount(got), np.full(6, 8))


def test_uv_map_is_kept_by_name(addon):
    obj = add_cube()
    obj.data.uv_layers[0].name = "Paint"
    run(levels=1)
    assert [layer.name for layer in obj.data.uv_layers] == ["Paint"]


def test_face_centre_corner_gets_the_mean_uv(addon):
    obj = add_mesh_object("Quad", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
                          [(0, 1, 2, 3)])
    mesh = obj.data
    uv = np.array([[0.1, 0.2], [0.9, 0.1], [0.8, 0.7], [0.2, 0.9]], dtype=np.float32)
    mesh.uv_layers.new(name="UVMap")
    mesh.attributes["UVMap"].data.foreach_set("vector", uv.ravel())
    run(levels=1)
    centre = np.argmin(np.linalg.norm(positions(mesh) - [0.5, 0.5, 0.0], axis=1))
    centre_corners = np.flatnonzero(corner_verts(mesh) == centre)
    assert centre_corners.size == 4
    np.testing.assert_allclose(uv_values(mesh, "UVMap")[centre_corners],
                               np.tile(uv.mean(axis=0), (4, 1)), atol=1e-6)


def test_active_and_render_uv_maps_are_restored(addon):
    obj = add_cube()
    mesh = obj.data
    mesh.uv_layers.new(name="Second")
    mesh.uv_layers.new(name="Third")
    mesh.uv_layers.active = mesh.uv_layers["Second"]
    mesh.uv_layers["Third"].active_render = True
    run(levels=1)
    assert [layer.name for layer in mesh.uv_layers] == ["UVMap", "Second", "Third"]
    assert mesh.uv_layers.active.name == "Second"
    assert [layer.active_render for layer in mesh.uv_layers] == [False, False, True]


def test_uvs_follow_the_triangulation(addon):
    obj = add_cube()
    mesh = obj.data
    uv_before, verts_before = uv_values(mesh, "UVMap").copy(), corner_verts(mesh).copy()
    run(scheme='LOOP', levels=1)
    uv_after, verts_after = uv_values(mesh, "UVMap"), corner_verts(mesh)
    for vertex in range(8):  # a coarse vertex keeps one of its own corner UVs
        allowed = uv_before[verts_before == vertex]
        got = uv_after[verts_after == vertex]
        distance = np.abs(got[:, None, :] - allowed[None, :, :]).max(axis=2).min(axis=1)
        assert distance.max() < 1e-6


def test_settings_are_stored_in_the_property_group(addon):
    obj = add_cube()
    run(scheme='LOOP', levels=1, blend_factor=0.5, averaging='SPHERICAL')
    stored = obj.subdivision_shading
    assert (stored.scheme, stored.levels, stored.blend_factor, stored.averaging) == (
        'LOOP', 1, 0.5, 'SPHERICAL')


# Headless there is no window, so 'INVOKE_DEFAULT' runs execute without
# invoke; invoke's two steps are tested on their own.

def test_invoke_takes_settings_from_the_active_mesh(addon):
    from subdivision_shading.operators import settings_source
    cube = add_cube()
    empty = bpy.data.objects.new("Helper", None)
    bpy.context.collection.objects.link(empty)
    select_only(cube, empty)
    assert settings_source(bpy.context) == cube


def test_invoke_falls_back_to_the_first_selected_mesh(addon):
    from subdivision_shading.operators import settings_source
    cube = add_cube()
    empty = bpy.data.objects.new("Helper", None)
    bpy.context.collection.objects.link(empty)
    select_only(empty, cube)
    assert settings_source(bpy.context) == cube


def test_copy_settings_copies_every_property(addon):
    from subdivision_shading.run import copy_settings
    source, target = add_cube("Source"), add_cube("Target")
    stored = source.subdivision_shading
    stored.scheme, stored.levels, stored.blend_attribute = 'BUTTERFLY', 3, "mask"
    stored.spherical_tolerance, stored.store_blend_weights = 1e-5, True
    copy_settings(stored, target.subdivision_shading)
    for name in SETTING_NAMES:
        assert getattr(target.subdivision_shading, name) == getattr(stored, name), name


def test_exec_ignores_the_stored_settings(addon):
    obj = add_cube()
    obj.subdivision_shading.scheme = 'LOOP'
    run(levels=1)
    assert len(obj.data.polygons) == 24


def test_exec_does_not_remember_the_previous_call(addon):
    first = add_cube("First")
    run(levels=1, scheme='LOOP')
    second = add_cube("Second")
    select_only(second)
    run()
    assert second.subdivision_shading.scheme == 'CATMULL_CLARK'
    assert second.subdivision_shading.levels == 2
    assert first.subdivision_shading.scheme == 'LOOP'


def test_store_blend_weights_writes_the_attribute(addon):
    obj = add_cube()
    run(levels=1, store_blend_weights=True, blend_source='IRREGULAR')
    attribute = obj.data.attributes["subdivision_shading_blend"]
    assert (attribute.domain, attribute.data_type) == ('POINT', 'FLOAT')
    values = np.empty(len(obj.data.vertices), dtype=np.float32)
    attribute.data.foreach_get("value", values)
    assert values.min() >= 0.0 and values.max() == pytest.approx(1.0)


def test_blend_weights_not_stored_by_default(addon):
    obj = add_cube()
    run(levels=1)
    assert "subdivision_shading_blend" not in obj.data.attributes


def test_blend_weights_from_a_float_point_attribute(addon):
    obj = add_cube()
    attribute = obj.data.attributes.new("mask", 'FLOAT', 'POINT')
    attribute.data.foreach_set("value", np.zeros(8, dtype=np.float32))
    run(levels=1, blend_source='ATTRIBUTE', blend_attribute="mask", store_blend_weights=True)
    values = np.empty(len(obj.data.vertices), dtype=np.float32)
    obj.data.attributes["subdivision_shading_blend"].data.foreach_get("value", values)
    np.testing.assert_array_equal(values, 0.0)


def test_blend_weights_from_a_vertex_group(addon):
    obj = add_cube()
    group = obj.vertex_groups.new(name="Smooth")
    group.add([0, 1, 2], 1.0, 'REPLACE')
    from subdivision_shading import mesh_io
    weights = mesh_io.read_blend_weights(obj, obj.data, "Smooth")
    np.testing.assert_array_equal(weights, [1, 1, 1, 0, 0, 0, 0, 0])


def test_vertex_group_blend_source_runs(addon):
    obj = add_cube()
    obj.vertex_groups.new(name="Smooth").add([0, 1], 0.5, 'REPLACE')
    assert run(levels=1, blend_source='ATTRIBUTE', blend_attribute="Smooth") == {'FINISHED'}


def test_custom_weighting_uses_the_custom_normals(addon):
    from subdivision_shading import compat
    obj = add_cube()
    mesh = obj.data
    compat.set_custom_normals(mesh, np.tile([0.0, 0.0, 1.0], (len(mesh.vertices), 1)))
    run(levels=1, normal_weighting='CUSTOM')
    np.testing.assert_allclose(corner_normals(mesh), [[0, 0, 1]] * len(mesh.loops), atol=1e-3)


def test_custom_weighting_without_custom_normals_warns(addon, capfd):
    add_cube()
    assert run(levels=1, normal_weighting='CUSTOM') == {'FINISHED'}
    assert "has no custom normals" in capfd.readouterr().out


def test_edge_attributes_are_reported_as_not_carried(addon, capfd):
    obj = add_cube()
    obj.data.attributes.new("temperature", 'FLOAT', 'EDGE')
    run(levels=1)
    assert "not carried over: temperature (edge float)" in capfd.readouterr().out


def test_loose_edges_are_dropped_with_a_warning(addon, capfd):
    obj = add_mesh_object("strip", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (3, 3, 3), (4, 4, 4)],
                          [(0, 1, 2, 3)])
    obj.data.edges.add(1)
    obj.data.edges[-1].vertices = (4, 5)
    obj.data.update()
    run(levels=1)
    assert "not carried over: 1 loose edge" in capfd.readouterr().out
    assert len(obj.data.vertices) == 6 + 4 + 1  # loose vertices stay, the edge goes
    assert len(obj.data.edges) == 12


def read_attribute(mesh, name, prop, width, dtype, count):
    values = np.empty(count * width, dtype)
    mesh.attributes[name].data.foreach_get(prop, values)
    return values.reshape(count, width)


def test_point_attributes_go_through_the_same_stencils_as_positions(addon):
    obj = add_cube()
    x = positions(obj.data)[:, 0].copy()
    obj.data.attributes.new("x", 'FLOAT', 'POINT').data.foreach_set("value", x)
    run(levels=2)
    got = read_attribute(obj.data, "x", "value", 1, np.float32, len(obj.data.vertices))
    np.testing.assert_allclose(got[:, 0], positions(obj.data)[:, 0], atol=1e-6)


def test_face_attributes_are_copied_to_the_child_faces(addon):
    obj = add_cube()
    obj.data.attributes.new("face_id", 'INT', 'FACE').data.foreach_set(
        "value", np.arange(6, dtype=np.int32))
    expected = engine_result(obj.data, levels=2).face_origin
    run(levels=2)
    got = read_attribute(obj.data, "face_id", "value", 1, np.int32, len(obj.data.polygons))
    np.testing.assert_array_equal(got[:, 0], expected)


def test_corner_colours_constant_per_face_stay_constant_per_child_face(addon):
    obj = add_cube()
    colours = np.repeat(np.random.default_rng(1).random((6, 4)).astype(np.float32), 4, axis=0)
    obj.data.attributes.new("paint", 'FLOAT_COLOR', 'CORNER').data.foreach_set(
        "color", colours.ravel())
    expected = engine_result(obj.data, levels=1).face_origin
    run(levels=1)
    got = read_attribute(obj.data, "paint", "color", 4, np.float32, len(obj.data.loops))
    np.testing.assert_allclose(got, np.repeat(colours[::4][expected], 4, axis=0), atol=1e-6)


def test_vertex_groups_keep_their_names_order_and_subdivided_weights(addon):
    obj = add_cube()
    first = obj.vertex_groups.new(name="first")
    second = obj.vertex_groups.new(name="second")
    first.add(list(range(8)), 1.0, 'REPLACE')
    second.add([0, 1, 2, 3], 0.5, 'REPLACE')
    obj.vertex_groups.active_index = 0
    weights = np.zeros((8, 1))
    weights[[0, 1, 2, 3], 0] = 0.5
    expected = engine_result(obj.data, levels=2).interpolate_vertices(weights, "SUBDIVISION")
    run(levels=2)
    assert [g.name for g in obj.vertex_groups] == ["first", "second"]
    assert obj.vertex_groups.active_index == 0
    n = len(obj.data.vertices)
    got = np.zeros(n)
    for v in obj.data.vertices:  # test-side read of the result
        for g in v.groups:
            if g.group == 1:
                got[v.index] = g.weight
    np.testing.assert_allclose(got, expected[:, 0], atol=1e-6)
    assert all(obj.vertex_groups["first"].weight(i) == pytest.approx(1.0) for i in range(n))


def test_boolean_point_attributes_stay_boolean(addon):
    obj = add_cube()
    obj.data.attributes.new("mask", 'BOOLEAN', 'POINT').data.foreach_set(
        "value", np.ones(8, dtype=bool))
    run(levels=1)
    got = read_attribute(obj.data, "mask", "value", 1, bool, len(obj.data.vertices))
    assert got.all()


# --- selection -----------------------------------------------------------------------

def test_non_mesh_object_is_skipped_and_the_mesh_processed(addon, capfd):
    cube = add_cube()
    empty = bpy.data.objects.new("Helper", None)
    bpy.context.collection.objects.link(empty)
    select_only(cube, empty)
    assert run(levels=1) == {'FINISHED'}
    assert len(cube.data.polygons) == 24
    assert "Skipped 1 non-mesh object: 'Helper'" in capfd.readouterr().out


def test_shared_mesh_is_subdivided_once(addon):
    cube = add_cube()
    twin = bpy.data.objects.new("Twin", cube.data)
    bpy.context.collection.objects.link(twin)
    select_only(cube, twin)
    run(levels=1)
    assert twin.data == cube.data
    assert len(cube.data.polygons) == 24


def test_shared_mesh_stores_settings_on_every_object(addon):
    cube = add_cube()
    twin = bpy.data.objects.new("Twin", cube.data)
    bpy.context.collection.objects.link(twin)
    select_only(cube, twin)
    run(levels=1, blend_factor=0.25)
    assert twin.subdivision_shading.blend_factor == pytest.approx(0.25)


def test_all_selected_meshes_are_processed(addon):
    first, second = add_cube("First"), add_cube("Second")
    select_only(first, second)
    run(levels=1)
    assert len(first.data.polygons) == len(second.data.polygons) == 24


# --- errors: cancel with everything untouched ---------------------------------------

def test_normal_level_above_levels_cancels(addon):
    obj = add_cube()
    before = snapshot(obj.data)
    assert "normal_level" in run_expect_error(levels=1, normal_level=2)
    assert_untouched(obj.data, before)


def test_custom_weighting_with_normal_level_1_cancels(addon):
    obj = add_cube()
    before = snapshot(obj.data)
    assert "CUSTOM" in run_expect_error(levels=2, normal_level=1, normal_weighting='CUSTOM')
    assert_untouched(obj.data, before)


def test_edit_mode_fails_poll(addon):
    obj = add_cube()
    bpy.ops.object.mode_set(mode='EDIT')
    with pytest.raises(RuntimeError, match="poll"):
        run(levels=1)
    bpy.ops.object.mode_set(mode='OBJECT')
    assert len(obj.data.polygons) == 6


def test_no_mesh_selected_fails_poll(addon):
    empty = bpy.data.objects.new("Helper", None)
    bpy.context.collection.objects.link(empty)
    select_only(empty)
    with pytest.raises(RuntimeError, match="poll"):
        run()


def test_non_manifold_mesh_is_kept_connected_with_a_warning(addon, capfd):
    obj = add_mesh_object("Fan", *fan_of_three_faces())
    assert run(levels=1) == {'FINISHED'}
    assert "non-manifold mesh kept connected" in capfd.readouterr().out
    # as Blender's modifier: one mesh, 5 corners + 7 edges + 3 face points (it
    # used to be cut into three separate triangles, 21 vertices)
    assert len(obj.data.vertices) == 15 and len(obj.data.polygons) == 9


def nan_mesh():
    """A quad with a NaN coordinate: refused by the engine."""
    return [(0, 0, 0), (1, 0, 0), (1, 1, float("nan")), (0, 1, 0)], [(0, 1, 2, 3)]


def test_non_finite_coordinates_cancel_naming_the_vertex(addon):
    obj = add_mesh_object("Broken", *nan_mesh())
    before = len(obj.data.vertices), len(obj.data.polygons)
    message = run_expect_error(levels=1)
    assert "'Broken'" in message and "(vertices 2)" in message
    assert (len(obj.data.vertices), len(obj.data.polygons)) == before


def test_error_on_one_mesh_leaves_the_others_untouched(addon):
    cube = add_cube()
    broken = add_mesh_object("Broken", *nan_mesh())
    select_only(cube, broken)
    before = snapshot(cube.data)
    run_expect_error(levels=1)
    assert_untouched(cube.data, before)


def test_missing_blend_attribute_cancels(addon):
    obj = add_cube()
    before = snapshot(obj.data)
    message = run_expect_error(levels=1, blend_source='ATTRIBUTE', blend_attribute="nope")
    assert "'nope'" in message
    assert_untouched(obj.data, before)


def test_empty_blend_attribute_name_cancels(addon):
    obj = add_cube()
    before = snapshot(obj.data)
    assert "Blend Attribute" in run_expect_error(levels=1, blend_source='ATTRIBUTE')
    assert_untouched(obj.data, before)


def test_blend_attribute_of_wrong_type_cancels(addon):
    obj = add_cube()
    obj.data.attributes.new("mask", 'FLOAT', 'FACE')
    before = snapshot(obj.data)
    assert "expected a float point attribute" in run_expect_error(
        levels=1, blend_source='ATTRIBUTE', blend_attribute="mask")
    assert_untouched(obj.data, before)


def test_shape_keys_are_subdivided_through_the_same_stencils(addon):
    obj = add_cube()
    obj.shape_key_add(name="Basis")
    up = obj.shape_key_add(name="Up")
    up.data[0].co = (-1.0, -1.0, -3.0)
    up.value, up.slider_max = 0.7, 2.0
    cage = np.empty(24, np.float32)
    up.data.foreach_get("co", cage)
    mesh = obj.data
    cv, fo = corner_verts(mesh), face_offsets(mesh)
    run(levels=2, deform_mode='STATIC')  # the static result (Auto would follow the keys)
    blocks = obj.data.shape_keys.key_blocks
    assert [kb.name for kb in blocks] == ["Basis", "Up"]
    assert blocks["Up"].value == pytest.approx(0.7) and blocks["Up"].slider_max == 2.0
    assert blocks["Up"].relative_key.name == "Basis"
    got = np.empty(len(obj.data.vertices) * 3, np.float32)
    blocks["Up"].data.foreach_get("co", got)
    from subdivision_shading.ops_subdiv import subdivide
    expected = subdivide(cage.reshape(-1, 3), cv, fo, levels=2).positions
    np.testing.assert_allclose(got.reshape(-1, 3), expected, atol=1e-5)

def test_too_many_output_faces_cancels_with_the_estimate(addon):
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=100, y_subdivisions=100)
    obj = bpy.context.object
    before = snapshot(obj.data)
    message = run_expect_error(levels=8)
    # 100 x 100 quads = 40,000 corners; Catmull-Clark: corners x 4^(levels - 1)
    assert f"about {40000 * 4 ** 7:,} faces at 8 levels" in message
    assert "the limit is 8,000,000 faces" in message
    assert_untouched(obj.data, before)


def test_invalid_enum_value_from_a_script_is_refused_by_blender(addon):
    obj = add_cube()
    before = snapshot(obj.data)
    with pytest.raises(TypeError, match="DOO_SABIN"):
        run(scheme='DOO_SABIN')
    assert_untouched(obj.data, before)


def test_selection_without_an_active_object_runs(addon):
    obj = add_cube()
    bpy.context.view_layer.objects.active = None
    assert run(levels=1) == {'FINISHED'}
    assert len(obj.data.polygons) == 24


def test_objects_with_modifiers_are_subdivided_at_the_base_with_a_note(addon, capfd):
    obj = add_cube()
    obj.modifiers.new("bevel", 'BEVEL')
    run(levels=1)
    assert "its 1 modifier(s) now act on the subdivided mesh" in capfd.readouterr().out
    assert len(obj.data.polygons) == 24 and len(obj.modifiers) == 1


def test_existing_custom_normals_are_replaced_with_a_note(addon, capfd):
    from subdivision_shading import compat
    obj = add_cube()
    compat.set_custom_normals(obj.data, np.tile([0.0, 0.0, 1.0], (8, 1)))
    run(levels=1, normal_weighting='ANGLE')
    assert "its custom normals were replaced" in capfd.readouterr().out


def test_existing_custom_normals_are_kept_as_base_normals_by_default_with_a_note(addon, capfd):
    from subdivision_shading import compat
    obj = add_cube()
    compat.set_custom_normals(obj.data, np.tile([0.0, 0.0, 1.0], (8, 1)))
    run(levels=1)
    assert "its own custom normals are the base normals" in capfd.readouterr().out
    normals = np.array([n.vector[:] for n in obj.data.corner_normals])
    assert np.allclose(normals, [0.0, 0.0, 1.0], atol=1e-2)  # the authored +z carried through


def test_only_meshes_without_faces_cancels(addon):
    obj = add_mesh_object("Points", [(0, 0, 0), (1, 0, 0)], [])
    assert "No selected mesh has faces" in run_expect_error(levels=1)
    assert len(obj.data.vertices) == 2


# --- pure functions --------------------------------------------------------------------

def test_triangulation_message(addon):
    from subdivision_shading.messages import triangulation_message
    assert triangulation_message("Cube", 6, 'LOOP') == "Triangulated 6 faces of 'Cube' for Loop"
    assert triangulation_message("Cube", 1, 'BUTTERFLY').endswith("for Butterfly")


def test_skipped_message(addon):
    from subdivision_shading.messages import skipped_message
    assert skipped_message(["A", "B"]) == "Skipped 2 non-mesh objects: 'A', 'B'"


def test_summary_message(addon):
    from subdivision_shading.messages import summary_message
    assert summary_message(1, 2, 6, 96) == (
        "Subdivision Shading: 1 mesh (2 objects), 6 -> 96 faces")


@pytest.mark.parametrize("scheme, levels", [
    ('CATMULL_CLARK', 1), ('CATMULL_CLARK', 3), ('LOOP', 2), ('BUTTERFLY', 1)])
def test_estimated_output_faces_are_exact_on_the_cube(addon, scheme, levels):
    from subdivision_shading.ops_subdiv import SCHEMES
    obj = add_cube()
    estimate = SCHEMES[scheme].faces_after(6, 24, levels)
    run(scheme=scheme, levels=levels)
    assert estimate == len(obj.data.polygons)


def test_blend_attribute_candidates_list_point_floats_and_groups(addon):
    from subdivision_shading.properties import blend_attribute_candidates
    obj = add_cube()
    obj.data.attributes.new("mask", 'FLOAT', 'POINT')
    obj.data.attributes.new("face_mask", 'FLOAT', 'FACE')
    obj.vertex_groups.new(name="Group")
    names = [name for name, _ in blend_attribute_candidates(obj)]
    assert names == ["mask", "Group"]


def test_reports_are_ordered_by_rising_severity(addon):
    from subdivision_shading.messages import ordered_reports
    messages = [('WARNING', "w1"), ('INFO', "i1"), ('ERROR', "e"), ('INFO', "i2")]
    assert ordered_reports(messages) == [
        ('INFO', "i1"), ('INFO', "i2"), ('WARNING', "w1"), ('ERROR', "e")]


# --- panel and registration ------------------------------------------------------------

def drawn(props):
    from subdivision_shading.panels import draw_settings
    record = {}
    draw_settings(FakeLayout(record), props)
    return record


def test_panel_draws_every_setting(addon):
    assert set(drawn(add_cube().subdivision_shading)) == set(SETTING_NAMES) | {"deform_mode"}


def test_panel_greys_out_settings_that_do_not_apply(addon):
    props = add_cube().subdivision_shading
    props.scheme, props.averaging, props.blend_source = 'LOOP', 'LINEAR', 'ALL'
    record = drawn(props)
    assert not any(record[name] for name in (
        "boundary_smooth", "spherical_tolerance", "spherical_iterations", "blend_attribute"))


def test_panel_activates_settings_that_apply(addon):
    props = add_cube().subdivision_shading
    props.scheme, props.averaging, props.blend_source = 'CATMULL_CLARK', 'SPHERICAL', 'ATTRIBUTE'
    assert all(drawn(props).values())


def test_panel_and_operator_are_registered(addon):
    assert hasattr(bpy.types, "VIEW3D_PT_subdivision_shading")
    assert hasattr(bpy.types, "OBJECT_OT_subdivision_shading")


def test_unregister_removes_everything_and_register_restores_it(addon):
    addon.unregister()
    try:
        assert not hasattr(bpy.types.Object, "subdivision_shading")
        assert not hasattr(bpy.types, "VIEW3D_PT_subdivision_shading")
    finally:
        addon.register()
    assert add_cube().subdivision_shading.levels == 2


# --- compat and edge cases ------------------------------------------------------------

def test_legacy_custom_normals_path_is_close(addon, monkeypatch):
    from subdivision_shading import compat
    monkeypatch.setattr(compat, "has_attribute_custom_normals", lambda: False)
    obj = add_cube()
    mesh = obj.data
    normals = np.tile([0.0, 0.6, 0.8], (len(mesh.vertices), 1))
    compat.set_custom_normals(mesh, normals)
    assert mesh.has_custom_normals
    assert "custom_normal" not in mesh.attributes or (
        mesh.attributes["custom_normal"].domain == 'CORNER')
    cosine = corner_normals(mesh) @ normals[0]
    assert np.degrees(np.arccos(np.clip(cosine, -1, 1))).max() < 1.0


def test_attribute_custom_normals_are_found_on_blender_4_5_and_later(addon):
    from subdivision_shading import compat
    assert compat.has_attribute_custom_normals() == NEW_CUSTOM_NORMALS


def test_custom_normals_are_exact_point_floats_where_blender_supports_it(addon):
    from subdivision_shading import compat
    mesh = add_cube().data
    normals = np.tile([0.0, 0.6, 0.8], (len(mesh.vertices), 1))
    compat.set_custom_normals(mesh, normals)
    assert mesh.has_custom_normals
    if not NEW_CUSTOM_NORMALS:
        # 4.2-4.4: the attribute is not taken, so the legacy path must have run
        assert "custom_normal" not in mesh.attributes
        return
    attribute = mesh.attributes["custom_normal"]
    assert (attribute.domain, attribute.data_type) == ('POINT', 'FLOAT_VECTOR')
    expected = normals[corner_verts(mesh)].astype(np.float32)
    np.testing.assert_array_equal(corner_normals(mesh), expected)


def test_loose_vertices_are_kept(addon):
    obj = add_cube()
    obj.data.vertices.add(1)
    obj.data.update()
    run(levels=1)
    assert len(obj.data.vertices) == 27


def test_linked_mesh_cancels(addon, tmp_path):
    add_cube()
    library = str(tmp_path / "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=library)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(library, link=True) as (source, target):
        target.objects = ["Cube"]
    obj = target.objects[0]
    bpy.context.collection.objects.link(obj)
    select_only(obj)
    before = snapshot(obj.data)
    assert "library" in run_expect_error(levels=1)
    assert_untouched(obj.data, before)


# --- sharp edges ---------------------------------------------------------------------

def mark(mesh, name, domain, values):
    attribute = mesh.attributes.get(name)
    if attribute is None:  # (4.2's cube already has sharp_face)
        attribute = mesh.attributes.new(name, 'BOOLEAN', domain)
    attribute.data.foreach_set("value", np.asarray(values, dtype=bool))


def coarse_face_normals(mesh):
    values = np.empty(len(mesh.polygons) * 3, np.float32)
    mesh.polygons.foreach_get("normal", values)
    return values.reshape(-1, 3)


def test_edges_marked_sharp_split_the_normals_and_stay_sharp(addon):
    obj = add_cube()
    mark(obj.data, "sharp_face", 'FACE', np.zeros(6))
    mark(obj.data, "sharp_edge", 'EDGE', np.ones(12))
    face_n = coarse_face_normals(obj.data)
    origin = engine_result(obj.data, levels=2).face_origin
    run(levels=2)
    assert_normals_close(corner_normals(obj.data), np.repeat(face_n[origin], 4, axis=0))
    sharp = np.zeros(len(obj.data.edges), dtype=bool)
    obj.data.attributes["sharp_edge"].data.foreach_get("value", sharp)
    assert sharp.sum() == 12 * 4


def test_a_face_shaded_flat_among_smooth_faces_stays_flat(addon):
    obj = add_cube()
    mark(obj.data, "sharp_face", 'FACE', [True, False, False, False, False, False])
    face_n = coarse_face_normals(obj.data)
    origin = engine_result(obj.data, levels=2).face_origin
    run(levels=2)
    flat = np.repeat(origin == 0, 4)
    assert_normals_close(corner_normals(obj.data)[flat], np.tile(face_n[0], (flat.sum(), 1)))


def test_a_mesh_flat_everywhere_is_subdivided_smooth(addon):
    obj = add_cube()
    mark(obj.data, "sharp_face", 'FACE', np.ones(6))
    expected = engine_result(obj.data, levels=2)
    run(levels=2)
    sharp = obj.data.attributes.get("sharp_edge")  # 4.2 adds an all-False one
    assert sharp is None or not any(edge.value for edge in sharp.data)
    assert_normals_close(corner_normals(obj.data), expected.normals[expected.corner_verts])


def test_use_sharp_edges_off_ignores_marked_edges(addon):
    obj = add_cube()
    mark(obj.data, "sharp_face", 'FACE', np.zeros(6))
    mark(obj.data, "sharp_edge", 'EDGE', np.ones(12))
    expected = engine_result(obj.data, levels=2)
    run(levels=2, use_sharp_edges=False)
    assert_normals_close(corner_normals(obj.data), expected.normals[expected.corner_verts])


# --- creases -------------------------------------------------------------------------

def test_creases_shape_the_result_like_blenders_modifier(addon):
    obj = add_cube()
    mesh = obj.data
    mesh.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set(
        "value", np.where(np.arange(12) % 2 == 0, 0.7, 0.0).astype(np.float32))
    mod = obj.modifiers.new("oracle", 'SUBSURF')
    mod.levels, mod.use_limit_surface, mod.use_creases = 2, False, True
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    theirs = np.sort(positions(evaluated.to_mesh()).round(5), axis=0)
    evaluated.to_mesh_clear()
    obj.modifiers.remove(mod)
    run(levels=2, use_limit_surface=False)
    np.testing.assert_allclose(np.sort(positions(obj.data).round(5), axis=0), theirs, atol=2e-5)


def test_use_creases_off_ignores_creases(addon):
    obj = add_cube()
    obj.data.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set(
        "value", np.ones(12, np.float32))
    expected = engine_result(obj.data, levels=2).positions
    run(levels=2, use_creases=False)
    np.testing.assert_allclose(positions(obj.data), expected, atol=1e-6)


def test_creases_with_butterfly_follow_the_crease_chains(addon):
    obj = add_cube()
    obj.data.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set(
        "value", np.ones(12, np.float32))
    run(scheme='BUTTERFLY', levels=2)
    p = positions(obj.data)
    # the 4-point rule along the cube's (straight) creased edges keeps them straight
    on_edge = (np.isclose(np.abs(p), 1.0, atol=1e-6).sum(axis=1) >= 2)
    assert on_edge.sum() == 8 + 12 * 3


def test_creases_with_loop_keep_a_creased_cube_edge_straight(addon):
    obj = add_cube()  # Loop triangulates the quads; the cube's edges stay creased
    obj.data.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set(
        "value", np.ones(12, np.float32))
    run(scheme='LOOP', levels=2)
    p = positions(obj.data)
    # every vertex on a cube edge (two coordinates at +-1) keeps its two coordinates
    on_edge = (np.isclose(np.abs(p), 1.0, atol=1e-6).sum(axis=1) >= 2)
    assert on_edge.sum() == 8 + 12 * 3  # corners and 3 new points per edge after 2 levels
