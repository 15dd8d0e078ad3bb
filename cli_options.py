"""The command line of ``blender -c subdivision_shading``, without Blender.

Options built from the operator's properties (:func:`specs_from_rna` takes
any object shaped like an RNA struct), parsing (:func:`parse_command_line`),
glob expansion (:func:`expand_inputs`), where each input is written
(:func:`assign_outputs`), the file formats and the exit codes.  No bpy here:
:mod:`cli` reads, subdivides and writes with Blender.
"""


import argparse
import glob
import json
import math
import os
import struct
from dataclasses import dataclass, field

from .ops_subdiv import Settings, SubdivisionError


COMMAND = "subdivision_shading"
PROG = "blender -c subdivision_shading"
OPERATOR = ("object", "subdivision_shading")

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

#: Options of the command itself; a property whose option name would clash
#: with one of them is offered as ``--setting-<name>`` instead.
OWN_OPTIONS = {"--help", "--output", "--format", "--objects", "--save", "--quiet",
               "--max-faces"}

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
    #: The file holds armatures, skins and animation (glTF, FBX): the armatures and
    #: empties the subdivided meshes hang from are written with them (``cli.rig_of``).
    rigs: bool = False


#: What a glTF file keeps of a rig: the skins (joints and weights from the vertex
#: groups) and the actions.
GLTF_RIG = {"export_skins": True, "export_animations": True}

