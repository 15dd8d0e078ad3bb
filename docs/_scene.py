"""Scene building blocks for docs/figures.py: meshes, studio, materials, renders, stitching.

Imported by ``docs/figures.py`` (bpy module or ``blender -b --python``).
The add-on is imported from this checkout with ``tools/demo.py``'s
``import_addon``.
"""

import atexit
import math
import os
import shutil
import sys
import tempfile

import bpy
import numpy as np
from mathutils import Vector

from _meshes import capped_cylinder, pole_patch, read_obj  # noqa: F401  (for figures.py)

DOCS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(DOCS)
MESHES = os.path.join(DOCS, "meshes")
IMAGES = os.path.join(DOCS, "images")

#: Background grey (display value) of every render.
BACKGROUND = 0.2


def addon_module():
    """The imported add-on package (after :func:`import_addon`)."""
    return sys.modules["subdivision_shading"]


def import_addon():
    """The add-on from this checkout, registered (see tools/demo.py)."""
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    try:
        from demo import import_addon as demo_import_addon
    finally:
        sys.path.pop(0)
    addon = demo_import_addon()
    addon.register()
    return addon


# --- meshes ------------------------------------------------------------------------

def mesh_from_arrays(name, positions, corner_verts, face_offsets):
    """A new mesh datablock from flat arrays, all faces smooth."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(positions))
    mesh.loops.add(len(corner_verts))
    mesh.polygons.add(len(face_offsets) - 1)
    mesh.vertices.foreach_set("co", np.asarray(positions, dtype=np.float32).ravel())
    mesh.loops.foreach_set("vertex_index", np.asarray(corner_verts, dtype=np.int32))
    mesh.polygons.foreach_set("loop_start", np.asarray(face_offsets[:-1], dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
    mesh.update()
    return mesh


def add_object(name, mesh, material=None, location=(0, 0, 0), rotation=(0, 0, 0)):
    """Link a new object with this mesh into the scene."""
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.location, obj.rotation_euler = location, rotation
    if material is not None:
        mesh.materials.append(material)
    return obj


def obj_object(name, filename, material=None, **kw):
    """An object from an OBJ file in docs/meshes (or an absolute path)."""
    return add_object(name, mesh_from_arrays(name, *read_obj(os.path.join(MESHES, filename))),
                      material, **kw)


def normalize_object(obj, size=2.0):
    """Centre the mesh at the origin (bounding box) and scale its largest side to ``size``."""
    mesh = obj.data
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    lo, hi = co.min(axis=0), co.max(axis=0)
    co = (co - (lo + hi) / 2) * (size / (hi - lo).max())
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.update()


def subdivision_shading(obj, **settings):
    """Run the add-on's operator on one object; raise if it does not finish."""
    bpy.ops.object.select_all(action='DESELECT')
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    result = bpy.ops.object.subdivision_shading(**settings)
    if result != {'FINISHED'}:
        raise RuntimeError(f"subdivision_shading on {obj.name}: {result}")
    return obj


def copy_object(obj, name):
    """A linked-in copy of an object with its own copy of the mesh."""
    new = obj.copy()
    new.data = obj.data.copy()
    new.name = new.data.name = name
    bpy.context.scene.collection.objects.link(new)
    return new


# --- materials ---------------------------------------------------------------------

def _principled(name):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    return mat, mat.node_tree.nodes["Principled BSDF"]


def glossy_material(color=(0.62, 0.66, 0.75), roughness=0.18):
    """A glossy dielectric: the highlights show the normal field.

    Back faces (the inside of an open mesh) are dark, so holes look like holes.
    """
    mat, bsdf = _principled("glossy")
    bsdf.inputs["Base Color"].default_value = (*color, 1)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Specular IOR Level"].default_value = 0.6
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    output = nodes["Material Output"]
    geometry = nodes.new("ShaderNodeNewGeometry")
    inside = nodes.new("ShaderNodeBsdfDiffuse")
    inside.inputs["Color"].default_value = (0.015, 0.015, 0.015, 1)
    mix = nodes.new("ShaderNodeMixShader")
    links.new(geometry.outputs["Backfacing"], mix.inputs["Fac"])
    links.new(bsdf.outputs["BSDF"], mix.inputs[1])
    links.new(inside.outputs["BSDF"], mix.inputs[2])
    links.new(mix.outputs["Shader"], output.inputs["Surface"])
    return mat


def attribute_material(attribute_name):
    """Diffuse shading in the colours of a colour attribute (the colour plots)."""
    mat, bsdf = _principled(f"colors_{attribute_name}")
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = attribute_name
    links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.9
    bsdf.inputs["Specular IOR Level"].default_value = 0.0
    # a little emission keeps the colours readable where the light grazes
    links.new(attr.outputs["Color"], bsdf.inputs["Emission Color"])
    bsdf.inputs["Emission Strength"].default_value = 0.35
    return mat


