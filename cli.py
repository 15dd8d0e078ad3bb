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

The parts that do not touch Blender's data (:func:`parse_command_line`,
:func:`expand_inputs`, :func:`plan_outputs`, :func:`specs_from_rna`) are
plain functions, tested without files.
"""

import argparse
import glob
import math
import os
import sys
import time
from dataclasses import dataclass, field

import bpy
import numpy as np

COMMAND = "subdivision_shading"
PROG = "blender -c subdivision_shading"
OPERATOR = ("object", "subdivision_shading")

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

#: Options of the command itself; a property whose option name would clash
#: with one of them is offered as ``--setting-<name>`` instead.
OWN_OPTIONS = {"--help", "--output", "--format", "--objects", "--save", "--quiet"}

#: Property types offered as options (pointers and collections are not).
OPTION_TYPES = {'BOOLEAN', 'INT', 'FLOAT', 'STRING', 'ENUM'}


class UsageError(Exception):
    """A bad command line: reported as one line, exit code 2, nothing done."""


class InputError(Exception):
    """One input failed: reported on its line, the other inputs go on."""


# --- Formats ---------------------------------------------------------------------

@dataclass(frozen=True)
class Format:
    """A file type Blender reads and writes, and the operators doing it."""

    ext: str
    label: str
    importer: tuple = ()
    exporter: tuple = ()
    import_kwargs: dict = field(default_factory=dict)
    export_kwargs: dict = field(default_factory=dict)
    addon: str = ""
    addon_label: str = ""


#: Keyword arguments are only passed when the operator has them (versions differ).
FORMATS = {
    ".blend": Format(".blend", "Blender"),
    ".obj": Format(".obj", "OBJ", ("wm", "obj_import"), ("wm", "obj_export"),
                   export_kwargs={"export_selected_objects": True, "export_normals": True}),
    ".ply": Format(".ply", "PLY", ("wm", "ply_import"), ("wm", "ply_export"),
                   export_kwargs={"export_selected_objects": True, "export_normals": True}),
    ".stl": Format(".stl", "STL", ("wm", "stl_import"), ("wm", "stl_export"),
                   export_kwargs={"export_selected_objects": True}),
    ".gltf": Format(".gltf", "glTF", ("import_scene", "gltf"), ("export_scene", "gltf"),
                    import_kwargs={"merge_vertices": True},
                    export_kwargs={"export_format": 'GLTF_SEPARATE', "use_selection": True,
                                   "export_normals": True},
                    addon="io_scene_gltf2", addon_label="glTF 2.0"),
    ".glb": Format(".glb", "glTF binary", ("import_scene", "gltf"), ("export_scene", "gltf"),
                   import_kwargs={"merge_vertices": True},
                   export_kwargs={"export_format": 'GLB', "use_selection": True,
                                  "export_normals": True},
                   addon="io_scene_gltf2", addon_label="glTF 2.0"),
    ".fbx": Format(".fbx", "FBX", ("import_scene", "fbx"), ("export_scene", "fbx"),
                   export_kwargs={"use_selection": True},
                   addon="io_scene_fbx", addon_label="FBX"),
}

FORMAT_NAMES = tuple(ext[1:] for ext in FORMATS)


def extension(path):
    """The lower-case extension of a path, with its dot ('' if none)."""
    return os.path.splitext(path)[1].lower()


def format_of(path):
    """The :class:`Format` of a file, from its extension.

    Raises
    ------
    InputError
        For an extension Blender cannot read or write here.
    """
    ext = extension(path)
    if ext not in FORMATS:
        shown = f"'{ext}'" if ext else "(no extension)"
        raise InputError(f"unknown format {shown}; known: {', '.join(FORMATS)}")
    return FORMATS[ext]


# --- Options from the operator's properties --------------------------------------

@dataclass(frozen=True)
class OptionSpec:
    """One operator property as a command-line option."""

    name: str
    kind: str  # 'BOOLEAN', 'INT', 'FLOAT', 'STRING' or 'ENUM'
    default: object = None
    description: str = ""
    choices: tuple = ()  # enum identifiers
    minimum: float = None
    maximum: float = None
    size: int = 0  # array length, 0 for a single value
    flag: bool = False  # enum taking a set of identifiers

    @property
    def option(self):
        """``--name-with-dashes``, or ``--setting-...`` if that is taken."""
        option = "--" + self.name.replace("_", "-")
        return "--setting-" + option[2:] if option in OWN_OPTIONS else option


def _float32_round(value):
    """RNA stores floats as float32: 0.01 comes back as 0.0099999998."""
    return float(f"{value:.7g}")


def specs_from_rna(rna):
    """The options of an operator, from its RNA type.

    Parameters
    ----------
    rna : bpy.types.Struct
        E.g. ``bpy.ops.object.subdivision_shading.get_rna_type()``; anything
        with ``properties`` whose items have ``identifier``, ``type`` and the
        type's fields (``default``, ``hard_min``, ``enum_items`` ...).

    Returns
    -------
    list of OptionSpec
        In declaration order; ``rna_type``, pointers and collections are left out.
    """
    specs = []
    for prop in rna.properties:
        if prop.identifier == "rna_type" or prop.type not in OPTION_TYPES:
            continue
        size = getattr(prop, "array_length", 0) if prop.type in {'BOOLEAN', 'INT', 'FLOAT'} else 0
        spec = dict(name=prop.identifier, kind=prop.type, description=prop.description, size=size)
        if prop.type == 'ENUM':
            spec["flag"] = bool(prop.is_enum_flag)
            spec["choices"] = tuple(item.identifier for item in prop.enum_items)
            spec["default"] = set(prop.default_flag) if spec["flag"] else prop.default
        elif size:
            spec["default"] = tuple(prop.default_array)
        else:
            spec["default"] = prop.default
        if prop.type in {'INT', 'FLOAT'}:
            low, high = prop.hard_min, prop.hard_max
            if prop.type == 'FLOAT':
                low, high = _float32_round(low), _float32_round(high)
                spec["default"] = (tuple(map(_float32_round, spec["default"])) if size
                                   else _float32_round(spec["default"]))
            spec["minimum"], spec["maximum"] = low, high
        specs.append(OptionSpec(**spec))
    return specs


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


def _bool_value(text):
    lowered = text.lower()
    if lowered in {"1", "true", "yes", "on"}:
        return True
    if lowered in {"0", "false", "no", "off"}:
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def _number_type(spec):
    """An argparse ``type`` checking the number and its range."""
    convert = int if spec.kind == 'INT' else float
    noun = "an integer" if spec.kind == 'INT' else "a number"

    def parse(text):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r}") from None
        if convert is float and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if not spec.minimum <= value <= spec.maximum:
            raise argparse.ArgumentTypeError(
                f"{value:g} is out of range: must be between {spec.minimum:g} "
                f"and {spec.maximum:g}")
        return value
    parse.__name__ = "integer" if spec.kind == 'INT' else "number"
    return parse


def _shown(value):
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (set, tuple)):
        return " ".join(_shown(v) for v in sorted(value)) or "none"
    return repr(value) if value == "" else str(value)


def _help(spec):
    """Help text: the property's description, default and range."""
    text = f"{spec.description.rstrip('.')} (default: {_shown(spec.default)}"
    if spec.kind in {'INT', 'FLOAT'}:
        text += f"; {_shown(spec.minimum)} to {_shown(spec.maximum)}"
    return (text + ")").replace("%", "%%")


