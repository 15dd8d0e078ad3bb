"""A deforming result rendered by a real Blender binary that does not have the extension.

    bash ../shared/tools/debian-blender [-s sid] run \\
        blender -b --factory-startup --python tools/check_deform_render.py -- OUT_DIR

Step 1 (this process, the extension imported from the checkout): a cylinder
with a two-bone armature whose upper bone is keyframed 0 -> 90 degrees over
frames 1-3, given the deforming result (``deform_mode='FOLLOW'``); for every
frame the ideal corner normals (the static run on a copy of the deformed
cage) are saved; the file is saved with Cycles (CPU, 4 samples), 96 x 96, frames 1-3.

Step 2 (a new ``blender -b FILE -a`` and a ``--python-expr`` check, both
with ``--factory-startup`` and no extension): the animation is rendered
(three different images must appear), and each frame's evaluated corner
normals are compared with the ideal (median <= 0.1 deg on 4.5+, <= 3 deg on
4.2 - 4.4).  Prints one line per frame and ``DEFORM RENDER OK``
or exits 1.
"""

import math
import os
import subprocess
import sys
import tempfile

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "docs"))
import _rig  # noqa: E402  (the rigged cylinder and its ideal)

FRAMES = (1, 2, 3)

CHECK = """
import sys, bpy, numpy as np
ideal = np.load(sys.argv[-1])
obj = bpy.data.objects["Cylinder"]
for i, frame in enumerate({frames}):
    bpy.context.scene.frame_set(frame)
    mesh = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    n = np.empty(len(mesh.loops) * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", n)
    n = n.reshape(-1, 3)
    cos = np.sum(n * ideal[i], axis=1) / np.linalg.norm(n, axis=1) / np.linalg.norm(ideal[i], axis=1)
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    print("FRAME", frame, "median", float(np.median(angle)), "p99", float(np.percentile(angle, 99)))
"""


def make(out):
    folder = tempfile.mkdtemp(prefix="subdivision_shading_render_")
    os.symlink(ROOT, os.path.join(folder, "subdivision_shading"))
    sys.path.insert(0, folder)
    import subdivision_shading
    from subdivision_shading import deform
    bpy.ops.wm.read_factory_settings(use_empty=True)
    subdivision_shading.register()
    obj = _rig.add_rigged_cylinder(keyframes=dict(zip(FRAMES, (0.0, 45.0, 90.0))))
    bpy.ops.object.subdivision_shading(levels=2, deform_mode='FOLLOW')
    assert deform.modifier_of(obj) is not None
    ideals = []
    for frame in FRAMES:
        bpy.context.scene.frame_set(frame)
        ideals.append(_rig.ideal(obj, levels=2)[1])  # corner normals
    np.save(os.path.join(out, "ideal.npy"), np.array(ideals))
    scene = bpy.context.scene
    scene.render.engine = 'CYCLES'  # on the CPU: a render farm's node may have no GPU
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False  # Debian's build has no OpenImageDenoise
    scene.cycles.device = 'CPU'
    scene.render.resolution_x = scene.render.resolution_y = 96
    scene.frame_start, scene.frame_end = FRAMES[0], FRAMES[-1]
    scene.render.filepath = os.path.join(out, "frame_")
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (10, -3, 3)
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.location = (0, -1, 2)
    track = camera.constraints.new('TRACK_TO')
    track.target, track.track_axis, track.up_axis = target, 'TRACK_NEGATIVE_Z', 'UP_Y'
    scene.camera = camera
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    scene.collection.objects.link(sun)
    sun.rotation_euler = (math.radians(40), 0, math.radians(30))
    scene.world = bpy.data.worlds.new("World")
    scene.world.color = (0.05, 0.05, 0.05)
    path = os.path.join(out, "farm.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def main(out):
    os.makedirs(out, exist_ok=True)
    path = make(out)
    blender = bpy.app.binary_path
    render = subprocess.run([blender, "-b", "--factory-startup", path, "-a"],
                            capture_output=True, text=True)
    images = sorted(f for f in os.listdir(out) if f.startswith("frame_"))
    check = subprocess.run([blender, "-b", "--factory-startup", path, "--python-expr",
                            CHECK.format(frames=FRAMES), "--", os.path.join(out, "ideal.npy")],
                           capture_output=True, text=True)
    lines = [line for line in check.stdout.splitlines() if line.startswith("FRAME")]
    print(f"Blender {bpy.app.version_string}: rendered {images} (exit {render.returncode})")
    for line in lines:
        print(line)
    limit = 0.1 if bpy.app.version >= (4, 5, 0) else 3.0  # median, degrees
    pictures = {open(os.path.join(out, f), "rb").read() for f in images}
    ok = (render.returncode == 0 and len(images) == len(FRAMES) and len(lines) == len(FRAMES)
          and len(pictures) == len(FRAMES)  # the pose changes every frame
          and all(float(line.split()[3]) <= limit for line in lines))
    print("DEFORM RENDER OK" if ok else "DEFORM RENDER FAILED")
    if not ok:
        print(render.stderr[-2000:], check.stderr[-2000:])
    sys.stdout.flush()
    os._exit(0 if ok else 1)  # bpy 4.2 and some builds crash at exit after add-on classes


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else tempfile.mkdtemp())
