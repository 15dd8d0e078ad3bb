"""Meshes that are not clean manifolds, subdivided as Blender's modifier and OpenSubdiv do.

OpenSubdiv's rules (``Far::TopologyRefinerFactory``): a non-manifold edge (three
or more faces, two faces of opposite winding, used twice by one face, degenerate)
is an infinitely sharp crease; a non-manifold vertex is a corner, except inside a
chain of non-manifold edges shared by three or more sheets, where it follows the
crease.  Nothing is cut: every scheme gives one vertex per input vertex, edge
(and face), so the result is connected wherever the input is.  Loop and
Catmull-Clark are checked against OpenSubdiv's own refiner
(``tests/oracle/opensubdiv.py``); Catmull-Clark against Blender's modifier in
``tests/blender/test_modifier_parity.py``.
"""

import numpy as np
import pytest

from meshes import (back_to_back, bowtie, components, creased_grid, fin, flat, flower,
                    match_points, quad_grid, read_obj, repeated_corner, triangulated)
from oracle.opensubdiv import run_oracle
from ops_subdiv import Topology
from ops_subdiv import subdivide as engine_subdivide
from ops_subdiv.cleanup import clean
from ops_subdiv.creases import nonmanifold_corners

SCHEMES = ["LOOP", "BUTTERFLY", "CATMULL_CLARK"]


def subdivide(*args, **settings):
    """The refined (not limit) surface, which Blender's modifier with
    ``use_limit_surface=False`` and OpenSubdiv's uniform refinement give."""
    return engine_subdivide(*args, use_limit_surface=False, **settings)


def chain_fin(sheets=3, flip=False):
    """``sheets`` strips of two quads along the chain 0-1-2 (on the z axis), all
    running the same way along it (``flip``: every other one the other way)."""
    p = [[0, 0, 0], [0, 0, 1], [0, 0, 2]]
    faces = []
    for k in range(sheets):
        a = 2 * np.pi * k / sheets + 0.3
        x, y = np.cos(a), np.sin(a)
        b = len(p)
        p += [[x, y, 0], [x, y, 1.2], [x, y, 2]]
        quads = [[0, b, b + 1, 1], [1, b + 1, b + 2, 2]]
        if flip and k % 2:
            quads = [q[::-1] for q in quads]
        faces += quads
    return (np.array(p, dtype=float), *flat(faces))


def double_cone_bowtie():
    """Two closed triangle cones (octahedron halves closed by a cap) touching at vertex 0:
    no boundary and no non-manifold edge, only a vertex with two closed fans."""
    p = [[0, 0, 0]]
    faces = []
    for side in (1, -1):
        ring = len(p)
        p += [[np.cos(t), np.sin(t), side] for t in 2 * np.pi * np.arange(5) / 5]
        tip = len(p)
        p.append([0, 0, 2 * side])
        for i in range(5):
            a, b = ring + i, ring + (i + 1) % 5
            faces += [[0, a, b], [tip, b, a]] if side == 1 else [[0, b, a], [tip, a, b]]
    return (np.array(p, dtype=float), *flat(faces))


QUAD_CASES = {
    "bowtie": bowtie,
    "flower": flower,
    "fin": fin,
    "two sheets of opposite winding": lambda: chain_fin(2),
    "chain fin": chain_fin,
    "back to back": back_to_back,
    "repeated corner": repeated_corner,
    "nonmanifold_edge.obj": lambda: read_obj("nonmanifold_edge.obj"),
    "nonmanifold_vertex.obj": lambda: read_obj("nonmanifold_vertex.obj"),
    "nonoriented_edge.obj": lambda: read_obj("nonoriented_edge.obj"),
    "grid_holes.obj": lambda: read_obj("grid_holes.obj"),
}
TRIANGLE_CASES = {name: (lambda make=make: triangulated(*make())) for name, make in QUAD_CASES.items()}
TRIANGLE_CASES["double cone bowtie"] = double_cone_bowtie


def case(scheme, name):
    cases = QUAD_CASES if scheme == "CATMULL_CLARK" else TRIANGLE_CASES
    return cases[name]()


def scheme_cases(schemes, names=None):
    """(scheme, name) pairs: every case a scheme takes (the triangle-only ones not
    for Catmull-Clark)."""
    return [(scheme, name) for scheme in schemes
            for name in (names or (QUAD_CASES if scheme == "CATMULL_CLARK" else TRIANGLE_CASES))
            if scheme != "CATMULL_CLARK" or name in QUAD_CASES]


