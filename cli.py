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
inputs) or, for .blend files, back to itself with ``--save``.  A glTF or FBX
output also gets what the meshes hang from (:func:`rig_of`: their armatures and
empty parents), so a skinned character keeps its skin, bones and actions.

Messages go to stderr, every line starting with ``subdivision_shading:``.
Exit codes: 0 all written, 1 an input failed (the others are still done),
2 a usage error (nothing done).

The parts that do not touch Blender (options, parsing, globbing, where each
input goes, formats) are in :mod:`cli_options`; this module reads, subdivides
and writes with Blender, and registers the command.
"""

import contextlib
import os
import shutil
import sys
import tempfile
import time

import bpy
import numpy as np

from . import compat, run
from .cli_options import (
    COMMAND,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    OPERATOR,
    GLOB_CHARS,
    Expected,
    InputError,
    UsageError,
    assign_outputs,
    check_deform_mode,
    check_settings,
    expand_inputs,
    extension,
    format_of,
    operator_message,
    ply_problem,
    stl_problem,
    parse_command_line,
    run_options,
    specs_from_rna,
    written_problem,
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


def read_input(path, notes=None):
    """Load one input: open a .blend, or import a mesh file into an empty scene.

    A .blend file is opened without running its scripts (whatever the Auto Run
    preference says: a batch does not run code from its inputs), and a file saved
    in Edit, Sculpt or another paint mode is switched to Object Mode.  A PLY or a
    binary STL file whose header claims more than the file holds is refused before
    Blender's importer reads it (a PLY header of 2**31 - 1 vertices crashes it).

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
    problem = {".ply": ply_problem, ".stl": stl_problem}.get(fmt.ext, lambda _path: None)(absolute)
    if problem is not None:
        raise InputError(f"not read: {problem}")
    try:
        if fmt.ext == ".blend":
            bpy.ops.wm.open_mainfile(filepath=absolute, load_ui=False,
                                     **_supported(bpy.ops.wm.open_mainfile,
                                                  {"use_scripts": False}))
            to_object_mode(notes)
            return
        op = _operator_for(fmt, "import")
        reset_scene()
        op('EXEC_DEFAULT', filepath=absolute, **_supported(op, fmt.import_kwargs))
    except RuntimeError as error:
        raise InputError(f"cannot read it: {operator_message(error)}") from None


def to_object_mode(notes=None):
    """Leave Edit, Sculpt, Weight Paint ... Mode (a file saved in it opens in it).

    Every object of the view layer in another mode is switched, the active one
    first; ``notes`` receives what was switched.
    """
    view_layer = bpy.context.view_layer
    pending = [obj for obj in view_layer.objects if obj.mode != 'OBJECT']
    active = view_layer.objects.active
    if active is not None and active in pending:
        pending.remove(active)
        pending.insert(0, active)
    switched = []
    for obj in pending:
        if obj.mode == 'OBJECT':  # left with the active one (multi-object editing)
            continue
        mode = obj.mode
        with bpy.context.temp_override(active_object=obj, object=obj,
                                       selected_objects=[obj], view_layer=view_layer):
            bpy.ops.object.mode_set(mode='OBJECT')
        switched.append(f"'{obj.name}' ({mode.replace('_', ' ').title()})")
    view_layer.objects.active = active
    if switched and notes is not None:
        notes.append(f"switched to Object Mode: {', '.join(switched)}")


def bone_shapes():
    """Mesh objects drawn as bone shapes (``pose_bone.custom_shape``): rig widgets, not
    models (the glTF importer makes one, unless told not to)."""
    return {bone.custom_shape.name for obj in bpy.data.objects if obj.type == 'ARMATURE'
            and obj.pose is not None for bone in obj.pose.bones
            if bone.custom_shape is not None}


