"""Meshes as files bring them: split along hard edges, per-face normals, Butterfly's flips.

* :func:`ops_subdiv.cleanup.join_coincident` joins the vertices that exporters
  split along hard edges (a cube as six separate quads), and returns the joined
  edges to keep sharp, so the result is closed and shades as the input did.
* :func:`ops_subdiv.sharp.faceted_warning` says when nearly every edge is sharp
  (an import with one normal per face), with the fix.
* :func:`ops_subdiv.normals.flipped_faces` counts the faces Butterfly turns inside
  out, for the warning of :func:`ops_subdiv.normals.flipped_warning`.
"""

import numpy as np
import pytest

from meshes import components, cube, quad_grid, read_obj, triangle_grid
from ops_subdiv import SubdivisionError, Topology, subdivide
from ops_subdiv.cleanup import join_coincident
from ops_subdiv.normals import flipped_faces, flipped_warning
from ops_subdiv.sharp import faceted_warning


def split(p, cv, fo):
    """Every face with its own vertices (what a per-face-normal export stores)."""
    return p[cv], np.arange(cv.size), fo


def refined(*args, **settings):
    return subdivide(*args, use_limit_surface=False, **settings)


# --- join_coincident --------------------------------------------------------------------

def test_a_cube_of_six_separate_quads_is_joined_into_a_closed_cube_with_its_edges_sharp():
    p, cv, fo = cube()
    sp, scv, sfo = split(p, cv, fo)
    j = join_coincident(sp, scv, sfo)
    assert j.positions.shape == (8, 3) and j.n_joined == 16
    assert np.array_equal(j.positions[j.vertex_map], sp)  # every input vertex stays put
    assert np.array_equal(np.diff(j.face_offsets), np.diff(sfo))
    assert len(j.sharp_edges) == 12  # every edge of the cube was a seam
    r = refined(j.positions, j.corner_verts, j.face_offsets, levels=2, sharp_edges=j.sharp_edges)
    assert components(len(r.positions), r.corner_verts, r.face_offsets) == 1
    whole = refined(p, cv, fo, levels=2)
    assert np.allclose(np.sort(r.positions, axis=0), np.sort(whole.positions, axis=0))
    # each face keeps its own flat normal along the joined (sharp) edges
    assert r.sharp_edges.sum() == 12 * 4


def test_nothing_to_join_keeps_the_mesh_and_its_numbering():
    p, cv, fo = read_obj("hand_lowres.obj")
    j = join_coincident(p, cv, fo)
    assert j.n_joined == 0 and len(j.sharp_edges) == 0
    assert np.array_equal(j.positions, p) and np.array_equal(j.corner_verts, cv)
    assert np.array_equal(j.vertex_map, np.arange(len(p)))
    assert np.array_equal(j.kept, np.arange(len(p)))
    assert not np.shares_memory(j.positions, p)  # the caller's array stays the caller's


def test_vertices_within_the_tolerance_are_joined_and_farther_ones_are_not():
    p, cv, fo = quad_grid(20, 20)
    sp, scv, sfo = split(p, cv, fo)
    noisy = sp + np.random.default_rng(2).uniform(-1e-6, 1e-6, sp.shape)
    assert join_coincident(noisy, scv, sfo).n_joined == 0  # exact match only
    j = join_coincident(noisy, scv, sfo, tolerance=1e-4)
    assert j.positions.shape[0] == len(p)
    assert len(j.sharp_edges) == 2 * 20 * 19  # every edge between two faces
    assert components(len(j.positions), j.corner_verts, j.face_offsets) == 1


def test_the_joined_groups_keep_the_first_vertex_and_the_order_of_first_appearance():
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]], float)
    cv, fo = np.array([0, 1, 2, 3, 4, 5]), np.array([0, 3, 6])
    j = join_coincident(p, cv, fo)
    assert j.vertex_map.tolist() == [0, 1, 2, 1, 3, 2]
    assert j.sharp_edges.tolist() == [[1, 2]]


def test_pieces_that_only_touch_at_a_point_are_not_joined():
    # two separate quads whose corners meet at one position (no shared edge)
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [1, 1, 0], [2, 1, 0], [2, 2, 0], [1, 2, 0]], float)
    j = join_coincident(p, np.arange(8), np.array([0, 4, 8]))
    assert j.n_joined == 0 and np.array_equal(j.vertex_map, np.arange(8))