def reflection_lines_material(stripes=14.0):
    """Zebra stripes of the reflected view vector: reflection lines.

    Emission only (no lights needed, no noise): light where
    ``fract(stripes * asin(r.z) / pi) > 0.5`` for the reflection ``r`` of the
    view direction about the shading normal, i.e. the mirror image of an
    environment of horizontal black and white bands.  Seen from straight above,
    the bands follow the normal's tilt alone (isophotes).
    """
    mat = bpy.data.materials.new("reflection_lines")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    geo = nodes.new("ShaderNodeNewGeometry")
    reflect = nodes.new("ShaderNodeVectorMath")
    reflect.operation = 'REFLECT'
    links.new(geo.outputs["Incoming"], reflect.inputs[0])
    links.new(geo.outputs["Normal"], reflect.inputs[1])
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(reflect.outputs["Vector"], sep.inputs[0])
    # elevation of the reflected ray: asin(z) of a unit vector
    asin = nodes.new("ShaderNodeMath")
    asin.operation = 'ARCSINE'
    links.new(sep.outputs["Z"], asin.inputs[0])
    scale = nodes.new("ShaderNodeMath")
    scale.operation = 'MULTIPLY'
    scale.inputs[1].default_value = stripes / math.pi
    links.new(asin.outputs[0], scale.inputs[0])
    frac = nodes.new("ShaderNodeMath")
    frac.operation = 'FRACT'
    links.new(scale.outputs[0], frac.inputs[0])
    step = nodes.new("ShaderNodeMath")
    step.operation = 'GREATER_THAN'
    step.inputs[1].default_value = 0.5
    links.new(frac.outputs[0], step.inputs[0])
    ramp = nodes.new("ShaderNodeMapRange")  # 0/1 -> dark / light grey
    ramp.inputs["To Min"].default_value = 0.02
    ramp.inputs["To Max"].default_value = 0.9
    links.new(step.outputs[0], ramp.inputs["Value"])
    emit = nodes.new("ShaderNodeEmission")
    links.new(ramp.outputs["Result"], emit.inputs["Color"])
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(emit.outputs[0], out.inputs["Surface"])
    return mat


def emission_material(name, value=1.0):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    emit = nodes.new("ShaderNodeEmission")
    emit.inputs["Color"].default_value = (value, value, value, 1)
    out = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(emit.outputs[0], out.inputs["Surface"])
    return mat


# --- studio ------------------------------------------------------------------------

