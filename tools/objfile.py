"""Read an OBJ file into the engine's flat arrays (for tests, docs and benchmarks).

Only ``v`` and ``f`` lines are read; ``f`` entries may carry ``/vt/vn`` parts.
The add-on itself reads meshes through Blender, never through this.
"""

import numpy as np


def read_obj(path):
    """Positions and faces of an OBJ file.

    Returns
    -------
    positions : (V, 3) float64
    corner_verts : (C,) int64
    face_offsets : (F + 1,) int64
    """
    positions, faces = [], []
    with open(path) as fh:
        for line in fh:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                positions.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                faces.append([int(p.split("/")[0]) - 1 for p in parts[1:]])
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.concatenate(([0], np.cumsum([len(f) for f in faces]))).astype(np.int64)
    return np.array(positions, dtype=np.float64), corner_verts, face_offsets


def faces_of(corner_verts, face_offsets):
    """The faces as lists of vertex indices (for ``Mesh.from_pydata``)."""
    return [corner_verts[a:b].tolist() for a, b in zip(face_offsets[:-1], face_offsets[1:])]


def read_obj_uv(path):
    """Positions, faces and per-corner UVs (``vt``) of an OBJ file.

    Returns
    -------
    positions : (V, 3) float64
    corner_verts : (C,) int64
    face_offsets : (F + 1,) int64
    corner_uvs : (C, 2) float64
    """
    positions, faces, uvs, face_uvs = [], [], [], []
    with open(path) as fh:
        for line in fh:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                positions.append([float(x) for x in parts[1:4]])
            elif parts[0] == "vt":
                uvs.append([float(x) for x in parts[1:3]])
            elif parts[0] == "f":
                faces.append([int(p.split("/")[0]) - 1 for p in parts[1:]])
                face_uvs.append([int(p.split("/")[1]) - 1 for p in parts[1:]])
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.concatenate(([0], np.cumsum([len(f) for f in faces]))).astype(np.int64)
    corner_uvs = np.array(uvs, dtype=np.float64)[[i for f in face_uvs for i in f]]
    return np.array(positions, dtype=np.float64), corner_verts, face_offsets, corner_uvs
