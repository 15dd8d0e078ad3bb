"""Meshes as files bring them, through the operator: split vertices, faceted and authored normals.

* ``join_split_vertices`` (on by default) joins the vertices a file split along its
  hard edges and UV seams, so the pieces are subdivided as one closed surface (as
  Blender's modifier gives the merged mesh); the joined edges whose two sides have
  different normals stay sharp, so the result shades as the input did.
* Nearly every edge sharp (a file with one normal per face) gets a WARNING with the fix.
* ``normal_weighting='AUTO'`` (the default) keeps a mesh's authored custom normals as
  the base normals, and ignores custom normals that are only the face normals.
"""

import bpy  # before numpy

import numpy as np
import pytest

from bpy_helpers import (add_mesh_object, corner_normals, mesh_arrays, nearest_index, run,
                         select_only, subsurf_arrays)
from meshes import components

pytestmark = pytest.mark.usefixtures("clean_scene")

CUBE_VERTS = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
CUBE_FACES = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def last_reports():
    from subdivision_shading import run as run_module
    return run_module.LAST_RUN.reports


def split_cube(name="Split"):
    """A cube stored as six separate quads (24 vertices), as a glTF or PLY file has it."""
    verts = [CUBE_VERTS[v] for face in CUBE_FACES for v in face]
    faces = [tuple(range(4 * f, 4 * f + 4)) for f in range(6)]
    return add_mesh_object(name, verts, faces)


def pieces(mesh):
    p, cv, fo = mesh_arrays(mesh)
    return components(len(p), cv, fo)


def test_a_split_cube_comes_out_closed_with_blenders_positions_of_the_merged_cube():
    obj = split_cube()
    select_only(obj)
    run()
    merged = add_mesh_object("Merged", CUBE_VERTS, CUBE_FACES)
    want, _, want_fo = subsurf_arrays(merged, 2)  # limit surface on, its default
    got, cv, fo = mesh_arrays(obj.data)
    assert pieces(obj.data) == 1
    assert (len(got), len(fo)) == (len(want), len(want_fo))  # counts as Blender's
    gap = np.linalg.norm(got - want[nearest_index(got, want)], axis=1).max()
    assert gap < 1e-6 * np.sqrt(12)


def test_the_joined_cube_keeps_its_hard_edges_flat_shaded_as_the_input():
    obj = split_cube()
    select_only(obj)
    run()
    mesh = obj.data
    face_normal = np.empty(len(mesh.polygons) * 3, dtype=np.float32)
    mesh.polygons.foreach_get("normal", face_normal)
    sizes = np.diff(mesh_arrays(mesh)[2])
    flat = np.repeat(face_normal.reshape(-1, 3), sizes, axis=0)
    # every coarse face is flat: its side of each hard edge keeps the face's own normal
    coarse = np.array([np.sign(n) * (np.abs(n) > 0.5) for n in flat])
    angle = np.degrees(np.arccos(np.clip(np.sum(corner_normals(mesh) * coarse, axis=1), -1, 1)))
    assert angle.max() < 1.0


def test_join_split_vertices_off_subdivides_each_piece_alone():
    obj = split_cube()
    select_only(obj)
    run(join_split_vertices=False)
    assert pieces(obj.data) == 6


def test_a_split_cube_reports_the_joined_vertices():
    obj = split_cube()
    select_only(obj)
    run()
    text = " ".join(t for _, t in last_reports())
    assert "16 split vertices" in text and "12 joined edge(s)" in text


def test_a_mesh_without_split_vertices_is_bit_identical_with_join_on_and_off():
    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
    on = bpy.context.object
    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
    off = bpy.context.object
    select_only(on)
    run(join_split_vertices=True)
    select_only(off)
    run(join_split_vertices=False)
    for a, b in zip(mesh_arrays(on.data), mesh_arrays(off.data)):
        np.testing.assert_array_equal(a, b)


