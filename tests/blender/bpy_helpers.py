"""Helpers of the Blender-side tests: make objects, run the operator, read mesh arrays."""

import os
import types

import bpy  # before numpy

import numpy as np
import pytest
from meshes import DATA, read_obj
from objfile import faces_of, read_obj_uv

#: Blender 4.5+ stores custom normals as exact floats (compat.py).
NEW_CUSTOM_NORMALS = bpy.app.version >= (4, 5, 0)


def add_cube(name="Cube"):
    """Add the default cube (with its UV map), selected and active."""
    bpy.ops.mesh.primitive_cube_add()
    obj = bpy.context.object
    obj.name = name
    return obj


def add_mesh_object(name, vertices, faces):
    """Add an object with a mesh built by ``from_pydata``, selected and active."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(vertices, [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.collection.objects.link(obj)
    select_only(obj)
    return obj


def select_only(*objects):
    """Select exactly these objects; the first becomes active."""
    bpy.context.view_layer.update()  # bases of newly linked objects exist only after
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    for obj in objects:
        obj.select_set(True)
    bpy.context.view_layer.objects.active = objects[0]


def positions(mesh):
    values = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["position"].data.foreach_get("vector", values)
    return values.reshape(-1, 3)


def corner_verts(mesh):
    values = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.attributes[".corner_vert"].data.foreach_get("value", values)
    return values


def face_offsets(mesh):
    offsets = np.empty(len(mesh.polygons) + 1, dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", offsets[:-1])
    offsets[-1] = len(mesh.loops)
    return offsets


def mesh_arrays(mesh):
    """Positions (float64), corner verts (int64) and face offsets of a mesh, the
    engine's layout (for comparing with Blender's own results)."""
    return (positions(mesh).astype(np.float64), corner_verts(mesh).astype(np.int64),
            face_offsets(mesh))


def primitive(kind):
    """A new primitive (``'cube'``, ``'monkey'``, ...) with Blender's defaults, active."""
    getattr(bpy.ops.mesh, f"primitive_{kind}_add")()
    return bpy.context.object


def creased_primitive(kind, crease, every=3):
    """A primitive with every ``every``-th edge and every 5th vertex creased by ``crease``.

    Returns
    -------
    obj, creased edges (S, 2), their creases (S,), every vertex's crease (V,)
        Blender's crease values (c in [0, 1]).
    """
    obj = primitive(kind)
    mesh = obj.data
    edges = np.empty(len(mesh.edges) * 2, np.int32)
    mesh.attributes[".edge_verts"].data.foreach_get("value", edges)
    edges = edges.reshape(-1, 2)
    chosen = np.arange(len(edges)) % every == 0
    values = np.where(chosen, crease, 0.0).astype(np.float32)
    mesh.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set("value", values)
    corners = np.where(np.arange(len(mesh.vertices)) % 5 == 0, crease, 0.0).astype(np.float32)
    mesh.attributes.new("crease_vert", 'FLOAT', 'POINT').data.foreach_set("value", corners)
    return obj, edges[chosen], values[chosen], corners


def data_object(name, uv=False):
    """An object (linked to the scene, not selected) with the mesh of an OBJ file in
    tests/data.

    Returns
    -------
    obj : bpy.types.Object
        With ``uv``, the file's UVs as the corner UV map "UV", and then also the file's
        ``(positions, corner_verts, face_offsets, uv)`` after it.
    """
    if uv:
        p, cv, fo, corner_uv = read_obj_uv(os.path.join(DATA, name))
    else:
        p, cv, fo = read_obj(name)
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(p.tolist(), [], faces_of(cv, fo))
    if uv:
        mesh.uv_layers.new(name="UV")
        mesh.attributes["UV"].data.foreach_set("vector", corner_uv.astype(np.float32).ravel())
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return (obj, p, cv, fo, corner_uv) if uv else obj


def _subsurf(obj, levels, read, **modifier_settings):
    """``read(evaluated mesh)`` with Blender's Subdivision Surface modifier on ``obj``
    (added, evaluated, removed).  ``modifier_settings`` are set on the modifier; the
    others keep Blender's defaults."""
    mod = obj.modifiers.new("oracle", "SUBSURF")
    mod.levels = levels
    for name, value in modifier_settings.items():
        setattr(mod, name, value)
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    try:
        return read(evaluated.to_mesh())
    finally:
        evaluated.to_mesh_clear()
        obj.modifiers.remove(mod)


def subsurf_arrays(obj, levels, **modifier_settings):
    """Blender's Subdivision Surface modifier on ``obj``: the evaluated mesh as
    :func:`mesh_arrays` (e.g. ``use_limit_surface=False``)."""
    return _subsurf(obj, levels, mesh_arrays, **modifier_settings)


def subsurf_uv_difference(obj, result, result_uv, levels, **modifier_settings):
    """Blender's Subdivision Surface modifier on a :func:`data_object` with UVs: the
    largest difference of its corner UVs from the engine's (:func:`worst_corner_uv_difference`)."""
    return _subsurf(obj, levels, lambda mesh: worst_corner_uv_difference(result, result_uv, mesh),
                    **modifier_settings)


def nearest_index(ours, theirs):
    """For each row of ``ours``, the index of the nearest row of ``theirs`` (a KD-tree)."""
    from mathutils.kdtree import KDTree

    tree = KDTree(theirs.shape[0])
    for i, co in enumerate(theirs):
        tree.insert(co, i)
    tree.balance()
    return np.array([tree.find(co)[1] for co in ours])


