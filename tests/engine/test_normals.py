"""Normals, spherical averages and blending (pure numpy, no Blender)."""

import numpy as np
import pytest

from meshes import cube, icosahedron, match_vertices, quad_grid, read_obj, triangle_grid
from ops_subdiv import Settings, SubdivisionError, subdivide
from ops_subdiv.normals import vertex_normals, vertex_normals_at, vertex_normals_checked
from ops_subdiv.topology import Topology


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_cube_corner_normals_point_along_the_diagonals_for_every_weighting():
    p, cv, fo = cube()
    for weighting in ("ANGLE", "AREA", "UNIFORM"):
        n = vertex_normals(Topology(8, cv, fo), p, weighting)
        assert np.allclose(n, p / np.sqrt(3)), weighting


def test_vertex_normal_weightings_match_hand_computed_values():
    # vertex 0 has a 90 deg corner in triangle A (normal +z, area 1/2) and a
    # 45 deg corner in triangle B (normal +x, area 1/2)
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 1]], float)
    topo = Topology(4, np.array([0, 1, 2, 0, 2, 3]), np.array([0, 3, 6]))
    assert np.allclose(vertex_normals(topo, p, "ANGLE")[0], np.array([1, 0, 2]) / np.sqrt(5))
    assert np.allclose(vertex_normals(topo, p, "UNIFORM")[0], np.array([1, 0, 1]) / np.sqrt(2))
    assert np.allclose(vertex_normals(topo, p, "AREA")[0], np.array([1, 0, 1]) / np.sqrt(2))


def test_normals_of_a_few_vertices_equal_those_of_the_whole_mesh():
    # a bumpy grid of quads, one quad collapsed to a point, and a loose quad of zero
    # area whose four vertices have no normal (the +Z fallback)
    p, cv, fo = quad_grid(6, 5)
    p = p + 0.1 * np.sin(3.0 * p[:, [1, 0, 2]])
    p[[8, 9, 15, 16]] = p[8]  # the face on vertices 8, 9, 16, 15
    n = p.shape[0]
    p = np.vstack([p, np.full((4, 3), 0.5)])
    cv, fo = np.concatenate([cv, np.arange(n, n + 4)]), np.append(fo, cv.size + 4)
    topo = Topology(p.shape[0], cv, fo)
    every, undefined = vertex_normals_checked(topo, p, "ANGLE")
    verts = np.array([0, 8, 9, 20, 41, n + 1])
    some, some_undefined = vertex_normals_at(topo, p, verts, "ANGLE")
    assert np.array_equal(some, every[verts])
    assert undefined == 4 and some_undefined == 1


def level_by_level(p, cv, fo, scheme, n0, levels):
    """Subdivided normals computed independently: each level pushes the previous
    normals through the scheme as if they were positions, then normalizes.

    Returns the positions too: refining level by level numbers the new
    vertices differently from one multi-level run, so callers match by position.
    """
    n = n0
    for _ in range(levels):
        step = subdivide(n, cv, fo, scheme=scheme, levels=1, use_limit_surface=False)
        p = subdivide(p, cv, fo, scheme=scheme, levels=1, use_limit_surface=False).positions
        n, cv, fo = unit(step.positions), step.corner_verts, step.face_offsets
    return p, n


def same_field(result, positions, normals):
    """result's subdivided normals equal (positions, normals) after matching vertices."""
    order = match_vertices(result.positions, positions)
    return np.allclose(result.subdivided_normals, normals[order], atol=1e-12)


@pytest.mark.parametrize("scheme, name", [("LOOP", "hand_lowres.obj"),
                                          ("BUTTERFLY", "hand_lowres.obj"),
                                          ("CATMULL_CLARK", "spot_control_mesh.obj")])
def test_linear_normals_are_normalized_stencil_sums_level_by_level(scheme, name):
    p, cv, fo = read_obj(name)
    n0 = vertex_normals(Topology(p.shape[0], cv, fo), p, "ANGLE")
    r = subdivide(p, cv, fo, scheme=scheme, levels=3, normal_level=0, use_limit_surface=False)
    assert same_field(r, *level_by_level(p, cv, fo, scheme, n0, 3))


