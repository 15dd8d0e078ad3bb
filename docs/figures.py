"""Re-make the paper's figures from our own Cycles renders: docs/images/fig*.png.

Alexa & Boubekeur, *Subdivision Shading* (2008), figures 1-6 and 8, plus
reflection lines around a valence-3 and a valence-8 vertex, and a hard-surface
figure (creases and sharp edges).  Every figure is
rendered with Cycles on the CPU (fixed seed, the same sample count and
denoising for every panel, Standard view transform), one panel at a time,
and the panels are stitched side by side.  At the end the smoothness table
of docs/smoothness_table.py is printed (the README shows it).

Run in the bpy module (about a minute on two cores)::

    "$(bash tools/setup_env.sh)" docs/figures.py     # all figures, then the table
    .venv/bin/python docs/figures.py --only fig2 fig5 --samples 8

or in Blender: ``blender -b --factory-startup --python docs/figures.py -- [options]``.
"""

import argparse
import math
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _scene as S  # noqa: E402
import smoothness_table  # noqa: E402

#: Panel size in pixels and the render settings shared by all figures.
PANEL = (360, 360)
SAMPLES = 24


# --- shared set-ups --------------------------------------------------------------

def new_scene(panel=PANEL, samples=None):
    S.reset()
    S.render_settings(*panel, samples or SAMPLES)


def character(name, material, **settings):
    """The coarse Kenney character (550 triangles), upright, subdivided."""
    obj = S.obj_object(name, "kenney_character.obj", material, rotation=(math.pi / 2, 0, 0))
    S.normalize_object(obj, 2.2)
    if settings:
        S.subdivision_shading(obj, **settings)
    return obj


def render_row(cam, objects_and_labels, band=False):
    """Render one panel per (object, caption); return the list of panels."""
    panels = []
    for obj, text in objects_and_labels:
        caption = S.label(cam, text, band=band)
        panels.append(S.render_panel([obj]))
        for part in caption:
            bpy.data.objects.remove(part)
    return panels


# --- the figures ------------------------------------------------------------------

def studio_scene(color, roughness, target, direction, distance):
    """A new scene with one glossy material, a camera on ``target`` and the studio lights.

    Returns
    -------
    material, camera
    """
    new_scene()
    mat = S.glossy_material(color=color, roughness=roughness)
    cam = S.camera(target=target, direction=direction, distance=distance)
    S.studio_lights(cam, target)
    return mat, cam


def character_scene():
    """Scene, glossy material and camera for the Kenney character."""
    return studio_scene((0.55, 0.3, 0.12), 0.15, (0, 0, 0.2), (0.45, -1, 0.3), 4.2)


def fig1_character():
    """Fig. 1: Loop and Butterfly on a coarse character, surface normals vs subdivision shading."""
    mat, cam = character_scene()
    rows = []
    for scheme, title in (("LOOP", "Loop"), ("BUTTERFLY", "Butterfly")):
        surface = character(f"{scheme}_surface", mat, scheme=scheme, levels=3, blend_factor=0.0)
        shaded = character(f"{scheme}_shading", mat, scheme=scheme, levels=3, blend_factor=1.0)
        rows.append(render_row(cam, [(surface, f"{title}: surface normals"),
                                     (shaded, f"{title}: subdivision shading")]))
    return rows


def fig2_cylinder():
    """Fig. 2: Catmull-Clark cylinder: surface normals | angle between the fields | subdivided."""
    mat, cam = studio_scene((0.2, 0.3, 0.55), 0.15, (0, 0, 0.1), (0.25, -1, 0.9), 4.9)

    def cylinder(name, **settings):
        mesh = S.mesh_from_arrays(name, *S.capped_cylinder(sides=8))
        obj = S.add_object(name, mesh, mat)
        return S.subdivision_shading(obj, scheme='CATMULL_CLARK', levels=3, **settings)

    surface = cylinder("surface", blend_factor=0.0)
    shaded = cylinder("shading", visualize='NORMAL_ANGLE')
    largest = math.degrees(S.addon_module().visualize.normal_angles(shaded.data).max())
    angle = S.copy_object(shaded, "angle")
    angle.data.materials[0] = S.attribute_material("ss_normal_angle")
    return [render_row(cam, [(surface, "surface normals"),
                             (angle, f"angle: blue 0°, red {largest:.0f}°"),
                             (shaded, "subdivided normals")])]


def fig3_boundary():
    """Fig. 3: an open mesh (the hand, open at the wrist), Loop and Butterfly."""
    mat, cam = studio_scene((0.55, 0.35, 0.27), 0.2, (0.0, 0, 0), (-0.35, -1, 0.45), 3.8)
    pairs = []
    for scheme, title in (("LOOP", "Loop"), ("BUTTERFLY", "Butterfly")):
        for factor, what in ((0.0, "surface"), (1.0, "subdiv. shading")):
            obj = S.obj_object(f"hand_{scheme}_{factor}", "hand_lowres.obj", mat)
            S.normalize_object(obj, 2.6)
            S.subdivision_shading(obj, scheme=scheme, levels=2, blend_factor=factor)
            pairs.append((obj, f"{title}: {what}"))
    return [render_row(cam, pairs)]