def uv_seam_grid(name="Seam"):
    """A 6x6 grid whose right half has its own copies of the middle column (a UV seam),
    with custom normals all +z on both sides (as a glTF file stores them)."""
    n = 6
    verts = [(i, j, 0.0) for j in range(n + 1) for i in range(n + 1)]
    copy = {}
    for j in range(n + 1):
        copy[j * (n + 1) + n // 2] = len(verts)
        verts.append((n // 2, j, 0.0))
    faces = []
    for j in range(n):
        for i in range(n):
            quad = [j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1,
                    (j + 1) * (n + 1) + i]
            if i >= n // 2:
                quad = [copy.get(v, v) for v in quad]
            faces.append(tuple(quad))
    obj = add_mesh_object(name, verts, faces)
    obj.data.shade_smooth()
    obj.data.normals_split_custom_set([(0.0, 0.0, 1.0)] * len(obj.data.loops))
    return obj


def test_a_uv_seam_with_one_normal_on_both_sides_is_joined_smooth():
    obj = uv_seam_grid()
    select_only(obj)
    run()
    assert pieces(obj.data) == 1
    text = " ".join(t for _, t in last_reports())
    assert "7 split vertices" in text and "joined edge(s)" not in text
    sharp = obj.data.attributes.get("sharp_edge")
    if sharp is not None:
        values = np.zeros(len(obj.data.edges), dtype=bool)
        sharp.data.foreach_get("value", values)
        assert not values.any()


def test_joined_copies_with_different_weights_are_reported():
    obj = split_cube()
    group = obj.vertex_groups.new(name="Grip")
    group.add([0], 1.0, 'REPLACE')  # one copy of a corner weighted, its other copies not
    select_only(obj)
    run()
    warnings = [t for level, t in last_reports() if level == 'WARNING']
    assert any("vertex group weights" in t for t in warnings)


def test_nearly_every_edge_sharp_gets_a_warning_with_the_fix():
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3)
    obj = bpy.context.object
    mesh = obj.data
    mesh.shade_smooth()
    sharp = mesh.attributes.new("sharp_edge", 'BOOLEAN', 'EDGE')
    sharp.data.foreach_set("value", np.ones(len(mesh.edges), dtype=bool))
    select_only(obj)
    run()
    warnings = [t for level, t in last_reports() if level == 'WARNING']
    assert any("480 edges between two faces are marked sharp" in t
               and "Use Sharp Edges" in t for t in warnings)


def test_a_few_sharp_edges_get_no_faceted_warning():
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3)
    obj = bpy.context.object
    mesh = obj.data
    mesh.shade_smooth()
    marks = np.zeros(len(mesh.edges), dtype=bool)
    marks[:40] = True
    mesh.attributes.new("sharp_edge", 'BOOLEAN', 'EDGE').data.foreach_set("value", marks)
    select_only(obj)
    run()
    assert not any("marked sharp" in t for _, t in last_reports())


def authored_sphere(name):
    """A smooth UV sphere whose custom normals lean 20 degrees off its own (authored)."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    obj = bpy.context.object
    obj.name = name
    mesh = obj.data
    mesh.shade_smooth()
    p, cv, _ = mesh_arrays(mesh)
    lean = p[cv] / np.linalg.norm(p[cv], axis=1, keepdims=True) + np.array([0.36, 0.0, 0.0])
    lean /= np.linalg.norm(lean, axis=1, keepdims=True)
    mesh.normals_split_custom_set([tuple(n) for n in lean])
    return obj


def test_auto_weighting_keeps_authored_custom_normals_as_the_base_normals():
    auto, custom = authored_sphere("Auto"), authored_sphere("Custom")
    angle = authored_sphere("Angle")
    select_only(auto)
    run()  # normal_weighting 'AUTO' is the default
    assert any("its own custom normals are the base normals" in t for _, t in last_reports())
    select_only(custom)
    run(normal_weighting='CUSTOM')
    select_only(angle)
    run(normal_weighting='ANGLE')
    a, c, g = (corner_normals(o.data) for o in (auto, custom, angle))
    np.testing.assert_allclose(a, c, atol=1e-6)
    gap = np.degrees(np.arccos(np.clip(np.sum(a * g, axis=1), -1, 1)))
    assert np.median(gap) > 5  # the authored lean is kept, not recomputed


def test_auto_weighting_ignores_custom_normals_that_are_the_face_normals():
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    auto = bpy.context.object
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    angle = bpy.context.object
    for obj in (auto, angle):
        mesh = obj.data
        mesh.shade_smooth()
        face_normal = np.empty(len(mesh.polygons) * 3, dtype=np.float32)
        mesh.polygons.foreach_get("normal", face_normal)
        per_corner = np.repeat(face_normal.reshape(-1, 3), np.diff(mesh_arrays(mesh)[2]), 0)
        mesh.normals_split_custom_set([tuple(n) for n in per_corner])
    select_only(auto)
    run()
    assert any("its custom normals are its face normals" in t for _, t in last_reports())
    select_only(angle)
    run(normal_weighting='ANGLE')
    np.testing.assert_allclose(corner_normals(auto.data), corner_normals(angle.data), atol=1e-6)