#: Keyword arguments are only passed when the operator has them (versions differ).
#: FBX is written without leaf bones: Blender's exporter would add an ``_end`` bone
#: to every chain, and a rig read back would have more bones than the one written.
FORMATS = {
    ".blend": Format(".blend", "Blender"),
    ".obj": Format(".obj", "OBJ", ("wm", "obj_import"), ("wm", "obj_export"),
                   export_kwargs={"export_selected_objects": True, "export_normals": True}),
    ".ply": Format(".ply", "PLY", ("wm", "ply_import"), ("wm", "ply_export"),
                   export_kwargs={"export_selected_objects": True, "export_normals": True}),
    ".stl": Format(".stl", "STL", ("wm", "stl_import"), ("wm", "stl_export"),
                   export_kwargs={"export_selected_objects": True}),
    ".gltf": Format(".gltf", "glTF", ("import_scene", "gltf"), ("export_scene", "gltf"),
                    import_kwargs={"merge_vertices": True, "disable_bone_shape": True},
                    export_kwargs={"export_format": 'GLTF_SEPARATE', "use_selection": True,
                                   "export_normals": True, **GLTF_RIG},
                    addon="io_scene_gltf2", addon_label="glTF 2.0", rigs=True),
    ".glb": Format(".glb", "glTF binary", ("import_scene", "gltf"), ("export_scene", "gltf"),
                   import_kwargs={"merge_vertices": True, "disable_bone_shape": True},
                   export_kwargs={"export_format": 'GLB', "use_selection": True,
                                  "export_normals": True, **GLTF_RIG},
                   addon="io_scene_gltf2", addon_label="glTF 2.0", rigs=True),
    ".fbx": Format(".fbx", "FBX", ("import_scene", "fbx"), ("export_scene", "fbx"),
                   export_kwargs={"use_selection": True, "add_leaf_bones": False,
                                  "bake_anim": True},
                   addon="io_scene_fbx", addon_label="FBX", rigs=True),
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


#: Defaults of the command that differ from the operator's: a skinned glTF or FBX
#: file needs the static result (see :func:`check_deform_mode`), so the command
#: subdivides the mesh itself unless ``--deform-mode`` says otherwise.
COMMAND_DEFAULTS = {"deform_mode": 'STATIC'}

#: Defaults of the command that depend on the file written (:func:`run_options`), as
#: its help says them.
COMMAND_DEFAULT_TEXT = {
    "keep_cage": "off for a mesh file written with the static result, on for a .blend",
}


def run_options(options, output):
    """The operator's keyword arguments for one conversion: the settings given, the
    command's defaults, and a final result for a mesh file.

    A mesh file (OBJ, PLY, STL, glTF, FBX) holds the subdivided mesh and no cage, so a
    static run written to one makes its result final (``keep_cage=False``, Keep Cage
    off): it copies no cage and keeps nothing for a re-run, which also lowers its peak
    memory (``SubdivisionResult.one_shot``).  A .blend file keeps the cage (a later run
    in Blender starts from it) and so does a run that follows the deformation, which
    needs it; ``--keep-cage`` keeps it anyway.

    Parameters
    ----------
    options : dict
        :func:`options_from_namespace`.
    output : str or None
        The file written (None: the open file, saved or not).
    """
    out = {**COMMAND_DEFAULTS, **options}
    if ("keep_cage" not in options and output is not None and extension(output) != ".blend"
            and out["deform_mode"] == 'STATIC'):
        out["keep_cage"] = False
    return out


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
        if prop.identifier in COMMAND_DEFAULTS:
            spec["default"] = COMMAND_DEFAULTS[prop.identifier]
        specs.append(OptionSpec(**spec))
    return specs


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
    default = COMMAND_DEFAULT_TEXT.get(spec.name) or _shown(spec.default)
    text = f"{spec.description.rstrip('.')} (default: {default}"
    if spec.kind in {'INT', 'FLOAT'}:
        text += f"; {_shown(spec.minimum)} to {_shown(spec.maximum)}"
    return (text + ")").replace("%", "%%")


def _dest(spec):
    return "setting:" + spec.name


class _Parser(argparse.ArgumentParser):
    """Raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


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
  .obj .ply .stl .gltf .glb .fbx (read with Blender's importers) and .blend
  (opened without running its scripts); a name that exists is taken as it is,
  else glob patterns are expanded ('meshes/*.obj', '**' recursive; only mesh
  and .blend files count). Without inputs the open file
  (blender -b scene.blend -c ...) is processed.

outputs:
  written to a temporary file next to the target, checked, then renamed over
  it: a failed write keeps the old file. An input is never its own output
  (--save writes a .blend back in place). A .blend output is the whole file;
  .gltf/.glb/.fbx get the subdivided meshes with the armatures and empties
  they hang from (skins, vertex groups, actions); .obj/.ply/.stl the meshes
  alone, as they are posed at the current frame.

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
    parser.add_argument(
        "--max-faces", type=_positive_int, metavar="N",
        help="refuse a mesh whose result would have more faces than this, counted for a "
             "plain mesh (one that carries many attributes, UV maps or vertex groups "
             "reaches the same memory sooner); default: the preferences' limit "
             "(8,000,000 faces, about 10 GB while computing)")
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
    max_faces: int = None
    options: dict = field(default_factory=dict)  # operator keyword arguments


def split_names(values):
    """Object names from ``--objects`` values: spaces and commas separate them."""
    if values is None:
        return None
    names = [name.strip() for value in values for name in value.split(",")]
    return [name for name in names if name]


def options_from_namespace(namespace, specs):
    """The operator's keyword arguments: only the settings given (the command adds its
    own defaults when it runs the operator: :func:`run_options`)."""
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
                   quiet=namespace.quiet, max_faces=namespace.max_faces,
                   options=options_from_namespace(namespace, specs))


def check_settings(options, specs):
    """Refuse a combination of settings the engine would refuse (before any work).

    Raises
    ------
    UsageError
    """
    values = {spec.name: spec.default for spec in specs}
    values.update(options)
    try:
        Settings(**{name: values[name] for name in Settings.names()})
    except SubdivisionError as error:
        raise UsageError(f"invalid settings: {error}") from None
    except KeyError:  # a setting the operator does not have: it checks itself
        pass


# --- Inputs and outputs (pure) ----------------------------------------------------

GLOB_CHARS = set("*?[")


def is_input_file(path, isdir=os.path.isdir):
    """Whether a path a pattern matched is a file the command reads (a mesh or .blend file)."""
    return extension(path) in FORMATS and not isdir(path)


def expand_inputs(patterns, matcher=None, exists=os.path.exists, isdir=os.path.isdir,
                  notes=None):
    """Expand glob patterns; other paths are kept as given.

    A name that exists is taken literally even when it has ``[``, ``]``, ``*`` or
    ``?`` in it (``scan[1].obj`` is that file, not ``scan1.obj``).  Of a pattern's
    matches only mesh and .blend files count: folders and other files (``'assets/**'``
    matches .bin, .png, .mtl ...) are left out, with a note.  A pattern matching no
    such file is kept, so that it fails as an input ("no file matches this
    pattern") while the others go on.  Duplicates are dropped.

    Parameters
    ----------
    patterns : list of str
    matcher : callable, optional
        ``pattern -> list of paths`` (default ``glob.glob``, recursive ``**``).
    exists, isdir : callable
        ``path -> bool`` (default ``os.path.exists``, ``os.path.isdir``).
    notes : list, optional
        Receives one text per pattern that matched files left out.

    Returns
    -------
    list of str
    """
    if matcher is None:
        def matcher(pattern):
            return glob.glob(pattern, recursive=True)
    paths = []
    for pattern in patterns:
        if not GLOB_CHARS & set(pattern) or exists(pattern):
            paths.append(pattern)
            continue
        matches = sorted(matcher(pattern))
        kept = [path for path in matches if is_input_file(path, isdir)]
        left_out = len(matches) - len(kept)
        if left_out and notes is not None:
            notes.append(f"'{pattern}': left out {left_out} match"
                         f"{'es' if left_out != 1 else ''} that {'are' if left_out != 1 else 'is'}"
                         f" not a mesh or .blend file (folders, {_other_kinds(matches, kept)})")
        paths.extend(kept or [pattern])
    return list(dict.fromkeys(paths))


def _other_kinds(matches, kept):
    """A few of the extensions of the matches left out, for a note."""
    chosen = set(kept)
    kinds = sorted({extension(path) or "(no extension)" for path in matches
                    if path not in chosen})
    return ", ".join(kinds[:6]) + (", ..." if len(kinds) > 6 else "")


def is_unmatched_pattern(path, exists=os.path.exists):
    """A glob pattern kept by :func:`expand_inputs` because no input file matched it."""
    return bool(GLOB_CHARS & set(path)) and not exists(path)


def same_path(first, second):
    """Whether two paths name the same file (existing files by inode, others by name)."""
    try:
        if os.path.exists(first) and os.path.exists(second):
            return os.path.samefile(first, second)
    except OSError:
        pass
    return (os.path.normcase(os.path.realpath(first))
            == os.path.normcase(os.path.realpath(second)))


@dataclass
class Conversion:
    """One input of the command and the file it is written to."""

    source: str  # a path, or None for the open file
    name: str  # shown in messages
    output: str = None
    problem: str = None  # why this input cannot be done (reported as its error)


def _looks_like_folder(path, isdir):
    if isdir(path) or path.endswith(("/", os.sep)):
        return True
    # an existing file without extension (/dev/full) is not a folder
    return extension(path) == "" and not (os.path.exists(path) and not os.path.isdir(path))


def assign_outputs(sources, output=None, fmt=None, save=False, current_file="",
                   isdir=os.path.isdir, exists=os.path.exists, same=same_path):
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
    isdir, exists : callable
        ``path -> bool`` (default ``os.path.isdir``, ``os.path.exists``).
    same : callable
        ``(path, path) -> bool``: the two name one file (default :func:`same_path`).

    Returns
    -------
    list of Conversion

    Raises
    ------
    UsageError
        Also when an input would be overwritten by its own output: only ``--save``
        writes a .blend file back in place.
    """
    if output is not None and save:
        raise UsageError("give either -o/--output or --save, not both")
    if fmt is not None and output is None:
        raise UsageError("--format needs -o/--output (a folder)")
    conversions = []
    for source in sources:
        if source is None:
            name = os.path.basename(current_file) or "(unsaved file)"
            conversions.append(Conversion(None, name))
        else:
            conversions.append(Conversion(source, source))
            if is_unmatched_pattern(source, exists):
                conversions[-1].problem = "no file matches this pattern"
    if output is None:
        if not save:
            raise UsageError("nothing to write: give -o/--output or --save")
        for conversion in conversions:
            path = current_file if conversion.source is None else conversion.source
            if conversion.source is None and not path:
                raise UsageError("--save: the open file has never been saved; "
                                 "give -o/--output")
            if extension(path) != ".blend":
                raise UsageError(f"--save writes .blend files back; '{conversion.name}' is not "
                                 f"one (give -o/--output)")
            conversion.output = path
        return conversions
    if not _looks_like_folder(output, isdir):
        ext = extension(output)
        if ext not in FORMATS:
            raise UsageError(f"-o/--output: unknown format '{ext}' (known: "
                             f"{', '.join(FORMATS)}; a folder needs no extension)")
        if len(conversions) > 1:
            raise UsageError(f"with {len(conversions)} inputs, -o/--output must be a folder; "
                             f"got '{output}'")
        if fmt is not None and "." + fmt != ext:
            raise UsageError(f"--format {fmt} does not match the output file '{output}'")
        conversions[0].output = output
        _refuse_in_place(conversions, current_file, same)
        return conversions
    written = {}
    for conversion in conversions:
        path = current_file if conversion.source is None else conversion.source
        if conversion.problem is not None:
            continue
        if conversion.source is not None:
            try:
                format_of(path)
            except InputError as error:  # fails when read; the others go on
                conversion.problem = str(error)
                continue
        stem = os.path.splitext(os.path.basename(path))[0] or "untitled"
        ext = "." + fmt if fmt is not None else (extension(path) if path else ".blend")
        conversion.output = os.path.join(output, stem + ext)
        key = os.path.normcase(os.path.abspath(conversion.output))
        if key in written:
            raise UsageError(f"'{written[key]}' and '{conversion.name}' would both be written "
                             f"to '{conversion.output}'")
        written[key] = conversion.name
    _refuse_in_place(conversions, current_file, same)
    return conversions


def _refuse_in_place(conversions, current_file, same):
    """Refuse an output that is its own input (it would be lost if anything failed,
    and a re-run would subdivide the result again)."""
    for conversion in conversions:
        source = current_file if conversion.source is None else conversion.source
        if conversion.problem is not None or not source or conversion.output is None:
            continue
        if same(source, conversion.output):
            hint = ("; --save writes a .blend file back in place" if extension(source) == ".blend"
                    else "; write it elsewhere")
            raise UsageError(f"'{conversion.name}' would be overwritten by its own output "
                             f"'{conversion.output}'{hint}")


def check_deform_mode(options, conversions):
    """Refuse ``--deform-mode FOLLOW`` or ``AUTO`` for a glTF or FBX output.

    Following the deformation keeps the mesh as the cage and subdivides it in a
    Geometry Nodes modifier after its deformers, which these exporters do not write:
    the file would get the cage.  A glTF or FBX file keeps the rig instead (the
    skin and the actions deform the static subdivided mesh, whose vertex groups
    went through the same stencils); a .blend keeps the modifier, and OBJ, PLY and
    STL write the evaluated, deformed result.

    Raises
    ------
    UsageError
    """
    mode = options.get("deform_mode", 'STATIC')
    if mode == 'STATIC':
        return
    for conversion in conversions:
        fmt = FORMATS.get(extension(conversion.output or ""))
        if fmt is not None and fmt.rigs:
            raise UsageError(
                f"--deform-mode {mode} cannot be written to '{conversion.output}': glTF and "
                f"FBX files get the static subdivided mesh with its skin and animation "
                f"(leave --deform-mode out), a .blend file the result that follows")


#: The longest error text on a message line (a Python exporter's traceback is cut to its end).
MESSAGE_MAX = 300


def operator_message(error):
    """The text of an operator's error report, on one short line.

    A Python add-on's failure (a glTF or FBX exporter on a full disk) comes as a
    whole traceback: only its last line, the exception, is kept.
    """
    lines = [line.strip() for line in str(error).strip().splitlines() if line.strip()]
    lines = [line[len("Error: "):] if line.startswith("Error: ") else line for line in lines]
    if any("Traceback (most recent call last)" in line for line in lines):
        lines = [line for line in lines if not line.startswith("Location: ")][-1:]
    text = "; ".join(lines) or type(error).__name__
    return text if len(text) <= MESSAGE_MAX else text[:MESSAGE_MAX - 3] + "..."


# --- A written file, checked before it replaces the target (pure) -----------------

#: Bytes of the PLY scalar types.
PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2,
             "int16": 2, "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4,
             "float": 4, "float32": 4, "double": 8, "float64": 8}