def choose_objects(names, notes=None):
    """The mesh objects to subdivide.

    Parameters
    ----------
    names : list of str or None
        ``--objects``; None for every mesh object of the view layer (hidden ones
        too: they are written), except the bone shapes of rigs.
    notes : list, optional
        Receives a text naming the bone shapes left out.

    Raises
    ------
    InputError
    """
    view_layer = bpy.context.view_layer
    meshes = [obj for obj in view_layer.objects if obj.type == 'MESH']
    if names is None:
        shapes = bone_shapes()
        left_out = [obj.name for obj in meshes if obj.name in shapes]
        meshes = [obj for obj in meshes if obj.name not in shapes]
        if left_out and notes is not None:
            notes.append(f"left out {_plural(len(left_out), 'bone shape')} of a rig: "
                         f"{', '.join(left_out)} (name them with --objects to subdivide them)")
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


#: Object types written with the meshes they carry: they hold no geometry.
RIG_TYPES = {'ARMATURE', 'EMPTY'}


def rig_of(objects, notes=None):
    """What the meshes hang from, to write with them into a glTF or FBX file.

    The armatures of their Armature modifiers (the skin), and their parents up the
    chain as long as they are armatures or empties (the glTF importer's node
    hierarchy), each with its own parents.  A mesh or other parent is not taken: a
    mesh file gets only the subdivided meshes.  In the order found, none twice.
    One outside the view layer (an excluded collection) cannot be exported: it is
    left out, and ``notes`` receives a text naming it.
    """
    found, outside = [], []
    chosen = {obj.as_pointer() for obj in objects}
    view_layer = bpy.context.view_layer

    def take(obj):
        while obj is not None and obj.type in RIG_TYPES:
            if obj.as_pointer() not in chosen:
                chosen.add(obj.as_pointer())
                in_layer = view_layer.objects.get(obj.name) is not None
                (found if in_layer else outside).append(obj)
            obj = obj.parent

    for obj in objects:
        take(obj.parent)
        for modifier in obj.modifiers:
            if modifier.type == 'ARMATURE':
                take(modifier.object)
    if outside and notes is not None:
        notes.append(f"not in the view layer '{view_layer.name}', so not written: "
                     f"{', '.join(repr(obj.name) for obj in outside)} (the meshes are "
                     f"written without {'it' if len(outside) == 1 else 'them'})")
    return found


def rig_note(rig):
    """The note naming what is written with the meshes, or None."""
    if not rig:
        return None
    parts = []
    for obj in rig:
        if obj.type == 'ARMATURE':
            parts.append(f"armature '{obj.name}' ({_plural(len(obj.data.bones), 'bone')})")
        else:
            parts.append(f"empty '{obj.name}'")
    return f"written with what the meshes hang from: {', '.join(parts)}"


def count_faces(objects, sources=False):
    """Faces of the objects' meshes, each mesh counted once; with ``sources``, of the
    meshes a run reads (an object's cage, where it has one)."""
    meshes = {}
    for obj in objects:
        mesh = (obj.subdivision_shading.cage or obj.data) if sources else obj.data
        meshes[mesh.as_pointer()] = mesh
    return sum(len(mesh.polygons) for mesh in meshes.values())


def subdivide_objects(objects, options, output=None):
    """Run the operator on these objects, with the settings given in ``options`` and
    the command's defaults for writing ``output`` (:func:`cli_options.run_options`).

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
            result = op('EXEC_DEFAULT', **run_options(options, output))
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


#: Marks the temporary folders the command writes into (next to the target).
TEMP_SUFFIX = ".subdivision_shading-tmp"


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process
        return True
    return True


def remove_stale_temporaries(folder, name):
    """Remove what a killed earlier run left next to ``name``: its temporary folder
    (``.<name>.<pid>.*.subdivision_shading-tmp``, when that process is gone) and
    Blender's half-saved ``<name>@``."""
    prefix = f".{name}."
    try:
        entries = os.listdir(folder)
    except OSError:
        return
    for entry in entries:
        if entry.startswith(prefix) and entry.endswith(TEMP_SUFFIX):
            pid = entry[len(prefix):].split(".", 1)[0]
            if pid.isdigit() and not _pid_alive(int(pid)):
                shutil.rmtree(os.path.join(folder, entry), ignore_errors=True)
    stray = os.path.join(folder, name + "@")
    if name.lower().endswith(".blend") and os.path.isfile(stray):
        with contextlib.suppress(OSError):
            os.remove(stray)


