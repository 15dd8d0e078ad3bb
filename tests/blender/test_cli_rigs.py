"""The command keeps rigs: a skinned, animated character through the command.

A tube of 32 quads skinned to a two-bone armature (vertex groups ``Lower`` and
``Upper``, an Armature modifier, parented to the armature), the armature under
an empty, and an action bending the upper bone (rig_scene.py, which the real
binary's check tests/binary/verify_cli.py uses too) is built with bpy, written with
Blender's exporters (.glb, .fbx, .blend), run through the command (defaults:
Catmull-Clark, 2 levels, Static) and the output read back in a fresh scene.
What is read back is summarised once per format (``rig_scene.read_back``, in a child
process like test_cli's glTF tests: bpy 4.2 crashes at exit once the glTF
exporter has been imported); each test checks one thing of a summary.
"""

import json

import bpy  # before numpy

import pytest

from rig_scene import (BONES, CAGE_FACES, CC2_FACES_PER_CORNER, FRAMES, GLTF, build_rig,
                       read_back, write_rig)
from test_cli import error_lines, n_faces, run_in_child


# --- one run per format ------------------------------------------------------------------

def convert(tmp_path, ext, *options):
    """Write the rig as ``rig<ext>``, run the command on it into ``out<ext>`` and read
    both back (in a child process).  Returns (input summary, output summary, stderr)."""
    source, out = tmp_path / f"rig{ext}", tmp_path / f"out{ext}"
    result = run_in_child(f"""
        import json
        from rig_scene import read_back, write_rig
        write_rig({str(source)!r})
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        code = cli.execute([*{list(options)!r}, "-o", {str(out)!r}, {str(source)!r}])
        assert code == 0, code
        faces_after_run = len(bpy.data.objects["Body"].data.polygons)
        summaries = dict(input=read_back({str(source)!r}), output=read_back({str(out)!r}))
        summaries["faces_after_run"] = faces_after_run
        with open({str(tmp_path / "summary.json")!r}, "w") as f:
            json.dump(summaries, f)
    """)
    summaries = json.loads((tmp_path / "summary.json").read_text())
    return summaries, result.stderr


FORMATS = (".glb", ".gltf", ".fbx", ".blend")


@pytest.fixture(scope="module", params=FORMATS)
def converted(request, tmp_path_factory):
    """(format, summaries, stderr) of the rig through the command, once per format."""
    ext = request.param
    summaries, stderr = convert(tmp_path_factory.mktemp(ext[1:]), ext)
    return ext, summaries, stderr


def output_of(converted):
    return converted[1]["output"]


# --- what the output keeps ----------------------------------------------------------------

def test_the_input_has_the_rig(converted):
    # the exporters' own round trip keeps it: what the command's output is held to
    summary = converted[1]["input"]
    assert (summary["armatures"], summary["action"], summary["parent"]) == (1, True, "Rig")


def test_output_has_the_subdivided_face_count(converted):
    ext, summaries, _ = converted
    corners = 3 * 2 * CAGE_FACES if ext in GLTF else 4 * CAGE_FACES  # glTF: triangles
    faces = CC2_FACES_PER_CORNER * corners
    assert summaries["faces_after_run"] == faces
    assert output_of(converted)["faces"] == (2 * faces if ext in GLTF else faces)


def test_output_has_one_armature(converted):
    assert output_of(converted)["armatures"] == 1


def test_output_has_the_bones(converted):
    assert output_of(converted)["bones"] == sorted(name for name, _, _ in BONES)


def test_output_mesh_is_parented_to_the_armature(converted):
    assert output_of(converted)["parent"] == "Rig"


def test_output_armature_keeps_its_empty_parent(converted):
    assert output_of(converted)["rig_parent"] == "Character"


def test_output_mesh_has_an_armature_modifier_on_the_rig(converted):
    assert ('ARMATURE', "Rig") in [tuple(m) for m in output_of(converted)["modifiers"]]


def test_output_has_both_vertex_groups_with_weights(converted):
    groups = output_of(converted)["groups"]
    assert sorted(groups) == sorted(name for name, _, _ in BONES)
    assert all(count > 0 for count in groups.values()), groups


def test_output_weights_sum_to_one(converted):
    # the stencils are affine: weights summing to 1 on the cage sum to 1 after
    assert output_of(converted)["worst_weight_sum"] < 1e-3


def test_output_keeps_the_shape_keys_with_the_skin(converted):
    assert output_of(converted)["shape_keys"] == ["Basis", "Bulge"]


def test_output_has_an_action_with_keyframes_over_the_animation(converted):
    ext, summaries, _ = converted
    summary, source = summaries["output"], summaries["input"]
    assert summary["action"]
    assert summary["keyframes"] >= 2
    assert summary["frame_range"] == pytest.approx(source["frame_range"], abs=0.5)


def test_output_action_bends_the_subdivided_mesh(converted):
    # the top of the tube swings by about 2 sin(BEND / 2) = 1.13 about the joint
    assert output_of(converted)["moved_by_action"] > 0.8


def test_output_posed_armature_moves_the_subdivided_mesh(converted):
    assert output_of(converted)["moved_by_pose"] > 0.8


