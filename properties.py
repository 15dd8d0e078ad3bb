"""Subdivision Shading settings, declared once for the operator and the object.

:class:`SettingsMixin` holds the annotated properties.  The operator
``OBJECT_OT_subdivision_shading`` and the property group
:class:`SubdivisionShadingProperties` (stored at ``Object.subdivision_shading``)
both inherit from it, so the two always have the same names and defaults.
The enum items and attribute names come from :mod:`names`; with Live on, a
changed setting re-applies the object through :func:`run.live_update`.
"""

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from . import deform, run
from .names import BLEND_WEIGHTS_ATTRIBUTE, DEFORM_MODE_ITEMS, VISUALIZE_ITEMS, enum_items

# Operator properties are not remembered between calls, so a script that
# calls the operator with EXEC gets the defaults for what it leaves out
# (the UI path copies the object's stored settings in ``invoke``).  On the
# property group the option changes nothing: the values are saved in files.
_OPTIONS = {'SKIP_SAVE'}


def blend_attribute_candidates(obj):
    """List the names that can serve as blend weights on an object.

    Parameters
    ----------
    obj : bpy.types.Object or None

    Returns
    -------
    list of (str, str)
        ``(name, description)`` for every float point attribute that is not
        internal (name starting with ``.``) and every vertex group.
    """
    if obj is None or obj.type != 'MESH':
        return []
    candidates = [
        (attribute.name, "Float point attribute")
        for attribute in obj.data.attributes
        if attribute.domain == 'POINT' and attribute.data_type == 'FLOAT'
        and not attribute.name.startswith(".")
    ]
    candidates += [(group.name, "Vertex group") for group in obj.vertex_groups]
    return candidates


def _search_blend_attribute(_props, context, _edit_text):
    """Search callback of ``blend_attribute``: candidates on the active object."""
    return blend_attribute_candidates(getattr(context, "object", None))


def _setting_changed(props, context):
    """Update callback of every setting: with Live on, re-apply the object."""
    if run.live_suspended() or not isinstance(props, SubdivisionShadingProperties):
        return
    if props.live:
        run.live_update(props.id_data, context)


def _cage_changed(props, _context):
    """Update callback of ``cage``: Restore, Edit and Keep Result forget it, and an
    object that no longer has its own mesh as cage loses the deforming result."""
    deform.cage_changed(props.id_data)


class DeformMixin:
    """Settings of the deforming result (deform.py), shared by operator and object.

    Declared apart from :class:`SettingsMixin` (and listed in
    ``names.DEFORM_SETTING_NAMES``, not ``SETTING_NAMES``) until the panel
    lays them out; :func:`run.copy_settings` copies them too.
    """

    deform_mode: EnumProperty(
        name="Deform",
        description=(
            "How an object whose mesh deforms (armature, lattice, shape keys, modifiers) "
            "is subdivided"
        ),
        items=DEFORM_MODE_ITEMS,
        default='AUTO',
        options=_OPTIONS,
        update=_setting_changed,
    )


