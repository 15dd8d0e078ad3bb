"""Tests of docs/smoothness.py, the measure behind the README's smoothness table.

Tiny cases with answers worked out by hand: normals turning by known angles
along a row of vertices, and a regular polygon with radial normals (every
edge turns the normal at the same rate).
"""

import importlib.util
import os

import numpy as np
import pytest

_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                     "docs", "smoothness.py")
_spec = importlib.util.spec_from_file_location("docs_smoothness", _PATH)
smoothness = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(smoothness)


def unit(angle):
    """A unit normal in the xz-plane, tilted by ``angle`` from +z."""
    return [np.sin(angle), 0.0, np.cos(angle)]


def row_of_vertices(turns, spacing=1.0):
    """Vertices 0..n on the x-axis; the normal turns by turns[i] along edge (i, i + 1)."""
    angles = np.concatenate(([0.0], np.cumsum(turns)))
    positions = np.column_stack([spacing * np.arange(angles.size),
                                 np.zeros(angles.size), np.zeros(angles.size)])
    normals = np.array([unit(a) for a in angles])
    edges = np.column_stack([np.arange(angles.size - 1), np.arange(1, angles.size)])
    return positions, edges, normals


def test_edge_rate_is_angle_over_length():
    positions = np.array([[0.0, 0, 0], [2.0, 0, 0]])
    normals = np.array([[0.0, 0, 1], [1.0, 0, 0]])
    rates = smoothness.edge_normal_rates(positions, [[0, 1]], normals)
    assert rates == pytest.approx([np.pi / 4])


def test_edge_rate_is_accurate_for_tiny_angles():
    positions, edges, normals = row_of_vertices([1e-7], spacing=0.5)
    assert smoothness.edge_normal_rates(positions, edges, normals) == pytest.approx([2e-7])


def test_zero_length_edge_has_rate_zero():
    positions = np.zeros((2, 3))
    normals = np.array([[0.0, 0, 1], [1.0, 0, 0]])
    assert smoothness.edge_normal_rates(positions, [[0, 1]], normals) == pytest.approx([0.0])


def test_one_ring_rate_is_the_largest_rate_at_the_vertex():
    positions, edges, normals = row_of_vertices([0.1, 0.4, 0.2, 0.3])
    rates = smoothness.ring_rates(positions, edges, normals, rings=1)
    np.testing.assert_allclose(rates, [0.1, 0.4, 0.4, 0.3, 0.3])


def test_two_ring_rate_includes_the_edges_at_the_neighbours():
    positions, edges, normals = row_of_vertices([0.1, 0.4, 0.2, 0.3, 0.05])
    rates = smoothness.ring_rates(positions, edges, normals, rings=2)
    # vertex 0: edges at 0 and 1 -> 0.1, 0.4; vertex 3: edges at 2, 3, 4 -> 0.4, 0.2, 0.3, 0.05
    np.testing.assert_allclose(rates, [0.4, 0.4, 0.4, 0.4, 0.3, 0.3])


def test_uniformly_turning_normals_give_ratio_one():
    # a regular 12-gon with radial normals: every edge turns the normal by 30 degrees
    angles = 2 * np.pi * np.arange(12) / 12
    positions = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(12)])
    normals = positions.copy()
    edges = np.column_stack([np.arange(12), (np.arange(12) + 1) % 12])
    irregular = np.zeros(12, dtype=bool)
    irregular[[0, 5]] = True
    ratios = smoothness.irregularity_ratios(positions, edges, normals, irregular)
    np.testing.assert_allclose(ratios, [1.0, 1.0])


def test_ratio_is_the_ring_rate_over_the_median_ring_rate():
    positions, edges, normals = row_of_vertices([0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.6])
    irregular = np.zeros(8, dtype=bool)
    irregular[[0, 6]] = True
    # 2-ring rates: 0.1 for vertices 0..4, 0.6 for 5, 6, 7 -> median 0.1
    ratios = smoothness.irregularity_ratios(positions, edges, normals, irregular)
    np.testing.assert_allclose(ratios, [1.0, 6.0])


def test_ratio_does_not_depend_on_the_scale_of_the_mesh():
    positions, edges, normals = row_of_vertices([0.1, 0.3, 0.1, 0.1, 0.2])
    irregular = np.array([False, True, False, False, False, False])
    small = smoothness.irregularity_ratios(positions, edges, normals, irregular)
    large = smoothness.irregularity_ratios(10 * positions, edges, normals, irregular)
    np.testing.assert_allclose(small, large)


def test_smoothness_is_the_median_ratio():
    positions, edges, normals = row_of_vertices([0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.6])
    irregular = np.zeros(8, dtype=bool)
    irregular[[0, 1, 6]] = True
    assert smoothness.irregular_smoothness(positions, edges, normals, irregular) == (
        pytest.approx(1.0))


def test_smoothness_without_irregular_vertices_is_nan():
    positions, edges, normals = row_of_vertices([0.1, 0.2])
    assert np.isnan(smoothness.irregular_smoothness(
        positions, edges, normals, np.zeros(3, dtype=bool)))
