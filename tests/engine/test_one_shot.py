"""A result made to be written once (``SubdivisionResult.one_shot``) gives what the
kept result gives, in Blender's float32, and keeps nothing a re-blend would read."""

import numpy as np
import pytest

from meshes import read_obj
from ops_subdiv import SubdivisionError, subdivide


def uvs(p, cv, fo):
    """Per-corner UVs from the positions, every fifth face an island of its own."""
    face = np.repeat(np.arange(len(fo) - 1), np.diff(fo))
    return p[cv, :2] + 10.0 * (face % 5 == 0)[:, None]


@pytest.mark.parametrize("settings, defer", [
    ({}, True),                                        # the default blend, on the limit
    ({"blend_factor": 0.5}, True),                     # the engine's limit normals blended
    ({"blend_factor": 0.5, "use_limit_surface": False}, False),  # finished by the engine
    ({"scheme": "LOOP", "blend_factor": -0.5}, True),
])
def test_a_one_shot_result_has_the_kept_results_positions_and_normals_in_float32(settings,
                                                                                 defer):
    p, cv, fo = read_obj("hand_lowres.obj")
    kept = subdivide(p, cv, fo, levels=2, defer_surface=defer, **settings)
    once = kept.one_shot()
    full = kept.finish()  # the engine's surface normals where a blend needs them
    assert once.positions.dtype == once.normals.dtype == np.float32
    assert np.array_equal(once.positions, full.positions.astype(np.float32))
    assert np.array_equal(once.normals, full.normals.astype(np.float32))
    assert once.refined_positions is None and once.subdivided_normals is None
    assert once.surface_normals is None


def test_a_one_shot_result_carries_uvs_and_vertex_data_as_the_kept_one():
    # on the limit surface UVs and vertex data go to the limit too: the result still knows
    p, cv, fo = read_obj("hand_lowres.obj")
    kept = subdivide(p, cv, fo, levels=2, defer_surface=True)
    once = kept.one_shot()
    assert once.has_limit_normals and kept.has_limit_normals
    uv = uvs(p, cv, fo)
    assert np.array_equal(once.interpolate_corners(uv, "PRESERVE_BOUNDARIES"),
                          subdivide(p, cv, fo, levels=2).interpolate_corners(
                              uv, "PRESERVE_BOUNDARIES"))
    weights = np.linspace(0.0, 1.0, p.shape[0])
    assert np.array_equal(once.interpolate_vertices(weights, "SUBDIVISION"),
                          kept.interpolate_vertices(weights, "SUBDIVISION"))


@pytest.mark.parametrize("settings", [{}, {"blend_factor": 0.5}])
def test_a_released_one_shot_result_is_the_same_and_the_given_one_lets_its_arrays_go(settings):
    # release=True (the operator's Keep Cage off) drops the given result's float64 arrays
    # before the float32 ones are made; what it returns is what one_shot() returns
    p, cv, fo = read_obj("hand_lowres.obj")
    kept = subdivide(p, cv, fo, levels=2, defer_surface=True, **settings)
    given = subdivide(p, cv, fo, levels=2, defer_surface=True, **settings)
    once = given.one_shot(release=True)
    expected = kept.one_shot()
    assert np.array_equal(once.positions, expected.positions)
    assert np.array_equal(once.normals, expected.normals)
    assert once.positions.dtype == once.normals.dtype == np.float32
    assert given.positions is None and given.normals is None
    assert given.refined_positions is None and given.subdivided_normals is None
    assert kept.positions.dtype == np.float64  # without release, the given one stays whole


def test_a_one_shot_result_whose_surface_normals_are_the_callers_waits_for_them():
    # off the limit surface, a blend other than the default's takes the caller's (Blender's)
    # normals of the written mesh: nothing can be finished before the write
    p, cv, fo = read_obj("hand_lowres.obj")
    kept = subdivide(p, cv, fo, levels=2, defer_surface=True, blend_factor=0.5,
                     use_limit_surface=False)
    assert kept.one_shot() is kept


def test_a_one_shot_result_cannot_be_blended_anew():
    p, cv, fo = read_obj("hand_lowres.obj")
    once = subdivide(p, cv, fo, levels=2).one_shot()
    with pytest.raises(SubdivisionError, match="subdivide again"):
        once.reblend(blend_factor=0.5)
    assert once.finish() is once  # finished already


def test_a_detached_result_keeps_the_mesh_and_normals_without_the_plan():
    # for the write, once the UVs and other data are carried
    p, cv, fo = read_obj("hand_lowres.obj")
    once = subdivide(p, cv, fo, levels=2).one_shot()
    bare = once.detached()
    assert bare.plan is None and bare.levels == []
    for name in ("positions", "normals", "corner_verts", "face_offsets", "edges", "corner_edges"):
        assert getattr(bare, name) is getattr(once, name)
    assert np.array_equal(bare.corner_normals, once.corner_normals)