def test_normal_level_1_starts_from_the_level_1_surface_normals():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    one = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=1, use_limit_surface=False)
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=3, normal_level=1,
                  use_limit_surface=False)
    expected = level_by_level(one.positions, one.corner_verts, one.face_offsets,
                              "CATMULL_CLARK", one.surface_normals, 2)
    assert same_field(r, *expected)


def test_normal_level_equal_to_levels_gives_the_surface_normals():
    r = subdivide(*icosahedron(), scheme="LOOP", levels=2, normal_level=2, use_limit_surface=False)
    assert np.allclose(r.normals, r.surface_normals)


def bumpy_icosahedron():
    """An icosahedron with every vertex moved radially: coarse and asymmetric."""
    p, cv, fo = icosahedron()
    scale = 1 + 0.6 * np.random.default_rng(7).random(12)
    return p * scale[:, None], cv, fo


def log_map(base, n):
    """Independent log map: direction of n in base's tangent plane, length = angle."""
    angle = np.arccos(np.clip(n @ base, -1, 1))
    t = n - (n @ base) * base
    s = np.linalg.norm(t)
    return np.zeros(3) if s < 1e-15 else angle * t / s


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_spherical_average_satisfies_the_buss_fillmore_fixed_point(scheme):
    once = subdivide(*bumpy_icosahedron(), scheme="LOOP", levels=1)  # coarse, asymmetric
    p, cv, fo = once.positions, once.corner_verts, once.face_offsets
    tol = 1e-10
    r = subdivide(p, cv, fo, scheme=scheme, levels=1, averaging="SPHERICAL",
                  spherical_tolerance=tol, spherical_iterations=200,
                  use_limit_surface=False)  # the level's own table
    assert r.warnings == []  # every mask's normals share a hemisphere
    n0 = vertex_normals(Topology(p.shape[0], cv, fo), p, "ANGLE")
    table = r.levels[0].stencil
    worst = 0.0
    for row in range(table.n_rows):
        m = r.subdivided_normals[row]
        s = sum(w * log_map(m, n0[c]) for c, w in table.row(row).items())
        worst = max(worst, np.linalg.norm(s))
    assert worst < 1e-8
    assert r.spherical_iterations > 1


def test_spherical_average_without_a_common_hemisphere_keeps_the_linear_one_and_says_so():
    # a sheet folded flat along edge (0, 1): the two triangles face opposite ways
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 1e-3]], float)
    cv, fo = np.array([0, 1, 2, 1, 0, 3]), np.array([0, 3, 6])
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1, averaging="SPHERICAL")
    assert any("kept the linear average" in w for w in r.warnings)
    assert subdivide(p, cv, fo, scheme="LOOP", levels=1).warnings == []  # LINEAR is defined
    assert np.all(np.isfinite(r.normals))
    assert np.allclose(np.linalg.norm(r.normals, axis=1), 1)


def test_normals_that_cancel_out_take_the_heaviest_mask_normal_and_say_so():
    # boundary edges (0, 1) and (1, 3) whose end normals point exactly opposite ways
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    cv, fo = np.array([0, 1, 2, 1, 3, 2]), np.array([0, 3, 6])
    n0 = np.array([[0, 0, 1], [0, 0, -1], [0, 0, 1], [0, 0, 1.0]])
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1, normal_weighting="CUSTOM",
                  base_normals=n0)
    assert any("2 subdivided normal(s) cancelled out" in w for w in r.warnings)
    assert np.allclose(np.linalg.norm(r.subdivided_normals, axis=1), 1)


def test_spherical_and_linear_averages_differ_on_a_coarse_mesh():
    lin = subdivide(*bumpy_icosahedron(), scheme="LOOP", levels=1)
    sph = subdivide(*bumpy_icosahedron(), scheme="LOOP", levels=1, averaging="SPHERICAL")
    gap = np.arccos(np.clip(np.sum(lin.subdivided_normals * sph.subdivided_normals, 1), -1, 1))
    assert gap.max() > 1e-3


