"""Invariants and the golden Catmull-Clark pair (pure numpy, no Blender)."""

import numpy as np
import pytest

from meshes import quad_grid, read_obj, triangle_grid
from ops_subdiv import SubdivisionError, subdivide

SCHEMES = [("LOOP", "hand_lowres.obj"), ("BUTTERFLY", "hand_lowres.obj"),
           ("CATMULL_CLARK", "mixedFaring.obj")]


def rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def nearest_distances(a, b, chunk=512):
    """For each row of a, the distance to the nearest row of b (brute force)."""
    out = np.empty(a.shape[0])
    for s in range(0, a.shape[0], chunk):
        d = ((a[s:s + chunk, None, :] - b[None, :, :]) ** 2).sum(-1)
        out[s:s + chunk] = np.sqrt(d.min(axis=1))
    return out


@pytest.mark.parametrize("scheme, name", SCHEMES)
def test_positions_commute_with_affine_maps(scheme, name):
    p, cv, fo = read_obj(name)
    a = rotation(1) @ np.diag([2.0, 0.5, 1.5])
    t = np.array([3.0, -1.0, 7.0])
    r = subdivide(p, cv, fo, scheme=scheme, levels=2)
    ra = subdivide(p @ a.T + t, cv, fo, scheme=scheme, levels=2)
    assert np.allclose(ra.positions, r.positions @ a.T + t, atol=1e-9)


@pytest.mark.parametrize("scheme, name", SCHEMES)
def test_normals_rotate_with_the_mesh(scheme, name):
    p, cv, fo = read_obj(name)
    q = rotation(2)
    r = subdivide(p, cv, fo, scheme=scheme, levels=2, blend_factor=0.7)
    rq = subdivide(p @ q.T, cv, fo, scheme=scheme, levels=2, blend_factor=0.7)
    assert np.allclose(rq.normals, r.normals @ q.T, atol=1e-9)


@pytest.mark.parametrize("scheme, mesh", [("LOOP", triangle_grid(4, 4)),
                                          ("BUTTERFLY", triangle_grid(4, 4)),
                                          ("CATMULL_CLARK", quad_grid(3, 4))])
def test_a_plane_stays_planar_with_normals_along_its_normal(scheme, mesh):
    p, cv, fo = mesh
    r = subdivide(p, cv, fo, scheme=scheme, levels=3)
    assert np.allclose(r.positions[:, 2], 0)
    assert np.allclose(r.normals, [0, 0, 1])


def test_mirror_symmetric_input_gives_mirror_symmetric_output():
    p, cv, fo = quad_grid(4, 4)
    p = p - [2, 2, 0]
    p[:, 2] = 0.3 * p[:, 0] ** 2  # symmetric under x -> -x
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=2)
    mirrored = r.positions * [-1, 1, 1]
    assert nearest_distances(mirrored, r.positions).max() < 1e-12


def test_catmull_clark_twice_on_spot_equals_keenan_cranes_spot_quadrangulated():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    gold, gcv, gfo = read_obj("spot_quadrangulated.obj")
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=2, use_limit_surface=False)
    assert r.positions.shape == gold.shape and r.n_faces == gfo.size - 1
    diag = np.linalg.norm(gold.max(0) - gold.min(0))
    assert nearest_distances(r.positions, gold).max() / diag < 1e-5
    assert nearest_distances(gold, r.positions).max() / diag < 1e-5


def pieces_alone(p, cv, fo, **settings):
    """Positions of every face subdivided on its own (a mesh cut into single faces)."""
    out = []
    for f in range(fo.size - 1):
        face = cv[fo[f]:fo[f + 1]]
        out.append(subdivide(p[face], np.arange(face.size), [0, face.size], **settings).positions)
    return np.concatenate(out)


def test_a_non_manifold_edge_stays_connected_as_a_sharp_crease():
    # Blender's modifier (OpenSubdiv): an edge of three faces is infinitely sharp,
    # its edge point is the midpoint, and the three faces share it
    p, cv, fo = read_obj("nonmanifold_edge.obj")  # three quads on edge 3-5 (0-based)
    r = subdivide(p, cv, fo, levels=2)
    assert any("1 edge(s) shared by more than two faces" in w for w in r.warnings)
    first = r.levels[0].topology
    assert r.positions.shape[0] == first.n_verts + first.n_edges + first.n_faces  # V + E + F
    # the edge's ends are non-manifold vertices: corners that stay
    assert np.array_equal(r.positions[[3, 5]], p[[3, 5]])
    # the edge's children stay one chain, on the straight edge
    on_edge = np.all(np.abs(r.positions[:, :2] - p[3, :2]) < 1e-12, axis=1)
    assert on_edge.sum() == 5  # the two ends and three points between them
    alone = pieces_alone(p, cv, fo, levels=2)
    assert nearest_distances(alone, r.positions).max() > 0.01  # not three separate pieces


def test_inconsistent_winding_is_kept_connected_as_a_crease_with_a_warning():
    p, cv, fo = quad_grid(2, 1)
    cv = cv.copy()
    cv[4:8] = cv[4:8][::-1]
    r = subdivide(p, cv, fo, levels=1)
    assert any("1 edge(s) between faces of opposite winding" in w for w in r.warnings)
    assert r.positions.shape[0] == 6 + 7 + 2  # connected along the flipped edge
    # the flipped edge (1-4) is a crease whose ends are corners: its points stay on it
    assert np.array_equal(r.positions[[1, 4]], p[[1, 4]])
    mid = 0.5 * (p[1] + p[4])
    assert np.min(np.linalg.norm(r.positions - mid, axis=1)) < 1e-12


def test_non_finite_positions_are_refused_naming_the_vertices():
    p, cv, fo = quad_grid(2, 2)
    p[4, 1] = np.nan
    p[7, 0] = np.inf
    with pytest.raises(SubdivisionError, match=r"2 vertex position\(s\) are not finite numbers \(vertices 4, 7\)"):
        subdivide(p, cv, fo, levels=1)


@pytest.mark.parametrize("settings, message", [
    (dict(scheme="DOO_SABIN"), "scheme must be one of LOOP, BUTTERFLY, CATMULL_CLARK; got 'DOO_SABIN'"),
    (dict(levels=2, normal_level=3), r"normal_level \(3\) must be between 0 and levels \(2\)"),
    (dict(levels=0), "levels must be at least 1"),
    (dict(blend_factor=float("nan")), "blend_factor must be finite"),
])
def test_invalid_settings_are_refused_with_a_precise_message(settings, message):
    with pytest.raises(SubdivisionError, match=message):
        subdivide(*quad_grid(1, 1), **settings)
