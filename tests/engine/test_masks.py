"""Subdivision masks against hand-computed weights (pure numpy, no Blender).

Each check reads the weights one coarse vertex contributes to one refined
vertex as the refined position of a "delta" mesh: all coarse vertices at 0
except one at 1 (subdivision is a linear map of the positions).
"""

import numpy as np
import pytest

from meshes import (cube, icosahedron, octahedron, quad_grid, read_obj, tetrahedron,
                    triangle_grid, vertex_mask)
from ops_subdiv import subdivide
from ops_subdiv.butterfly import ButterflyMask, ExtraordinaryEdges
from ops_subdiv.catmull_clark import QuadMask
from ops_subdiv.loop import TriangleMask
from ops_subdiv.stencils import TablelessMap


def mask(mesh, scheme, row, **kw):
    """Weights of every coarse vertex in refined vertex ``row`` after one level."""
    return vertex_mask(mesh, row, scheme=scheme, levels=1, use_limit_surface=False,
                       **kw)  # the refinement's mask


def edge_row(mesh, a, b, scheme):
    """The refined index of the new vertex on coarse edge (a, b)."""
    r = subdivide(*mesh, scheme=scheme, levels=1)
    # the new vertex on edge (a, b) is the one refined vertex joined to both a and b
    nb = lambda v: set(r.edges[r.edges[:, 0] == v, 1]) | set(r.edges[r.edges[:, 1] == v, 0])  # noqa
    common = [x for x in nb(a) & nb(b) if x >= mesh[0].shape[0]]
    assert len(common) == 1
    return common[0]


# --- Loop ------------------------------------------------------------------

@pytest.mark.parametrize("mesh, centre, beta", [
    (tetrahedron(), 0, 3 / 16),      # K = 3: (5/8 - (3/8 - 1/8)^2) / 3
    (octahedron(), 0, 31 / 256),     # K = 4: (5/8 - (3/8)^2) / 4
    (icosahedron(), 0, 0.08409322),  # K = 5: (5/8 - (3/8 + cos 72deg / 4)^2) / 5
])
def test_loop_vertex_mask_uses_loops_beta(mesh, centre, beta):
    w = mask(mesh, "LOOP", centre)
    k = int(np.count_nonzero(w) - 1)
    assert w[centre] == pytest.approx(1 - k * beta, abs=1e-7)
    others = np.delete(w, centre)
    assert np.allclose(others[others != 0], beta, atol=1e-7)


def test_loop_regular_interior_vertex_is_5_8_and_1_16():
    mesh = triangle_grid(4, 4)
    centre = 2 * 5 + 2  # interior, valence 6
    w = mask(mesh, "LOOP", centre)
    assert w[centre] == pytest.approx(5 / 8)
    assert sorted(w[w > 0])[:-1] == pytest.approx([1 / 16] * 6)


def test_loop_interior_edge_is_3_8_and_1_8():
    mesh = octahedron()
    row = edge_row(mesh, 0, 4, "LOOP")
    w = mask(mesh, "LOOP", row)
    assert w[[0, 4]] == pytest.approx([3 / 8, 3 / 8])
    assert w[[2, 3]] == pytest.approx([1 / 8, 1 / 8])
    assert w[[1, 5]] == pytest.approx([0, 0])


def test_loop_boundary_edge_is_the_midpoint():
    mesh = triangle_grid(2, 2)
    row = edge_row(mesh, 0, 1, "LOOP")
    w = mask(mesh, "LOOP", row)
    assert w[[0, 1]] == pytest.approx([0.5, 0.5])
    assert np.count_nonzero(w) == 2


def test_loop_boundary_vertex_is_1_8_3_4_1_8_along_the_boundary():
    mesh = triangle_grid(2, 2)
    w = mask(mesh, "LOOP", 1)  # bottom middle vertex; boundary neighbours 0 and 2
    assert w[[0, 1, 2]] == pytest.approx([1 / 8, 3 / 4, 1 / 8])
    assert np.count_nonzero(w) == 3


# --- modified Butterfly ----------------------------------------------------

def test_butterfly_regular_edge_is_the_8_point_stencil():
    mesh = triangle_grid(4, 4)
    a, b = 2 * 5 + 2, 2 * 5 + 3  # interior regular vertices, horizontal edge
    row = edge_row(mesh, a, b, "BUTTERFLY")
    w = mask(mesh, "BUTTERFLY", row)
    assert w[[a, b]] == pytest.approx([1 / 2, 1 / 2])
    # across the edge: (3, 3) above and (2, 1) below in (i, j) grid coordinates
    c, d = 3 * 5 + 2, 1 * 5 + 3
    assert w[[c, d]] == pytest.approx([1 / 8, 1 / 8])
    wings = [3 * 5 + 1, 3 * 5 + 3, 1 * 5 + 2, 1 * 5 + 4]
    assert w[wings] == pytest.approx([-1 / 16] * 4)
    assert np.count_nonzero(np.abs(w) > 1e-12) == 8


