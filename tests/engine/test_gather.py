"""The plan laid out as equal-width gathers (ops_subdiv/gather.py), against the pipeline.

The program's numpy evaluation (``GatherProgram.simulate``) is what the
Geometry Nodes of a deforming object compute; here it must give the
pipeline's positions and subdivided normals of a deformed cage, for every
scheme, the linear tables of ``geometry='FLAT'``, base normals of any level,
sharp edges (per corner) and a non-manifold input (cut into copies).
"""

import numpy as np
import pytest

from meshes import cube, icosahedron, quad_grid, read_obj
from ops_subdiv import Plan, Settings, evaluate
from ops_subdiv.gather import SMALL_GROUP, GatherProgram, level_sharp_edges
from ops_subdiv.normals import vertex_normals_checked


def bend(p):
    """A smooth, non-rigid deformation (a twist and a bulge)."""
    q = np.array(p, dtype=float)
    angle = 0.6 * q[:, 2]
    c, s = np.cos(angle), np.sin(angle)
    x, y = q[:, 0] * c - q[:, 1] * s, q[:, 0] * s + q[:, 1] * c
    q[:, 0], q[:, 1] = x * (1 + 0.2 * q[:, 2] ** 2), y
    return q


def base_normals_of(plan, program, weighting="ANGLE"):
    """The base normals the program asks for, computed by the engine."""
    def normals(positions):
        k = program.base.level
        if k == 0:
            positions = plan.per_vertex(positions)
        topo, where = plan.normal_space(k)
        n, _ = vertex_normals_checked(topo, positions[where], weighting)
        if program.base.domain == "POINT":
            return n
        corner = n[topo.corner_verts]
        if k == 0 and plan.cleaned.corner_origin is not None:
            out = np.zeros((plan.input_corner_verts.size, 3))
            out[plan.cleaned.corner_origin] = corner
            return out
        return corner
    return normals


def check(mesh, rtol=2e-6, **settings):
    p, cv, fo = mesh[:3]
    sharp = mesh[3] if len(mesh) > 3 else None
    s = Settings(**settings).resolved(False)  # no base normals given: Auto is Angle
    plan = Plan(len(p), cv, fo, s, sharp_edges=sharp)
    program = GatherProgram(plan, s)
    q = bend(p)
    want = evaluate(plan, q, s)
    positions, normals = program.simulate(q, base_normals_of(plan, program, s.normal_weighting))
    scale = np.abs(q).max()
    np.testing.assert_allclose(positions, want.positions, atol=rtol * scale)
    if normals is None:
        assert s.normal_level == s.levels and not program.limit
        return program
    expected = (want.subdivided_normals if program.normal_domain == "POINT"
                else want.subdivided_normals[plan.normal_space(s.levels)[0].corner_verts])
    np.testing.assert_allclose(normals, expected, atol=1e-5)
    return program


@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP", "BUTTERFLY"])
@pytest.mark.parametrize("levels, normal_level", [(1, 0), (2, 0), (3, 1), (2, 2)])
def test_the_program_gives_the_pipelines_positions_and_normals(scheme, levels, normal_level):
    mesh = cube() if scheme == "CATMULL_CLARK" else icosahedron()
    check(mesh, scheme=scheme, levels=levels, normal_level=normal_level)


def test_a_mesh_with_boundary_and_triangles_and_quads():
    p, cv, fo = read_obj("catmark_fvar_bound1.obj")
    check((p, cv, fo), levels=2)
    check((p, cv, fo), levels=3, normal_level=2)


@pytest.mark.parametrize("normal_level", [0, 1])
def test_flat_geometry_uses_the_linear_tables_for_positions(normal_level):
    program = check(cube(), levels=2, normal_level=normal_level, geometry="FLAT")
    assert all(n is not p for n, p in zip(program.normals, program.positions))


@pytest.mark.parametrize("normal_level", [0, 1, 2])
def test_sharp_edges_give_one_normal_per_corner(normal_level):
    p, cv, fo = cube()
    sharp = np.array([[0, 1], [1, 3], [3, 2], [2, 0]])
    program = check((p, cv, fo, sharp), levels=2, normal_level=normal_level)
    if normal_level < 2:
        assert program.normal_domain == "CORNER"
        assert program.normal_rows.size == 6 * 16 * 4


def test_level_sharp_edges_are_the_children_of_sharp_edges():
    p, cv, fo = cube()
    sharp = np.array([[0, 1], [1, 3], [3, 2], [2, 0]])
    s = Settings(levels=3)
    plan = Plan(len(p), cv, fo, s, sharp_edges=sharp)
    assert level_sharp_edges(plan, 0).sum() == 4
    assert [level_sharp_edges(plan, d).sum() for d in (1, 2)] == [8, 16]
    np.testing.assert_array_equal(level_sharp_edges(plan, 3), plan.sharp.sharp_edges)
    assert level_sharp_edges(Plan(len(p), cv, fo, s), 2) is None


