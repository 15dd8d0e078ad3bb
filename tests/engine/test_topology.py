"""Refined levels derive their connectivity from the parent's; it must equal
what building the topology from scratch (by sorting) gives."""

import numpy as np
import pytest

from meshes import bowtie, fin, quad_grid, read_obj, repeated_corner, triangle_grid, triangulated
from ops_subdiv import Plan, Settings, loop
from ops_subdiv import catmull_clark
from ops_subdiv.topology import Topology

CASES = [(loop.refine, "hand_lowres.obj"), (loop.refine, None),
         (catmull_clark.refine, "mixedFaring.obj"), (catmull_clark.refine, "spot_control_mesh.obj")]


def coarse(name, refine):
    if name is not None:
        p, cv, fo = read_obj(name)
    else:
        p, cv, fo = triangle_grid(3, 2) if refine is loop.refine else quad_grid(3, 2)
    return Topology(p.shape[0], cv, fo)


@pytest.mark.parametrize("refine, name", CASES)
def test_derived_child_topology_equals_a_fresh_build(refine, name):
    topo = coarse(name, refine)
    for _ in range(2):
        level = refine(topo)
        derived = level.topology
        fresh = Topology(level.n_verts, level.corner_verts, level.face_offsets)
        # same edge set, and corner_edge names the right edge of every half-edge
        assert np.array_equal(np.unique(derived.edges, axis=0), fresh.edges)
        a, b = derived.corner_verts, derived.corner_verts[derived.corner_next]
        assert np.array_equal(derived.edges[derived.corner_edge],
                              np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1))
        # the two corners stored for each edge are its two half-edges
        ec = derived.edge_corners
        assert np.array_equal(derived.corner_edge[ec[:, 0]], np.arange(derived.n_edges))
        inner = ec[:, 1] >= 0
        assert np.array_equal(derived.corner_edge[ec[inner, 1]], np.flatnonzero(inner))
        assert np.array_equal(np.sort(np.concatenate([ec[:, 0], ec[inner, 1]])),
                              np.arange(derived.n_corners))
        for name_ in ("corner_next", "corner_prev", "corner_face", "face_offsets", "valence",
                      "vert_face_count", "boundary_vert"):
            assert np.array_equal(getattr(derived, name_), getattr(fresh, name_)), name_
        assert np.array_equal(np.sort(derived.edge_face_count), np.sort(fresh.edge_face_count))
        twin = derived.corner_twin
        has = twin >= 0
        assert np.array_equal(twin[twin[has]], np.flatnonzero(has))
        assert np.array_equal(derived.corner_verts[twin[has]], b[has])
        topo = derived


@pytest.mark.parametrize("refine, name", [(loop.refine, "hand_lowres.obj"),
                                          (catmull_clark.refine, "spot_quadrangulated.obj")])
def test_direct_corner_formulas_equal_the_corner_table(refine, name):
    p, cv, fo = read_obj(name)
    level = refine(Topology(p.shape[0], cv, fo))
    uv = np.random.default_rng(3).random((cv.size, 2))
    assert np.allclose(level.carry_corners(uv), level.corners.apply(uv), atol=1e-12)


@pytest.mark.parametrize("scheme, mesh", [("LOOP", "icosahedron"), ("CATMULL_CLARK", "cube")])
def test_uvs_without_seams_on_a_closed_mesh_follow_the_vertex_stencils(scheme, mesh):
    # one island, no boundary: 'PRESERVE_BOUNDARIES' smooths like the positions
    import meshes
    from ops_subdiv import subdivide
    p, cv, fo = getattr(meshes, mesh)()
    per_vertex = np.random.default_rng(5).random((p.shape[0], 2))
    r = subdivide(p, cv, fo, scheme=scheme, levels=2, use_limit_surface=False)
    got = r.interpolate_corners(per_vertex[cv], "PRESERVE_BOUNDARIES")
    expected = r.interpolate_vertices(per_vertex, "SUBDIVISION")[r.corner_verts]
    assert np.allclose(got, expected, atol=1e-12)


def test_loop_uv_seams_stay_linear():
    import meshes
    from ops_subdiv import subdivide
    p, cv, fo = meshes.triangle_grid(3, 3)
    uv = np.random.default_rng(6).random((cv.size, 2))  # every corner its own value: all seams
    r = subdivide(p, cv, fo, scheme="LOOP", levels=2)
    assert np.allclose(r.interpolate_corners(uv, "PRESERVE_BOUNDARIES"),
                       r.interpolate_corners(uv, "NONE"), atol=1e-12)


def test_face_corner_pairs_of_a_quad_mesh_match_the_general_rule():
    from ops_subdiv import refinement
    positions, corner_verts, face_offsets = quad_grid(3, 2)
    topo = Topology(len(positions), corner_verts, face_offsets)
    mixed = Topology(len(positions) + 1, np.concatenate([corner_verts, [1, 0, len(positions)]]),
                     np.concatenate([face_offsets, [face_offsets[-1] + 3]]))
    for first, skip_end in ((0, 0), (2, 0), (2, 1)):
        fast = refinement.face_corner_pairs(topo, first, skip_end)
        # the general rule, on the quads of a mesh that also has a triangle
        general = refinement.face_corner_pairs(mixed, first, skip_end)
        keep = general[0] < topo.n_corners
        for got, want in zip(fast, general):
            np.testing.assert_array_equal(got, want[keep])