def expected_contents(objects):
    """What the exporters write of these objects: their evaluated meshes' counts."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    faces = corners = 0
    for obj in objects:
        mesh = obj.evaluated_get(depsgraph).data
        faces += len(mesh.polygons)
        corners += len(mesh.loops)
    return Expected(faces=faces, corners=corners, triangles=corners - 2 * faces)


@contextlib.contextmanager
def exportable(objects):
    """Every object to write visible and selectable (and only those selected), for the
    exporters, which write only visible, selected objects; as it was afterwards.

    Hidden objects (the eye, the monitor, a hidden collection) and unselectable ones
    would otherwise be subdivided but missing from the file.
    """
    view_layer = bpy.context.view_layer
    saved_objects = [(obj, obj.hide_get(), obj.hide_viewport, obj.hide_select)
                     for obj in objects]
    saved_selection = [(obj, obj.select_get()) for obj in view_layer.objects]
    saved_active = view_layer.objects.active
    saved_collections = []
    try:
        for obj in objects:
            obj.hide_viewport = obj.hide_select = False
            obj.hide_set(False)
        view_layer.update()
        if not all(obj.visible_get() for obj in objects):
            for layer_collection in _layer_collections(view_layer.layer_collection):
                collection = layer_collection.collection
                if any(obj.name in collection.all_objects for obj in objects):
                    saved_collections.append((layer_collection, layer_collection.hide_viewport,
                                              collection.hide_viewport))
                    layer_collection.hide_viewport = collection.hide_viewport = False
            view_layer.update()
        _select_only(objects)
        hidden = [obj.name for obj in objects if not obj.visible_get()]
        if hidden:
            raise InputError(f"cannot export hidden objects: {', '.join(hidden)}")
        yield
    finally:
        for layer_collection, layer_hidden, collection_hidden in saved_collections:
            layer_collection.hide_viewport = layer_hidden
            layer_collection.collection.hide_viewport = collection_hidden
        for obj, hidden, hide_viewport, hide_select in saved_objects:
            obj.hide_set(hidden)
            obj.hide_viewport, obj.hide_select = hide_viewport, hide_select
        for obj, selected in saved_selection:
            with contextlib.suppress(RuntimeError):
                obj.select_set(selected)
        view_layer.objects.active = saved_active


def _layer_collections(layer_collection):
    yield layer_collection
    for child in layer_collection.children:
        yield from _layer_collections(child)


def _write_error(path, reason):
    return InputError(f"cannot write '{path}': {reason}")


def write_output(path, objects, rig=()):
    """Write the file: the whole .blend, or the subdivided objects in a mesh format.

    ``rig`` (:func:`rig_of`) is written with the objects where the format holds
    armatures and animation (glTF, FBX): the skins and actions come with them.

    A mesh file is exported into a temporary folder next to the target, checked
    (:func:`cli_options.written_problem`: not empty, every face there, the sizes
    its header gives), and only then moved over the target, so a full disk, an
    exporter's error or a killed process leaves an existing file as it was.  A
    .blend file is saved by Blender, which writes ``<name>@`` and renames it.

    Raises
    ------
    InputError
        One short line: why the file was not written.
    """
    fmt = format_of(path)
    absolute = os.path.abspath(path)
    folder, name = os.path.split(absolute)
    if os.path.exists(absolute) and not os.path.isfile(absolute):
        raise _write_error(path, "it exists and is not a regular file")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as error:
        raise InputError(f"cannot make the folder '{folder}': {error.strerror}") from None
    remove_stale_temporaries(folder, name)
    if fmt.ext == ".blend":
        _save_blend(path, absolute)
        return
    op = _operator_for(fmt, "export")
    try:
        temporary = tempfile.mkdtemp(prefix=f".{name}.{os.getpid()}.", suffix=TEMP_SUFFIX,
                                     dir=folder)
    except OSError as error:
        raise _write_error(path, error.strerror) from None
    try:
        written = os.path.join(temporary, name)
        with exportable(list(objects) + (list(rig) if fmt.rigs else [])):
            expected = expected_contents(objects)
            try:
                op('EXEC_DEFAULT', filepath=written, **_supported(op, fmt.export_kwargs))
            except RuntimeError as error:
                raise _write_error(path, operator_message(error)) from None
        problem = written_problem(written, fmt.ext, expected)
        if problem is not None:
            raise _write_error(path, f"{problem} (is the disk full?); the old file, if any, "
                                     f"is kept")
        # the companions first (a .gltf's .bin, an .obj's .mtl), the file itself last
        for entry in sorted(os.listdir(temporary), key=lambda entry: entry == name):
            os.replace(os.path.join(temporary, entry), os.path.join(folder, entry))
    except OSError as error:
        raise _write_error(path, error.strerror or str(error)) from None
    finally:
        shutil.rmtree(temporary, ignore_errors=True)


def _save_blend(path, absolute):
    """Save the open file as ``absolute`` (Blender saves to ``<name>@`` and renames)."""
    same = bool(bpy.data.filepath) and os.path.abspath(bpy.data.filepath) == absolute
    try:
        bpy.ops.wm.save_as_mainfile(filepath=absolute, copy=not same)
    except RuntimeError as error:
        raise _write_error(path, operator_message(error)) from None
    finally:
        stray = absolute + "@"
        if os.path.isfile(stray):
            with contextlib.suppress(OSError):
                os.remove(stray)
    problem = written_problem(absolute, ".blend")
    if problem is not None:
        raise _write_error(path, problem)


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
    notes = []
    if conversion.source is not None:
        say("reading")
        read_input(conversion.source, notes)
    else:
        to_object_mode(notes)
    objects = choose_objects(request.objects, notes)
    for note in notes:
        say(f"note: {note}")
    faces_in = count_faces(objects, sources=True)
    read_time = time.perf_counter() - start
    if faces_in == 0:
        where = f"'{conversion.source}'" if conversion.source is not None else "the open file"
        raise InputError(f"nothing to subdivide: {where} has "
                         f"{_plural(len(objects), 'mesh object')} but no face")
    found = f"{_plural(len(objects), 'object')} ({faces_in} faces)"
    if conversion.source is not None:
        found += f" read in {read_time:.2f} s"
    say(f"{found}; subdividing")
    names = [obj.name for obj in objects]
    subdivide_objects(objects, request.options, conversion.output)
    run.release_plans()  # the next conversion is another file: the memory goes to the exporter
    warnings = [text for level, text in run.LAST_RUN.reports if level == 'WARNING']
    for text in warnings:
        say(f"warning: {text}")
    objects = [bpy.data.objects[name] for name in names]
    faces_in, faces_out = run.LAST_RUN.faces_in, run.LAST_RUN.faces_out
    subdivided = time.perf_counter()
    say(f"subdivided in {subdivided - start - read_time:.2f} s; writing {conversion.output}")
    rig_notes = []
    rig = rig_of(objects, rig_notes) if format_of(conversion.output).rigs else []
    for note in [rig_note(rig), *rig_notes]:
        if note is not None:
            say(f"note: {note}")
    write_output(conversion.output, objects, rig)
    end = time.perf_counter()
    say(f"written in {end - subdivided:.2f} s")
    warning = normals_warning(conversion.output, objects)
    if warning is not None:
        say(f"warning: {warning}")
        warnings.append(warning)
    hint = f", {_plural(len(warnings), 'warning')} above" if warnings else ""
    return (f"{_plural(run.LAST_RUN.n_objects, 'object')}, {faces_in} -> {faces_out} faces"
            f"{hint}, {end - start:.2f} s -> {conversion.output}")


def _convert_all(conversions, request, failed):
    """Process every conversion; the names of the failed ones go to ``failed``."""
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
    notes = []
    sources = expand_inputs(request.inputs, notes=notes) or [None]
    conversions = assign_outputs(sources, request.output, request.format, request.save,
                                 current_file=bpy.data.filepath)
    check_deform_mode(request.options, conversions)
    if not request.quiet:
        for note in notes:
            _print(f"note: {note}")
    failed = []
    run.MAX_FACES_OVERRIDE = request.max_faces
    try:
        _convert_all(conversions, request, failed)
    finally:
        run.MAX_FACES_OVERRIDE = None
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
