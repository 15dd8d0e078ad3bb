"""Generic mesh attributes and shape keys carried through the subdivision.

An artist's colours, masks, weights and expressions must survive the
operator.  Every user attribute on the point, corner and face domain, and
every shape key, goes through the same plan as the positions:

* **point** attributes: the scheme's stencils, like the positions (linear
  interpolation with ``geometry='FLAT'``);
* **corner** attributes (face-varying): linear inside each coarse face, like
  UV maps;
* **face** attributes: copied to the child faces;
* **shape keys**: every key's positions through the same stencils as the
  mesh's positions, so each expression is the subdivision of its own cage;
* **vertex groups**: every group's weights through the same stencils, written
  back in bulk by converting float attributes (Blender's own "Convert
  Attribute" to vertex group), so a rig's armature weights survive.

Integer and boolean values are interpolated as numbers and rounded (a
boolean is true where most of its neighbourhood is).  Edge attributes are not
carried yet (they are reported).
"""

import bpy

from dataclasses import dataclass

import numpy as np

#: data type -> (foreach property, values per element, numpy dtype)
LAYOUT = {
    'FLOAT': ("value", 1, np.float32),
    'FLOAT_VECTOR': ("vector", 3, np.float32),
    'FLOAT2': ("vector", 2, np.float32),
    'FLOAT_COLOR': ("color", 4, np.float32),
    'BYTE_COLOR': ("color", 4, np.float32),
    'QUATERNION': ("value", 4, np.float32),
    'INT': ("value", 1, np.int32),
    'INT8': ("value", 1, np.int8),
    'INT32_2D': ("value", 2, np.int32),
    'BOOLEAN': ("value", 1, bool),
}
CARRIED_DOMAINS = ('POINT', 'CORNER', 'FACE')

#: The float attribute a vertex group is written through (then renamed).
TEMPORARY_GROUP_NAME = "__subdivision_shading_group__"


@dataclass
class Attribute:
    """One attribute's values, one row per element of its domain."""

    name: str
    domain: str
    data_type: str
    values: np.ndarray  # (n, width)


@dataclass
class ShapeKey:
    """One shape key: its positions and the settings to restore."""

    name: str
    positions: np.ndarray  # (V, 3) float32
    value: float
    slider_min: float
    slider_max: float
    mute: bool
    relative_key: str
    vertex_group: str
    interpolation: str


def carried(attribute):
    """Whether an attribute of this domain and type is carried."""
    return attribute.domain in CARRIED_DOMAINS and attribute.data_type in LAYOUT


def read_attributes(mesh, skip):
    """The carried user attributes of a mesh (names in ``skip`` and internal
    ``.`` names left out).

    Returns
    -------
    list of Attribute
    """
    counts = {'POINT': len(mesh.vertices), 'CORNER': len(mesh.loops),
              'FACE': len(mesh.polygons)}
    out = []
    for attribute in mesh.attributes:
        if attribute.name.startswith(".") or attribute.name in skip or not carried(attribute):
            continue
        prop, width, dtype = LAYOUT[attribute.data_type]
        values = np.empty(counts[attribute.domain] * width, dtype=dtype)
        attribute.data.foreach_get(prop, values)
        out.append(Attribute(attribute.name, attribute.domain, attribute.data_type,
                             values.reshape(-1, width)))
    return out


def _cast(values, data_type):
    """Interpolated float values back to the attribute's own type."""
    dtype = LAYOUT[data_type][2]
    if dtype is bool:
        return values >= 0.5
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        return np.clip(np.rint(values), info.min, info.max).astype(dtype)
    if data_type == 'BYTE_COLOR':
        values = np.clip(values, 0.0, 1.0)
    return values.astype(dtype)


def carry(attribute, result, corner_source, face_source, vertex_rule):
    """An attribute's values on the subdivided mesh.

    Parameters
    ----------
    attribute : Attribute
    result : ops_subdiv.SubdivisionResult
    corner_source, face_source : (C_in,), (F_in,) int
        The mesh corner / face of every corner / face the engine got (they
        differ from the identity when the mesh was triangulated).
    vertex_rule : {'SUBDIVISION', 'LINEAR'}

    Returns
    -------
    Attribute
    """
    v = attribute.values
    if attribute.domain == 'POINT':
        out = result.interpolate_vertices(v.astype(np.float64), rule=vertex_rule)
    elif attribute.domain == 'CORNER':
        out = result.interpolate_corners(v[corner_source].astype(np.float64))
    else:
        out = v[face_source][result.face_origin]
    return Attribute(attribute.name, attribute.domain, attribute.data_type,
                     _cast(np.asarray(out), attribute.data_type))


def write_attributes(mesh, attributes):
    """Create the carried attributes on the written mesh."""
    for a in attributes:
        existing = mesh.attributes.get(a.name)
        if existing is not None:
            mesh.attributes.remove(existing)
        prop = LAYOUT[a.data_type][0]
        mesh.attributes.new(a.name, a.data_type, a.domain).data.foreach_set(
            prop, np.ascontiguousarray(a.values).ravel())