@pytest.mark.parametrize("name, nonmanifold", [
    ("hexaSphere.obj", False), ("mixedFaring.obj", False), ("hand_lowres.obj", False),
    ("grid_holes.obj", True), ("nonmanifold_vertex.obj", True), ("nonmanifold_edge.obj", True)])
def test_the_clean_up_keeps_every_vertex_and_gives_the_topology_of_its_faces(name, nonmanifold):
    # Blender's modifier keeps non-manifold meshes connected: no vertex is copied
    # (the clean-up used to cut them into manifold pieces)
    from ops_subdiv.cleanup import clean
    p, cv, fo = read_obj(name)
    c = clean(len(p), cv, fo)
    assert c.vertex_origin is None and c.n_verts == len(p)
    assert np.array_equal(c.corner_verts, cv)
    assert c.topology.nonmanifold_vert.any() == nonmanifold
    fresh = Topology(c.n_verts, c.corner_verts, c.face_offsets)
    for name_ in ("edges", "corner_edge", "edge_corners", "corner_twin", "valence"):
        assert np.array_equal(getattr(c.topology, name_), getattr(fresh, name_))


@pytest.mark.parametrize("mesh, scheme", [
    (lambda: read_obj("hand_lowres.obj"), "LOOP"),         # open: boundary edges
    (lambda: read_obj("grid_holes.obj"), "CATMULL_CLARK"),
    (lambda: read_obj("nonmanifold_edge.obj"), "CATMULL_CLARK"),
    (lambda: read_obj("nonoriented_edge.obj"), "CATMULL_CLARK"),
    (lambda: triangulated(*read_obj("nonmanifold_edge.obj")), "LOOP"),
    (fin, "CATMULL_CLARK"), (lambda: triangulated(*fin()), "LOOP"),
    (lambda: triangulated(*bowtie()), "LOOP"), (repeated_corner, "CATMULL_CLARK")])
def test_a_refined_level_knows_its_boundary_edges_without_walking_its_corners(mesh, scheme):
    # a split level's twin-less edges come from its parent's (each half of a parent edge
    # without a twin, never an inner edge); they are those its edge corners give
    p, cv, fo = mesh()
    plan = Plan(p.shape[0], cv, fo, Settings(scheme=scheme, levels=2, use_limit_surface=False))
    finest = plan.levels[-1].topology
    cheap = finest.boundary_edge
    assert "edge_corners" not in vars(finest)  # not walked for it (no level refines it)
    for level in plan.levels:
        topo = level.topology
        assert np.array_equal(topo.boundary_edge, topo.edge_corners[:, 1] < 0)
    assert cheap.any()


@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP", "BUTTERFLY"])
def test_the_finest_level_is_kept_in_blenders_int32_with_the_same_indices(scheme):
    p, cv, fo = read_obj("hand_lowres.obj")
    plan = Plan(p.shape[0], cv, fo, Settings(scheme=scheme, levels=2))
    final = plan.final
    arrays = (final.corner_verts, final.face_offsets, final.edges, final.corner_edge)
    assert all(a.dtype == np.int32 for a in arrays)
    # the same connectivity as refining the same levels by hand (int64 throughout)
    topo = plan.base
    for level in plan.levels:
        topo = (catmull_clark.refine if scheme == "CATMULL_CLARK" else loop.refine)(topo).topology
    assert np.array_equal(final.corner_verts, topo.corner_verts)
    assert np.array_equal(final.edges, topo.edges)
    assert np.array_equal(final.corner_edge, topo.corner_edge)
    assert np.array_equal(final.face_offsets, topo.face_offsets)


@pytest.mark.parametrize("refine, name", CASES)
def test_every_levels_counts_are_int32(refine, name):
    # valences and face counts take half an index's bytes at every level (the derived
    # ones equal a fresh build's: test_derived_child_topology_equals_a_fresh_build)
    topo = coarse(name, refine)
    for _ in range(3):
        for counts in (topo.valence, topo.vert_face_count, topo.edge_face_count):
            assert counts.dtype == np.int32
        topo = refine(topo).topology


@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP", "BUTTERFLY"])
def test_every_refined_level_and_what_it_derives_is_int32(scheme):
    # half an index's bytes at every level, not only the finest (the indices equal a fresh
    # build's: test_derived_child_topology_equals_a_fresh_build)
    p, cv, fo = read_obj("hand_lowres.obj")
    plan = Plan(p.shape[0], cv, fo, Settings(scheme=scheme, levels=3))
    assert plan.face_origin.dtype == np.int32
    for level in plan.levels:
        topo = level.topology
        for name in ("corner_verts", "face_offsets", "edges", "corner_edge", "edge_corners",
                     "corner_twin", "corner_next", "corner_prev", "corner_face"):
            assert getattr(topo, name).dtype == np.int32, name
        # the triangle split numbers a face's children in a row and keeps no array
        assert (level.face_parent is None if level.split == "TRIANGLES"
                else level.face_parent.dtype == np.int32)
