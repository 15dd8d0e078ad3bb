"""Meshes users throw at the engine: a correct result with a warning, or a precise error."""

import numpy as np
import pytest

from meshes import flat, quad_grid, read_obj, triangle_grid
from ops_subdiv import SubdivisionError, subdivide

SCHEMES = ["LOOP", "BUTTERFLY", "CATMULL_CLARK"]


def cone(k, height=1.0):
    """A closed double cone of triangles whose apex (vertex 0) has valence k."""
    angles = 2 * np.pi * np.arange(k) / k
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros(k)], axis=1)
    p = np.vstack([[0, 0, height], ring, [0, 0, -height]])
    tris = [[0, 1 + i, 1 + (i + 1) % k] for i in range(k)]
    tris += [[k + 1, 1 + (i + 1) % k, 1 + i] for i in range(k)]
    return (p, *flat(tris))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_64_valent_pole_subdivides_to_finite_unit_normals(scheme):
    p, cv, fo = cone(64)
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    assert r.warnings == []
    # Butterfly's 64-point ring stencil reaches the far side of the cone, whose
    # normals face away: the spherical average's hemisphere condition fails there
    s = subdivide(p, cv, fo, scheme=scheme, levels=2, averaging="SPHERICAL")
    assert all("kept the linear average" in w for w in s.warnings)
    assert (s.warnings != []) == (scheme == "BUTTERFLY")
    assert np.all(np.isfinite(r.positions))
    assert np.allclose(np.linalg.norm(r.normals, axis=1), 1)
    # the apex normal points up, by symmetry
    assert r.normals[0] @ [0, 0, 1] > 0.999


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("scale", [1e-8, 1e8])
def test_tiny_and_huge_meshes_give_the_same_shape_scaled(scheme, scale):
    p, cv, fo = read_obj("hand_lowres.obj")
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    s = subdivide(p * scale, cv, fo, scheme=scheme, levels=2)
    assert np.allclose(s.positions / scale, r.positions, rtol=1e-9, atol=1e-12)
    assert np.allclose(s.normals, r.normals, atol=1e-7)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_single_triangle_subdivides(scheme):
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    r = subdivide(p, [0, 1, 2], [0, 3], scheme=scheme, levels=2)
    assert np.allclose(r.positions[:, 2], 0) and np.allclose(r.normals, [0, 0, 1])


def test_disconnected_parts_subdivide_like_each_part_alone():
    a, acv, afo = quad_grid(2, 2)
    b = a + [10, 0, 0]
    p = np.vstack([a, b])
    cv = np.concatenate([acv, acv + a.shape[0]])
    fo = np.concatenate([afo, afo[1:] + afo[-1]])
    both = subdivide(p, cv, fo, levels=2).positions
    alone = subdivide(a, acv, afo, levels=2).positions
    assert np.allclose(np.sort(both[both[:, 0] < 5], axis=0), np.sort(alone, axis=0))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_zero_area_and_collinear_faces_give_finite_normals(scheme):
    # a grid with one vertex pulled onto its neighbour (zero-area triangles) and
    # one sliver of collinear points
    p, cv, fo = triangle_grid(3, 3)
    p[5] = p[6]
    p[10] = 0.5 * (p[9] + p[11])
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    assert np.all(np.isfinite(r.normals))
    assert np.allclose(np.linalg.norm(r.normals, axis=1), 1)


def test_a_face_of_one_repeated_vertex_is_kept_like_blender_with_a_warning():
    # Blender's modifier keeps a face (3, 3, 3): three quads that all sit on vertex 3
    p, cv, fo = quad_grid(2, 1)
    cv = np.concatenate([cv, [3, 3, 3]])
    fo = np.append(fo, cv.size)
    r = subdivide(p, cv, fo, levels=1, use_limit_surface=False)  # the refinement's points
    assert any("1 face(s) use a vertex more than once (faces 2)" in w for w in r.warnings)
    assert r.n_faces == 8 + 3
    corner_face = np.repeat(np.arange(r.n_faces), np.diff(r.face_offsets))
    assert np.all(r.positions[r.corner_verts[r.face_origin[corner_face] == 2]] == p[3])
    assert r.positions.shape[0] == 6 + (7 + 1) + 3  # the degenerate edge (3, 3) is an edge