def test_a_point_contact_next_to_a_shared_edge_joins_only_the_edge():
    # quads A and B share an edge (split), quad C touches B's far corner at a point
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [1, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0],
                  [2, 1, 0], [3, 1, 0], [3, 2, 0], [2, 2, 0]], float)
    j = join_coincident(p, np.arange(12), np.array([0, 4, 8, 12]))
    assert j.n_joined == 2 and j.vertex_map[4] == 1 and j.vertex_map[7] == 2
    assert j.vertex_map[8] != j.vertex_map[6]  # the point contact stays apart


def test_kept_names_the_first_input_vertex_of_every_joined_vertex():
    p, cv, fo = cube()
    sp, scv, sfo = split(p, cv, fo)
    j = join_coincident(sp, scv, sfo)
    assert np.array_equal(j.vertex_map[j.kept], np.arange(len(j.positions)))
    assert np.all(j.kept[j.vertex_map] <= np.arange(len(sp)))  # the group's first
    assert np.array_equal(sp[j.kept], j.positions)


def face_corner_normals(p, cv, fo):
    """Each corner the normal of its face (Newell's, normalized): a faceted file's normals."""
    n = np.zeros((len(fo) - 1, 3))
    for f in range(len(fo) - 1):
        ring = p[cv[fo[f]:fo[f + 1]]]
        n[f] = np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.repeat(n, np.diff(fo), axis=0)


def test_joined_edges_whose_two_sides_have_one_normal_are_joined_smooth():
    # a grid split into two halves along x = 10 (a UV seam), the file's normals all +z:
    # the seam's 20 edges are joined and none of them is kept sharp
    p, cv, fo = quad_grid(20, 20)
    column = np.tile(np.arange(20), 20)  # every face's x cell
    right = np.repeat(column >= 10, 4)
    sp = np.concatenate([p, p[p[:, 0] == 10]])
    extra = {v: len(p) + k for k, v in enumerate(np.flatnonzero(p[:, 0] == 10))}
    scv = np.array([extra[v] if r and v in extra else v for v, r in zip(cv, right)])
    j = join_coincident(sp, scv, fo)
    assert j.n_joined == 21 and len(j.sharp_edges) == 20  # without normals: all sharp
    up = np.tile([0.0, 0.0, 1.0], (len(scv), 1))
    smooth = join_coincident(sp, scv, fo, corner_normals=up)
    assert smooth.n_joined == 21 and len(smooth.sharp_edges) == 0


def test_joined_edges_whose_sides_have_different_normals_stay_sharp():
    p, cv, fo = cube()
    sp, scv, sfo = split(p, cv, fo)
    j = join_coincident(sp, scv, sfo, corner_normals=face_corner_normals(sp, scv, sfo))
    assert len(j.sharp_edges) == 12  # 90 degrees at every edge of the cube


def test_the_seam_angle_decides_between_smooth_and_sharp():
    # two faces of a slightly folded strip, 1 degree apart, each with its flat normal
    a = np.radians(1.0)
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [1, 0, 0], [2, 0, np.sin(a)], [2, 1, np.sin(a)], [1, 1, 0]], float)
    cv, fo = np.arange(8), np.array([0, 4, 8])
    normals = face_corner_normals(p, cv, fo)
    assert len(join_coincident(p, cv, fo, corner_normals=normals).sharp_edges) == 0
    assert len(join_coincident(p, cv, fo, corner_normals=normals,
                               seam_angle=0.5).sharp_edges) == 1


def test_join_coincident_refuses_corner_normals_of_the_wrong_shape():
    p, cv, fo = cube()
    sp, scv, sfo = split(p, cv, fo)
    with pytest.raises(SubdivisionError):
        join_coincident(sp, scv, sfo, corner_normals=np.zeros((3, 3)))


def test_join_coincident_refuses_bad_positions():
    with pytest.raises(SubdivisionError):
        join_coincident(np.full((3, 3), np.nan), [0, 1, 2], [0, 3])


# --- faceted_warning --------------------------------------------------------------------

def all_edges(cv, fo):
    nxt = np.arange(1, cv.size + 1)
    nxt[fo[1:] - 1] = fo[:-1]
    return np.unique(np.sort(np.stack([cv, cv[nxt]], axis=1), axis=1), axis=0)


