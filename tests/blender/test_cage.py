"""The non-destructive workflow: cage, Restore / Edit Cage, Keep Result, Live (cage.py)."""

import bpy  # before numpy

import numpy as np
import pytest
from bpy_helpers import (
    add_cube,
    assert_normals_close,
    corner_normals,
    corner_verts,
    positions,
    run,
    run_expect_error,
    select_only,
    uv_values,
)

pytestmark = pytest.mark.usefixtures("clean_scene")


def cage_meshes():
    return [mesh for mesh in bpy.data.meshes if mesh.name.endswith(" (cage)")]


def two_cubes_sharing_a_mesh():
    """Objects "First" and "Second" with one mesh between them."""
    first = add_cube("First")
    second = bpy.data.objects.new("Second", first.data)
    bpy.context.collection.objects.link(second)
    return first, second


# --- first run ----------------------------------------------------------------------

def test_first_run_keeps_the_original_as_a_cage_with_a_fake_user(addon):
    obj = add_cube()
    run(levels=2)
    cage = obj.subdivision_shading.cage
    assert (cage.name, len(cage.polygons), cage.use_fake_user) == ("Cube (cage)", 6, True)


def test_first_run_writes_into_the_objects_own_mesh(addon):
    obj = add_cube()
    mesh = obj.data
    run(levels=2)
    assert obj.data == mesh and mesh.name == "Cube" and len(mesh.polygons) == 96


def test_keep_cage_off_makes_no_cage(addon):
    obj = add_cube()
    run(levels=1, keep_cage=False)
    assert obj.subdivision_shading.cage is None and cage_meshes() == []


def test_cage_keeps_the_shape_keys(addon):
    obj = add_cube()
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="Lift").data[0].co.z += 1.0
    run(levels=1)
    keys = obj.subdivision_shading.cage.shape_keys.key_blocks
    assert [key.name for key in keys] == ["Basis", "Lift"] and len(keys["Lift"].data) == 8


# --- running again ------------------------------------------------------------------

def test_running_again_starts_from_the_cage(addon):
    obj = add_cube()
    run(levels=2)
    run(levels=1)
    assert len(obj.data.polygons) == 24


def test_running_again_reuses_the_same_cage(addon):
    obj = add_cube()
    run(levels=2)
    first = obj.subdivision_shading.cage
    run(levels=3)
    assert obj.subdivision_shading.cage == first and len(cage_meshes()) == 1


def test_edited_result_is_not_overwritten(addon):
    obj = add_cube()
    run(levels=1)
    obj.data.vertices[0].co.x += 0.5
    before = positions(obj.data).copy()
    message = run_expect_error(levels=2)
    assert "was edited after Subdivision Shading" in message and "Restore Cage" in message
    np.testing.assert_array_equal(positions(obj.data), before)


def test_an_edit_after_a_blend_only_rerun_is_still_caught(addon):
    obj = add_cube()
    run(levels=2)
    run(levels=2, blend_factor=0.5)  # writes only the normals, keeps the digest
    run(levels=2, blend_factor=0.7)  # the digest still matches the mesh: allowed
    obj.data.vertices[0].co.x += 0.25
    assert "was edited after Subdivision Shading" in run_expect_error(levels=2, blend_factor=0.2)


def test_one_edited_object_cancels_the_run_for_every_selected_object(addon):
    good, bad = add_cube("Good"), add_cube("Bad")
    select_only(good, bad)
    run(levels=1)
    bad.data.vertices[0].co.x += 0.5
    run_expect_error(levels=2)
    assert len(good.data.polygons) == 24 and len(bad.data.polygons) == 24


# --- Restore Cage -------------------------------------------------------------------

def test_restore_cage_brings_back_the_original_mesh(addon):
    obj = add_cube()
    run(levels=2)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert (obj.data.name, len(obj.data.polygons)) == ("Cube", 6)


