"""Positions on the limit surface and exact limit normals (ops_subdiv/limit.py).

Independent references only: hand-computed limit masks (the regular
Catmull-Clark mask 1/36 [1 4 1; 4 16 4; 1 4 1], Loop's thesis), the uniform
bicubic B-spline of a regular grid, invariants (a plane stays planar, a deeper
refinement converges to the limit), and OpenSubdiv's own evaluation
(``Far::PrimvarRefiner::Limit``: positions and the two tangents) through the
oracle of ``tests/oracle``, which fails with what to run when it is missing.
"""

import numpy as np
import pytest

from meshes import (bowtie, cube, fin, flower, icosahedron, octahedron, quad_grid, read_obj,
                    triangle_grid, triangulated, vertex_mask)
from oracle.opensubdiv import OracleMissing, match, run_oracle
from ops_subdiv import Plan, Settings, evaluate, subdivide
from ops_subdiv.limit import smooth_tangent_weights
from ops_subdiv.normals import linear_average, vertex_normals
from ops_subdiv.topology import Topology


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angles(a, b):
    """Degrees between rows of vectors (exact near 0, unlike an arccos)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1),
                                 np.sum(a * b, axis=-1)))


def limit_mask(mesh, vertex, scheme="CATMULL_CLARK", levels=1, **kw):
    """The limit of refined vertex ``vertex`` as weights of the coarse vertices.

    Old vertices keep their index through refinement, so pushing the unit
    vectors through subdivision gives the composed mask of refinement and limit.
    """
    return vertex_mask(mesh, vertex, scheme=scheme, levels=levels, **kw)


def limit_table(mesh, scheme, levels=1, **kw):
    r = subdivide(*mesh, scheme=scheme, levels=levels, **kw)
    return r, r.plan.limit_stencils().position


# --- hand-computed masks -------------------------------------------------------------

def test_the_regular_catmull_clark_limit_mask_is_one_36th_of_1_4_1_4_16_4_1_4_1():
    r, table = limit_table(quad_grid(4, 4), "CATMULL_CLARK")
    v = 2 * 5 + 2  # the middle vertex of the coarse grid, still regular after a level
    row = table.row(v)
    ring = {c: w for c, w in row.items() if c != v}
    assert row[v] == pytest.approx(16 / 36)
    edge_neighbours = {int(x) for e in r.edges if v in e for x in e if x != v}
    assert {c: round(w * 36, 12) for c, w in ring.items()} == {
        **{c: 4.0 for c in edge_neighbours}, **{c: 1.0 for c in ring if c not in edge_neighbours}}
    assert len(ring) == 8


@pytest.mark.parametrize("n", [3, 5, 6])
def test_catmull_clark_limit_mask_of_valence_n(n):
    # a closed mesh whose vertex 0 has valence n: a cone of n quads on a ring
    p, cv, fo = fan_of_quads(n)
    r, table = limit_table((p, cv, fo), "CATMULL_CLARK")
    row = table.row(0)
    assert row[0] == pytest.approx(n / (n + 5))
    edges = {int(x) for e in r.edges if 0 in e for x in e if x != 0}
    for c, w in row.items():
        if c != 0:
            assert w == pytest.approx((4.0 if c in edges else 1.0) / (n * (n + 5)))
    assert sum(row.values()) == pytest.approx(1.0)


def fan_of_quads(n):
    """Quads around vertex 0 of valence n (a disk: vertex 0 inside), as a cone."""
    ring = [(np.cos(2 * np.pi * k / n), np.sin(2 * np.pi * k / n)) for k in range(n)]
    p = [(0.0, 0.0, 0.5)]
    for k in range(n):
        p.append((*ring[k], 0.0))
        mid = (np.array(ring[k]) + np.array(ring[(k + 1) % n])) * 0.8
        p.append((*mid, -0.3))
    faces = [[0, 1 + 2 * k, 2 + 2 * k, 1 + 2 * ((k + 1) % n)] for k in range(n)]
    from meshes import flat
    return (np.array(p), *flat(faces))


def loop_beta(n):
    return (5 / 8 - (3 / 8 + np.cos(2 * np.pi / n) / 4) ** 2) / n


@pytest.mark.parametrize("mesh, vertex, n", [(icosahedron(), 0, 5), (triangle_grid(4, 4), 12, 6)])
def test_loop_limit_mask_is_loops_thesis(mesh, vertex, n):
    # Loop 1987: v moves to (1 - n chi) v + chi * sum of neighbours, chi = 1 / (n + 3 / (8 beta))
    r, table = limit_table(mesh, "LOOP")
    chi = 1.0 / (n + 3.0 / (8.0 * loop_beta(n)))
    row = table.row(vertex)
    assert row[vertex] == pytest.approx(1 - n * chi)
    assert sorted(w for c, w in row.items() if c != vertex) == pytest.approx([chi] * n)
    if n == 6:
        assert chi == pytest.approx(1 / 12)


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", quad_grid(3, 3)),
                                          ("LOOP", triangle_grid(3, 3))])
def test_a_boundary_vertex_takes_the_curve_limit_1_6_2_3_1_6(scheme, mesh):
    r, table = limit_table(mesh, scheme)
    topo = r.plan.final
    v = 1  # on the bottom boundary of the coarse grid
    row = table.row(v)
    along = {int(x) for e in topo.edges[topo.boundary_edge] if v in e for x in e if x != v}
    assert row == pytest.approx({v: 2 / 3, **{c: 1 / 6 for c in along}})


def test_preserve_corners_keeps_a_corner_and_all_smooths_it_as_a_curve():
    kept = limit_table(quad_grid(2, 2), "CATMULL_CLARK", boundary_smooth="PRESERVE_CORNERS")[1]
    assert kept.row(0) == {0: 1.0}
    smoothed = limit_table(quad_grid(2, 2), "CATMULL_CLARK")[1].row(0)
    assert smoothed[0] == pytest.approx(2 / 3) and len(smoothed) == 3


def test_an_infinitely_sharp_crease_takes_the_curve_limit_and_a_corner_stays():
    p, cv, fo = quad_grid(4, 4)
    crease = [(2 * 5 + i, 2 * 5 + i + 1) for i in range(4)]  # the middle row
    vertex = np.zeros(p.shape[0])
    vertex[7] = 10.0
    r, table = limit_table((p, cv, fo), "CATMULL_CLARK",
                           creases=(crease, np.full(4, 10.0), vertex))
    at = {tuple(q): i for i, q in enumerate(r.refined_positions[:, :2].tolist())}
    left, right = at[(1.5, 2.0)], at[(2.5, 2.0)]  # the crease's edge points beside vertex 12
    assert table.row(12) == pytest.approx({12: 2 / 3, left: 1 / 6, right: 1 / 6})
    assert table.row(7) == {7: 1.0}


def test_a_semi_sharp_crease_gone_by_the_finest_level_takes_the_smooth_mask():
    p, cv, fo = quad_grid(4, 4)
    crease = [(2 * 5 + i, 2 * 5 + i + 1) for i in range(4)]
    r, table = limit_table((p, cv, fo), "CATMULL_CLARK", levels=2,
                           creases=(crease, np.full(4, 1.5), None))
    assert table.row(12)[12] == pytest.approx(4 / 9)  # the regular smooth mask
    assert r.plan.limit_stencils().refined_on[0].size == 0


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", read_obj("spot_control_mesh.obj")),
                                          ("CATMULL_CLARK", quad_grid(5, 4)),
                                          ("LOOP", icosahedron()),
                                          ("LOOP", triangle_grid(4, 4))])
@pytest.mark.parametrize("sharpness", [[2.5, 1.25, 10.0], [10.0], [3.5, 0.5]])
def test_a_vertex_s_limit_does_not_depend_on_the_level_it_is_found_from(scheme, mesh, sharpness):
    # semi-sharp creases not gone by level 1 and darts (one infinitely sharp edge)
    # are refined on to their limit: the level-1 vertices' limit points and normals
    # equal those of the same vertices found from level 3, where most are settled
    p, cv, fo = mesh
    p = np.array(p, dtype=float)
    if np.ptp(p[:, 2]) == 0:
        p[:, 2] = np.sin(p[:, 0]) * np.cos(0.7 * p[:, 1])
    creases, _ = crease_input(p, cv, fo, 3, sharpness, corner_every=11)
    one = subdivide(p, cv, fo, scheme=scheme, levels=1, creases=creases, blend_factor=0.0)
    three = subdivide(p, cv, fo, scheme=scheme, levels=3, creases=creases, blend_factor=0.0)
    n = one.positions.shape[0]
    assert one.plan.limit_stencils().refined_on[0].size > 0
    size = np.ptp(p, axis=0).max()
    assert np.abs(three.positions[:n] - one.positions).max() / size < 1e-12
    interior = ~one.plan.final.boundary_vert & (one.plan.limit_stencils().tangent_rule == 0)
    assert angles(three.surface_normals[:n], one.surface_normals)[interior].max() < 1e-8


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", cube()), ("LOOP", icosahedron()),
                                          ("LOOP", octahedron())])
def test_a_dart_s_tangent_plane_holds_its_neighbours_limit_points(scheme, mesh):
    # an independent look at the eigenvector tangents of darts: the limit points of
    # a dart's neighbours at deeper levels approach its tangent plane
    p, cv, fo = mesh
    creases, _ = crease_input(p, cv, fo, 3, [10.0])
    r = subdivide(p, cv, fo, scheme=scheme, levels=1, creases=creases, blend_factor=0.0)
    limit = r.plan.limit_stencils()
    verts = limit.refined_on[0]
    darts = verts[limit.rule[verts] == 0]
    assert darts.size >= 2
    worst = []
    for levels in (3, 5, 7):
        deep = subdivide(p, cv, fo, scheme=scheme, levels=levels, creases=creases)
        topo = deep.plan.final
        off = []
        for v in darts:
            e = topo.edges[(topo.edges == v).any(axis=1)]
            d = deep.positions[np.where(e[:, 0] == v, e[:, 1], e[:, 0])] - r.positions[v]
            off.append(np.degrees(np.arcsin(np.abs(d @ r.surface_normals[v])
                                            / np.linalg.norm(d, axis=1))).max())
        worst.append(max(off))
    assert worst[1] < 0.6 * worst[0] and worst[2] < 0.6 * worst[1] and worst[2] < 0.5


# --- invariants -----------------------------------------------------------------------

@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", quad_grid(4, 3)),
                                          ("LOOP", triangle_grid(4, 3)),
                                          ("CATMULL_CLARK", read_obj("catmark_fvar_bound1.obj"))])
@pytest.mark.parametrize("boundary_smooth", ["ALL", "PRESERVE_CORNERS"])
@pytest.mark.parametrize("creased", [False, True])
def test_a_plane_stays_planar_with_its_own_normal(scheme, mesh, boundary_smooth, creased):
    p, cv, fo = mesh
    p = np.array(p, dtype=float)
    rng = np.random.default_rng(3)
    shortest = np.linalg.norm(p[cv] - p[np.roll(cv, 1)], axis=1).min()
    p[:, :2] += 0.1 * shortest * rng.standard_normal((p.shape[0], 2))  # irregular, unfolded
    p[:, 2] = 0.0
    rotation = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    if np.linalg.det(rotation) < 0:
        rotation[:, 0] *= -1
    q = p @ rotation.T
    normal = rotation[:, 2]
    creases = None
    if creased:
        pairs = np.stack([cv[fo[:-1]], cv[fo[:-1] + 1]], axis=1)[::3]
        creases = (pairs, np.linspace(0.5, 10.0, len(pairs)), None)
    r = subdivide(q, cv, fo, scheme=scheme, levels=2, boundary_smooth=boundary_smooth,
                  creases=creases, blend_factor=0.0)
    assert np.abs((r.positions - q[0]) @ normal).max() < 1e-12
    assert angles(r.surface_normals, normal).max() < 1e-6
    assert angles(r.normals, normal).max() < 1e-6


def bspline_surface(control, u, v):
    """A uniform bicubic B-spline patch of a 4 x 4 grid of control points (rows j, columns i)
    at (u, v) in [0, 1]^2, its position and its two partial derivatives."""
    def basis(t):
        return np.array([(1 - t) ** 3, 3 * t ** 3 - 6 * t ** 2 + 4, -3 * t ** 3 + 3 * t ** 2 + 3 * t + 1,
                         t ** 3]) / 6

    def derivative(t):
        return np.array([-3 * (1 - t) ** 2, 9 * t ** 2 - 12 * t, -9 * t ** 2 + 6 * t + 3,
                         3 * t ** 2]) / 6
    bu, bv, du, dv = basis(u), basis(v), derivative(u), derivative(v)
    point = np.einsum("j,i,jik->k", bv, bu, control)
    return point, np.einsum("j,i,jik->k", bv, du, control), np.einsum("j,i,jik->k", dv, bu, control)


def test_a_regular_grid_s_limit_is_its_bicubic_b_spline():
    # vertex (i, j) of a regular grid, two rings from the border, is the
    # B-spline patch of control points i-1..i+2, j-1..j+2 at its corner (0, 0)
    nx = ny = 6
    p, cv, fo = quad_grid(nx, ny)
    p[:, 2] = np.random.default_rng(11).random(p.shape[0])  # a bumpy height field
    r = subdivide(p, cv, fo, levels=2, blend_factor=0.0)
    grid = p.reshape(ny + 1, nx + 1, 3)
    for i, j in [(2, 2), (3, 2), (2, 4), (4, 3)]:
        point, du, dv = bspline_surface(grid[j - 1:j + 3, i - 1:i + 3], 0.0, 0.0)
        v = j * (nx + 1) + i
        assert np.allclose(r.positions[v], point, atol=1e-12)
        assert angles(r.surface_normals[v], unit(np.cross(du, dv))) < 1e-7
    # and a refined vertex inside a patch: the patch at its parameters
    mid = r.plan.final
    point, du, dv = bspline_surface(grid[1:5, 1:5], 0.5, 0.5)  # the centre of face (2, 2)
    k = int(np.argmin(np.linalg.norm(r.refined_positions[:, :2] - [2.5, 2.5], axis=1)))
    assert np.allclose(r.positions[k], point, atol=1e-12)
    assert angles(r.surface_normals[k], unit(np.cross(du, dv))) < 1e-7
    assert mid.vert_face_count[k] == 4


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", read_obj("hexaSphere.obj")),
                                          ("CATMULL_CLARK", cube()),
                                          ("LOOP", icosahedron()),
                                          ("LOOP", octahedron())])
def test_deeper_refinement_converges_to_the_limit(scheme, mesh):
    # vertex i of level 1 is vertex i of every later level: each further level
    # brings it closer to its limit point, by the subdivision matrix's third
    # eigenvalue (1/4 where regular, about 0.4 beside a hexagon's face point)
    r = subdivide(*mesh, scheme=scheme, levels=1)
    n = r.positions.shape[0]
    moved = np.abs(r.positions - r.refined_positions).max()
    gaps = []
    for more in (1, 2, 3) if mesh[0].shape[0] > 100 else (2, 3, 4):
        deep = subdivide(*mesh, scheme=scheme, levels=1 + more, use_limit_surface=False)
        gaps.append(np.abs(deep.positions[:n] - r.positions).max() / moved)
    assert gaps[1] < 0.5 * gaps[0] and gaps[2] < 0.5 * gaps[1] and gaps[2] < 0.04
    # and the normals of the deep mesh approach the exact limit normals there
    deep_normals = vertex_normals(deep.plan.final, deep.positions)[:n]
    inside = ~r.plan.final.boundary_vert
    assert np.percentile(angles(r.surface_normals, deep_normals)[inside], 99) < 0.5


def test_a_two_face_vertex_goes_where_refinement_takes_it():
    # vertex 4 lies inside the square, in two quads only (as one of Suzanne's does):
    # the general mask n/(n+5) with n = 2 is its limit; OpenSubdiv's Limit() keeps
    # it in place instead (Blender's modifier agrees with us: test_limit_modifier.py)
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.6, 0.4, 0.3]], float)
    from meshes import flat
    cv, fo = flat([[0, 1, 2, 4], [0, 4, 2, 3]])
    r = subdivide(p, cv, fo, levels=1)
    deep = [subdivide(p, cv, fo, levels=k, use_limit_surface=False).positions[4]
            for k in (4, 5, 6)]
    gaps = [np.linalg.norm(d - r.positions[4]) for d in deep]
    assert gaps[2] < 0.3 * gaps[1] < 0.09 * gaps[0]
    assert np.linalg.norm(r.positions[4] - r.refined_positions[4]) > 10 * gaps[0]
    assert np.all(np.isfinite(r.surface_normals))


# --- against OpenSubdiv's Far::PrimvarRefiner::Limit ---------------------------------

def crease_input(p, cv, fo, every, sharpness, corner_every=0):
    """Every ``every``-th face's first edge creased (sharpness cycling through the
    given values, exact in float32 as OpenSubdiv reads them) and every
    ``corner_every``-th vertex given a corner sharpness."""
    pairs = np.stack([cv[fo[:-1]], cv[fo[:-1] + 1]], axis=1)[::every]
    pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    values = np.resize(np.asarray(sharpness, dtype=float), len(pairs))
    vertex = np.zeros(p.shape[0])
    if corner_every:
        vertex[::corner_every] = np.resize([10.0, 1.5, 3.0], vertex[::corner_every].size)
    corners = np.flatnonzero(vertex)
    return (pairs, values, vertex), dict(creases=(pairs, values),
                                         corners=(corners, vertex[corners]))


ORACLE_CASES = [
    ("CATMULL_CLARK", "cube", cube, None),
    ("CATMULL_CLARK", "hexaSphere", lambda: read_obj("hexaSphere.obj"), None),
    ("CATMULL_CLARK", "mixedFaring", lambda: read_obj("mixedFaring.obj"), None),
    ("CATMULL_CLARK", "catmark_fvar_bound1", lambda: read_obj("catmark_fvar_bound1.obj"), None),
    ("CATMULL_CLARK", "spot creased", lambda: read_obj("spot_control_mesh.obj"), (5, [10.0, 0.5, 2.25, 3.75], 17)),
    ("CATMULL_CLARK", "grid creased", lambda: quad_grid(5, 4), (2, [10.0, 1.5, 4.0], 7)),
    ("CATMULL_CLARK", "grid_holes", lambda: read_obj("grid_holes.obj"), None),
    ("CATMULL_CLARK", "fin", fin, None),
    ("CATMULL_CLARK", "bowtie", bowtie, None),
    ("CATMULL_CLARK", "flower", flower, None),
    ("LOOP", "icosahedron", icosahedron, None),
    ("LOOP", "hand_lowres", lambda: read_obj("hand_lowres.obj"), None),
    ("LOOP", "icosahedron creased", icosahedron, (3, [10.0, 0.75, 2.5], 5)),
    ("LOOP", "triangle grid creased", lambda: triangle_grid(4, 4), (4, [10.0, 3.5], 6)),
    ("LOOP", "bowtie", lambda: triangulated(*bowtie()), None),
    ("LOOP", "fin", lambda: triangulated(*fin()), None),
]


# Loop has one boundary rule; Catmull-Clark both
ORACLE_RUNS = [(*case, smooth) for case in ORACLE_CASES
               for smooth in (("ALL", "PRESERVE_CORNERS") if case[0] == "CATMULL_CLARK" else ("ALL",))]


@pytest.mark.parametrize("levels", [1, 2])
@pytest.mark.parametrize("scheme, name, make, creased, boundary_smooth", ORACLE_RUNS,
                         ids=[f"{c[0]}-{c[1]}-{c[4]}" for c in ORACLE_RUNS])
def test_limit_positions_and_normals_equal_opensubdiv_s(scheme, name, make, creased, levels,
                                                        boundary_smooth):
    p, cv, fo = make()
    ours_creases, oracle_kw = (None, {}) if creased is None else crease_input(p, cv, fo, *creased)
    r = subdivide(p, cv, fo, scheme=scheme, levels=levels, boundary_smooth=boundary_smooth,
                  creases=ours_creases, blend_factor=0.0)
    theirs = run_oracle(p, cv, fo, scheme, levels, boundary_smooth, **oracle_kw)
    order = match(r.refined_positions, theirs["refined"])
    size = np.ptp(p, axis=0).max()
    # OpenSubdiv takes the finest level's masks where a dart or a semi-sharp crease
    # has not settled; there the engine refines on (tested against itself above)
    settled = np.ones(r.positions.shape[0], dtype=bool)
    settled[r.plan.limit_stencils().refined_on[0]] = False
    assert settled.mean() > 0.6
    assert np.abs(r.positions - theirs["limit"][order])[settled].max() / size < 1e-12

    # normals: t1 x t2 of OpenSubdiv's tangents, where the surface has one tangent
    # plane; on an interior crease OpenSubdiv gives one side: one of our two
    limit = r.plan.limit_stencils()
    osd = unit(np.cross(theirs["tan1"][order], theirs["tan2"][order]))
    t1, t2 = limit.tangents.apply(r.refined_positions)
    ours = unit(np.cross(t1, t2))
    gap = angles(ours, osd)
    verts, other_t2 = limit._second_sector
    if verts.size:
        gap[verts] = np.minimum(gap[verts], angles(unit(np.cross(other_t2.apply(r.refined_positions),
                                                                 t1[verts])), osd[verts]))
    topo = r.plan.final
    one_plane = limit.tangent_rule != 2  # corners: OpenSubdiv takes its first two edges
    one_plane |= (topo.vert_face_count == 1) & (limit.tangent_rule == 2)  # those agree
    one_plane &= settled
    assert one_plane.mean() > 0.6
    assert gap[one_plane].max() < 1e-5
    # where one tangent plane exists the surface normals are exactly those
    single = (limit.tangent_rule == 0) | ((limit.tangent_rule == 1) & topo.boundary_vert)
    single &= settled
    assert angles(r.surface_normals[single], osd[single]).max() < 1e-5


def test_a_missing_oracle_fails_with_the_command_to_run(monkeypatch, tmp_path):
    from oracle import opensubdiv
    monkeypatch.setattr(opensubdiv.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(opensubdiv.shutil, "which", lambda name: None)
    with pytest.raises(OracleMissing, match="bash tools/setup_oracle.sh"):
        opensubdiv.executable()


# --- normals, data and the plan ----------------------------------------------------------

@pytest.mark.parametrize("averaging", ["LINEAR", "SPHERICAL"])
def test_subdivided_normals_go_to_their_limit_through_the_same_mask(averaging):
    mesh = read_obj("spot_control_mesh.obj")
    settings = dict(levels=2, normal_level=1, averaging=averaging)
    refined = subdivide(*mesh, use_limit_surface=False, **settings)
    r = subdivide(*mesh, **settings)
    table = r.plan.normal_limit_stencil()
    if averaging == "LINEAR":
        expected = linear_average(table, refined.subdivided_normals)
        np.testing.assert_allclose(r.subdivided_normals, expected, atol=1e-14)
    else:  # the Buss & Fillmore fixed point of the limit mask's weights (paper §3)
        from test_normals import log_map
        for row in range(0, table.n_rows, 97):
            m = r.subdivided_normals[row]
            s = sum(w * log_map(m, refined.subdivided_normals[c])
                    for c, w in table.row(row).items())
            assert np.linalg.norm(s) < 1e-6


def test_normal_level_equal_to_levels_takes_the_limit_of_the_finest_face_normals():
    r = subdivide(*icosahedron(), scheme="LOOP", levels=2, normal_level=2)
    topo = r.plan.final
    face_normals = vertex_normals(topo, r.refined_positions)
    expected = linear_average(r.plan.normal_limit_stencil(), face_normals)
    np.testing.assert_allclose(r.subdivided_normals, expected, atol=1e-14)


def test_the_lazy_surface_normals_are_the_exact_limit_normals():
    r = subdivide(*icosahedron(), scheme="LOOP", levels=2)
    assert r._surface is None  # the default blend needs none
    eager = subdivide(*icosahedron(), scheme="LOOP", levels=2, blend_factor=0.0)
    np.testing.assert_allclose(r.surface_normals, eager.normals, atol=1e-14)
    assert r.has_limit_normals
    # a caller's normals (Blender's of the written mesh) are not used on the limit surface
    finished = subdivide(*icosahedron(), scheme="LOOP", levels=2, blend_factor=0.5,
                         defer_surface=True).finish(np.tile([1.0, 0.0, 0.0], (r.positions.shape[0], 1)))
    blended = subdivide(*icosahedron(), scheme="LOOP", levels=2, blend_factor=0.5)
    np.testing.assert_allclose(finished.normals, blended.normals, atol=1e-14)


def test_interior_crease_sides_each_get_their_one_sided_normal_across_sharp_edges():
    # the cube's 12 edges creased and sharp: the limit surface keeps its flat faces,
    # so every corner normal is its face's axis
    p, cv, fo = cube()
    topo = Topology(8, cv, fo)
    pairs = topo.edges
    r = subdivide(p, cv, fo, levels=2, creases=(pairs, np.full(12, 10.0), None),
                  sharp_edges=pairs, blend_factor=0.0)
    axis = np.zeros((r.n_faces, 3))
    centre = np.add.reduceat(r.positions[r.corner_verts], r.face_offsets[:-1]) / 4
    axis[np.arange(r.n_faces), np.argmax(np.abs(centre), axis=1)] = 1
    axis *= np.sign(centre)
    corner_axis = np.repeat(axis, 4, axis=0)
    assert angles(r.corner_normals, corner_axis).max() < 1e-9
    # without sharp edges a crease vertex takes the mean of its two sides
    whole = subdivide(p, cv, fo, levels=2, creases=(pairs, np.full(12, 10.0), None),
                      blend_factor=0.0)
    edge_mid = [v for v in range(whole.positions.shape[0])
                if np.count_nonzero(np.isclose(np.abs(whole.positions[v]), 1.0)) == 2][0]
    expected = unit(np.where(np.isclose(np.abs(whole.positions[edge_mid]), 1.0),
                             whole.positions[edge_mid], 0.0))
    assert angles(whole.surface_normals[edge_mid], expected) < 1e-9


def test_vertex_data_by_subdivision_follows_the_positions_to_the_limit():
    p, cv, fo = read_obj("mixedFaring.obj")
    r = subdivide(p, cv, fo, levels=2)
    np.testing.assert_allclose(r.interpolate_vertices(p, "SUBDIVISION"), r.positions, atol=1e-14)
    linear = subdivide(p, cv, fo, levels=2, use_limit_surface=False)
    np.testing.assert_array_equal(r.interpolate_vertices(p, "LINEAR"),
                                  linear.interpolate_vertices(p, "LINEAR"))


def test_butterfly_interpolates_so_the_limit_changes_nothing():
    mesh = read_obj("hand_lowres.obj")
    on = subdivide(*mesh, scheme="BUTTERFLY", levels=2, blend_factor=0.5)
    off = subdivide(*mesh, scheme="BUTTERFLY", levels=2, blend_factor=0.5,
                    use_limit_surface=False)
    for name in ("positions", "normals", "subdivided_normals", "surface_normals"):
        np.testing.assert_array_equal(getattr(on, name), getattr(off, name))
    assert on.refined_positions is None and not on.has_limit_normals


def test_flat_geometry_keeps_its_positions_and_takes_the_normals_to_their_limit():
    mesh = cube()
    on = subdivide(*mesh, levels=2, geometry="FLAT")
    off = subdivide(*mesh, levels=2, geometry="FLAT", use_limit_surface=False)
    np.testing.assert_array_equal(on.positions, off.positions)
    expected = linear_average(on.plan.normal_limit_stencil(), off.subdivided_normals)
    np.testing.assert_allclose(on.subdivided_normals, expected, atol=1e-14)


def test_one_plan_serves_the_limit_on_and_off():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    off = Settings(levels=2, use_limit_surface=False)
    plan = Plan(p.shape[0], cv, fo, off)
    assert plan._limits == {}  # built on first use only
    on = Settings(levels=2)
    timings = {}
    a = evaluate(plan, p, on, timings=timings)
    b = subdivide(p, cv, fo, on)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert timings["limit"] > 0
    np.testing.assert_array_equal(evaluate(plan, p, off).positions,
                                  subdivide(p, cv, fo, off).positions)


@pytest.mark.parametrize("scheme, mesh", [("LOOP", icosahedron()), ("CATMULL_CLARK", cube())])
def test_uvs_without_seams_go_to_the_limit_with_the_positions(scheme, mesh):
    # one island, no boundary: 'PRESERVE_BOUNDARIES' smooths like the positions,
    # limit included (Blender's modifier: tests/blender/test_limit_modifier.py)
    p, cv, fo = mesh
    per_vertex = np.random.default_rng(5).random((p.shape[0], 2))
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    got = r.interpolate_corners(per_vertex[cv], "PRESERVE_BOUNDARIES")
    expected = r.interpolate_vertices(per_vertex, "SUBDIVISION")[r.corner_verts]
    assert np.allclose(got, expected, atol=1e-6)  # float32, as Blender stores UVs
    off = subdivide(p, cv, fo, scheme=scheme, levels=2, use_limit_surface=False, plan=r.plan)
    assert np.abs(off.interpolate_corners(per_vertex[cv], "PRESERVE_BOUNDARIES") - got).max() > 1e-3


def test_smooth_tangent_weights_of_a_large_mesh_follow_the_documented_formula():
    # enough corners (>= 4096) for the weights to come from a table of the distinct
    # (rank, face count) pairs; the expected values are the docstring's formulas
    rng = np.random.default_rng(7)
    n = rng.integers(3, 13, 20_000)
    i = rng.integers(-2, 30, n.size)
    t = 2.0 * np.pi / n
    lam = 5.0 / 16.0 + (np.cos(t) + np.cos(t / 2) * np.sqrt(2.0 * (9.0 + np.cos(t)))) / 16.0
    scale = np.where(n == 4, 1.0, 1.0 / (4.0 * lam - 1.0))
    for second in (False, True):
        j = i - 1 if second else i
        edge, face = smooth_tangent_weights("CATMULL_CLARK", i, n, second)
        assert np.allclose(edge, 4.0 * np.cos(j * t), atol=1e-12)
        assert np.allclose(face, scale * (np.cos(j * t) + np.cos((j + 1) * t)), atol=1e-12)
        edge, face = smooth_tangent_weights("LOOP", i, n, second)
        assert face is None
        assert np.allclose(edge, (np.sin if second else np.cos)(i * t), atol=1e-12)
    quarter = (n == 4) & (i % 4 == 1)  # exact at quarter turns
    assert np.all(smooth_tangent_weights("LOOP", i, n)[0][quarter] == 0.0)


@pytest.mark.parametrize("scheme, mesh", [("CATMULL_CLARK", quad_grid(5, 4)),
                                          ("LOOP", triangle_grid(4, 4))])
@pytest.mark.parametrize("levels, few_odd", [(1, False), (3, True)])
def test_the_limit_mask_without_a_table_gives_its_table_s_values(scheme, mesh, levels,
                                                                   few_odd):
    # boundary creases, corners, semi-sharp creases refined on and smooth vertices of
    # several face counts: the mask's per-corner sums equal its whole table's rows, both
    # where many rows have their own weights (one level) and where most rows share one
    # face count and a few are weighed apart (three levels)
    p, cv, fo = mesh
    p = np.array(p, dtype=float)
    p[:, 2] = np.sin(p[:, 0]) * np.cos(0.7 * p[:, 1])
    creases, _ = crease_input(p, cv, fo, 3, [2.5, 1.25, 10.0], corner_every=11)
    r = subdivide(p, cv, fo, scheme=scheme, levels=levels, creases=creases)
    mask = r.plan.limit_stencils().position
    assert mask._table is None and mask._ring is not None
    odd = mask._ring[4]
    assert (odd is not None) == few_odd
    if few_odd:
        assert 0 < odd.size < mask.n_rows // 4
    rules = set(np.unique(r.plan.limit_stencils().rule).tolist())
    assert rules == {0, 1, 2} and r.plan.limit_stencils().refined_on[0].size > 0
    q = r.refined_positions
    assert np.allclose(mask.apply(q), mask.table.apply(q), rtol=0, atol=1e-14)
    assert np.allclose(mask.apply(q[:, 0]), mask.table.apply(q[:, 0]), rtol=0, atol=1e-14)