def test_spherical_average_of_two_normals_is_the_geodesic_midpoint():
    # a two-triangle strip: the boundary edge point averages its two end normals 1/2, 1/2
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    cv, fo = np.array([0, 1, 2, 1, 3, 2]), np.array([0, 3, 6])
    n0 = unit(np.array([[0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 3.0]]))
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1, normal_weighting="CUSTOM",
                  base_normals=n0, averaging="SPHERICAL", spherical_tolerance=1e-12,
                  use_limit_surface=False)  # the level's own table
    new01 = 4  # edges are numbered in sorted order: (0, 1) first, after the 4 old vertices
    assert np.allclose(r.subdivided_normals[new01], unit(n0[0] + n0[1]), atol=1e-9)


def test_normals_are_unit_length_and_finite():
    for scheme, mesh in (("LOOP", icosahedron()), ("BUTTERFLY", triangle_grid(3, 3)),
                         ("CATMULL_CLARK", read_obj("mixedFaring.obj"))):
        r = subdivide(*mesh, scheme=scheme, levels=2, averaging="SPHERICAL")
        for n in (r.normals, r.subdivided_normals, r.surface_normals):
            assert np.all(np.isfinite(n))
            assert np.allclose(np.linalg.norm(n, axis=1), 1)


def test_blend_factor_0_gives_the_surface_normals():
    r = subdivide(*read_obj("spot_control_mesh.obj"), levels=2, blend_factor=0.0)
    assert np.allclose(r.normals, r.surface_normals)
    assert not np.allclose(r.subdivided_normals, r.surface_normals, atol=1e-3)


def test_blend_factor_1_with_all_gives_the_subdivided_normals():
    r = subdivide(*read_obj("spot_control_mesh.obj"), levels=2, blend_factor=1.0)
    assert np.allclose(r.normals, r.subdivided_normals)


def test_negative_blend_factor_extrapolates_away_from_the_subdivided_normals():
    r = subdivide(*read_obj("spot_control_mesh.obj"), levels=2, blend_factor=-1.0)
    expected = unit(2 * r.surface_normals - r.subdivided_normals)
    assert np.allclose(r.normals, expected)


def test_irregular_blend_weights_are_1_at_extraordinary_vertices_only():
    p, cv, fo = triangle_grid(6, 6)  # boundary corners have valence 2 or 3: irregular
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1, blend_source="IRREGULAR")
    b0 = r.blend_weights[: p.shape[0]]
    corners = [0, 6, 42, 48]
    assert np.all(b0[corners] == 1)
    assert b0[3 * 7 + 3] == 0 and b0[3] == 0  # interior valence 6, boundary valence 4


def test_irregular_blend_weights_include_catmull_clark_face_points_of_ngons():
    # a 4x4 quad grid whose top-right quad (18, 19, 24, 23) is cut to the triangle
    # (18, 19, 23): its corners keep regular valences (4 inside, 3 on the border),
    # so only the rule for non-quad face points can make its face point 1
    p, cv, fo = quad_grid(4, 4)
    cv = np.concatenate([cv[:-4], [18, 19, 23]])
    fo = np.append(fo[:-1], cv.size)
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=1, blend_source="IRREGULAR")
    assert r.blend_weights[[18, 19, 23]].tolist() == [0, 0, 0]
    face_point = r.positions.shape[0] - 16  # the face points are the last 16 vertices
    assert r.blend_weights[face_point + 15] == 1
    assert r.blend_weights[face_point + 5] == 0


def test_attribute_blend_weights_are_clamped_and_interpolated_linearly():
    p, cv, fo = triangle_grid(2, 1)
    w = np.array([2.0, 0, 0, 0, 0, -1])
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1, blend_source="ATTRIBUTE", blend_weights=w)
    assert r.blend_weights[0] == 1 and r.blend_weights[5] == 0
    new01 = 6  # edge (0, 1) is the first edge
    assert r.blend_weights[new01] == pytest.approx(0.5)