def fig4_normal_level():
    """Fig. 4: normals subdivided from level 0, 1, 2 vs surface normals at level 3 (Butterfly)."""
    mat, cam = character_scene()
    pairs = [(character(f"level{level}", mat, scheme='BUTTERFLY', levels=3, normal_level=level),
              f"normal level {level}") for level in (0, 1, 2)]
    pairs.append((character("surface", mat, scheme='BUTTERFLY', levels=3, blend_factor=0.0),
                  "surface normals"))
    return [render_row(cam, pairs)]


def spot(name, material, subdivide=True, **settings):
    """Keenan Crane's Spot control mesh (quads and pentagons), 3 levels, or left coarse."""
    obj = S.obj_object(name, "spot_control_mesh.obj", material, rotation=(math.pi / 2, 0, 0))
    S.normalize_object(obj, 2.2)
    if subdivide:
        S.subdivision_shading(obj, levels=3, **settings)
    return obj


def spot_scene(roughness=0.15, distance=4.1):
    """Scene, glossy material and camera for Spot."""
    return studio_scene((0.45, 0.45, 0.43), roughness, (0, 0, 0.05), (-1, -0.55, 0.3), distance)


def fig5_blend():
    """Fig. 5: standard | subdivision shading | blended at irregular vertices | the weights."""
    mat, cam = character_scene()
    settings = dict(scheme='BUTTERFLY', levels=3)
    standard = character("standard", mat, blend_factor=0.0, **settings)
    shaded = character("shading", mat, **settings)
    blended = character("blended", mat, blend_source='IRREGULAR', visualize='BLEND_WEIGHTS',
                        **settings)
    weights = S.copy_object(blended, "weights")
    weights.data.materials[0] = S.attribute_material("ss_blend_weights")
    return [render_row(cam, [(standard, "surface normals"), (shaded, "subdivision shading"),
                             (blended, "blended: 'IRREGULAR'"),
                             (weights, "weights: red 1, blue 0")])]


def fig6_exaggerated():
    """Fig. 6: exaggerated shading with a negative blend factor (Loop, normals from level 0)."""
    mat, cam = character_scene()
    pairs = [(character(f"f{factor}", mat, scheme='LOOP', levels=3, blend_factor=factor), text)
             for factor, text in ((1.0, "blend factor 1"), (0.0, "0: surface normals"),
                                  (-1.5, "-1.5: exaggerated"))]
    return [render_row(cam, pairs)]


def fig8_flat():
    """Fig. 8: the coarse geometry kept (geometry='FLAT'), only the normals subdivided."""
    mat, cam = spot_scene(roughness=0.12, distance=4.8)
    pairs = [(spot("phong", mat, subdivide=False), "Phong (coarse mesh)")]
    for scheme, title in (("CATMULL_CLARK", "Catmull-Clark"), ("LOOP", "Loop"),
                          ("BUTTERFLY", "Butterfly")):
        pairs.append((spot(f"flat_{scheme}", mat, scheme=scheme, geometry='FLAT'),
                      f"flat + {title} normals"))
    return [render_row(cam, pairs)]


def fig_reflection_lines():
    """Reflection lines around a valence-3 and a valence-8 vertex (Catmull-Clark)."""
    new_scene()
    mat = S.reflection_lines_material(stripes=8.0)
    cam = S.camera(target=(0, -0.1, 0), direction=(0, 0, 1), distance=6.0, ortho=2.3)
    rows = []
    for valence in (3, 8):
        pairs = []
        for factor, what in ((0.0, "surface normals"), (1.0, "subdivision shading")):
            mesh = S.mesh_from_arrays(f"pole{valence}", *S.pole_patch(valence, radius=2.0))
            obj = S.add_object(f"pole{valence}_{factor}", mesh, mat)
            S.subdivision_shading(obj, scheme='CATMULL_CLARK', levels=4, blend_factor=factor)
            pairs.append((obj, f"valence {valence}: {what}"))
        rows.append(render_row(cam, pairs, band=True))
    return rows


def primitive_with_flat_edges(kind, name, material, **kw):
    """A new primitive, and which of its edges are horizontal (rims and rings)."""
    import numpy as np
    getattr(bpy.ops.mesh, f"primitive_{kind}_add")(**kw)
    obj = bpy.context.object
    obj.name = name
    obj.data.materials.append(material)
    mesh = obj.data
    edges = np.empty(len(mesh.edges) * 2, np.int32)
    mesh.attributes[".edge_verts"].data.foreach_get("value", edges)
    z = np.array([v.co.z for v in mesh.vertices])[edges.reshape(-1, 2)]
    return obj, np.isclose(z[:, 0], z[:, 1], atol=1e-5)


