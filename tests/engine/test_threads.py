"""Threads (ops_subdiv/threads.py): every threaded path gives the bits of one thread.

A large stencil table is applied by several threads, one block of rows each
(:meth:`ops_subdiv.StencilTable.apply`).  These tests compare results with
``np.array_equal`` (bit for bit, not a tolerance) between one thread and
2, 3 and 7 threads (more than this machine's cores is allowed, and makes
blocks of every size).  Real meshes are small, so most tests lower the
threshold of entries per thread (``MIN_ENTRIES_PER_THREAD``) to make many
blocks of a few hundred entries; one test keeps the real threshold on a
larger mesh.  No test times anything.
"""

import threading

import numpy as np
import objfile
import pytest

from meshes import DATA, bowtie, flower, read_obj, triangulated
from ops_subdiv import Plan, Settings, StencilTable, subdivide
from ops_subdiv import stencils, threads
from ops_subdiv.stencils import TablelessMap

COUNTS = (2, 3, 7)


@pytest.fixture(autouse=True)
def restore_threads():
    """Every test leaves the engine's thread count as it found it."""
    before = threads.max_threads()
    yield
    threads.set_max_threads(before)


@pytest.fixture
def small_blocks(monkeypatch):
    """Threads for any table of more than 64 entries per thread."""
    monkeypatch.setattr(stencils, "MIN_ENTRIES_PER_THREAD", 64)


def with_threads(n, compute):
    """``compute()`` with the engine capped at ``n`` threads."""
    threads.set_max_threads(n)
    try:
        return compute()
    finally:
        threads.set_max_threads(1)


def spot_uv():
    return objfile.read_obj_uv(f"{DATA}/spot_quadrangulated.obj")


def spot_triangles():
    p, cv, fo, _ = objfile.read_obj_uv(f"{DATA}/spot_control_mesh.obj")
    return triangulated(p, cv, fo)


#: (scheme, mesh, levels): real meshes for each scheme
CASES = {
    "CATMULL_CLARK": (lambda: spot_uv()[:3], 2),
    "LOOP": (lambda: read_obj("hand_lowres.obj"), 2),
    "BUTTERFLY": (spot_triangles, 3),
}


def run_case(scheme, n_threads, **settings):
    mesh, levels = CASES[scheme]
    return with_threads(n_threads, lambda: subdivide(*mesh(), scheme=scheme, levels=levels,
                                                     **settings))


def tables_of(result):
    """The stencil tables a run applied (the limit mask, and the levels without creases,
    are applied without one)."""
    return [level.stencil for level in result.plan.levels
            if isinstance(level.stencil, StencilTable)]


def creases_of(scheme):
    """Every fifth face's first edge of the case's mesh creased (sharpness 2.5): its
    levels keep their tables."""
    p, cv, fo = CASES[scheme][0]()
    pairs = np.stack([cv[fo[:-1]], cv[fo[:-1] + 1]], axis=1)[::5]
    return pairs, np.full(len(pairs), 2.5), None


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("scheme", sorted(CASES))
def test_positions_are_bit_identical_to_one_thread(small_blocks, scheme, n):
    assert np.array_equal(run_case(scheme, n).positions, run_case(scheme, 1).positions)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("scheme", sorted(CASES))
def test_shading_normals_are_bit_identical_to_one_thread(small_blocks, scheme, n):
    settings = dict(blend_source="IRREGULAR", blend_factor=0.5)  # surface normals blended in
    assert np.array_equal(run_case(scheme, n, **settings).normals,
                          run_case(scheme, 1, **settings).normals)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("scheme", sorted(CASES))
def test_subdivided_normals_are_bit_identical_to_one_thread(small_blocks, scheme, n):
    assert np.array_equal(run_case(scheme, n).subdivided_normals,
                          run_case(scheme, 1).subdivided_normals)


@pytest.mark.parametrize("n", COUNTS)
def test_spherical_normals_are_bit_identical_to_one_thread(small_blocks, n):
    settings = dict(averaging="SPHERICAL", normal_level=1)
    assert np.array_equal(run_case("LOOP", n, **settings).normals,
                          run_case("LOOP", 1, **settings).normals)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP"])
def test_positions_off_the_limit_surface_are_bit_identical(small_blocks, scheme, n):
    assert np.array_equal(run_case(scheme, n, use_limit_surface=False).positions,
                          run_case(scheme, 1, use_limit_surface=False).positions)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("uv_smooth", ["NONE", "PRESERVE_BOUNDARIES"])
