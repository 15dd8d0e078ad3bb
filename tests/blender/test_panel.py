"""The sidebar panel and the menus, drawn on a fake layout (background mode runs
no ``draw``); the real window is checked by tools/test_blender.sh."""

import bpy  # before numpy

import pytest

from bpy_helpers import add_cube, run
from test_cage import draw_panel

pytestmark = pytest.mark.usefixtures("clean_scene")

ESSENTIALS = {"scheme", "levels", "normal_level", "blend_factor", "live"}

#: Characters that fit one label of the sidebar at its default width and UI scale
#: (measured on the real window: a 34-character label is drawn whole).
LABEL_CHARACTERS = 34

LONG_STATUS = "Subdivision Shading: 1 mesh (1 object), 500 -> 7872 faces"


def test_closed_sub_panels_leave_only_the_essentials(addon):
    add_cube()
    layout = draw_panel(open_panels=False)
    assert set(layout.record) == ESSENTIALS


def test_every_sub_panel_is_closed_by_default(addon):
    add_cube()
    layout = draw_panel()
    assert [name for name, _closed in layout.panels] == [
        "SUBDIVISION_SHADING_PT_subdivision", "SUBDIVISION_SHADING_PT_normals",
        "SUBDIVISION_SHADING_PT_blend", "SUBDIVISION_SHADING_PT_viewport"]
    assert all(closed for _name, closed in layout.panels)


def test_open_sub_panels_show_every_setting_and_the_show_buttons(addon):
    from subdivision_shading.names import DEFORM_SETTING_NAMES, SETTING_NAMES
    add_cube()
    layout = draw_panel()
    assert set(SETTING_NAMES) | set(DEFORM_SETTING_NAMES) | {"live"} == set(layout.record)
    assert layout.operators.count("view3d.subdivision_shading_show") == 3


def test_no_panel_label_is_longer_than_the_sidebar_shows(addon):
    add_cube()
    run(levels=1)
    labels = draw_panel().labels
    assert labels and max(len(label) for label in labels) <= LABEL_CHARACTERS


def test_an_armature_modifier_is_warned_about_in_the_panel_when_static(addon):
    obj = add_cube()
    obj.modifiers.new("Armature", 'ARMATURE')
    obj.subdivision_shading.deform_mode = 'STATIC'
    assert any(label.startswith("Deformed") for label in draw_panel().labels)


def test_a_shape_key_is_warned_about_in_the_panel_when_static(addon):
    obj = add_cube()
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="Smile")
    obj.subdivision_shading.deform_mode = 'STATIC'
    assert any(label.startswith("Deformed") for label in draw_panel().labels)


def test_a_deformed_object_is_not_warned_about_with_the_default_auto(addon):
    obj = add_cube()
    obj.modifiers.new("Armature", 'ARMATURE')
    assert not any(label.startswith("Deformed") for label in draw_panel().labels)


def test_a_plain_cube_has_no_warning(addon):
    add_cube()
    labels = draw_panel().labels
    assert not any(label.startswith(("Deformed", "Too large", "Result edited"))
                   for label in labels)


def test_a_too_large_result_is_warned_about_before_apply(addon):
    obj = add_cube()
    obj.subdivision_shading.levels = 8  # 24 * 4**7 = 393,216 faces, under the limit
    assert not any(label.startswith("Too large") for label in draw_panel().labels)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32)
    sphere = bpy.context.object
    sphere.subdivision_shading.levels = 8  # 2048 faces * ~4**8: over 8M
    assert any(label.startswith("Too large") for label in draw_panel().labels)


def test_an_edited_result_is_warned_about_before_apply(addon):
    obj = add_cube()
    run(levels=1)
    obj.data.vertices[0].co.x += 0.5
    assert "Result edited: Apply would refuse" in draw_panel().labels


def test_the_object_menus_hold_the_subdivision_shading_menu(addon):
    from subdivision_shading.panels import draw_object_menu_entry
    for name in ("VIEW3D_MT_object", "VIEW3D_MT_object_context_menu"):
        assert draw_object_menu_entry in getattr(bpy.types, name)._dyn_ui_initialize()


def test_the_menu_offers_the_operator_and_the_cage_operators(addon):
    import types

    from bpy_helpers import FakeLayout
    from subdivision_shading.panels import VIEW3D_MT_subdivision_shading
    layout = FakeLayout({})
    VIEW3D_MT_subdivision_shading.draw(types.SimpleNamespace(layout=layout), bpy.context)
    assert layout.operators == [
        "object.subdivision_shading", "object.subdivision_shading_restore_cage",
        "object.subdivision_shading_edit_cage", "object.subdivision_shading_keep_result"]


def test_the_redo_panel_draws_the_essentials_and_the_same_sub_panels(addon):
    import types

    from bpy_helpers import FakeLayout
    from subdivision_shading.operators import OBJECT_OT_subdivision_shading
    rna = bpy.ops.object.subdivision_shading.get_rna_type()
    layout = FakeLayout({}, open_panels=False)
    operator = types.SimpleNamespace(layout=layout, bl_rna=rna, **{
        prop.identifier: prop.default for prop in rna.properties
        if prop.identifier != "rna_type"})
    OBJECT_OT_subdivision_shading.draw(operator, bpy.context)
    assert set(layout.record) == {"scheme", "levels", "normal_level", "blend_factor",
                                  "keep_cage"}
    assert [name for name, _closed in layout.panels] == [
        "SUBDIVISION_SHADING_OT_subdivision", "SUBDIVISION_SHADING_OT_normals",
        "SUBDIVISION_SHADING_OT_blend", "SUBDIVISION_SHADING_OT_viewport"]


def test_a_long_live_status_is_wrapped_into_lines_that_fit(addon):
    obj = add_cube()
    obj.subdivision_shading.status = LONG_STATUS
    labels = draw_panel().labels
    assert " ".join(labels[labels.index("Subdivision Shading: 1 mesh (1"):][:2]) == LONG_STATUS
    assert max(len(label) for label in labels) <= LABEL_CHARACTERS


def test_wrapping_keeps_every_word_in_order():
    from subdivision_shading.panels import wrapped
    text = "'Suzanne' was edited after Subdivision Shading; a new run starts from its cage"
    lines = wrapped(text, width=20)
    assert " ".join(lines) == text and max(map(len, lines)) <= 20


def test_a_deformed_object_set_to_follow_gets_no_rest_pose_warning(addon):
    obj = add_cube()
    obj.modifiers.new("Armature", 'ARMATURE')
    obj.subdivision_shading.deform_mode = 'FOLLOW'
    assert not any(label.startswith("Deformed") for label in draw_panel().labels)
