"""The one place for differences between Blender versions (4.2 and later).

Custom normals
    Blender 4.5 and later take custom normals as a generic attribute named
    ``custom_normal``; a ``FLOAT_VECTOR`` attribute on the ``POINT`` domain
    stores the exact float normals.  Blender 4.2 - 4.4 only have the compressed
    corner layer set by ``Mesh.normals_split_custom_set_from_vertices``
    (quantised: at most 0.13 degree from the asked normals, measured on a
    subdivided Suzanne).  The choice is made by feature, once per
    session, on a small temporary mesh: the attribute is written, and if
    Blender does not take it as custom normals (``Mesh.has_custom_normals``
    stays False) the older function is used.  (The test needs a mesh of its
    own: a mesh that already has the old corner layer reports custom normals
    whatever the attribute does.)

    The older functions take their argument as a Python sequence of
    sequences: Blender reads it item by item, twice (a check, then a copy).
    An (n, 3) numpy array costs a row view and a numpy scalar per read; a list
    of lists of Python floats (``ndarray.tolist()``) is read several times
    faster, and built fast when the cyclic garbage collector is paused (n new
    lists would set it off many times).  Measured by
    ``benchmarks/bench_custom_normals.py`` on bpy 4.2 and Blender 4.3.2
    (126k and 504k faces): the call with its argument 13-39% faster for one
    normal per vertex, 22-31% for one per corner; ``write_mesh`` 8-19%
    faster.  The stored normals are bit for bit the same (float32 values
    pass through Python floats exactly).  The list
    lives for the call only: about 150 bytes per normal (77 MB for 504k
    vertices).  Blender's own work (the corner fans and their encoding) is
    the rest of the call, and no argument avoids it.

Normals
    ``Mesh.corner_normals`` and ``Mesh.vertex_normals`` exist in every
    supported version; they are read here so that a future change has one
    place to go.
"""

import gc

import bpy
import numpy as np

from .names import CUSTOM_NORMAL

_attribute_normals = None  # found by has_attribute_custom_normals()


def has_attribute_custom_normals():
    """Whether this Blender takes a ``custom_normal`` attribute as custom normals.

    Returns
    -------
    bool
        True on Blender 4.5 and later; found once, on a temporary mesh.
    """
    global _attribute_normals
    if _attribute_normals is None:
        probe = bpy.data.meshes.new("subdivision_shading_probe")
        try:
            probe.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
            probe.attributes.new(CUSTOM_NORMAL, 'FLOAT_VECTOR', 'POINT')
            _attribute_normals = bool(probe.has_custom_normals)
        finally:
            bpy.data.meshes.remove(probe)
    return _attribute_normals


def _read_vectors(collection, count):
    """Read the ``vector`` property of a collection into a (count, 3) array."""
    values = np.empty(count * 3, dtype=np.float32)
    collection.foreach_get("vector", values)
    return values.reshape(count, 3)


def read_corner_normals(mesh):
    """The mesh's shading normal of every face corner.

    Parameters
    ----------
    mesh : bpy.types.Mesh

    Returns
    -------
    (C, 3) float32 array
        Includes custom normals when the mesh has them.
    """
    return _read_vectors(mesh.corner_normals, len(mesh.loops))


def read_vertex_normals(mesh):
    """The mesh's vertex normals.

    On Blender 4.5+ these are the custom normals where a point-domain
    ``custom_normal`` attribute exists; see :func:`read_surface_normals`.

    Parameters
    ----------
    mesh : bpy.types.Mesh

    Returns
    -------
    (V, 3) float32 array
    """
    return _read_vectors(mesh.vertex_normals, len(mesh.vertices))


def read_surface_normals(mesh, drop_custom=False):
    """Blender's vertex normals of the mesh's geometry, custom normals ignored.

    Blender 4.5+ returns a point-domain ``custom_normal`` attribute as the
    vertex normals.  Such a mesh loses that attribute first when
    ``drop_custom`` is set (the caller is about to write new custom normals);
    otherwise the normals are read from a temporary copy without it.

    Returns
    -------
    (V, 3) float32 array
    """
    attribute = mesh.attributes.get(CUSTOM_NORMAL)
    if attribute is None or attribute.domain != 'POINT' or not has_attribute_custom_normals():
        return read_vertex_normals(mesh)
    if drop_custom:
        mesh.attributes.remove(attribute)
        return read_vertex_normals(mesh)
    plain = mesh.copy()
    try:
        plain.attributes.remove(plain.attributes[CUSTOM_NORMAL])
        return read_vertex_normals(plain)
    finally:
        bpy.data.meshes.remove(plain)


def _remove_custom_normal_attribute(mesh):
    """Remove the ``custom_normal`` attribute if the mesh has one."""
    attribute = mesh.attributes.get(CUSTOM_NORMAL)
    if attribute is not None:
        mesh.attributes.remove(attribute)


def _set_custom_normal_attribute(mesh, normals, domain='POINT'):
    """Store exact custom normals as an attribute (Blender 4.5+).

    Parameters
    ----------
    mesh : bpy.types.Mesh
    normals : (V, 3) or (C, 3) float32 C-contiguous array
    domain : {'POINT', 'CORNER'}

    Returns
    -------
    bool
        False (and nothing changed) when this Blender has no attribute
        custom normals.
    """
    if not has_attribute_custom_normals():
        return False
    _remove_custom_normal_attribute(mesh)
    attribute = mesh.attributes.new(CUSTOM_NORMAL, 'FLOAT_VECTOR', domain)
    attribute.data.foreach_set("vector", normals.ravel())
    return True


def _as_lists(normals):
    """A (n, 3) float32 array as a list of n lists of 3 Python floats.

    The argument Blender 4.2 - 4.4's custom-normal functions read fastest
    (see the module's docstring).  The garbage collector is paused while the
    lists are made: ``tolist`` runs no Python code and holds the GIL, so
    nothing else sees the pause, and the lists hold only floats (no cycle).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        return normals.tolist()
    finally:
        if enabled:
            gc.enable()


def set_custom_normals(mesh, vertex_normals):
    """Give the mesh one custom normal per vertex.

    Parameters
    ----------
    mesh : bpy.types.Mesh
        Its faces should be smooth so the normals are not split.
    vertex_normals : (V, 3) array_like
        Unit normals, one per vertex.
    """
    normals = np.ascontiguousarray(vertex_normals, dtype=np.float32)
    if not _set_custom_normal_attribute(mesh, normals):
        mesh.normals_split_custom_set_from_vertices(_as_lists(normals.reshape(-1, 3)))


def set_custom_corner_normals(mesh, corner_normals):
    """Give every face corner its own custom normal (sharp edges split them).

    Parameters
    ----------
    mesh : bpy.types.Mesh
    corner_normals : (C, 3) array_like
        Unit normals, one per corner.
    """
    normals = np.ascontiguousarray(corner_normals, dtype=np.float32)
    if not _set_custom_normal_attribute(mesh, normals, 'CORNER'):
        mesh.normals_split_custom_set(_as_lists(normals.reshape(-1, 3)))