def _dest(spec):
    return "setting:" + spec.name


class _Parser(argparse.ArgumentParser):
    """Raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def _format_name(text):
    return text.lower().lstrip(".")


EPILOG = """\
examples:
  blender -b -c subdivision_shading --levels 2 -o out/spot.obj spot.obj
  blender -b -c subdivision_shading --scheme LOOP --normal-level 1 -o out/ 'meshes/*.obj'
  blender -b scene.blend -c subdivision_shading --objects Body,Head --save
  blender -b scene.blend -c subdivision_shading --blend-factor -0.5 -o shaded.blend
  (a negative number with an exponent needs '=': --blend-factor=-1e-1)

inputs:
  .obj .ply .stl .gltf .glb .fbx (read with Blender's importers) and .blend;
  glob patterns are expanded ('meshes/*.obj'). Without inputs the open file
  (blender -b scene.blend -c ...) is processed.

exit codes:
  0 everything written, 1 an input failed (the others are still written),
  2 bad command line (nothing done)
"""


def build_parser(specs):
    """The argument parser: the command's own options, then one per setting."""
    parser = _Parser(
        prog=PROG, allow_abbrev=False, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Subdivide meshes and shade them with subdivided normals "
                    "(Subdivision Shading, Alexa & Boubekeur 2008).")
    parser.add_argument(
        "inputs", nargs="*", metavar="INPUT",
        help="mesh files or .blend files, or glob patterns (default: the open file)")
    parser.add_argument(
        "-o", "--output", metavar="PATH",
        help="output file (.blend, .obj, .ply, .stl, .gltf, .glb, .fbx), or a folder "
             "(ending in / or without extension; required with several inputs)")
    parser.add_argument(
        "--format", type=_format_name, choices=FORMAT_NAMES,
        help="file type written into an output folder (default: the input's own)")
    parser.add_argument(
        "--objects", nargs="+", action="extend", metavar="NAME",
        help="objects to subdivide, by name, separated by spaces or commas; it takes "
             "every word up to the next option, so put the inputs before it or end "
             "the list with -- (default: every mesh object of the view layer)")
    parser.add_argument(
        "--save", action="store_true",
        help="without -o: save the processed .blend files in place")
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="print only errors")
    group = parser.add_argument_group(
        "subdivision settings",
        "the properties of bpy.ops.object.subdivision_shading; "
        "settings left out take the operator's defaults")
    for spec in specs:
        kwargs = dict(dest=_dest(spec), default=None, help=_help(spec))
        if spec.kind == 'BOOLEAN' and not spec.size:
            kwargs["action"] = argparse.BooleanOptionalAction
        elif spec.kind == 'BOOLEAN':
            kwargs.update(type=_bool_value, nargs=spec.size, metavar="BOOL")
        elif spec.kind in {'INT', 'FLOAT'}:
            kwargs.update(type=_number_type(spec), metavar="N")
            if spec.size:
                kwargs["nargs"] = spec.size
        elif spec.kind == 'ENUM':
            if spec.choices:  # dynamic enums have no items without a context
                kwargs["choices"] = spec.choices
            if spec.flag:
                kwargs["nargs"] = "*"
        else:
            kwargs["metavar"] = "TEXT"
        group.add_argument(spec.option, **kwargs)
    return parser


