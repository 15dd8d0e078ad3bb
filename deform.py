"""Deforming objects: subdivision shading that follows armatures, shape keys and deformers.

A rigged character moves its *cage* (the control mesh, paper §5) every frame.
Subdividing the cage once and letting the armature move the result freezes
the shading in the rest pose (Blender 4.5+ keeps free custom normals where
they were).  Here the object keeps its own mesh as the cage, its deformers
(armature, lattice, shape keys, any deform or Geometry Nodes modifier) act on
it first, and a **Geometry Nodes modifier** the add-on builds after them
subdivides the deformed cage in Blender's own threads, every evaluation: in
the viewport while posing and playing, in F12 and ``blender -b -a`` renders,
in exports that apply modifiers.  Nothing of the extension runs then, so a
.blend made this way renders on a machine without it (a render farm).

The modifier reads two hidden helper objects (not linked to any scene; the
node group's *Object Info* nodes keep them, and they are saved with it):

* the **result**: the subdivided mesh in the rest pose, as the static path
  writes it (faces, UV maps, attributes, materials, and its rest normals),
  plus the row of each vertex in the tables;
* the **tables**: a point cloud of one row per vertex of every level, the
  plan's stencil tables laid out as equal-width gathers
  (:class:`ops_subdiv.gather.GatherProgram`): slot ``j`` of a row holds a
  column ``c{j}`` and a weight ``w{j}``.

and, when the base normals come from a finer level (``normal_level``), that
level's mesh.  Per level the node tree gathers ``sum w_j * x[c_j]`` block by
block (*Sample Index*, *Store Named Attribute* with a selection), for the
positions and for the normals (normalized after each level, as the engine
does); the result gets the finest positions (*Set Position*) and, on Blender
4.5+, the subdivided normals, blended with its surface normals as the
settings say, as free custom normals (*Set Mesh Normal*).  On Blender 4.2 -
4.4, which has no such node, the result keeps its rest normals, stored in
tangent space: they turn with the surface, which follows the deformation
roughly.

A deformer that changes the vertex or face count (Decimate, Remesh before the
modifier) makes the tree output the rest-pose result instead, marked with the
face attribute :data:`STALE_ATTRIBUTE` and (4.4+) a warning on the modifier;
:func:`problem` words it for the run and the panel.
"""

from dataclasses import replace

import bpy

import numpy as np

from . import cage, mesh_io
from .cache import digest
from .names import CUSTOM_NORMAL, SHARP_EDGE
from .ops_subdiv.gather import GatherProgram, level_sharp_edges
from .ops_subdiv.result import is_identity_blend

#: The name of the Geometry Nodes modifier the add-on adds.
MODIFIER_NAME = "Subdivision Shading"
#: Node groups the add-on builds are named this, then the mesh's name.
GROUP_PREFIX = "Subdivision Shading: "
#: An ID property on those node groups, so they are told from an artist's.
GROUP_TAG = "subdivision_shading_deform"
#: ID property of the shared gather groups, with the version of their layout.
GATHER_TAG, GATHER_VERSION = "subdivision_shading_gather", 2

#: Modifier types that move vertices without changing the topology.
DEFORM_MODIFIERS = frozenset({
    'ARMATURE', 'LATTICE', 'CURVE', 'MESH_DEFORM', 'SURFACE_DEFORM', 'HOOK', 'CAST',
    'SIMPLE_DEFORM', 'SMOOTH', 'CORRECTIVE_SMOOTH', 'LAPLACIANSMOOTH', 'LAPLACIANDEFORM',
    'WARP', 'WAVE', 'DISPLACE', 'SHRINKWRAP', 'MESH_CACHE', 'MESH_SEQUENCE_CACHE'})

#: Face attribute of the modifier's output when the deformed cage no longer fits.
STALE_ATTRIBUTE = "subdivision_shading_stale"
#: Point attribute of the result: the table row of every vertex's position.
POSITION_ROW = "subdivision_shading_position_row"
#: Point or corner attribute of the result: the row of its subdivided normal.
NORMAL_ROW = "subdivision_shading_normal_row"
#: Point attribute of a level's mesh: the row of its vertex's position.
LEVEL_ROW = "subdivision_shading_level_row"
#: Point attribute of the result: the blend weights (paper §4.2).
BLEND = "subdivision_shading_blend_weight"
#: Point attribute of the tables: the vertex of the base mesh a row's normal is.
MESH_VERTEX = "subdivision_shading_mesh_vertex"
#: Point attribute of the tables: each row's block.
PART = "part"
#: Attribute of the base mesh: its base normals, computed once per evaluation.
BASE_NORMAL = "subdivision_shading_base_normal"
#: Attribute of the tables: a level's positions and normals.
POSITIONS, NORMALS = "P", "N"
#: The node holding the blend factor (changed in place when only it changes).
BLEND_FACTOR = "Blend Factor"
#: ID property of a node group: what its tree was built from.
SIGNATURE = "subdivision_shading_signature"
#: What the output must not keep.
HELPER_ATTRIBUTES = (POSITION_ROW, NORMAL_ROW, LEVEL_ROW, BLEND)

