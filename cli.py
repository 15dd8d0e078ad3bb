"""Headless command: ``blender -b [scene.blend] -c subdivision_shading [options] [inputs...]``.

Registered with ``bpy.utils.register_cli_command`` (Blender 4.2+).  Every
property of ``bpy.ops.object.subdivision_shading`` is an option of the same
name (``levels`` -> ``--levels``, ``use_creases`` -> ``--use-creases`` /
``--no-use-creases``); the options are built from the operator's RNA at run
time, so a property added to the operator is an option at once.

Inputs are mesh files read with Blender's importers (OBJ, PLY, STL, glTF,
FBX) or .blend files; without inputs the open file is processed.  Each input
is subdivided (the selected objects, default every mesh object of the view
layer) and written to ``-o/--output`` (a file, or a folder for several
inputs) or, for .blend files, back to itself with ``--save``.

Messages go to stderr, every line starting with ``subdivision_shading:``.
Exit codes: 0 all written, 1 an input failed (the others are still done),
2 a usage error (nothing done).

The parts that do not touch Blender (options, parsing, globbing, where each
input goes, formats) are in :mod:`cli_options`; this module reads, subdivides
and writes with Blender, and registers the command.
"""

import os
import sys
import time

import bpy
import numpy as np

from . import compat
from .cli_options import (
    COMMAND,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    OPERATOR,
    GLOB_CHARS,
    InputError,
    UsageError,
    assign_outputs,
    check_settings,
    expand_inputs,
    extension,
    format_of,
    operator_message,
    parse_command_line,
    specs_from_rna,
)
from .names import CORNER_VERT


# --- Blender side -----------------------------------------------------------------

def _operator(path):
    """``bpy.ops.<module>.<name>`` if registered, else None (``hasattr`` is always True)."""
    module, name = path
    op = getattr(getattr(bpy.ops, module), name)
    try:
        op.get_rna_type()
    except KeyError:
        return None
    return op


def _operator_rna(path):
    op = _operator(path)
    return None if op is None else op.get_rna_type()


def operator_specs():
    """The options of ``bpy.ops.object.subdivision_shading``.

    Raises
    ------
    InputError
        When the operator is not registered.
    """
    rna = _operator_rna(OPERATOR)
    if rna is None:
        raise InputError("the operator bpy.ops.object.subdivision_shading is not registered "
                         "(is the add-on enabled?)")
    return specs_from_rna(rna)


def _operator_for(fmt, role):
    """The import or export operator of a format, enabling its add-on if needed.

    Raises
    ------
    InputError
    """
    path = fmt.importer if role == "import" else fmt.exporter
    op = _operator(path)
    if op is None and fmt.addon:
        import addon_utils
        addon_utils.enable(fmt.addon, default_set=False, handle_error=lambda _error: None)
        op = _operator(path)
    if op is None:
        if fmt.addon:
            raise InputError(f"format {fmt.ext} needs the {fmt.addon_label} add-on "
                             f"({fmt.addon}), which is not available")
        raise InputError(f"this Blender cannot {role} {fmt.label} "
                         f"(no bpy.ops.{path[0]}.{path[1]})")
    return op


def _supported(op, kwargs):
    """The keyword arguments the operator has (options differ between versions)."""
    names = op.get_rna_type().properties.keys()
    return {key: value for key, value in kwargs.items() if key in names}


def reset_scene():
    """An empty scene for the next input.

    ``wm.read_factory_settings`` is not used: it also resets the preferences,
    which disables every add-on not enabled by default -- this one included,
    so the operator (and this command) would be unregistered mid-run.
    ``wm.read_homefile`` with the factory startup file keeps the preferences.
    """
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def read_input(path):
    """Load one input: open a .blend, or import a mesh file into an empty scene.

    Raises
    ------
    InputError
    """
    if not os.path.exists(path):
        if GLOB_CHARS & set(path):
            raise InputError("no file matches this pattern")
        raise InputError("no such file")
    if os.path.isdir(path):
        raise InputError("is a folder, not a file")
    fmt = format_of(path)
    absolute = os.path.abspath(path)
    try:
        if fmt.ext == ".blend":
            bpy.ops.wm.open_mainfile(filepath=absolute, load_ui=False)
            return
        op = _operator_for(fmt, "import")
        reset_scene()
        op('EXEC_DEFAULT', filepath=absolute, **_supported(op, fmt.import_kwargs))
    except RuntimeError as error:
        raise InputError(f"cannot read it: {operator_message(error)}") from None


