"""Sharp edges: each side keeps its own subdivided normals; the children stay sharp."""

import numpy as np

from meshes import cube, read_obj
from ops_subdiv import subdivide

CUBE_EDGES = [(0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4),
              (0, 4), (1, 5), (2, 6), (3, 7)]


def coarse_face_normals(p, cv, fo):
    out = []
    for a, b in zip(fo[:-1], fo[1:]):
        q = p[cv[a:b]]
        n = np.cross(q[2] - q[0], q[3] - q[1])
        out.append(n / np.linalg.norm(n))
    return np.array(out)


def test_without_sharp_edges_corner_normals_are_the_vertex_normals():
    p, cv, fo = cube()
    r = subdivide(p, cv, fo, levels=2)
    assert r.sharp_edges is None
    assert np.array_equal(r.corner_normals, r.normals[r.corner_verts])


def test_a_cube_with_every_edge_sharp_shades_each_face_flat():
    p, cv, fo = cube()
    r = subdivide(p, cv, fo, levels=2, sharp_edges=CUBE_EDGES)
    face_n = coarse_face_normals(p, cv, fo)
    corner_face = np.repeat(r.face_origin, 4)
    assert np.allclose(r.corner_normals, face_n[corner_face], atol=1e-12)


def test_sharp_edge_children_stay_sharp_and_the_rest_is_smooth():
    p, cv, fo = cube()
    top = [(1, 3), (3, 7), (7, 5), (5, 1)]  # the x = +1 face's rim
    r = subdivide(p, cv, fo, levels=2, sharp_edges=top)
    assert r.sharp_edges.sum() == 4 * 4
    # corners at one vertex agree unless the vertex lies on a sharp edge
    on_sharp = np.zeros(r.positions.shape[0], bool)
    on_sharp[r.edges[r.sharp_edges].ravel()] = True
    for v in np.flatnonzero(~on_sharp):
        n = r.corner_normals[r.corner_verts == v]
        assert np.allclose(n, n[0])
    # and the two sides of a sharp edge differ
    v = np.flatnonzero(on_sharp)[0]
    n = r.corner_normals[r.corner_verts == v]
    assert np.abs(n - n[0]).max() > 0.1


def test_positions_do_not_depend_on_sharp_edges():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    plain = subdivide(p, cv, fo, levels=2)
    sharp = subdivide(p, cv, fo, levels=2, sharp_edges=[(cv[0], cv[1]), (cv[1], cv[2])])
    assert np.array_equal(plain.positions, sharp.positions)


def test_sharp_edges_are_part_of_the_plan():
    p, cv, fo = cube()
    first = subdivide(p, cv, fo, levels=1, sharp_edges=CUBE_EDGES[:4])
    again = subdivide(p, cv, fo, levels=1, sharp_edges=CUBE_EDGES[:4], plan=first.plan)
    other = subdivide(p, cv, fo, levels=1, sharp_edges=CUBE_EDGES[4:], plan=first.plan)
    assert again.plan is first.plan and other.plan is not first.plan


def test_reblend_with_sharp_edges_equals_a_fresh_run():
    p, cv, fo = read_obj("spot_control_mesh.obj")
    sharp = [(cv[0], cv[1]), (cv[1], cv[2]), (cv[2], cv[3])]
    r = subdivide(p, cv, fo, levels=2, sharp_edges=sharp).reblend(blend_factor=0.3)
    fresh = subdivide(p, cv, fo, levels=2, sharp_edges=sharp, blend_factor=0.3)
    assert np.allclose(r.corner_normals, fresh.corner_normals, atol=1e-12)
