"""Per-frame cost of a deforming object: our Geometry Nodes result against Blender's own
Armature -> Subdivision Surface stack on the same cage.

Runs in the bpy module (``.venv/bin/python benchmarks/bench_deform.py``, or
``.venv-42/bin/python`` for 4.2) and in Blender
(``blender -b --factory-startup --python benchmarks/bench_deform.py --``).

Cases: a rigged cylinder (a two-bone armature, the upper bone bending) and a
rigged character-sized cage (Suzanne subdivided three times, 31.5k faces, the
same rig), both at Catmull-Clark level 2 (the add-on's defaults; the limit
surface where the engine has it, as the modifier's default).  Each frame the
bone turns and the depsgraph is evaluated; the evaluated mesh's positions
and corner normals are then read, which makes Blender's modifier subdivide
(it defers the work until the mesh is used, as drawing or rendering does).
Ours and Blender's are two objects on the same cage, shown one at a time,
measured in alternating rounds; the table gives the median per frame and
the ratio ours / Blender's, and the one-time cost of our Apply.  Wall clock and
this process's CPU time (all threads) are both given: on a busy machine the CPU
time is the steadier of the two.  Blender's modifier here runs on the CPU, as
in renders and in a viewport without GPU subdivision; with GPU subdivision the
viewport's last Subdivision Surface modifier is cheaper still.
"""

import argparse
import math
import os
import statistics
import sys
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "docs"))
sys.path.insert(0, HERE)
import _rig  # noqa: E402  (the rig tests' cylinder and selection)
from _rig import select_only  # noqa: E402
from bench_blender import import_addon  # noqa: E402  (this checkout, registered)


def cylinder_mesh():
    """The rig tests' capped cylinder (docs/_rig.py), finer: 32 segments, 24 rings."""
    return _rig.cylinder_mesh("Cylinder", segments=32, rings=24)


def character_mesh():
    """Suzanne subdivided three times (31.5k quads): a character-sized cage."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.object
    modifier = obj.modifiers.new("Subdivide", 'SUBSURF')
    modifier.levels = 3
    bpy.ops.object.modifier_apply(modifier=modifier.name)
    mesh = obj.data
    bpy.data.objects.remove(obj)
    mesh.name = "Character"
    return mesh


def rig_for(mesh):
    """A two-bone armature along the mesh's z extent."""
    z = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", z)
    z = z.reshape(-1, 3)[:, 2]
    bottom, top = float(z.min()), float(z.max())
    middle = (bottom + top) / 2
    armature = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", armature)
    bpy.context.collection.objects.link(rig)
    select_only(rig)
    bpy.ops.object.mode_set(mode='EDIT')
    lower = armature.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, bottom), (0, 0, middle)
    upper = armature.edit_bones.new("upper")
    upper.head, upper.tail = (0, 0, middle), (0, 0, top)
    upper.parent, upper.use_connect = lower, True
    bpy.ops.object.mode_set(mode='OBJECT')
    rig.pose.bones["upper"].rotation_mode = 'XYZ'
    share = np.clip((z - middle) / (0.3 * (top - bottom)) + 0.5, 0, 1)
    return rig, share


def rigged_object(name, mesh, rig, share):
    obj = bpy.data.objects.new(name, mesh.copy())
    bpy.context.collection.objects.link(obj)
    below, above = obj.vertex_groups.new(name="lower"), obj.vertex_groups.new(name="upper")
    for index in np.flatnonzero(share < 1):
        below.add([int(index)], float(1 - share[index]), 'REPLACE')
    for index in np.flatnonzero(share > 0):
        above.add([int(index)], float(share[index]), 'REPLACE')
    obj.modifiers.new("Armature", 'ARMATURE').object = rig
    return obj


def frame_cost(obj, rig, frames, start):
    """Seconds per frame (wall clock and this process's CPU time, all threads): turn the
    bone, evaluate, read positions and normals."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    bone = rig.pose.bones["upper"]
    times, cpu = [], []
    for i in range(frames):
        bone.rotation_euler = (math.radians(20 + 7 * ((start + i) % 10)), 0, 0)
        begin, begin_cpu = time.perf_counter(), time.process_time()
        bpy.context.view_layer.update()
        mesh = obj.evaluated_get(depsgraph).data
        n_verts, n_corners = len(mesh.vertices), len(mesh.loops)
        positions = np.empty(3 * n_verts, np.float32)
        mesh.vertices.foreach_get("co", positions)
        normals = np.empty(3 * n_corners, np.float32)
        mesh.corner_normals.foreach_get("vector", normals)
        times.append(time.perf_counter() - begin)
        cpu.append(time.process_time() - begin_cpu)
    return times, cpu, len(mesh.polygons)


def bench(case, mesh, levels, rounds, frames):
    rig, share = rig_for(mesh)
    ours = rigged_object(case + " (ours)", mesh, rig, share)
    theirs = rigged_object(case + " (Blender)", mesh, rig, share)
    modifier = theirs.modifiers.new("Subdivision", 'SUBSURF')
    modifier.levels = modifier.render_levels = levels
    select_only(ours)
    begin = time.perf_counter()
    bpy.ops.object.subdivision_shading(levels=levels, deform_mode='FOLLOW')
    apply_time = time.perf_counter() - begin
    wall, cpu = {"ours": [], "Blender": []}, {"ours": [], "Blender": []}
    faces = {}
    for round_ in range(rounds):
        for label, obj, other in (("ours", ours, theirs), ("Blender", theirs, ours)):
            obj.hide_viewport, other.hide_viewport = False, True
            times, cpu_times, faces[label] = frame_cost(obj, rig, frames + 1, round_ * frames)
            wall[label] += times[1:]  # the first frame after showing builds caches
            cpu[label] += cpu_times[1:]
    ms = {key: {label: 1000 * statistics.median(values[label]) for label in values}
          for key, values in (("wall", wall), ("cpu", cpu))}
    return (f"| {case} | {len(mesh.polygons):,} | {faces['ours']:,} | "
            f"{ms['wall']['ours']:.0f} / {ms['cpu']['ours']:.0f} | "
            f"{ms['wall']['Blender']:.0f} / {ms['cpu']['Blender']:.0f} | "
            f"{ms['wall']['ours'] / ms['wall']['Blender']:.2f} / "
            f"{ms['cpu']['ours'] / ms['cpu']['Blender']:.2f} | {apply_time:.2f} s |")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--frames", type=int, default=5, help="frames per round and side")
    parser.add_argument("--cases", default="cylinder,character")
    args = parser.parse_args(argv)
    import_addon()
    print(f"Blender {bpy.app.version_string}, {os.cpu_count()} CPUs; per frame: bone turned, "
          f"depsgraph evaluated, positions and corner normals read (median of "
          f"{args.rounds} x {args.frames} frames)\n")
    print("| case | cage faces | result faces | ours (ms/frame: wall / CPU) | Armature -> "
          "Subdivision Surface (wall / CPU) | ratio ours / Blender's (wall / CPU) | our Apply |")
    print("|---|---|---|---|---|---|---|")
    for case in args.cases.split(","):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        mesh = cylinder_mesh() if case == "cylinder" else character_mesh()
        print(bench(case, mesh, 2, args.rounds, args.frames), flush=True)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