# --- counts and connection ------------------------------------------------------------

@pytest.mark.parametrize("scheme, name", scheme_cases(SCHEMES))
def test_every_vertex_edge_and_face_gives_one_vertex_and_the_result_stays_connected(scheme, name):
    p, cv, fo = case(scheme, name)
    for levels in (1, 2):
        r = subdivide(p, cv, fo, scheme=scheme, levels=levels)
        topo = r.plan.base
        for level in r.levels:
            extra = topo.n_faces if scheme == "CATMULL_CLARK" else 0
            assert level.n_verts == topo.n_verts + topo.n_edges + extra
            topo = level.topology
        assert r.positions.shape[0] == topo.n_verts
        assert components(len(r.positions), r.corner_verts, r.face_offsets) == \
            components(len(p), cv, fo)
        assert np.all(np.isfinite(r.positions)) and np.all(np.isfinite(r.normals))


@pytest.mark.parametrize("scheme, name", scheme_cases(SCHEMES))
def test_affine_maps_commute_with_subdivision_here_too(scheme, name):
    # every row of every table sums to 1 (Butterfly's two-face fans of back-to-back
    # faces included, which take no K-stencil)
    p, cv, fo = case(scheme, name)
    a = np.array([[1.0, 0.2, 0.0], [0.0, 0.9, 0.3], [0.1, 0.0, 1.2]])
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    moved = subdivide(p @ a.T + [1.0, -2.0, 0.5], cv, fo, scheme=scheme, levels=2)
    assert np.allclose(moved.positions, r.positions @ a.T + [1.0, -2.0, 0.5], atol=1e-12)


CORNERS = {"bowtie": [2], "flower": [0], "fin": [0, 1], "two sheets of opposite winding": [0, 1],
           "double cone bowtie": [0]}


@pytest.mark.parametrize("boundary_smooth", ["ALL", "PRESERVE_CORNERS"])
@pytest.mark.parametrize("scheme, name", scheme_cases(SCHEMES, list(CORNERS)))
def test_a_non_manifold_vertex_stays_in_place_like_a_corner(scheme, boundary_smooth, name):
    vertex = CORNERS[name]
    p, cv, fo = case(scheme, name)
    r = subdivide(p, cv, fo, scheme=scheme, levels=3, boundary_smooth=boundary_smooth)
    assert np.array_equal(r.positions[vertex], p[vertex])  # old vertices keep their index


@pytest.mark.parametrize("scheme", ["LOOP", "CATMULL_CLARK"])
def test_inside_a_chain_shared_by_three_sheets_a_vertex_follows_the_crease(scheme):
    p, cv, fo = chain_fin(3)
    if scheme == "LOOP":
        p, cv, fo = triangulated(p, cv, fo)
    r = subdivide(p, cv, fo, scheme=scheme, levels=1)
    assert np.allclose(r.positions[1], 0.75 * p[1] + 0.125 * (p[0] + p[2]), atol=1e-15)
    topo = clean(len(p), cv, fo).topology
    assert topo.nonmanifold_vert[:3].all() and list(np.flatnonzero(nonmanifold_corners(topo)[:3])) \
        == [0, 2]


def test_two_sheets_of_opposite_winding_along_a_chain_make_its_vertices_corners():
    # OpenSubdiv: as many faces as edges at the middle vertex, so it is sharpened
    p, cv, fo = chain_fin(2)
    r = subdivide(p, cv, fo, levels=2)
    assert np.array_equal(r.positions[:3], p[:3])
    assert any("2 edge(s) between faces of opposite winding" in w for w in r.warnings)


def test_a_non_manifold_edge_point_is_the_midpoint_shared_by_its_faces():
    p, cv, fo = fin(4)
    r = subdivide(p, cv, fo, levels=1)
    mid = 0.5 * (p[0] + p[1])
    assert np.sum(np.linalg.norm(r.positions - mid, axis=1) < 1e-15) == 1
    assert any("1 edge(s) shared by more than two faces" in w for w in r.warnings)


def test_back_to_back_faces_make_a_closed_two_sided_sheet():
    p, cv, fo = back_to_back()
    r = subdivide(p, cv, fo, levels=1)
    assert r.n_faces == 8 and r.positions.shape[0] == 4 + 4 + 2
    assert r.plan.base.boundary_edge.sum() == 0  # closed: every edge has its twin
    assert any("1 duplicate face(s) (faces 1)" in w for w in r.warnings)


