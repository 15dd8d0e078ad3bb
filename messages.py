"""The texts a run reports: pure functions of names and numbers (no bpy).

The operator, Live and the command all show these; tests check them as text.
"""

from .ops_subdiv import SCHEMES

#: Reports are given in this order (stable within a level).
REPORT_ORDER = {'INFO': 0, 'WARNING': 1, 'ERROR': 2}

#: Peak memory while computing, per output face (measured; see docs/speed.md).
BYTES_PER_FACE = 1300


def ordered_reports(messages):
    """Sort ``(level, text)`` reports by rising severity, stable within a level.

    The UI shows the last report, so warnings and errors come after infos.
    """
    return sorted(messages, key=lambda message: REPORT_ORDER[message[0]])


def triangulation_message(obj_name, n_faces, scheme):
    """INFO text after triangulating faces for a triangle scheme."""
    return f"Triangulated {n_faces} faces of '{obj_name}' for {SCHEMES[scheme].label}"


def skipped_message(names):
    """WARNING text for selected objects that are not meshes."""
    listed = ", ".join(f"'{name}'" for name in names)
    noun = "object" if len(names) == 1 else "objects"
    return f"Skipped {len(names)} non-mesh {noun}: {listed}"


def no_faces_message(names):
    """WARNING text for selected meshes that have no faces."""
    listed = ", ".join(f"'{name}'" for name in names)
    return f"Skipped meshes without faces: {listed}"


def custom_normals_fallback_message(obj_name):
    """WARNING text when CUSTOM weighting finds no custom normals."""
    return (f"'{obj_name}' has no custom normals; its own normals were used "
            f"as base normals")


def custom_normals_replaced_message(obj_name):
    """INFO text: the mesh's own custom normals gave way to the shading normals."""
    return f"'{obj_name}': its custom normals were replaced by the subdivision shading normals"


def custom_normals_kept_message(obj_name):
    """INFO text: Auto weighting took the mesh's own custom normals as base normals."""
    return (f"'{obj_name}': its own custom normals are the base normals (Weighting: Auto); "
            f"set Weighting to Angle to recompute them from the faces")


def faceted_normals_message(obj_name):
    """INFO text: Auto weighting found custom normals that are only the face normals."""
    return (f"'{obj_name}': its custom normals are its face normals (a file with one normal "
            f"per face), so the base normals were computed from the faces (Weighting: Auto)")


def joined_message(obj_name, n_joined, n_seams):
    """INFO text: split vertices were joined before subdividing."""
    sharp = (f"; {n_seams} joined edge(s) where the normals differ stay sharp"
             if n_seams else "")
    return (f"'{obj_name}': {n_joined} split vertices at the same position as another were "
            f"joined, so the pieces are subdivided as one surface{sharp} (turn off Join Split "
            f"Vertices to subdivide each piece alone)")


def joined_differing_message(obj_name, names):
    """WARNING text: joined copies of a vertex held different per-vertex data."""
    return (f"'{obj_name}': joined vertices held different {', '.join(names)}; each joined "
            f"vertex keeps its first copy's (turn off Join Split Vertices to keep them apart)")


def dropped_data_message(obj_name, names):
    """WARNING text for mesh data that is not carried over."""
    return f"'{obj_name}': not carried over: {', '.join(names)}"


def object_message(obj_name, error):
    """A report about one object: its name, then the engine's text."""
    return f"'{obj_name}': {error}"


def modifiers_message(obj_name, count):
    """INFO text: the base mesh was subdivided, the modifiers stay on top of it."""
    return (f"'{obj_name}': subdivided its base mesh; its {count} modifier(s) now act "
            f"on the subdivided mesh")


def summary_message(n_meshes, n_objects, faces_in, faces_out):
    """INFO text after a successful run."""
    meshes = "mesh" if n_meshes == 1 else "meshes"
    objects = "object" if n_objects == 1 else "objects"
    return (f"Subdivision Shading: {n_meshes} {meshes} ({n_objects} {objects}), "
            f"{faces_in} -> {faces_out} faces")


#: Peak memory per value of carried data per output face (an attribute's float,
#: a UV coordinate, a shape key's coordinate), measured: 32 corner colours at
#: 500k faces peak at 2.4 GB against 0.36 GB plain (benchmarks; issue 15).
BYTES_PER_VALUE = 8

#: Values a vertex group costs per output face (its weights go through the
#: stencils in float64 and are written through a float attribute): 128 groups
#: took 5x the memory of the plain run.
VALUES_PER_GROUP = 3