def worst_corner_uv_difference(result, result_uv, mesh, uv_name="UV"):
    """Largest difference between the engine's corner UVs and a Blender mesh's.

    Vertices are paired by position and faces by their centres, so Blender's own
    vertex and face order may differ from the engine's.

    Parameters
    ----------
    result : ops_subdiv.SubdivisionResult
    result_uv : (C, 2) float
        The result's UVs per corner.
    mesh : bpy.types.Mesh
        Blender's result, with the UV map ``uv_name``.
    """
    bp, bcv, bfo = mesh_arrays(mesh)
    buv = np.empty(len(mesh.loops) * 2, np.float32)
    mesh.attributes[uv_name].data.foreach_get("vector", buv)
    buv = buv.reshape(-1, 2)
    vmap = nearest_index(result.positions, bp)

    def centre(pos, cv, fo):
        return np.add.reduceat(pos[cv], fo[:-1], axis=0) / np.diff(fo)[:, None]

    fmap = nearest_index(centre(result.positions, result.corner_verts, result.face_offsets),
                         centre(bp, bcv, bfo))
    worst = 0.0
    for f in range(result.n_faces):
        theirs = {int(bcv[k]): buv[k] for k in range(bfo[fmap[f]], bfo[fmap[f] + 1])}
        for c in range(result.face_offsets[f], result.face_offsets[f + 1]):
            worst = max(worst, np.abs(theirs[int(vmap[result.corner_verts[c]])]
                                      - result_uv[c]).max())
    return worst


def corner_normals(mesh):
    values = np.empty(len(mesh.loops) * 3, dtype=np.float32)
    mesh.corner_normals.foreach_get("vector", values)
    return values.reshape(-1, 3)


def assert_normals_close(got, want):
    """Stored custom normals against expected ones.

    Exact floats on Blender 4.5+; 4.2-4.4 store them compressed (about 0.5 deg).
    """
    if NEW_CUSTOM_NORMALS:
        np.testing.assert_allclose(got, want, atol=1e-5)
    else:
        angle = np.degrees(np.arccos(np.clip(np.sum(got * want, axis=1), -1, 1)))
        assert angle.max() < 1.0


def uv_values(mesh, name):
    values = np.empty(len(mesh.loops) * 2, dtype=np.float32)
    mesh.attributes[name].data.foreach_get("vector", values)
    return values.reshape(-1, 2)


def snapshot(mesh):
    """What an untouched mesh must still have."""
    return len(mesh.vertices), len(mesh.polygons), positions(mesh).copy()


def assert_untouched(mesh, before):
    n_verts, n_faces, pos = before
    assert len(mesh.vertices) == n_verts
    assert len(mesh.polygons) == n_faces
    np.testing.assert_array_equal(positions(mesh), pos)


def engine_result(mesh, **settings):
    """The engine run directly on the mesh's arrays."""
    from subdivision_shading.ops_subdiv import Settings, subdivide
    return subdivide(positions(mesh), corner_verts(mesh), face_offsets(mesh),
                     Settings(**settings))


def run(**props):
    return bpy.ops.object.subdivision_shading(**props)


def run_expect_error(**props):
    """Run the operator expecting an ERROR report; return its text."""
    with pytest.raises(RuntimeError) as info:
        run(**props)
    return str(info.value)


class FakeLayout:
    """A stand-in for ``bpy.types.UILayout`` that records what a panel draws.

    ``record`` maps every drawn property name to whether the row or column
    drawing it is active; ``labels`` and ``operators`` (shared by all
    sub-layouts) list the label texts and operator idnames in order, and
    ``panels`` the ids of the layout panels.  ``open_panels`` says whether
    layout panels are drawn open (Blender gives a closed panel no body).
    """

    def __init__(self, record, parent=None, open_panels=True):
        self.record, self.parent, self.active = record, parent, True
        self.open_panels = parent.open_panels if parent is not None else open_panels
        self.panels = parent.panels if parent is not None else []
        self.use_property_split = self.use_property_decorate = False
        self.scale_y = 1.0
        self.labels = parent.labels if parent is not None else []
        self.operators = parent.operators if parent is not None else []

    def _is_active(self):
        return self.active and (self.parent is None or self.parent._is_active())

    def column(self, **_kw):
        return FakeLayout(self.record, self)

    row = box = split = column

    def prop(self, data, name, **_kw):
        assert name in data.bl_rna.properties, name
        self.record[name] = self._is_active()

    def prop_search(self, data, name, *_args, **_kw):
        self.prop(data, name)

    def label(self, text="", **_kw):
        self.labels.append(text)

    def separator(self, **_kw):
        pass

    def panel(self, idname, default_closed=False):
        self.panels.append((idname, default_closed))
        header = FakeLayout(self.record, self)
        return header, (FakeLayout(self.record, self) if self.open_panels else None)

    def menu(self, idname, **_kw):
        assert hasattr(bpy.types, idname), idname
        self.operators.append(idname)

    def operator(self, idname, **_kw):
        module, name = idname.split(".")
        getattr(getattr(bpy.ops, module), name).get_rna_type()  # raises if unknown
        self.operators.append(idname)
        return types.SimpleNamespace()