def test_uvs_are_bit_identical_to_one_thread(small_blocks, uv_smooth, n):
    p, cv, fo, uv = spot_uv()

    def uvs():
        r = subdivide(p, cv, fo, levels=2)
        return r.interpolate_corners(uv, uv_smooth)

    assert np.array_equal(with_threads(n, uvs), with_threads(1, uvs))


@pytest.mark.parametrize("n", COUNTS)
def test_carried_vertex_data_is_bit_identical_to_one_thread(small_blocks, n):
    p, cv, fo, _ = spot_uv()

    def carried():
        r = subdivide(p, cv, fo, levels=2)
        return r.interpolate_vertices(np.c_[p, p[:, :1] ** 2], rule="SUBDIVISION")

    assert np.array_equal(with_threads(n, carried), with_threads(1, carried))


@pytest.mark.parametrize("n", COUNTS)
def test_sharp_edges_corner_normals_are_bit_identical_to_one_thread(small_blocks, n):
    p, cv, fo, _ = spot_uv()
    sharp = np.stack([cv[fo[:-1]], cv[fo[:-1] + 1]], axis=1)[::7]  # one edge of every 7th face

    def corner_normals():
        return subdivide(p, cv, fo, levels=2, sharp_edges=sharp).corner_normals

    assert np.array_equal(with_threads(n, corner_normals), with_threads(1, corner_normals))


@pytest.mark.parametrize("n", COUNTS)
def test_creased_nonmanifold_mesh_is_bit_identical_to_one_thread(small_blocks, n):
    p, cv, fo = flower()
    creases = (np.stack([cv[fo[:-1]], cv[fo[:-1] + 1]], axis=1), np.full(fo.size - 1, 1.5), None)

    def positions():
        return subdivide(p, cv, fo, levels=4, creases=creases).positions

    assert np.array_equal(with_threads(n, positions), with_threads(1, positions))


@pytest.mark.parametrize("scheme", sorted(CASES))
def test_large_tables_are_laid_out_in_one_block_per_thread(small_blocks, scheme):
    large = [t for t in tables_of(run_case(scheme, 3, creases=creases_of(scheme)))
             if t.nnz > 3 * 64]
    assert large and all(len(t.blocks[0]) == 4 for t in large)


def test_the_limit_mask_is_applied_without_building_its_table(small_blocks):
    p, cv, fo, _ = spot_uv()  # the mask built by a pool thread beside the levels
    result = with_threads(2, lambda: subdivide(p, cv, fo, levels=2))
    assert result.has_limit_normals
    assert result.plan.limit_stencils().position._table is None


def test_the_limit_mask_makes_no_per_corner_ring_arrays():
    p, cv, fo, _ = spot_uv()  # the tangent masks make them when a blend first needs them
    limit = subdivide(p, cv, fo, levels=2).plan.limit_stencils()
    assert "corner_ring" not in vars(limit)


@pytest.mark.parametrize("scheme, first", [("CATMULL_CLARK", 1), ("LOOP", 0), ("BUTTERFLY", 0)])
def test_uncreased_levels_are_applied_without_building_their_tables(small_blocks, scheme, first):
    result = with_threads(2, lambda: run_case(scheme, 2))
    maps = [level.stencil for level in result.plan.levels[first:]]  # CC: level 1 is quads
    assert maps and all(isinstance(t, TablelessMap) and t._table is None for t in maps)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("scheme", ["CATMULL_CLARK", "LOOP", "BUTTERFLY"])
def test_tableless_level_of_several_columns_is_bit_identical_to_one_thread(small_blocks, scheme,
                                                                           n):
    mask = with_threads(1, lambda: run_case(scheme, 1)).plan.levels[-1].stencil
    x = np.random.default_rng(3).normal(size=(mask.n_cols, 4))
    assert np.array_equal(with_threads(n, lambda: mask.apply(x)),
                          with_threads(1, lambda: mask.apply(x)))


def test_the_limit_masks_columns_run_in_the_calling_thread(small_blocks, monkeypatch):
    # its np.add.at holds the interpreter lock: columns side by side would take turns
    p, cv, fo, _ = spot_uv()
    mask = with_threads(1, lambda: Plan(p.shape[0], cv, fo, Settings(levels=2))).limit_stencils()
    column, seen = type(mask.position)._column, set()

    def spy(self, x, out):
        seen.add(threading.get_ident())
        return column(self, x, out)

    monkeypatch.setattr(type(mask.position), "_column", spy)
    x = np.random.default_rng(4).normal(size=(mask.position.n_cols, 3))
    with_threads(2, lambda: mask.position.apply(x))
    assert seen == {threading.get_ident()}