def test_a_repeated_corner_is_a_degenerate_edge_kept_apart_at_every_level():
    p, cv, fo = repeated_corner()
    r = subdivide(p, cv, fo, levels=2)
    base = r.plan.base
    assert base.n_edges == 10 and [5, 5] in base.edges.tolist()
    assert r.n_faces == 12 * 4
    # the degenerate edge's point and its two halves' points all sit on vertex 5
    assert np.sum(np.linalg.norm(r.positions - p[5], axis=1) < 1e-12) == 1 + 1 + 2
    assert any("1 face(s) use a vertex more than once (faces 2)" in w for w in r.warnings)


# --- the refined levels' own connectivity --------------------------------------------

@pytest.mark.parametrize("scheme", ["LOOP", "CATMULL_CLARK"])
@pytest.mark.parametrize("name", ["bowtie", "flower", "fin", "two sheets of opposite winding",
                                  "chain fin", "back to back", "nonmanifold_edge.obj",
                                  "grid_holes.obj"])
def test_a_refined_non_manifold_level_derives_what_a_fresh_build_finds(scheme, name):
    p, cv, fo = case(scheme, name)
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    for level in r.levels:
        fine = level.topology
        ref = Topology(fine.n_verts, fine.corner_verts, fine.face_offsets)
        key = fine.edges[:, 0] * fine.n_verts + fine.edges[:, 1]
        ref_key = ref.edges[:, 0] * ref.n_verts + ref.edges[:, 1]
        order, ref_order = np.argsort(key), np.argsort(ref_key)
        assert np.array_equal(key[order], ref_key[ref_order])
        for name_ in ("boundary_edge", "nonmanifold_edge", "edge_face_count"):
            assert np.array_equal(getattr(fine, name_)[order], getattr(ref, name_)[ref_order]), name_
        for name_ in ("valence", "vert_face_count", "boundary_vert", "corner_twin",
                      "nonmanifold_vert"):
            assert np.array_equal(getattr(fine, name_), getattr(ref, name_)), name_


# --- the normals: one field -----------------------------------------------------------

@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("sharp", [False, True])
def test_a_kept_together_vertex_has_one_normal(scheme, sharp):
    p, cv, fo = case(scheme, "flower")
    # a sharp edge away from the shared vertex (0) leaves it one normal
    edges = np.array([[1, 2]]) if sharp else None
    r = subdivide(p, cv, fo, scheme=scheme, levels=2, sharp_edges=edges)
    at = r.corner_verts == 0
    normals = r.corner_normals[at]
    assert np.allclose(normals, normals[0], atol=1e-12)
    assert np.allclose(r.normals[0], normals[0], atol=1e-12)


# --- against OpenSubdiv's refiner -----------------------------------------------------

def creases_of(p, cv, fo):
    """Some creases on any mesh: every third edge 2.5, every fourth vertex 1.5."""
    nxt = np.arange(1, cv.size + 1)
    nxt[fo[1:] - 1] = fo[:-1]
    edges = np.unique(np.sort(np.stack([cv, cv[nxt]], axis=1), axis=1), axis=0)
    edges = edges[edges[:, 0] != edges[:, 1]][::3]
    used = np.unique(cv)
    corners = used[::4]
    vertex = np.zeros(len(p))
    vertex[corners] = 1.5
    return edges, np.full(len(edges), 2.5), vertex, corners


