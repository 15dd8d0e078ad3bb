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


# --- meshes that are not clean manifolds (issue 16: as Blender's modifier takes them) ---

def bowtie():
    """Two quads that share only vertex 2 (a non-manifold vertex), not in one plane."""
    p = np.array([[-1, -1, 0], [0, -1, 0], [0, 0, 0], [-1, 0, 0], [1, 0, 0.3], [1, 1, 0.2],
                  [0, 1, 0.1]], dtype=float)
    return (p, *flat([[0, 1, 2, 3], [2, 4, 5, 6]]))


def flower(petals=5):
    """``petals`` quads around vertex 0, each sharing only vertex 0 with the others."""
    p, faces = [[0.0, 0.0, 0.0]], []
    for k in range(petals):
        a = 2 * np.pi * k / petals
        d, t = np.array([np.cos(a), np.sin(a), 0.0]), np.array([-np.sin(a), np.cos(a), 0.0])
        first = len(p)
        p += [list(d + 0.3 * t), list(1.6 * d + [0, 0, 0.2 * k]), list(d - 0.3 * t)]
        faces.append([0, first, first + 1, first + 2])
    return (np.array(p), *flat(faces))


def fin(sheets=3):
    """``sheets`` strips of two quads on the edge (0, 1): a non-manifold edge, with
    every other sheet wound the other way."""
    p, faces = [[0, 0, 0], [0, 0, 1]], []
    for k in range(sheets):
        a = 2 * np.pi * k / sheets
        x, y = np.cos(a), np.sin(a)
        b = len(p)
        p += [[x, y, 0], [x, y, 1], [2 * x, 2 * y, 0.1], [2 * x, 2 * y, 1.1]]
        faces += [[0, b, b + 1, 1][::(1 if k % 2 == 0 else -1)], [b, b + 2, b + 3, b + 1]]
    return (np.array(p, dtype=float), *flat(faces))


def back_to_back():
    """A quad and the same quad wound the other way: a closed, two-sided sheet."""
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]], dtype=float)
    return (p, *flat([[0, 1, 2, 3], [3, 2, 1, 0]]))


def repeated_corner():
    """A 2 x 1 strip and above it a quad written ``4 3 5 5`` (a degenerate quad)."""
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.1], [0, 1, 0], [1, 1, 0.2], [0.5, 2, 0.3],
                  [2, 1.2, 0]], dtype=float)
    return (p, *flat([[0, 3, 4, 1], [1, 4, 6, 2], [4, 3, 5, 5]]))


def creased_grid():
    """A 2 x 2 quad grid (centre raised) and its 8 boundary edges, to crease: the
    corners have exactly two edges."""
    p, cv, fo = quad_grid(2, 2)
    p[4, 2] = 0.5
    border = np.array([[0, 1], [1, 2], [2, 5], [5, 8], [8, 7], [7, 6], [6, 3], [3, 0]])
    return p, cv, fo, border


def triangulated(p, corner_verts, face_offsets):
    """Every face split into a fan of triangles from its first corner."""
    tris = [[corner_verts[a], corner_verts[a + k], corner_verts[a + k + 1]]
            for a, b in zip(face_offsets[:-1], face_offsets[1:]) for k in range(1, b - a - 1)]
    return (p, *flat(tris))


def components(n_verts, corner_verts, face_offsets):
    """Number of connected pieces of the faces (vertices in no face not counted)."""
    cv = np.asarray(corner_verts)
    nxt = np.arange(1, cv.size + 1)
    nxt[np.asarray(face_offsets[1:]) - 1] = face_offsets[:-1]
    a, b = cv, cv[nxt]
    label = np.arange(n_verts)
    while True:
        before = label.copy()
        np.minimum.at(label, a, label[b])
        np.minimum.at(label, b, label[a])
        label = label[label]
        if np.array_equal(label, before):
            return np.unique(label[cv]).size


def match_points(a, b, tolerance):
    """Whether the point sets ``a`` and ``b`` are the same, coincident points
    counted: every point of ``a`` is paired with its own point of ``b`` within
    ``tolerance`` (absolute).  Returns the largest distance of a pair."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    direction = np.array([0.5773, 0.5774, 0.5773])
    sort = np.argsort(b @ direction)
    projected = (b @ direction)[sort]
    lo = np.searchsorted(projected, a @ direction - tolerance, side="left")
    hi = np.searchsorted(projected, a @ direction + tolerance, side="right")
    used = np.zeros(len(b), dtype=bool)
    worst = 0.0
    for i in np.argsort(hi - lo, kind="stable"):  # the most constrained points first
        candidates = sort[lo[i]:hi[i]]
        candidates = candidates[~used[candidates]]
        assert candidates.size, f"point {i} of {len(a)} has no unpaired match within {tolerance}"
        d = np.linalg.norm(b[candidates] - a[i], axis=1)
        k = d.argmin()
        assert d[k] <= tolerance, f"point {i} is {d[k]} from its nearest unpaired match"
        used[candidates[k]] = True
        worst = max(worst, float(d[k]))
    return worst


def vertex_mask(mesh, row, **settings):
    """The weights of every coarse vertex in output vertex ``row`` of ``subdivide(mesh,
    **settings)``: each coarse vertex's unit x pushed through alone (subdivision is linear,
    and old vertices keep their index).  For the engine tier (imports ops_subdiv)."""
    from ops_subdiv import subdivide
    p, cv, fo = mesh
    n = p.shape[0]
    out = np.empty(n)
    for j in range(n):
        delta = np.zeros((n, 3))
        delta[j, 0] = 1.0
        out[j] = subdivide(delta, cv, fo, **settings).positions[row, 0]
    return out
