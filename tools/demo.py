"""The main job, headless: Suzanne with subdivision shading, saved as .blend (and a render).

Run in the bpy module (``bash tools/demo.sh``) or in Blender
(``blender -b --factory-startup --python tools/demo.py -- [options]``).
It registers the add-on from this checkout, adds two Suzannes subdivided with
the same scheme and levels -- left with plain surface normals
(``blend_factor=0``), right with subdivision shading -- writes
``out/suzanne_subdivision_shading.blend`` and, with ``--render``, a Cycles
render of both side by side.
"""

import argparse
import os
import sys
import tempfile

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def import_addon():
    """Import this checkout as the package ``subdivision_shading`` (its extension id)."""
    folder = tempfile.mkdtemp(prefix="subdivision_shading_demo_")
    os.symlink(ROOT, os.path.join(folder, "subdivision_shading"))
    sys.path.insert(0, folder)
    import subdivision_shading
    return subdivision_shading


def parse(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scheme", default="CATMULL_CLARK", choices=["LOOP", "BUTTERFLY", "CATMULL_CLARK"])
    ap.add_argument("--levels", type=int, default=2)
    ap.add_argument("--normal-level", type=int, default=0)
    ap.add_argument("--output", default=os.path.join(ROOT, "out", "suzanne_subdivision_shading.blend"))
    ap.add_argument("--render", metavar="PNG", help="also render both Suzannes to this PNG")
    ap.add_argument("--samples", type=int, default=32)
    return ap.parse_args(argv)


def add_suzanne(x, name, material):
    bpy.ops.mesh.primitive_monkey_add(location=(x, 0, 0), rotation=(0, 0, 0))
    obj = bpy.context.object
    obj.name = name
    obj.data.materials.append(material)
    return obj


def glossy_material():
    mat = bpy.data.materials.new("glossy")
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.55, 0.6, 0.7, 1)
    bsdf.inputs["Roughness"].default_value = 0.15
    return mat


def studio(samples):
    scene = bpy.context.scene
    bpy.ops.object.light_add(type="AREA", location=(0, -3, 4))
    light = bpy.context.object
    light.data.energy = 900
    light.data.size = 1.5
    light.rotation_euler = (0.65, 0, 0)
    bpy.ops.object.camera_add(location=(0, -6.2, 0.4), rotation=(1.52, 0, 0))
    scene.camera = bpy.context.object
    scene.camera.data.lens = 38
    scene.world = bpy.data.worlds.new("world")
    scene.world.color = (0.05, 0.05, 0.06)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.seed = 1
    scene.cycles.use_denoising = True
    scene.render.resolution_x, scene.render.resolution_y = 640, 300


def main(argv):
    args = parse(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = import_addon()
    addon.register()
    mat = glossy_material()
    settings = dict(scheme=args.scheme, levels=args.levels, normal_level=args.normal_level)
    for x, name, factor in ((-1.4, "surface_normals", 0.0), (1.4, "subdivision_shading", 1.0)):
        obj = add_suzanne(x, name, mat)
        bpy.ops.object.select_all(action="DESELECT")
        obj.select_set(True)
        bpy.context.view_layer.objects.active = obj
        result = bpy.ops.object.subdivision_shading(blend_factor=factor, **settings)
        print(f"{name}: {result}, {len(obj.data.polygons)} faces", file=sys.stderr)
        if result != {"FINISHED"}:
            return 1
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    if args.render:
        studio(args.samples)
        bpy.context.scene.render.filepath = os.path.abspath(args.render)
        bpy.ops.render.render(write_still=True)
        print(f"rendered {args.render}", file=sys.stderr)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args.output))
    print(f"wrote {args.output}", file=sys.stderr)
    addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