def test_custom_base_normals_are_carried_through():
    p, cv, fo = icosahedron()
    up = np.tile([0.0, 0.0, 1.0], (12, 1))
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2, normal_weighting="CUSTOM", base_normals=up)
    assert np.allclose(r.subdivided_normals, [0, 0, 1])


def test_custom_normals_need_normal_level_0():
    with pytest.raises(SubdivisionError, match="normal_level must be 0"):
        Settings(normal_weighting="CUSTOM", levels=2, normal_level=1)


def test_auto_weighting_with_base_normals_is_custom_weighting():
    p, cv, fo = icosahedron()
    authored = unit(p + np.array([0.3, -0.2, 0.5]))  # not the mesh's own normals
    auto = subdivide(p, cv, fo, scheme="LOOP", levels=2, normal_weighting="AUTO",
                     base_normals=authored)
    custom = subdivide(p, cv, fo, scheme="LOOP", levels=2, normal_weighting="CUSTOM",
                       base_normals=authored)
    assert np.array_equal(auto.normals, custom.normals)
    assert auto.settings.normal_weighting == "CUSTOM"


def test_auto_weighting_without_base_normals_is_angle_weighting():
    auto = subdivide(*read_obj("mixedFaring.obj"), levels=2, normal_weighting="AUTO")
    angle = subdivide(*read_obj("mixedFaring.obj"), levels=2, normal_weighting="ANGLE")
    assert np.array_equal(auto.normals, angle.normals)
    assert auto.settings.normal_weighting == "ANGLE"


def test_auto_weighting_above_normal_level_0_ignores_base_normals():
    p, cv, fo = icosahedron()
    up = np.tile([0.0, 0.0, 1.0], (12, 1))
    auto = subdivide(p, cv, fo, scheme="LOOP", levels=2, normal_level=1,
                     normal_weighting="AUTO", base_normals=up)
    angle = subdivide(p, cv, fo, scheme="LOOP", levels=2, normal_level=1)
    assert np.array_equal(auto.normals, angle.normals)


def test_corner_base_normals_average_per_vertex_like_vertex_base_normals():
    p, cv, fo = read_obj("mixedFaring.obj")
    rng = np.random.default_rng(5)
    corners = unit(p[cv] + rng.normal(0, 0.2, (len(cv), 3)))
    per_vertex = np.zeros_like(p)
    np.add.at(per_vertex, cv, corners)
    a = subdivide(p, cv, fo, levels=2, normal_weighting="CUSTOM", base_corner_normals=corners)
    b = subdivide(p, cv, fo, levels=2, normal_weighting="CUSTOM", base_normals=unit(per_vertex))
    assert np.allclose(a.subdivided_normals, b.subdivided_normals, atol=1e-12)


def test_corner_base_normals_that_cancel_at_a_vertex_give_unit_normals():
    # the two triangles' corners at vertices 1 and 2 point opposite ways: their sums cancel
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    cv, fo = np.array([0, 1, 2, 1, 3, 2]), np.array([0, 3, 6])
    corners = np.array([[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, -1], [0, 0, 1], [0, 0, -1.0]])
    r = subdivide(p, cv, fo, scheme="LOOP", levels=1, normal_weighting="CUSTOM",
                  base_corner_normals=corners, use_limit_surface=False)
    assert np.all(np.isfinite(r.normals))
    assert np.allclose(np.linalg.norm(r.normals, axis=1), 1)


def test_corner_base_normals_keep_each_side_of_a_sharp_edge():
    # a cube with every edge sharp and the file's normals those of its faces: every
    # subdivided corner normal is its coarse face's normal (flat-shaded, as the file)
    p, cv, fo = cube()
    faces = np.repeat(np.arange(6), 4)
    face_normal = unit(np.array([np.cross(p[cv[4 * f + 1]] - p[cv[4 * f]],
                                          p[cv[4 * f + 3]] - p[cv[4 * f]]) for f in range(6)]))
    edges = np.array([[cv[i], cv[i + 1 if (i + 1) % 4 else i - 3]] for i in range(24)])
    r = subdivide(p, cv, fo, levels=2, normal_weighting="CUSTOM", blend_factor=1.0,
                  base_corner_normals=face_normal[faces], sharp_edges=edges)
    origin = np.repeat(r.face_origin, np.diff(r.face_offsets))
    assert np.allclose(r.corner_normals, face_normal[origin], atol=1e-12)


