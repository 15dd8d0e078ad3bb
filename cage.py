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

from .cache import content_digest, digest
from .names import (BLEND_WEIGHTS_ATTRIBUTE, CORNER_VERT, CUSTOM_NORMAL, POSITION,
                    VISUALIZE_ATTRIBUTES)

#: Suffix of a cage datablock's name.
CAGE_SUFFIX = " (cage)"

#: ID property on a cage: whether the mesh it was copied from had a fake user.
FAKE_USER_KEY = "subdivision_shading_fake_user"

#: Version tag of a stored result digest (``result_digest``); older files hold
#: :func:`mesh_digest` alone.
DIGEST_VERSION = "2"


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
    """:func:`mesh_digest` of a Blender mesh (positions and faces only)."""
    n_verts, n_corners = len(mesh.vertices), len(mesh.loops)
    positions = np.empty(n_verts * 3, dtype=np.float32)
    mesh.attributes[POSITION].data.foreach_get("vector", positions)
    corner_verts = np.empty(n_corners, dtype=np.int32)
    mesh.attributes[CORNER_VERT].data.foreach_get("value", corner_verts)
    return mesh_digest(positions, corner_verts)


# --- What a result carries: its digest -------------------------------------------

#: data type -> (foreach property, values per element, numpy dtype)
_LAYOUT = {
    'FLOAT': ("value", 1, np.float32), 'INT': ("value", 1, np.int32),
    'INT8': ("value", 1, np.int8), 'BOOLEAN': ("value", 1, bool),
    'FLOAT_VECTOR': ("vector", 3, np.float32), 'FLOAT2': ("vector", 2, np.float32),
    'INT32_2D': ("value", 2, np.int32), 'FLOAT_COLOR': ("color", 4, np.float32),
    'BYTE_COLOR': ("color", 4, np.float32), 'QUATERNION': ("value", 4, np.float32),
    'FLOAT4X4': ("value", 16, np.float32),
}

#: Attributes that are a state of the editor, not data: selection, hiding, and
#: the connectivity Blender derives from the faces (their count is hashed).
_STATE_ATTRIBUTES = frozenset({
    ".select_vert", ".select_edge", ".select_poly", ".hide_vert", ".hide_edge",
    ".hide_poly", ".uv_select_vert", ".uv_select_edge", ".uv_select_face",
    ".edge_verts", ".corner_edge",
})
_STATE_PREFIXES = (".vs.", ".es.")  # per-UV-map selection (Blender 4.2 - 4.x)

#: What a run writes anew every time (custom normals, blend weights), hashed apart
#: so that a blend-only re-run need not hash the rest; the viewport colours are
#: the add-on's own and not hashed at all (the Show buttons rewrite them).
_OURS = (CUSTOM_NORMAL, BLEND_WEIGHTS_ATTRIBUTE)
_UNHASHED = frozenset(VISUALIZE_ATTRIBUTES)
_GEOMETRY = frozenset({POSITION, CORNER_VERT})  # geometry_digest


def _attribute_values(attribute, count):
    prop, width, dtype = _LAYOUT[attribute.data_type]
    values = np.empty(count * width, dtype=dtype)
    attribute.data.foreach_get(prop, values)
    return values


def _domain_size(mesh, domain):
    return {'POINT': len(mesh.vertices), 'EDGE': len(mesh.edges),
            'FACE': len(mesh.polygons), 'CORNER': len(mesh.loops)}.get(domain)


def _hashed_attributes(mesh, names):
    """``(name, domain, type, values)`` of the named attributes, by name."""
    out = []
    for name in sorted(names):
        attribute = mesh.attributes.get(name)
        if attribute is None:
            continue
        count = _domain_size(mesh, attribute.domain)
        if attribute.data_type in _LAYOUT and count is not None:
            values = _attribute_values(attribute, count)
            if attribute.data_type == 'BOOLEAN' and not values.any():
                continue  # all False is no attribute (Edit Mode drops such a layer)
            out.append((name, attribute.domain, attribute.data_type, values))
        else:  # strings and the like: their presence at least
            out.append((name, attribute.domain, attribute.data_type, None))
    return out


def geometry_digest(mesh):
    """Hash of the positions and faces (with the element counts): checked before
    every run, as cheap as it gets (two bulk reads)."""
    return content_digest((read_digest(mesh), len(mesh.vertices), len(mesh.edges),
                           len(mesh.polygons), len(mesh.loops)))