@dataclass
class Request:
    """What the command line asks for."""

    inputs: list
    output: str = None
    format: str = None
    objects: list = None
    save: bool = False
    quiet: bool = False
    options: dict = field(default_factory=dict)  # operator keyword arguments


def split_names(values):
    """Object names from ``--objects`` values: spaces and commas separate them."""
    if values is None:
        return None
    names = [name.strip() for value in values for name in value.split(",")]
    return [name for name in names if name]


def options_from_namespace(namespace, specs):
    """The operator's keyword arguments: only the settings given."""
    values = vars(namespace)
    options = {}
    for spec in specs:
        value = values.get(_dest(spec))
        if value is None:
            continue
        if spec.flag:
            value = set(value)
        elif spec.size:
            value = tuple(value)
        options[spec.name] = value
    return options


def parse_command_line(argv, specs):
    """Parse the command's arguments.

    Parameters
    ----------
    argv : list of str
        The arguments after ``-c subdivision_shading``.
    specs : list of OptionSpec

    Returns
    -------
    Request

    Raises
    ------
    UsageError
        For any bad argument.
    SystemExit
        For ``--help`` (after printing the help), with code 0.
    """
    namespace = build_parser(specs).parse_intermixed_args(list(argv))
    objects = split_names(namespace.objects)
    if objects == []:
        raise UsageError("argument --objects: no object name given")
    return Request(inputs=list(namespace.inputs), output=namespace.output,
                   format=namespace.format, objects=objects, save=namespace.save,
                   quiet=namespace.quiet, options=options_from_namespace(namespace, specs))