_CHUNK = 1 << 24


def _count_in_file(path, needle, start=0):
    """How often ``needle`` (bytes) occurs in a file from ``start``, read in chunks."""
    count, tail = 0, b""
    with open(path, "rb") as f:
        f.seek(start)
        while chunk := f.read(_CHUNK):
            data = tail + chunk
            count += data.count(needle)
            # an occurrence across the chunk boundary is found with the next chunk
            tail = data[-(len(needle) - 1):] if len(needle) > 1 else b""
    return count


def _last_byte(path):
    with open(path, "rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1)


def read_ply_header(path, limit=1 << 16):
    """The header of a PLY file.

    Returns
    -------
    (format, elements, header_bytes)
        ``elements`` is a list of ``(name, count, properties)``; each property is
        ``(name, type)`` or ``(name, ('list', count_type, item_type))``.

    Raises
    ------
    ValueError
        When it is no PLY header (the text says why).
    """
    with open(path, "rb") as f:
        head = f.read(limit)
    if not head.startswith(b"ply"):
        raise ValueError("not a PLY file (no 'ply' at the start)")
    end = head.find(b"end_header")
    if end < 0:
        raise ValueError("the PLY header has no end_header")
    stop = head.find(b"\n", end)
    header_bytes = (stop + 1) if stop >= 0 else len(head)
    fmt, elements = None, []
    for raw in head[:end].decode("ascii", "replace").splitlines():
        words = raw.split()
        if not words:
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            try:
                count = int(words[2])
            except ValueError:
                raise ValueError(f"bad element line in the PLY header: {raw!r}") from None
            if count < 0:
                raise ValueError(f"negative element count in the PLY header: {raw!r}")
            elements.append((words[1], count, []))
        elif words[0] == "property" and elements:
            if len(words) == 5 and words[1] == "list":
                elements[-1][2].append((words[4], ("list", words[2], words[3])))
            elif len(words) == 3:
                elements[-1][2].append((words[2], words[1]))
            else:
                raise ValueError(f"bad property line in the PLY header: {raw!r}")
    if fmt not in {"ascii", "binary_little_endian", "binary_big_endian"}:
        raise ValueError(f"unknown PLY format {fmt!r}")
    return fmt, elements, header_bytes


def ply_problem(path, size=None):
    """Why a PLY file cannot hold what its header claims, or None.

    A header claiming more elements than the file has room for makes Blender's
    importer crash (a header of 2**31 - 1 vertices ends the process), so the
    command checks it first: a binary file needs at least the bytes of every
    fixed-size element and the count bytes of every list; an ASCII file one line
    per element.
    """
    try:
        fmt, elements, header_bytes = read_ply_header(path)
    except (OSError, ValueError) as error:
        return str(getattr(error, "strerror", None) or error)
    size = os.path.getsize(path) if size is None else size
    body = size - header_bytes
    claims = ", ".join(f"{count:,} {name}" for name, count, _ in elements)
    if fmt == "ascii":
        claimed = sum(count for _, count, _ in elements)
        if claimed > body // 2 + 1:  # every element needs a value and a line end
            return (f"the header claims {claims}, but the file has room for "
                    f"{max(body, 0) // 2:,} lines")
        return None
    needed = 0
    for name, count, properties in elements:
        per = 0
        for _, kind in properties:
            if isinstance(kind, tuple):
                if kind[1] not in PLY_SIZES or kind[2] not in PLY_SIZES:
                    return f"unknown PLY type in the list property of '{name}'"
                per += PLY_SIZES[kind[1]]
            elif kind in PLY_SIZES:
                per += PLY_SIZES[kind]
            else:
                return f"unknown PLY type '{kind}' in element '{name}'"
        needed += per * count
    if needed > body:
        return (f"the header claims {claims} ({needed:,} bytes at least), but the file "
                f"has {max(body, 0):,} bytes after it")
    return None


def stl_problem(path, size=None):
    """Why a binary STL file cannot hold the triangles its header claims, or None.

    An ASCII STL (starting with ``solid`` and not of the binary size) is not checked.
    """
    size = os.path.getsize(path) if size is None else size
    with open(path, "rb") as f:
        head = f.read(84)
    if len(head) < 84:
        return None if head.lstrip().startswith(b"solid") else "too short for an STL file"
    (count,) = struct.unpack("<I", head[80:84])
    if size == 84 + 50 * count or head.lstrip().startswith(b"solid"):
        return None
    return (f"the header claims {count:,} triangles ({84 + 50 * count:,} bytes), but the "
            f"file has {size:,} bytes")


@dataclass
class Expected:
    """What a written mesh file must hold (the exported objects' evaluated meshes)."""

    faces: int = None  # polygons, every object
    corners: int = None  # face corners, every object
    triangles: int = None  # corners - 2 * faces


def written_problem(path, ext, expected=None):
    """Why a file an exporter wrote is not complete, or None.

    Cheap checks only: the file is not empty, and per format: OBJ ends with a whole
    line and has every face (``f`` lines); PLY's header counts the faces and its
    binary body has the header's size; binary STL has its triangle count and size;
    GLB the length in its header; glTF's JSON parses and its buffers have their
    lengths; .blend and FBX start with their signature.

    Parameters
    ----------
    path : str
    ext : str
        The format's extension ('.obj', ...).
    expected : Expected, optional
    """
    expected = expected or Expected()
    try:
        size = os.path.getsize(path)
    except OSError as error:
        return f"the exporter wrote nothing ({error.strerror})"
    if size == 0:
        return "the file came out empty"
    try:
        if ext == ".obj":
            if _last_byte(path) != b"\n":
                return "the file ends in the middle of a line"
            faces = _count_in_file(path, b"\nf ")
            with open(path, "rb") as f:
                faces += f.read(2) == b"f "
            if expected.faces is not None and faces != expected.faces:
                return f"the file has {faces:,} of {expected.faces:,} faces"
        elif ext == ".ply":
            fmt, elements, header_bytes = read_ply_header(path)
            counts = {name: count for name, count, _ in elements}
            if expected.faces is not None and counts.get("face", 0) != expected.faces:
                return f"the file has {counts.get('face', 0):,} of {expected.faces:,} faces"
            if fmt == "ascii":
                lines = _count_in_file(path, b"\n", header_bytes)
                if lines < sum(counts.values()):
                    return f"the file has {lines:,} of {sum(counts.values()):,} element lines"
            elif expected.corners is not None:
                want = header_bytes
                for name, count, properties in elements:
                    for _, kind in properties:
                        if isinstance(kind, tuple):
                            items = expected.corners if name == "face" else None
                            if items is None:
                                return None  # a list we cannot size: not checked
                            want += count * PLY_SIZES[kind[1]] + items * PLY_SIZES[kind[2]]
                        else:
                            want += count * PLY_SIZES[kind]
                if size != want:
                    return f"the file has {size:,} of {want:,} bytes"
        elif ext == ".stl":
            problem = stl_problem(path, size)
            if problem is not None:
                return problem
            with open(path, "rb") as f:
                head = f.read(84)
            if not head.lstrip().startswith(b"solid") and expected.triangles is not None:
                (count,) = struct.unpack("<I", head[80:84])
                if count != expected.triangles:
                    return f"the file has {count:,} of {expected.triangles:,} triangles"
            elif _count_in_file(path, b"endsolid") == 0:
                return "the file has no 'endsolid'"
        elif ext == ".glb":
            with open(path, "rb") as f:
                head = f.read(12)
            if len(head) < 12 or head[:4] != b"glTF":
                return "not a GLB file (no 'glTF' header)"
            (length,) = struct.unpack("<I", head[8:12])
            if length != size:
                return f"the file has {size:,} of {length:,} bytes"
        elif ext == ".gltf":
            with open(path, encoding="utf-8") as f:
                document = json.load(f)
            folder = os.path.dirname(path)
            for buffer in document.get("buffers", []):
                uri = buffer.get("uri", "")
                if uri and not uri.startswith("data:"):
                    have = os.path.getsize(os.path.join(folder, uri))
                    if have < buffer.get("byteLength", 0):
                        return f"its buffer '{uri}' has {have:,} of {buffer['byteLength']:,} bytes"
        elif ext == ".fbx":
            with open(path, "rb") as f:
                head = f.read(20)
            if not (head.startswith(b"Kaydara FBX Binary") or head.lstrip().startswith(b";")):
                return "not an FBX file (no FBX header)"
        elif ext == ".blend":
            with open(path, "rb") as f:
                head = f.read(7)
            if head not in {b"BLENDER"} and head[:4] != b"\x28\xb5\x2f\xfd" \
                    and head[:2] != b"\x1f\x8b":
                return "not a .blend file (no BLENDER header)"
    except (OSError, ValueError, UnicodeDecodeError) as error:
        return f"the file cannot be read back: {getattr(error, 'strerror', None) or error}"
    return None
