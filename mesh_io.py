"""Reading a Blender mesh into flat arrays for the engine, and writing the result.

Everything goes through ``foreach_get`` / ``foreach_set`` with contiguous
numpy arrays of Blender's own dtypes; the only Python loop over elements reads vertex-group weights
(:func:`attributes.read_vertex_group_weights`), because Blender has no bulk
access to them.
"""

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from . import attributes, compat
from .ops_subdiv.cleanup import join_coincident
from .names import (BLEND_WEIGHTS_ATTRIBUTE, CORNER_EDGE, CORNER_VERT, CREASE_EDGE, CREASE_VERT,
                    CUSTOM_NORMAL, EDGE_VERTS, MATERIAL_INDEX, POSITION, SHARP_EDGE, SHARP_FACE,
                    VISUALIZE_ATTRIBUTES)

#: Attributes this add-on reads, rewrites or clears on purpose; any other
#: user attribute (not starting with ".") is lost and reported as such.
HANDLED_ATTRIBUTES = frozenset({
    POSITION, MATERIAL_INDEX, CUSTOM_NORMAL,
    SHARP_FACE, SHARP_EDGE,  # read by use_sharp_edges, written anew
    CREASE_EDGE, CREASE_VERT,  # read by use_creases (they shape the result)
    # the add-on's own outputs, written anew when asked for
    BLEND_WEIGHTS_ATTRIBUTE, *VISUALIZE_ATTRIBUTES,
})


def skip_attributes(mesh):
    """Attribute names handled on their own (or rewritten) rather than carried."""
    return HANDLED_ATTRIBUTES | {layer.name for layer in mesh.uv_layers}


class BlendWeightsError(ValueError):
    """The blend attribute is missing or of the wrong kind (user-ready message)."""


@dataclass
class UVMap:
    """One UV map: its name, values per corner and active flags."""

    name: str
    values: np.ndarray  # (C, 2) float32
    active: bool
    active_render: bool


@dataclass
class MeshInput:
    """A mesh as the engine gets it, with the data carried along.

    ``corner_verts`` / ``face_offsets`` are the engine's input faces, which
    are the mesh's triangles when the mesh was triangulated; ``material_index``
    (per engine face) and the UV values (per engine corner) follow them.
    """

    positions: np.ndarray  # (V, 3) float32
    corner_verts: np.ndarray  # (C, ) int32
    face_offsets: np.ndarray  # (F + 1, ) int32
    material_index: np.ndarray | None  # (F, ) int32
    uv_maps: list  # of UVMap
    n_faces: int  # faces of the Blender mesh
    n_triangulated: int  # faces with more than 3 corners that were triangulated
    corner_source: np.ndarray = None  # (C, ) mesh corner of every engine corner
    face_source: np.ndarray = None  # (F, ) mesh face of every engine face
    attributes: list = field(default_factory=list)  # of attributes.Attribute, mesh domains
    shape_keys: list = field(default_factory=list)  # of attributes.ShapeKey
    vertex_groups: object = None  # attributes.VertexGroups of the object, or None
    sharp_edges: np.ndarray | None = None  # (S, 2) vertex pairs to keep sharp
    creases: tuple | None = None  # see read_creases
    read_sharp: bool = False  # use_sharp_edges: sharp_edges were read (None: none marked)


