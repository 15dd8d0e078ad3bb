"""Reusing a plan (deforming cage) and reblending (blend-only changes) give the
same results as subdividing from scratch."""

import numpy as np

from meshes import read_obj
from ops_subdiv import Plan, Settings, evaluate, subdivide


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
    assert set(timings) == {"positions", "normals", "limit", "surface", "blend"}
    assert all(t >= 0 for t in timings.values())


def test_a_new_plan_reports_its_topology_and_stencil_time():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    timings = {}
    subdivide(p, cv, fo, levels=2, timings=timings)
    assert {"plan", "topology", "stencils"} <= set(timings)
    assert timings["topology"] + timings["stencils"] <= timings["plan"]


def test_a_deferred_reblend_finished_with_surface_normals_equals_a_fresh_run():
    p, cv, fo = read_obj("hand_lowres.obj")
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2)  # default blend: surface normals pending
    deferred = r.reblend(blend_factor=0.4, defer_surface=True)
    assert deferred.normals is None
    fresh = subdivide(p, cv, fo, scheme="LOOP", levels=2, blend_factor=0.4)
    done = deferred.finish(fresh.surface_normals)
    assert np.allclose(done.normals, fresh.normals, atol=1e-12)


def test_a_refined_level_derives_its_edge_corners_like_a_sorted_topology():
    from ops_subdiv.topology import Topology
    for scheme, name in (("CATMULL_CLARK", "grid_holes.obj"), ("LOOP", "hand_lowres.obj")):
        p, cv, fo = read_obj(name)
        fine = subdivide(p, cv, fo, scheme=scheme, levels=2).plan.final
        ref = Topology(fine.n_verts, fine.corner_verts, fine.face_offsets)
        assert np.array_equal(fine.valence, ref.valence)
        assert np.array_equal(fine.vert_face_count, ref.vert_face_count)
        assert fine.boundary_vert.any() and np.array_equal(fine.boundary_vert, ref.boundary_vert)
        # the same corners per edge, whatever the edge order
        key = fine.edges[:, 0] * fine.n_verts + fine.edges[:, 1]
        ref_key = ref.edges[:, 0] * ref.n_verts + ref.edges[:, 1]
        order, ref_order = np.argsort(key), np.argsort(ref_key)
        assert np.array_equal(key[order], ref_key[ref_order])
        assert np.array_equal(np.sort(fine.edge_corners[order], axis=1),
                              np.sort(ref.edge_corners[ref_order], axis=1))