def reset():
    """An empty factory scene (the add-on stays registered)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)


def render_settings(width, height, samples, seed=1, denoise=True):
    """Cycles on the CPU, fixed seed, Standard view transform, no alpha."""
    scene = bpy.context.scene
    scene.render.engine = 'CYCLES'
    scene.cycles.device = 'CPU'
    scene.cycles.samples = samples
    scene.cycles.seed = seed
    scene.cycles.use_denoising = denoise
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.max_bounces = 4
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    scene.render.image_settings.file_format = 'PNG'
    scene.render.image_settings.color_mode = 'RGB'
    scene.render.image_settings.color_depth = '8'
    scene.render.image_settings.compression = 100
    scene.render.dither_intensity = 0.0  # no dither noise: smaller PNGs
    if scene.world is None:
        scene.world = bpy.data.worlds.new("world")
    scene.world.use_nodes = True
    background = scene.world.node_tree.nodes["Background"]
    grey = srgb_to_linear(BACKGROUND)
    background.inputs["Color"].default_value = (grey, grey, grey, 1)
    background.inputs["Strength"].default_value = 1.0


def srgb_to_linear(value):
    return value / 12.92 if value <= 0.04045 else ((value + 0.055) / 1.055) ** 2.4


def look_at(obj, target):
    direction = Vector(target) - obj.location
    obj.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()


def camera(target=(0, 0, 0), direction=(0, -1, 0.25), distance=6.0, lens=50.0, ortho=None):
    """A camera looking at ``target`` from ``target + distance * direction``."""
    scene = bpy.context.scene
    data = bpy.data.cameras.new("camera")
    data.lens = lens
    if ortho is not None:
        data.type = 'ORTHO'
        data.ortho_scale = ortho
    cam = bpy.data.objects.new("camera", data)
    scene.collection.objects.link(cam)
    d = Vector(direction).normalized()
    cam.location = Vector(target) + distance * d
    look_at(cam, target)
    scene.camera = cam
    return cam


def studio_lights(cam, target=(0, 0, 0), key_energy=260.0, fill_energy=45.0, distance=5.0,
                  key_side=0.9, key_up=1.0, key_direction=None, key_shape=(0.35, 2.4)):
    """A key strip light above and to the left of the camera, and a soft fill on the right.

    Both are placed relative to the camera's view direction and aimed at
    ``target``, so every figure is lit the same way.  The key is a long thin
    area light: its highlights are bands that show wobbles of the normals.
    ``key_direction`` (from the target) replaces the key's place.
    The lights cast no shadows: the shading comes from the normals alone, as
    in the paper's OpenGL pictures (and coarse geometry shaded with smooth
    normals, Fig. 8, shows no shadow-terminator steps).
    """
    target = Vector(target)
    back = (cam.location - target).normalized()  # from the target to the camera
    left = back.cross(Vector((0, 0, 1))).normalized()
    up = left.cross(back).normalized()
    key = back + key_side * left + key_up * up if key_direction is None else Vector(key_direction)
    lights = []
    for name, direction, energy, shape in (
            ("key", key, key_energy, key_shape),
            ("fill", back - 1.2 * left + 0.2 * up, fill_energy, (3.0, 3.0))):
        data = bpy.data.lights.new(name, 'AREA')
        data.energy = energy
        data.shape = 'RECTANGLE'
        data.size, data.size_y = shape
        data.use_shadow = False
        light = bpy.data.objects.new(name, data)
        bpy.context.scene.collection.objects.link(light)
        light.location = target + distance * direction.normalized()
        look_at(light, target)
        lights.append(light)
    return lights


def label(cam, text, size=0.055, y=-0.43, value=0.92, band=False):
    """A text caption fixed to the camera's view, at height ``y`` (fraction of the frame).

    With ``band``, a strip of the background colour behind the text hides
    what is behind it (for figures that fill the frame).
    """
    scene = bpy.context.scene
    aspect = scene.render.resolution_y / scene.render.resolution_x
    if cam.data.type == 'ORTHO':
        depth, width = 1.0, cam.data.ortho_scale
    else:
        depth = cam.data.clip_start * 20
        width = depth * cam.data.sensor_width / cam.data.lens
    height = width * aspect

    curve = bpy.data.curves.new(f"label_{text}", 'FONT')
    curve.body = text
    curve.align_x = 'CENTER'
    curve.align_y = 'CENTER'
    obj = bpy.data.objects.new(curve.name, curve)
    scene.collection.objects.link(obj)
    obj.data.materials.append(emission_material("label", value))
    obj.parent = cam
    obj.location = (0, y * height, -depth)
    obj.scale = (size * height,) * 3
    parts = [obj]
    if band:
        strip = bpy.data.meshes.new("label_band")
        half_w, half_h = width * 0.51, max(size * height * 1.1, (0.5 + y) * height + 1e-3)
        strip.from_pydata([(-half_w, -half_h, 0), (half_w, -half_h, 0),
                           (half_w, half_h, 0), (-half_w, half_h, 0)], [], [(0, 1, 2, 3)])
        back = bpy.data.objects.new("label_band", strip)
        scene.collection.objects.link(back)
        strip.materials.append(emission_material("band", srgb_to_linear(BACKGROUND)))
        back.parent = cam
        back.location = (0, y * height, -depth * 1.01)
        parts.append(back)
        obj.parent = back
        obj.location = (0, 0, depth * 0.01)
    for part in parts:
        for ray in ("visible_shadow", "visible_diffuse", "visible_glossy",
                    "visible_transmission"):
            setattr(part, ray, False)
    return parts


# --- render and stitch ---------------------------------------------------------------

_TMP = tempfile.mkdtemp(prefix="subdivision_shading_figures_")
atexit.register(shutil.rmtree, _TMP, ignore_errors=True)


def render_panel(visible):
    """Render the scene with only ``visible`` objects (plus lights, camera, labels).

    Returns
    -------
    (H, W, 3) float32
        Display values in [0, 1], top row first.
    """
    scene = bpy.context.scene
    for obj in scene.objects:
        if obj.type == 'MESH' and not obj.name.startswith("label_band"):
            obj.hide_render = obj not in visible
    path = os.path.join(_TMP, "panel.png")
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    w, h = image.size
    pixels = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(h, w, 4)[::-1, :, :3]


def stitch(rows, gap=4):
    """Panels (lists of rows of (H, W, 3) arrays) into one image with gaps."""
    grey = BACKGROUND * 0.5
    lines = []
    for row in rows:
        parts = []
        for panel in row:
            if parts:
                parts.append(np.full((panel.shape[0], gap, 3), grey, dtype=np.float32))
            parts.append(panel)
        lines.append(np.concatenate(parts, axis=1))
    width = max(line.shape[1] for line in lines)
    out = []
    for line in lines:
        if out:
            out.append(np.full((gap, width, 3), grey, dtype=np.float32))
        if line.shape[1] < width:
            pad = np.full((line.shape[0], width - line.shape[1], 3), grey, dtype=np.float32)
            line = np.concatenate([line, pad], axis=1)
        out.append(line)
    return np.concatenate(out, axis=0)


def save_png(pixels, path):
    """Write (H, W, 3) display values as an 8-bit RGB PNG."""
    h, w, _ = pixels.shape
    image = bpy.data.images.new("figure", w, h, alpha=False)
    rgba = np.ones((h, w, 4), dtype=np.float32)
    rgba[:, :, :3] = np.clip(pixels, 0.0, 1.0)
    image.pixels.foreach_set(rgba[::-1].ravel())
    image.filepath_raw = path
    image.file_format = 'PNG'
    image.save()
    bpy.data.images.remove(image)
    return path