@dataclass
class MeshOutput:
    """Everything written back to the mesh, ready for ``foreach_set``.

    The geometry arrays in Blender's dtypes (``positions``, ``corner_verts``,
    ``loop_starts``, ``edges``, ``corner_edges``) are made from ``result`` on
    first use: a re-run that keeps the mesh's faces never converts them.
    """

    result: object  # the engine's SubdivisionResult
    material_index: np.ndarray | None  # (F', ) int32
    uv_maps: list  # of UVMap, values per output corner
    normals: np.ndarray | None  # (V', 3) float32, None: computed while writing
    blend_weights: np.ndarray | None  # (V', ) float32, or None to not store
    attributes: list = field(default_factory=list)  # of attributes.Attribute
    shape_keys: list = field(default_factory=list)  # of attributes.ShapeKey
    vertex_groups: object = None  # attributes.VertexGroups, or None
    corner_normals: np.ndarray | None = None  # (C', 3) float32 when sharp edges split normals
    sharp_edges: np.ndarray | None = None  # (E', ) bool, the children of sharp edges

    @cached_property
    def positions(self):
        """(V' * 3,) float32"""
        return np.ascontiguousarray(self.result.positions, dtype=np.float32).ravel()

    @cached_property
    def corner_verts(self):
        """(C',) int32"""
        return np.ascontiguousarray(self.result.corner_verts, dtype=np.int32)

    @cached_property
    def loop_starts(self):
        """(F',) int32"""
        return np.ascontiguousarray(self.result.face_offsets[:-1], dtype=np.int32)

    @cached_property
    def edges(self):
        """(E' * 2,) int32"""
        return np.ascontiguousarray(self.result.edges, dtype=np.int32).ravel()

    @cached_property
    def corner_edges(self):
        """(C',) int32"""
        return np.ascontiguousarray(self.result.corner_edges, dtype=np.int32)


def _get(collection, prop, count, width, dtype):
    """``foreach_get`` a property into a new flat array of ``count * width``."""
    values = np.empty(count * width, dtype=dtype)
    collection.foreach_get(prop, values)
    return values


def _set(collection, prop, values, dtype):
    """``foreach_set`` a property from any array, converted to a flat ``dtype`` array."""
    collection.foreach_set(prop, np.ascontiguousarray(values, dtype=dtype).ravel())


