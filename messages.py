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


def too_large_message(name, faces, levels, limit):
    """ERROR text for a result over the output-size limit, with the estimate."""
    gigabytes = faces * BYTES_PER_FACE / 1e9
    return (f"'{name}' would get about {faces:,} faces at {levels} levels (about "
            f"{gigabytes:.1f} GB while computing); the limit is {limit:,} faces "
            f"(Preferences > Add-ons > Subdivision Shading): lower Levels")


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
