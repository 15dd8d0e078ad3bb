"""The deforming result (deform_mode FOLLOW) against Blender's own stack: docs/images/deform_*.png.

A capped cylinder with a two-bone armature (docs/_rig.py), Catmull-Clark level 2,
its upper bone bent 90 degrees:

* ``deform_cylinder.png``, top row (glossy, the studio lights): the rest pose with
  subdivision shading that follows (``deform_mode='FOLLOW'``); posed, the same;
  posed, Blender's own Armature -> Subdivision Surface stack on the same cage;
  posed, the static result (``'STATIC'``: the rest pose's subdivided mesh moved
  by the armature, its free normals frozen in the rest pose).  Middle row: the
  same four in reflection lines (docs/_scene.py's zebra of the reflected view
  vector), which show the normal field itself.  Bottom row: the angle of each
  corner's normal to the ideal's (the static run on the deformed cage:
  subdivision shading of the posed cylinder) on the three posed meshes, and
  the share of corners within each angle (a cumulative plot, log scale).

Every panel is rendered with Cycles on the CPU (docs/_scene.py's studio and
settings).  The measured angles and the render times are printed.  Run in the
bpy module of Blender 4.5+ (on 4.2 - 4.4 the deforming result keeps its rest
normals in tangent space); 12 panels of 360 x 360 at 16 samples, 30-60 s on two
busy cores::

    .venv/bin/python docs/figure_deform.py [--samples 16] [--output docs/images]
"""

import argparse
import os
import sys
import time

import bpy

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _rig as R  # noqa: E402
import _scene as S  # noqa: E402

#: Panel size in pixels, samples per pixel (denoised), the bend and the settings.
PANEL = (360, 360)
SAMPLES = 16
BEND = 90.0
SETTINGS = dict(levels=2)
#: The angle shown red in the angle panels (degrees).
ANGLE_RED = 20.0
#: Colours (display sRGB) of the three cases in the plot.
COLORS = {"follow": (0.35, 0.8, 1.0), "blender": (1.0, 0.8, 0.3), "static": (1.0, 0.35, 0.3)}
#: The camera on the cylinders: target, direction, distance.
VIEW = ((0.0, -0.8, 2.05), (1.0, -0.4, 0.3), 7.6)


# --- the objects --------------------------------------------------------------------------

def smooth(mesh):
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
    mesh.update()


def rigged(name, material, bend):
    obj = R.add_rigged_cylinder(name=name, rig_name=f"{name} rig", bend=bend)
    obj.data.materials.append(material)
    return obj


def ours(name, material, bend, mode):
    obj = rigged(name, material, bend)
    S.subdivision_shading(obj, deform_mode=mode, **SETTINGS)
    return obj


def blenders_stack(name, material, bend):
    """Blender's own Armature -> Subdivision Surface (Catmull-Clark, level 2)."""
    obj = rigged(name, material, bend)
    smooth(obj.data)
    subsurf = obj.modifiers.new("Subdivision", 'SUBSURF')
    subsurf.levels = subsurf.render_levels = SETTINGS["levels"]
    return obj