@pytest.mark.parametrize("n", COUNTS)
def test_the_limit_mask_of_several_columns_is_bit_identical_to_one_thread(small_blocks, n):
    p, cv, fo, _ = spot_uv()
    mask = with_threads(1, lambda: Plan(p.shape[0], cv, fo, Settings(levels=2))).limit_stencils()
    q = with_threads(1, lambda: subdivide(p, cv, fo, levels=2)).refined_positions
    assert np.array_equal(with_threads(n, lambda: mask.position.apply(q)),
                          with_threads(1, lambda: mask.position.apply(q)))


def test_tables_below_the_threshold_are_applied_in_one_thread():
    # the real threshold: every table is smaller
    tables = tables_of(run_case("BUTTERFLY", 7, creases=creases_of("BUTTERFLY")))
    assert tables and all(t.blocks is None for t in tables)


def test_tables_below_the_threshold_give_the_same_bits():
    assert np.array_equal(run_case("LOOP", 7).positions, run_case("LOOP", 1).positions)


def test_real_threshold_makes_blocks_for_a_large_table():
    p, cv, fo = spot_triangles()  # creased: the levels keep their tables
    result = with_threads(2, lambda: subdivide(p, cv, fo, scheme="BUTTERFLY", levels=4,
                                               creases=creases_of("BUTTERFLY")))
    table = result.plan.levels[-1].stencil
    assert isinstance(table, StencilTable) and len(table.blocks[0]) == 3


def test_real_threshold_on_a_large_table_gives_the_same_bits():
    p, cv, fo, _ = spot_uv()
    assert np.array_equal(with_threads(2, lambda: subdivide(p, cv, fo, levels=3).normals),
                          with_threads(1, lambda: subdivide(p, cv, fo, levels=3).normals))


def random_table(n_rows, n_cols, nnz, empty_rows=(), seed=0):
    """Entries in no row order, repeated columns, some rows left without entries."""
    rng = np.random.default_rng(seed)
    allowed = np.setdiff1d(np.arange(n_rows), empty_rows)
    rows = rng.choice(allowed, nnz)
    return StencilTable(rows, rng.integers(0, n_cols, nnz), rng.standard_normal(nnz),
                        n_rows, n_cols)


@pytest.mark.parametrize("n", COUNTS)
def test_a_table_with_empty_rows_is_bit_identical(small_blocks, n):
    table = random_table(500, 200, 5000, empty_rows=np.arange(100, 180))
    x = np.random.default_rng(1).standard_normal((200, 3))
    one = with_threads(1, lambda: table.apply(x))
    assert np.array_equal(with_threads(n, lambda: table.apply(x)), one)


def test_empty_rows_of_a_threaded_table_are_zero(small_blocks):
    table = random_table(500, 200, 5000, empty_rows=np.arange(100, 180))
    out = with_threads(3, lambda: table.apply(np.ones((200, 2))))
    assert not out[100:180].any()


@pytest.mark.parametrize("n", COUNTS)
def test_a_vector_is_bit_identical_to_one_thread(small_blocks, n):
    table = random_table(700, 300, 9000)
    x = np.random.default_rng(2).standard_normal(300)
    one = with_threads(1, lambda: table.apply(x))
    assert np.array_equal(with_threads(n, lambda: table.apply(x)), one)


def test_a_table_with_no_entries_applies_to_zeros(small_blocks):
    table = StencilTable(np.zeros(0, int), np.zeros(0, int), np.zeros(0), 5, 3)
    assert np.array_equal(with_threads(7, lambda: table.apply(np.ones((3, 3)))), np.zeros((5, 3)))


def test_more_threads_than_rows_is_bit_identical(small_blocks):
    table = random_table(3, 50, 2000)
    x = np.random.default_rng(3).standard_normal((50, 3))
    one = with_threads(1, lambda: table.apply(x))
    assert np.array_equal(with_threads(7, lambda: table.apply(x)), one)


def test_a_change_of_thread_count_lays_the_table_out_again(small_blocks):
    table = random_table(500, 200, 5000)
    x = np.ones((200, 1))
    with_threads(2, lambda: table.apply(x))
    with_threads(7, lambda: table.apply(x))
    assert len(table.blocks[0]) == 8