def choose_objects(names):
    """The mesh objects to subdivide.

    Parameters
    ----------
    names : list of str or None
        ``--objects``; None for every mesh object of the view layer.

    Raises
    ------
    InputError
    """
    view_layer = bpy.context.view_layer
    meshes = [obj for obj in view_layer.objects if obj.type == 'MESH']
    if names is None:
        if not meshes:
            raise InputError("no mesh objects to subdivide")
        return meshes
    chosen = []
    for name in names:
        obj = bpy.data.objects.get(name)
        if obj is None:
            listed = ", ".join(sorted(obj.name for obj in meshes)) or "none"
            raise InputError(f"no object named '{name}' (mesh objects: {listed})")
        if obj.type != 'MESH':
            raise InputError(f"'{name}' is not a mesh (it is a {obj.type.lower()})")
        if view_layer.objects.get(name) is None:
            raise InputError(f"'{name}' is not in the view layer '{view_layer.name}'")
        if obj not in chosen:
            chosen.append(obj)
    return chosen


def count_faces(objects):
    """Faces of the objects' meshes, each mesh counted once."""
    meshes = {obj.data.as_pointer(): obj.data for obj in objects}
    return sum(len(mesh.polygons) for mesh in meshes.values())


def subdivide_objects(objects, options):
    """Run the operator on these objects.

    Raises
    ------
    InputError
        With the operator's error report.
    """
    op = _operator(OPERATOR)
    if op is None:
        raise InputError("the operator bpy.ops.object.subdivision_shading is not registered")
    context = bpy.context
    override = dict(selected_objects=list(objects), selected_editable_objects=list(objects),
                    active_object=objects[0], object=objects[0],
                    view_layer=context.view_layer, scene=context.scene)
    try:
        with context.temp_override(**override):
            result = op('EXEC_DEFAULT', **options)
    except RuntimeError as error:
        raise InputError(operator_message(error)) from None
    if 'FINISHED' not in result:
        raise InputError("the operator was cancelled")


def _select_only(objects):
    view_layer = bpy.context.view_layer
    for obj in view_layer.objects:
        obj.select_set(False)
    for obj in objects:
        obj.select_set(True)
    view_layer.objects.active = objects[0]


def normals_warning(path, objects):
    """Why the written file will not have the subdivided normals, or None.

    STL has face normals only.  PLY has one normal per vertex, and Blender's
    PLY exporter writes the mesh's vertex normals: they are the custom normals
    only when those are stored per vertex (Blender 4.5+ without sharp edges);
    Blender 4.2 - 4.4 write their own vertex normals.
    """
    ext = extension(path)
    if ext == ".stl":
        return "STL stores face normals only: the subdivided normals are not kept"
    if ext != ".ply":
        return None
    for obj in objects:
        mesh = obj.data
        corner_verts = np.empty(len(mesh.loops), dtype=np.int32)
        mesh.attributes[CORNER_VERT].data.foreach_get("value", corner_verts)
        per_vertex = compat.read_vertex_normals(mesh)[corner_verts]
        if abs(per_vertex - compat.read_corner_normals(mesh)).max() > 1e-4:
            return (f"PLY gets the vertex normals of '{obj.name}', not its subdivided "
                    f"(custom) normals; use .obj, .gltf/.glb or .fbx to keep them")
    return None


def write_output(path, objects):
    """Write the file: the whole .blend, or the subdivided objects in a mesh format.

    Raises
    ------
    InputError
    """
    fmt = format_of(path)
    absolute = os.path.abspath(path)
    folder = os.path.dirname(absolute)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as error:
        raise InputError(f"cannot make the folder '{folder}': {error.strerror}") from None
    try:
        if fmt.ext == ".blend":
            same = os.path.abspath(bpy.data.filepath) == absolute if bpy.data.filepath else False
            bpy.ops.wm.save_as_mainfile(filepath=absolute, copy=not same)
            return
        op = _operator_for(fmt, "export")
        _select_only(objects)
        op('EXEC_DEFAULT', filepath=absolute, **_supported(op, fmt.export_kwargs))
    except RuntimeError as error:
        raise InputError(f"cannot write '{path}': {operator_message(error)}") from None
    if not os.path.exists(absolute):
        raise InputError(f"cannot write '{path}': the exporter wrote nothing")