def angle_object(name, obj, angles):
    """A copy of ``obj``'s evaluated mesh, coloured by the per-corner ``angles`` (deg)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    mesh = bpy.data.meshes.new_from_object(obj.evaluated_get(depsgraph))
    mesh.name = name
    visualize = S.addon_module().visualize
    colours = visualize.srgb_to_linear(visualize.colormap(angles, ANGLE_RED))
    attribute = mesh.color_attributes.new("deform_angle", 'FLOAT_COLOR', 'CORNER')
    attribute.data.foreach_set("color", colours.astype(np.float32).ravel())
    mesh.materials.clear()
    mesh.materials.append(S.attribute_material("deform_angle"))
    copy = S.add_object(name, mesh)
    copy.matrix_world = obj.matrix_world
    return copy


def corner_angles(obj, want):
    """Per-corner angles (deg) of ``obj``'s evaluated normals to the ideal's.

    The corners are paired through the vertices (nearest position), so Blender's
    own vertex order does not matter; the cylinder has no sharp edge, so the
    ideal has one normal per vertex.
    """
    from mathutils.kdtree import KDTree
    p, n, cv = R.evaluated(obj)
    wp, wn, wcv = want
    per_vertex = np.zeros_like(wp)
    per_vertex[wcv] = wn
    tree = KDTree(len(wp))
    for i, co in enumerate(wp):
        tree.insert(co, i)
    tree.balance()
    index = np.array([tree.find(co)[1] for co in p])
    diagonal = np.linalg.norm(wp.max(axis=0) - wp.min(axis=0))
    error = float(np.linalg.norm(p - wp[index], axis=1).max() / diagonal)
    return R.angles(n, per_vertex[index[cv]]), error


# --- the plot -----------------------------------------------------------------------------

def strip(name, points, width, material):
    """A flat polyline (quads in the xy plane) through ``points``, ``width`` wide."""
    points = np.asarray(points, dtype=np.float64)
    d = np.gradient(points, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    side = np.stack([-d[:, 1], d[:, 0]], axis=1) * (width / 2)
    verts = np.concatenate([points - side, points + side])
    verts = np.concatenate([verts, np.zeros((len(verts), 1))], axis=1)
    k = len(points)
    faces = [(i, i + 1, k + i + 1, k + i) for i in range(k - 1)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts.tolist(), [], faces)
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def text(body, location, size, material, align='CENTER', parent=None):
    curve = bpy.data.curves.new(f"plot_text_{body}", 'FONT')
    curve.body = body
    curve.align_x, curve.align_y = align, 'CENTER'
    curve.materials.append(material)
    obj = bpy.data.objects.new(curve.name, curve)
    bpy.context.scene.collection.objects.link(obj)
    obj.parent = parent
    obj.location = (*location, 0.0)
    obj.scale = (size,) * 3
    return obj


def cumulative_plot(curves, origin=(0.0, 0.0, -100.0)):
    """The share of corners within each angle, on a log axis from 0.001 to 100 degrees.

    ``curves`` is ``[(label, angles, colour)]``.  Built as emission geometry far
    below the cylinders, with its own orthographic camera.

    Returns
    -------
    camera, list of mesh objects (to render)
    """
    root = bpy.data.objects.new("plot", None)
    bpy.context.scene.collection.objects.link(root)
    root.location = origin
    white = S.emission_material("plot_white", 0.8)
    grey = S.emission_material("plot_grey", 0.35)
    lo, hi = -3.0, 2.0  # log10 of degrees
    x0, x1, y0, y1 = -0.36, 0.44, -0.30, 0.36

    def xy(log_angle, share):
        return (x0 + (x1 - x0) * (log_angle - lo) / (hi - lo), y0 + (y1 - y0) * share)

    meshes = []
    for share in (0.0, 0.5, 1.0):  # grid lines and the y labels
        meshes.append(strip("plot_grid", [xy(lo, share), xy(hi, share)], 0.0025, grey))
        text(f"{share:.0%}" if share else "0", (x0 - 0.045, xy(lo, share)[1]), 0.032, white,
             parent=root)
    for power in range(int(lo), int(hi) + 1):
        meshes.append(strip("plot_grid", [xy(power, 0.0), xy(power, 1.0)], 0.0025, grey))
        label = f"{10.0 ** power:g}°"
        text(label, (xy(power, 0)[0], y0 - 0.035), 0.032, white, parent=root)
    text("angle to the ideal's normal (log scale)", (0.04, y0 - 0.085), 0.034, white,
         parent=root)
    text("share of corners within the angle", (0.04, y1 + 0.05), 0.036, white, parent=root)
    steps = np.linspace(lo, hi, 400)
    for i, (label, angles, colour) in enumerate(curves):
        a = np.sort(np.asarray(angles, dtype=np.float64))
        share = np.searchsorted(a, 10.0 ** steps, side='right') / len(a)
        material = S.emission_material(f"plot_{label}", 1.0)
        rgb = [S.srgb_to_linear(c) for c in colour]
        material.node_tree.nodes["Emission"].inputs["Color"].default_value = (*rgb, 1.0)
        meshes.append(strip(f"plot_{label}", [xy(s, v) for s, v in zip(steps, share)], 0.009,
                            material))
        text(label, (x0 + 0.02, y1 - 0.045 - 0.05 * i), 0.034, material, align='LEFT',
             parent=root)
    for obj in meshes:
        obj.parent = root
    data = bpy.data.cameras.new("plot_camera")
    data.type, data.ortho_scale = 'ORTHO', 1.0
    camera = bpy.data.objects.new("plot_camera", data)
    bpy.context.scene.collection.objects.link(camera)
    camera.location = (origin[0], origin[1], origin[2] + 5.0)
    return camera, meshes


# --- the figure ---------------------------------------------------------------------------

def caption(cam, line1, line2=None):
    parts = S.label(cam, line1, y=-0.40 if line2 else -0.43)
    if line2:
        parts += S.label(cam, line2, y=-0.46)
    return parts


def render(cam, obj, lines, times):
    t = time.time()
    parts = caption(cam, *lines) if lines else []
    bpy.context.scene.camera = cam
    panel = S.render_panel([obj] if not isinstance(obj, list) else obj)
    for part in parts:
        bpy.data.objects.remove(part)
    times.append(time.time() - t)
    return panel


def dressed(obj, material):
    """Show ``obj`` in ``material`` (its object's slot, so the evaluated mesh gets it too)."""
    slot = obj.material_slots[0]
    slot.link = 'OBJECT'
    slot.material = material
    return obj


def undressed(obj):
    obj.material_slots[0].link = 'DATA'


def number(value):
    return f"{value:.2f}" if value < 10 else f"{value:.0f}"


def stats(angles):
    return float(np.median(angles)), float(np.percentile(angles, 99))


def figure(samples):
    S.reset()
    S.render_settings(*PANEL, samples)
    material = S.glossy_material(color=(0.2, 0.3, 0.55), roughness=0.15)
    cam = S.camera(target=VIEW[0], direction=VIEW[1], distance=VIEW[2])
    S.studio_lights(cam, VIEW[0])
    rest = ours("rest", material, 0.0, 'FOLLOW')
    follow = ours("follow", material, BEND, 'FOLLOW')
    static = ours("static", material, BEND, 'STATIC')
    blender = blenders_stack("blender", material, BEND)
    want = R.ideal(follow, **SETTINGS)
    measured = {}
    for key, obj in (("follow", follow), ("blender", blender), ("static", static)):
        angles, error = corner_angles(obj, want)
        measured[key] = (angles, error)
        print(f"{key}: positions {error:.1e} of the diagonal, median {np.median(angles):.3f}°, "
              f"p99 {np.percentile(angles, 99):.3f}°, max {angles.max():.2f}°", file=sys.stderr)
    times = []
    top = [render(cam, rest, ("rest pose", "subdivision shading"), times),
           render(cam, follow, ("posed: subdivision shading", "follows (deform_mode FOLLOW)"),
                  times),
           render(cam, blender, ("posed: Blender's Armature", "-> Subdivision Surface"), times),
           render(cam, static, ("posed: static result", "(rest-pose normals)"), times)]
    zebra = S.reflection_lines_material(stripes=6.0)
    middle = []
    for obj, lines in ((rest, ("rest pose", "reflection lines")),
                       (follow, ("posed: follow", "reflection lines")),
                       (blender, ("posed: Blender's stack", "reflection lines")),
                       (static, ("posed: static", "reflection lines (rest normals)"))):
        middle.append(render(cam, dressed(obj, zebra), lines, times))
        undressed(obj)
    bottom = []
    for key, obj, what in (("follow", follow, "follow"), ("blender", blender, "Blender's stack"),
                           ("static", static, "static")):
        median, p99 = stats(measured[key][0])
        shown = angle_object(f"{key}_angle", obj, measured[key][0])
        bottom.append(render(cam, shown, (f"{what} vs ideal (red: {ANGLE_RED:.0f}°+)",
                                          f"median {number(median)}°, p99 {number(p99)}°"),
                             times))
    plot_cam, plot = cumulative_plot([
        ("follow", measured["follow"][0], COLORS["follow"]),
        ("Blender's stack", measured["blender"][0], COLORS["blender"]),
        ("static", measured["static"][0], COLORS["static"])])
    bottom.append(render(plot_cam, plot, None, times))
    return [top, middle, bottom], measured, times


def parse(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=SAMPLES, help="Cycles samples per pixel")
    ap.add_argument("--output", default=S.IMAGES, help="folder for the PNG")
    return ap.parse_args(argv)


def main(argv):
    args = parse(argv)
    if bpy.app.version < (4, 5, 0):
        print("figure_deform.py needs Blender 4.5+ (free normals in Geometry Nodes)",
              file=sys.stderr)
        return 1
    addon = S.import_addon()
    os.makedirs(args.output, exist_ok=True)
    start = time.time()
    rows, measured, times = figure(args.samples)
    path = S.save_png(S.stitch(rows), os.path.join(args.output, "deform_cylinder.png"))
    print(f"{path}: {os.path.getsize(path) // 1024} KB; renders "
          f"{', '.join(f'{t:.1f}' for t in times)} s; all {time.time() - start:.1f} s",
          file=sys.stderr)
    addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