def test_command_notes_the_armature_written_with_the_mesh(converted):
    ext, _, stderr = converted
    notes = [line for line in error_lines(stderr) if "note: written with" in line]
    if ext == ".blend":
        assert notes == []  # the whole file is written: nothing to add
    else:
        assert len(notes) == 1
        assert "armature 'Rig' (2 bones)" in notes[0] and "empty 'Character'" in notes[0]


# --- formats without rigs, and the deform mode ---------------------------------------------

@pytest.fixture
def cli(clean_scene):
    from subdivision_shading import cli as module
    return module


@pytest.mark.parametrize("ext", [".obj", ".ply", ".stl"])
def test_mesh_formats_get_only_the_subdivided_mesh(cli, tmp_path, ext):
    source, out = tmp_path / "rig.blend", tmp_path / f"out{ext}"
    write_rig(source)
    assert cli.execute(["-q", "-o", str(out), str(source)]) == 0
    faces = CC2_FACES_PER_CORNER * 4 * CAGE_FACES
    if ext == ".obj":
        assert n_faces(out) == faces
    elif ext == ".ply":
        header = out.read_bytes().split(b"end_header")[0].decode()
        assert f"element face {faces}" in header
    else:
        assert int.from_bytes(out.read_bytes()[80:84], "little") == 2 * faces


@pytest.mark.parametrize("mode", ["FOLLOW", "AUTO"])
def test_following_the_deformation_into_gltf_or_fbx_is_a_usage_error(cli, capsys, tmp_path,
                                                                     mode):
    source = tmp_path / "rig.blend"
    write_rig(source)
    for ext in (".glb", ".gltf", ".fbx"):
        out = tmp_path / f"out{ext}"
        assert cli.execute(["--deform-mode", mode, "-o", str(out), str(source)]) == 2
        assert "leave --deform-mode out" in capsys.readouterr().err
        assert not out.exists()


def test_following_the_deformation_into_a_blend_keeps_the_rig(cli, tmp_path):
    source, out = tmp_path / "rig.blend", tmp_path / "out.blend"
    write_rig(source)
    assert cli.execute(["-q", "--deform-mode", "FOLLOW", "-o", str(out), str(source)]) == 0
    bpy.ops.wm.open_mainfile(filepath=str(out))
    body = bpy.data.objects["Body"]
    assert (body.parent.name, body.modifiers[0].type) == ("Rig", 'ARMATURE')


# --- a rig the exporters would not see --------------------------------------------------

def save_rig_with(path, change):
    """Save the rig as a .blend after ``change(rig)`` (hide it, exclude its collection ...)."""
    _, rig = build_rig()
    change(rig)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def exclude_in_collection(rig):
    collection = bpy.data.collections.new("Rigs")
    bpy.context.scene.collection.children.link(collection)
    for obj in (rig, rig.parent):
        collection.objects.link(obj)
        bpy.context.scene.collection.objects.unlink(obj)
    bpy.context.view_layer.layer_collection.children["Rigs"].exclude = True


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # Blender's FBX add-on with numpy 2.5
def test_a_hidden_armature_is_written(cli, tmp_path):
    source, out = tmp_path / "rig.blend", tmp_path / "out.fbx"
    save_rig_with(source, lambda rig: rig.hide_set(True))
    assert cli.execute(["-q", "-o", str(out), str(source)]) == 0
    assert read_back(out)["bones"] == sorted(name for name, _, _ in BONES)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_an_armature_outside_the_view_layer_is_left_out_with_a_note(cli, capsys, tmp_path):
    source, out = tmp_path / "rig.blend", tmp_path / "out.fbx"
    save_rig_with(source, exclude_in_collection)
    assert cli.execute(["-o", str(out), str(source)]) == 0
    assert "not in the view layer 'ViewLayer', so not written: 'Rig'" in capsys.readouterr().err
    assert read_back(out)["armatures"] == 0


# --- what is written with the meshes (cli.rig_of) ----------------------------------------

def test_two_meshes_on_one_armature_take_it_once(cli):
    body, rig = build_rig()
    other = body.copy()
    bpy.context.scene.collection.objects.link(other)
    assert [obj.name for obj in cli.rig_of([body, other])] == ["Rig", "Character"]


def test_a_mesh_parent_is_not_taken_with_its_child(cli):
    body, _ = build_rig()
    child = bpy.data.objects.new("Child", body.data.copy())
    bpy.context.scene.collection.objects.link(child)
    child.parent = body
    assert cli.rig_of([child]) == []


def test_an_armature_modifier_without_an_object_takes_nothing(cli):
    body, rig = build_rig()
    body.parent = None
    body.modifiers[0].object = None
    assert cli.rig_of([body]) == []


def test_obj_gets_the_mesh_posed_at_the_current_frame(cli, tmp_path):
    from objfile import read_obj
    source, out = tmp_path / "rig.blend", tmp_path / "out.obj"
    save_rig_with(source, lambda rig: bpy.context.scene.frame_set(FRAMES[1]))
    assert cli.execute(["-q", "-o", str(out), str(source)]) == 0
    top = read_obj(str(out))[0][:, 1].max()  # OBJ is Y-up: Blender's z
    # straight, the top ring stays at z = 2; bent by BEND at the joint (z = 1) it comes
    # down to 1 + cos(BEND) + RADIUS sin(BEND) = 1.64
    assert top < 1.8
