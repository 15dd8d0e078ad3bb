"""Tests of the viewport visualisation (visualize.py): colour map, attributes, Show operator.

The colour attributes are checked against independent computations: the
engine's own blend weights, and the angle between Blender's vertex normals
and corner normals read back from the mesh.
"""

import bpy  # before numpy

import numpy as np
import pytest

pytestmark = pytest.mark.usefixtures("clean_scene")


# --- helpers ---------------------------------------------------------------------

def add_cube():
    bpy.ops.mesh.primitive_cube_add()
    return bpy.context.object


def run(**props):
    return bpy.ops.object.subdivision_shading(**props)


def colors(mesh, name):
    """The stored (scene-linear) RGBA of a colour attribute, (V, 4)."""
    values = np.empty(len(mesh.vertices) * 4, dtype=np.float32)
    mesh.color_attributes[name].data.foreach_get("color", values)
    return values.reshape(-1, 4)


def read(collection, count, width=3):
    values = np.empty(count * width, dtype=np.float32)
    collection.foreach_get("vector", values)
    return values.reshape(count, width)


def corner_verts(mesh):
    values = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.attributes[".corner_vert"].data.foreach_get("value", values)
    return values


def plain_vertex_normals(mesh):
    """Blender's vertex normals of a copy without custom normals (from Blender
    4.5 on, ``vertex_normals`` of a mesh with per-vertex custom normals are those)."""
    plain = mesh.copy()
    if "custom_normal" in plain.attributes:
        plain.attributes.remove(plain.attributes["custom_normal"])
    normals = read(plain.vertex_normals, len(plain.vertices)).astype(np.float64)
    bpy.data.meshes.remove(plain)
    return normals


def add_grid():
    """A flat 5 x 5 quad grid: its 4 corners are irregular, the rest regular."""
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=6, y_subdivisions=6)
    return bpy.context.object


def expected_colors(values, vmax):
    from subdivision_shading.visualize import colormap, srgb_to_linear
    return srgb_to_linear(colormap(values, vmax))


def view3d_area():
    """A 3D View of the factory screen (it exists in the bpy module too)."""
    for screen in bpy.data.screens:
        for area in screen.areas:
            if area.type == 'VIEW_3D':
                return screen, area
    pytest.skip("no 3D View in this session")


def show(kind):
    screen, area = view3d_area()
    with bpy.context.temp_override(screen=screen, area=area, space_data=area.spaces.active):
        result = bpy.ops.view3d.subdivision_shading_show(kind=kind)
    return result, area.spaces.active.shading


# --- colour map (pure numpy) ------------------------------------------------------------

def test_colormap_is_blue_at_zero_and_red_at_vmax(addon):
    from subdivision_shading.visualize import COLORMAP_POINTS, colormap
    rgba = colormap([0.0, 2.0], vmax=2.0)
    np.testing.assert_allclose(rgba[0, :3], COLORMAP_POINTS[0])
    np.testing.assert_allclose(rgba[1, :3], COLORMAP_POINTS[-1])
    assert rgba[0, 2] > rgba[0, 0] and rgba[1, 0] > rgba[1, 2]


def test_colormap_midpoint_is_the_middle_control_colour(addon):
    from subdivision_shading.visualize import COLORMAP_POINTS, colormap
    np.testing.assert_allclose(colormap([0.5])[0, :3], COLORMAP_POINTS[2])


def test_colormap_interpolates_linearly_between_control_colours(addon):
    from subdivision_shading.visualize import COLORMAP_POINTS, colormap
    halfway = (COLORMAP_POINTS[0] + COLORMAP_POINTS[1]) / 2
    np.testing.assert_allclose(colormap([0.125])[0, :3], halfway)


def test_colormap_clips_values_outside_the_range(addon):
    from subdivision_shading.visualize import colormap
    np.testing.assert_allclose(colormap([-3.0, 7.0]), colormap([0.0, 1.0]))


def test_colormap_with_zero_vmax_is_all_blue(addon):
    from subdivision_shading.visualize import colormap
    np.testing.assert_allclose(colormap([0.0, 0.3], vmax=0.0), colormap([0.0, 0.0]))


def test_colormap_alpha_is_one(addon):
    from subdivision_shading.visualize import colormap
    assert np.all(colormap(np.linspace(0, 1, 9))[:, 3] == 1.0)


def test_srgb_to_linear_known_values(addon):
    from subdivision_shading.visualize import srgb_to_linear
    got = srgb_to_linear([[0.0, 0.5, 1.0, 0.25], [0.04, 0.2, 0.8, 1.0]])
    want = [[0.0, 0.21404114, 1.0, 0.25], [0.04 / 12.92, 0.03310477, 0.60382734, 1.0]]
    np.testing.assert_allclose(got, want, rtol=1e-6)


def test_angles_between_orthogonal_and_equal_vectors(addon):
    from subdivision_shading.visualize import angles_between
    got = angles_between([[1, 0, 0], [0, 0, 1]], [[0, 1, 0], [0, 0, 1]])
    np.testing.assert_allclose(got, [np.pi / 2, 0.0], atol=1e-12)


# --- attributes written by the operator ------------------------------------------------

def test_no_colour_attribute_without_visualize(addon):
    obj = add_cube()
    run(levels=1)
    assert len(obj.data.color_attributes) == 0


def test_blend_weights_attribute_is_a_float_colour_point_attribute(addon):
    obj = add_cube()
    run(levels=1, visualize='BLEND_WEIGHTS')
    attribute = obj.data.color_attributes["ss_blend_weights"]
    assert (attribute.domain, attribute.data_type) == ('POINT', 'FLOAT_COLOR')