def data_digest(obj, mesh):
    """Hash of the rest of what a run writes into the mesh, apart from what
    :func:`ours_digest` covers: every attribute (UV maps, colours, material
    indices, sharp edges, seams, creases ...), shape keys (positions and
    settings, not their animated values), vertex-group names and the material
    slots.  Vertex-group weights have no bulk read without making data; they are
    hashed apart (:func:`weights_digest`).
    """
    names = [attribute.name for attribute in mesh.attributes
             if attribute.name not in _STATE_ATTRIBUTES and attribute.name not in _OURS
             and attribute.name not in _UNHASHED and attribute.name not in _GEOMETRY
             and not attribute.name.startswith(_STATE_PREFIXES)]
    keys = []
    if mesh.shape_keys is not None:
        key = mesh.shape_keys
        for block in key.key_blocks:
            co = np.empty(len(block.data) * 3, dtype=np.float32)
            block.data.foreach_get("co", co)
            keys.append((block.name, co, block.relative_key.name, block.slider_min,
                         block.slider_max, block.mute, block.vertex_group,
                         block.interpolation))
        keys.append(key.use_relative)
    groups = [group.name for group in obj.vertex_groups] if obj is not None else []
    materials = [material.name if material is not None else "" for material in mesh.materials]
    return content_digest((_hashed_attributes(mesh, names), keys, groups, materials))


def ours_digest(mesh):
    """Hash of what every run writes anew: the custom normals (Blender 4.5+; 4.2 -
    4.4 keep them in a layer Python cannot read in bulk) and the blend weights."""
    return content_digest(_hashed_attributes(mesh, _OURS))


def weights_digest(weights):
    """Hash of vertex-group weights, (G, V) (0 where a vertex is not in a group)."""
    if weights is None:
        return "-"
    values = np.ascontiguousarray(weights, dtype=np.float32)
    values[values == 0] = 0  # -0.0 reads back as 0.0
    return digest(values)


#: The parts of a stored result digest, in order (after the version tag):
#: ``carried`` is the signature of the input data the run carried (UV maps,
#: attributes, shape keys, vertex groups of the cage), ``settings`` that of
#: every setting of the run.
DIGEST_PARTS = ("geometry", "data", "ours", "weights", "settings", "carried")


def compose_digest(**parts):
    """The ``result_digest`` stored on an object: its :data:`DIGEST_PARTS`, joined."""
    return "|".join((DIGEST_VERSION, *(parts[name] for name in DIGEST_PARTS)))


def split_digest(stored):
    """``{part: hash}`` of a stored digest (:data:`DIGEST_PARTS`), or None for an
    older one (:func:`mesh_digest` alone) or none."""
    parts = stored.split("|")
    if len(parts) != len(DIGEST_PARTS) + 1 or parts[0] != DIGEST_VERSION:
        return None
    return dict(zip(DIGEST_PARTS, parts[1:]))


def edited(obj, full=False, read_weights=None, geometry=True):
    """Whether the object's mesh differs from what the last run wrote.

    Parameters
    ----------
    obj : bpy.types.Object
        With a stored ``result_digest``.
    full : bool
        Compare the data (:func:`data_digest`) too, not only the positions, faces
        and normals: what a write that rewrites the data would lose.
    read_weights : callable, optional
        ``(obj, mesh) -> (G, V) array or None``: the vertex-group weights, compared
        only when given (reading them makes temporary data, which a panel's draw
        may not).
    geometry : bool
        Compare the positions, faces and normals (False: they were just checked).
    """
    stored = obj.subdivision_shading.result_digest
    mesh = obj.data
    parts = split_digest(stored)
    if parts is None:  # a file saved by an older version: positions and faces
        return read_digest(mesh) != stored
    if geometry and (geometry_digest(mesh) != parts["geometry"]
                     or ours_digest(mesh) != parts["ours"]):
        return True
    if full and data_digest(obj, mesh) != parts["data"]:
        return True
    if read_weights is not None and parts["weights"] != "-":
        return weights_digest(read_weights(obj, mesh)) != parts["weights"]
    return False


def is_ours(obj):
    """Whether the object's mesh is the one the last run wrote (its name is kept)."""
    props = obj.subdivision_shading
    return not props.result_name or obj.data.name == props.result_name


def cage_of(obj):
    """The cage mesh of an object, or None if it has none."""
    return obj.subdivision_shading.cage


def source_mesh(obj):
    """The mesh a run reads: the cage if the object has one, else its mesh."""
    cage = cage_of(obj)
    return cage if cage is not None else obj.data


