"""Meshes that are not clean manifolds: the engine's Catmull-Clark against Blender's modifier.

Bowties, a fan of faces around one vertex, edges of three or more faces, flipped
sheets, back-to-back faces, a quad with a repeated corner, touching holes, Suzanne
after Decimate, and creases on vertices with exactly two edges.  Blender's
Subdivision Surface modifier (OpenSubdiv, ``use_limit_surface=False``) keeps them
all connected; the engine must give the same vertices and faces (counts
included, coincident vertices counted), the same connected pieces, and positions
within 1e-6 of the bounding-box diagonal, for levels 1-3, both boundary rules,
with and without creases.  Blender numbers the result its own way, so the
vertices are compared as point sets.
"""

import bpy
import numpy as np
import pytest

from bpy_helpers import mesh_arrays, subsurf_arrays
from meshes import (back_to_back, bowtie, components, creased_grid, fin, flat, flower,
                    match_points, read_obj, repeated_corner)
from objfile import faces_of
from subdivision_shading.ops_subdiv import subdivide


def chain_fin(sheets):
    """``sheets`` strips of two quads along the chain 0-1-2, all running one way."""
    p, faces = [[0, 0, 0], [0, 0, 1], [0, 0, 2]], []
    for k in range(sheets):
        a = 2 * np.pi * k / sheets + 0.3
        b = len(p)
        p += [[np.cos(a), np.sin(a), z] for z in (0, 1.2, 2)]
        faces += [[0, b, b + 1, 1], [1, b + 1, b + 2, 2]]
    return (np.array(p, dtype=float), *flat(faces))


def decimated_suzanne():
    """Suzanne after Decimate (collapse, ratio 0.45): non-manifold edges and vertices."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.object
    mod = obj.modifiers.new("decimate", "DECIMATE")
    mod.ratio = 0.45
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = bpy.data.meshes.new_from_object(evaluated)
    bpy.data.objects.remove(obj)
    return mesh


MESHES = {
    "bowtie": bowtie,
    "fan around one vertex": flower,
    "edge of three faces": fin,
    "edge of four faces": lambda: fin(4),
    "chain of three sheets": lambda: chain_fin(3),
    "two sheets of opposite winding": lambda: chain_fin(2),
    "back-to-back faces": back_to_back,
    "repeated corner 4 3 5 5": repeated_corner,
    "creased 2x2 grid": lambda: creased_grid()[:3],
    "nonmanifold_edge.obj": lambda: read_obj("nonmanifold_edge.obj"),
    "nonmanifold_vertex.obj": lambda: read_obj("nonmanifold_vertex.obj"),
    "nonoriented_edge.obj": lambda: read_obj("nonoriented_edge.obj"),
    "grid_holes.obj": lambda: read_obj("grid_holes.obj"),
    "decimated Suzanne": decimated_suzanne,
}


def make_object(name):
    made = MESHES[name]()
    if isinstance(made, bpy.types.Mesh):
        mesh = made
    else:
        p, cv, fo = made
        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata(np.asarray(p).tolist(), [], faces_of(cv, fo))
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj



def add_creases(obj, name):
    """Edge and vertex creases on the mesh; returns them in the engine's units."""
    mesh = obj.data
    edges = np.empty(len(mesh.edges) * 2, np.int32)
    mesh.attributes[".edge_verts"].data.foreach_get("value", edges)
    edges = edges.reshape(-1, 2)
    if name == "creased 2x2 grid":
        # the border creased: its corners have exactly two edges, one of them softer
        border = {tuple(sorted(e)) for e in creased_grid()[3].tolist()}
        edge_crease = np.array([(1.0 if tuple(sorted(e)) != (0, 1) else 0.3)
                                if tuple(sorted(e)) in border else 0.0 for e in edges.tolist()])
        vert_crease = np.zeros(len(mesh.vertices))
    else:
        edge_crease = np.where(np.arange(len(edges)) % 3 == 0, 0.6, 0.0)
        edge_crease[1::7] = 1.0
        vert_crease = np.where(np.arange(len(mesh.vertices)) % 4 == 1, 0.4, 0.0)
    edge_crease, vert_crease = edge_crease.astype(np.float32), vert_crease.astype(np.float32)
    mesh.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set("value", edge_crease)
    mesh.attributes.new("crease_vert", 'FLOAT', 'POINT').data.foreach_set("value", vert_crease)
    # Blender's crease c is OpenSubdiv sharpness 10 c^2
    return (edges, 10.0 * edge_crease.astype(float) ** 2, 10.0 * vert_crease.astype(float) ** 2)


