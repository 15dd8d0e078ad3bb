"""UV seams through the levels (ops_subdiv/facevarying.py): every level's seam and boundary
half-edges are derived from its parent's (``child_rough``); they must be the ones a search
of the level's own corners and twins finds (``_rough_half_edges``)."""

import numpy as np
import pytest

from meshes import quad_grid, read_obj, triangle_grid
from ops_subdiv import Plan, Settings
from ops_subdiv.facevarying import (_rough_half_edges, fvar_ids, smooth_level,
                                    smooth_level_triangles)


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
    p, cv, fo = mesh()
    plan = Plan(p.shape[0], cv, fo, Settings(scheme=scheme, levels=3))
    topo = plan.base
    v = plan.per_corner(seamed_uvs(p, cv, fo))
    ids, first = fvar_ids(topo.corner_verts, v)
    values, rough = v[first], None
    for level in plan.levels:
        step = smooth_level if level.split == "QUADS" else smooth_level_triangles
        ids, values, rough = step(topo, ids, values, rough)
        topo = level.topology
        found = _rough_half_edges(topo, ids)  # from the level's own twins
        assert found.size and set(rough.tolist()) == set(found.tolist())


@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP"])
def test_face_varying_ids_are_int32_at_every_level(scheme):
    # one per corner at the finest level: half an index's bytes (the UVs they give are
    # checked against OpenSubdiv's in tests/blender and tests/engine/test_limit.py)
    p, cv, fo = read_obj("hand_lowres.obj")
    plan = Plan(p.shape[0], cv, fo, Settings(scheme=scheme, levels=2))
    topo = plan.base
    ids, first = fvar_ids(topo.corner_verts, plan.per_corner(seamed_uvs(p, cv, fo)))
    assert ids.dtype == np.int32
    values, rough = plan.per_corner(seamed_uvs(p, cv, fo))[first], None
    for level in plan.levels:
        step = smooth_level if level.split == "QUADS" else smooth_level_triangles
        ids, values, rough = step(topo, ids, values, rough)
        topo = level.topology
        assert ids.dtype == np.int32