#: Blender 4.5+ sets free custom normals in Geometry Nodes.
HAS_SET_MESH_NORMAL = hasattr(bpy.types, "GeometryNodeSetMeshNormal")
#: Blender 4.4+ shows a node's warning on the modifier.
HAS_WARNING = hasattr(bpy.types, "GeometryNodeWarning")


# --- Which objects follow their deformation -------------------------------------

def has_deformation(obj, mesh=None):
    """Whether the object's mesh moves between frames.

    Deform modifiers and Geometry Nodes modifiers (other than the add-on's),
    an armature or lattice parent, and shape keys (more than the basis) count.

    Parameters
    ----------
    obj : bpy.types.Object
    mesh : bpy.types.Mesh, optional
        The mesh whose shape keys count (default: the object's cage or mesh).
    """
    mesh = cage.source_mesh(obj) if mesh is None else mesh
    keys = mesh.shape_keys
    if keys is not None and len(keys.key_blocks) > 1:
        return True
    if obj.parent is not None and obj.parent_type in {'ARMATURE', 'LATTICE'}:
        return True
    return any(m.type in DEFORM_MODIFIERS or (m.type == 'NODES' and not is_ours(m))
               for m in obj.modifiers)


def follows(props, objects, mesh, keep_cage=True):
    """Whether a run gives these objects (users of one mesh) the deforming result.

    Parameters
    ----------
    props : properties.SettingsMixin
        Its ``deform_mode``: 'FOLLOW', 'AUTO' (when one of them deforms) or 'STATIC'.
    objects : list of bpy.types.Object
    mesh : bpy.types.Mesh
        The mesh the run reads.
    keep_cage : bool
        A run that makes its result final (no cage) is static.
    """
    mode = getattr(props, "deform_mode", 'STATIC')
    if not keep_cage or mode == 'STATIC':
        return False
    return mode == 'FOLLOW' or any(has_deformation(obj, mesh) for obj in objects)


def is_ours(modifier):
    """Whether a modifier is the add-on's Geometry Nodes modifier."""
    group = getattr(modifier, "node_group", None)
    return modifier.type == 'NODES' and group is not None and bool(group.get(GROUP_TAG))


def modifier_of(obj):
    """The object's Subdivision Shading modifier, or None."""
    return next((m for m in obj.modifiers if is_ours(m)), None)


def is_deforming(obj):
    """Whether the object shows the deforming result: its cage is its own mesh."""
    props = obj.subdivision_shading
    return props.cage is not None and props.cage == obj.data


# --- The program of a plan ------------------------------------------------------

_PROGRAMS = {}  # (id(plan), settings) -> (plan, GatherProgram), the newest two


def program_for(result):
    """The gather program of a result's plan and settings (kept for re-runs)."""
    settings = result.settings
    key = (id(result.plan), settings.levels, settings.normal_level, settings.geometry,
           bool(getattr(settings, "use_limit_surface", False)))
    entry = _PROGRAMS.get(key)
    if entry is None or entry[0] is not result.plan:
        entry = (result.plan, GatherProgram(result.plan, settings))
        _PROGRAMS[key] = entry
        while len(_PROGRAMS) > 2:
            _PROGRAMS.pop(next(iter(_PROGRAMS)))
    return entry[1]


def clear_programs():
    """Forget the kept programs (unregister)."""
    _PROGRAMS.clear()


# --- Helper data ----------------------------------------------------------------

def _helper(name, mesh_name, existing):
    """A helper object (not in any scene) with a mesh of its own, new or reused."""
    if existing is not None and existing.type == 'MESH' and existing.users:
        existing.data.clear_geometry()
        for attribute in [a for a in existing.data.attributes if not a.is_internal
                          and a.name not in {"position"}]:
            existing.data.attributes.remove(attribute)
        return existing
    mesh = bpy.data.meshes.new(mesh_name)
    return bpy.data.objects.new(name, mesh)


def _set_attribute(mesh, name, data_type, domain, values):
    attribute = mesh.attributes.get(name)
    if attribute is not None:
        mesh.attributes.remove(attribute)
    attribute = mesh.attributes.new(name, data_type, domain)
    dtype = np.float32 if data_type == 'FLOAT' else np.int32
    attribute.data.foreach_set("value", np.ascontiguousarray(values, dtype=dtype).ravel())


def _write_tables(obj, program):
    """The tables as points: slot ``j`` is the attributes ``c{j}`` and ``w{j}``."""
    mesh = obj.data
    mesh.vertices.add(program.n_rows)
    for j in range(program.width):
        _set_attribute(mesh, f"c{j}", 'INT', 'POINT', program.cols[j])
        _set_attribute(mesh, f"w{j}", 'FLOAT', 'POINT', program.weights[j])
    part, _ = _parts(program)
    _set_attribute(mesh, PART, 'INT', 'POINT', part)
    if program.base.stored_rows is not None:
        start, stop = program.base.stored_rows
        vertex = np.full(program.n_rows, -1, dtype=np.int32)
        vertex[start:stop] = program.base.mesh_vertex
        _set_attribute(mesh, MESH_VERTEX, 'INT', 'POINT', vertex)
    mesh.update()