@pytest.mark.parametrize("name", ["nonmanifold_vertex.obj", "nonmanifold_edge.obj",
                                  "nonoriented_edge.obj"])
def test_non_manifold_input_reads_corner_normals_where_it_was_cut(name):
    p, cv, fo = read_obj(name)
    program = check((p, cv, fo), levels=2)
    plan = program.plan
    copies = plan.cleaned.vertex_origin is not None
    assert program.base.domain == ("CORNER" if copies else "POINT")


def test_shared_rows_when_the_normals_use_the_positions_tables():
    program = check(cube(), levels=3, normal_level=1)
    assert program.normals[0] is program.positions[1]
    assert program.base.stored_rows == (program.positions[0].start,
                                        program.positions[0].start + program.positions[0].row_of.size)
    assert program.n_rows == sum(stage.stop - stage.start for stage in program.positions)


def test_a_small_table_is_one_block():
    s = Settings(levels=2)
    p, cv, fo = cube()
    program = GatherProgram(Plan(len(p), cv, fo, s), s)
    assert [len(stage.blocks) for stage in program.positions] == [1] * len(program.positions)


def test_blocks_cover_every_row_once_and_padding_is_small(monkeypatch):
    import ops_subdiv.gather
    monkeypatch.setattr(ops_subdiv.gather, "MIN_BLOCK_ROWS", 0)  # blocks as for a large mesh
    p, cv, fo = quad_grid(7, 5)
    p[:, 2] = np.sin(p[:, 0]) * np.cos(p[:, 1])
    s = Settings(levels=3)
    plan = Plan(len(p), cv, fo, s)
    program = GatherProgram(plan, s)
    covered = np.zeros(program.n_rows, dtype=int)
    for stage in program.positions:
        assert [b.start for b in stage.blocks][0] == stage.start
        assert stage.blocks[-1].stop == stage.stop
        for block in stage.blocks:
            covered[block.start:block.stop] += 1
    assert (covered == 1).all()
    # every entry of every table is a slot, and padding slots have weight 0
    tables = [level.stencil for level in plan.levels]
    if program.limit:
        tables.append(plan.limit_stencils().position)
    used = sum((table.weights != 0).sum() for table in tables)
    assert (program.weights != 0).sum() == used
    slots = sum(b.width * (b.stop - b.start) for st in program.positions for b in st.blocks)
    entries = sum(table.nnz for table in tables)
    assert slots <= entries * (1 + 2 * SMALL_GROUP * program.width)
    assert max(len(stage.blocks) for stage in program.positions) > 1


def test_rows_wider_than_most_spill_into_rows_added_afterwards():
    # a cone with a 16-valent apex: its vertex point has 33 entries, the others 9 or fewer
    n = 16
    angles = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros(n)], axis=1)
    p = np.vstack([ring, 0.5 * ring + [0, 0, 0.5], [[0, 0, 1.0]]])
    faces = [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    faces += [[n + i, n + (i + 1) % n, 2 * n] for i in range(n)]
    from meshes import flat
    program = check((p, *flat(faces)), levels=2)
    stage = program.positions[0]
    assert program.width < 2 * n + 1
    assert stage.combines and stage.finish is not None
    # the base normals of level 1 go to its main rows, not to the spilled parts
    program = check((p, *flat(faces)), levels=3, normal_level=1)
    assert program.base.stored_rows[1] - program.base.stored_rows[0] == \
        program.positions[0].row_of.size < program.positions[0].stop - program.positions[0].start


def test_the_program_refuses_a_plan_of_other_settings():
    p, cv, fo = cube()
    plan = Plan(len(p), cv, fo, Settings(levels=2))
    with pytest.raises(ValueError):
        GatherProgram(plan, Settings(levels=3))


def test_the_linear_stable_order_is_numpys_stable_argsort():
    from ops_subdiv.gather import _stable_order
    rng = np.random.default_rng(7)
    for n_rows in (300, 70_000, 3_000_000):
        rows = rng.integers(0, n_rows, size=200_000)
        np.testing.assert_array_equal(_stable_order(rows, n_rows),
                                      np.argsort(rows, kind="stable"))


def test_the_slots_are_those_of_the_table_with_the_most_rows():
    # a cylinder with 24-gon caps: the first level's rows around the caps have 30+ entries,
    # the finest level's rows 9 at most
    n, rings = 24, 6
    angles = 2 * np.pi * np.arange(n) / n
    p = np.array([[np.cos(a), np.sin(a), z] for z in range(rings + 1) for a in angles])
    faces = [[j * n + i, j * n + (i + 1) % n, (j + 1) * n + (i + 1) % n, (j + 1) * n + i]
             for j in range(rings) for i in range(n)]
    faces += [list(reversed(range(n))), [rings * n + i for i in range(n)]]
    from meshes import flat
    program = check((p, *flat(faces)), levels=3)
    assert program.width <= 9
    assert program.positions[0].combines
