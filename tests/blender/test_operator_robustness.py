"""Broken and extreme meshes through the operator: a result with a warning, or a
cancel that leaves everything as it was -- never an exception or a NaN."""

import bpy  # before numpy

import numpy as np
import pytest

from bpy_helpers import add_mesh_object
from meshes import read_obj
from objfile import faces_of

pytestmark = pytest.mark.usefixtures("clean_scene")


def from_file(name):
    p, cv, fo = read_obj(name)
    return add_mesh_object(name, p, faces_of(cv, fo))


def cone(k):
    angles = 2 * np.pi * np.arange(k) / k
    ring = [(np.cos(a), np.sin(a), 0.0) for a in angles]
    faces = [(0, 1 + i, 1 + (i + 1) % k) for i in range(k)]
    faces += [(k + 1, 1 + (i + 1) % k, 1 + i) for i in range(k)]
    return add_mesh_object("pole", [(0, 0, 1)] + ring + [(0, 0, -1)], faces)


def scaled_cube(scale):
    bpy.ops.mesh.primitive_cube_add(size=2 * scale)
    return bpy.context.object


def corner_normals(mesh):
    out = np.empty(len(mesh.loops) * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", out)
    return out.reshape(-1, 3)


CASES = {
    "bowtie vertex": (lambda: from_file("nonmanifold_vertex.obj"), "non-manifold mesh kept"),
    "flipped winding": (lambda: from_file("nonoriented_edge.obj"), "opposite winding"),
    "touching holes": (lambda: from_file("grid_holes.obj"), "non-manifold mesh kept"),
    "edge with three faces": (lambda: from_file("nonmanifold_edge.obj"), "more than two faces"),
    "duplicate face": (lambda: add_mesh_object("dup", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
                                           [(0, 1, 2), (0, 2, 3), (1, 2, 0)]), "duplicate face"),
    "zero-area face": (lambda: add_mesh_object("flat", [(0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 1, 0)],
                                           [(0, 1, 3), (0, 2, 1)]), None),
    "64-valent pole": (lambda: cone(64), None),
    "tiny cube": (lambda: scaled_cube(1e-8), None),
    "huge cube": (lambda: scaled_cube(1e8), None),
}


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY", "CATMULL_CLARK"])
@pytest.mark.parametrize("case", list(CASES))
def test_broken_and_extreme_meshes_give_finite_unit_normals(addon, capfd, case, scheme):
    make, warning = CASES[case]
    obj = make()
    assert bpy.ops.object.subdivision_shading(scheme=scheme, levels=2) == {'FINISHED'}
    n = corner_normals(obj.data)
    assert len(obj.data.polygons) > 0
    assert np.all(np.isfinite(n)) and np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-4)
    out = capfd.readouterr().out
    if warning is not None:
        assert warning in out


def test_tiny_and_huge_cubes_have_the_same_shape(addon):
    shapes = []
    for scale in (1e-8, 1e8):
        obj = scaled_cube(scale)
        bpy.ops.object.subdivision_shading(levels=2)
        p = np.empty(len(obj.data.vertices) * 3, np.float32)
        obj.data.attributes["position"].data.foreach_get("vector", p)
        shapes.append(p.reshape(-1, 3) / scale)
        bpy.data.objects.remove(obj)
    assert np.allclose(shapes[0], shapes[1], rtol=1e-5, atol=1e-6)
