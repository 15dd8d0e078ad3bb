"""Property-based tests of the engine on random polygon meshes, broken ones included.

Random faces may repeat vertices, duplicate each other, share an edge three
ways, meet at bowtie vertices, wind inconsistently or have zero area; the
engine must either subdivide them (after its documented clean-up) or raise
its own SubdivisionError -- nothing else.
"""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ops_subdiv import SubdivisionError, subdivide

SCHEMES = ["LOOP", "BUTTERFLY", "CATMULL_CLARK"]
coordinate = st.floats(-10, 10, allow_nan=False, allow_infinity=False, width=32)


@st.composite
def meshes(draw):
    scheme = draw(st.sampled_from(SCHEMES))
    n_verts = draw(st.integers(3, 10))
    sizes = st.just(3) if scheme != "CATMULL_CLARK" else st.integers(3, 5)
    face = sizes.flatmap(lambda m: st.lists(st.integers(0, n_verts - 1), min_size=m, max_size=m))
    faces = draw(st.lists(face, min_size=1, max_size=8))
    positions = np.array(draw(st.lists(st.tuples(coordinate, coordinate, coordinate),
                                       min_size=n_verts, max_size=n_verts)), dtype=float)
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.concatenate(([0], np.cumsum([len(f) for f in faces])))
    levels = draw(st.integers(1, 2))
    return scheme, positions, corner_verts, face_offsets, levels


def run(mesh, **extra):
    scheme, p, cv, fo, levels = mesh
    return subdivide(p, cv, fo, scheme=scheme, levels=levels, **extra)


def outcome(mesh, **extra):
    """The result, or None when the engine refused the mesh with its own error."""
    try:
        return run(mesh, **extra)
    except SubdivisionError:
        return None


PROPERTY = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@PROPERTY
@given(meshes())
def test_random_meshes_give_finite_output_with_unit_normals(mesh):
    r = outcome(mesh, averaging="SPHERICAL")
    if r is None:
        return
    assert np.all(np.isfinite(r.positions))
    for n in (r.normals, r.subdivided_normals, r.surface_normals):
        assert np.all(np.isfinite(n))
        assert np.allclose(np.linalg.norm(n, axis=1), 1.0)


@PROPERTY
@given(meshes())
def test_face_counts_follow_the_scheme(mesh):
    r = outcome(mesh)
    if r is None:
        return
    scheme, levels = mesh[0], mesh[4]
    base = r.plan.base
    if scheme == "CATMULL_CLARK":
        assert r.n_faces == base.n_corners * 4 ** (levels - 1)
    else:
        assert r.n_faces == base.n_faces * 4 ** levels


@PROPERTY
@given(meshes())
def test_butterfly_keeps_the_cleaned_base_vertices(mesh):
    scheme, p, cv, fo, levels = mesh
    r = outcome(("BUTTERFLY", p, cv, fo, levels)) if scheme != "CATMULL_CLARK" else None
    if r is None:
        return
    base = r.plan.per_vertex(p)
    assert np.array_equal(r.positions[: base.shape[0]], base)


def as_point_set(points):
    return points[np.lexsort(np.round(points, 6).T[::-1])]


@PROPERTY
@given(meshes(), st.randoms(use_true_random=False))
def test_renumbering_the_vertices_gives_the_same_surface(mesh, rnd):
    scheme, p, cv, fo, levels = mesh
    r = outcome(mesh)
    if r is None:
        return
    perm = np.arange(p.shape[0])
    rnd.shuffle(perm)
    inverse = np.argsort(perm)  # new index of old vertex i is inverse[i]
    q = subdivide(p[perm], inverse[cv], fo, scheme=scheme, levels=levels)
    assert q.positions.shape == r.positions.shape
    assert np.allclose(as_point_set(q.positions), as_point_set(r.positions), atol=1e-5)


@PROPERTY
@given(meshes(), st.floats(0, 2 * np.pi), st.floats(-5, 5))
def test_rigid_motions_commute_with_subdivision(mesh, angle, shift):
    scheme, p, cv, fo, levels = mesh
    r = outcome(mesh)
    if r is None:
        return
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    moved = subdivide(p @ rot.T + shift, cv, fo, scheme=scheme, levels=levels)
    assert np.allclose(moved.positions, r.positions @ rot.T + shift, atol=1e-8)