def _write_level_mesh(obj, plan, depth, rows):
    """The mesh of level ``depth`` (faces, edges, sharp edges), its positions from the rows."""
    topo = plan.topology(depth)
    mesh = obj.data
    mesh.vertices.add(topo.n_verts)
    mesh.loops.add(topo.corner_verts.size)
    mesh.polygons.add(topo.n_faces)
    mesh.attributes[".corner_vert"].data.foreach_set(
        "value", np.ascontiguousarray(topo.corner_verts, dtype=np.int32))
    mesh.polygons.foreach_set("loop_start",
                              np.ascontiguousarray(topo.face_offsets[:-1], dtype=np.int32))
    mesh.edges.add(topo.edges.shape[0])
    mesh.attributes[".edge_verts"].data.foreach_set(
        "value", np.ascontiguousarray(topo.edges, dtype=np.int32).ravel())
    mesh.attributes[".corner_edge"].data.foreach_set(
        "value", np.ascontiguousarray(topo.corner_edge, dtype=np.int32))
    sharp = level_sharp_edges(plan, depth)
    if sharp is not None:
        attribute = mesh.attributes.new(SHARP_EDGE, 'BOOLEAN', 'EDGE')
        attribute.data.foreach_set("value", sharp)
    _set_attribute(mesh, LEVEL_ROW, 'INT', 'POINT', rows)
    mesh.update()


def helpers_of(group):
    """``{role: object}`` of the helper objects a node group reads."""
    if group is None:
        return {}
    return {node.name: node.inputs[0].default_value for node in group.nodes
            if node.bl_idname == "GeometryNodeObjectInfo"
            and node.inputs[0].default_value is not None}


# --- The node tree --------------------------------------------------------------

class _Tree:
    """Small helpers to build a Geometry Nodes tree (Blender 4.2 to 5.x)."""

    def __init__(self, group):
        self.group, self.nodes, self.links = group, group.nodes, group.links
        self._named = {}
        self._index = None
        self._depth = {}  # node name -> longest path from an input, for the layout

    def node(self, idname, name=None, **props):
        node = self.nodes.new(idname)
        if name is not None:
            node.name = node.label = name
        for key, value in props.items():
            setattr(node, key, value)
        self._depth[node.name] = 0
        return node

    def link(self, output, socket):
        self.links.new(output, socket)
        a, b = output.node.name, socket.node.name
        self._depth[b] = max(self._depth[b], self._depth[a] + 1)

    def lay_out(self):
        """Nodes left to right by depth (links always go right), so the tree can be read."""
        column = {}
        for name, depth in self._depth.items():
            row = column.get(depth, 0)
            self.nodes[name].location = (220.0 * depth, -170.0 * row)
            column[depth] = row + 1

    def named(self, name, data_type):
        """A Named Attribute field (one node per name)."""
        key = (name, data_type)
        if key not in self._named:
            node = self.node("GeometryNodeInputNamedAttribute", data_type=data_type)
            node.inputs["Name"].default_value = name
            self._named[key] = node.outputs["Attribute"]
        return self._named[key]

    def index(self):
        if self._index is None:
            self._index = self.node("GeometryNodeInputIndex").outputs[0]
        return self._index

    def object_geometry(self, obj, role):
        node = self.node("GeometryNodeObjectInfo", name=role, transform_space='ORIGINAL')
        node.inputs["Object"].default_value = obj
        return node.outputs["Geometry"]

    def sample(self, geometry, value, index, data_type='FLOAT_VECTOR', domain='POINT'):
        node = self.node("GeometryNodeSampleIndex", data_type=data_type, domain=domain)
        self.link(geometry, node.inputs["Geometry"])
        self.link(value, node.inputs["Value"])
        self.link(index, node.inputs["Index"])
        return node.outputs["Value"]

    def vector(self, operation, a, b=None, scale=None):
        node = self.node("ShaderNodeVectorMath", operation=operation)
        self.link(a, node.inputs[0])
        if b is not None:
            self.link(b, node.inputs[1])
        if scale is not None:
            if isinstance(scale, (int, float)):
                node.inputs["Scale"].default_value = scale
            else:
                self.link(scale, node.inputs["Scale"])
        return node.outputs["Vector"]

    def math(self, operation, a, b):
        node = self.node("ShaderNodeMath", operation=operation)
        for socket, value in zip(node.inputs, (a, b)):
            if isinstance(value, (int, float)):
                socket.default_value = value
            else:
                self.link(value, socket)
        return node.outputs[0]

    def compare_int(self, a, operation, value):
        node = self.node("FunctionNodeCompare", data_type='INT', operation=operation)
        a_socket, b_socket = [s for s in node.inputs if s.enabled and s.type == 'INT'][:2]
        self.link(a, a_socket)
        if isinstance(value, int):
            b_socket.default_value = value
        else:
            self.link(value, b_socket)
        return node.outputs[0]

    def boolean(self, operation, a, b=None):
        node = self.node("FunctionNodeBooleanMath", operation=operation)
        self.link(a, node.inputs[0])
        if b is not None:
            self.link(b, node.inputs[1])
        return node.outputs[0]

    def step(self, kind, geometry, value=None, **inputs):
        """A :func:`step_group` node on ``geometry`` with these input values."""
        node = self.node("GeometryNodeGroup")
        node.node_tree = step_group(kind)
        self.link(geometry, node.inputs["Geometry"])
        if value is not None:
            self.link(value, node.inputs["Value"])
        for key, given in inputs.items():
            node.inputs[key].default_value = given
        return node.outputs[0]

    def store(self, geometry, name, value, data_type='FLOAT_VECTOR', domain='POINT',
              selection=None):
        node = self.node("GeometryNodeStoreNamedAttribute", data_type=data_type, domain=domain)
        node.inputs["Name"].default_value = name
        self.link(geometry, node.inputs["Geometry"])
        if selection is not None:
            self.link(selection, node.inputs["Selection"])
        if isinstance(value, bool):
            node.inputs["Value"].default_value = value
        else:
            self.link(value, node.inputs["Value"])
        return node.outputs["Geometry"]

    def remove(self, geometry, name):
        node = self.node("GeometryNodeRemoveAttribute")
        self.link(geometry, node.inputs["Geometry"])
        node.inputs["Name"].default_value = name
        return node.outputs["Geometry"]

    def set_position(self, geometry, position):
        node = self.node("GeometryNodeSetPosition")
        self.link(geometry, node.inputs["Geometry"])
        self.link(position, node.inputs["Position"])
        return node.outputs["Geometry"]

    def on_domain(self, value, domain, data_type='FLOAT_VECTOR'):
        """``value`` evaluated on ``domain``, then averaged onto the context's domain."""
        node = self.node("GeometryNodeFieldOnDomain", domain=domain, data_type=data_type)
        self.link(value, node.inputs[0])
        return node.outputs[0]

    def normal(self):
        node = self.node("GeometryNodeInputNormal")
        return node.outputs["Normal"]

    def zero(self):
        node = self.node("ShaderNodeCombineXYZ")
        return node.outputs[0]