def check_settings(options, specs):
    """Refuse a combination of settings the engine would refuse (before any work).

    Raises
    ------
    UsageError
    """
    from types import SimpleNamespace

    from .ops_subdiv import SubdivisionError
    from .properties import settings_from

    values = {spec.name: spec.default for spec in specs}
    values.update(options)
    try:
        settings_from(SimpleNamespace(**values))
    except SubdivisionError as error:
        raise UsageError(f"invalid settings: {error}") from None
    except AttributeError:  # a setting the operator does not have: it checks itself
        pass


# --- Inputs and outputs (pure) ----------------------------------------------------

_GLOB_CHARS = set("*?[")


def expand_inputs(patterns, matcher=None):
    """Expand glob patterns; other paths are kept as given.

    A pattern matching nothing is kept, so that it fails as an input
    ("no file matches this pattern") while the others go on.  Duplicates are dropped.

    Parameters
    ----------
    patterns : list of str
    matcher : callable, optional
        ``pattern -> list of paths`` (default ``glob.glob``, recursive ``**``).

    Returns
    -------
    list of str
    """
    if matcher is None:
        def matcher(pattern):
            return glob.glob(pattern, recursive=True)
    paths = []
    for pattern in patterns:
        if _GLOB_CHARS & set(pattern):
            paths.extend(sorted(matcher(pattern)) or [pattern])
        else:
            paths.append(pattern)
    return list(dict.fromkeys(paths))


@dataclass
class Job:
    """One input and where it goes."""

    source: str  # a path, or None for the open file
    name: str  # shown in messages
    output: str = None
    problem: str = None  # why this input cannot be done (reported as its error)


def _looks_like_folder(path, isdir):
    return isdir(path) or path.endswith(("/", os.sep)) or extension(path) == ""


def plan_outputs(sources, output=None, fmt=None, save=False, current_file="",
                 isdir=os.path.isdir):
    """Where every input is written.

    Parameters
    ----------
    sources : list of str or None
        Input paths; ``[None]`` stands for the open file.
    output : str or None
        ``-o/--output``: a file, or a folder (an existing folder, a path ending
        in a separator, or a path without extension).
    fmt : str or None
        ``--format`` (without dot): the files written into a folder.
    save : bool
        ``--save``: write .blend inputs (and the open file) back in place.
    current_file : str
        ``bpy.data.filepath`` ('' for a never saved file).
    isdir : callable
        ``path -> bool`` (default ``os.path.isdir``).

    Returns
    -------
    list of Job

    Raises
    ------
    UsageError
    """
    if output is not None and save:
        raise UsageError("give either -o/--output or --save, not both")
    if fmt is not None and output is None:
        raise UsageError("--format needs -o/--output (a folder)")
    jobs = []
    for source in sources:
        if source is None:
            name = os.path.basename(current_file) or "(unsaved file)"
            jobs.append(Job(None, name))
        else:
            jobs.append(Job(source, source))
    if output is None:
        if not save:
            raise UsageError("nothing to write: give -o/--output or --save")
        for job in jobs:
            path = current_file if job.source is None else job.source
            if job.source is None and not path:
                raise UsageError("--save: the open file has never been saved; "
                                 "give -o/--output")
            if extension(path) != ".blend":
                raise UsageError(f"--save writes .blend files back; '{job.name}' is not "
                                 f"one (give -o/--output)")
            job.output = path
        return jobs
    if not _looks_like_folder(output, isdir):
        ext = extension(output)
        if ext not in FORMATS:
            raise UsageError(f"-o/--output: unknown format '{ext}' (known: "
                             f"{', '.join(FORMATS)}; a folder needs no extension)")
        if len(jobs) > 1:
            raise UsageError(f"with {len(jobs)} inputs, -o/--output must be a folder; "
                             f"got '{output}'")
        if fmt is not None and "." + fmt != ext:
            raise UsageError(f"--format {fmt} does not match the output file '{output}'")
        jobs[0].output = output
        return jobs
    written = {}
    for job in jobs:
        path = current_file if job.source is None else job.source
        if job.source is not None:
            try:
                format_of(path)
            except InputError as error:  # fails when read; the others go on
                job.problem = str(error)
                continue
        stem = os.path.splitext(os.path.basename(path))[0] or "untitled"
        ext = "." + fmt if fmt is not None else (extension(path) if path else ".blend")
        job.output = os.path.join(output, stem + ext)
        key = os.path.normcase(os.path.abspath(job.output))
        if key in written:
            raise UsageError(f"'{written[key]}' and '{job.name}' would both be written "
                             f"to '{job.output}'")
        written[key] = job.name
    return jobs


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