def carried_values(point=0, corner=0, face=0, groups=0):
    """Values carried per output face, for the memory estimate.

    Parameters
    ----------
    point, corner, face : int
        Values per element of the carried data of each domain (a colour is 4, a
        UV map 2, a shape key 3 point values); the first UV map is part of
        :data:`BYTES_PER_FACE` and is not counted here.
    groups : int
        Vertex groups.

    Returns
    -------
    int
        Per output face: a vertex per face, four corners (quads; triangles have
        three corners and half a vertex, so this is the larger).
    """
    return point + 4 * corner + face + VALUES_PER_GROUP * groups


def run_bytes(faces, values=0):
    """Estimated peak memory (bytes) of a run giving ``faces`` faces with ``values``
    carried values per face (see :func:`carried_values`)."""
    return faces * (BYTES_PER_FACE + BYTES_PER_VALUE * values)


def too_large_message(name, faces, levels, limit, values=0):
    """ERROR text for a result over the output-size limit, with the estimate.

    The limit is in faces of a plain mesh; a mesh carrying much data (colours,
    UV maps, vertex groups, shape keys) reaches the memory of the limit sooner.
    """
    gigabytes = run_bytes(faces, values) / 1e9
    carried = ", with its attributes, UV maps, vertex groups and shape keys" if values else ""
    return (f"'{name}' would get about {faces:,} faces at {levels} levels (about "
            f"{gigabytes:.1f} GB while computing{carried}); the limit is {limit:,} faces, "
            f"about {run_bytes(limit) / 1e9:.1f} GB (Preferences > Add-ons > Subdivision "
            f"Shading, or --max-faces on the command line): lower Levels")


def cage_as_data_message(names, mesh_name, holder):
    """ERROR text: the objects' mesh is another object's cage (its original)."""
    listed = ", ".join(f"'{name}'" for name in names)
    return (f"{listed} use{'s' if len(names) == 1 else ''} the mesh '{mesh_name}', the cage "
            f"(original mesh) of '{holder}': a run would overwrite that original. Give "
            f"{listed} a copy of it first (Object Data: the number next to its name)")


def reserved_group_message(obj_name, group):
    """ERROR text: a vertex group's name is taken by an attribute the result has."""
    return (f"'{obj_name}': the vertex group '{group}' has the name of an attribute (or UV "
            f"map) of the mesh, or a name Blender reserves; writing it would replace that "
            f"data. Rename the vertex group first")


def overflow_message(obj_name, count, scheme):
    """ERROR text: the subdivided positions do not fit Blender's floats."""
    return (f"'{obj_name}': {count} subdivided vertices would lie beyond Blender's "
            f"largest coordinate (3.4e38): {SCHEMES[scheme].label} overshoots coordinates "
            f"that near; scale the mesh down first")


def mirror_message(obj_name, count):
    """WARNING text: a Mirror modifier's seam is an open boundary for the run."""
    return (f"'{obj_name}': its Mirror modifier joins the halves after the subdivision, so "
            f"the {count} boundary vertices on the mirror plane get the boundary rule and "
            f"the normals there tilt out of the plane (a visible seam). Apply the Mirror "
            f"modifier first, or run on the mirrored mesh")


def write_failed_message(obj_name, error):
    """ERROR text: writing a mesh failed; every mesh of the run was put back."""
    return (f"Could not write '{obj_name}' ({type(error).__name__}: {error}); every "
            f"mesh of the run was put back as it was")


def busy_message():
    """ERROR text: a run was started while another one is going on (a handler)."""
    return "Subdivision Shading is already running (called again from a handler)"


def live_not_applied_message(obj_name, mode):
    """The Live status when a change cannot be applied in the object's mode."""
    shown = mode.replace("_", " ").title()
    return f"Not applied: '{obj_name}' is in {shown} Mode; Live applies in Object Mode"


def linked_message(obj):
    """ERROR text for an object or mesh that cannot be edited, or None.

    Parameters
    ----------
    obj : bpy.types.Object
        Read through ``library``, ``data.library`` and ``data.override_library``.
    """
    mesh = obj.data
    if obj.library is not None:
        return f"'{obj.name}' is linked from library '{obj.library.filepath}'; make it local first"
    if mesh.library is not None:
        return (f"'{obj.name}' uses mesh '{mesh.name}' linked from library "
                f"'{mesh.library.filepath}'; make it local first")
    if mesh.override_library is not None:
        return (f"'{obj.name}' uses mesh '{mesh.name}', a library override; "
                f"make it local first")
    return None
