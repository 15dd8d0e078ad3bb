"""The Subdivision Shading panel in the 3D View sidebar, and its menus.

Layout only: Blender's own way, the essentials first (Scheme, Levels, Normal
Level, Blend Factor, then Apply and Live), the rest in sub-panels closed by
default (``UILayout.panel``, Blender 4.2+): Subdivision, Normals, Blend,
Viewport.  The operator's redo panel draws the same layout
(:func:`draw_settings`).  Labels are short enough for the sidebar's default
width; each setting's tooltip is its property's description.
"""

import bpy

from . import cage, preferences
from .ops_subdiv import SCHEMES

#: Sub-panels of the settings, in order: (id suffix, header).
SECTIONS = (
    ("subdivision", "Subdivision"),
    ("normals", "Normals"),
    ("blend", "Blend"),
    ("viewport", "Viewport"),
)


def draw_essentials(layout, props):
    """Scheme, Levels, Normal Level and Blend Factor: what most runs change."""
    col = layout.column()
    col.prop(props, "scheme")
    col.prop(props, "levels")
    col.prop(props, "normal_level")
    col.prop(props, "blend_factor")


def draw_subdivision(layout, props):
    """Geometry, the limit surface, boundary and UV rules, creases and sharp edges."""
    col = layout.column()
    col.prop(props, "geometry")
    col.prop(props, "deform_mode", text="Deform")
    row = col.row()
    row.active = props.scheme != 'BUTTERFLY'  # Butterfly interpolates: already on its limit
    row.prop(props, "use_limit_surface", text="Limit Surface")
    row = col.row()
    row.active = props.scheme == 'CATMULL_CLARK'
    row.prop(props, "boundary_smooth", text="Boundary")
    row = col.row()
    row.active = props.scheme != 'BUTTERFLY'
    row.prop(props, "uv_smooth", text="UVs")
    col = layout.column(heading="Use")
    col.prop(props, "use_creases", text="Creases")
    col.prop(props, "use_sharp_edges", text="Sharp Edges")
    col = layout.column(heading="Join")
    col.prop(props, "join_split_vertices", text="Split Vertices")


def draw_normals(layout, props):
    """How the base normals are weighted and how masks average them."""
    col = layout.column()
    col.prop(props, "normal_weighting", text="Weighting")
    col.prop(props, "averaging")
    sub = col.column()
    sub.active = props.averaging == 'SPHERICAL'
    sub.prop(props, "spherical_tolerance")
    sub.prop(props, "spherical_iterations")


def draw_blend(layout, props):
    """Where the subdivided normals are blended with the surface normals."""
    col = layout.column()
    col.prop(props, "blend_source", text="Source")
    row = col.row()
    row.active = props.blend_source == 'ATTRIBUTE'
    row.prop(props, "blend_attribute", text="Attribute", icon='GROUP_VERTEX')
    col.prop(props, "blend_interpolation", text="Interpolation")
    col.prop(props, "store_blend_weights", text="Store Weights")


def draw_viewport(layout, props):
    """The visualisation written after a run."""
    layout.column().prop(props, "visualize")


_DRAW = {"subdivision": draw_subdivision, "normals": draw_normals, "blend": draw_blend,
         "viewport": draw_viewport}


def draw_settings(layout, props, prefix="SUBDIVISION_SHADING"):
    """Lay out every Subdivision Shading setting: the essentials, then sub-panels.

    Used by the sidebar panel (an object's stored properties) and by the
    operator's redo panel (the operator's own properties).

    Parameters
    ----------
    layout : bpy.types.UILayout
    props : properties.SettingsMixin
    prefix : str
        Makes the sub-panels' ids unique per place (their open state is kept per id).

    Returns
    -------
    dict of str to UILayout or None
        See :func:`draw_sections`.
    """
    layout.use_property_split = True
    layout.use_property_decorate = False
    draw_essentials(layout, props)
    return draw_sections(layout, props, prefix)


def draw_sections(layout, props, prefix):
    """The closed-by-default sub-panels (see :func:`draw_settings`).

    Returns
    -------
    dict of str to UILayout or None
        The body of every sub-panel (None where it is closed), by section id.
    """
    bodies = {}
    for section, header_text in SECTIONS:
        header, body = layout.panel(f"{prefix}_{section}", default_closed=True)
        header.label(text=header_text)
        if body is not None:
            _DRAW[section](body, props)
        bodies[section] = body
    return bodies


#: Characters of one label line at the sidebar's default width (measured in the
#: real window: 34 fit, the status line of 57 did not).
LINE_CHARACTERS = 34


def wrapped(text, width=LINE_CHARACTERS):
    """A long text as lines of at most ``width`` characters, broken at spaces
    (a longer word stands on a line of its own)."""
    lines = []
    for word in text.split():
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return lines


#: Modifiers that move vertices without changing the topology: after a run they
#: act on the subdivided mesh, whose shading normals were computed at rest.
DEFORM_MODIFIERS = frozenset({
    'ARMATURE', 'LATTICE', 'CURVE', 'MESH_DEFORM', 'SURFACE_DEFORM', 'HOOK', 'CAST',
    'SIMPLE_DEFORM', 'SMOOTH', 'CORRECTIVE_SMOOTH', 'LAPLACIANSMOOTH', 'LAPLACIANDEFORM',
    'WARP', 'WAVE', 'DISPLACE', 'SHRINKWRAP', 'MESH_CACHE', 'MESH_SEQUENCE_CACHE'})

#: Larger results are not hashed on every redraw (about 3 ms per 500k corners);
#: Apply still checks them.
EDIT_CHECK_MAX_CORNERS = 2_000_000