class SettingsMixin(DeformMixin):
    """The annotated Subdivision Shading properties, shared by operator and object."""

    scheme: EnumProperty(
        name="Scheme",
        description="Subdivision scheme for positions and normals",
        items=enum_items("scheme"),
        default='CATMULL_CLARK',
        options=_OPTIONS,
        update=_setting_changed,
    )
    levels: IntProperty(
        name="Levels",
        description="Number of subdivision steps",
        default=2, min=1, soft_max=5, max=8,
        options=_OPTIONS,
        update=_setting_changed,
    )
    normal_level: IntProperty(
        name="Normal Level",
        description=(
            "Subdivision level at which the base normals are computed from the "
            "faces, then subdivided like positions from there on; the paper "
            "found 1 often looks best. Must not exceed Levels"
        ),
        default=0, min=0, max=8,
        options=_OPTIONS,
        update=_setting_changed,
    )
    normal_weighting: EnumProperty(
        name="Normal Weighting",
        description="How face normals are weighted into the base vertex normals",
        items=enum_items("normal_weighting"),
        default='AUTO',
        options=_OPTIONS,
        update=_setting_changed,
    )
    averaging: EnumProperty(
        name="Averaging",
        description="How the subdivision masks average normals",
        items=enum_items("averaging"),
        default='LINEAR',
        options=_OPTIONS,
        update=_setting_changed,
    )
    spherical_tolerance: FloatProperty(
        name="Tolerance",
        description="Angle (radians) at which the spherical average stops iterating",
        default=1e-6, min=1e-9, max=1e-2, precision=6,
        options=_OPTIONS,
        update=_setting_changed,
    )
    spherical_iterations: IntProperty(
        name="Iterations",
        description="Maximum number of iterations of the spherical average",
        default=20, min=1, max=200,
        options=_OPTIONS,
        update=_setting_changed,
    )
    blend_source: EnumProperty(
        name="Blend Source",
        description=(
            "Where the subdivided normals are blended with the normals of the "
            "subdivided surface"
        ),
        items=enum_items("blend_source"),
        default='ALL',
        options=_OPTIONS,
        update=_setting_changed,
    )
    blend_attribute: StringProperty(
        name="Blend Attribute",
        description="Float point attribute or vertex group holding the blend weights",
        default="",
        search=_search_blend_attribute,
        search_options={'SORT', 'SUGGESTION'},
        options=_OPTIONS,
        update=_setting_changed,
    )
    blend_interpolation: EnumProperty(
        name="Blend Interpolation",
        description="How the blend weights are carried to the subdivided vertices",
        items=enum_items("blend_interpolation"),
        default='LINEAR',
        options=_OPTIONS,
        update=_setting_changed,
    )
    blend_factor: FloatProperty(
        name="Blend Factor",
        description=(
            "1 gives subdivision shading, 0 the surface normals, values below 0 "
            "exaggerated shading (paper section 4.2, Fig. 6)"
        ),
        default=1.0, min=-10.0, max=10.0, soft_min=-2.0, soft_max=2.0,
        options=_OPTIONS,
        update=_setting_changed,
    )
    use_limit_surface: BoolProperty(
        name="Use Limit Surface",
        description=(
            "Place vertices on the limit surface and shade with the limit of the "
            "subdivided normals, as the Subdivision Surface modifier's option of that name "
            "(Catmull-Clark and Loop; Butterfly surfaces already pass through their vertices)"
        ),
        default=True,
        options=_OPTIONS,
        update=_setting_changed,
    )
    boundary_smooth: EnumProperty(
        name="Boundary Smooth",
        description="Controls how open boundaries are smoothed (Catmull-Clark only)",
        items=enum_items("boundary_smooth"),
        default='ALL',
        options=_OPTIONS,
        update=_setting_changed,
    )
    uv_smooth: EnumProperty(
        name="UV Smooth",
        description="How UV maps follow the subdivision (the modifier's setting of that name)",
        items=enum_items("uv_smooth"),
        default='PRESERVE_BOUNDARIES',
        options=_OPTIONS,
        update=_setting_changed,
    )
    use_creases: BoolProperty(
        name="Use Creases",
        description=(
            "Use the mesh's edge and vertex creases as semi-sharp creases "
            "(Catmull-Clark as the Subdivision Surface modifier does; Loop and Butterfly too)"
        ),
        default=True,
        options=_OPTIONS,
        update=_setting_changed,
    )
    use_sharp_edges: BoolProperty(
        name="Use Sharp Edges",
        description=(
            "Keep edges marked sharp (and faces shaded flat, unless every face is) sharp: "
            "each side gets its own subdivided normals"
        ),
        default=True,
        options=_OPTIONS,
        update=_setting_changed,
    )
    join_split_vertices: BoolProperty(
        name="Join Split Vertices",
        description=(
            "Join vertices at the same position first (files split a mesh along its hard "
            "edges and UV seams), so the pieces are subdivided as one closed surface; the "
            "joined edges where the normals differ stay sharp (with Use Sharp Edges)"
        ),
        default=True,
        options=_OPTIONS,
        update=_setting_changed,
    )
    geometry: EnumProperty(
        name="Geometry",
        description="Subdivide the positions, or keep them on the coarse faces",
        items=enum_items("geometry"),
        default='SMOOTH',
        options=_OPTIONS,
        update=_setting_changed,
    )
    store_blend_weights: BoolProperty(
        name="Store Blend Weights",
        description=(
            f"Write the final blend weights as the float point attribute "
            f"\"{BLEND_WEIGHTS_ATTRIBUTE}\""
        ),
        default=False,
        options=_OPTIONS,
        update=_setting_changed,
    )
    # Viewport visualisation (visualize.py): not an engine setting.
    visualize: EnumProperty(
        name="Visualize",
        description=(
            "After a run, write a colour attribute to look at in Solid mode with "
            "attribute colours (the panel's Show buttons switch the viewport)"
        ),
        items=VISUALIZE_ITEMS,
        default='NONE',
        options=_OPTIONS,
        update=_setting_changed,
    )


class SubdivisionShadingProperties(SettingsMixin, bpy.types.PropertyGroup):
    """Subdivision Shading settings stored on an object (last used or to use),
    and its cage (see cage.py)."""

    live: BoolProperty(
        name="Live",
        description=(
            "Re-apply at once whenever a setting changes, like a modifier "
            "(each run starts from the cage)"
        ),
        default=False,
        update=_setting_changed,  # turning Live on applies at once
    )
    cage: PointerProperty(
        type=bpy.types.Mesh,
        name="Cage",
        description="The original mesh this object was subdivided from",
        options={'HIDDEN'},
        update=_cage_changed,
    )
    result_digest: StringProperty(
        name="Result Digest",
        description="Content hash of the mesh the last run wrote (edits since are detected)",
        options={'HIDDEN'},
    )
    result_topology: StringProperty(
        name="Result Topology",
        description="Signature of the last run's output topology (a re-run may keep it)",
        options={'HIDDEN'},
    )
    result_data: StringProperty(
        name="Result Data",
        description="Signature of the last run's output data (a reblend keeps it)",
        options={'HIDDEN'},
    )
    result_name: StringProperty(
        name="Result Name",
        description="Name of the mesh the last run wrote (another mesh given to the object "
                    "is not overwritten, nor deleted by Restore Cage)",
        options={'HIDDEN'},
    )
    editing_cage: BoolProperty(
        name="Editing Cage",
        description="The object's cage is being edited (Edit Cage); Finish re-applies",
        default=False,
        options={'HIDDEN'},
    )
    status: StringProperty(
        name="Status",
        description="Outcome of the last Live run",
        options={'HIDDEN'},
    )


_register_classes, _unregister_classes = bpy.utils.register_classes_factory(
    (SubdivisionShadingProperties,))


def register():
    """Register the property group and attach it to every object."""
    _register_classes()
    bpy.types.Object.subdivision_shading = PointerProperty(
        type=SubdivisionShadingProperties,
        name="Subdivision Shading",
        description="Subdivision Shading settings of this object",
    )


def unregister():
    """Detach the property group from objects and unregister it."""
    del bpy.types.Object.subdivision_shading
    _unregister_classes()
