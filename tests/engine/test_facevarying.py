"""UV seams through the levels (ops_subdiv/facevarying.py): every level's seam and boundary
half-edges are derived from its parent's (``child_rough``); they must be the ones a search
of the level's own corners and twins finds (``_rough_half_edges``)."""

import numpy as np
import pytest

from meshes import quad_grid, read_obj, triangle_grid
from ops_subdiv import Plan, Settings
from ops_subdiv.facevarying import (_next_corners, _rough_half_edges, fvar_ids, limit_level,
                                    smooth_level, smooth_level_triangles)


def seamed_uvs(p, cv, fo):
    """Per-corner UVs from the positions, every fifth face moved to an island of its own."""
    face = np.repeat(np.arange(len(fo) - 1), np.diff(fo))
    uv = p[cv, :2].copy()
    uv[face % 5 == 0] += 10.0
    return uv


@pytest.mark.parametrize("scheme, mesh", [
    ("CATMULL_CLARK", lambda: read_obj("catmark_fvar_bound1.obj")),  # n-gons, boundaries
    ("CATMULL_CLARK", lambda: read_obj("hand_lowres.obj")),          # triangles to quads
    ("CATMULL_CLARK", lambda: quad_grid(4, 3)),
    ("LOOP", lambda: read_obj("hand_lowres.obj")),
    ("LOOP", lambda: triangle_grid(4, 3)),
])
def test_each_levels_seams_are_the_halves_of_its_parents(scheme, mesh):
    for topo, ids, _, rough in list(seamed_levels(scheme, mesh(), 3))[1:]:
        found = _rough_half_edges(topo, ids)  # from the level's own twins
        assert found.size and set(rough.tolist()) == set(found.tolist())


@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP"])
def test_face_varying_ids_are_int32_at_every_level(scheme):
    # one per corner at the finest level: half an index's bytes (the UVs they give are
    # checked against OpenSubdiv's in tests/blender and tests/engine/test_limit.py)
    for _, ids, _, _ in seamed_levels(scheme, read_obj("hand_lowres.obj"), 2):
        assert ids.dtype == np.int32


def seamed_levels(scheme, mesh, levels):
    """``(topology, face-varying ids, values, seams)`` of seamed UVs, level by level from
    the base (whose seams are None: found from its corners by the first step)."""
    p, cv, fo = mesh
    plan = Plan(p.shape[0], cv, fo, Settings(scheme=scheme, levels=levels))
    topo = plan.base
    v = plan.per_corner(seamed_uvs(p, cv, fo))
    ids, first = fvar_ids(topo.corner_verts, v)
    values, rough = v[first], None
    yield topo, ids, values, rough
    for level in plan.levels:
        step = smooth_level if level.split == "QUADS" else smooth_level_triangles
        ids, values, rough = step(topo, ids, values, rough)
        topo = level.topology
        yield topo, ids, values, rough


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", quad_grid(4, 3)),
                                          ("LOOP", triangle_grid(4, 3))])
@pytest.mark.parametrize("poisoned", [False, True])
def test_seam_and_boundary_values_keep_theirs_at_the_limit(scheme, mesh, poisoned):
    # the values at an end of a seam or boundary half-edge are their own limit; with
    # every other value NaN (a broken file's UVs), the NaN reaches their rings' sums but
    # not them
    *_, (topo, ids, values, rough) = seamed_levels(scheme, mesh, 2)
    kept = np.zeros(values.shape[0], dtype=bool)
    kept[ids[rough]] = kept[ids[_next_corners(topo, rough)]] = True
    used = np.zeros(values.shape[0], dtype=bool)
    used[ids] = True
    moved = used & ~kept
    assert kept.any() and moved.any()
    values = values ** 2  # not linear: the limit of a linear map inside an island is itself
    if poisoned:
        values[moved] = np.nan
    out = limit_level(topo, ids, values, rough)
    assert np.array_equal(out[kept], values[kept])
    if poisoned:
        assert np.isnan(out[moved]).all()
    else:
        assert not np.allclose(out[moved], values[moved])