def test_nearly_every_edge_sharp_gives_the_faceted_warning_with_the_fix():
    p, cv, fo = read_obj("hand_lowres.obj")
    edges = all_edges(cv, fo)
    text = faceted_warning(len(p), cv, fo, edges[: int(0.9 * len(edges))])
    assert text is not None and "Use Sharp Edges" in text and "Keep Sharp Edges off" in text
    assert faceted_warning(len(p), cv, fo, edges[: int(0.5 * len(edges))]) is None
    assert faceted_warning(len(p), cv, fo, None) is None


def test_a_small_mesh_with_every_edge_sharp_on_purpose_gets_no_warning():
    p, cv, fo = cube()
    assert faceted_warning(len(p), cv, fo, all_edges(cv, fo)) is None


# --- Butterfly's flipped faces ----------------------------------------------------------

def jittered_grid():
    p, cv, fo = triangle_grid(8, 8)
    p = p.copy()
    p[:, :2] += np.random.default_rng(0).normal(0, 0.25, (len(p), 2))
    return p, cv, fo


def brute_force_flips(p, cv, fo, r):
    tri = lambda q, c: np.cross(q[c[1::3]] - q[c[0::3]], q[c[2::3]] - q[c[0::3]])  # noqa: E731
    coarse, fine = tri(p, cv), tri(r.positions, r.corner_verts)
    return int(np.sum(np.einsum("ij,ij->i", fine, coarse[r.face_origin]) < 0))


@pytest.mark.parametrize("levels", [1, 2])
def test_flipped_faces_are_those_whose_normal_points_against_the_input_face(levels):
    p, cv, fo = jittered_grid()
    r = refined(p, cv, fo, scheme="BUTTERFLY", levels=levels)
    n = flipped_faces(r.plan.base, p, r.plan.final, r.face_origin, r.positions)
    assert n == brute_force_flips(p, cv, fo, r) and n > 0
    loop = refined(p, cv, fo, scheme="LOOP", levels=levels)
    assert flipped_faces(loop.plan.base, p, loop.plan.final, loop.face_origin,
                         loop.positions) < n


def test_flipped_faces_are_counted_the_same_in_small_blocks(monkeypatch):
    # the count goes a block of fine faces at a time: blocks of 3 faces (9 corners), so
    # blocks end inside the faces of one base face, give the brute force's count
    import ops_subdiv.normals as normals
    p, cv, fo = jittered_grid()
    r = refined(p, cv, fo, scheme="BUTTERFLY", levels=2)
    monkeypatch.setattr(normals, "CORNER_BLOCK", 9)
    n = normals.flipped_faces(r.plan.base, p, r.plan.final, r.face_origin, r.positions)
    assert n == brute_force_flips(p, cv, fo, r) and n > 0


def test_the_flip_warning_names_the_count_and_what_to_do():
    assert flipped_warning(0, 100) == []
    (text,) = flipped_warning(31, 2048)
    assert "31 of 2048 faces inside out" in text and "Loop" in text and "lower level" in text


def test_quads_are_counted_too():
    p, cv, fo = cube()
    r = refined(p, cv, fo, levels=2)
    assert flipped_faces(r.plan.base, p, r.plan.final, r.face_origin, r.positions) == 0
    # against the same faces wound the other way, every refined face is inside out
    reversed_faces = np.concatenate([cv[a:b][::-1] for a, b in zip(fo[:-1], fo[1:])])
    assert flipped_faces(Topology(len(p), reversed_faces, fo), p, r.plan.final, r.face_origin,
                         r.positions) == r.n_faces


def test_butterfly_reports_its_inside_out_faces_in_the_result_warnings():
    p, cv, fo = jittered_grid()
    r = refined(p, cv, fo, scheme="BUTTERFLY", levels=2)
    (text,) = [w for w in r.warnings if "inside out" in w]
    assert f"{brute_force_flips(p, cv, fo, r)} of {r.n_faces} faces inside out" in text
    assert not any("inside out" in w for w in refined(p, cv, fo, scheme="LOOP", levels=2).warnings)
    assert not any("inside out" in w for w in refined(p, cv, fo, scheme="BUTTERFLY", levels=2,
                                                       geometry="FLAT").warnings)