def test_custom_normals_need_base_normals():
    with pytest.raises(SubdivisionError, match="base_normals are needed"):
        subdivide(*cube(), normal_weighting="CUSTOM")


def test_flat_geometry_stays_on_the_coarse_faces_while_normals_are_smooth():
    p, cv, fo = cube()
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=3, geometry="FLAT")
    assert np.allclose(np.abs(r.positions).max(axis=1), 1.0)
    # surface normals are the six face normals; subdivided ones vary smoothly
    # surface normals: 6 face, 12 edge and 8 corner directions
    assert np.unique(np.round(r.surface_normals, 9), axis=0).shape[0] == 26
    assert np.unique(np.round(r.normals, 6), axis=0).shape[0] > 100


def perturbed_icosahedron(seed):
    """An icosahedron with randomly moved vertices: (positions, corner_verts, Topology)."""
    positions, corner_verts, face_offsets = icosahedron()
    positions = positions + np.random.default_rng(seed).normal(scale=0.2, size=positions.shape)
    return positions, corner_verts, Topology(len(positions), corner_verts, face_offsets)


def test_triangle_corner_angles_equal_the_general_per_corner_angles():
    from ops_subdiv import normals
    positions, corner_verts, topo = perturbed_icosahedron(7)
    xyz = normals._columns(positions)
    area = normals._face_area_columns(topo, xyz)
    twice_area = 2.0 * np.sqrt(area[0] ** 2 + area[1] ** 2 + area[2] ** 2)
    fast = normals._triangle_angles(normals._triangle_edges(topo, xyz), twice_area)
    general = normals._corner_angle_columns(topo, xyz)
    np.testing.assert_allclose(fast, general, atol=1e-12)
    np.testing.assert_allclose(fast.reshape(-1, 3).sum(axis=1), np.pi, atol=1e-12)


def test_triangle_face_areas_equal_the_general_face_areas():
    from ops_subdiv import normals
    positions, corner_verts, topo = perturbed_icosahedron(8)
    xyz = normals._columns(positions)
    edges = normals._triangle_edges(topo, xyz)
    fast = [-0.5 * c for c in normals._cross(edges[0], edges[2])]
    q = corner_verts.reshape(-1, 3)
    by_hand = 0.5 * np.cross(positions[q[:, 1]] - positions[q[:, 0]],
                             positions[q[:, 2]] - positions[q[:, 0]])
    np.testing.assert_allclose(np.stack(fast, axis=1), by_hand, atol=1e-12)


def test_default_blend_leaves_surface_normals_until_asked_for():
    positions, corner_verts, face_offsets = icosahedron()
    r = subdivide(positions, corner_verts, face_offsets,
                  Settings(scheme="LOOP", levels=2, use_limit_surface=False))  # face normals
    assert r._surface is None
    np.testing.assert_array_equal(r.normals, r.subdivided_normals)
    topo = Topology(len(r.positions), r.corner_verts, r.face_offsets)
    np.testing.assert_allclose(r.surface_normals, vertex_normals(topo, r.positions), atol=1e-12)


def test_reblending_a_lazy_result_uses_its_surface_normals():
    positions, corner_verts, face_offsets = icosahedron()
    lazy = subdivide(positions, corner_verts, face_offsets, Settings(scheme="LOOP", levels=2))
    eager = subdivide(positions, corner_verts, face_offsets,
                      Settings(scheme="LOOP", levels=2, blend_factor=0.5))
    np.testing.assert_allclose(lazy.reblend(blend_factor=0.5).normals, eager.normals, atol=1e-12)