def test_repeated_corners_make_a_degenerate_face_as_in_blender():
    p, cv, fo = quad_grid(1, 1)
    cv = np.array([0, 1, 1, 3, 2])  # corner 2 repeats vertex 1: a degenerate pentagon
    fo = np.array([0, 5])
    uv = np.arange(10, dtype=float).reshape(5, 2)
    r = subdivide(p, cv, fo, levels=1, use_limit_surface=False)  # the refinement's points
    assert any("1 face(s) use a vertex more than once (faces 0)" in w for w in r.warnings)
    assert r.n_faces == 5  # one quad per corner, the repeated one included
    # the face point is the mean of the five corners; vertex 1 stays (a corner)
    assert np.allclose(r.positions[-1], p[cv].mean(axis=0))
    assert np.array_equal(r.positions[1], p[1])
    assert np.all(np.isfinite(r.interpolate_corners(uv)))


def test_duplicate_faces_are_kept_with_a_warning():
    p, cv, fo = quad_grid(2, 1)
    cv = np.concatenate([cv, cv[4:8][[1, 2, 3, 0]]])
    fo = np.append(fo, cv.size)
    r = subdivide(p, cv, fo, levels=1)
    assert any("1 duplicate face(s) (faces 2)" in w for w in r.warnings)
    assert np.array_equal(np.unique(r.face_origin), [0, 1, 2])


@pytest.mark.parametrize("m, n", [(3, 50), (4, 30), (5, 2**31 + 7)])
def test_repeated_rows_are_those_numpy_unique_does_not_keep(m, n):
    from ops_subdiv.cleanup import _repeated_rows
    rng = np.random.default_rng(m)
    rows = np.sort(rng.integers(0, n, (400, m)), axis=1)
    rows[rng.integers(0, 400, 60)] = rows[rng.integers(0, 400, 60)]  # plenty of repeats
    _, first = np.unique(rows, axis=0, return_index=True)
    want = np.ones(400, dtype=bool)
    want[first] = False
    assert want.sum() >= 30
    assert np.array_equal(_repeated_rows(rows, n), want)


@pytest.mark.parametrize("boundary_smooth", ["ALL", "PRESERVE_CORNERS"])
def test_a_bowtie_vertex_stays_one_vertex_fixed_like_a_corner(boundary_smooth):
    p, cv, fo = read_obj("nonmanifold_vertex.obj")
    r = subdivide(p, cv, fo, levels=1, boundary_smooth=boundary_smooth)
    assert any("1 vertex(es) where it is not manifold kept in place as corners (vertices 3)" in w
               for w in r.warnings)
    assert r.positions.shape[0] == 7 + 8 + 2  # V + E + F: one mesh, no copies
    assert np.array_equal(r.positions[3], p[3])


def test_touching_holes_subdivide_with_one_warning():
    p, cv, fo = read_obj("grid_holes.obj")
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2)
    assert len(r.warnings) == 1 and "11 vertex(es)" in r.warnings[0]
    assert r.n_faces == 494 * 16


def test_a_mesh_with_no_usable_face_is_refused():
    with pytest.raises(SubdivisionError, match="the mesh has no faces to subdivide"):
        subdivide(np.zeros((3, 3)), [0, 1], [0, 2])
    # a face of one repeated vertex is a face (Blender keeps it): it stays on its vertex
    r = subdivide(np.ones((3, 3)), [0, 0, 0], [0, 3], levels=1, use_limit_surface=False)
    assert r.n_faces == 3 and np.all(r.positions[:2] == 1.0)