def read_shape_keys(mesh):
    """Every shape key of a mesh, with its settings (empty list if none)."""
    if mesh.shape_keys is None:
        return []
    out = []
    for kb in mesh.shape_keys.key_blocks:
        co = np.empty(len(kb.data) * 3, dtype=np.float32)
        kb.data.foreach_get("co", co)
        out.append(ShapeKey(kb.name, co.reshape(-1, 3), kb.value, kb.slider_min,
                            kb.slider_max, kb.mute, kb.relative_key.name, kb.vertex_group,
                            kb.interpolation))
    return out


def carry_shape_keys(keys, result, vertex_rule):
    """Every key's positions through the plan of ``result``."""
    return [ShapeKey(k.name, result.interpolate_vertices(k.positions.astype(np.float64),
                                                         rule=vertex_rule).astype(np.float32),
                     k.value, k.slider_min, k.slider_max, k.mute, k.relative_key,
                     k.vertex_group, k.interpolation)
            for k in keys]


def keep_shape_key_state(mesh):
    """A copy of the mesh's shape-key datablock, holding what recreating the keys
    would lose: its animation (drivers, the action and its slot), relative or
    absolute keys and the evaluation time.  None without shape keys.

    Give it to :func:`write_shape_keys`, which takes those over and removes it.
    """
    return mesh.shape_keys.copy() if mesh.shape_keys is not None else None


def _restore_shape_key_state(key, saved):
    """Give the new shape-key datablock what the old one had (see keep_shape_key_state)."""
    key.use_relative = saved.use_relative
    key.eval_time = saved.eval_time
    old = saved.animation_data
    if old is not None:
        new = key.animation_data_create()
        for fcurve in old.drivers:
            new.drivers.from_existing(src_driver=fcurve)
        if old.action is not None:
            new.action = old.action
            slot = getattr(old, "action_slot", None)  # Blender 4.4+: slotted actions
            if slot is not None and getattr(new, "action_slot", slot) != slot:
                new.action_slot = slot
        new.action_extrapolation = old.action_extrapolation
        new.action_blend_type = old.action_blend_type
        new.action_influence = old.action_influence


def discard_shape_key_state(saved):
    """Remove the copy made by :func:`keep_shape_key_state` (if not removed yet)."""
    if saved is None:
        return
    try:
        saved.name
    except ReferenceError:  # removed already
        return
    bpy.data.batch_remove([saved])


def write_shape_keys(obj, keys, saved=None):
    """Recreate the shape keys on ``obj``'s (already written) mesh, in order.

    ``saved`` (from :func:`keep_shape_key_state`, taken before the old keys were
    cleared) gives the new datablock the old one's animation and settings; it is
    removed afterwards.
    """
    if not keys:
        discard_shape_key_state(saved)
        return
    blocks = {}
    for k in keys:
        kb = obj.shape_key_add(name=k.name, from_mix=False)
        kb.data.foreach_set("co", np.ascontiguousarray(k.positions).ravel())
        blocks[k.name] = kb
    for k in keys:
        kb = blocks[k.name]
        kb.slider_min, kb.slider_max = k.slider_min, k.slider_max
        kb.value, kb.mute, kb.interpolation = k.value, k.mute, k.interpolation
        kb.vertex_group = k.vertex_group
        if k.relative_key in blocks:
            kb.relative_key = blocks[k.relative_key]
    if saved is not None:
        try:
            _restore_shape_key_state(obj.data.shape_keys, saved)
        finally:
            discard_shape_key_state(saved)
    obj.data.update()


@dataclass
class VertexGroups:
    """All vertex groups of an object: names in order, weights, the active one."""

    names: list
    weights: np.ndarray  # (G, V) float
    active_index: int


def read_vertex_group_weights(mesh, n_groups):
    """Weights of the first ``n_groups`` vertex groups for every vertex (0 where
    a vertex is not in a group).

    This is the one Python loop over vertices: Blender has no bulk read of
    vertex-group weights.  It runs on the coarse input mesh only.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    n_groups : int
        Number of vertex groups (of the object using the mesh).

    Returns
    -------
    (n_groups, V) float64 array
    """
    weights = np.zeros((n_groups, len(mesh.vertices)))
    for vertex in mesh.vertices:
        for element in vertex.groups:
            if element.group < n_groups:
                weights[element.group, vertex.index] = element.weight
    return weights


#: Names of the temporary data :func:`probe_vertex_group_weights` makes.
PROBE_NAME = ".subdivision_shading_probe"


