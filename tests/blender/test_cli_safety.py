"""The command never loses a file (issue 15, cases 1-5, 7 and the messages of 8b).

Outputs are written to a temporary file next to the target, checked, then
renamed over it: a full disk (simulated in a child process with a file-size
limit, ``RLIMIT_FSIZE``, which fails writes as a full disk does), an exporter's
error or a killed process leaves an existing file as it was.  An input is never
its own output.  Names are taken literally before they are globbed, a pattern
picks only mesh and .blend files, hidden objects are written, .blend files saved
in another mode are read, a crashing PLY header is refused before Blender's
importer sees it, and the messages say what happened.
"""

import os
import signal
import sys

import bpy  # before numpy

import pytest

from test_cli import (CUBE_OBJ, error_lines, n_faces, run_in_child, save_blend_with_cubes,
                      write_cube)

pytestmark = pytest.mark.usefixtures("clean_scene")

OLD = "old content: must survive\n"


@pytest.fixture
def cli(addon):
    from subdivision_shading import cli as module
    return module


def command_lines(stderr):
    return [line for line in stderr.splitlines() if line.startswith("subdivision_shading: ")]


def leftovers(folder):
    """Temporary files left in a folder: ours (hidden) and Blender's half-saved ``x.blend@``."""
    return sorted(name for name in os.listdir(folder)
                  if name.startswith(".") or name.endswith("@"))


# --- 1. safe writes ------------------------------------------------------------------

FORMATS = ["obj", "ply", "stl", "glb", "gltf", "fbx", "blend"]


@pytest.mark.parametrize("ext", FORMATS)
def test_a_full_disk_fails_the_input_and_keeps_the_old_file(tmp_path, ext):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / "out" / f"cube.{ext}"
    out.parent.mkdir()
    out.write_text(OLD)
    # files may grow to 64 KB: the output of 6 levels (24,576 faces) is larger in every format
    result = run_in_child(f"""
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (65536, resource.RLIM_INFINITY))
        code = cli.execute(["--levels", "6", "-o", {str(out)!r}, {str(cube)!r}])
        print("EXIT", code)
    """)
    assert "EXIT 1" in result.stdout
    assert out.read_text() == OLD
    lines = command_lines(result.stderr)
    assert lines[-1].startswith(f"subdivision_shading: [1/1] {cube}: error: cannot write ")
    assert len(lines[-1]) < 400 and "Traceback" not in lines[-1]
    assert leftovers(out.parent) == []


def test_an_input_is_not_its_own_output(cli, capsys, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["-o", str(cube), str(cube)]) == 2
    assert "would be overwritten by its own output" in capsys.readouterr().err
    assert cube.read_text() == CUBE_OBJ


