"""numpy's huge-page advice during a run (ops_subdiv/pages.py): off for the runs whose
per-corner arrays glibc maps afresh each time, put back afterwards."""

import numpy as np
import pytest

from meshes import quad_grid, read_obj, triangulated
from ops_subdiv import pages, pipeline, subdivide

pytestmark = pytest.mark.skipif(pages._switch() is None, reason="this numpy has no switch")


def advice():
    """Whether numpy gives huge-page advice now (read by setting it back)."""
    switch = pages._switch()
    before = switch(True)
    switch(before)
    return before


@pytest.fixture(autouse=True)
def advice_on():
    switch = pages._switch()
    before = switch(True)
    yield
    switch(before)


def test_more_than_32_mib_of_float64_per_corner_is_a_fresh_mapping():
    limit = 32 * 2**20 // 8
    assert not pages.fresh_mappings(limit)
    assert pages.fresh_mappings(limit + 1)


def test_a_large_run_has_no_advice_inside_and_gets_it_back_after():
    with pages.pages_for(5_000_000):
        assert advice() is False
    assert advice() is True


def test_a_small_run_keeps_the_advice():
    with pages.pages_for(1_000_000):
        assert advice() is True


def test_the_advice_comes_back_after_an_error():
    with pytest.raises(KeyError):
        with pages.pages_for(5_000_000):
            raise KeyError("x")
    assert advice() is True


def test_a_nested_large_run_leaves_the_outer_ones_setting():
    with pages.pages_for(5_000_000):
        with pages.pages_for(6_000_000):
            assert advice() is False
        assert advice() is False
    assert advice() is True


def test_advice_that_was_off_stays_off():
    pages._switch()(False)
    with pages.pages_for(5_000_000):
        pass
    assert advice() is False


@pytest.mark.parametrize("scheme, mesh, levels", [
    ("CATMULL_CLARK", lambda: read_obj("catmark_fvar_bound1.obj"), 2),  # n-gons
    ("CATMULL_CLARK", lambda: quad_grid(3, 2), 3),
    ("LOOP", lambda: triangulated(*quad_grid(3, 2)), 2),
    ("BUTTERFLY", lambda: triangulated(*quad_grid(2, 2)), 3),
])
def test_subdivide_foresees_the_outputs_corner_count(monkeypatch, scheme, mesh, levels):
    seen = []
    real = pipeline.pages_for

    def spy(n_corners):
        seen.append(n_corners)
        return real(n_corners)

    monkeypatch.setattr(pipeline, "pages_for", spy)
    p, cv, fo = mesh()
    r = subdivide(np.asarray(p, float), cv, fo, scheme=scheme, levels=levels)
    assert seen == [r.corner_verts.size]