def test_butterfly_two_valence_3_ends_average_to_7_12_and_minus_1_12():
    mesh = tetrahedron()
    row = edge_row(mesh, 0, 1, "BUTTERFLY")
    w = mask(mesh, "BUTTERFLY", row)
    assert w == pytest.approx([7 / 12, 7 / 12, -1 / 12, -1 / 12])


def test_butterfly_two_valence_4_ends_average_to_9_16_and_minus_1_16():
    mesh = octahedron()  # edge +x (0) to +z (4); -z (5) and -x (1) are opposite in the rings
    row = edge_row(mesh, 0, 4, "BUTTERFLY")
    w = mask(mesh, "BUTTERFLY", row)
    assert w == pytest.approx([9 / 16, -1 / 16, 0, 0, 9 / 16, -1 / 16], abs=1e-12)


def test_butterfly_two_valence_5_ends_use_the_cosine_weights():
    mesh = icosahedron()
    a, b = 0, 11
    row = edge_row(mesh, a, b, "BUTTERFLY")
    w = mask(mesh, "BUTTERFLY", row)
    # s_j = (1/4 + cos(2 pi j/5) + cos(4 pi j/5)/2)/5: s0 = 0.35, s1 = s4 = 0.0309017,
    # s2 = s3 = -0.0809017; the mean of both ends' stencils gives:
    assert w[[a, b]] == pytest.approx([0.55, 0.55], abs=1e-7)
    assert sorted(w[(w != 0)])[:4] == pytest.approx([-0.04045085] * 4, abs=1e-7)
    shared = [5, 10]  # the two vertices across edge (0, 11)
    assert w[shared] == pytest.approx([0.0309017, 0.0309017], abs=1e-7)
    assert np.count_nonzero(np.abs(w) > 1e-12) == 8


def test_butterfly_boundary_edge_is_the_4_point_rule():
    mesh = triangle_grid(4, 2)
    row = edge_row(mesh, 1, 2, "BUTTERFLY")
    w = mask(mesh, "BUTTERFLY", row)
    assert w[[0, 1, 2, 3]] == pytest.approx([-1 / 16, 9 / 16, 9 / 16, -1 / 16])
    assert np.count_nonzero(np.abs(w) > 1e-12) == 4


def test_butterfly_keeps_every_old_vertex_exactly():
    p, cv, fo = read_obj("hand_lowres.obj")
    r = subdivide(p, cv, fo, scheme="BUTTERFLY", levels=2)
    assert np.array_equal(r.positions[: p.shape[0]], p)


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_triangle_schemes_reproduce_linear_functions_up_to_the_boundary(scheme):
    # z = 2x - 3y + 1 on a planar regular grid: the refined points stay on the plane,
    # including the edges next to the boundary (Butterfly's reflected wings).
    p, cv, fo = triangle_grid(5, 4)
    p[:, 2] = 2 * p[:, 0] - 3 * p[:, 1] + 1
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    q = r.positions
    assert np.allclose(q[:, 2], 2 * q[:, 0] - 3 * q[:, 1] + 1, atol=1e-12)


def test_butterfly_interior_edges_of_a_regular_planar_grid_get_midpoints():
    # Interior edges touching the boundary use reflected wings; on a regular
    # planar grid the reflection is the missing vertex itself, so the 8-point
    # stencil still gives the midpoint.  (Boundary edges follow the 4-point
    # curve rule, which rounds the grid's corners, so they are left out.)
    p, cv, fo = triangle_grid(4, 3)
    r = subdivide(p, cv, fo, scheme="BUTTERFLY", levels=1)
    half = np.stack([cv, np.roll(cv.reshape(-1, 3), -1, axis=1).ravel()], axis=1)
    edges, count = np.unique(np.sort(half, axis=1), axis=0, return_counts=True)
    interior = count == 2
    new = p.shape[0] + np.flatnonzero(interior)
    mid = p[edges[interior]].mean(axis=1)
    assert np.allclose(r.positions[new], mid, atol=1e-12)


# --- Catmull-Clark ---------------------------------------------------------

def test_catmull_clark_regular_interior_vertex_mask():
    mesh = quad_grid(4, 4)
    centre = 2 * 5 + 2
    w = mask(mesh, "CATMULL_CLARK", centre).reshape(5, 5)
    # the bicubic B-spline vertex mask: 9/16 centre, 3/32 edge neighbours, 1/64 diagonals
    expected = np.zeros((5, 5))
    expected[1:4, 1:4] = [[1 / 64, 3 / 32, 1 / 64], [3 / 32, 9 / 16, 3 / 32], [1 / 64, 3 / 32, 1 / 64]]
    assert w == pytest.approx(expected)


def test_catmull_clark_interior_edge_mask_is_3_8_and_1_16():
    mesh = quad_grid(4, 4)
    a, b = 2 * 5 + 2, 2 * 5 + 3
    row = edge_row(mesh, a, b, "CATMULL_CLARK")
    w = mask(mesh, "CATMULL_CLARK", row).reshape(5, 5)
    expected = np.zeros((5, 5))
    expected[1:4, 2:4] = [[1 / 16, 1 / 16], [3 / 8, 3 / 8], [1 / 16, 1 / 16]]
    assert w == pytest.approx(expected)