def test_blend_weight_colours_are_the_colour_map_of_the_engine_weights(addon):
    from subdivision_shading.ops_subdiv import subdivide
    obj = add_grid()
    mesh = obj.data
    p = read(mesh.attributes["position"].data, len(mesh.vertices))
    offsets = np.append([face.loop_start for face in mesh.polygons], len(mesh.loops))
    engine = subdivide(p, corner_verts(mesh), offsets, levels=2, blend_source='IRREGULAR')
    run(levels=2, blend_source='IRREGULAR', visualize='BLEND_WEIGHTS')
    np.testing.assert_allclose(colors(mesh, "ss_blend_weights"),
                               expected_colors(engine.blend_weights, 1.0), atol=1e-6)


def test_blend_weight_colours_span_blue_to_red_with_irregular_weights(addon):
    obj = add_grid()
    run(levels=2, blend_source='IRREGULAR', visualize='BLEND_WEIGHTS')
    got = colors(obj.data, "ss_blend_weights")
    ends = expected_colors([0.0, 1.0], 1.0)
    assert np.any(np.all(np.isclose(got, ends[0], atol=1e-6), axis=1))
    assert np.any(np.all(np.isclose(got, ends[1], atol=1e-6), axis=1))


def test_normal_angle_colours_follow_the_angle_of_vertex_and_corner_normals(addon):
    obj = add_cube()
    run(levels=2, normal_level=0, visualize='NORMAL_ANGLE', use_limit_surface=False)
    mesh = obj.data
    vertex_normals = plain_vertex_normals(mesh)
    corners = read(mesh.corner_normals, len(mesh.loops)).astype(np.float64)
    shading = np.zeros_like(vertex_normals)
    shading[corner_verts(mesh)] = corners  # one custom normal per vertex
    cosine = np.clip(np.sum(vertex_normals * shading, axis=1), -1.0, 1.0)
    angle = np.arccos(cosine)
    assert angle.max() > np.radians(1.0)  # there is something to see
    np.testing.assert_allclose(colors(mesh, "ss_normal_angle"),
                               expected_colors(angle, angle.max()), atol=2e-3)


def test_surface_normals_ignore_the_custom_normals(addon):
    from subdivision_shading.visualize import surface_normals
    obj = add_cube()
    run(levels=2)
    np.testing.assert_allclose(surface_normals(obj.data), plain_vertex_normals(obj.data),
                               atol=1e-6)


def test_normal_angles_are_zero_with_surface_normals(addon):
    from subdivision_shading.visualize import normal_angles
    obj = add_cube()
    run(levels=2, blend_factor=0.0, use_limit_surface=False)  # Blender's are the faces' normals
    assert normal_angles(obj.data).max() < 1e-3


def test_normal_angles_equal_arccos_of_vertex_and_corner_normals(addon):
    from subdivision_shading.visualize import normal_angles
    obj = add_cube()
    run(levels=1)
    mesh = obj.data
    vertex_normals = plain_vertex_normals(mesh)
    corners = read(mesh.corner_normals, len(mesh.loops)).astype(np.float64)
    cv = corner_verts(mesh)
    cosine = np.clip(np.sum(vertex_normals[cv] * corners, axis=1), -1.0, 1.0)
    np.testing.assert_allclose(normal_angles(mesh)[cv], np.arccos(cosine), atol=1e-3)


def test_visualize_makes_its_attribute_the_active_colour(addon):
    obj = add_cube()
    run(levels=1, visualize='NORMAL_ANGLE')
    assert obj.data.color_attributes.active_color_name == "ss_normal_angle"


def test_visualize_setting_is_stored_on_the_object(addon):
    obj = add_cube()
    run(levels=1, visualize='BLEND_WEIGHTS')
    assert obj.subdivision_shading.visualize == 'BLEND_WEIGHTS'


def test_rerun_does_not_warn_about_its_own_colour_attributes(addon, capfd):
    add_cube()
    run(levels=1, visualize='NORMAL_ANGLE')
    capfd.readouterr()
    run(levels=1)
    assert "ss_normal_angle" not in capfd.readouterr().out


# --- the Show operator ---------------------------------------------------------------------

def test_show_normal_angle_switches_to_solid_attribute_colours(addon):
    obj = add_cube()
    run(levels=1)
    result, shading = show('NORMAL_ANGLE')
    assert result == {'FINISHED'}
    assert (shading.type, shading.color_type) == ('SOLID', 'VERTEX')
    assert obj.data.color_attributes.active_color_name == "ss_normal_angle"


def test_show_blend_weights_uses_the_stored_float_attribute(addon):
    obj = add_cube()
    run(levels=2, blend_source='IRREGULAR', store_blend_weights=True)
    assert "ss_blend_weights" not in obj.data.color_attributes
    result, _ = show('BLEND_WEIGHTS')
    assert result == {'FINISHED'}
    stored = np.empty(len(obj.data.vertices), dtype=np.float32)
    obj.data.attributes["subdivision_shading_blend"].data.foreach_get("value", stored)
    np.testing.assert_allclose(colors(obj.data, "ss_blend_weights"),
                               expected_colors(stored, 1.0), atol=1e-6)


def test_show_blend_weights_without_weights_cancels(addon):
    add_cube()
    run(levels=1)
    with pytest.raises(RuntimeError, match="no blend weights"):
        show('BLEND_WEIGHTS')


def test_show_material_restores_material_colours(addon):
    add_cube()
    run(levels=1)
    show('NORMAL_ANGLE')
    _, shading = show('NONE')
    assert shading.color_type == 'MATERIAL'


def test_show_needs_a_3d_view(addon):
    add_cube()
    assert not bpy.ops.view3d.subdivision_shading_show.poll()