def test_restore_cage_leaves_no_mesh_behind(addon):
    obj = add_cube()
    run(levels=2)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert [mesh.name for mesh in bpy.data.meshes] == ["Cube"]
    assert obj.subdivision_shading.cage is None and not obj.data.use_fake_user


def test_restore_cage_keeps_the_settings(addon):
    obj = add_cube()
    run(levels=3, scheme='LOOP')
    bpy.ops.object.subdivision_shading_restore_cage()
    assert (obj.subdivision_shading.levels, obj.subdivision_shading.scheme) == (3, 'LOOP')


def test_restore_cage_restores_every_object_sharing_the_mesh(addon):
    first, second = two_cubes_sharing_a_mesh()
    select_only(first, second)
    run(levels=1)
    select_only(first)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert second.data == first.data and len(second.data.polygons) == 6


def test_restoring_a_duplicate_keeps_the_other_objects_cage(addon):
    first = add_cube("First")
    run(levels=1)
    second = first.copy()
    second.data = first.data.copy()  # Shift+D duplicates the mesh too
    bpy.context.collection.objects.link(second)
    select_only(first)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert len(first.data.polygons) == 6
    assert second.subdivision_shading.cage is not None
    assert second.subdivision_shading.cage != first.data


def test_restore_cage_needs_an_object_with_a_cage(addon):
    add_cube()
    assert not bpy.ops.object.subdivision_shading_restore_cage.poll()


# --- Keep Result --------------------------------------------------------------------

def test_keep_result_deletes_the_cage(addon):
    obj = add_cube()
    run(levels=1)
    bpy.ops.object.subdivision_shading_keep_result()
    assert obj.subdivision_shading.cage is None and cage_meshes() == []


def test_after_keep_result_a_run_subdivides_the_result(addon):
    obj = add_cube()
    run(levels=1)
    bpy.ops.object.subdivision_shading_keep_result()
    run(levels=1)
    assert len(obj.data.polygons) == 96


def test_keep_cage_off_releases_the_cage_of_every_user_of_the_mesh(addon):
    first, second = two_cubes_sharing_a_mesh()
    select_only(first)
    run(levels=1)
    run(levels=1, keep_cage=False)
    assert second.subdivision_shading.cage is None and cage_meshes() == []


def test_keep_cage_off_on_a_second_run_releases_the_cage(addon):
    obj = add_cube()
    run(levels=1)
    run(levels=2, keep_cage=False)
    assert len(obj.data.polygons) == 96 and cage_meshes() == []


@pytest.mark.parametrize("settings", [{}, {"blend_factor": 0.5},
                                      {"blend_factor": 0.5, "use_limit_surface": False}])
def test_keep_cage_off_writes_the_mesh_a_kept_run_writes(addon, settings):
    # a final result keeps nothing for a re-blend (SubdivisionResult.one_shot): the mesh,
    # its custom normals and its UV map are the same as a run that keeps its cage writes.
    # The UVs are not affine in the positions, so their limit (taken on the limit
    # surface) moves them: a final result must still know it is on the limit surface
    meshes = []
    for keep in (True, False):
        bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=4)
        obj = bpy.context.object
        obj.name = f"Keep {keep}"
        obj.data.vertices[7].co.z += 0.3
        p = positions(obj.data)[corner_verts(obj.data)]
        uv = np.stack([np.sin(3.0 * p[:, 0]), p[:, 1] ** 2], axis=1).astype(np.float32)
        obj.data.attributes["UVMap"].data.foreach_set("vector", uv.ravel())
        run(levels=3, keep_cage=keep, **settings)
        meshes.append(obj.data)
    kept, final = meshes
    np.testing.assert_array_equal(positions(final), positions(kept))
    np.testing.assert_array_equal(uv_values(final, "UVMap"), uv_values(kept, "UVMap"))
    np.testing.assert_array_equal(corner_normals(final), corner_normals(kept))
    assert len(final.polygons) == 16 * 64 and cage_meshes() == [
        bpy.data.objects["Keep True"].subdivision_shading.cage]