def _normal_field(tree, weighting, domain):
    """The vertex (or corner) normals of the context's mesh with the engine's weighting.

    Blender's vertex normals weight faces by corner angle ('ANGLE'); 'AREA'
    and 'UNIFORM' average the face normals (times their area) onto the
    vertices; 'CUSTOM' averages the corner normals.  On the corner domain
    Blender's corner normals (one per fan between sharp edges) serve.
    """
    normal = tree.normal()
    if domain == 'CORNER' or weighting == 'ANGLE':
        return normal
    if weighting == 'CUSTOM':
        return tree.vector('NORMALIZE', tree.on_domain(normal, 'CORNER'))
    if weighting == 'AREA':
        area = tree.node("GeometryNodeInputMeshFaceArea").outputs[0]
        normal = tree.vector('SCALE', normal, scale=area)
    return tree.vector('NORMALIZE', tree.on_domain(normal, 'FACE'))


def _shared_group(name):
    """The shared node group ``name`` and whether it is current.

    Returns
    -------
    group : bpy.types.GeometryNodeTree
    current : bool
        True when it was built by this version (:data:`GATHER_VERSION`); when
        False it is new or emptied, tagged with this version, and must be built.
    """
    group = bpy.data.node_groups.get(name)
    if group is not None and group.get(GATHER_TAG) == GATHER_VERSION:
        return group, True
    if group is None:
        group = bpy.data.node_groups.new(name, 'GeometryNodeTree')
    group.nodes.clear()
    group.interface.clear()
    group[GATHER_TAG] = GATHER_VERSION
    return group, False


def gather_group(width, domain='POINT'):
    """The node group that gathers ``sum_j w_j * x[c_j]`` for ``j < 1 ... width``.

    Inputs: the geometry to gather from and the vector field ``x`` on its
    ``domain``; output ``k``: the sum of the first ``k + 1`` slots, each slot
    the attributes ``c{j}`` (where) and ``w{j}`` (weight, read as (w, w, w))
    of the context's rows.  Built once per width and domain and shared (its
    name starts with a dot, so the Add menu does not list it).
    """
    group, current = _shared_group(f".Subdivision Shading Gather {width} {domain.lower()}")
    if current:
        return group
    group.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
    group.interface.new_socket("Value", in_out='INPUT', socket_type='NodeSocketVector')
    for j in range(width):
        group.interface.new_socket(f"Sum {j + 1}", in_out='OUTPUT', socket_type='NodeSocketVector')
    tree = _Tree(group)
    group_in, group_out = tree.node("NodeGroupInput"), tree.node("NodeGroupOutput")
    total = None
    for j in range(width):
        gathered = tree.sample(group_in.outputs[0], group_in.outputs[1],
                               tree.named(f"c{j}", 'INT'), domain=domain)
        node = tree.node("ShaderNodeVectorMath", operation='MULTIPLY_ADD' if j else 'MULTIPLY')
        tree.link(gathered, node.inputs[0])
        tree.link(tree.named(f"w{j}", 'FLOAT'), node.inputs[1])
        if j:
            tree.link(total, node.inputs[2])
        total = node.outputs["Vector"]
        tree.link(total, group_out.inputs[j])
    tree.lay_out()
    return group