def edited_message(obj, full=True, read_weights=None, geometry=True):
    """ERROR text, or None: the object's mesh is not what the last run wrote.

    Either the object was given another mesh (a run would overwrite it), or
    the subdivided mesh was edited since the last run: its positions, faces,
    normals and (``full``) attributes, UV maps, shape keys, vertex groups
    (weights only with ``read_weights``) or materials (see :func:`edited`).

    Parameters
    ----------
    obj : bpy.types.Object
        A mesh object with a cage.
    full, read_weights, geometry
        See :func:`edited`.
    """
    props = obj.subdivision_shading
    if props.cage is None or not props.result_digest:
        return None
    if not is_ours(obj):
        return (f"'{obj.name}' now has the mesh '{obj.data.name}', not '{props.result_name}' "
                f"that Subdivision Shading wrote; a run from its cage '{props.cage.name}' "
                f"would overwrite it. Use Keep Result to make '{obj.data.name}' the "
                f"original (the cage is deleted), or Restore Cage to go back to the "
                f"original ('{obj.data.name}' is kept)")
    if not edited(obj, full, read_weights, geometry):
        return None
    return (f"'{obj.name}' was edited after Subdivision Shading; a new run starts from "
            f"its cage '{props.cage.name}' and would lose those edits. Use Restore "
            f"Cage to go back to the original, or Keep Result to make the edited mesh "
            f"the new original")


def cage_users(mesh):
    """Objects that name ``mesh`` as their cage while using another mesh: a run that
    writes ``mesh`` would overwrite their original.

    (A deforming result keeps the cage as the object's own mesh: not counted.)
    """
    return [obj for obj in bpy.data.objects if obj.type == 'MESH'
            and obj.subdivision_shading.cage == mesh and obj.data != mesh]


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
    cage[FAKE_USER_KEY] = bool(mesh.use_fake_user)
    cage.use_fake_user = True
    return cage


def remember(objects, cage, result_digest, signature=("", "")):
    """Store the cage and what was written on the objects.

    Parameters
    ----------
    objects : list of bpy.types.Object
    cage : bpy.types.Mesh
    result_digest : str
        :func:`compose_digest` of the written mesh.
    signature : (str, str)
        Signatures of the written topology and data (``run.reusable``).

    Only values that differ are set (a property set tags the object for the
    depsgraph, and a handler that runs the operator would never settle).
    """
    topology, data = signature
    for obj in objects:
        props = obj.subdivision_shading
        values = (("cage", cage), ("result_digest", result_digest),
                  ("result_topology", topology), ("result_data", data),
                  ("result_name", obj.data.name if result_digest else ""),
                  ("editing_cage", False))
        for name, value in values:
            if getattr(props, name) != value:
                setattr(props, name, value)


def forget(props):
    """Clear what an object's stored properties know about its cage and result
    (and the last Live run's status, which told of that result)."""
    props.cage = None
    props.result_digest = props.result_topology = props.result_data = props.result_name = ""
    if props.status:
        props.status = ""


def _other_holders(cage, objects):
    """Objects outside ``objects`` that still name ``cage`` as their cage."""
    keep = {obj.as_pointer() for obj in objects}
    return [obj for obj in bpy.data.objects
            if obj.as_pointer() not in keep and obj.type == 'MESH'
            and obj.subdivision_shading.cage == cage]


def _restore_fake_user(mesh, cage):
    """Give ``mesh`` (made from ``cage``) the fake user its original had."""
    mesh.use_fake_user = bool(cage.get(FAKE_USER_KEY, False))
    if FAKE_USER_KEY in mesh:
        del mesh[FAKE_USER_KEY]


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


def _real_users(mesh):
    """Users of a mesh other than its fake user."""
    return mesh.users - int(mesh.use_fake_user)


def restore(obj):
    """Give ``obj`` (and every object sharing its mesh) its cage back.

    The subdivided mesh (the one the last run wrote, found by its name) is
    deleted when no other user is left, and the cage takes its name and its
    fake user (an asset's mesh stays one).  A mesh the object was given since
    is not the run's: it is kept, with a fake user if nothing else uses it.
    When other objects still name the same cage (e.g. a duplicate made after
    the run), the restored objects get a copy of the cage and the cage stays
    theirs.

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
    props = obj.subdivision_shading
    current = obj.data
    ours = is_ours(obj)
    result = current if ours else bpy.data.meshes.get(props.result_name)
    objects = sharing_objects(current, (cage,))  # not users of the mesh with another cage
    original_name = props.result_name or current.name
    others = _other_holders(cage, objects)
    restored = cage.copy() if others else cage
    for holder in objects:
        holder.data = restored
        forget(holder.subdivision_shading)
    if not others:
        restored.use_fake_user = False
    if not ours and _real_users(current) == 0:
        current.use_fake_user = True  # the artist's mesh: never dropped
    if result is not None and _real_users(result) == 0 and result != restored:
        _restore_fake_user(restored, cage)
        bpy.data.meshes.remove(result)
        restored.name = original_name
    elif FAKE_USER_KEY in restored:
        del restored[FAKE_USER_KEY]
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
