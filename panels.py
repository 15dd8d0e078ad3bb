"""The Subdivision Shading panel in the 3D View sidebar."""

import bpy


def draw_settings(layout, props):
    """Lay out the Subdivision Shading properties.

    Used by the sidebar panel (an object's stored properties) and by the
    operator's redo panel (the operator's own properties).

    Parameters
    ----------
    layout : bpy.types.UILayout
    props : properties.SettingsMixin
    """
    layout.use_property_split = True
    layout.use_property_decorate = False

    col = layout.column()
    col.prop(props, "scheme")
    col.prop(props, "levels")
    col.prop(props, "geometry")
    row = col.row()
    row.active = props.scheme == 'CATMULL_CLARK'
    row.prop(props, "boundary_smooth")
    row = col.row()
    row.active = props.scheme != 'BUTTERFLY'
    row.prop(props, "uv_smooth")
    col.prop(props, "use_creases")
    col.prop(props, "use_sharp_edges")

    col = layout.column(heading="Normals")
    col.prop(props, "normal_level")
    col.prop(props, "normal_weighting")
    col.prop(props, "averaging")
    sub = col.column()
    sub.active = props.averaging == 'SPHERICAL'
    sub.prop(props, "spherical_tolerance")
    sub.prop(props, "spherical_iterations")

    col = layout.column(heading="Blend")
    col.prop(props, "blend_source")
    row = col.row()
    row.active = props.blend_source == 'ATTRIBUTE'
    row.prop(props, "blend_attribute", icon='GROUP_VERTEX')
    col.prop(props, "blend_interpolation")
    col.prop(props, "blend_factor")
    col.prop(props, "store_blend_weights")

    col = layout.column(heading="Viewport")
    col.prop(props, "visualize")


class VIEW3D_PT_subdivision_shading(bpy.types.Panel):
    """Settings of the active object and the button that applies them."""

    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Subdivision Shading"
    bl_label = "Subdivision Shading"

    def draw(self, context):
        """Draw the active mesh object's settings, the Apply button and its cage."""
        layout = self.layout
        obj = context.object
        if obj is None or obj.type != 'MESH':
            layout.label(text="Select a mesh object", icon='INFO')
            return
        props = obj.subdivision_shading
        if context.mode == 'EDIT_MESH':
            draw_editing(layout, props)
            return
        draw_settings(layout, props)
        layout.separator()
        row = layout.row(align=True)
        row.scale_y = 1.3
        row.operator("object.subdivision_shading", text="Apply")
        row.prop(props, "live", toggle=True, icon='REC')
        if props.status:
            icon = 'ERROR' if props.status.startswith("Error") else 'INFO'
            layout.label(text=props.status, icon=icon)
        draw_cage(layout, props)
        # Viewport visualisation (visualize.py): Solid mode, attribute colours.
        row = layout.row(align=True)
        row.label(text="Show")
        for kind, text in (('BLEND_WEIGHTS', "Weights"), ('NORMAL_ANGLE', "Angle"),
                           ('NONE', "Material")):
            row.operator("view3d.subdivision_shading_show", text=text).kind = kind


def draw_cage(layout, props):
    """The object's cage: its size and the Restore, Edit and Keep buttons."""
    box = layout.box()
    cage = props.cage
    if cage is None:
        box.label(text="No cage: Apply keeps the original mesh", icon='MESH_DATA')
        return
    box.label(text=f"Cage: {cage.name} ({len(cage.polygons):,} faces)", icon='MESH_DATA')
    row = box.row(align=True)
    row.operator("object.subdivision_shading_restore_cage", text="Restore", icon='LOOP_BACK')
    row.operator("object.subdivision_shading_edit_cage", text="Edit", icon='EDITMODE_HLT')
    row.operator("object.subdivision_shading_keep_result", text="Keep Result", icon='CHECKMARK')


def draw_editing(layout, props):
    """Edit Mode: Finish re-applies when the cage is being edited."""
    if not props.editing_cage:
        layout.label(text="Subdivision Shading runs in Object Mode", icon='INFO')
        return
    layout.label(text="Editing the cage", icon='EDITMODE_HLT')
    layout.operator("object.subdivision_shading_edit_cage", text="Finish and Apply",
                    icon='CHECKMARK')


register, unregister = bpy.utils.register_classes_factory(
    (VIEW3D_PT_subdivision_shading,))
