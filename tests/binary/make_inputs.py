"""Make the inputs of the README's headless examples in a work folder.

    blender -b --factory-startup --python tests/binary/make_inputs.py -- WORKDIR

WORKDIR gets (besides the OBJ files the harness copies there):
  scene.blend        objects Body (Suzanne, 500 faces), Head (cube, 6 faces),
                     Other (cylinder, 8 vertices: 10 faces); used by the
                     `--objects Body,Head --save` example, `-o shaded.blend` and
                     the batch recipe
  scene_save.blend   the same scene (the `--save` example writes this one in place)
  scans/cube.ply     an ASCII PLY cube, for the recipe `'meshes/**/*.obj' 'scans/*.ply'`
  summary.json       face and corner counts of the scene, for verify_cli.py
"""

import json
import os
import sys

import bpy

work = sys.argv[sys.argv.index("--") + 1]

bpy.ops.wm.read_homefile(use_empty=True)
bpy.ops.mesh.primitive_monkey_add()
bpy.context.active_object.name = "Body"
bpy.ops.mesh.primitive_cube_add(location=(3, 0, 0))
bpy.context.active_object.name = "Head"
bpy.ops.mesh.primitive_cylinder_add(vertices=8, location=(-3, 0, 0))
bpy.context.active_object.name = "Other"
faces = {ob.name: len(ob.data.polygons) for ob in bpy.data.objects}
corners = {ob.name: len(ob.data.loops) for ob in bpy.data.objects}
for name in ("scene.blend", "scene_save.blend"):
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(work, name), copy=True)

os.makedirs(os.path.join(work, "scans"), exist_ok=True)
verts = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
with open(os.path.join(work, "scans", "cube.ply"), "w") as ply:
    ply.write("ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
              "property float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n")
    ply.writelines(f"{x} {y} {z}\n" for x, y, z in verts)
    ply.writelines("4 " + " ".join(map(str, q)) + "\n" for q in quads)

with open(os.path.join(work, "summary.json"), "w") as out:
    json.dump({"scene_faces": faces, "scene_corners": corners}, out)
print("make_inputs:", faces)
