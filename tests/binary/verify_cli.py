"""Check the files the README's headless examples wrote (tools/test_blender.sh).

    blender -b --python tests/binary/verify_cli.py -- CLIDIR     (add-on enabled: it reads the cages)

CLIDIR holds one folder per example (the harness ran each command there, as
written in README.md):

  ex_obj     -o out/spot.obj spot.obj                          (Catmull-Clark, levels 2)
  ex_glb     --scheme LOOP --normal-level 1 --format glb -o out/ 'meshes/*.obj'
  ex_save    scene.blend --objects Body,Head --save
  ex_shaded  --blend-factor -0.5 -o shaded.blend scene.blend
  ex_batch   --levels 2 --normal-level 1 -o out/ 'meshes/**/*.obj' 'scans/*.ply'
  ex_pyexpr  the --python-expr recipe (cli.execute, LOOP, every meshes/**.obj)
  ex_loop    the one-process-per-file loop (-q -o out/)
  ex_recipe  the operator recipe: scene.blend -> scene_shaded.blend
  ex_error   one good input and a broken one: the good one written
  ex_rig     made here: the skinned, animated tube of tests/blender/rig_scene.py written
             as .glb, .fbx and .blend, each run through `blender -b -c subdivision_shading`
             (this binary, the same user resources) and read back: armature, bones,
             vertex groups, shape keys, Armature modifier, parent, action, and the skin
             moving it

Face counts are exact: Catmull-Clark at level 2 gives 4 quads per input corner,
Loop at level 2 gives 16 triangles per triangle of the input (an n-gon is n - 2
triangles).  Prints RESULT<TAB>PASS|FAIL<TAB>name<TAB>detail lines.
"""

import glob
import json
import os
import struct
import subprocess
import sys

import bpy

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "blender"))
import rig_scene  # noqa: E402  (bpy and numpy only)

CLI = sys.argv[sys.argv.index("--") + 1]
VERSION = bpy.app.version_string
failed = 0


def result(ok, name, detail=""):
    global failed
    failed += not ok
    detail = str(detail).replace("\t", " ").replace("\n", " ")[:400]
    print(f"RESULT\t{'PASS' if ok else 'FAIL'}\t{VERSION} {name}\t{detail}", flush=True)


def p(*parts):
    return os.path.join(CLI, *parts)


def obj_stats(path):
    """faces, corners, triangles (sum of n - 2), vn lines of an OBJ file."""
    faces = corners = tris = normals = 0
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("f "):
                n = len(line.split()) - 1
                faces += 1
                corners += n
                tris += n - 2
            elif line.startswith("vn "):
                normals += 1
    return {"faces": faces, "corners": corners, "tris": tris, "normals": normals}


def ply_faces(path):
    with open(path, "rb") as f:
        header = f.read(4096).split(b"end_header")[0].decode("ascii", "replace")
    for line in header.splitlines():
        if line.startswith("element face"):
            return int(line.split()[2])
    return None


def glb_stats(path):
    """triangles and whether every primitive has NORMAL, from a .glb's JSON chunk."""
    with open(path, "rb") as f:
        data = f.read()
    magic, _version, _length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        return {"magic": magic.decode("latin-1")}
    chunk_length, chunk_type = struct.unpack_from("<II", data, 12)
    gltf = json.loads(data[20:20 + chunk_length])
    tris = 0
    all_normals = True
    for mesh in gltf.get("meshes", []):
        for prim in mesh["primitives"]:
            tris += gltf["accessors"][prim["indices"]]["count"] // 3
            all_normals &= "NORMAL" in prim["attributes"]
    return {"magic": "glTF", "tris": tris, "normals": all_normals}


def exists(path, name):
    ok = os.path.isfile(path)
    result(ok, f"{name}: {os.path.relpath(path, CLI)} written", path)
    return ok


