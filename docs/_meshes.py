"""Mesh arrays for the docs scripts, numpy only: OBJ files and a pole patch.

Flat layout of the engine: ``positions`` (V, 3), ``corner_verts`` (C,),
``face_offsets`` (F + 1,).
"""

import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "tools"))
from objfile import read_obj  # noqa: E402,F401  (tools/objfile.py, shared with tests)


def pole_patch(valence, rings=4, radius=1.6, height=None, curvature=0.45, sphere=None):
    """A round quad-mesh disk with one interior vertex of the given valence at its centre.

    ``valence`` sectors, each a ``rings`` x ``rings`` grid of quads, meet at
    the centre.  Grid vertex (a, b) of sector j lies on ring max(a, b), and the
    2m + 1 vertices of ring m in a sector are spread evenly over the sector's
    angle, so the disk is round and every vertex but the centre and the outer
    corners has valence 4.  The vertices are lifted onto the parabolic
    cylinder z = curvature * x^2, whose exact reflection lines seen from above
    are straight; or, with ``sphere``, onto the sphere of that radius through
    the origin (constant curvature: every normal turns at the same rate);
    or, with ``height``, onto the paraboloid z = height * (1 - (r / radius)^2).

    Returns
    -------
    positions : (V, 3) float64
    corner_verts : (C,) int64
    face_offsets : (F + 1,) int64
    """
    k, n = valence, rings
    index, positions = {}, []

    def vertex(j, a, b):
        # (a, 0) of sector j is (0, a) of sector j - 1: one key per spoke point
        j %= k
        if a == 0 and b == 0:
            key, xy = ("centre",), (0.0, 0.0)
        else:
            if b == 0:
                key = ("spoke", j, a)
            elif a == 0:
                key = ("spoke", (j + 1) % k, b)
            else:
                key = ("cell", j, a, b)
            m = max(a, b)
            s = b if a == m else 2 * m - a  # position along the ring, 0 .. 2m
            theta = 2 * math.pi * (j + s / (2 * m)) / k
            xy = (m / n * math.cos(theta), m / n * math.sin(theta))
        if key not in index:
            index[key] = len(positions)
            positions.append(xy)
        return index[key]

    faces = [[vertex(j, a, b), vertex(j, a + 1, b), vertex(j, a + 1, b + 1), vertex(j, a, b + 1)]
             for j in range(k) for a in range(n) for b in range(n)]
    xy = np.array(positions) * radius
    if sphere is not None:
        z = np.sqrt(sphere ** 2 - np.sum(xy ** 2, axis=1)) - sphere
    elif height is None:
        z = curvature * xy[:, 0] ** 2
    else:
        z = height * (1 - (np.linalg.norm(xy, axis=1) / radius) ** 2)
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.arange(0, corner_verts.size + 1, 4, dtype=np.int64)
    return np.column_stack([xy, z]), corner_verts, face_offsets


def capped_cylinder(sides=8, segments=3, radius=1.0, height=2.0, inset=0.55):
    """A quad cylinder whose two caps are a ring of quads around an n-gon.

    Catmull-Clark turns each n-gon into a vertex of valence ``sides`` at the
    middle of a cap.

    Parameters
    ----------
    sides : int
        Vertices around.
    segments : int
        Quads along the height.
    inset : float
        Radius of the cap's n-gon, as a fraction of ``radius``.

    Returns
    -------
    positions : (V, 3) float64
    corner_verts : (C,) int64
    face_offsets : (F + 1,) int64
    """
    theta = 2 * math.pi * np.arange(sides) / sides
    circle = np.column_stack([np.cos(theta), np.sin(theta)])
    rings = [np.column_stack([radius * circle, np.full(sides, z)])
             for z in np.linspace(-height / 2, height / 2, segments + 1)]
    bottom = np.column_stack([inset * radius * circle, np.full(sides, -height / 2)])
    top = np.column_stack([inset * radius * circle, np.full(sides, height / 2)])
    positions = np.concatenate(rings + [bottom, top])
    ring = lambda r, i: r * sides + i % sides  # noqa: E731
    bottom0, top0 = (segments + 1) * sides, (segments + 2) * sides
    faces = [[ring(r, i), ring(r, i + 1), ring(r + 1, i + 1), ring(r + 1, i)]
             for r in range(segments) for i in range(sides)]
    faces += [[top0 + i, ring(segments, i), ring(segments, i + 1), top0 + (i + 1) % sides]
              for i in range(sides)]
    faces += [[bottom0 + (i + 1) % sides, ring(0, i + 1), ring(0, i), bottom0 + i]
              for i in range(sides)]
    faces += [list(range(top0, top0 + sides)), list(range(bottom0 + sides - 1, bottom0 - 1, -1))]
    corner_verts = np.array([v for f in faces for v in f], dtype=np.int64)
    face_offsets = np.concatenate(([0], np.cumsum([len(f) for f in faces]))).astype(np.int64)
    return positions, corner_verts, face_offsets