def blender_subsurf(obj, levels, boundary_smooth, use_creases):
    return subsurf_arrays(obj, levels, use_limit_surface=False, use_creases=use_creases,
                          boundary_smooth=boundary_smooth)


@pytest.mark.parametrize("creased", [False, True], ids=["smooth", "creased"])
@pytest.mark.parametrize("boundary_smooth", ["ALL", "PRESERVE_CORNERS"])
@pytest.mark.parametrize("name", list(MESHES))
def test_catmull_clark_equals_blenders_modifier_counts_included(clean_scene, name,
                                                                boundary_smooth, creased):
    obj = make_object(name)
    creases = add_creases(obj, name) if creased else None
    p, cv, fo = mesh_arrays(obj.data)
    diag = np.linalg.norm(p.max(0) - p.min(0))
    for levels in (1, 2, 3):
        ours = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=levels,
                         boundary_smooth=boundary_smooth, creases=creases,
                         use_limit_surface=False)
        bp, bcv, bfo = blender_subsurf(obj, levels, boundary_smooth, creased)
        assert ours.n_faces == bfo.size - 1, levels
        if len(obj.data.edges) < ours.plan.base.n_edges:
            # Blender 4.2 drops the degenerate edge (5, 5) of a repeated corner from its
            # mesh (5.x keeps it, as we do), so its result lacks the points on that
            # edge, which all sit on vertex 5: the same points, fewer coincident ones
            assert name == "repeated corner 4 3 5 5" and bpy.app.version < (5, 0, 0)
            gap = np.linalg.norm(ours.positions[:, None] - bp[None], axis=2)
            assert gap.min(axis=0).max() < 1e-6 * diag and gap.min(axis=1).max() < 1e-6 * diag
            continue
        assert ours.positions.shape == bp.shape, levels
        assert components(len(bp), bcv, bfo) == components(len(ours.positions),
                                                            ours.corner_verts, ours.face_offsets)
        assert match_points(ours.positions, bp, 1e-6 * diag) < 1e-6 * diag
        assert match_points(bp, ours.positions, 1e-6 * diag) < 1e-6 * diag


def test_the_creased_grid_keeps_its_corners_as_blender_does(clean_scene):
    # Blender gives a vertex with exactly two edges the smaller edge crease as its own
    obj = make_object("creased 2x2 grid")
    creases = add_creases(obj, "creased 2x2 grid")
    p, cv, fo = mesh_arrays(obj.data)
    ours = subdivide(p, cv, fo, levels=1, creases=creases, use_limit_surface=False)
    theirs = blender_subsurf(obj, 1, "ALL", True)[0]
    for corner in (2, 6, 8):  # both edges fully creased: pinned
        assert np.array_equal(ours.positions[corner], p[corner])
        assert np.min(np.linalg.norm(theirs - p[corner], axis=1)) < 1e-7
    assert np.linalg.norm(ours.positions[0] - p[0]) > 1e-3  # one edge softer: it moves


def test_decimated_suzanne_stays_connected_as_in_blender(clean_scene):
    obj = make_object("decimated Suzanne")
    p, cv, fo = mesh_arrays(obj.data)
    ours = subdivide(p, cv, fo, levels=1, use_limit_surface=False)
    theirs = blender_subsurf(obj, 1, "ALL", False)
    assert ours.positions.shape[0] == theirs[0].shape[0] == len(p) + len(obj.data.edges) + len(
        obj.data.polygons)
    assert any("shared by more than two faces" in w for w in ours.warnings)
