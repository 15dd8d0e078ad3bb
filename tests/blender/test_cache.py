"""The result cache behind quick redo (blend-only changes) and deformed cages."""

import bpy  # noqa: F401  (before numpy)
import numpy as np
import pytest

from meshes import read_obj
from subdivision_shading.cache import ResultCache, result_key, topology_key
from subdivision_shading.ops_subdiv import Settings, subdivide


def keys(p, cv, fo, **settings):
    s = Settings(**settings)
    t = topology_key(cv, fo, len(p), s)
    return t, result_key(t, p, None, s)


def test_blend_settings_do_not_change_the_result_key():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    assert keys(p, cv, fo, blend_factor=1.0)[1] == keys(p, cv, fo, blend_factor=-1.0,
                                                        blend_source="IRREGULAR")[1]


def test_moved_vertices_keep_the_plan_key_and_change_the_result_key():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    q = p.copy()
    q[0, 0] += 1e-6
    assert keys(p, cv, fo)[0] == keys(q, cv, fo)[0]
    assert keys(p, cv, fo)[1] != keys(q, cv, fo)[1]


def test_levels_change_both_keys():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    a, b = keys(p, cv, fo, levels=1), keys(p, cv, fo, levels=2)
    assert a[0] != b[0] and a[1] != b[1]


def test_cache_keeps_only_the_newest_entries():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    cache = ResultCache(capacity=2)
    for levels in (1, 2, 3):
        t, k = keys(p, cv, fo, levels=levels)
        cache.store(t, k, subdivide(p, cv, fo, levels=levels))
    assert len(cache) == 2
    assert cache.result(keys(p, cv, fo, levels=1)[1]) is None
    assert cache.result(keys(p, cv, fo, levels=3)[1]) is not None


@pytest.mark.usefixtures("clean_scene")
def test_operator_redo_with_another_blend_factor_reblends_the_cached_result(addon):
    from subdivision_shading import run
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.object.subdivision_shading(levels=3, blend_factor=1.0)
    hits = run.RESULTS.hits["result"]
    # what undo does before a redo: the original mesh is back
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_cube_add()
    obj = bpy.context.object
    p = np.empty(len(obj.data.vertices) * 3, np.float32)
    obj.data.attributes["position"].data.foreach_get("vector", p)
    cv = np.empty(len(obj.data.loops), np.int32)
    obj.data.attributes[".corner_vert"].data.foreach_get("value", cv)
    fo = np.append(np.array([f.loop_start for f in obj.data.polygons]), len(cv))
    bpy.ops.object.subdivision_shading(levels=3, blend_factor=0.25)
    assert run.RESULTS.hits["result"] == hits + 1
    expected = subdivide(p.reshape(-1, 3), cv, fo, levels=3, blend_factor=0.25)
    got = np.empty(len(obj.data.loops) * 3, np.float32)
    obj.data.corner_normals.foreach_get("vector", got)
    atol = 1e-5 if bpy.app.version >= (4, 5, 0) else 2e-2  # 4.2-4.4 compress custom normals
    assert np.allclose(got.reshape(-1, 3), expected.normals[expected.corner_verts], atol=atol)


@pytest.mark.usefixtures("clean_scene")
@pytest.mark.parametrize("keep_cage", [True, False])
def test_only_a_run_that_keeps_the_cage_keeps_its_plan(addon, keep_cage):
    from subdivision_shading import run
    run.RESULTS.clear()
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.object.subdivision_shading(levels=2, keep_cage=keep_cage)
    assert len(run.RESULTS) == (1 if keep_cage else 0)