def fig_hard_surface():
    """Hard-surface meshes: creases shape a cube; sharp edges keep a creased rim hard."""
    import numpy as np
    mat, cam = studio_scene((0.6, 0.62, 0.66), 0.2, (0, 0, 0), (0.9, -1, 0.7), 5.2)

    def creased(obj, crease, sharp=None, **settings):
        mesh = obj.data
        mesh.attributes.new("crease_edge", 'FLOAT', 'EDGE').data.foreach_set(
            "value", crease.astype(np.float32))
        if sharp is not None:
            mesh.attributes.new("sharp_edge", 'BOOLEAN', 'EDGE').data.foreach_set("value", sharp)
        S.normalize_object(obj, 1.7)
        return S.subdivision_shading(obj, scheme='CATMULL_CLARK', levels=3, **settings)

    pairs = []
    for name, top, sides, what in (("cube_smooth", 0.0, 0.0, "cube, no creases"),
                                   ("cube_creased", 1.0, 0.5, "creases: rims 1.0, sides 0.5")):
        obj, flat = primitive_with_flat_edges("cube", name, mat)
        pairs.append((creased(obj, np.where(flat, top, sides)), what))
    # a cylinder whose cap rims are creased (so the geometry has hard rims) and
    # marked sharp: without sharp edges the subdivided normals round the rims off
    for use, what in ((False, "creased rims, sharp edges off"),
                      (True, "creased rims, sharp edges on")):
        obj, rim = primitive_with_flat_edges("cylinder", f"cylinder_{use}", mat, vertices=12,
                                             rotation=(0.35, 0, 0.3))
        pairs.append((creased(obj, rim * 1.0, rim, use_sharp_edges=use), what))
    row = render_row(cam, pairs)
    return [row]


def split_character(name, material, **settings):
    """The Kenney character as its glTF file stores it: 6 parts, each split into pieces
    along its hard edges and UV seams (1038 vertices for 550 triangles); one object."""
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=os.path.join(S.MESHES, "kenney_character.glb"))
    parts = [o for o in set(bpy.data.objects) - before if o.type == 'MESH']
    bpy.ops.object.select_all(action='DESELECT')
    for part in parts:
        part.select_set(True)
    bpy.context.view_layer.objects.active = parts[0]
    bpy.ops.object.parent_clear(type='CLEAR_KEEP_TRANSFORM')
    bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
    bpy.ops.object.join()
    obj = bpy.context.object
    for other in set(bpy.data.objects) - before - {obj}:
        bpy.data.objects.remove(other)
    obj.name = name
    obj.data.materials.clear()
    obj.data.materials.append(material)
    S.normalize_object(obj, 2.2)
    if settings:
        S.subdivision_shading(obj, **settings)
    return obj


def fig_split_import():
    """A glTF import split along its hard edges: each piece alone, and joined first."""
    mat, cam = character_scene()
    coarse = split_character("split_coarse", mat)
    apart = split_character("split_apart", mat, levels=2, join_split_vertices=False)
    joined = split_character("split_joined", mat, levels=2)
    return [render_row(cam, [(coarse, "glTF import (split)"),
                             (apart, "Join Split Vertices off"),
                             (joined, "Join Split Vertices on")])]


FIGURES = {
    "fig1": ("fig1_loop_butterfly.png", fig1_character),
    "fig2": ("fig2_cylinder.png", fig2_cylinder),
    "fig3": ("fig3_boundary.png", fig3_boundary),
    "fig4": ("fig4_normal_level.png", fig4_normal_level),
    "fig5": ("fig5_blend.png", fig5_blend),
    "fig6": ("fig6_exaggerated.png", fig6_exaggerated),
    "fig8": ("fig8_flat_geometry.png", fig8_flat),
    "reflection": ("reflection_lines.png", fig_reflection_lines),
    "hard": ("hard_surface.png", fig_hard_surface),
    "split": ("split_import.png", fig_split_import),
}


def parse(argv):
    if "--" in argv:  # blender -b --python docs/figures.py -- [options]
        argv = argv[argv.index("--") + 1:]
    elif "--python" in argv or "-P" in argv:  # blender, no options of ours
        argv = []
    else:  # python docs/figures.py [options]
        argv = argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=sorted(FIGURES), help="make only these figures")
    ap.add_argument("--samples", type=int, default=SAMPLES, help="Cycles samples per pixel")
    ap.add_argument("--output", default=S.IMAGES, help="folder for the PNGs")
    ap.add_argument("--no-table", action="store_true", help="do not print the smoothness table")
    return ap.parse_args(argv)


def main(argv):
    global SAMPLES
    args = parse(argv)
    SAMPLES = args.samples
    addon = S.import_addon()
    os.makedirs(args.output, exist_ok=True)
    start = time.time()
    for key in args.only or FIGURES:
        filename, make = FIGURES[key]
        t = time.time()
        path = S.save_png(S.stitch(make()), os.path.join(args.output, filename))
        print(f"{path}: {os.path.getsize(path) // 1024} KB, {time.time() - t:.1f} s",
              file=sys.stderr)
    print(f"figures: {time.time() - start:.1f} s", file=sys.stderr)
    addon.unregister()
    if not args.no_table:
        print(smoothness_table.markdown(smoothness_table.rows()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
