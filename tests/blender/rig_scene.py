"""A skinned, animated character built with bpy, and what a file holds of it read back.

Used by tests/blender/test_cli_rigs.py (bpy module) and tests/binary/verify_cli.py
(the real Blender binary), so bpy and numpy only: no pytest here.

The scene: ``Character`` (an empty) > ``Rig`` (an armature of two bones, ``Lower``
and ``Upper``, with the action ``Bend``) > ``Body`` (a tube of 32 quads with the
vertex groups ``Lower`` and ``Upper``, the shape keys ``Basis`` and ``Bulge``, and an
Armature modifier on ``Rig``).
"""

import os

import bpy  # before numpy

import numpy as np

#: The rig's bones, bottom to top: (name, head z, tail z).
BONES = (("Lower", 0.0, 1.0), ("Upper", 1.0, 2.0))
#: The tube: rings of vertices from z = 0 to 2, around the bones.
RINGS, SEGMENTS, RADIUS = 5, 8, 0.3
CAGE_FACES = (RINGS - 1) * SEGMENTS
#: The action: the upper bone bent about X, from straight at FRAMES[0] to BEND at FRAMES[1].
FRAMES, BEND = (1, 10), 1.2
#: The glTF extensions and their export formats (glTF files hold triangles only).
GLTF = {".glb": 'GLB', ".gltf": 'GLTF_SEPARATE'}
#: Catmull-Clark at 2 levels: 4 faces per corner of the cage.
CC2_FACES_PER_CORNER = 4


# --- the rig, built with bpy ----------------------------------------------------------

def tube_weights(z):
    """The weights of the Lower and Upper groups at height z: Lower alone up to 0.5,
    Upper alone from 1.5, blended linearly between (they sum to 1)."""
    upper = np.clip(z - 0.5, 0.0, 1.0)
    return 1.0 - upper, upper


def build_rig():
    """The scene: Character (empty) > Rig (armature, action 'Bend') > Body (skinned tube)."""
    vertices = [(RADIUS * np.cos(2 * np.pi * s / SEGMENTS),
                 RADIUS * np.sin(2 * np.pi * s / SEGMENTS), 2.0 * r / (RINGS - 1))
                for r in range(RINGS) for s in range(SEGMENTS)]
    faces = [(r * SEGMENTS + s, r * SEGMENTS + (s + 1) % SEGMENTS,
              (r + 1) * SEGMENTS + (s + 1) % SEGMENTS, (r + 1) * SEGMENTS + s)
             for r in range(RINGS - 1) for s in range(SEGMENTS)]
    mesh = bpy.data.meshes.new("Body")
    mesh.from_pydata([tuple(map(float, v)) for v in vertices], [], faces)
    mesh.polygons.foreach_set("use_smooth", [True] * len(faces))  # one glTF vertex each
    mesh.update()
    body = bpy.data.objects.new("Body", mesh)
    armature = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", armature)
    character = bpy.data.objects.new("Character", None)
    for obj in (character, rig, body):
        bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode='EDIT')
    parent = None
    for name, head, tail in BONES:
        bone = armature.edit_bones.new(name)
        bone.head, bone.tail = (0.0, 0.0, head), (0.0, 0.0, tail)
        if parent is not None:
            bone.parent, bone.use_connect = parent, True
        parent = bone
    bpy.ops.object.mode_set(mode='OBJECT')
    lower, upper = (body.vertex_groups.new(name=name) for name, _, _ in BONES)
    for vertex in mesh.vertices:
        w_lower, w_upper = tube_weights(vertex.co.z)
        for group, weight in ((lower, w_lower), (upper, w_upper)):
            if weight > 0:
                group.add([vertex.index], float(weight), 'REPLACE')
    body.shape_key_add(name="Basis")
    bulge = body.shape_key_add(name="Bulge")  # value 0: the rest shape stays
    for point in bulge.data:
        point.co.x *= 1.5
    rig.parent = character
    body.parent = rig
    body.modifiers.new("Armature", 'ARMATURE').object = rig
    rig.animation_data_create().action = bpy.data.actions.new("Bend")
    bone = rig.pose.bones["Upper"]
    bone.rotation_mode = 'XYZ'
    for frame, angle in zip(FRAMES, (0.0, BEND)):
        bone.rotation_euler = (angle, 0.0, 0.0)
        bone.keyframe_insert("rotation_euler", frame=frame)
    bpy.context.scene.frame_set(FRAMES[0])
    return body, rig