def _parts(program):
    """Number the blocks of the tables (the tree selects a block by its number).

    Returns
    -------
    part : (n_rows,) int32
        Per row: the number of its block.
    spans : dict
        ``{(start, stop): number}`` of every block.
    """
    part = np.full(program.n_rows, -1, dtype=np.int32)
    spans = {}
    for stage in list(program.positions) + list(program.normals):
        for block in stage.blocks:
            key = (block.start, block.stop)
            if key not in spans:
                spans[key] = len(spans)
                part[block.start:block.stop] = spans[key]
    return part, spans


def _run_stage(tree, parts, rows, stage, source, value, name, normalized=False,
               domain='POINT'):
    """Store one stage's values (``name``) on its rows of the tables.

    ``source`` and ``value`` are what the slots gather: a geometry and a
    field on its ``domain``.  ``parts`` is :func:`_parts` of the program.
    """
    _, spans = parts
    width = max(block.width for block in stage.blocks)
    gather = tree.node("GeometryNodeGroup")
    gather.node_tree = gather_group(width, domain)
    tree.link(source, gather.inputs[0])
    tree.link(value, gather.inputs[1])
    sums = [tree.zero()] + [gather.outputs[j] for j in range(width)]
    for block in stage.blocks:
        rows = tree.step("store", rows, sums[block.width], Name=name,
                         Part=spans[block.start, block.stop],
                         Normalize=bool(normalized and block.final))
    for start, stop, offset in stage.combines:  # ranges nest: selected by index
        rows = tree.step("spill", rows, Name=name, Start=int(start), Stop=int(stop),
                         Offset=int(offset))
    if normalized and stage.finish is not None:
        rows = tree.step("finish", rows, Name=name, Start=int(stage.finish[0]),
                         Stop=int(stage.finish[1]))
    return rows


#: The steps a stage takes on the tables, as shared node groups: what each stores.
STEPS = {
    "store": "the value (normalized if asked) on the rows of one block",
    "spill": "each row from Start to Stop plus the row Offset further on",
    "finish": "the rows from Start to Stop normalized",
}