def operator_message(error):
    """The text of an operator's error report, on one line."""
    lines = [line.strip() for line in str(error).strip().splitlines() if line.strip()]
    lines = [line[len("Error: "):] if line.startswith("Error: ") else line for line in lines]
    return "; ".join(lines) or type(error).__name__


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
        if _GLOB_CHARS & set(path):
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
    from . import compat

    for obj in objects:
        mesh = obj.data
        corner_verts = np.empty(len(mesh.loops), dtype=np.int32)
        mesh.attributes[".corner_vert"].data.foreach_get("value", corner_verts)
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


def process(job, request, say):
    """Read, subdivide and write one input.

    Returns
    -------
    str
        The summary line (without the prefix).

    Raises
    ------
    InputError
    """
    if job.problem is not None:
        raise InputError(job.problem)
    start = time.perf_counter()
    if job.source is not None:
        say("reading")
        read_input(job.source)
    objects = choose_objects(request.objects)
    faces_in = count_faces(objects)
    read_time = time.perf_counter() - start
    found = f"{_plural(len(objects), 'object')} ({faces_in} faces)"
    if job.source is not None:
        found += f" read in {read_time:.2f} s"
    say(f"{found}; subdividing")
    names = [obj.name for obj in objects]
    subdivide_objects(objects, request.options)
    objects = [bpy.data.objects[name] for name in names]
    faces_out = count_faces(objects)
    subdivided = time.perf_counter()
    say(f"subdivided in {subdivided - start - read_time:.2f} s; writing {job.output}")
    write_output(job.output, objects)
    end = time.perf_counter()
    say(f"written in {end - subdivided:.2f} s")
    warning = normals_warning(job.output, objects)
    if warning is not None:
        say(f"warning: {warning}")
    return (f"{_plural(len(objects), 'object')}, {faces_in} -> {faces_out} faces, "
            f"{end - start:.2f} s -> {job.output}")


def run(argv):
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
    jobs = plan_outputs(sources, request.output, request.format, request.save,
                        current_file=bpy.data.filepath)
    failed = []
    for number, job in enumerate(jobs, 1):
        prefix = f"[{number}/{len(jobs)}] {job.name}"

        def say(text, prefix=prefix):
            if not request.quiet:
                _print(f"{prefix}: {text}")
        try:
            summary = process(job, request, say)
        except InputError as error:
            _print(f"{prefix}: error: {error}")
            failed.append(job.name)
            continue
        except Exception as error:  # a bug: report it, go on with the others
            _print(f"{prefix}: error: internal error: {type(error).__name__}: "
                   f"{operator_message(error)}")
            failed.append(job.name)
            continue
        if not request.quiet:
            _print(f"{prefix}: {summary}")
    if len(jobs) > 1 and not request.quiet:
        done = len(jobs) - len(failed)
        text = f"{done} of {len(jobs)} inputs written"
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
        return run(argv)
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