def test_an_input_is_not_its_own_output_through_a_folder(cli, capsys, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    assert cli.execute(["-o", str(tmp_path) + os.sep, str(cube)]) == 2
    assert "would be overwritten by its own output" in capsys.readouterr().err
    assert cube.read_text() == CUBE_OBJ


def test_a_blend_input_as_its_own_output_needs_save(cli, capsys, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Alpha")
    assert cli.execute(["-o", str(scene), str(scene)]) == 2
    assert "--save writes a .blend file back in place" in capsys.readouterr().err


@pytest.mark.parametrize("ext", ["obj", "glb"])
def test_a_process_killed_while_writing_leaves_the_old_file(tmp_path, ext):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / f"out.{ext}"
    out.write_text(OLD)
    # killed once the exporter has written (into its temporary file), before anything else
    run_in_child(f"""
        real_operator_for = cli._operator_for

        def operator_for(fmt, role):
            op = real_operator_for(fmt, role)
            if role != "export":
                return op

            def killed(*args, **kw):
                op(*args, **kw)
                os.kill(os.getpid(), signal.SIGKILL)
            killed.get_rna_type = op.get_rna_type
            return killed
        cli._operator_for = operator_for
        cli.execute(["-o", {str(out)!r}, {str(cube)!r}])
    """, expect_code=-signal.SIGKILL)
    assert out.read_text() == OLD
    # the next run writes the file and clears what the killed one left
    assert leftovers(tmp_path) != []
    run_in_child(f"""
        assert cli.execute(["-o", {str(out)!r}, {str(cube)!r}]) == 0
    """)
    assert out.read_bytes() != OLD.encode() and leftovers(tmp_path) == []


def test_a_stray_blend_save_file_is_removed(cli, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / "out.blend"
    stray = tmp_path / "out.blend@"
    stray.write_bytes(b"half a file left by a killed save")
    assert cli.execute(["-o", str(out), str(cube)]) == 0
    assert out.exists() and not stray.exists()


def test_an_exporter_error_is_one_short_line_and_exit_1(cli, capsys, tmp_path, monkeypatch):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / "out.glb"
    traceback = ("Error: Python: Traceback (most recent call last):\n"
                 + "  File \"exporter.py\", line 1, in write\n    f.write(data)\n" * 40
                 + "OSError: [Errno 28] No space left on device\nLocation: cli.py:1\n")

    def failing(*_args, **_kwargs):
        raise RuntimeError(traceback)
    failing.get_rna_type = bpy.ops.wm.obj_export.get_rna_type
    module = sys.modules["subdivision_shading.cli"]
    real = module._operator_for
    monkeypatch.setattr(module, "_operator_for",
                        lambda fmt, role: failing if role == "export" else real(fmt, role))
    assert cli.execute(["-o", str(out), str(cube)]) == 1
    last = error_lines(capsys.readouterr().err)[-1]
    assert last == (f"subdivision_shading: [1/1] {cube}: error: cannot write '{out}': "
                    f"OSError: [Errno 28] No space left on device")


# --- 3. literal names before patterns; what a pattern picks (8b) ---------------------

#: One quad: a file whose output (16 faces after two levels) is told apart from the cube's.
QUAD_OBJ = "o Quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"


def test_a_name_with_brackets_is_that_file_not_a_pattern(cli, capsys, tmp_path):
    literal = write_cube(tmp_path / "scan[1].obj")
    (tmp_path / "scan1.obj").write_text(QUAD_OBJ)
    out = tmp_path / "out"
    assert cli.execute(["-o", str(out), str(literal)]) == 0
    assert os.listdir(out) == ["scan[1].obj"] or sorted(os.listdir(out)) == [
        "scan[1].mtl", "scan[1].obj"]
    assert n_faces(out / "scan[1].obj") == 96
    assert f"[1/1] {literal}: 1 object, 6 -> 96 faces" in capsys.readouterr().err


def test_save_with_brackets_saves_that_file(cli, tmp_path):
    literal, other = tmp_path / "shot[1].blend", tmp_path / "shot1.blend"
    save_blend_with_cubes(other, "Other")
    bpy.ops.wm.read_homefile(use_empty=True)
    save_blend_with_cubes(literal, "Alpha")
    other_bytes = other.read_bytes()
    assert cli.execute(["--save", "--levels", "1", str(literal)]) == 0
    assert other.read_bytes() == other_bytes
    bpy.ops.wm.open_mainfile(filepath=str(literal))
    assert len(bpy.data.objects["Alpha"].data.polygons) == 24


def test_a_recursive_pattern_takes_only_mesh_and_blend_files(cli, capsys, tmp_path):
    assets = tmp_path / "assets"
    write_cube(assets / "a.obj")
    write_cube(assets / "sub" / "b.obj")
    for name in ("a.mtl", "tex.png", "sub/model.bin", "notes.txt"):
        (assets / name).write_bytes(b"not a mesh")
    (assets / "empty_folder").mkdir()
    out = tmp_path / "out"
    assert cli.execute(["-o", str(out), str(assets / "**")]) == 0
    assert sorted(name for name in os.listdir(out) if name.endswith(".obj")) == ["a.obj", "b.obj"]
    err = capsys.readouterr().err
    assert "error" not in err
    assert "left out 7 matches that are not a mesh or .blend file" in err
    assert "2 of 2 inputs written" in err


def test_a_pattern_matching_nothing_says_so_whatever_its_extension(cli, capsys, tmp_path):
    pattern = str(tmp_path / "*.nomatch")
    assert cli.execute(["-o", str(tmp_path / "out"), pattern]) == 1
    assert (f"subdivision_shading: [1/1] {pattern}: error: no file matches this pattern"
            in error_lines(capsys.readouterr().err))


# --- 4. every object written, whatever its visibility; true counts (8b) --------------

def save_scene_with_hidden_objects(path):
    """Five cubes: shown, hidden (the eye), disabled in viewports (the monitor),
    unselectable, and in a hidden collection."""
    save_blend_with_cubes(path, "Shown", "Hidden", "Off", "Locked", "Tucked")
    objects = bpy.data.objects
    objects["Hidden"].hide_set(True)
    objects["Off"].hide_viewport = True
    objects["Locked"].hide_select = True
    tucked = bpy.data.collections.new("Tucked away")
    bpy.context.scene.collection.children.link(tucked)
    for collection in list(objects["Tucked"].users_collection):
        collection.objects.unlink(objects["Tucked"])
    tucked.objects.link(objects["Tucked"])
    tucked.hide_viewport = True
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def test_hidden_and_unselectable_objects_are_written_to_obj(cli, capsys, tmp_path):
    scene = tmp_path / "scene.blend"
    save_scene_with_hidden_objects(scene)
    out = tmp_path / "out.obj"
    assert cli.execute(["-o", str(out), str(scene)]) == 0
    assert n_faces(out) == 5 * 96
    names = [line.split()[1] for line in out.read_text().splitlines() if line.startswith("o ")]
    assert sorted(names) == ["Hidden", "Locked", "Off", "Shown", "Tucked"]
    assert "5 objects, 30 -> 480 faces" in capsys.readouterr().err


def test_hidden_objects_are_written_to_ply(cli, tmp_path):
    scene = tmp_path / "scene.blend"
    save_scene_with_hidden_objects(scene)
    out = tmp_path / "out.ply"
    assert cli.execute(["-o", str(out), str(scene)]) == 0
    header = out.read_bytes().split(b"end_header")[0].decode()
    assert "element face 480" in header


def test_hidden_objects_are_written_to_glb(tmp_path):
    import json
    import struct
    scene, out = tmp_path / "scene.blend", tmp_path / "out.glb"
    save_scene_with_hidden_objects(scene)
    run_in_child(f"""
        assert cli.execute(["-o", {str(out)!r}, {str(scene)!r}]) == 0
    """)
    data = out.read_bytes()
    (length,) = struct.unpack("<I", data[12:16])
    document = json.loads(data[20:20 + length])
    assert sorted(node["name"] for node in document["nodes"]) == [
        "Hidden", "Locked", "Off", "Shown", "Tucked"]


def test_only_hidden_objects_still_replace_the_old_file(cli, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Hidden")
    bpy.data.objects["Hidden"].hide_set(True)
    bpy.ops.wm.save_as_mainfile(filepath=str(scene))
    out = tmp_path / "out.obj"
    out.write_text(OLD)
    assert cli.execute(["-o", str(out), str(scene)]) == 0
    assert n_faces(out) == 96


def test_visibility_is_as_it_was_after_writing(cli, tmp_path):
    scene = tmp_path / "scene.blend"
    save_scene_with_hidden_objects(scene)
    bpy.ops.wm.open_mainfile(filepath=str(scene))
    assert cli.execute(["-o", str(tmp_path / "out.obj")]) == 0
    objects = bpy.data.objects
    assert objects["Hidden"].hide_get() and objects["Off"].hide_viewport
    assert objects["Locked"].hide_select and bpy.data.collections["Tucked away"].hide_viewport


def test_the_summary_counts_the_faces_read_from_the_cage(cli, capsys, tmp_path):
    scene = tmp_path / "scene.blend"
    save_blend_with_cubes(scene, "Alpha")
    assert cli.execute(["--save", "--levels", "1", str(scene)]) == 0
    capsys.readouterr()
    assert cli.execute(["--save", "--levels", "2", str(scene)]) == 0
    err = capsys.readouterr().err
    assert "1 object (6 faces) read" in err and "1 object, 6 -> 96 faces" in err


def test_operator_warnings_reach_the_command_s_messages(cli, capsys, tmp_path):
    source = tmp_path / "loose.obj"
    source.write_text(CUBE_OBJ + "l 1 7\n")  # a loose edge: dropped, with a WARNING
    assert cli.execute(["-o", str(tmp_path / "out.obj"), str(source)]) == 0
    lines = command_lines(capsys.readouterr().err)
    assert any(line.endswith("warning: 'Cube': not carried over: 1 loose edge")
               for line in lines)
    assert ", 1 warning above, " in lines[-1]


def test_a_gltf_rig_s_bone_shape_is_neither_subdivided_nor_counted(tmp_path):
    rig, out = tmp_path / "rig.glb", tmp_path / "out.glb"
    result = run_in_child(f"""
        bpy.ops.mesh.primitive_cube_add()
        body = bpy.context.object
        body.name = "Body"
        bpy.ops.object.armature_add()
        armature = bpy.context.object
        body.parent = armature
        modifier = body.modifiers.new("rig", 'ARMATURE')
        modifier.object = armature
        group = body.vertex_groups.new(name="Bone")
        group.add(list(range(8)), 1.0, 'REPLACE')
        bpy.ops.export_scene.gltf(filepath={str(rig)!r}, export_format='GLB')
        assert cli.execute(["-o", {str(out)!r}, {str(rig)!r}]) == 0
        print("MESHES", sorted(o.name for o in bpy.data.objects if o.type == 'MESH'))
    """)
    assert "1 object, 12 -> 144 faces" in result.stderr  # glTF has triangles
    assert "MESHES ['Body']" in result.stdout


# --- 5. files saved in another mode --------------------------------------------------

@pytest.mark.parametrize("mode", ["EDIT", "SCULPT", "WEIGHT_PAINT", "VERTEX_PAINT"])
def test_a_blend_saved_in_another_mode_is_switched_to_object_mode(cli, capsys, tmp_path, mode):
    scene = tmp_path / "scene.blend"
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.object.mode_set(mode=mode)
    bpy.ops.wm.save_as_mainfile(filepath=str(scene))
    bpy.ops.wm.read_homefile(use_empty=True)
    out = tmp_path / "out.obj"
    assert cli.execute(["-o", str(out), str(scene)]) == 0
    assert n_faces(out) == 96
    assert "switched to Object Mode: 'Cube'" in capsys.readouterr().err


# --- 7. no code from the inputs -------------------------------------------------------

def test_a_blend_input_s_scripts_do_not_run_even_with_auto_run_on(cli, tmp_path):
    marker, scene = tmp_path / "ran.txt", tmp_path / "scene.blend"
    bpy.ops.mesh.primitive_cube_add()
    text = bpy.data.texts.new("startup.py")
    text.write(f"open({str(marker)!r}, 'w').write('ran')\n")
    text.use_module = True  # a registered script: runs on load when scripts may run
    bpy.ops.wm.save_as_mainfile(filepath=str(scene))
    bpy.ops.wm.read_homefile(use_empty=True)
    paths = bpy.context.preferences.filepaths
    before = paths.use_scripts_auto_execute
    paths.use_scripts_auto_execute = True
    try:
        assert cli.execute(["-o", str(tmp_path / "out.obj"), str(scene)]) == 0
    finally:
        paths.use_scripts_auto_execute = before
    assert not marker.exists()


# --- 2. an input that would crash Blender's importer --------------------------------

def huge_ply(path, binary=True):
    """A PLY whose header claims 2**31 - 1 vertices but holds one: Blender's importer
    tries to allocate them all and crashes the process (SIGSEGV)."""
    import struct
    fmt = "binary_little_endian" if binary else "ascii"
    header = (f"ply\nformat {fmt} 1.0\nelement vertex 2147483647\nproperty float x\n"
              "property float y\nproperty float z\nelement face 1\n"
              "property list uchar uint vertex_indices\nend_header\n").encode()
    body = (struct.pack("<3f", 0, 0, 0) + bytes([3]) + struct.pack("<3I", 0, 0, 0) if binary
            else b"0 0 0\n3 0 0 0\n")
    path.write_bytes(header + body)
    return path


@pytest.mark.parametrize("binary", [True, False], ids=["binary", "ascii"])
def test_a_ply_header_claiming_too_much_fails_only_that_input(tmp_path, binary):
    (tmp_path / "in").mkdir()
    bad = huge_ply(tmp_path / "in" / "huge.ply", binary)
    good = write_cube(tmp_path / "in" / "good.obj")
    out = tmp_path / "out"
    result = run_in_child(f"""
        print("EXIT", cli.execute(["-o", {str(out)!r}, {str(bad)!r}, {str(good)!r}]))
    """)
    assert "EXIT 1" in result.stdout
    assert n_faces(out / "good.obj") == 96
    lines = command_lines(result.stderr)
    assert any(line.startswith(f"subdivision_shading: [1/2] {bad}: error: not read: the "
                               f"header claims 2,147,483,647 vertex") for line in lines)


@pytest.mark.parametrize("ascii_format", [False, True], ids=["binary", "ascii"])
def test_a_ply_blender_wrote_passes_the_header_check(cli, tmp_path, ascii_format):
    from subdivision_shading import cli_options
    bpy.ops.mesh.primitive_monkey_add()
    path = tmp_path / "monkey.ply"
    bpy.ops.wm.ply_export(filepath=str(path), ascii_format=ascii_format)
    assert cli_options.ply_problem(str(path)) is None
    out = tmp_path / "out.obj"
    assert cli.execute(["--levels", "1", "-o", str(out), str(path)]) == 0
    assert n_faces(out) == 1968  # Catmull-Clark: one quad per corner of the 500 faces


# --- 6. the face limit on the command line ------------------------------------------

def test_max_faces_sets_the_limit_of_the_command(cli, capsys, tmp_path):
    cube = write_cube(tmp_path / "cube.obj")
    out = tmp_path / "out.obj"
    assert cli.execute(["--max-faces", "1000", "--levels", "4", "-o", str(out), str(cube)]) == 1
    last = error_lines(capsys.readouterr().err)[-1]
    assert "about 1,536 faces at 4 levels" in last and "the limit is 1,000 faces" in last
    assert not out.exists()
    assert cli.execute(["--max-faces", "2000", "--levels", "4", "-o", str(out), str(cube)]) == 0
    assert n_faces(out) == 1536


def test_max_faces_applies_to_that_command_only(cli, tmp_path):
    from subdivision_shading import run
    cube = write_cube(tmp_path / "cube.obj")
    cli.execute(["--max-faces", "1000", "-o", str(tmp_path / "out.obj"), str(cube)])
    assert run.MAX_FACES_OVERRIDE is None


def test_max_faces_must_be_a_positive_integer(cli, capsys):
    assert cli.execute(["--max-faces", "0", "-o", "x.obj", "x.obj"]) == 2
    assert "--max-faces: must be at least 1" in capsys.readouterr().err