def read_topology(mesh):
    """Positions and faces of a mesh.

    Parameters
    ----------
    mesh : bpy.types.Mesh

    Returns
    -------
    positions : (V, 3) float32 array
    corner_verts : (C, ) int32 array
    face_offsets : (F + 1, ) int32 array
        Start corner of every face, then C.
    """
    n_verts, n_corners, n_faces = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
    positions = _get(mesh.attributes[POSITION].data, "vector", n_verts, 3, np.float32)
    corner_verts = _get(mesh.attributes[CORNER_VERT].data, "value", n_corners, 1, np.int32)
    face_offsets = np.empty(n_faces + 1, dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", face_offsets[:-1])
    face_offsets[-1] = n_corners
    return positions.reshape(n_verts, 3), corner_verts, face_offsets


def read_sharp_edges(mesh, face_offsets):
    """The mesh's sharp edges as vertex pairs, or None if it has none.

    Edges marked sharp always count.  Faces shaded flat count (all their edges
    become sharp) only when some faces are smooth: a mesh that is flat
    everywhere is in Blender's default state for new primitives, not marked
    by an artist, and is subdivided smooth.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    face_offsets : (F + 1,) int
        The mesh's face offsets (already read by :func:`read_topology`).

    Returns
    -------
    (S, 2) int32 array or None
    """
    n_edges = len(mesh.edges)
    if n_edges == 0:
        return None
    sharp = np.zeros(n_edges, dtype=bool)
    edge_attr = mesh.attributes.get(SHARP_EDGE)
    if edge_attr is not None and edge_attr.domain == 'EDGE':
        edge_attr.data.foreach_get("value", sharp)
    face_attr = mesh.attributes.get(SHARP_FACE)
    if face_attr is not None and face_attr.domain == 'FACE':
        flat = np.zeros(len(mesh.polygons), dtype=bool)
        face_attr.data.foreach_get("value", flat)
        if flat.any() and not flat.all():
            corner_edge = _get(mesh.attributes[CORNER_EDGE].data, "value", len(mesh.loops), 1,
                               np.int32)
            sharp[corner_edge[np.repeat(flat, np.diff(face_offsets))]] = True
    if not sharp.any():
        return None
    verts = _get(mesh.attributes[EDGE_VERTS].data, "value", n_edges, 2, np.int32)
    return verts.reshape(-1, 2)[sharp]


def read_creases(mesh):
    """Blender's edge and vertex creases as OpenSubdiv sharpness, or None.

    A crease ``c`` in [0, 1] is the sharpness ``10 c**2``, as Blender's
    Subdivision Surface modifier converts it (checked against the modifier).

    Returns
    -------
    (pairs (S, 2) int32, edge sharpness (S,), vertex sharpness (V,) or None) or None
    """
    pairs = edge_values = vertex_values = None
    edge_attr = mesh.attributes.get(CREASE_EDGE)
    if edge_attr is not None and edge_attr.domain == 'EDGE' and edge_attr.data_type == 'FLOAT':
        c = _get(edge_attr.data, "value", len(mesh.edges), 1, np.float32)
        used = c > 0
        verts = _get(mesh.attributes[EDGE_VERTS].data, "value", len(mesh.edges), 2, np.int32)
        pairs, edge_values = verts.reshape(-1, 2)[used], 10.0 * c[used].astype(np.float64) ** 2
    vert_attr = mesh.attributes.get(CREASE_VERT)
    if vert_attr is not None and vert_attr.domain == 'POINT' and vert_attr.data_type == 'FLOAT':
        c = _get(vert_attr.data, "value", len(mesh.vertices), 1, np.float32)
        if np.any(c > 0):
            vertex_values = 10.0 * np.clip(c, 0.0, 1.0).astype(np.float64) ** 2
    if (pairs is None or pairs.size == 0) and vertex_values is None:
        return None
    return pairs, edge_values, vertex_values


def read_material_index(mesh):
    """The material index of every face, or None if the mesh has none stored.

    Returns
    -------
    (F, ) int32 array or None
    """
    attribute = mesh.attributes.get(MATERIAL_INDEX)
    if attribute is None or attribute.domain != 'FACE':
        return None
    return _get(attribute.data, "value", len(mesh.polygons), 1, np.int32)


def read_uv_maps(mesh):
    """Every UV map of the mesh with its active / active-render flags.

    Returns
    -------
    list of UVMap
        Values are (C, 2) float32, read through the FLOAT2 corner attribute.
    """
    active = mesh.uv_layers.active
    active_name = active.name if active is not None else None
    n_corners = len(mesh.loops)
    return [
        UVMap(
            name=layer.name,
            values=_get(mesh.attributes[layer.name].data, "vector",
                        n_corners, 2, np.float32).reshape(n_corners, 2),
            active=layer.name == active_name,
            active_render=layer.active_render,
        )
        for layer in mesh.uv_layers
    ]


def read_loop_triangles(mesh):
    """Blender's own triangulation of the mesh (the mesh is not modified).

    Returns
    -------
    tri_corners : (T, 3) int32 array
        The three corners (loop indices) of every triangle.
    tri_faces : (T, ) int32 array
        The face each triangle comes from.
    """
    mesh.calc_loop_triangles()
    n_tris = len(mesh.loop_triangles)
    tri_corners = _get(mesh.loop_triangles, "loops", n_tris, 3, np.int32)
    tri_faces = _get(mesh.loop_triangles, "polygon_index", n_tris, 1, np.int32)
    return tri_corners.reshape(n_tris, 3), tri_faces


def triangulated(mesh_input, tri_corners, tri_faces):
    """Replace the faces of a mesh input by triangles, carrying the data along.

    Parameters
    ----------
    mesh_input : MeshInput
    tri_corners : (T, 3) int array
        Input corners of every triangle.
    tri_faces : (T, ) int array
        Input face of every triangle.

    Returns
    -------
    MeshInput
        Engine faces are the triangles; ``n_triangulated`` counts the input
        faces with more than three corners.
    """
    corners = tri_corners.ravel()
    face_sizes = np.diff(mesh_input.face_offsets)
    material = mesh_input.material_index
    return MeshInput(
        positions=mesh_input.positions,
        corner_verts=mesh_input.corner_verts[corners],
        face_offsets=np.arange(0, corners.size + 1, 3, dtype=np.int32),
        material_index=None if material is None else material[tri_faces],
        uv_maps=[
            UVMap(uv.name, uv.values[corners], uv.active, uv.active_render)
            for uv in mesh_input.uv_maps
        ],
        n_faces=mesh_input.n_faces,
        n_triangulated=int(np.count_nonzero(face_sizes > 3)),
        corner_source=corners,
        face_source=tri_faces,
        attributes=mesh_input.attributes,
        shape_keys=mesh_input.shape_keys,
        vertex_groups=mesh_input.vertex_groups,
        sharp_edges=mesh_input.sharp_edges,
        creases=mesh_input.creases,
        read_sharp=mesh_input.read_sharp,
    )


def read_mesh(mesh, triangles_only, obj=None, use_sharp_edges=False, use_creases=False):
    """Read a mesh for the engine.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    triangles_only : bool
        The scheme needs triangles: faces with more than three corners are
        triangulated with Blender's own triangulation.
    obj : bpy.types.Object, optional
        An object using the mesh, for its vertex groups.
    use_sharp_edges : bool
        Read the sharp edges (see :func:`read_sharp_edges`).
    use_creases : bool
        Read the edge and vertex creases (see :func:`read_creases`).

    Returns
    -------
    MeshInput
    """
    positions, corner_verts, face_offsets = read_topology(mesh)
    mesh_input = MeshInput(
        positions=positions,
        corner_verts=corner_verts,
        face_offsets=face_offsets,
        material_index=read_material_index(mesh),
        uv_maps=read_uv_maps(mesh),
        n_faces=len(mesh.polygons),
        n_triangulated=0,
        corner_source=np.arange(len(mesh.loops)),
        face_source=np.arange(len(mesh.polygons)),
        attributes=attributes.read_attributes(mesh, skip_attributes(mesh)),
        shape_keys=attributes.read_shape_keys(mesh),
        vertex_groups=attributes.read_vertex_groups(obj, mesh),
        sharp_edges=read_sharp_edges(mesh, face_offsets) if use_sharp_edges else None,
        creases=read_creases(mesh) if use_creases else None,
        read_sharp=use_sharp_edges,
    )
    if triangles_only and np.any(np.diff(face_offsets) > 3):
        mesh_input = triangulated(mesh_input, *read_loop_triangles(mesh))
    return mesh_input


@dataclass
class JoinedInput:
    """What :func:`join_split_vertices` did to a mesh input."""

    n_joined: int = 0  # input vertices joined to an earlier one
    n_seams: int = 0  # joined edges kept sharp (the sides' normals differ)
    differing: tuple = ()  # names of the per-vertex data whose joined copies differed


def _first_of_groups(values, joined):
    """Per-vertex ``values`` (V, ...) on the joined vertices, and whether any
    joined copy held another value than its group's first."""
    kept = values[joined.kept]
    differs = bool(np.any(kept[joined.vertex_map] != values))
    return kept, differs


def join_split_vertices(mesh_input, corner_normals=None):
    """Join the input's vertices that sit at the same position.

    Files split a mesh along its hard edges and UV seams (glTF, PLY and many
    game exporters store a vertex per normal and UV); subdivided as they
    are, the pieces come apart.  Joined first, they are one surface: the
    joined edges where the file's normals differ (``corner_normals``, see
    :func:`ops_subdiv.cleanup.join_coincident`) join the sharp edges when
    ``mesh_input`` reads them, so the result shades as the input did.
    Per-vertex data (attributes, shape keys, vertex groups, vertex creases)
    takes each group's first vertex's values; where the copies differed the
    returned :class:`JoinedInput` names the data.  Nothing joined: the input
    is returned as it is (numbering and all).

    Parameters
    ----------
    mesh_input : MeshInput
    corner_normals : (C_mesh, 3) float, optional
        The mesh's shading normal of every mesh corner (``corner_source``
        picks the engine's corners); None: every joined edge is a seam.

    Returns
    -------
    mesh_input : MeshInput
    joined : JoinedInput
    """
    if not np.isfinite(mesh_input.positions).all():
        return mesh_input, JoinedInput()  # the engine names the bad vertices
    normals = None if corner_normals is None else corner_normals[mesh_input.corner_source]
    j = join_coincident(mesh_input.positions, mesh_input.corner_verts,
                        mesh_input.face_offsets, corner_normals=normals)
    if j.n_joined == 0:
        return mesh_input, JoinedInput()
    differing = []
    point_attributes = []
    for attribute in mesh_input.attributes:
        if attribute.domain == 'POINT':
            values, differs = _first_of_groups(attribute.values, j)
            attribute = attributes.Attribute(attribute.name, attribute.domain,
                                             attribute.data_type, values)
            if differs:
                differing.append(attribute.name)
        point_attributes.append(attribute)
    shape_keys = []
    for key in mesh_input.shape_keys:
        positions, differs = _first_of_groups(key.positions, j)
        if differs:
            differing.append(f"shape key {key.name}")
        shape_keys.append(replace(key, positions=positions))
    groups = mesh_input.vertex_groups
    if groups is not None:
        weights, differs = _first_of_groups(groups.weights.T, j)
        if differs:
            differing.append("vertex group weights")
        groups = replace(groups, weights=np.ascontiguousarray(weights.T))
    creases = mesh_input.creases
    if creases is not None:
        pairs, edge_values, vertex_values = creases
        if pairs is not None:
            pairs = j.vertex_map[pairs]
        if vertex_values is not None:
            vertex_values, differs = _first_of_groups(vertex_values, j)
            if differs:
                differing.append("vertex creases")
        creases = (pairs, edge_values, vertex_values)
    sharp = mesh_input.sharp_edges
    if sharp is not None or mesh_input.read_sharp:
        parts = [j.sharp_edges] + ([] if sharp is None else [j.vertex_map[sharp]])
        sharp = np.concatenate(parts).astype(np.int32)
        sharp = sharp if len(sharp) else None
    joined_input = replace(
        mesh_input, positions=j.positions.astype(mesh_input.positions.dtype),
        corner_verts=j.corner_verts.astype(np.int32), attributes=point_attributes,
        shape_keys=shape_keys, vertex_groups=groups, sharp_edges=sharp, creases=creases)
    return joined_input, JoinedInput(j.n_joined, len(j.sharp_edges), tuple(differing))


#: Custom normals within this angle (degrees) of their face's normal at this
#: share of the corners are the face normals (a faceted file), not authored.
FACETED_NORMAL_ANGLE = 1.0
FACETED_NORMAL_SHARE = 0.99


def authored_normals(mesh, corner_normals):
    """The mesh's custom corner normals, when they are more than its face normals.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    corner_normals : (C, 3) float32 array or None
        The mesh's corner normals when it has custom ones
        (:func:`compat.read_corner_normals`), else None.

    Returns
    -------
    normals : (C, 3) float32 array or None
        ``corner_normals``; None when there are none, or when they are (nearly
        everywhere) the normals of their faces, as a file with one normal per
        face stores them.
    faceted : bool
        The mesh has custom normals and they are its face normals.
    """
    if corner_normals is None or len(corner_normals) == 0:
        return None, False
    faces = _get(mesh.polygons, "normal", len(mesh.polygons), 3, np.float32).reshape(-1, 3)
    sizes = np.diff(np.append(_get(mesh.polygons, "loop_start", len(mesh.polygons), 1,
                                   np.int32), len(mesh.loops)))
    cos = np.einsum("ij,ij->i", corner_normals, np.repeat(faces, sizes, axis=0))
    on_face = np.count_nonzero(cos >= np.cos(np.radians(FACETED_NORMAL_ANGLE)))
    if on_face >= FACETED_NORMAL_SHARE * len(corner_normals):
        return None, True
    return corner_normals, False


def read_blend_weights(obj, mesh, name):
    """Blend weights from a float point attribute or a vertex group.

    Parameters
    ----------
    obj : bpy.types.Object
        Owner of the vertex groups.
    mesh : bpy.types.Mesh
    name : str

    Returns
    -------
    (V, ) float array

    Raises
    ------
    BlendWeightsError
        If there is neither a float point attribute nor a vertex group of
        that name.
    """
    if not name:
        raise BlendWeightsError(
            "Blend Source is Attribute but no Blend Attribute is set")
    attribute = mesh.attributes.get(name)
    if attribute is not None and attribute.domain == 'POINT' and attribute.data_type == 'FLOAT':
        return _get(attribute.data, "value", len(mesh.vertices), 1, np.float32)
    group = obj.vertex_groups.get(name)
    if group is not None:
        return attributes.read_vertex_group_weights(mesh, group.index + 1)[group.index]
    if attribute is not None:
        raise BlendWeightsError(
            f"'{obj.name}': blend attribute '{name}' is a {attribute.data_type} attribute "
            f"on the {attribute.domain} domain; expected a float point attribute "
            f"(FLOAT on POINT) or a vertex group")
    raise BlendWeightsError(
        f"'{obj.name}' has no float point attribute or vertex group named '{name}'")


#: Blender stores positions as float32: larger coordinates become infinite.
FLOAT32_MAX = float(np.finfo(np.float32).max)


def overflowing_vertices(result):
    """Vertices of an engine result that float32 cannot hold (infinite or NaN when
    written): Butterfly's negative weights overshoot finite input near 3.4e38.

    Returns
    -------
    int
    """
    positions = np.asarray(result.positions)
    if positions.size == 0:
        return 0
    largest = np.abs(positions).max()
    if largest <= FLOAT32_MAX:  # NaN compares False: counted below
        return 0
    inside = np.abs(positions) <= FLOAT32_MAX
    return int(np.count_nonzero(~inside.all(axis=1)))


def mirror_seam_vertices(obj, mesh_input):
    """Boundary vertices of the input on the plane of one of the object's Mirror
    modifiers (the seam the modifier closes after the subdivision), or 0.

    A vertex counts when it is on an open boundary and within the modifier's merge
    distance (at least 1e-5 of the mesh's size) of a mirrored axis plane through
    the object's origin (a mirror object moves the plane: not checked then).
    """
    mirrors = [modifier for modifier in obj.modifiers if modifier.type == 'MIRROR'
               and modifier.show_viewport and modifier.mirror_object is None]
    if not mirrors:
        return 0
    corner_verts, offsets = mesh_input.corner_verts, mesh_input.face_offsets
    following = np.arange(1, corner_verts.size + 1)
    following[offsets[1:] - 1] = offsets[:-1]  # each face's last corner to its first
    pairs = np.sort(np.stack([corner_verts, corner_verts[following]], axis=1), axis=1)
    edges, counts = np.unique(pairs, axis=0, return_counts=True)
    boundary = np.unique(edges[counts == 1])
    if boundary.size == 0:
        return 0
    points = mesh_input.positions[boundary]
    size = float(np.ptp(mesh_input.positions, axis=0).max()) or 1.0
    seam = np.zeros(boundary.size, dtype=bool)
    for modifier in mirrors:
        distance = max(modifier.merge_threshold if modifier.use_mirror_merge else 0.0,
                       1e-5 * size)
        for axis, used in enumerate(modifier.use_axis):
            if used:
                seam |= np.abs(points[:, axis]) <= distance
    return int(np.count_nonzero(seam))


def dropped_data(mesh):
    """Names of the mesh data that subdivision does not carry over.

    Parameters
    ----------
    mesh : bpy.types.Mesh

    Returns
    -------
    list of str
        User attributes that are not carried (edge attributes, unusual
        types), then the number of loose edges, if any.
    """
    skip = skip_attributes(mesh)
    names = [
        f"{attribute.name} ({attribute.domain.lower()} {attribute.data_type.lower()})"
        for attribute in mesh.attributes
        if not attribute.name.startswith(".") and attribute.name not in skip
        and not attributes.carried(attribute)
    ]
    loose = count_loose_edges(mesh)
    if loose:
        names.append(f"{loose} loose edge{'s' if loose > 1 else ''}")
    return names


def count_loose_edges(mesh):
    """Number of edges that belong to no face (they are not kept).

    Returns
    -------
    int
    """
    if len(mesh.edges) == 0:
        return 0
    corner_edge = _get(mesh.attributes[CORNER_EDGE].data, "value", len(mesh.loops), 1, np.int32)
    used = np.zeros(len(mesh.edges), dtype=bool)
    used[corner_edge] = True
    return int(np.count_nonzero(~used))


def build_output(mesh_input, result, store_blend_weights, uv_smooth="NONE"):
    """Turn an engine result into the arrays written to the mesh.

    Parameters
    ----------
    mesh_input : MeshInput
        What the engine got (material per engine face, UVs per engine corner).
    result : ops_subdiv result
    store_blend_weights : bool
    uv_smooth : {'NONE', 'PRESERVE_BOUNDARIES'}
        How UV maps are interpolated (Blender's modifier setting of that name).

    Returns
    -------
    MeshOutput
    """
    material = mesh_input.material_index
    uv_maps = mesh_input.uv_maps
    # each map has its own seams, so each is smoothed on its own
    uv_out = [
        UVMap(uv.name, np.ascontiguousarray(
            result.interpolate_corners(uv.values, uv_smooth), dtype=np.float32),
            uv.active, uv.active_render)
        for uv in uv_maps
    ]
    rule = "LINEAR" if result.settings.geometry == "FLAT" else "SUBDIVISION"
    carried = [attributes.carry(a, result, mesh_input.corner_source, mesh_input.face_source,
                                rule) for a in mesh_input.attributes]
    return MeshOutput(
        attributes=carried,
        shape_keys=attributes.carry_shape_keys(mesh_input.shape_keys, result, rule),
        vertex_groups=attributes.carry_vertex_groups(mesh_input.vertex_groups, result, rule),
        corner_normals=(None if result.sharp_edges is None
                        else np.ascontiguousarray(result.corner_normals, dtype=np.float32)),
        sharp_edges=result.sharp_edges,
        result=result,
        material_index=None if material is None else material[result.face_origin],
        uv_maps=uv_out,
        normals=(None if result.normals is None
                 else np.ascontiguousarray(result.normals, dtype=np.float32)),
        blend_weights=(np.ascontiguousarray(result.blend_weights, dtype=np.float32)
                       if store_blend_weights else None),
    )


def _write_topology(mesh, output):
    """Replace the geometry of the mesh by the output's vertices and faces."""
    n_verts = output.positions.size // 3
    mesh.clear_geometry()
    mesh.vertices.add(n_verts)
    mesh.loops.add(output.corner_verts.size)
    mesh.polygons.add(output.loop_starts.size)
    _set(mesh.attributes[POSITION].data, "vector", output.positions, np.float32)
    _set(mesh.attributes[CORNER_VERT].data, "value", output.corner_verts, np.int32)
    _set(mesh.polygons, "loop_start", output.loop_starts, np.int32)
    # the engine knows the edges: writing them is about 3x faster than calc_edges
    mesh.edges.add(output.edges.size // 2)
    _set(mesh.attributes[EDGE_VERTS].data, "value", output.edges, np.int32)
    _set(mesh.attributes[CORNER_EDGE].data, "value", output.corner_edges, np.int32)
    mesh.update()


def _write_uv_maps(mesh, uv_maps):
    """Write the UV maps by name with their values and active flags.

    A mesh that kept its faces (a re-run on a deformed cage) still has its UV
    maps: each is written in place (a new one would be named ``UVMap.001``, one
    more on every re-run); maps the output does not have are removed.
    """
    wanted = {uv.name for uv in uv_maps}
    for layer in [layer for layer in mesh.uv_layers if layer.name not in wanted]:
        mesh.uv_layers.remove(layer)
    layers = []
    for uv in uv_maps:
        layer = mesh.uv_layers.get(uv.name)
        if layer is None or len(layer.data) != len(uv.values):
            if layer is not None:
                mesh.uv_layers.remove(layer)
            layer = mesh.uv_layers.new(name=uv.name, do_init=False)
        _set(mesh.attributes[layer.name].data, "vector", uv.values, np.float32)
        layers.append(layer.name)
    for uv, name in zip(uv_maps, layers):
        layer = mesh.uv_layers[name]
        if uv.active:
            mesh.uv_layers.active = layer
        if uv.active_render:
            layer.active_render = True


def _write_attribute(mesh, name, data_type, domain, prop, values):
    """Create a generic attribute (replacing one of that name) and fill it."""
    existing = mesh.attributes.get(name)
    if existing is not None:
        mesh.attributes.remove(existing)
    attribute = mesh.attributes.new(name, data_type, domain)
    dtype = {'FLOAT': np.float32, 'BOOLEAN': bool}.get(data_type, np.int32)
    _set(attribute.data, prop, values, dtype)


def _write_geometry_and_data(mesh, output, owner, keep, saved_keys):
    """The part of :func:`write_mesh` before the normals."""
    if keep is None:
        _write_topology(mesh, output)
    elif keep == 'TOPOLOGY':
        _set(mesh.attributes[POSITION].data, "vector", output.positions, np.float32)
        mesh.update()
    if keep != 'DATA':
        if output.material_index is not None:
            _write_attribute(mesh, MATERIAL_INDEX, 'INT', 'FACE', "value",
                             output.material_index)
        _write_uv_maps(mesh, output.uv_maps)
        attributes.write_attributes(mesh, output.attributes)
        attributes.write_shape_keys(owner, output.shape_keys, saved_keys)
        attributes.write_vertex_groups(owner, output.vertex_groups)


def write_mesh(mesh, output, owner, final_normals=None, keep=None):
    """Write the subdivided mesh in place (name, materials and users are kept),
    with the object's shape keys and vertex groups.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    output : MeshOutput
    owner : bpy.types.Object
        An object using ``mesh``: its shape keys and vertex groups are rewritten.
    final_normals : callable, optional
        ``final_normals(mesh) -> (V', 3)``: called once the geometry is
        written, for the custom normals when ``output.normals`` is None (they
        may depend on Blender's own normals of the new geometry).
    keep : {None, 'TOPOLOGY', 'DATA'}
        What the mesh already holds from an earlier write of the same
        output: ``'TOPOLOGY'``, its vertices, faces and edges (only the
        positions and the data are written); ``'DATA'``, also the positions,
        UV maps, attributes, shape keys and vertex groups (only the normals
        and blend weights are written).
    """
    saved_keys = None
    if keep != 'DATA' and (output.shape_keys or owner.data.shape_keys is not None):
        saved_keys = attributes.keep_shape_key_state(owner.data)  # animation, absolute keys
        owner.shape_key_clear()  # recreated below at the new vertex count
    try:
        _write_geometry_and_data(mesh, output, owner, keep, saved_keys)
    except BaseException:
        attributes.discard_shape_key_state(saved_keys)
        raise
    if output.blend_weights is not None:
        _write_attribute(mesh, BLEND_WEIGHTS_ATTRIBUTE, 'FLOAT', 'POINT', "value",
                         output.blend_weights)
    if output.sharp_edges is not None:
        if keep != 'DATA':  # a reblend keeps them (and any the artist marked since)
            _write_attribute(mesh, SHARP_EDGE, 'BOOLEAN', 'EDGE', "value", output.sharp_edges)
        compat.set_custom_corner_normals(mesh, output.corner_normals)
    else:
        normals = output.normals if output.normals is not None else final_normals(mesh)
        compat.set_custom_normals(mesh, normals)
    mesh.update()
