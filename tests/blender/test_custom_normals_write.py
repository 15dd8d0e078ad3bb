"""compat's custom-normal writes on the Blender 4.2 - 4.4 path store what Blender's own
call with the numpy array stores, bit for bit.

``compat.set_custom_normals`` and ``compat.set_custom_corner_normals`` pass the normals
to ``Mesh.normals_split_custom_set_from_vertices`` / ``normals_split_custom_set`` as
lists of Python floats (faster for Blender to read than an (n, 3) array; see
``benchmarks/bench_custom_normals.py``).  The path is forced here with
``has_attribute_custom_normals`` patched to False, so it runs on every Blender (4.5+
still has both functions); the reference is the same function given the float32 array.
"""

import gc

import bpy
import numpy as np
import pytest

pytestmark = pytest.mark.usefixtures("clean_scene")


def subdivided_suzanne(levels=2):
    """Suzanne through Blender's own Subdivision Surface modifier, applied, smooth."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.object
    obj.modifiers.new("subsurf", 'SUBSURF').levels = levels
    mesh = bpy.data.meshes.new_from_object(
        obj.evaluated_get(bpy.context.evaluated_depsgraph_get()))
    bpy.data.objects.remove(obj)
    mesh.shade_smooth()
    return mesh


def wanted_vertex_normals(mesh, seed=18):
    """Unit normals a few degrees off Blender's own (so they are really custom)."""
    normals = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertex_normals.foreach_get("vector", normals)
    normals = normals.reshape(-1, 3) + np.random.default_rng(seed).normal(
        scale=0.05, size=(len(mesh.vertices), 3))
    return (normals / np.linalg.norm(normals, axis=1)[:, None]).astype(np.float32)


def corner_verts(mesh):
    values = np.empty(len(mesh.loops), np.int32)
    mesh.attributes[".corner_vert"].data.foreach_get("value", values)
    return values


def stored(mesh):
    """The corner normals Blender stores (read back), float32."""
    mesh.update()
    values = np.empty(len(mesh.loops) * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", values)
    return values


@pytest.fixture
def legacy(addon, monkeypatch):
    """compat with the 4.2 - 4.4 path forced (no attribute custom normals)."""
    from subdivision_shading import compat
    monkeypatch.setattr(compat, "has_attribute_custom_normals", lambda: False)
    return compat


def test_vertex_normals_are_stored_as_the_array_call_stores_them(legacy):
    base = subdivided_suzanne()
    normals = wanted_vertex_normals(base)
    ours, theirs = base.copy(), base.copy()
    legacy.set_custom_normals(ours, normals)
    theirs.normals_split_custom_set_from_vertices(normals)
    assert ours.has_custom_normals
    # 5.x keeps the same compressed layer as a corner attribute of that name
    assert "custom_normal" not in ours.attributes or (
        ours.attributes["custom_normal"].domain == 'CORNER')
    assert stored(ours).tobytes() == stored(theirs).tobytes()


def test_float64_input_is_stored_as_its_float32_values(legacy):
    base = subdivided_suzanne(1)
    normals = wanted_vertex_normals(base)
    ours, theirs = base.copy(), base.copy()
    legacy.set_custom_normals(ours, normals.astype(np.float64))
    theirs.normals_split_custom_set_from_vertices(normals)
    assert stored(ours).tobytes() == stored(theirs).tobytes()


def test_corner_normals_are_stored_as_the_array_call_stores_them(legacy):
    base = subdivided_suzanne()
    corners = wanted_vertex_normals(base)[corner_verts(base)]
    # split the normals across some edges: each face's corners lean to its own side
    corners = corners + 0.3 * np.repeat(np.random.default_rng(5).normal(
        size=(len(base.polygons), 3)), 4, axis=0).astype(np.float32)
    corners = (corners / np.linalg.norm(corners, axis=1)[:, None]).astype(np.float32)
    ours, theirs = base.copy(), base.copy()
    legacy.set_custom_corner_normals(ours, corners)
    theirs.normals_split_custom_set(corners)
    assert ours.has_custom_normals
    assert stored(ours).tobytes() == stored(theirs).tobytes()


def test_a_second_write_replaces_the_first(legacy):
    base = subdivided_suzanne(1)
    first, second = wanted_vertex_normals(base, 1), wanted_vertex_normals(base, 2)
    ours, theirs = base.copy(), base.copy()
    legacy.set_custom_normals(ours, first)
    legacy.set_custom_normals(ours, second)
    theirs.normals_split_custom_set_from_vertices(second)
    assert stored(ours).tobytes() == stored(theirs).tobytes()


@pytest.mark.parametrize("enabled", [True, False])
def test_the_garbage_collector_is_left_as_it_was(legacy, enabled):
    mesh = subdivided_suzanne(1)
    was = gc.isenabled()
    (gc.enable if enabled else gc.disable)()
    try:
        legacy.set_custom_normals(mesh, wanted_vertex_normals(mesh))
        assert gc.isenabled() == enabled
        assert legacy._as_lists(np.zeros((2, 3), np.float32)) == [[0.0] * 3] * 2
        assert gc.isenabled() == enabled
    finally:
        (gc.enable if was else gc.disable)()
