"""Read an OBJ file into the engine's flat arrays (for tests, docs and benchmarks).

Only ``v``, ``vt`` and ``f`` lines are read; ``f`` entries may carry
``/vt/vn`` parts.  The add-on itself reads meshes through Blender, never
through this.
"""

import numpy as np


def _parse(path):
    positions, uvs, faces, face_uvs = [], [], [], []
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
                refs = [p.split("/") for p in parts[1:]]
                faces.append([int(r[0]) - 1 for r in refs])
                face_uvs.append([int(r[1]) - 1 if len(r) > 1 and r[1] else -1 for r in refs])
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.concatenate(([0], np.cumsum([len(f) for f in faces]))).astype(np.int64)
    corner_uv = np.array([i for f in face_uvs for i in f], dtype=np.int64)
    return (np.array(positions, dtype=np.float64), corner_verts, face_offsets,
            np.array(uvs, dtype=np.float64).reshape(-1, 2), corner_uv)


def read_obj(path):
    """Positions and faces of an OBJ file.

    Returns
    -------
    positions : (V, 3) float64
    corner_verts : (C,) int64
    face_offsets : (F + 1,) int64
    """
    return _parse(path)[:3]


def read_obj_uv(path):
    """Positions, faces and per-corner UVs (``vt``) of an OBJ file.

    Returns
    -------
    positions, corner_verts, face_offsets : as :func:`read_obj`
    corner_uvs : (C, 2) float64
    """
    positions, corner_verts, face_offsets, uvs, corner_uv = _parse(path)
    if corner_uv.size and corner_uv.min() < 0:
        raise ValueError(f"{path}: some face corners have no UV")
    return positions, corner_verts, face_offsets, uvs[corner_uv]


def faces_of(corner_verts, face_offsets):
    """The faces as lists of vertex indices (for ``Mesh.from_pydata``)."""
    return [corner_verts[a:b].tolist() for a, b in zip(face_offsets[:-1], face_offsets[1:])]
