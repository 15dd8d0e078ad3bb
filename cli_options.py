"""The command line of ``blender -c subdivision_shading``, without Blender.

Options built from the operator's properties (:func:`specs_from_rna` takes
any object shaped like an RNA struct), parsing (:func:`parse_command_line`),
glob expansion (:func:`expand_inputs`), where each input is written
(:func:`assign_outputs`), the file formats and the exit codes.  No bpy here:
:mod:`cli` reads, subdivides and writes with Blender.
"""


import argparse
import glob
import math
import os
from dataclasses import dataclass, field

from .ops_subdiv import Settings, SubdivisionError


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
        if GLOB_CHARS & set(pattern):
            paths.extend(sorted(matcher(pattern)) or [pattern])
        else:
            paths.append(pattern)
    return list(dict.fromkeys(paths))


@dataclass
class Conversion:
    """One input of the command and the file it is written to."""

    source: str  # a path, or None for the open file
    name: str  # shown in messages
    output: str = None
    problem: str = None  # why this input cannot be done (reported as its error)


def _looks_like_folder(path, isdir):
    return isdir(path) or path.endswith(("/", os.sep)) or extension(path) == ""


def assign_outputs(sources, output=None, fmt=None, save=False, current_file="",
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
    list of Conversion

    Raises
    ------
    UsageError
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
        return conversions
    written = {}
    for conversion in conversions:
        path = current_file if conversion.source is None else conversion.source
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
    return conversions


def operator_message(error):
    """The text of an operator's error report, on one line."""
    lines = [line.strip() for line in str(error).strip().splitlines() if line.strip()]
    lines = [line[len("Error: "):] if line.startswith("Error: ") else line for line in lines]
    return "; ".join(lines) or type(error).__name__
