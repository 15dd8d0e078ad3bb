"""Small meshes for the tests, in the engine's flat layout (positions, corner_verts, face_offsets)."""

import os

import numpy as np

import objfile  # tools/objfile.py (tests/conftest.py puts tools/ on the path; bpy-free)

DATA = os.path.join(os.path.dirname(__file__), "data")


def flat(faces):
    """Polygon list -> (corner_verts, face_offsets)."""
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.concatenate(([0], np.cumsum([len(f) for f in faces])))
    return corner_verts, face_offsets


def read_obj(name):
    """Positions and polygons of an OBJ file in tests/data."""
    return objfile.read_obj(os.path.join(DATA, name))


def tetrahedron():
    p = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    return (p, *flat([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]))


def octahedron():
    p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    faces = [[4, 0, 2], [4, 2, 1], [4, 1, 3], [4, 3, 0], [5, 2, 0], [5, 1, 2], [5, 3, 1], [5, 0, 3]]
    return (p, *flat(faces))


def icosahedron():
    t = (1 + 5 ** 0.5) / 2
    p = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    faces = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
             [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
             [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    return (p, *flat(faces))


def cube():
    p = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return (p, *flat(faces))


def quad_grid(nx, ny):
    """A planar (z = 0) grid of nx by ny unit quads, counter-clockwise seen from +z."""
    xs, ys = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="xy")
    p = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1).astype(float)
    idx = lambda i, j: j * (nx + 1) + i  # noqa: E731
    faces = [[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]
             for j in range(ny) for i in range(nx)]
    return (p, *flat(faces))


def triangle_grid(nx, ny):
    """A planar regular triangle grid (every interior vertex has valence 6)."""
    xs, ys = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="xy")
    # shear rows so triangles are equilateral: a regular lattice
    p = np.stack([xs.ravel() + 0.5 * ys.ravel(), ys.ravel() * 3 ** 0.5 / 2,
                  np.zeros(xs.size)], axis=1)
    idx = lambda i, j: j * (nx + 1) + i  # noqa: E731
    faces = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [[a, b, d], [b, c, d]]
    return (p, *flat(faces))


def match_vertices(a, b, tolerance=1e-9):
    """Index array ``order`` with ``b[order] ~= a`` (the mesh's vertices must be
    distinct): every point of ``a`` has a point of ``b`` within ``tolerance``
    (relative to the size of ``b``).  Numpy only: candidates are found along a
    projection (a match within the tolerance is within it there too)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    limit = tolerance * max(1.0, np.abs(b).max())
    direction = np.array([0.5773, 0.5774, 0.5773])
    sort = np.argsort(b @ direction)
    projected = (b @ direction)[sort]
    lo = np.searchsorted(projected, a @ direction - limit, side="left")
    hi = np.searchsorted(projected, a @ direction + limit, side="right")
    assert np.all(hi > lo), "a point has no match within the tolerance"
    order = np.empty(len(a), dtype=np.int64)
    for i in range(len(a)):  # candidate windows hold one point or a few
        candidates = sort[lo[i]:hi[i]]
        distances = np.linalg.norm(b[candidates] - a[i], axis=1)
        order[i] = candidates[distances.argmin()]
        assert distances.min() <= limit
    assert np.unique(order).size == order.size
    return order