def write_rig(path):
    """Build the rig and write it with Blender's exporter (or save it) as ``path``."""
    build_rig()
    ext = os.path.splitext(str(path))[1]
    if ext == ".blend":
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
        return
    for obj in bpy.context.view_layer.objects:
        obj.select_set(True)
    if ext in GLTF:
        bpy.ops.export_scene.gltf(filepath=str(path), export_format=GLTF[ext])
    else:
        bpy.ops.export_scene.fbx(filepath=str(path), add_leaf_bones=False)


# --- reading a file back ---------------------------------------------------------------

def fcurves(action):
    """The F-curves of an action: its own (Blender 4.2) or its layers' (4.4+, slotted)."""
    if hasattr(action, "fcurves"):
        return list(action.fcurves)
    return [curve for layer in action.layers for strip in layer.strips
            for bag in strip.channelbags for curve in bag.fcurves]


def import_file(path):
    """Open or import a file into an empty scene, as a user would read it."""
    ext = os.path.splitext(str(path))[1]
    if ext == ".blend":
        bpy.ops.wm.open_mainfile(filepath=str(path))
        return
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    if ext in GLTF:
        bpy.ops.import_scene.gltf(filepath=str(path), disable_bone_shape=True)
    else:
        bpy.ops.import_scene.fbx(filepath=str(path))


def evaluated_positions(obj):
    mesh = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    values = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", values)
    return values.reshape(-1, 3) @ np.asarray(obj.matrix_world)[:3, :3].T


def read_back(path):
    """What a file holds of the rig: counts, as a JSON-able dict."""
    import_file(path)
    objects = bpy.data.objects
    body = objects["Body"]
    rigs = [obj for obj in objects if obj.type == 'ARMATURE']
    rig = rigs[0] if rigs else None
    groups = {}
    weights = np.zeros((len(body.data.vertices), len(body.vertex_groups)))
    for vertex in body.data.vertices:
        for element in vertex.groups:
            weights[vertex.index, element.group] = element.weight
    for group in body.vertex_groups:
        groups[group.name] = int((weights[:, group.index] > 0).sum())
    action = rig.animation_data.action if rig is not None and rig.animation_data else None
    summary = dict(
        faces=len(body.data.polygons), types=sorted(obj.type for obj in objects),
        armatures=len(rigs), bones=sorted(bone.name for bone in rig.data.bones) if rig else [],
        groups=groups, worst_weight_sum=float(np.abs(weights.sum(axis=1) - 1).max()),
        modifiers=[(m.type, m.object.name if getattr(m, "object", None) else None)
                   for m in body.modifiers],
        parent=body.parent.name if body.parent else None,
        shape_keys=[key.name for key in body.data.shape_keys.key_blocks]
        if body.data.shape_keys else [],
        rig_parent=rig.parent.name if rig is not None and rig.parent else None,
        actions=len(bpy.data.actions), action=action is not None,
        keyframes=0, frame_range=[0.0, 0.0], moved_by_action=0.0, moved_by_pose=0.0)
    if action is not None:
        keys = [point.co.x for curve in fcurves(action) for point in curve.keyframe_points]
        summary.update(keyframes=len(keys), frame_range=[min(keys), max(keys)])
        scene = bpy.context.scene
        scene.frame_set(int(round(min(keys))))
        rest = evaluated_positions(body)
        scene.frame_set(int(round(max(keys))))
        bent = evaluated_positions(body)
        summary["moved_by_action"] = float(np.linalg.norm(bent - rest, axis=1).max())
    if rig is not None:
        if rig.animation_data is not None:
            rig.animation_data.action = None
        for bone in rig.pose.bones:
            bone.rotation_mode = 'XYZ'
            bone.rotation_euler = (0.0, 0.0, 0.0)
        bpy.context.view_layer.update()
        rest = evaluated_positions(body)
        top = max(rig.pose.bones, key=lambda bone: len(bone.parent_recursive))
        top.rotation_euler = (BEND, 0.0, 0.0)
        bpy.context.view_layer.update()
        summary["moved_by_pose"] = float(np.linalg.norm(evaluated_positions(body) - rest,
                                                        axis=1).max())
    return summary