# --- ex_obj: one file, same format out ---------------------------------------------
src = obj_stats(p("ex_obj", "spot.obj"))
if exists(p("ex_obj", "out", "spot.obj"), "obj example"):
    out = obj_stats(p("ex_obj", "out", "spot.obj"))
    result(out["faces"] == 4 * src["corners"],
           "obj example: Catmull-Clark level 2 face count (4 per input corner)",
           f"{src['faces']} faces, {src['corners']} corners -> {out['faces']} faces")
    result(out["normals"] > 0, "obj example: custom normals written (vn lines)", out["normals"])
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.obj_import(filepath=p("ex_obj", "out", "spot.obj"))
    meshes = [ob for ob in bpy.data.objects if ob.type == 'MESH']
    result(len(meshes) == 1 and meshes[0].data.has_custom_normals
           and len(meshes[0].data.polygons) == out["faces"],
           "obj example: re-imported with custom normals",
           [(ob.name, len(ob.data.polygons), ob.data.has_custom_normals) for ob in meshes])

# --- ex_glb: several files into a folder, as .glb ---------------------------------
for path in sorted(glob.glob(p("ex_glb", "meshes", "*.obj"))):
    stem = os.path.splitext(os.path.basename(path))[0]
    target = p("ex_glb", "out", stem + ".glb")
    if exists(target, "glb example"):
        s, g = obj_stats(path), glb_stats(target)
        result(g.get("tris") == 16 * s["tris"] and g.get("normals"),
               f"glb example: {stem}.glb has 16x the input triangles (Loop level 2) and NORMAL",
               f"input {s['tris']} triangles -> {g}")

# --- ex_save / ex_shaded / ex_recipe: .blend files ----------------------------------
with open(p("summary.json")) as f:
    SCENE = json.load(f)["scene_corners"]
CC2 = {name: 4 * corners for name, corners in SCENE.items()}  # Catmull-Clark level 2


def blend_state(path):
    bpy.ops.wm.open_mainfile(filepath=path)
    state = {}
    for ob in bpy.data.objects:
        if ob.type != 'MESH':
            continue
        props = ob.subdivision_shading if hasattr(ob, "subdivision_shading") else None
        cage = getattr(props, "cage", None) if props else None
        state[ob.name] = {
            "faces": len(ob.data.polygons),
            "custom_normals": bool(ob.data.has_custom_normals),
            "cage": cage.name if cage else None,
            "cage_faces": len(cage.polygons) if cage else None,
            "blend_factor": round(props.blend_factor, 6) if props else None,
        }
    return state


def check_blend(path, name, subdivided, untouched=(), blend_factor=None, cages=True):
    if not exists(path, name):
        return
    state = blend_state(path)
    for obj in subdivided:
        s = state.get(obj, {})
        ok = s.get("faces") == CC2[obj] and s.get("custom_normals")
        if cages:
            ok = ok and s.get("cage_faces") == SCENE_FACES[obj]
        if blend_factor is not None:
            ok = ok and s.get("blend_factor") == blend_factor
        result(ok, f"{name}: {obj} subdivided ({SCENE_FACES[obj]} -> {CC2[obj]} faces)"
               + (", cage kept" if cages else "")
               + (f", blend_factor {blend_factor} stored" if blend_factor is not None else ""), s)
    for obj in untouched:
        s = state.get(obj, {})
        result(s.get("faces") == SCENE_FACES[obj] and not s.get("cage"),
               f"{name}: {obj} left as it was", s)


with open(p("summary.json")) as f:
    SCENE_FACES = json.load(f)["scene_faces"]
check_blend(p("ex_save", "scene.blend"), "--save example", ["Body", "Head"], ["Other"])
check_blend(p("ex_shaded", "shaded.blend"), "-o shaded.blend example",
            ["Body", "Head", "Other"], blend_factor=-0.5)
check_blend(p("ex_shaded", "scene.blend"), "-o shaded.blend example: input",
            [], ["Body", "Head", "Other"])
check_blend(p("ex_recipe", "scene_shaded.blend"), "operator recipe", ["Body", "Head", "Other"])
check_blend(p("ex_recipe", "scene.blend"), "operator recipe: input", [], ["Body", "Head", "Other"])

# --- ex_batch, ex_pyexpr, ex_loop: folders of OBJ (and PLY) ---------------------------
def check_obj_folder(folder, name, per_corner=None, per_tri=None, recursive=True):
    pattern = p(folder, "meshes", "**", "*.obj") if recursive else p(folder, "meshes", "*.obj")
    for path in sorted(glob.glob(pattern, recursive=recursive)):
        target = p(folder, "out", os.path.basename(path))
        if exists(target, name):
            s, o = obj_stats(path), obj_stats(target)
            want = per_corner * s["corners"] if per_corner else per_tri * s["tris"]
            result(o["faces"] == want and o["normals"] > 0,
                   f"{name}: {os.path.basename(path)} face count and normals",
                   f"{s['faces']} -> {o['faces']} faces (want {want}), {o['normals']} vn")


