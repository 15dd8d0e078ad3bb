"""Names shared by the Blender side: attribute names, setting names, enum items.

No bpy here.  The enum identifiers are the engine's (``ops_subdiv.CHOICES``
and ``ops_subdiv.facevarying.UV_SMOOTH``); this module gives each of them the
label and tooltip the UI shows, and :func:`enum_items` refuses (at import)
an identifier the engine does not know or one left without text, so the two
cannot drift apart (``tests/blender/test_names.py`` checks it too).
"""

from .ops_subdiv import CHOICES
from .ops_subdiv.facevarying import UV_SMOOTH

# --- Mesh attributes ------------------------------------------------------------

POSITION = "position"
CORNER_VERT = ".corner_vert"
CORNER_EDGE = ".corner_edge"
EDGE_VERTS = ".edge_verts"
MATERIAL_INDEX = "material_index"
SHARP_FACE = "sharp_face"
SHARP_EDGE = "sharp_edge"
CREASE_EDGE = "crease_edge"
CREASE_VERT = "crease_vert"
#: Blender 4.5+ stores custom normals as this float vector attribute (compat.py).
CUSTOM_NORMAL = "custom_normal"

#: The float point attribute written when ``store_blend_weights`` is on.
BLEND_WEIGHTS_ATTRIBUTE = "subdivision_shading_blend"
#: The colour attributes the viewport visualisation writes (visualize.py).
BLEND_WEIGHTS_COLORS = "ss_blend_weights"
NORMAL_ANGLE_COLORS = "ss_normal_angle"
VISUALIZE_ATTRIBUTES = (BLEND_WEIGHTS_COLORS, NORMAL_ANGLE_COLORS)

#: Attribute names a result has or may get: a vertex group of one of these names
#: would clobber it (a run refuses such names before writing; so are internal
#: ``.`` names and the mesh's own attribute and UV map names).
RESERVED_NAMES = (POSITION, CUSTOM_NORMAL, MATERIAL_INDEX, SHARP_FACE, SHARP_EDGE, CREASE_EDGE,
                  CREASE_VERT, BLEND_WEIGHTS_ATTRIBUTE, *VISUALIZE_ATTRIBUTES)

# --- Enum items: (identifier, label, description) ------------------------------

#: Label and tooltip of every choice, per setting, in the order the UI lists them.
_CHOICE_TEXT = {
    "scheme": {
        "LOOP": ("Loop", "Loop subdivision: approximating, for triangles "
                         "(other faces are triangulated first)"),
        "BUTTERFLY": ("Butterfly", "Modified Butterfly subdivision: interpolating, for "
                                   "triangles (other faces are triangulated first)"),
        "CATMULL_CLARK": ("Catmull-Clark",
                          "Catmull-Clark subdivision: any polygons in, quads out"),
    },
    "normal_weighting": {
        "AUTO": ("Auto", "Keep the mesh's own custom normals (an import's or an artist's) as the "
                         "base normals when it has any that are not just its face normals and "
                         "Normal Level is 0; otherwise Angle"),
        "ANGLE": ("Angle", "Weight each face normal by the face's corner angle at the vertex"),
        "AREA": ("Area", "Weight each face normal by the face's area"),
        "UNIFORM": ("Uniform", "Give every face around the vertex the same weight"),
        "CUSTOM": ("Custom", "Use the mesh's existing custom (corner) normals, averaged per "
                             "vertex; only with Normal Level 0"),
    },
    "averaging": {
        "LINEAR": ("Linear", "Normalize the weighted sum of the normals"),
        "SPHERICAL": ("Spherical", "Buss-Fillmore spherical average of the normals (paper "
                                   "section 3), found iteratively"),
    },
    "blend_source": {
        "ALL": ("All", "Use the subdivided normals everywhere"),
        "IRREGULAR": ("Irregular", "Use the subdivided normals only around irregular "
                                   "(extraordinary) vertices, the surface normals elsewhere"),
        "ATTRIBUTE": ("Attribute", "Per-vertex blend weights from a float point attribute or "
                                   "a vertex group"),
    },
    "blend_interpolation": {
        "LINEAR": ("Linear", "Interpolate the blend weights linearly over the coarse faces"),
        "SUBDIVISION": ("Subdivision",
                        "Subdivide the blend weights with the same masks as the positions"),
    },
    "boundary_smooth": {
        "ALL": ("All", "Smooth boundaries, including corners"),
        "PRESERVE_CORNERS": ("Keep Corners", "Smooth boundaries, but corners are kept sharp"),
    },
    "uv_smooth": {
        "PRESERVE_BOUNDARIES": ("Keep Boundaries",
                                "UVs are smoothed like the surface inside each UV island, "
                                "boundaries and seams stay straight (Blender's default; "
                                "Catmull-Clark and Loop)"),
        "NONE": ("None", "UVs are interpolated linearly inside each coarse face"),
    },
    "geometry": {
        "SMOOTH": ("Smooth", "Subdivide the positions with the scheme"),
        "FLAT": ("Flat", "Keep the positions on the coarse faces (linear interpolation) and "
                         "subdivide only the normals (paper Fig. 8)"),
    },
}

