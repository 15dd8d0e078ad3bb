"""Reusing a plan (deforming cage) and reblending (blend-only changes) give the
same results as subdividing from scratch."""

import numpy as np

from meshes import read_obj
from subdivision_shading.ops_subdiv import Plan, Settings, evaluate, subdivide


def test_a_plan_reused_for_new_positions_equals_a_fresh_run():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    first = subdivide(p, cv, fo, levels=2, normal_level=1)
    moved = p * [1.0, 1.3, 0.8] + np.sin(p[:, [1, 2, 0]] * 3) * 0.05
    again = subdivide(moved, cv, fo, levels=2, normal_level=1, plan=first.plan)
    fresh = subdivide(moved, cv, fo, levels=2, normal_level=1)
    assert again.plan is first.plan
    assert np.allclose(again.positions, fresh.positions, atol=1e-12)
    assert np.allclose(again.normals, fresh.normals, atol=1e-12)


def test_a_plan_for_other_faces_is_not_used():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    other = subdivide(*read_obj("hexaSphere.obj"), levels=2)
    r = subdivide(p, cv, fo, levels=2, plan=other.plan)
    assert r.plan is not other.plan
    assert r.positions.shape == subdivide(p, cv, fo, levels=2).positions.shape


def test_reblend_equals_a_fresh_run_with_the_new_blend_settings():
    p, cv, fo = read_obj("hand_lowres.obj")
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2)
    re = r.reblend(blend_factor=-0.5, blend_source="IRREGULAR")
    fresh = subdivide(p, cv, fo, scheme="LOOP", levels=2, blend_factor=-0.5,
                      blend_source="IRREGULAR")
    assert np.allclose(re.normals, fresh.normals, atol=1e-12)
    assert np.array_equal(re.blend_weights, fresh.blend_weights)


def test_evaluate_reports_time_per_phase():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    settings = Settings(levels=2)
    timings = {}
    evaluate(Plan(p.shape[0], cv, fo, settings), p, settings, timings=timings)
    assert set(timings) == {"positions", "normals", "surface", "blend"}
    assert all(t >= 0 for t in timings.values())