# --- The command --------------------------------------------------------------------

def _print(text):
    print(f"{COMMAND}: {text}", file=sys.stderr, flush=True)


def _plural(count, noun):
    return f"{count} {noun}" + ("" if count == 1 else "s")


def process(conversion, request, say):
    """Read, subdivide and write one input.

    Returns
    -------
    str
        The summary line (without the prefix).

    Raises
    ------
    InputError
    """
    if conversion.problem is not None:
        raise InputError(conversion.problem)
    start = time.perf_counter()
    if conversion.source is not None:
        say("reading")
        read_input(conversion.source)
    objects = choose_objects(request.objects)
    faces_in = count_faces(objects)
    read_time = time.perf_counter() - start
    found = f"{_plural(len(objects), 'object')} ({faces_in} faces)"
    if conversion.source is not None:
        found += f" read in {read_time:.2f} s"
    say(f"{found}; subdividing")
    names = [obj.name for obj in objects]
    subdivide_objects(objects, request.options)
    objects = [bpy.data.objects[name] for name in names]
    faces_out = count_faces(objects)
    subdivided = time.perf_counter()
    say(f"subdivided in {subdivided - start - read_time:.2f} s; writing {conversion.output}")
    write_output(conversion.output, objects)
    end = time.perf_counter()
    say(f"written in {end - subdivided:.2f} s")
    warning = normals_warning(conversion.output, objects)
    if warning is not None:
        say(f"warning: {warning}")
    return (f"{_plural(len(objects), 'object')}, {faces_in} -> {faces_out} faces, "
            f"{end - start:.2f} s -> {conversion.output}")


def run_command(argv):
    """The command without its last-resort error handling (see :func:`execute`).

    Returns
    -------
    int
        Exit code.

    Raises
    ------
    UsageError, InputError, SystemExit (for --help)
    """
    specs = operator_specs()
    request = parse_command_line(argv, specs)
    check_settings(request.options, specs)
    sources = expand_inputs(request.inputs) or [None]
    conversions = assign_outputs(sources, request.output, request.format, request.save,
                                 current_file=bpy.data.filepath)
    failed = []
    for number, conversion in enumerate(conversions, 1):
        prefix = f"[{number}/{len(conversions)}] {conversion.name}"

        def say(text, prefix=prefix):
            if not request.quiet:
                _print(f"{prefix}: {text}")
        try:
            summary = process(conversion, request, say)
        except InputError as error:
            _print(f"{prefix}: error: {error}")
            failed.append(conversion.name)
            continue
        except Exception as error:  # a bug: report it, go on with the others
            _print(f"{prefix}: error: internal error: {type(error).__name__}: "
                   f"{operator_message(error)}")
            failed.append(conversion.name)
            continue
        if not request.quiet:
            _print(f"{prefix}: {summary}")
    if len(conversions) > 1 and not request.quiet:
        done = len(conversions) - len(failed)
        text = f"{done} of {len(conversions)} inputs written"
        if failed:
            text += f", {len(failed)} failed: {', '.join(failed)}"
        _print(text)
    return EXIT_FAILED if failed else EXIT_OK


def execute(argv):
    """The command registered as ``subdivision_shading``.

    Parameters
    ----------
    argv : list of str
        The arguments after ``-c subdivision_shading``.

    Returns
    -------
    int
        0 when every input was written, 1 when one failed, 2 for a bad
        command line; ``--help`` returns 0.
    """
    try:
        return run_command(argv)
    except SystemExit as stop:  # --help (argparse prints, then exits)
        code = stop.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_USAGE)
    except UsageError as error:
        _print(f"error: {error}")
        return EXIT_USAGE
    except InputError as error:
        _print(f"error: {error}")
        return EXIT_FAILED
    except Exception as error:  # never a traceback out of the command
        _print(f"error: internal error: {type(error).__name__}: {operator_message(error)}")
        return EXIT_FAILED


#: The handle returned by ``bpy.utils.register_cli_command`` (None when not registered).
handle = None


def register():
    """Register the command (``bpy.utils.register_cli_command``, Blender 4.2+)."""
    global handle
    if handle is None and hasattr(bpy.utils, "register_cli_command"):
        handle = bpy.utils.register_cli_command(COMMAND, execute)


def unregister():
    """Unregister the command."""
    global handle
    if handle is not None:
        bpy.utils.unregister_cli_command(handle)
        handle = None