check_obj_folder("ex_batch", "batch recipe", per_corner=4)
if exists(p("ex_batch", "out", "cube.ply"), "batch recipe"):
    faces = ply_faces(p("ex_batch", "out", "cube.ply"))
    result(faces == 96, "batch recipe: cube.ply 6 -> 96 faces", faces)
check_obj_folder("ex_pyexpr", "--python-expr recipe", per_tri=16)
check_obj_folder("ex_loop", "per-file loop", per_corner=4, recursive=False)

# --- ex_error: the good input is written despite the bad one --------------------------
if exists(p("ex_error", "out", "spot.obj"), "exit-code-1 example: good input"):
    s, o = obj_stats(p("ex_error", "spot.obj")), obj_stats(p("ex_error", "out", "spot.obj"))
    result(o["faces"] == 4 * s["corners"], "exit-code-1 example: good input complete", o)
result(not os.path.exists(p("ex_error", "out", "broken.obj")),
       "exit-code-1 example: nothing written for the broken input")
result(not glob.glob(p("ex_error", "usage_out", "*")),
       "exit-code-2 examples: nothing written", glob.glob(p("ex_error", "usage_out", "*")))

# --- ex_rig: the command keeps rigs (glTF, FBX, .blend) --------------------------------
os.makedirs(p("ex_rig"), exist_ok=True)
RIG_BONES = sorted(name for name, _, _ in rig_scene.BONES)
for ext in (".glb", ".fbx", ".blend"):
    source, target = p("ex_rig", "rig" + ext), p("ex_rig", "out" + ext)
    bpy.ops.wm.read_homefile(use_empty=True)
    rig_scene.write_rig(source)
    proc = subprocess.run([bpy.app.binary_path, "-b", "-c", "subdivision_shading", "-q",
                          "-o", target, source], capture_output=True, text=True, timeout=600)
    name = f"rig {ext}"
    result(proc.returncode == 0 and os.path.isfile(target),
           f"{name}: `-c subdivision_shading -o out{ext} rig{ext}` exit 0, written",
           f"exit {proc.returncode}: {proc.stderr[-300:]}")
    if proc.returncode != 0 or not os.path.isfile(target):
        continue
    try:
        got = rig_scene.read_back(target)
    except Exception as error:  # a failed read is a failed check, not a stop
        result(False, f"{name}: read back", f"{type(error).__name__}: {error}")
        continue
    corners = 4 * rig_scene.CAGE_FACES if ext != ".glb" else 6 * rig_scene.CAGE_FACES
    faces = rig_scene.CC2_FACES_PER_CORNER * corners * (2 if ext == ".glb" else 1)
    result(got["faces"] == faces, f"{name}: the subdivided mesh ({faces} faces)", got["faces"])
    result(got["armatures"] == 1 and got["bones"] == RIG_BONES,
           f"{name}: one armature with the bones {RIG_BONES}", (got["armatures"], got["bones"]))
    result(sorted(got["groups"]) == RIG_BONES and min(got["groups"].values(), default=0) > 0
           and got["worst_weight_sum"] < 1e-3,
           f"{name}: vertex groups with weights (summing to 1)",
           (got["groups"], got["worst_weight_sum"]))
    result(got["parent"] == "Rig" and ["ARMATURE", "Rig"] in [list(m) for m in got["modifiers"]]
           and got["rig_parent"] == "Character",
           f"{name}: parented and skinned to Rig, under the empty Character",
           (got["parent"], got["modifiers"], got["rig_parent"]))
    result(got["shape_keys"] == ["Basis", "Bulge"], f"{name}: the shape keys kept with the skin",
           got["shape_keys"])
    result(got["action"] and got["keyframes"] >= 2 and got["moved_by_action"] > 0.8,
           f"{name}: an action whose keyframes bend the subdivided mesh",
           (got["keyframes"], got["frame_range"], got["moved_by_action"]))
    result(got["moved_by_pose"] > 0.8, f"{name}: posing the armature moves the subdivided mesh",
           got["moved_by_pose"])

sys.stdout.flush()
sys.exit(1 if failed else 0)
