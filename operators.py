"""The operators: thin classes that check the context and hand over to the run.

``OBJECT_OT_subdivision_shading`` (Apply) calls :func:`run.apply`; Restore
Cage, Keep Result and Edit Cage act on :mod:`cage`; the Show operator
switches a 3D View to the colours :mod:`visualize` writes.  Each ``poll``
says why it cannot run (``poll_message_set``), shown as the button's tooltip.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty

import numpy as np

from . import cage, deform, run, visualize
from .panels import draw_settings
from .properties import SettingsMixin


# --- Context checks -------------------------------------------------------------

def poll_problem(context):
    """Why the operator cannot run in this context, or None.

    Returns
    -------
    str or None
    """
    if context.mode != 'OBJECT':
        return "Only available in Object Mode"
    if not any(obj.type == 'MESH' for obj in getattr(context, "selected_objects", ())):
        return "Select at least one mesh object"
    return None


def poll_with_message(cls, problem):
    """What an operator's ``poll`` returns for ``problem`` (a reason, or None).

    A reason becomes the disabled button's tooltip (``poll_message_set``).
    """
    if problem is not None:
        cls.poll_message_set(problem)
        return False
    return True


def settings_source(context):
    """The object whose stored settings the UI call uses.

    Returns
    -------
    bpy.types.Object or None
        The active object if it is a mesh, else the first selected mesh.
    """
    active = context.active_object
    if active is not None and active.type == 'MESH':
        return active
    return next((obj for obj in context.selected_objects if obj.type == 'MESH'), None)


def report_all(operator, reports):
    """Give every ``(level, text)`` report to the operator, in order."""
    for level, message in reports:
        operator.report({level}, message)


class OBJECT_OT_subdivision_shading(SettingsMixin, bpy.types.Operator):
    """Subdivide the selected meshes and shade them with subdivided vertex normals"""

    bl_idname = "object.subdivision_shading"
    bl_label = "Subdivision Shading"
    bl_options = {'REGISTER', 'UNDO'}

    keep_cage: BoolProperty(
        name="Keep Cage",
        description=(
            "Keep each object's original mesh (its cage, saved in the .blend) so a "
            "later run, a changed setting or Restore Cage starts from it; off makes "
            "the result final, like applying a modifier"
        ),
        default=True,
        options={'SKIP_SAVE'},
    )

    @classmethod
    def poll(cls, context):
        """Object Mode with at least one selected mesh."""
        return poll_with_message(cls, poll_problem(context))

    def invoke(self, context, event):
        """Take the settings stored on the active mesh object, then execute."""
        source = settings_source(context)
        if source is not None:
            run.copy_settings(source.subdivision_shading, self)
        return self.execute(context)

    def execute(self, context):
        """Subdivide every selected mesh, or none if any of them fails."""
        ok, reports = run.apply(context, list(context.selected_objects), self, self.keep_cage)
        report_all(self, reports)
        return {'FINISHED'} if ok else {'CANCELLED'}

    def draw(self, context):
        """Redo panel: the same layout as the sidebar panel."""
        draw_settings(self.layout, self, "SUBDIVISION_SHADING_OT")
        self.layout.prop(self, "keep_cage")


# --- The cage -------------------------------------------------------------------

def cage_objects(context):
    """Selected mesh objects that have a cage (the active one first)."""
    active = context.active_object
    objects = [obj for obj in context.selected_objects
               if obj.type == 'MESH' and cage.cage_of(obj) is not None]
    if active is not None and active in objects:
        objects.remove(active)
        objects.insert(0, active)
    return objects


def cage_poll_problem(context):
    """Why a cage operator cannot run, or None."""
    if context.mode != 'OBJECT':
        return "Only available in Object Mode"
    if not cage_objects(context):
        return "No selected object has a cage (run Subdivision Shading first)"
    return None


class CageOperator:
    """Shared parts of Restore Cage and Keep Result: poll, and one action per cage."""

    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        """Object Mode, and a selected object with a cage."""
        return poll_with_message(cls, cage_poll_problem(context))

    def each_cage(self, context, action, done, skip=None):
        """Call ``action(obj)`` once per cage of the selected objects, then report.

        Objects sharing a mesh share its cage: the first one handles it.
        Objects for which ``skip(obj)`` is true are left out.
        """
        names = []
        for obj in cage_objects(context):
            if skip is not None and skip(obj):
                continue
            if cage.cage_of(obj) is not None:
                action(obj)
                names.append(repr(obj.name))
        self.report({'INFO'}, f"{done} {', '.join(names)}")
        return {'FINISHED'}


class OBJECT_OT_subdivision_shading_restore_cage(CageOperator, bpy.types.Operator):
    """Bring back the original mesh of the selected objects (their settings stay)"""

    bl_idname = "object.subdivision_shading_restore_cage"
    bl_label = "Restore Cage"

    def execute(self, context):
        """Restore every selected object's cage."""
        return self.each_cage(context, cage.restore, "Restored the cage of")