def test_the_layout_keeps_every_rows_entries_in_order(small_blocks):
    table = random_table(400, 100, 6000)
    before = [(table.cols[table.rows == r], table.weights[table.rows == r]) for r in range(400)]
    with_threads(3, lambda: table.apply(np.ones(100)))
    after = [(table.cols[table.rows == r], table.weights[table.rows == r]) for r in range(400)]
    assert all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
               for a, b in zip(before, after))


def test_the_layout_puts_each_block_of_rows_in_its_entries(small_blocks):
    table = random_table(400, 100, 6000)
    with_threads(3, lambda: table.apply(np.ones(100)))
    row_bounds, entry_bounds = table.blocks
    assert all(np.all((table.rows[a:b] >= r0) & (table.rows[a:b] < r1))
               for r0, r1, a, b in zip(row_bounds[:-1], row_bounds[1:],
                                       entry_bounds[:-1], entry_bounds[1:]))


def test_a_bowtie_through_threads_is_bit_identical(small_blocks):
    def positions():
        return subdivide(*bowtie(), levels=4).positions

    assert np.array_equal(with_threads(3, positions), with_threads(1, positions))


# -- the pool ----------------------------------------------------------------

def test_max_threads_defaults_to_the_cpu_count():
    threads.set_max_threads(None)
    assert threads.max_threads() == threads.cpu_count()


def test_zero_threads_means_every_core():
    threads.set_max_threads(0)
    assert threads.max_threads() == threads.cpu_count()


def test_set_max_threads_caps_the_count():
    threads.set_max_threads(3)
    assert threads.max_threads() == 3


def test_a_negative_thread_count_is_refused():
    with pytest.raises(ValueError):
        threads.set_max_threads(-1)


def test_run_keeps_the_order_of_the_items():
    threads.set_max_threads(3)
    assert threads.run(lambda x: x * x, range(10)) == [x * x for x in range(10)]


def test_an_error_in_a_block_reaches_the_caller():
    threads.set_max_threads(3)

    def fail_on_two(x):
        if x == 2:
            raise KeyError(x)
        return x

    with pytest.raises(KeyError):
        threads.run(fail_on_two, range(4))


def test_work_started_inside_a_pool_thread_stays_in_it():
    threads.set_max_threads(3)
    inner = threads.run(lambda _: threads.run(lambda _: threads.in_pool_thread(), range(2)),
                        range(3))
    assert inner == [[True, True]] * 3


def test_one_thread_never_uses_the_pool():
    threads.set_max_threads(1)
    assert threads.run(lambda _: threads.in_pool_thread(), range(3)) == [False] * 3


def test_run_sized_keeps_work_below_the_grain_in_the_calling_thread():
    threads.set_max_threads(4)
    main = threading.get_ident()
    assert threads.run_sized(lambda _: threading.get_ident(), range(4), 99, 100) == [main] * 4
    assert threads.run_sized(lambda k: k * k, range(4), 10_000, 100) == [0, 1, 4, 9]


def test_started_work_runs_on_a_pool_thread_and_gives_its_value():
    threads.set_max_threads(2)
    job = threads.start(lambda: (threads.in_pool_thread(), 6 * 7))
    assert job.result(timeout=10) == (True, 42)


def test_started_work_with_one_thread_runs_at_once_in_the_caller():
    threads.set_max_threads(1)
    main = threading.get_ident()
    job = threads.start(lambda: threading.get_ident())
    assert job.done() and job.result() == main


@pytest.mark.parametrize("n", [1, 2])
def test_an_error_in_started_work_is_raised_by_its_result(n):
    threads.set_max_threads(n)
    job = threads.start(lambda: {}["missing"])
    with pytest.raises(KeyError):
        job.result(timeout=10)


def test_run_blocks_covers_every_block():
    threads.set_max_threads(2)
    assert threads.run_blocks(lambda a, b: (a, b), [0, 3, 3, 10]) == [(0, 3), (3, 3), (3, 10)]



def test_release_scratch_frees_the_pool_threads_work_arrays_too():
    threads.set_max_threads(2)
    held = threads.run(lambda _: stencils.scratch(10_000).base, range(4))
    assert any(a is not None for a in held)
    stencils.release_scratch()
    assert all(not buffers for buffers in stencils._all_scratch)