def test_catmull_clark_corner_is_smoothed_or_kept_by_boundary_smooth():
    mesh = quad_grid(2, 2)
    smooth = mask(mesh, "CATMULL_CLARK", 0, boundary_smooth="ALL")
    kept = mask(mesh, "CATMULL_CLARK", 0, boundary_smooth="PRESERVE_CORNERS")
    assert smooth[[0, 1, 3]] == pytest.approx([3 / 4, 1 / 8, 1 / 8])
    assert kept[0] == 1 and np.count_nonzero(kept) == 1


def tableless_levels(mesh, scheme="CATMULL_CLARK", **settings):
    """Every level of a plan that is applied without a table."""
    levels = subdivide(*mesh, scheme=scheme, levels=3, **settings).plan.levels
    return [level.stencil for level in levels if isinstance(level.stencil, TablelessMap)]


@pytest.mark.parametrize("name, scheme, mesh, settings", [
    ("closed cube", "CATMULL_CLARK", lambda: cube(), {}),
    ("grid, corners smoothed", "CATMULL_CLARK", lambda: quad_grid(3, 2),
     {"boundary_smooth": "ALL"}),
    ("grid, corners kept", "CATMULL_CLARK", lambda: quad_grid(3, 2),
     {"boundary_smooth": "PRESERVE_CORNERS"}),
    ("open real mesh", "CATMULL_CLARK", lambda: read_obj("hand_lowres.obj"), {}),
    ("closed icosahedron", "LOOP", lambda: icosahedron(), {}),
    ("triangle grid", "LOOP", lambda: triangle_grid(3, 2), {}),
    ("open real triangles", "LOOP", lambda: read_obj("hand_lowres.obj"), {}),
    ("closed icosahedron", "BUTTERFLY", lambda: icosahedron(), {}),
    ("triangle grid", "BUTTERFLY", lambda: triangle_grid(3, 2), {}),
    ("open real triangles", "BUTTERFLY", lambda: read_obj("hand_lowres.obj"), {}),
    ("valence 4 everywhere", "BUTTERFLY", lambda: octahedron(), {}),
    ("valence 3 everywhere", "BUTTERFLY", lambda: tetrahedron(), {}),
])
def test_tableless_levels_apply_their_tables_map(name, scheme, mesh, settings):
    masks = tableless_levels(mesh(), scheme, **settings)
    kind = {"CATMULL_CLARK": QuadMask, "LOOP": TriangleMask, "BUTTERFLY": ButterflyMask}[scheme]
    # every level of quads (Catmull-Clark) or triangles (Loop, Butterfly) without creases
    assert masks and all(isinstance(m, kind) for m in masks)
    for mask_map in masks:
        x = np.random.default_rng(1).normal(size=(mask_map.n_cols, 3))
        table = mask_map.table  # built from the masks by the scheme's level_table
        assert mask_map.apply(x) == pytest.approx(table.apply(x), abs=1e-13)
        assert mask_map.apply(x[:, 0]) == pytest.approx(table.apply(x[:, 0]), abs=1e-13)


def test_a_tableless_maps_boundary_rows_are_a_table_of_those_rows_alone():
    # Butterfly's boundary edges (and the limit's boundary vertices) are a small table on
    # top of the columns: it holds their rows only, so adding it makes no array of every
    # row (its map is checked by test_tableless_levels_apply_their_tables_map)
    plan = subdivide(*triangle_grid(8, 8), scheme="BUTTERFLY", levels=2).plan
    mask_map = plan.levels[1].stencil
    boundary = np.flatnonzero(plan.levels[0].topology.boundary_edge)
    assert isinstance(mask_map, ButterflyMask)
    assert np.array_equal(mask_map._rest[0].rows, plan.levels[0].topology.n_verts + boundary)
    assert boundary.size < mask_map.n_rows / 4


def test_butterfly_edges_at_extraordinary_vertices_keep_their_rings_not_table_entries():
    # the icosahedron's 12 vertices of valence 5 keep their number at every level: each
    # keeps its ring and its edges' rows (2 x 5 numbers), where a table of their 30 edges
    # (both ends extraordinary at the first level) holds 2 x 6 entries per edge
    plan = subdivide(*icosahedron(), scheme="BUTTERFLY", levels=2).plan
    for level in plan.levels:
        (rings,) = level.stencil._rest  # closed: no boundary table
        assert isinstance(rings, ExtraordinaryEdges)
        ((centres, ring, rows, weights, half),) = rings._groups
        assert ring.shape == rows.shape == (12, 5)
        assert np.array_equal(np.sort(centres), np.arange(12))
        assert half.all() if level is plan.levels[0] else not half.any()


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", quad_grid(3, 3)),
                                          ("LOOP", triangle_grid(3, 3)),
                                          ("BUTTERFLY", triangle_grid(3, 3))])
def test_levels_with_creases_keep_their_tables(scheme, mesh):
    creases = (np.array([[5, 6]]), np.array([5.0]), None)
    assert tableless_levels(mesh, scheme, creases=creases) == []