def probe_vertex_group_weights(mesh, names):
    """Every named vertex group's weights on ``mesh``, read in bulk.

    Blender's Python API reads vertex-group weights one vertex at a time (about
    1.2 us per weight).  A Geometry Nodes tree reads them as named attributes:
    the mesh is evaluated on a temporary object in a temporary scene, with the
    depsgraph handlers set aside meanwhile (the data is the add-on's own), and
    everything is removed again.  Makes data: not for a panel's draw.

    Returns
    -------
    (G, V) float32 array
        0 where a vertex is not in a group.
    """
    handlers = bpy.app.handlers
    saved = [(handler, list(handler)) for handler in
             (handlers.depsgraph_update_pre, handlers.depsgraph_update_post)]
    tree = scene = probe = None
    try:
        for handler, _ in saved:
            handler.clear()
        tree = bpy.data.node_groups.new(PROBE_NAME, 'GeometryNodeTree')
        tree.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        tree.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
        geometry = tree.nodes.new("NodeGroupInput").outputs[0]
        for index, name in enumerate(names):
            store = tree.nodes.new("GeometryNodeStoreNamedAttribute")
            store.inputs["Name"].default_value = f"w{index}"
            named = tree.nodes.new("GeometryNodeInputNamedAttribute")
            named.inputs["Name"].default_value = name
            tree.links.new(geometry, store.inputs[0])
            tree.links.new(named.outputs["Attribute"], store.inputs["Value"])
            geometry = store.outputs[0]
        tree.links.new(geometry, tree.nodes.new("NodeGroupOutput").inputs[0])
        scene = bpy.data.scenes.new(PROBE_NAME)
        probe = bpy.data.objects.new(PROBE_NAME, mesh)
        scene.collection.objects.link(probe)
        probe.modifiers.new("probe", 'NODES').node_group = tree
        layer = scene.view_layers[0]
        layer.update()
        evaluated = probe.evaluated_get(layer.depsgraph).data
        weights = np.empty((len(names), len(evaluated.vertices)), dtype=np.float32)
        for index in range(len(names)):
            evaluated.attributes[f"w{index}"].data.foreach_get("value", weights[index])
        return weights
    finally:
        if probe is not None:
            bpy.data.objects.remove(probe)
        if scene is not None:
            bpy.data.scenes.remove(scene)
        if tree is not None:
            bpy.data.node_groups.remove(tree)
        for handler, items in saved:
            handler[:] = items


def read_all_vertex_group_weights(obj, mesh):
    """The weights of every vertex group of ``obj`` on ``mesh`` (None without groups).

    In bulk (:func:`probe_vertex_group_weights`); one vertex at a time if that fails.

    Returns
    -------
    (G, V) float32 array or None
    """
    if obj is None or len(obj.vertex_groups) == 0:
        return None
    names = [group.name for group in obj.vertex_groups]
    try:
        weights = probe_vertex_group_weights(mesh, names)
        if weights.shape == (len(names), len(mesh.vertices)):
            return weights
    except (RuntimeError, KeyError, TypeError, AttributeError):
        pass
    return read_vertex_group_weights(mesh, len(names)).astype(np.float32)


def read_vertex_groups(obj, mesh):
    """The object's vertex groups with their weights on ``mesh`` (None if it has none)."""
    if obj is None or len(obj.vertex_groups) == 0:
        return None
    names = [g.name for g in obj.vertex_groups]
    # one vertex at a time: the coarse mesh, and a bulk read would make data (the
    # depsgraph would then see an update even when the run writes nothing)
    return VertexGroups(names, read_vertex_group_weights(mesh, len(names)),
                        obj.vertex_groups.active_index)


def carry_vertex_groups(groups, result, vertex_rule):
    """Every group's weights on the subdivided mesh, clamped to [0, 1]."""
    if groups is None:
        return None
    weights = result.interpolate_vertices(groups.weights.T, rule=vertex_rule).T
    return VertexGroups(groups.names, np.clip(weights, 0.0, 1.0), groups.active_index)


def write_vertex_groups(obj, groups):
    """Recreate the vertex groups, in order, on ``obj``'s written mesh.

    Each group is written as a float point attribute of its name and turned
    into a vertex group by Blender's attribute conversion (a bulk write; the
    Python API has no other).  Vertices of weight 0 stay out of the group.
    """
    if groups is None:
        return
    mesh = obj.data
    # a mesh that kept its faces (a re-run on a deformed cage) still has the groups:
    # rewritten from the cage, not added again as "Weights.001", ".002" ...
    obj.vertex_groups.clear()
    for name, weights in zip(groups.names, groups.weights):
        # written under a name of its own, then renamed: an attribute that has the
        # group's name is never touched (the run refuses such names before writing)
        temporary = TEMPORARY_GROUP_NAME
        attribute = mesh.attributes.new(temporary, 'FLOAT', 'POINT')
        attribute.data.foreach_set("value", np.ascontiguousarray(weights, dtype=np.float32))
        mesh.attributes.active = attribute
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.geometry.attribute_convert(mode='VERTEX_GROUP')
        obj.vertex_groups[temporary].name = name
    if 0 <= groups.active_index < len(obj.vertex_groups):
        obj.vertex_groups.active_index = groups.active_index
