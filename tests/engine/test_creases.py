"""Semi-sharp creases for Loop, against hand-computed masks (Catmull-Clark's
creases are checked against Blender's modifier in test_blender_oracle.py)."""

import numpy as np
import pytest

from meshes import triangle_grid
from ops_subdiv import subdivide

# a 4 x 4 triangle grid (vertex (i, j) is j * 5 + i) with the middle row j = 2 creased
CREASE_ROW = [(2 * 5 + i, 2 * 5 + i + 1) for i in range(4)]


def mask(row, sharpness, vertex_sharpness=None, pairs=CREASE_ROW):
    p, cv, fo = triangle_grid(4, 4)
    n = p.shape[0]
    out = np.empty(n)
    creases = (pairs, np.full(len(pairs), sharpness), vertex_sharpness)
    for j in range(n):
        delta = np.zeros((n, 3))
        delta[j, 0] = 1.0
        out[j] = subdivide(delta, cv, fo, scheme="LOOP", levels=1, creases=creases,
                           use_limit_surface=False).positions[row, 0]  # the refinement's mask
    return out


def edge_row(a, b):
    p, cv, fo = triangle_grid(4, 4)
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1)
    nb = lambda v: set(r.edges[r.edges[:, 0] == v, 1]) | set(r.edges[r.edges[:, 1] == v, 0])  # noqa
    (x,) = [x for x in nb(a) & nb(b) if x >= p.shape[0]]
    return x


def test_a_crease_edge_point_is_the_midpoint():
    w = mask(edge_row(12, 13), 2.0)
    assert w[[12, 13]] == pytest.approx([0.5, 0.5])
    assert np.count_nonzero(np.abs(w) > 1e-12) == 2


def test_a_half_sharp_edge_point_blends_midpoint_and_smooth_mask():
    w = mask(edge_row(12, 13), 0.5)
    assert w[[12, 13]] == pytest.approx([0.4375, 0.4375])  # (3/8 + 1/2) / 2
    assert sorted(w[np.abs(w) > 1e-12])[:2] == pytest.approx([0.0625, 0.0625])  # 1/8 / 2


def test_a_vertex_on_a_crease_takes_the_curve_rule():
    w = mask(12, 2.0)
    assert w[[11, 12, 13]] == pytest.approx([1 / 8, 3 / 4, 1 / 8])
    assert np.count_nonzero(np.abs(w) > 1e-12) == 3


def test_a_dart_keeps_the_smooth_mask():
    w = mask(12, 2.0, pairs=[(12, 13)])  # one crease edge at vertex 12
    assert w[12] == pytest.approx(5 / 8) and np.count_nonzero(np.abs(w) > 1e-12) == 7


def test_a_sharp_vertex_stays_put():
    vs = np.zeros(25)
    vs[12] = 3.0
    w = mask(12, 0.0, vertex_sharpness=vs)
    assert w[12] == pytest.approx(1.0) and np.count_nonzero(np.abs(w) > 1e-12) == 1


def test_a_crease_vertex_turning_smooth_blends_by_the_sharpness():
    # sharpness 0.5: the crease rule now, the smooth rule next level -> half and half
    w = mask(12, 0.5)
    assert w[12] == pytest.approx(0.5 * 3 / 4 + 0.5 * 5 / 8)
    assert w[11] == pytest.approx(0.5 * 1 / 8 + 0.5 * 1 / 16)


def test_crease_sharpness_decreases_by_one_per_level():
    p, cv, fo = triangle_grid(4, 4)
    creases = (CREASE_ROW, np.full(4, 1.5), None)
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2, creases=creases)
    level = r.levels[0]
    assert np.sort(np.unique(level.child_edge_sharpness)).tolist() == [0.0, 0.5]


def butterfly_mask(row, sharpness, pairs=CREASE_ROW):
    p, cv, fo = triangle_grid(4, 4)
    n = p.shape[0]
    out = np.empty(n)
    for j in range(n):
        delta = np.zeros((n, 3))
        delta[j, 0] = 1.0
        out[j] = subdivide(delta, cv, fo, scheme="BUTTERFLY", levels=1,
                           creases=(pairs, np.full(len(pairs), sharpness), None)).positions[row, 0]
    return out


def test_a_butterfly_crease_edge_takes_the_4_point_rule_along_the_crease():
    w = butterfly_mask(edge_row(12, 13), 2.0)
    assert w[[11, 12, 13, 14]] == pytest.approx([-1 / 16, 9 / 16, 9 / 16, -1 / 16])
    assert np.count_nonzero(np.abs(w) > 1e-12) == 4


def test_a_butterfly_crease_end_is_extrapolated():
    w = butterfly_mask(edge_row(10, 11), 2.0)  # vertex 10 ends the crease row on the border
    assert w.sum() == pytest.approx(1.0)
    assert w[[10, 11, 12]] == pytest.approx([7 / 16, 10 / 16, -1 / 16])


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY", "CATMULL_CLARK"])
def test_creased_planes_stay_planar_and_butterfly_still_interpolates(scheme):
    from meshes import quad_grid
    p, cv, fo = triangle_grid(4, 4) if scheme != "CATMULL_CLARK" else quad_grid(4, 4)
    p[:, 2] = 0.5 * p[:, 0] - 0.25 * p[:, 1]
    creases = (CREASE_ROW, np.array([2.0, 0.5, 1.0, 0.3]), None)
    r = subdivide(p, cv, fo, scheme=scheme, levels=2, creases=creases)
    q = r.positions
    assert np.allclose(q[:, 2], 0.5 * q[:, 0] - 0.25 * q[:, 1], atol=1e-12)
    if scheme == "BUTTERFLY":
        assert np.array_equal(q[: p.shape[0]], p)
