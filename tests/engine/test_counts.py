"""Element counts each scheme must produce (pure numpy, no Blender)."""

import numpy as np
import pytest

from meshes import cube, flat, icosahedron, quad_grid, read_obj, tetrahedron, triangle_grid
from ops_subdiv import SubdivisionError, subdivide


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_icosahedron_one_level_has_80_triangles_and_42_vertices(scheme):
    r = subdivide(*icosahedron(), scheme=scheme, levels=1)
    assert r.n_faces == 80 and np.all(np.diff(r.face_offsets) == 3)
    assert r.positions.shape == (42, 3)


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_triangle_schemes_quadruple_faces_per_level(scheme):
    r = subdivide(*tetrahedron(), scheme=scheme, levels=3)
    assert r.n_faces == 4 * 4 ** 3


def test_catmull_clark_cube_one_level_has_24_quads_and_26_vertices():
    r = subdivide(*cube(), scheme="CATMULL_CLARK", levels=1)
    assert r.n_faces == 24 and np.all(np.diff(r.face_offsets) == 4)
    assert r.positions.shape == (26, 3)


def test_catmull_clark_pyramid_gives_one_quad_per_corner():
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]], float)
    cv, fo = flat([[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=1)
    assert r.n_faces == 16
    assert r.positions.shape[0] == 5 + 8 + 5


def test_catmull_clark_ngons_give_one_quad_per_corner():
    p, cv, fo = read_obj("hexaSphere.obj")
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=1)
    assert r.n_faces == cv.size


def test_open_grid_counts_follow_euler_for_a_disk():
    r = subdivide(*quad_grid(4, 3), scheme="CATMULL_CLARK", levels=2)
    v, f = r.positions.shape[0], r.n_faces
    e = r.edges.shape[0]
    assert f == 12 * 16 and v - e + f == 1


def test_loop_face_origin_points_at_parent_faces():
    p, cv, fo = triangle_grid(2, 2)
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2)
    assert np.array_equal(r.face_origin, np.repeat(np.arange(8), 16))


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_triangle_schemes_refuse_quads_with_a_clear_message(scheme):
    with pytest.raises(SubdivisionError, match=r"needs triangles: 6 of 6 faces"):
        subdivide(*cube(), scheme=scheme, levels=1)


def test_loose_vertex_is_kept_in_place():
    p, cv, fo = tetrahedron()
    p = np.vstack([p, [5.0, 6.0, 7.0]])
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2)
    assert np.array_equal(r.positions[4], [5.0, 6.0, 7.0])
    assert np.all(np.isfinite(r.normals))