def step_group(kind):
    """The shared node group of one step (:data:`STEPS`) on the tables' rows."""
    if kind not in STEPS:
        raise ValueError(f"unknown step {kind!r}")
    group, current = _shared_group(f".Subdivision Shading {kind.title()}")
    if current:
        return group
    new = group.interface.new_socket
    new("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
    if kind == "store":
        new("Value", in_out='INPUT', socket_type='NodeSocketVector')
    new("Name", in_out='INPUT', socket_type='NodeSocketString')
    if kind == "store":
        new("Part", in_out='INPUT', socket_type='NodeSocketInt')
        new("Normalize", in_out='INPUT', socket_type='NodeSocketBool')
    else:
        new("Start", in_out='INPUT', socket_type='NodeSocketInt')
        new("Stop", in_out='INPUT', socket_type='NodeSocketInt')
    if kind == "spill":
        new("Offset", in_out='INPUT', socket_type='NodeSocketInt')
    new("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    tree = _Tree(group)
    group_in, group_out = tree.node("NodeGroupInput"), tree.node("NodeGroupOutput")
    given = {socket.name: socket for socket in group_in.outputs if socket.name}
    if kind == "store":
        part = tree.node("GeometryNodeInputNamedAttribute", data_type='INT')
        part.inputs["Name"].default_value = PART
        selection = tree.compare_int(part.outputs["Attribute"], 'EQUAL', given["Part"])
    else:
        selection = tree.boolean('AND',
                                 tree.compare_int(tree.index(), 'GREATER_EQUAL', given["Start"]),
                                 tree.compare_int(tree.index(), 'LESS_THAN', given["Stop"]))
    current = tree.node("GeometryNodeInputNamedAttribute", data_type='FLOAT_VECTOR')
    tree.link(given["Name"], current.inputs["Name"])
    current = current.outputs["Attribute"]
    if kind == "store":
        switch = tree.node("GeometryNodeSwitch", input_type='VECTOR')
        tree.link(given["Normalize"], switch.inputs["Switch"])
        tree.link(given["Value"], switch.inputs["False"])
        tree.link(tree.vector('NORMALIZE', given["Value"]), switch.inputs["True"])
        value = switch.outputs[0]
    elif kind == "spill":
        shifted = tree.node("FunctionNodeIntegerMath", operation='ADD') if hasattr(
            bpy.types, "FunctionNodeIntegerMath") else tree.node("ShaderNodeMath",
                                                                 operation='ADD')
        tree.link(tree.index(), shifted.inputs[0])
        tree.link(given["Offset"], shifted.inputs[1])
        value = tree.vector('ADD', current, tree.sample(given["Geometry"], current,
                                                        shifted.outputs[0]))
    else:
        value = tree.vector('NORMALIZE', current)
    store = tree.node("GeometryNodeStoreNamedAttribute", data_type='FLOAT_VECTOR',
                      domain='POINT')
    tree.link(given["Geometry"], store.inputs["Geometry"])
    tree.link(selection, store.inputs["Selection"])
    tree.link(given["Name"], store.inputs["Name"])
    tree.link(value, store.inputs["Value"])
    tree.link(store.outputs[0], group_out.inputs[0])
    tree.lay_out()
    return group


def build_tree(group, program, counts, settings, objects, all_flat, blend):
    """Fill a node group with the deforming subdivision of ``program``.

    Parameters
    ----------
    group : bpy.types.GeometryNodeTree
        Emptied first.
    program : GatherProgram
    counts : (int, int, int)
        Vertices, faces and corners the cage must have.
    settings : ops_subdiv.Settings
    objects : dict
        ``{'Result': obj, 'Tables': obj, 'Level': obj or None}``.
    all_flat : bool
        Every face of the cage is shaded flat (Blender's default for new
        primitives): its corner normals are those of the smooth mesh.
    blend : bool
        Whether the subdivided normals are blended with the surface normals
        (the default blend leaves them).
    """
    group.nodes.clear()
    tree = _Tree(group)
    group_in, group_out = tree.node("NodeGroupInput"), tree.node("NodeGroupOutput")
    cage_geometry = group_in.outputs[0]
    rows = tree.object_geometry(objects["Tables"], "Tables")
    parts = _parts(program)
    position = tree.node("GeometryNodeInputPosition").outputs[0]
    for stage in program.positions:
        if stage.source == "CAGE":
            rows = _run_stage(tree, parts, rows, stage, cage_geometry, position, POSITIONS)
        else:
            rows = _run_stage(tree, parts, rows, stage, rows,
                              tree.named(POSITIONS, 'FLOAT_VECTOR'), POSITIONS)
    positioned = rows
    result = tree.object_geometry(objects["Result"], "Result")
    rest = result
    normal = None
    if HAS_SET_MESH_NORMAL:
        result = tree.remove(result, CUSTOM_NORMAL)  # the rest pose's, for 4.2 - 4.4
    result = tree.set_position(result, tree.sample(rows, tree.named(POSITIONS, 'FLOAT_VECTOR'),
                                                   tree.named(POSITION_ROW, 'INT')))
    if HAS_SET_MESH_NORMAL and program.normals:
        rows, normal = _normals(tree, program, parts, settings, rows, positioned,
                                cage_geometry, objects, all_flat)
    if normal is not None:
        domain = program.normal_domain
        if blend:  # n = normalize(n_surf + f b (n_sub - n_surf)), paper §4.2
            weighting = 'ANGLE' if settings.normal_weighting == 'CUSTOM' else (
                settings.normal_weighting)
            surface = _normal_field(tree, weighting, domain)
            factor = tree.node("ShaderNodeValue", name=BLEND_FACTOR)
            factor.outputs[0].default_value = float(settings.blend_factor)
            weight = tree.math('MULTIPLY', tree.named(BLEND, 'FLOAT'), factor.outputs[0])
            normal = tree.vector('NORMALIZE', tree.vector(
                'ADD', surface, tree.vector('SCALE', tree.vector('SUBTRACT', normal, surface),
                                            scale=weight)))
        node = tree.node("GeometryNodeSetMeshNormal", mode='FREE', domain=domain)
        tree.link(result, node.inputs["Mesh"])
        tree.link(normal, node.inputs["Custom Normal"])
        result = node.outputs[0]
    stale = tree.store(rest, STALE_ATTRIBUTE, True, data_type='BOOLEAN', domain='FACE')
    for name in HELPER_ATTRIBUTES:
        result, stale = tree.remove(result, name), tree.remove(stale, name)
    # the cage must still be the one the tables were made for
    size = tree.node("GeometryNodeAttributeDomainSize", component='MESH')
    tree.link(cage_geometry, size.inputs[0])
    fits = None
    for output, count in zip(("Point Count", "Face Count", "Face Corner Count"), counts):
        same = tree.compare_int(size.outputs[output], 'EQUAL', int(count))
        fits = same if fits is None else tree.boolean('AND', fits, same)
    broken = tree.boolean('NOT', fits)
    if HAS_WARNING:
        warning = tree.node("GeometryNodeWarning", warning_type='WARNING')
        warning.inputs["Message"].default_value = stale_text(counts)
        tree.link(broken, warning.inputs["Show"])
        broken = warning.outputs[0]
    switch = tree.node("GeometryNodeSwitch", input_type='GEOMETRY')
    tree.link(broken, switch.inputs["Switch"])
    tree.link(result, switch.inputs["False"])
    tree.link(stale, switch.inputs["True"])
    tree.link(switch.outputs[0], group_out.inputs[0])
    tree.lay_out()


def _normals(tree, program, parts, settings, rows, positioned, cage_geometry, objects,
             all_flat):
    """The subdivided normals: base normals, then every normal stage.

    Returns the tables after the stages and the field of the result's
    subdivided normals (on ``program.normal_domain``).
    """
    base = program.base
    domain = base.domain
    if base.level == 0:
        mesh = cage_geometry
        if settings.normal_weighting != 'CUSTOM':
            mesh = tree.remove(mesh, CUSTOM_NORMAL)
        if domain == 'CORNER' and all_flat:
            smooth = tree.node("GeometryNodeSetShadeSmooth", domain='FACE')
            tree.link(mesh, smooth.inputs[0])
            mesh = smooth.outputs[0]
    else:
        level = objects["Level"] if objects.get("Level") is not None else None
        if level is None:  # the finest level: the result's own mesh, refined positions
            mesh = tree.set_position(tree.remove(tree.object_geometry(objects["Result"],
                                                                      "Refined"), CUSTOM_NORMAL),
                                     tree.sample(positioned, tree.named(POSITIONS, 'FLOAT_VECTOR'),
                                                 tree.named(LEVEL_ROW, 'INT')))
        else:
            mesh = tree.set_position(tree.object_geometry(level, "Level"),
                                     tree.sample(positioned, tree.named(POSITIONS, 'FLOAT_VECTOR'),
                                                 tree.named(LEVEL_ROW, 'INT')))
    weighting = settings.normal_weighting if base.level == 0 else (
        'ANGLE' if settings.normal_weighting == 'CUSTOM' else settings.normal_weighting)
    mesh = tree.store(mesh, BASE_NORMAL, _normal_field(tree, weighting, domain), domain=domain)
    base_value = tree.named(BASE_NORMAL, 'FLOAT_VECTOR')
    if base.stored_rows is not None:  # on rows of level k: every block of that stage
        selection = tree.compare_int(tree.named(MESH_VERTEX, 'INT'), 'GREATER_EQUAL', 0)
        rows = tree.store(rows, NORMALS, tree.sample(mesh, base_value,
                                                     tree.named(MESH_VERTEX, 'INT')),
                          selection=selection)
    for stage in program.normals:
        if stage.source == "ROWS":
            rows = _run_stage(tree, parts, rows, stage, rows,
                              tree.named(NORMALS, 'FLOAT_VECTOR'), NORMALS, normalized=True)
        else:
            rows = _run_stage(tree, parts, rows, stage, mesh, base_value, NORMALS,
                              normalized=True, domain=domain)
    normal = tree.sample(rows, tree.named(NORMALS, 'FLOAT_VECTOR'), tree.named(NORMAL_ROW, 'INT'))
    return rows, normal


def stale_text(counts):
    """The message when the deformed cage does not fit the tables."""
    return (f"Subdivision Shading: a modifier before this one changes the mesh (it was made "
            f"for {counts[0]} vertices and {counts[1]} faces); showing the rest pose. Apply "
            f"Subdivision Shading again, or move topology modifiers after it")


# --- Writing and releasing -------------------------------------------------------

def write(mesh, objects, output, result, final_normals):
    """Give the objects (users of ``mesh``, their cage) the deforming result.

    Parameters
    ----------
    mesh : bpy.types.Mesh
        The cage: the objects' own mesh, left as it is.
    objects : list of bpy.types.Object
    output : mesh_io.MeshOutput
        The rest pose's result (written to the result helper, without shape
        keys: they act on the cage).
    result : ops_subdiv.SubdivisionResult
    final_normals : callable
        As for :func:`mesh_io.write_mesh`.

    Returns
    -------
    bpy.types.Mesh
        The result helper's mesh (the rest pose's result).
    """
    group = _group_of(objects)
    found = helpers_of(group)
    base = f"{mesh.name} (subdivision shading"
    result_obj = _helper(base + ")", base + ")", found.get("Result"))
    mesh_io.write_mesh(result_obj.data, replace(output, shape_keys=[]), result_obj,
                       final_normals)
    result_obj.data.materials.clear()
    for material in mesh.materials:
        result_obj.data.materials.append(material)
    program = program_for(result)
    settings = result.settings
    data = result_obj.data
    _set_attribute(data, POSITION_ROW, 'INT', 'POINT', program.position_rows)
    if program.normal_rows is not None:
        _set_attribute(data, NORMAL_ROW, 'INT', program.normal_domain, program.normal_rows)
    if not is_identity_blend(settings.blend_factor, result.blend_weights):
        _set_attribute(data, BLEND, 'FLOAT', 'POINT', result.blend_weights)
    elif data.attributes.get(BLEND) is not None:
        data.attributes.remove(data.attributes[BLEND])
    tables = _helper(base + " tables)", base + " tables)", found.get("Tables"))
    _write_tables(tables, program)
    helpers = {"Result": result_obj, "Tables": tables, "Level": None}
    k = settings.normal_level
    if program.level_mesh_rows is not None:
        if k < settings.levels:
            level = _helper(f"{base} level {k})", f"{base} level {k})", found.get("Level"))
            _write_level_mesh(level, result.plan, k, program.level_mesh_rows)
            helpers["Level"] = level
        else:
            _set_attribute(data, LEVEL_ROW, 'INT', 'POINT', program.level_mesh_rows)
    if group is None:
        group = bpy.data.node_groups.new(GROUP_PREFIX + mesh.name, 'GeometryNodeTree')
        group[GROUP_TAG] = True
        group.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        group.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    flat = mesh.attributes.get("sharp_face")
    all_flat = False
    if flat is not None and flat.domain == 'FACE' and len(mesh.polygons):
        values = np.zeros(len(mesh.polygons), dtype=bool)
        flat.data.foreach_get("value", values)
        all_flat = bool(values.all())
    counts = (len(mesh.vertices), len(mesh.polygons), len(mesh.loops))
    blend = not is_identity_blend(settings.blend_factor, result.blend_weights)
    signature = _signature(program, counts, settings, helpers, all_flat, blend)
    if group.get(SIGNATURE) == signature:  # the same tree: at most another blend factor
        if blend:
            group.nodes[BLEND_FACTOR].outputs[0].default_value = float(settings.blend_factor)
    else:
        build_tree(group, program, counts, settings, helpers, all_flat, blend)
        group[SIGNATURE] = signature
    for old in found.values():  # a level mesh no longer read
        if old is not None and old not in helpers.values():
            _remove_object(old)
    for obj in objects:
        _attach(obj, group)
    return data


def _signature(program, counts, settings, helpers, all_flat, blend):
    """What a tree depends on, as a short digest (the blend factor aside)."""
    def stage(st):
        return (st.level, st.start, st.stop, st.source, st.combines, st.finish,
                [(b.start, b.stop, b.width, b.final) for b in st.blocks])
    shared = [any(n is p for p in program.positions) for n in program.normals]
    text = repr((
        [stage(st) for st in program.positions], [stage(st) for st in program.normals], shared,
        program.n_rows, program.width, program.base.level, program.base.domain,
        program.base.stored_rows, program.normal_domain, program.normal_rows is None, counts,
        settings.normal_weighting, all_flat, blend, HAS_SET_MESH_NORMAL, HAS_WARNING,
        sorted((role, obj.name) for role, obj in helpers.items() if obj is not None)))
    return digest(np.frombuffer(text.encode(), dtype=np.uint8))


def _group_of(objects):
    for obj in objects:
        modifier = modifier_of(obj)
        if modifier is not None:
            return modifier.node_group
    return None


def _attach(obj, group):
    """The object's Subdivision Shading modifier, after its last deformer."""
    modifier = modifier_of(obj)
    if modifier is None:
        modifier = obj.modifiers.new(MODIFIER_NAME, 'NODES')
    modifier.node_group = group
    modifier.show_in_editmode = False
    modifier.show_on_cage = False
    names = [m.name for m in obj.modifiers]
    here = names.index(modifier.name)
    deformers = [i for i, m in enumerate(obj.modifiers) if m != modifier and (
        m.type in DEFORM_MODIFIERS or (m.type == 'NODES' and not is_ours(m)))]
    target = (max(deformers) + 1) if deformers else 0
    if target > here:
        target -= 1
    if target != here:
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.modifier_move_to_index(modifier=modifier.name, index=target)


def _remove_object(obj):
    mesh = obj.data
    bpy.data.objects.remove(obj)
    if mesh is not None and mesh.users == 0:
        bpy.data.meshes.remove(mesh)


def release(obj):
    """Remove the object's Subdivision Shading modifier; delete what nothing else reads."""
    modifier = modifier_of(obj)
    if modifier is None:
        return
    group = modifier.node_group
    obj.modifiers.remove(modifier)
    if group.users == 0 or (group.users == 1 and group.use_fake_user):
        helpers = helpers_of(group)
        bpy.data.node_groups.remove(group)
        for helper in helpers.values():
            if helper is not None and helper.users == 0:
                _remove_object(helper)


def release_all(mesh):
    """:func:`release` on every object whose mesh is ``mesh`` (leaving the mode)."""
    for obj in [o for o in bpy.data.objects if o.data == mesh]:
        release(obj)


def cage_changed(obj):
    """The object's cage changed (Restore, Edit or Keep Result forgot it): an object
    that no longer has its own mesh as cage loses the deforming result."""
    if obj.type == 'MESH' and modifier_of(obj) is not None and not is_deforming(obj):
        release(obj)


def notes(obj, settings):
    """The reports of a run that gives ``obj`` the deforming result.

    Returns
    -------
    list of (str, str)
    """
    version = ("with its normals" if HAS_SET_MESH_NORMAL else
               "its rest normals turning with the surface (Blender 4.5+ computes them exactly)")
    reports = [('INFO', f"'{obj.name}' follows its deformation: its mesh stays as the cage and "
                        f"a Geometry Nodes modifier subdivides it after its deformers, "
                        f"{version}")]
    if settings.averaging == 'SPHERICAL' and HAS_SET_MESH_NORMAL:
        reports.append(('WARNING', f"'{obj.name}': the deforming result averages normals "
                                   f"linearly; the spherical average is the rest pose's only"))
    return reports


def problem(obj, depsgraph=None):
    """What keeps the object's deforming result from following, or None.

    Evaluates the object (``depsgraph``, default: the context's).
    """
    if modifier_of(obj) is None:
        return None
    if depsgraph is None:
        depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = getattr(evaluated, "data", None)
    if mesh is None or mesh.attributes.get(STALE_ATTRIBUTE) is None:
        return None
    before = [m.name for m in obj.modifiers[:list(obj.modifiers).index(modifier_of(obj))]
              if m.type not in DEFORM_MODIFIERS and m.type != 'NODES']
    culprit = f" ({', '.join(repr(n) for n in before)})" if before else ""
    return (f"'{obj.name}': a modifier before Subdivision Shading{culprit} changes the vertex "
            f"or face count, so the deformed mesh no longer fits; the rest pose's result is "
            f"shown. Move such modifiers after Subdivision Shading, or apply them and run again")
