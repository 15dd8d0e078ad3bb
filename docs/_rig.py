"""The rigged cylinder of the deform figure, tests and render check, and its ideal.

Shared by ``docs/figure_deform.py``, ``tests/blender/test_deform_export.py`` and
``tools/check_deform_render.py`` (each puts ``docs/`` on ``sys.path``): a capped
cylinder along z with a two-bone armature whose upper bone bends about x; the
evaluated arrays of an object; and the **ideal** of a deforming result, the
static run (same settings) on a copy of the cage deformed as the object's
deformers have it now.  Blender and numpy only.
"""

import math

import bpy  # before numpy

import numpy as np


def select_only(obj):
    """Select exactly ``obj`` and make it active."""
    bpy.context.view_layer.update()  # bases of newly linked objects exist only after
    for other in bpy.context.view_layer.objects:
        other.select_set(other == obj)
    bpy.context.view_layer.objects.active = obj


def cylinder_mesh(name="Cylinder", segments=24, rings=16, radius=0.5, height=4.0):
    """A capped cylinder along z from 0 to ``height``: ``rings`` rows of quads, two n-gon caps."""
    verts = [(radius * math.cos(2 * math.pi * i / segments),
              radius * math.sin(2 * math.pi * i / segments), height * j / rings)
             for j in range(rings + 1) for i in range(segments)]
    faces = [(j * segments + i, j * segments + (i + 1) % segments,
              (j + 1) * segments + (i + 1) % segments, (j + 1) * segments + i)
             for j in range(rings) for i in range(segments)]
    faces += [tuple(reversed(range(segments))),
              tuple(rings * segments + i for i in range(segments))]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    return mesh


def add_rigged_cylinder(name="Cylinder", rig_name="Rig", bend=90.0, keyframes=None,
                        location=(0.0, 0.0, 0.0), segments=24, rings=16, radius=0.5,
                        height=4.0):
    """A capped cylinder with a two-bone armature; the upper bone bent ``bend`` degrees.

    The vertices of the middle 30 % of the height are shared between the bones
    linearly.  ``keyframes`` (``{frame: degrees}``) animates the bend instead.
    The cylinder is selected and active.

    Returns
    -------
    bpy.types.Object
        The cylinder (its armature is ``bpy.data.objects[rig_name]``).
    """
    mesh = cylinder_mesh(name, segments, rings, radius, height)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.collection.objects.link(obj)
    armature = bpy.data.armatures.new(rig_name)
    rig = bpy.data.objects.new(rig_name, armature)
    bpy.context.collection.objects.link(rig)
    obj.location = rig.location = location
    select_only(rig)
    bpy.ops.object.mode_set(mode='EDIT')
    lower = armature.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, 0), (0, 0, height / 2)
    upper = armature.edit_bones.new("upper")
    upper.head, upper.tail = (0, 0, height / 2), (0, 0, height)
    upper.parent, upper.use_connect = lower, True
    bpy.ops.object.mode_set(mode='OBJECT')
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    share = np.clip((co[2::3] - height / 2) / (0.3 * height) + 0.5, 0, 1)
    below, above = obj.vertex_groups.new(name="lower"), obj.vertex_groups.new(name="upper")
    for i, w in enumerate(share):
        if w < 1:
            below.add([i], float(1 - w), 'REPLACE')
        if w > 0:
            above.add([i], float(w), 'REPLACE')
    obj.modifiers.new("Armature", 'ARMATURE').object = rig
    bone = rig.pose.bones["upper"]
    bone.rotation_mode = 'XYZ'
    if keyframes:
        for frame, angle in sorted(keyframes.items()):
            bone.rotation_euler = (math.radians(angle), 0, 0)
            bone.keyframe_insert("rotation_euler", frame=frame)
    else:
        bone.rotation_euler = (math.radians(bend), 0, 0)
    select_only(obj)
    return obj


def set_bend(rig, degrees):
    """Bend the rig's upper bone (about x) to ``degrees``."""
    rig.pose.bones["upper"].rotation_euler = (math.radians(degrees), 0, 0)
    bpy.context.view_layer.update()


# --- measuring --------------------------------------------------------------------------

def mesh_arrays(mesh):
    """Positions (V, 3), corner normals (C, 3) and corner vertices (C,) of a mesh."""
    p = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", p)
    n = np.empty(len(mesh.loops) * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", n)
    cv = np.empty(len(mesh.loops), np.int32)
    mesh.loops.foreach_get("vertex_index", cv)
    return p.reshape(-1, 3), n.reshape(-1, 3), cv


def evaluated(obj):
    """:func:`mesh_arrays` of the object as the depsgraph evaluates it now (object space)."""
    return mesh_arrays(obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data)


def deformed_cage(obj, name="Deformed cage"):
    """A new object (linked, at ``obj``'s place) whose mesh is ``obj``'s cage as its
    deformers have it now: the evaluated mesh with the Subdivision Shading modifier off."""
    from subdivision_shading import deform
    modifier = deform.modifier_of(obj)
    if modifier is not None:
        modifier.show_viewport = False
    try:
        mesh = bpy.data.meshes.new_from_object(
            obj.evaluated_get(bpy.context.evaluated_depsgraph_get()))
    finally:
        if modifier is not None:
            modifier.show_viewport = True
    copy = bpy.data.objects.new(name, mesh)
    bpy.context.collection.objects.link(copy)
    copy.matrix_world = obj.matrix_world
    return copy


def ideal(obj, keep=False, **settings):
    """The ideal of ``obj``'s deforming result: the static run (``settings``) on a copy
    of its deformed cage.

    Returns
    -------
    (positions, corner normals, corner vertices), or the copy itself with ``keep``
    """
    active = bpy.context.view_layer.objects.active
    copy = deformed_cage(obj, "Ideal")
    select_only(copy)
    done = bpy.ops.object.subdivision_shading(deform_mode='STATIC', **settings)
    assert done == {'FINISHED'}, done
    if keep:
        if active is not None:
            select_only(active)
        return copy
    arrays = evaluated(copy)
    bpy.data.objects.remove(copy)
    if active is not None:
        select_only(active)
    return arrays


def angles(got, want):
    """Angles in degrees between rows of two arrays of vectors."""
    cos = np.sum(got * want, axis=1) / (np.linalg.norm(got, axis=1) * np.linalg.norm(want, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