#: The engine's identifiers of every enum setting (what the UI items must match).
ENGINE_CHOICES = {**CHOICES, "uv_smooth": UV_SMOOTH}


def enum_items(setting):
    """The ``EnumProperty`` items of an engine setting.

    Parameters
    ----------
    setting : str
        A key of :data:`ENGINE_CHOICES`.

    Returns
    -------
    tuple of (str, str, str)
        ``(identifier, label, description)``, in the UI's order.

    Raises
    ------
    KeyError
        If the UI text and the engine's identifiers differ.
    """
    text = _CHOICE_TEXT[setting]
    if set(text) != set(ENGINE_CHOICES[setting]):
        raise KeyError(f"{setting}: UI items {sorted(text)} differ from the engine's "
                       f"{sorted(ENGINE_CHOICES[setting])}")
    return tuple((identifier, label, description)
                 for identifier, (label, description) in text.items())


#: Viewport visualisation (visualize.py), not an engine setting.
VISUALIZE_ITEMS = (
    ('NONE', "None", "Write no visualisation"),
    ('BLEND_WEIGHTS', "Blend Weights",
     f"Write the blend weights as the colour attribute \"{BLEND_WEIGHTS_COLORS}\": "
     f"blue = surface normals (0), red = subdivided normals (1)"),
    ('NORMAL_ANGLE', "Normal Angle",
     f"Write the angle between the surface normals and the shading normals as the "
     f"colour attribute \"{NORMAL_ANGLE_COLORS}\": blue = 0, red = the largest angle"),
)

#: How a run treats an object whose mesh deforms (deform.py), not an engine setting.
DEFORM_MODE_ITEMS = (
    ('STATIC', "Static",
     "Subdivide the mesh itself; deformers then move the subdivided mesh (on Blender 4.5+ "
     "its shading stays the rest pose's)"),
    ('AUTO', "Auto",
     "Follow the deformation when the object has deformers (an armature, a lattice, shape "
     "keys, a deform or Geometry Nodes modifier), else Static"),
    ('FOLLOW', "Follow",
     "Keep the mesh as the cage and subdivide it after its deformers, every frame, with a "
     "Geometry Nodes modifier (renders without the extension)"),
)

# --- Settings -------------------------------------------------------------------

#: Every Subdivision Shading setting, in the order they are declared
#: (``properties.SettingsMixin``): the engine's ``Settings`` fields and the
#: Blender side's own.  A test ties this to the property declarations.
SETTING_NAMES = (
    "scheme", "levels", "normal_level", "normal_weighting", "averaging",
    "spherical_tolerance", "spherical_iterations", "blend_source", "blend_attribute",
    "blend_interpolation", "blend_factor", "use_limit_surface", "boundary_smooth", "uv_smooth",
    "use_creases", "use_sharp_edges", "join_split_vertices", "geometry", "store_blend_weights", "visualize",
)

#: Settings declared beside the others until the panel lays them out
#: (``properties.DeformMixin``); copied with them.
DEFORM_SETTING_NAMES = ("deform_mode",)

for _setting in _CHOICE_TEXT:  # fail at import, not in a menu, if they drift apart
    enum_items(_setting)