class OBJECT_OT_subdivision_shading_keep_result(CageOperator, bpy.types.Operator):
    """Make the subdivided mesh final: forget and delete the selected objects' cages"""

    bl_idname = "object.subdivision_shading_keep_result"
    bl_label = "Keep Result"

    @classmethod
    def poll(cls, context):
        """A cage operator's poll; not for objects that follow their deformation."""
        problem = cage_poll_problem(context)
        if problem is None and all(deform.is_deforming(obj) for obj in cage_objects(context)):
            problem = ("The result follows the deformation and is made every frame: set "
                       "Deform to Static and Apply to get a mesh to keep")
        return poll_with_message(cls, problem)

    def execute(self, context):
        """Release every selected object's cage (objects that follow their deformation
        are left as they are, with a WARNING)."""
        following = [obj.name for obj in cage_objects(context) if deform.is_deforming(obj)]
        if following:
            self.report({'WARNING'}, "Not kept (they follow their deformation; set Deform to "
                                     f"Static and Apply first): {', '.join(following)}")
        return self.each_cage(context, cage.keep_result, "Kept the subdivided mesh of",
                              skip=deform.is_deforming)


def edit_cage_poll_problem(context):
    """Why Edit Cage (start or finish) cannot run, or None."""
    obj = context.active_object
    if obj is None or obj.type != 'MESH':
        return "The active object is not a mesh"
    if context.mode == 'EDIT_MESH':
        if obj.subdivision_shading.editing_cage:
            return None
        return "Not editing a Subdivision Shading cage"
    if context.mode != 'OBJECT' or cage.cage_of(obj) is None:
        return "The active object has no cage (run Subdivision Shading first)"
    return None


class OBJECT_OT_subdivision_shading_edit_cage(bpy.types.Operator):
    """Edit the original mesh: restore the cage and enter Edit Mode; run again
    (Finish) to leave Edit Mode and re-apply the stored settings"""

    bl_idname = "object.subdivision_shading_edit_cage"
    bl_label = "Edit Cage"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        """The active object has a cage (Object Mode) or is being edited as one."""
        return poll_with_message(cls, edit_cage_poll_problem(context))

    def execute(self, context):
        """Start editing the cage, or finish and re-apply."""
        obj = context.active_object
        props = obj.subdivision_shading
        if context.mode == 'EDIT_MESH':
            bpy.ops.object.mode_set(mode='OBJECT')
            props.editing_cage = False
            ok, reports = run.apply(context, [obj], props)
            report_all(self, reports)
            return {'FINISHED'} if ok else {'CANCELLED'}
        cage.restore(obj)
        props.editing_cage = True
        bpy.ops.object.mode_set(mode='EDIT')
        self.report({'INFO'}, f"Editing the cage of '{obj.name}': Finish re-applies "
                              f"Subdivision Shading")
        return {'FINISHED'}


# --- Viewport visualisation -----------------------------------------------------

def show_poll_problem(context):
    """Why the Show operator cannot run, or None."""
    if getattr(context.space_data, "type", None) != 'VIEW_3D':
        return "Needs a 3D View"
    obj = context.active_object
    if obj is None or obj.type != 'MESH':
        return "Needs an active mesh object"
    return None


class VIEW3D_OT_subdivision_shading_show(bpy.types.Operator):
    """Show a Subdivision Shading visualisation in this 3D View (Solid, attribute colours)"""

    bl_idname = "view3d.subdivision_shading_show"
    bl_label = "Show Subdivision Shading Visualisation"
    bl_options = {'REGISTER', 'UNDO'}

    kind: EnumProperty(
        name="Show",
        description="What to show",
        items=(
            ('BLEND_WEIGHTS', "Blend Weights",
             "Blend weights, blue = surface normals, red = subdivided normals"),
            ('NORMAL_ANGLE', "Normal Angle",
             "Angle between surface and shading normals, blue = 0, red = largest"),
            ('NONE', "Material", "Back to material colours"),
        ),
        default='NORMAL_ANGLE',
        options={'SKIP_SAVE'},
    )

    @classmethod
    def poll(cls, context):
        """A 3D View and an active mesh object."""
        return poll_with_message(cls, show_poll_problem(context))

    def execute(self, context):
        """Make the attribute (if needed) and switch the viewport's colours."""
        shading = context.space_data.shading
        if self.kind == 'NONE':
            shading.color_type = 'MATERIAL'
            return {'FINISHED'}
        obj = context.active_object
        mesh = obj.data
        if mesh.is_editmode:
            self.report({'ERROR'}, f"'{obj.name}' is in Edit Mode; switch to Object Mode")
            return {'CANCELLED'}
        if self.kind == 'NORMAL_ANGLE':
            largest = visualize.write_normal_angle(mesh)
            self.report({'INFO'}, f"Normal angle on '{obj.name}': blue = 0°, red = "
                                  f"{np.degrees(largest):.2f}°")
        elif not visualize.show_blend_weights(mesh):
            self.report({'ERROR'}, (
                f"'{obj.name}' has no blend weights: apply Subdivision Shading "
                f"with Visualize 'Blend Weights' or Store Blend Weights first"))
            return {'CANCELLED'}
        visualize.show_attribute_colors(shading)
        return {'FINISHED'}


register, _unregister_classes = bpy.utils.register_classes_factory(
    (OBJECT_OT_subdivision_shading, OBJECT_OT_subdivision_shading_restore_cage,
     OBJECT_OT_subdivision_shading_keep_result, OBJECT_OT_subdivision_shading_edit_cage,
     VIEW3D_OT_subdivision_shading_show))


def unregister():
    """Unregister the operators and drop the cached results."""
    run.RESULTS.clear()
    _unregister_classes()
