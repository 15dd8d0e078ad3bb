"""The cage: the original mesh an object was subdivided from.

Like a modifier, Subdivision Shading keeps the artist's mesh.  The first run
on an object copies its mesh into a **cage** datablock (with a fake user, so
it is saved in the .blend) and writes the subdivided mesh into the object's
own mesh, which keeps its name, materials and users.  Every later run reads
the cage, never the subdivided mesh, so runs never compound.

The object remembers its cage in ``Object.subdivision_shading.cage`` and a
digest of the mesh it was given (``result_digest``).  When the object's mesh
no longer matches that digest, the artist edited the subdivided mesh: a run
from the cage would throw those edits away, so it is refused with a message
that names the two ways out (Restore Cage, Keep Result).

Restoring puts the cage back as the object's mesh (every object that shares
the subdivided mesh gets it) and deletes the subdivided mesh when nothing else
uses it.
"""

import bpy
import numpy as np

from .cache import digest
from .names import CORNER_VERT, POSITION

#: Suffix of a cage datablock's name.
CAGE_SUFFIX = " (cage)"


def mesh_digest(positions, corner_verts):
    """Content hash of a mesh's positions and faces.

    Parameters
    ----------
    positions : (V, 3) or (3V,) float array
    corner_verts : (C,) int array

    Returns
    -------
    str
    """
    return digest(np.asarray(positions, dtype=np.float32).reshape(-1, 3),
                  np.asarray(corner_verts, dtype=np.int32).ravel())


def read_digest(mesh):
    """:func:`mesh_digest` of a Blender mesh."""
    n_verts, n_corners = len(mesh.vertices), len(mesh.loops)
    positions = np.empty(n_verts * 3, dtype=np.float32)
    mesh.attributes[POSITION].data.foreach_get("vector", positions)
    corner_verts = np.empty(n_corners, dtype=np.int32)
    mesh.attributes[CORNER_VERT].data.foreach_get("value", corner_verts)
    return mesh_digest(positions, corner_verts)


def cage_of(obj):
    """The cage mesh of an object, or None if it has none."""
    return obj.subdivision_shading.cage


def source_mesh(obj):
    """The mesh a run reads: the cage if the object has one, else its mesh."""
    cage = cage_of(obj)
    return cage if cage is not None else obj.data


def edited_message(obj):
    """ERROR text, or None: the subdivided mesh was edited since the last run.

    Parameters
    ----------
    obj : bpy.types.Object
        A mesh object with a cage.
    """
    props = obj.subdivision_shading
    if props.cage is None or not props.result_digest:
        return None
    if read_digest(obj.data) == props.result_digest:
        return None
    return (f"'{obj.name}' was edited after Subdivision Shading; a new run starts from "
            f"its cage '{props.cage.name}' and would lose those edits. Use Restore "
            f"Cage to go back to the original, or Keep Result to make the edited mesh "
            f"the new original")


def make_cage(mesh):
    """Copy a mesh into a new cage datablock with a fake user.

    Parameters
    ----------
    mesh : bpy.types.Mesh
        The object's mesh before its first run.

    Returns
    -------
    bpy.types.Mesh
        The copy (with its shape keys), named ``<mesh name> (cage)``.
    """
    cage = mesh.copy()
    cage.name = mesh.name + CAGE_SUFFIX
    cage.use_fake_user = True
    return cage


def remember(objects, cage, result_digest, signature=("", "")):
    """Store the cage and what was written on the objects.

    Parameters
    ----------
    objects : list of bpy.types.Object
    cage : bpy.types.Mesh
    result_digest : str
        :func:`mesh_digest` of the written mesh.
    signature : (str, str)
        Signatures of the written topology and data (``operators.reusable``).
    """
    for obj in objects:
        props = obj.subdivision_shading
        if props.cage != cage:
            props.cage = cage
        props.result_digest = result_digest
        props.result_topology, props.result_data = signature
        props.editing_cage = False


def forget(props):
    """Clear what an object's stored properties know about its cage and result."""
    props.cage = None
    props.result_digest = props.result_topology = props.result_data = ""


def _other_holders(cage, objects):
    """Objects outside ``objects`` that still name ``cage`` as their cage."""
    keep = {obj.as_pointer() for obj in objects}
    return [obj for obj in bpy.data.objects
            if obj.as_pointer() not in keep and obj.type == 'MESH'
            and obj.subdivision_shading.cage == cage]


def release(cage, objects):
    """Forget the cage on ``objects``; delete it when nothing else uses it.

    Parameters
    ----------
    cage : bpy.types.Mesh
    objects : list of bpy.types.Object
    """
    for obj in objects:
        forget(obj.subdivision_shading)
    if not _other_holders(cage, objects):
        cage.use_fake_user = False
        if cage.users == 0:
            bpy.data.meshes.remove(cage)


def sharing_objects(mesh, cages):
    """Every object whose data is ``mesh`` and whose cage is one of ``cages``.

    ``cages`` may hold None: objects without a cage (a run's cage belongs to
    every user of the written mesh that had none or the run's own).
    """
    return [obj for obj in bpy.data.objects if obj.data == mesh
            and obj.subdivision_shading.cage in cages]


def restore(obj):
    """Give ``obj`` (and every object sharing its mesh) its cage back.

    The subdivided mesh is deleted when no other user is left.  When other
    objects still name the same cage (e.g. a duplicate made after the run),
    the restored objects get a copy of the cage and the cage stays theirs.

    Parameters
    ----------
    obj : bpy.types.Object
        A mesh object with a cage.

    Returns
    -------
    bpy.types.Mesh
        The restored mesh, now the object's data.
    """
    cage = cage_of(obj)
    result = obj.data
    objects = sharing_objects(result, (cage,))  # not users of the mesh with another cage
    original_name = result.name
    others = _other_holders(cage, objects)
    restored = cage.copy() if others else cage
    for holder in objects:
        holder.data = restored
        forget(holder.subdivision_shading)
    if not others:
        restored.use_fake_user = False
    if result.users == 0:
        bpy.data.meshes.remove(result)
        restored.name = original_name
    return restored


def keep_result(obj):
    """Make the object's current mesh final: forget (and delete) its cage.

    Parameters
    ----------
    obj : bpy.types.Object
        A mesh object with a cage.
    """
    cage = cage_of(obj)
    release(cage, sharing_objects(obj.data, (cage,)))
