"""Tests of the headless command ``blender -b -c subdivision_shading ...`` (cli.py).

The command is the function registered with ``bpy.utils.register_cli_command``;
the tests call it (``cli.execute``) with an argument list, as Blender does
with the words after ``-c subdivision_shading``.  Input meshes are written by
hand (OBJ text) or with Blender's exporters under ``tmp_path``; outputs are
checked by parsing them (OBJ text, glTF JSON and buffer, PLY / STL headers)
or by opening them.

The command's messages are Python prints to ``sys.stderr`` (``capsys``);
Blender's own logging goes to the file descriptors and is not checked.
"""

import json
import os
import struct
import subprocess
import sys

import bpy  # before numpy

import numpy as np
import pytest

from bpy_helpers import add_cube
from objfile import read_obj
from subdivision_shading import cli_options

pytestmark = pytest.mark.usefixtures("clean_scene")

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")

#: A closed cube of 6 quads, outward winding.
CUBE_OBJ = """\
o Cube
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
"""


# --- helpers ---------------------------------------------------------------------

@pytest.fixture
def cli(addon):
    from subdivision_shading import cli as module
    return module


@pytest.fixture
def specs(cli):
    return cli.operator_specs()


def write_cube(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(CUBE_OBJ)
    return path


def error_lines(text):
    return [line for line in text.splitlines() if line.strip()]


def n_faces(path):
    return len(read_obj(str(path))[2]) - 1


def parse_obj_corners(path):
    """Position and normal of every face corner of an OBJ file (``f v//vn`` refs)."""
    positions, normals, corners = [], [], []
    for line in open(path):
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            positions.append([float(x) for x in parts[1:4]])
        elif parts[0] == "vn":
            normals.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            for ref in parts[1:]:
                fields = ref.split("/")
                assert len(fields) == 3 and fields[2], f"corner without normal: {ref}"
                corners.append((int(fields[0]) - 1, int(fields[2]) - 1))
    index = np.array(corners)
    return np.array(positions)[index[:, 0]], np.array(normals)[index[:, 1]]


def gltf_accessor(doc, buffers, index):
    """An accessor's data (float32 VEC3 or scalar indices) as a numpy array."""
    accessor = doc["accessors"][index]
    view = doc["bufferViews"][accessor["bufferView"]]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}[
        accessor["componentType"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    item = width * np.dtype(dtype).itemsize
    assert view.get("byteStride", item) == item  # tightly packed
    data = np.frombuffer(buffers[view["buffer"]], dtype=dtype,
                         count=accessor["count"] * width, offset=start)
    return data.reshape(accessor["count"], width)


def parse_gltf(path):
    """Positions and normals of every vertex of every primitive of a .gltf file."""
    doc = json.loads(path.read_text())
    buffers = [(path.parent / buffer["uri"]).read_bytes() for buffer in doc["buffers"]]
    positions, normals = [], []
    for mesh in doc["meshes"]:
        for primitive in mesh["primitives"]:
            positions.append(gltf_accessor(doc, buffers, primitive["attributes"]["POSITION"]))
            normals.append(gltf_accessor(doc, buffers, primitive["attributes"]["NORMAL"]))
    return np.concatenate(positions), np.concatenate(normals)


def y_up_to_z_up(vectors):
    """OBJ and glTF files are Y-up (Blender's exporters' default): back to Blender's Z-up."""
    vectors = np.asarray(vectors, dtype=np.float64)
    return np.stack([vectors[:, 0], -vectors[:, 2], vectors[:, 1]], axis=1)


def mesh_arrays(mesh):
    n_verts, n_corners = len(mesh.vertices), len(mesh.loops)
    positions = np.empty(n_verts * 3, np.float32)
    mesh.attributes["position"].data.foreach_get("vector", positions)
    corner_verts = np.empty(n_corners, np.int32)
    mesh.attributes[".corner_vert"].data.foreach_get("value", corner_verts)
    normals = np.empty(n_corners * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", normals)
    return positions.reshape(-1, 3), corner_verts, normals.reshape(-1, 3)


def normal_errors(points, normals, positions, corner_verts, corner_normals):
    """For each exported (position, normal): the distance to the nearest corner
    normal of the mesh vertex at that position (Blender coordinates)."""
    distance = np.linalg.norm(points[:, None, :] - positions[None, :, :], axis=2)
    vertex = distance.argmin(axis=1)
    assert distance.min(axis=1).max() < 1e-4, "an exported vertex is not on the mesh"
    errors = np.empty(len(points))
    for i, (v, normal) in enumerate(zip(vertex, normals)):
        candidates = corner_normals[corner_verts == v]
        errors[i] = np.linalg.norm(candidates - normal, axis=1).min()
    return errors


def own_normals(mesh):
    """Blender's own corner normals of the mesh: those of a copy without custom normals."""
    copy = mesh.copy()
    probe = bpy.data.objects.new("probe", copy)
    bpy.context.scene.collection.objects.link(probe)
    with bpy.context.temp_override(object=probe, active_object=probe,
                                   selected_objects=[probe]):
        bpy.ops.mesh.customdata_custom_splitnormals_clear()
    assert not copy.has_custom_normals
    normals = mesh_arrays(copy)[2]
    bpy.data.objects.remove(probe)
    bpy.data.meshes.remove(copy)
    return normals


def surface_normal_deviation(corner_normals, own_corner_normals):
    """How far the custom normals are from Blender's own normals (so a file
    with Blender's own normals would fail the comparisons)."""
    return np.linalg.norm(corner_normals - own_corner_normals, axis=1).max()


#: A fresh bpy process with the add-on registered.  The glTF tests run there:
#: bpy 4.2 (the module) crashes at interpreter exit once the glTF exporter has
#: been imported (a ``SpaceType`` destructor frees Python classes after Python
#: is gone), so the child leaves with ``os._exit`` after writing its results.
CHILD = """\
import json, os, resource, signal, sys
sys.path[:0] = {paths!r}
import bpy
import numpy as np
import subdivision_shading
bpy.ops.wm.read_factory_settings(use_empty=True)
subdivision_shading.register()
from subdivision_shading import cli

def save_mesh(path, mesh):
    from test_cli import mesh_arrays, own_normals
    positions, corner_verts, corner_normals = mesh_arrays(mesh)
    np.savez(path, positions=positions, corner_verts=corner_verts,
             corner_normals=corner_normals, own_normals=own_normals(mesh),
             n_faces=len(mesh.polygons))

try:
{body}
finally:
    sys.stdout.flush()
    sys.stderr.flush()
os._exit(0)
"""


def run_in_child(body, expect_code=0):
    """Run ``body`` (Python source) in :data:`CHILD`; fail unless it exits with
    ``expect_code`` (0: no error in it)."""
    import subdivision_shading
    import textwrap
    here = os.path.dirname(os.path.abspath(__file__))
    paths = [os.path.dirname(os.path.dirname(os.path.abspath(subdivision_shading.__file__))),
             here, os.path.dirname(here), os.path.join(os.path.dirname(os.path.dirname(here)), "tools")]
    code = CHILD.format(paths=paths, body=textwrap.indent(textwrap.dedent(body), "    "))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == expect_code, result.stdout[-3000:] + result.stderr[-3000:]
    return result


def load_mesh(path):
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def save_blend_with_cubes(path, *names):
    for i, name in enumerate(names):
        bpy.ops.mesh.primitive_cube_add(location=(3 * i, 0, 0))
        bpy.context.object.name = name
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def faces_in_blend(path, name):
    bpy.ops.wm.open_mainfile(filepath=str(path))
    return len(bpy.data.objects[name].data.polygons)


# --- registration -------------------------------------------------------------------

def test_command_is_registered_with_its_handle_kept(cli):
    assert cli.handle is not None
    assert type(cli.handle).__name__ == "PyCapsule"


def test_unregister_releases_the_handle_and_register_takes_a_new_one(addon, cli):
    addon.unregister()
    try:
        assert cli.handle is None
    finally:
        addon.register()
    assert cli.handle is not None


# --- command line: help and errors ------------------------------------------------------

def test_help_exits_0(cli, capsys):
    assert cli.execute(["--help"]) == 0
    assert "usage: blender -c subdivision_shading" in capsys.readouterr().out


def test_help_lists_every_setting(cli, capsys):
    from subdivision_shading.names import SETTING_NAMES
    cli.execute(["--help"])
    text = capsys.readouterr().out
    for name in SETTING_NAMES:
        assert "--" + name.replace("_", "-") in text, name


def test_the_commands_deform_mode_defaults_to_static_where_the_operators_is_auto(cli, specs):
    rna = bpy.ops.object.subdivision_shading.get_rna_type()
    assert rna.properties["deform_mode"].default == 'AUTO'
    assert next(s for s in specs if s.name == "deform_mode").default == 'STATIC'


def test_the_command_runs_the_operator_static_unless_told(cli, monkeypatch):
    given = []
    monkeypatch.setattr(cli, "_operator", lambda path: lambda *a, **kw: given.append(kw)
                        or {'FINISHED'})
    obj = add_cube()
    cli.subdivide_objects([obj], {"levels": 1})
    cli.subdivide_objects([obj], {"levels": 1, "deform_mode": 'FOLLOW'})
    assert given[0]["deform_mode"] == 'STATIC' and given[1]["deform_mode"] == 'FOLLOW'


def test_the_command_makes_a_final_result_for_a_mesh_file_and_keeps_the_cage_in_a_blend():
    run_options = cli_options.run_options
    assert run_options({}, "out.obj") == {"deform_mode": 'STATIC', "keep_cage": False}
    assert run_options({}, "out.glb")["keep_cage"] is False
    assert "keep_cage" not in run_options({}, "out.blend")  # the operator's: keep it
    assert "keep_cage" not in run_options({}, None)  # the open file
    assert "keep_cage" not in run_options({"deform_mode": 'FOLLOW'}, "out.obj")  # needs it
    assert run_options({"keep_cage": True}, "out.obj")["keep_cage"] is True


def test_a_mesh_file_written_with_a_final_result_equals_one_written_keeping_the_cage(
        cli, tmp_path):
    # the final result keeps nothing for a re-run (SubdivisionResult.one_shot) and makes no
    # cage: the file is the same, and nothing of the run stays in Blender
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["--levels", "2", "-o", str(tmp_path / "final.obj"), str(cube)]) == 0
    assert not [mesh for mesh in bpy.data.meshes if mesh.name.endswith(" (cage)")]
    assert cli.execute(["--levels", "2", "--keep-cage", "-o", str(tmp_path / "kept.obj"),
                        str(cube)]) == 0
    assert [mesh for mesh in bpy.data.meshes if mesh.name.endswith(" (cage)")]
    assert n_faces(tmp_path / "final.obj") == 96
    final, kept = ([line for line in (tmp_path / name).read_text().splitlines()
                    if not line.startswith(("#", "mtllib"))]  # the comment, the file's name
                   for name in ("final.obj", "kept.obj"))
    assert final == kept


def test_help_lists_every_operator_property(cli, capsys):
    rna = bpy.ops.object.subdivision_shading.get_rna_type()
    cli.execute(["--help"])
    text = capsys.readouterr().out
    for prop in rna.properties:
        if prop.identifier != "rna_type":
            assert "--" + prop.identifier.replace("_", "-") in text, prop.identifier


def test_unknown_option_exits_2_with_one_error_line(cli, capsys, tmp_path):
    code = cli.execute(["--bogus", str(write_cube(tmp_path / "cube.obj"))])
    lines = error_lines(capsys.readouterr().err)
    assert code == 2
    assert len(lines) == 1
    assert lines[0].startswith("subdivision_shading: error: ")
    assert "--bogus" in lines[0]


def test_bad_enum_value_fails_naming_the_choices(cli, capsys):
    code = cli.execute(["--scheme", "SQRT3", "-o", "x.obj", "x.obj"])
    lines = error_lines(capsys.readouterr().err)
    assert code == 2
    assert len(lines) == 1 and "CATMULL_CLARK" in lines[0]


def test_levels_out_of_range_fails_with_the_range(cli, capsys):
    code = cli.execute(["--levels", "9", "-o", "x.obj", "x.obj"])
    lines = error_lines(capsys.readouterr().err)
    assert code == 2
    assert lines == ["subdivision_shading: error: argument --levels: 9 is out of range: "
                     "must be between 1 and 8"]


def test_float_out_of_range_fails(cli, capsys):
    assert cli.execute(["--blend-factor", "20", "-o", "x.obj", "x.obj"]) == 2
    assert "between -10 and 10" in capsys.readouterr().err


def test_not_a_number_fails(cli, capsys):
    assert cli.execute(["--levels", "two", "-o", "x.obj", "x.obj"]) == 2
    assert "expected an integer" in capsys.readouterr().err


def test_invalid_combination_of_settings_is_a_usage_error(cli, capsys, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / "out.obj"
    code = cli.execute(["--levels", "1", "--normal-level", "2", "-o", str(out), str(cube)])
    assert code == 2
    assert "normal_level" in capsys.readouterr().err
    assert not out.exists()


def test_nothing_to_write_is_an_error(cli, capsys, tmp_path):
    code = cli.execute([str(write_cube(tmp_path / "cube.obj"))])
    assert code == 2
    assert error_lines(capsys.readouterr().err) == [
        "subdivision_shading: error: nothing to write: give -o/--output or --save"]


def test_output_and_save_together_are_refused(cli, capsys):
    assert cli.execute(["--save", "-o", "out.blend", "in.blend"]) == 2
    assert "not both" in capsys.readouterr().err


# --- command line: parsing into operator options (no files) -----------------------------

def test_omitted_settings_are_not_passed(cli, specs):
    assert cli_options.parse_command_line(["-o", "out.obj", "in.obj"], specs).options == {}


def test_settings_are_parsed_to_operator_values(cli, specs):
    request = cli_options.parse_command_line(
        ["--scheme", "LOOP", "--levels", "2", "--normal-level", "1", "--blend-factor", "-0.5",
         "--no-use-creases", "--blend-attribute", "weights", "in.obj"], specs)
    assert request.options == {"scheme": 'LOOP', "levels": 2, "normal_level": 1,
                               "blend_factor": -0.5, "use_creases": False,
                               "blend_attribute": "weights"}


def test_negative_number_with_exponent_is_parsed_with_equals(cli, specs):
    request = cli_options.parse_command_line(["--blend-factor=-1e-1"], specs)
    assert request.options == {"blend_factor": -0.1}


def test_bool_settings_have_a_no_form(cli, specs):
    request = cli_options.parse_command_line(["--store-blend-weights", "--no-use-sharp-edges"], specs)
    assert request.options == {"store_blend_weights": True, "use_sharp_edges": False}


def test_options_may_follow_the_inputs(cli, specs):
    request = cli_options.parse_command_line(["a.obj", "--levels", "1", "b.obj", "-o", "out"], specs)
    assert request.inputs == ["a.obj", "b.obj"]
    assert request.options == {"levels": 1} and request.output == "out"


def test_objects_take_commas_and_spaces(cli, specs):
    request = cli_options.parse_command_line(["in.blend", "--objects", "A,B", "C"], specs)
    assert request.objects == ["A", "B", "C"]


def test_options_match_the_settings_annotations(cli, specs):
    from subdivision_shading.properties import SettingsMixin
    by_name = {spec.name: spec for spec in specs}
    for name, deferred in SettingsMixin.__annotations__.items():
        keywords, spec = deferred.keywords, by_name[name]
        kind = deferred.function.__name__[:-len("Property")].upper()
        assert spec.kind == {"BOOL": "BOOLEAN"}.get(kind, kind), name
        assert spec.description == keywords.get("description", ""), name
        if "items" in keywords:
            assert spec.choices == tuple(item[0] for item in keywords["items"]), name
        if "default" in keywords:
            default = keywords["default"]
            if isinstance(default, float):
                default = pytest.approx(default, rel=1e-6)
            assert spec.default == default, name
        for key, bound in (("min", spec.minimum), ("max", spec.maximum)):
            if key in keywords:
                assert bound == pytest.approx(keywords[key], rel=1e-6), (name, key)


def test_float_range_ends_are_accepted_despite_float32_storage(cli, specs):
    request = cli_options.parse_command_line(["--spherical-tolerance", "0.01"], specs)
    assert request.options == {"spherical_tolerance": 0.01}


class FakeItem:
    def __init__(self, identifier):
        self.identifier = identifier


class FakeProp:
    def __init__(self, identifier, kind, default, **extra):
        self.identifier, self.type, self.default = identifier, kind, default
        self.description = f"the {identifier}"
        self.array_length = 0
        for key, value in extra.items():
            setattr(self, key, value)


class FakeRNA:
    def __init__(self, *properties):
        self.properties = properties


def test_properties_only_the_operator_has_become_options(cli):
    rna = FakeRNA(FakeProp("rna_type", 'POINTER', None),
                  FakeProp("keep_cage", 'BOOLEAN', True),
                  FakeProp("quality", 'ENUM', 'LOW', enum_items=[FakeItem('LOW'), FakeItem('HIGH')],
                           is_enum_flag=False),
                  FakeProp("count", 'INT', 3, hard_min=0, hard_max=10))
    specs = cli_options.specs_from_rna(rna)
    assert [spec.name for spec in specs] == ["keep_cage", "quality", "count"]
    request = cli_options.parse_command_line(["--no-keep-cage", "--quality", "HIGH", "--count", "4"],
                                     specs)
    assert request.options == {"keep_cage": False, "quality": 'HIGH', "count": 4}


def test_a_property_named_like_an_own_option_gets_a_prefix(cli):
    specs = cli_options.specs_from_rna(FakeRNA(FakeProp("output", 'STRING', "")))
    request = cli_options.parse_command_line(["--setting-output", "x", "-o", "out.obj"], specs)
    assert request.options == {"output": "x"} and request.output == "out.obj"


def test_keep_cage_is_passed_through_when_the_operator_has_it(cli, specs):
    if "keep_cage" not in {spec.name for spec in specs}:
        pytest.skip("the operator has no keep_cage property")
    assert cli_options.parse_command_line(["--no-keep-cage"], specs).options == {"keep_cage": False}


# --- output planning and input expansion (no files) ---------------------------------------

def test_one_input_to_a_file(cli):
    jobs = cli_options.assign_outputs(["a.obj"], "out/b.ply", isdir=lambda _path: False)
    assert [(job.source, job.output) for job in jobs] == [("a.obj", "out/b.ply")]


def test_several_inputs_into_a_folder_keep_stem_and_extension(cli):
    jobs = cli_options.assign_outputs(["m/a.obj", "m/b.glb", "c.blend"], "out", isdir=lambda _path: False)
    assert [job.output for job in jobs] == [os.path.join("out", name)
                                            for name in ("a.obj", "b.glb", "c.blend")]


def test_format_sets_the_extension_in_a_folder(cli):
    jobs = cli_options.assign_outputs(["a.obj", "b.ply"], "out/", fmt="glb", isdir=lambda _path: False)
    assert [job.output for job in jobs] == [os.path.join("out/", "a.glb"),
                                            os.path.join("out/", "b.glb")]


def test_several_inputs_into_one_file_are_refused(cli):
    with pytest.raises(cli_options.UsageError, match="must be a folder"):
        cli_options.assign_outputs(["a.obj", "b.obj"], "out.obj", isdir=lambda _path: False)


def test_two_inputs_with_one_output_name_are_refused(cli):
    with pytest.raises(cli_options.UsageError, match="both be written"):
        cli_options.assign_outputs(["x/a.obj", "y/a.obj"], "out", isdir=lambda _path: False)


def test_unknown_output_extension_is_refused(cli):
    with pytest.raises(cli_options.UsageError, match="unknown format '.xyz'"):
        cli_options.assign_outputs(["a.obj"], "out.xyz", isdir=lambda _path: False)


def test_unknown_input_extension_fails_only_that_input(cli):
    jobs = cli_options.assign_outputs(["a.obj", "notes.txt"], "out", isdir=lambda _path: False)
    assert jobs[0].problem is None and "unknown format '.txt'" in jobs[1].problem


def test_open_file_goes_to_the_output(cli):
    jobs = cli_options.assign_outputs([None], "out", current_file="/p/scene.blend",
                            isdir=lambda _path: True)
    assert jobs[0].output == os.path.join("out", "scene.blend")
    assert jobs[0].name == "scene.blend"


def test_save_writes_blend_inputs_back(cli):
    jobs = cli_options.assign_outputs(["a.blend", None], save=True, current_file="/p/scene.blend")
    assert [job.output for job in jobs] == ["a.blend", "/p/scene.blend"]


def test_save_refuses_mesh_files(cli):
    with pytest.raises(cli_options.UsageError, match="not one"):
        cli_options.assign_outputs(["a.obj"], save=True)


def test_save_refuses_a_never_saved_file(cli):
    with pytest.raises(cli_options.UsageError, match="never been saved"):
        cli_options.assign_outputs([None], save=True, current_file="")


def test_patterns_are_expanded_and_sorted(cli):
    matches = {"m/*.obj": ["m/b.obj", "m/a.obj"]}
    paths = cli_options.expand_inputs(["m/*.obj", "c.ply", "m/a.obj"], matcher=matches.get)
    assert paths == ["m/a.obj", "m/b.obj", "c.ply"]


def test_pattern_matching_nothing_is_kept_to_fail_as_an_input(cli):
    assert cli_options.expand_inputs(["none/*.obj"], matcher=lambda _pattern: []) == ["none/*.obj"]


def test_operator_error_text_is_one_line(cli):
    error = RuntimeError("Error: 'Cube': first line\nsecond line\n")
    assert cli_options.operator_message(error) == "'Cube': first line; second line"


# --- running on files ------------------------------------------------------------------------

def test_obj_in_obj_out_has_the_subdivided_face_count(cli, tmp_path):
    out = tmp_path / "out" / "cube.obj"
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["--levels", "2", "-o", str(out), str(cube)]) == 0
    assert n_faces(out) == 96


def test_a_conversion_keeps_no_plan_in_memory(cli, tmp_path):
    from subdivision_shading import run
    run.RESULTS.clear()
    cube = write_cube(tmp_path / "cube.obj")
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.object.subdivision_shading(levels=1)
    assert len(run.RESULTS) == 1  # an operator run keeps its plan for a re-run
    assert cli.execute(["--levels", "2", "-o", str(tmp_path / "out.obj"), str(cube)]) == 0
    assert len(run.RESULTS) == 0


def test_obj_output_has_the_subdivided_custom_normals(cli, tmp_path):
    out = tmp_path / "cube_out.obj"
    assert cli.execute(["-o", str(out), str(write_cube(tmp_path / "cube.obj"))]) == 0
    mesh = bpy.data.objects["Cube"].data
    assert mesh.has_custom_normals
    positions, corner_verts, corner_normals = mesh_arrays(mesh)
    assert surface_normal_deviation(corner_normals, own_normals(mesh)) > 1e-2
    points, normals = parse_obj_corners(out)
    errors = normal_errors(y_up_to_z_up(points), y_up_to_z_up(normals),
                           positions, corner_verts, corner_normals)
    assert len(points) == len(mesh.loops)
    assert errors.max() < 1e-3


def test_gltf_output_has_the_subdivided_custom_normals(tmp_path):
    cube, out = write_cube(tmp_path / "cube.obj"), tmp_path / "cube.gltf"
    run_in_child(f"""
        assert cli.execute(["-o", {str(out)!r}, {str(cube)!r}]) == 0
        save_mesh({str(tmp_path / "mesh.npz")!r}, bpy.data.objects["Cube"].data)
    """)
    mesh = load_mesh(tmp_path / "mesh.npz")
    assert surface_normal_deviation(mesh["corner_normals"], mesh["own_normals"]) > 1e-2
    points, normals = parse_gltf(out)
    errors = normal_errors(y_up_to_z_up(points), y_up_to_z_up(normals),
                           mesh["positions"], mesh["corner_verts"], mesh["corner_normals"])
    assert len(points) >= len(mesh["positions"])
    assert errors.max() < 1e-4


def test_gltf_round_trip_reimports_the_subdivided_normals(tmp_path):
    cube, out = write_cube(tmp_path / "cube.obj"), tmp_path / "cube.glb"
    run_in_child(f"""
        assert cli.execute(["-o", {str(out)!r}, {str(cube)!r}]) == 0
        save_mesh({str(tmp_path / "original.npz")!r}, bpy.data.objects["Cube"].data)
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        bpy.ops.import_scene.gltf(filepath={str(out)!r})
        save_mesh({str(tmp_path / "imported.npz")!r}, bpy.data.objects["Cube"].data)
    """)
    original = load_mesh(tmp_path / "original.npz")
    imported = load_mesh(tmp_path / "imported.npz")
    errors = normal_errors(imported["positions"][imported["corner_verts"]],
                           imported["corner_normals"], original["positions"],
                           original["corner_verts"], original["corner_normals"])
    assert imported["n_faces"] == 192  # glTF has triangles only
    assert errors.max() < 1e-3


def test_gltf_input_is_merged_into_a_closed_mesh(tmp_path):
    source, out = tmp_path / "cube.glb", tmp_path / "cube.obj"
    run_in_child(f"""
        bpy.ops.mesh.primitive_cube_add()
        bpy.ops.object.shade_smooth()
        bpy.ops.export_scene.gltf(filepath={str(source)!r}, export_format='GLB')
        assert cli.execute(["-o", {str(out)!r}, {str(source)!r}]) == 0
    """)
    positions, corner_verts, face_offsets = read_obj(str(out))
    # glTF has triangles only: 12 triangles, 144 quads after two levels; a closed
    # mesh has 146 vertices, 6 * 33 if the vertices split at the seams stayed apart
    assert len(face_offsets) - 1 == 144
    assert len(positions) == 146


def test_blend_in_blend_out_subdivides_only_the_named_objects(cli, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Alpha", "Beta")
    out = tmp_path / "out.blend"
    assert cli.execute([str(scene), "--objects", "Alpha", "-o", str(out)]) == 0
    assert faces_in_blend(out, "Alpha") == 96
    assert faces_in_blend(out, "Beta") == 6
    assert faces_in_blend(scene, "Alpha") == 6  # the input is untouched


def test_open_file_is_processed_and_saved_with_save(cli, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Alpha")
    bpy.ops.wm.open_mainfile(filepath=str(scene))
    assert cli.execute(["--save", "--levels", "1"]) == 0
    assert faces_in_blend(scene, "Alpha") == 24


def test_open_file_without_output_or_save_writes_nothing(cli, capsys, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Alpha")
    bpy.ops.wm.open_mainfile(filepath=str(scene))
    assert cli.execute([]) == 2
    assert "nothing to write" in capsys.readouterr().err
    assert faces_in_blend(scene, "Alpha") == 6


def test_unsaved_scene_is_processed_into_the_output(cli, tmp_path):
    bpy.ops.mesh.primitive_cube_add()
    out = tmp_path / "cube.obj"
    assert cli.execute(["-o", str(out)]) == 0
    assert n_faces(out) == 96


def test_unknown_object_name_fails_that_input(cli, capsys, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Alpha")
    assert cli.execute([str(scene), "--objects", "Gamma", "-o", str(tmp_path / "o.blend")]) == 1
    lines = error_lines(capsys.readouterr().err)
    assert lines[-1].endswith("error: no object named 'Gamma' (mesh objects: Alpha)")


def test_several_inputs_with_bad_ones_exit_1_and_write_the_good_ones(cli, capsys, tmp_path):
    good_a = write_cube(tmp_path / "in" / "a.obj")
    no_faces = tmp_path / "in" / "bad.obj"
    no_faces.write_text("this is not a mesh\nv 0 0 0\n")
    missing = tmp_path / "in" / "missing.obj"
    good_b = write_cube(tmp_path / "in" / "b.obj")
    out = tmp_path / "out"
    code = cli.execute(["-o", str(out)] + [str(p) for p in (good_a, no_faces, missing, good_b)])
    lines = error_lines(capsys.readouterr().err)
    assert code == 1
    assert sorted(name for name in os.listdir(out) if name.endswith(".obj")) == ["a.obj", "b.obj"]
    assert n_faces(out / "a.obj") == n_faces(out / "b.obj") == 96
    assert any(line.startswith(f"subdivision_shading: [2/4] {no_faces}: error: ")
               for line in lines)
    assert f"subdivision_shading: [3/4] {missing}: error: no such file" in lines


def test_glob_pattern_processes_every_match(cli, tmp_path):
    for name in ("a", "b", "c"):
        write_cube(tmp_path / "meshes" / f"{name}.obj")
    out = tmp_path / "out"
    assert cli.execute([str(tmp_path / "meshes" / "*.obj"), "-o", str(out), "--levels", "1"]) == 0
    assert [n_faces(out / f"{name}.obj") for name in ("a", "b", "c")] == [24, 24, 24]


def test_a_glob_pattern_matching_nothing_fails_with_its_own_message(cli, capsys, tmp_path):
    pattern = str(tmp_path / "none" / "*.obj")
    assert cli.execute([pattern, "-o", str(tmp_path / "out.obj")]) == 1
    lines = error_lines(capsys.readouterr().err)
    assert f"subdivision_shading: [1/1] {pattern}: error: no file matches this pattern" in lines


def test_a_file_without_faces_fails_with_the_commands_own_message(cli, capsys, tmp_path):
    points = tmp_path / "points.obj"
    points.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    out = tmp_path / "out.obj"
    assert cli.execute([str(points), "-o", str(out)]) == 1
    lines = error_lines(capsys.readouterr().err)
    assert (f"subdivision_shading: [1/1] {points}: error: nothing to subdivide: '{points}' "
            f"has 1 mesh object but no face") in lines
    assert not any("selected" in line for line in lines)  # not the operator's wording
    assert not out.exists()


def test_loop_one_level_on_a_cube_gives_48_triangles(cli, tmp_path):
    out = tmp_path / "out.obj"
    code = cli.execute(["--scheme", "LOOP", "--levels", "1", "-o", str(out),
                        str(write_cube(tmp_path / "cube.obj"))])
    assert code == 0
    positions, corner_verts, face_offsets = read_obj(str(out))
    assert len(face_offsets) - 1 == 48
    assert set(np.diff(face_offsets)) == {3}


def test_real_mesh_gets_the_estimated_face_count(cli, tmp_path):
    from subdivision_shading.ops_subdiv import SCHEMES
    source = os.path.join(DATA, "spot_control_mesh.obj")
    _, corner_verts, face_offsets = read_obj(source)
    out = tmp_path / "spot.ply"
    assert cli.execute(["--levels", "1", "-o", str(out), source]) == 0
    header = out.read_bytes().split(b"end_header")[0].decode()
    faces = int(next(line.split()[2] for line in header.splitlines()
                     if line.startswith("element face")))
    assert faces == SCHEMES['CATMULL_CLARK'].faces_after(len(face_offsets) - 1,
                                                         len(corner_verts), 1)


def test_ply_output_has_the_subdivided_normals_unless_it_warns(cli, capsys, tmp_path):
    # Blender 4.2 - 4.4 write their own vertex normals to PLY; the command says so.
    out = tmp_path / "cube.ply"
    assert cli.execute(["-o", str(out), str(write_cube(tmp_path / "cube.obj"))]) == 0
    warned = "warning: PLY gets the vertex normals" in capsys.readouterr().err
    positions, corner_verts, corner_normals = mesh_arrays(bpy.data.objects["Cube"].data)
    bpy.ops.wm.ply_import(filepath=str(out))
    imported = bpy.context.selected_objects[0].data
    points, imported_verts, imported_normals = mesh_arrays(imported)
    errors = normal_errors(points[imported_verts], imported_normals,
                           positions, corner_verts, corner_normals)
    assert len(imported.polygons) == 96
    assert warned == (errors.max() > 1e-3)


def test_stl_output_warns_that_normals_are_lost(cli, capsys, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["-o", str(tmp_path / "cube.stl"), str(cube)]) == 0
    assert "warning: STL stores face normals only" in capsys.readouterr().err


def test_stl_output_has_the_subdivided_triangles(cli, tmp_path):
    out = tmp_path / "cube.stl"
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["--levels", "1", "-o", str(out), str(cube)]) == 0
    data = out.read_bytes()
    (count,) = struct.unpack("<I", data[80:84])
    assert count == 48  # 24 quads, two triangles each


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # Blender's FBX add-on with numpy 2.5
def test_fbx_round_trip_keeps_the_face_count(cli, tmp_path):
    fbx = tmp_path / "cube.fbx"
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["--levels", "1", "-o", str(fbx), str(cube)]) == 0
    out = tmp_path / "again.obj"
    assert cli.execute(["--levels", "1", "-o", str(out), str(fbx)]) == 0
    assert n_faces(out) == 96


def test_operator_error_becomes_the_input_error_line(cli, capsys, tmp_path):
    code = cli.execute(["--blend-source", "ATTRIBUTE", "--blend-attribute", "nothere",
                        "-o", str(tmp_path / "out.obj"), str(write_cube(tmp_path / "cube.obj"))])
    lines = error_lines(capsys.readouterr().err)
    assert code == 1
    assert lines[-1].startswith(f"subdivision_shading: [1/1] {tmp_path / 'cube.obj'}: error: ")
    assert "nothere" in lines[-1]
    assert not (tmp_path / "out.obj").exists()


def test_progress_lines_name_the_phases_and_the_summary(cli, capsys, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / "out.obj"
    assert cli.execute(["-o", str(out), str(cube)]) == 0
    lines = error_lines(capsys.readouterr().err)
    prefix = f"subdivision_shading: [1/1] {cube}: "
    assert all(line.startswith(prefix) for line in lines)
    text = "\n".join(lines)
    for phase in ("reading", "subdividing", f"writing {out}"):
        assert phase in text
    assert lines[-1].startswith(prefix + "1 object, 6 -> 96 faces, ")
    assert lines[-1].endswith(f" s -> {out}")


def test_quiet_prints_nothing_on_success(cli, capsys, tmp_path):
    code = cli.execute(["-q", "-o", str(tmp_path / "out.obj"),
                        str(write_cube(tmp_path / "cube.obj"))])
    assert code == 0
    assert capsys.readouterr().err == ""


def test_add_on_stays_registered_after_several_inputs(cli, tmp_path):
    inputs = [str(write_cube(tmp_path / f"{name}.obj")) for name in ("a", "b")]
    assert cli.execute(["-o", str(tmp_path / "out")] + inputs) == 0
    assert bpy.ops.object.subdivision_shading.get_rna_type() is not None
    assert cli.handle is not None


def test_reset_between_inputs_keeps_the_preferences(cli):
    # read_factory_settings would also reset the preferences, and so disable every
    # add-on that is not on by default (this extension, when installed): the
    # reset must keep them.  Shown with a default add-on switched off.
    import addon_utils
    addon_utils.disable("io_anim_bvh", default_set=True)
    try:
        cli.reset_scene()
        assert "io_anim_bvh" not in bpy.context.preferences.addons
    finally:
        addon_utils.enable("io_anim_bvh", default_set=True)