def panel_warnings(obj, props, limit):
    """Short lines the artist should see before pressing Apply.

    Parameters
    ----------
    obj : bpy.types.Object
        A mesh object (only read).
    props : properties.SettingsMixin
        Its stored settings.
    limit : int
        The largest output allowed, in faces (the preferences).

    Returns
    -------
    list of (str, str)
        ``(text, icon)``; each text fits the sidebar's default width.
    """
    warnings = []
    deformed = any(m.type in DEFORM_MODIFIERS for m in obj.modifiers) or (
        obj.parent is not None and obj.parent_type in {'ARMATURE', 'LATTICE'})
    keys = obj.data.shape_keys
    if props.deform_mode == 'STATIC' and (
            deformed or (keys is not None and len(keys.key_blocks) > 1)):
        text = ("Deformed: set Deform to Follow" if bpy.app.version >= (4, 5, 0)
                else "Deformed: shading follows roughly")
        warnings.append((text, 'ARMATURE_DATA'))
    source = cage.source_mesh(obj)
    faces = SCHEMES[props.scheme].faces_after(len(source.polygons), len(source.loops),
                                              props.levels)
    if faces > limit:
        warnings.append((f"Too large: {faces:,} faces", 'ERROR'))
    if (cage.cage_of(obj) is not None and len(obj.data.loops) <= EDIT_CHECK_MAX_CORNERS
            and cage.edited_message(obj) is not None):
        warnings.append(("Result edited: Apply would refuse", 'ERROR'))
    return warnings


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
        layout.use_property_split = True
        layout.use_property_decorate = False
        draw_essentials(layout, props)
        row = layout.row(align=True)
        row.scale_y = 1.3
        row.operator("object.subdivision_shading", text="Apply")
        row.prop(props, "live", toggle=True, icon='REC')
        if props.status:
            icon = 'ERROR' if props.status.startswith("Error") else 'INFO'
            for number, line in enumerate(wrapped(props.status)):
                layout.label(text=line, icon=icon if number == 0 else 'BLANK1')
        for text, icon in panel_warnings(obj, props, preferences.max_output_faces(context)):
            layout.label(text=text, icon=icon)
        draw_cage(layout, props)
        bodies = draw_sections(layout, props, "SUBDIVISION_SHADING_PT")
        if bodies["viewport"] is not None:
            draw_viewport_buttons(bodies["viewport"])


def draw_cage(layout, props):
    """The object's cage: its size and the Restore, Edit and Keep buttons."""
    box = layout.box()
    cage_mesh = props.cage
    if cage_mesh is None:
        box.label(text="No cage yet (Apply keeps one)", icon='MESH_DATA')
        return
    box.label(text=f"Cage: {len(cage_mesh.polygons):,} faces", icon='MESH_DATA')
    row = box.row(align=True)
    row.operator("object.subdivision_shading_restore_cage", text="Restore", icon='LOOP_BACK')
    row.operator("object.subdivision_shading_edit_cage", text="Edit", icon='EDITMODE_HLT')
    row.operator("object.subdivision_shading_keep_result", text="Keep", icon='CHECKMARK')


def draw_viewport_buttons(layout):
    """The Show buttons: Solid mode with attribute colours, or back to materials."""
    split = layout.split(factor=0.4)
    split.alignment = 'RIGHT'
    split.label(text="Show")
    row = split.row(align=True)
    for kind, text in (('BLEND_WEIGHTS', "Weights"), ('NORMAL_ANGLE', "Angle"),
                       ('NONE', "Material")):
        row.operator("view3d.subdivision_shading_show", text=text).kind = kind


def draw_editing(layout, props):
    """Edit Mode: Finish re-applies when the cage is being edited."""
    if not props.editing_cage:
        layout.label(text="Runs in Object Mode", icon='INFO')
        return
    layout.label(text="Editing the cage", icon='EDITMODE_HLT')
    layout.operator("object.subdivision_shading_edit_cage", text="Finish and Apply",
                    icon='CHECKMARK')


class VIEW3D_MT_subdivision_shading(bpy.types.Menu):
    """Subdivision Shading and its cage operators (Object menu and context menu)."""

    bl_label = "Subdivision Shading"
    bl_idname = "VIEW3D_MT_subdivision_shading"

    def draw(self, context):
        layout = self.layout
        layout.operator("object.subdivision_shading", text="Subdivision Shading")
        layout.separator()
        layout.operator("object.subdivision_shading_restore_cage")
        layout.operator("object.subdivision_shading_edit_cage")
        layout.operator("object.subdivision_shading_keep_result")


def draw_object_menu_entry(self, context):
    """Appended to the 3D Viewport's Object menu and object context menu."""
    self.layout.separator()
    self.layout.menu(VIEW3D_MT_subdivision_shading.bl_idname, icon='MOD_SUBSURF')


#: Blender's menus that get the entry (F3 finds operators through menus).
HOST_MENUS = ("VIEW3D_MT_object", "VIEW3D_MT_object_context_menu")

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(
    (VIEW3D_PT_subdivision_shading, VIEW3D_MT_subdivision_shading))


def register():
    """Register the panel and the menu, and add the menu to Blender's Object menus."""
    _register_classes()
    for name in HOST_MENUS:
        getattr(bpy.types, name).append(draw_object_menu_entry)


def unregister():
    """Remove the menu entries, then unregister."""
    for name in HOST_MENUS:
        getattr(bpy.types, name).remove(draw_object_menu_entry)
    _unregister_classes()