@pytest.mark.parametrize("creased", [False, True])
@pytest.mark.parametrize("scheme, name", scheme_cases(["LOOP", "CATMULL_CLARK"]))
def test_positions_equal_opensubdiv_s_refinement(scheme, name, creased):
    p, cv, fo = case(scheme, name)
    kw, oracle_kw = {}, {}
    if creased:
        edges, sharpness, vertex, corners = creases_of(p, cv, fo)
        kw["creases"] = (edges, sharpness, vertex)
        oracle_kw = dict(creases=(edges, sharpness), corners=(corners, vertex[corners]))
        if scheme == "CATMULL_CLARK":
            # Blender's two-edge rule (the engine follows Blender's modifier) is no
            # rule of OpenSubdiv's: give the oracle the vertex sharpness it adds
            topo = clean(len(p), cv, fo).topology
            hit = topo.find_edges(edges)
            es = np.where(hit >= 0, sharpness[np.maximum(hit, 0)], 0.0)
            smaller = np.full(len(p), np.inf)
            np.minimum.at(smaller, topo.edges.ravel(), np.repeat(es, 2))
            two = (topo.valence == 2) & (vertex < 10)
            vertex = vertex.copy()
            vertex[two] = np.minimum(vertex[two] + smaller[two], 10.0)
            sharp_verts = np.flatnonzero(vertex)
            oracle_kw["corners"] = (sharp_verts, vertex[sharp_verts])
    diag = np.linalg.norm(np.ptp(p, axis=0))
    for boundary_smooth in (["ALL", "PRESERVE_CORNERS"] if scheme == "CATMULL_CLARK" else ["ALL"]):
        for levels in (1, 2, 3):
            ours = subdivide(p, cv, fo, scheme=scheme, levels=levels,
                             boundary_smooth=boundary_smooth, **kw).positions
            theirs = run_oracle(p, cv, fo, scheme, levels, boundary_smooth, **oracle_kw)["refined"]
            if name == "repeated corner" and scheme == "LOOP":
                # the triangle (4, 5, 5) runs 4-5 and 5-4: OpenSubdiv gives an edge used
                # twice by one face a second instance, Blender's mesh (and ours) one edge
                # per vertex pair: the same points, OpenSubdiv's repeated ones aside
                theirs = np.unique(np.round(theirs / diag, 12), axis=0) * diag
                ours = np.unique(np.round(ours / diag, 12), axis=0) * diag
            assert match_points(ours, theirs, 1e-9 * diag) <= 1e-9 * diag


@pytest.mark.parametrize("name", list(QUAD_CASES))
def test_butterfly_keeps_every_old_vertex_and_stays_connected(name):
    p, cv, fo = triangulated(*QUAD_CASES[name]())
    r = subdivide(p, cv, fo, scheme="BUTTERFLY", levels=2)
    assert np.array_equal(r.positions[:len(p)], p)
    assert components(len(r.positions), r.corner_verts, r.face_offsets) == components(len(p), cv, fo)


def test_butterfly_on_two_closed_fans_at_one_vertex_gives_no_error():
    # the apex is no extraordinary vertex with one ring: its edges use the 8-point rule
    p, cv, fo = double_cone_bowtie()
    r = subdivide(p, cv, fo, scheme="BUTTERFLY", levels=2)
    assert any("1 vertex(es) where it is not manifold kept in place as corners (vertices 0)" in w
               for w in r.warnings)
    assert np.all(np.isfinite(r.positions))


# --- creases on a vertex with two edges (Blender's rule) ------------------------------

def test_creased_border_corners_stay_in_catmull_clark_as_in_blender():
    p, cv, fo, border = creased_grid()
    for levels in (1, 2):
        r = subdivide(p, cv, fo, levels=levels,
                      creases=(border, np.full(len(border), 10.0), None))
        assert np.array_equal(r.positions[[0, 2, 6, 8]], p[[0, 2, 6, 8]])
    # the smaller of the two edges' sharpness: 0.5 on one border edge gives a
    # semi-sharp corner that moves a little
    soft = np.where(np.all(border == [0, 1], axis=1), 0.5, 10.0)
    r = subdivide(p, cv, fo, levels=1, creases=(border, soft, None))
    assert 0 < np.linalg.norm(r.positions[0] - p[0]) < np.linalg.norm(
        subdivide(p, cv, fo, levels=1).positions[0] - p[0])


def test_the_two_edge_rule_leaves_loop_as_opensubdiv_has_it():
    p, cv, fo, border = creased_grid()
    tp, tcv, tfo = triangulated(p, cv, fo)
    sharpness = np.full(len(border), 10.0)
    ours = subdivide(tp, tcv, tfo, scheme="LOOP", levels=2,
                     creases=(border, sharpness, None)).positions
    theirs = run_oracle(tp, tcv, tfo, "LOOP", 2, creases=(border, sharpness))["refined"]
    diag = np.linalg.norm(np.ptp(p, axis=0))
    assert match_points(ours, theirs, 1e-9 * diag) <= 1e-9 * diag


def test_a_plain_quad_grid_is_untouched_by_the_non_manifold_rules():
    p, cv, fo = quad_grid(3, 2)
    c = clean(len(p), cv, fo)
    assert c.warnings == [] and not c.topology.nonmanifold_vert.any()
    assert not c.topology.nonmanifold_edge.any()