# --- Edit Cage ----------------------------------------------------------------------

def test_edit_cage_enters_edit_mode_on_the_original(addon):
    obj = add_cube()
    run(levels=2)
    bpy.ops.object.subdivision_shading_edit_cage()
    assert obj.mode == 'EDIT' and len(obj.data.polygons) == 6


def test_finishing_edit_cage_reapplies_to_the_edited_cage(addon):
    obj = add_cube()
    run(levels=2)
    bpy.ops.object.subdivision_shading_edit_cage()
    bpy.ops.mesh.select_all(action='SELECT')
    bpy.ops.mesh.subdivide()  # the artist's edit: 6 -> 24 quads
    bpy.ops.object.subdivision_shading_edit_cage()
    assert obj.mode == 'OBJECT'
    assert len(obj.subdivision_shading.cage.polygons) == 24 and len(obj.data.polygons) == 24 * 16


# --- saved files ----------------------------------------------------------------------

def test_cage_and_settings_survive_save_and_reload(addon, tmp_path):
    add_cube()
    run(levels=2, normal_level=1)
    path = str(tmp_path / "cage.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["Cube"]
    settings = obj.subdivision_shading
    assert (len(settings.cage.polygons), settings.levels, settings.normal_level) == (6, 2, 1)
    run(levels=1)  # the saved digest still matches
    assert len(obj.data.polygons) == 24


# --- Live -------------------------------------------------------------------------------

def test_turning_live_on_applies_the_settings(addon):
    obj = add_cube()
    obj.subdivision_shading.levels = 1
    obj.subdivision_shading.live = True
    assert len(obj.data.polygons) == 24


def test_live_reapplies_from_the_cage_when_a_setting_changes(addon):
    obj = add_cube()
    obj.subdivision_shading.live = True
    obj.subdivision_shading.levels = 3
    obj.subdivision_shading.levels = 1
    assert len(obj.data.polygons) == 24 and len(obj.subdivision_shading.cage.polygons) == 6


def test_live_blend_factor_changes_the_normals(addon):
    obj = add_cube()
    settings = obj.subdivision_shading
    settings.live = True
    settings.blend_factor = 0.0
    flat = np.array([n.vector[:] for n in obj.data.corner_normals])
    settings.blend_factor = 1.0
    smooth = np.array([n.vector[:] for n in obj.data.corner_normals])
    assert np.abs(flat - smooth).max() > 0.01


def test_live_off_does_not_apply(addon):
    obj = add_cube()
    obj.subdivision_shading.levels = 1
    assert len(obj.data.polygons) == 6


def test_live_error_is_shown_as_the_status_and_changes_nothing(addon):
    obj = add_cube()
    settings = obj.subdivision_shading
    settings.live = True
    before = len(obj.data.polygons)
    settings.normal_level = 3  # above Levels (2)
    assert settings.status.startswith("Error: Invalid settings")
    assert len(obj.data.polygons) == before


def test_live_success_clears_the_error_status(addon):
    obj = add_cube()
    settings = obj.subdivision_shading
    settings.live = True
    settings.normal_level = 3
    settings.levels = 3
    assert settings.status.startswith("Subdivision Shading:")


def test_restore_cage_clears_the_live_status_of_the_result(addon):
    obj = add_cube()
    settings = obj.subdivision_shading
    settings.live = True
    settings.levels = 1
    assert settings.status.startswith("Subdivision Shading:")
    bpy.ops.object.subdivision_shading_restore_cage()
    assert settings.status == ""


# --- re-runs rewrite only what changed (run.reusable) ---------------------------

def reuse_in_run(**props):
    """Run the operator; return what each write kept of the mesh (run.reusable)."""
    from subdivision_shading import run as run_module
    kept = []
    original = run_module.write_job

    def recording(job, *args):
        kept.append(run_module.reusable(job))
        return original(job, *args)
    run_module.write_job = recording
    try:
        run(**props)
    finally:
        run_module.write_job = original
    return kept


def test_a_first_run_writes_everything(addon):
    add_cube()
    assert reuse_in_run(levels=2) == [None]


def test_a_rerun_with_other_levels_writes_everything(addon):
    add_cube()
    run(levels=2)
    assert reuse_in_run(levels=1) == [None]


def test_a_blend_only_rerun_keeps_the_topology_and_data(addon):
    obj = add_cube()
    run(levels=2)
    assert reuse_in_run(levels=2, blend_factor=0.5) == ['DATA']
    assert len(obj.data.polygons) == 96


def test_a_rerun_on_a_deformed_cage_keeps_only_the_topology(addon):
    obj = add_cube()
    run(levels=2)
    obj.subdivision_shading.cage.vertices[0].co.x += 0.3
    assert reuse_in_run(levels=2) == ['TOPOLOGY']


def test_a_rerun_on_a_deformed_cage_writes_the_new_positions_and_normals(addon):
    obj = add_cube()
    run(levels=2)
    cage = obj.subdivision_shading.cage
    cage.vertices[0].co.x += 0.3
    fresh = add_cube("Fresh")
    fresh.data.vertices[0].co.x += 0.3
    run(levels=2, blend_factor=0.0)  # on Fresh: a full write
    select_only(obj)
    run(levels=2, blend_factor=0.0)  # from the deformed cage: positions only
    np.testing.assert_allclose(positions(obj.data), positions(fresh.data), atol=1e-6)
    np.testing.assert_allclose(corner_normals(obj.data), corner_normals(fresh.data), atol=1e-5)


def test_a_deformed_cage_blends_with_the_new_geometry_s_normals(addon):
    obj = add_cube()
    run(levels=2, blend_factor=0.5)
    obj.subdivision_shading.cage.vertices[0].co.x += 0.3
    run(levels=2, blend_factor=0.5)  # its mesh still has the first run's custom normals
    addon.run.RESULTS.clear()  # the fresh run below computes everything anew
    fresh = add_cube("Fresh")
    fresh.data.vertices[0].co.x += 0.3
    run(levels=2, blend_factor=0.5)
    assert_normals_close(corner_normals(obj.data), corner_normals(fresh.data))


def test_live_blend_after_the_default_blend_matches_a_fresh_run(addon):
    obj = add_cube()
    obj.subdivision_shading.live = True  # the default blend: no surface normals computed
    obj.subdivision_shading.blend_factor = 0.3
    addon.run.RESULTS.clear()
    fresh = add_cube("Fresh")
    run(levels=obj.subdivision_shading.levels, blend_factor=0.3)
    assert_normals_close(corner_normals(obj.data), corner_normals(fresh.data))


# --- the panel --------------------------------------------------------------------------

def draw_panel(mode='OBJECT', open_panels=True):
    """Draw the sidebar panel for the active object; return the fake layout."""
    import types

    from bpy_helpers import FakeLayout
    from subdivision_shading.panels import VIEW3D_PT_subdivision_shading
    layout = FakeLayout({}, open_panels=open_panels)
    panel = types.SimpleNamespace(layout=layout)
    context = types.SimpleNamespace(object=bpy.context.object, mode=mode,
                                    preferences=bpy.context.preferences)
    VIEW3D_PT_subdivision_shading.draw(panel, context)
    return layout


def test_panel_without_cage_says_apply_keeps_the_original(addon):
    add_cube()
    layout = draw_panel()
    assert "No cage yet (Apply keeps one)" in layout.labels
    assert "live" in layout.record and "object.subdivision_shading" in layout.operators


def test_panel_with_cage_offers_restore_edit_and_keep(addon):
    add_cube()
    run(levels=1)
    layout = draw_panel()
    assert "Cage: 6 faces" in layout.labels
    assert {"object.subdivision_shading_restore_cage", "object.subdivision_shading_edit_cage",
            "object.subdivision_shading_keep_result"} <= set(layout.operators)


def test_panel_while_editing_the_cage_offers_finish(addon):
    add_cube()
    run(levels=1)
    bpy.ops.object.subdivision_shading_edit_cage()
    layout = draw_panel(mode='EDIT_MESH')
    assert layout.operators == ["object.subdivision_shading_edit_cage"]
    assert "Editing the cage" in layout.labels


def test_panel_shows_a_live_error(addon):
    obj = add_cube()
    obj.subdivision_shading.live = True
    obj.subdivision_shading.normal_level = 3
    assert any(label.startswith("Error: Invalid settings") for label in draw_panel().labels)


def test_every_user_of_a_subdivided_mesh_gets_its_cage(addon):
    first, second = two_cubes_sharing_a_mesh()
    select_only(first)
    run(levels=1)
    assert second.subdivision_shading.cage == first.subdivision_shading.cage
    select_only(second)
    run(levels=1)  # from the cage: no compounding
    assert len(first.data.polygons) == 24


def test_restore_leaves_another_mesh_the_object_was_given_to_its_other_users(addon):
    obj = add_cube()
    run(levels=1)
    other = add_cube("Other")
    obj.data = other.data  # the artist gave the object another mesh
    select_only(obj)
    bpy.ops.object.subdivision_shading_restore_cage()
    assert obj.data != other.data and len(obj.data.polygons) == 6
    assert other.data.users == 1 and len(other.data.polygons) == 6


# --- progress ---------------------------------------------------------------------------

def test_a_run_over_two_objects_reports_progress_to_the_end(addon, monkeypatch):
    from subdivision_shading import run as run_module
    steps = []

    class Recording(run_module.Progress):
        def begin(self, total):
            steps.append(("begin", total))
            super().begin(total)

        def update(self, step):
            steps.append(step)
            super().update(step)

        def __exit__(self, *exc):
            steps.append("end")
            return super().__exit__(*exc)
    monkeypatch.setattr(run_module, "Progress", Recording)
    select_only(add_cube("A"), add_cube("B"))
    run(levels=1)
    assert steps == [("begin", 4), 1, 2, 3, 4, "end"]


def test_progress_counts_meshes_not_selected_objects(addon, monkeypatch):
    from subdivision_shading import run as run_module
    totals = []

    class Recording(run_module.Progress):
        def begin(self, total):
            totals.append(total)
            super().begin(total)
    monkeypatch.setattr(run_module, "Progress", Recording)
    first, second = two_cubes_sharing_a_mesh()
    bpy.ops.object.camera_add()
    select_only(first, second, bpy.context.object)
    run(levels=1)
    assert totals == [2]  # one mesh: computed, written


def test_progress_without_a_window_manager_does_nothing(addon):
    import types

    from subdivision_shading.run import Progress
    with Progress(types.SimpleNamespace()) as progress:
        progress.begin(3)
        progress.update(1)


# --- odd states ----------------------------------------------------------------------------

def test_a_deleted_cage_makes_the_next_run_start_from_the_current_mesh(addon):
    obj = add_cube()
    run(levels=1)
    bpy.data.meshes.remove(obj.subdivision_shading.cage)
    run(levels=1)
    assert len(obj.data.polygons) == 96 and len(obj.subdivision_shading.cage.polygons) == 24


def test_live_does_nothing_while_the_object_is_in_edit_mode(addon):
    obj = add_cube()
    run(levels=1)
    bpy.ops.object.mode_set(mode='EDIT')
    obj.subdivision_shading.live = True
    obj.subdivision_shading.levels = 3
    bpy.ops.object.mode_set(mode='OBJECT')
    assert len(obj.data.polygons) == 24
