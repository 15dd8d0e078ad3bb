"""Viewport visualisation: blend weights and normal angles as colour attributes.

Two FLOAT_COLOR point attributes let artists see in Solid mode (Viewport
Shading > Color > Attribute) what subdivision shading does:

``ss_blend_weights``
    The final blend weights, blue (0, surface normals) to red (1, subdivided
    normals), like the paper's Fig. 5.
``ss_normal_angle``
    The angle between Blender's own vertex normals of the subdivided surface
    (custom normals ignored) and the shading (custom) normals, blue (0) to
    red (the largest angle on the mesh), like the paper's Fig. 2.

The operator writes one of them after a run when its ``visualize`` setting
asks for it; :class:`VIEW3D_OT_subdivision_shading_show` (the panel's Show
buttons, in operators.py) switches a 3D View to Solid with attribute colours
and makes the attribute active, computing the normal angle on the spot.

The colour map is pure numpy (:func:`colormap`, :func:`srgb_to_linear`).
"""

import numpy as np

from . import compat
from .names import BLEND_WEIGHTS_ATTRIBUTE, BLEND_WEIGHTS_COLORS, CORNER_VERT, NORMAL_ANGLE_COLORS

#: Colour map control points (display sRGB), evenly spaced from 0 to 1:
#: blue, azure, green, amber, red.
COLORMAP_POINTS = np.array([
    (0.10, 0.20, 0.85),
    (0.10, 0.65, 0.90),
    (0.45, 0.85, 0.40),
    (0.98, 0.78, 0.15),
    (0.85, 0.12, 0.10),
])


# --- pure numpy ------------------------------------------------------------------

def colormap(values, vmax=1.0):
    """Map values to colours, blue at 0 through green to red at ``vmax``.

    Parameters
    ----------
    values : (n,) array_like
    vmax : float
        The value shown red; values are clipped to [0, vmax].  A ``vmax`` of
        0 or less maps everything to blue.

    Returns
    -------
    (n, 4) float64
        Display (sRGB) colours with alpha 1, piecewise linear between
        :data:`COLORMAP_POINTS`.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    t = np.clip(v / vmax, 0.0, 1.0) if vmax > 0 else np.zeros_like(v)
    stops = np.linspace(0.0, 1.0, len(COLORMAP_POINTS))
    rgba = np.ones((v.size, 4))
    for channel in range(3):
        rgba[:, channel] = np.interp(t, stops, COLORMAP_POINTS[:, channel])
    return rgba


def srgb_to_linear(rgba):
    """Convert display sRGB colours to scene-linear (alpha unchanged).

    Parameters
    ----------
    rgba : (n, 4) array_like

    Returns
    -------
    (n, 4) float64
    """
    c = np.array(rgba, dtype=np.float64)
    rgb = c[:, :3]
    c[:, :3] = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    return c


def angles_between(a, b):
    """Angle in radians between matching rows of two (n, 3) arrays of unit vectors."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))


# --- reading and writing the mesh -----------------------------------------------

def vertex_shading_normals(mesh, fallback=None):
    """The shading normal of every vertex: its corner normals, averaged.

    With this add-on's per-vertex custom normals all corners of a vertex
    agree, so the average is the custom normal itself.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    fallback : (V, 3) array, optional
        Used where the corners cancel out (and for loose vertices); defaults
        to :func:`surface_normals`.

    Returns
    -------
    (V, 3) float64
        Unit vectors.
    """
    n_verts, n_corners = len(mesh.vertices), len(mesh.loops)
    corner_verts = np.empty(n_corners, dtype=np.int32)
    mesh.attributes[CORNER_VERT].data.foreach_get("value", corner_verts)
    corner_normals = compat.read_corner_normals(mesh)
    sums = np.stack([np.bincount(corner_verts, weights=corner_normals[:, axis],
                                 minlength=n_verts) for axis in range(3)], axis=1)
    length = np.linalg.norm(sums, axis=1)
    normals = np.array(surface_normals(mesh) if fallback is None else fallback,
                       dtype=np.float64)
    ok = length > 1e-12
    normals[ok] = sums[ok] / length[ok, None]
    return normals


def surface_normals(mesh):
    """Blender's own vertex normals of the mesh's geometry, custom normals ignored
    (see :func:`compat.read_surface_normals`).

    Returns
    -------
    (V, 3) float32
    """
    return compat.read_surface_normals(mesh)


def normal_angles(mesh):
    """Angle (radians) between the surface normals and the shading normals.

    Returns
    -------
    (V,) float64
        Between :func:`surface_normals` and :func:`vertex_shading_normals`.
    """
    surface = surface_normals(mesh)
    return angles_between(surface, vertex_shading_normals(mesh, fallback=surface))


def write_colors(mesh, name, rgba_display):
    """Write display colours as a FLOAT_COLOR point attribute and make it active.

    Parameters
    ----------
    mesh : bpy.types.Mesh
    name : str
    rgba_display : (V, 4) array_like
        sRGB colours; stored scene-linear, as Blender expects.

    Returns
    -------
    bpy.types.Attribute
    """
    existing = mesh.color_attributes.get(name)
    if existing is not None:
        mesh.color_attributes.remove(existing)
    attribute = mesh.color_attributes.new(name, 'FLOAT_COLOR', 'POINT')
    linear = np.ascontiguousarray(srgb_to_linear(rgba_display), dtype=np.float32)
    attribute.data.foreach_set("color", linear.ravel())
    mesh.color_attributes.active_color = attribute
    return attribute


def write_blend_weights(mesh, weights):
    """Colour the vertices by blend weight (blue 0 to red 1) as ``ss_blend_weights``."""
    return write_colors(mesh, BLEND_WEIGHTS_COLORS, colormap(weights, 1.0))


def write_normal_angle(mesh):
    """Colour the vertices by :func:`normal_angles` as ``ss_normal_angle``.

    Returns
    -------
    float
        The largest angle in radians, which is shown red (0 on a mesh whose
        shading normals are its surface normals: then all is blue).
    """
    angles = normal_angles(mesh)
    largest = float(angles.max()) if angles.size else 0.0
    write_colors(mesh, NORMAL_ANGLE_COLORS, colormap(angles, largest))
    return largest


def write_after_run(mesh, kind, blend_weights):
    """What the operator calls after writing a mesh, for its ``visualize`` setting.

    Parameters
    ----------
    mesh : bpy.types.Mesh
        The written mesh (with its custom normals).
    kind : {'NONE', 'BLEND_WEIGHTS', 'NORMAL_ANGLE'}
    blend_weights : (V,) array
        The final blend weights of the run.
    """
    if kind == 'BLEND_WEIGHTS':
        write_blend_weights(mesh, blend_weights)
    elif kind == 'NORMAL_ANGLE':
        write_normal_angle(mesh)


def read_float_attribute(mesh, name):
    """Values of a float point attribute, or None if there is none of that name."""
    attribute = mesh.attributes.get(name)
    if attribute is None or attribute.domain != 'POINT' or attribute.data_type != 'FLOAT':
        return None
    values = np.empty(len(mesh.vertices), dtype=np.float32)
    attribute.data.foreach_get("value", values)
    return values


def show_attribute_colors(shading):
    """Switch a 3D View's shading to Solid with attribute colours."""
    shading.type = 'SOLID'
    shading.color_type = 'VERTEX'


def show_blend_weights(mesh):
    """Make the blend-weight colours the active colour attribute, from a stored
    ``subdivision_shading_blend`` if the colours were not written by the run.

    Returns
    -------
    bool
        False when the mesh has neither.
    """
    attribute = mesh.color_attributes.get(BLEND_WEIGHTS_COLORS)
    if attribute is not None:
        mesh.color_attributes.active_color = attribute
        return True
    weights = read_float_attribute(mesh, BLEND_WEIGHTS_ATTRIBUTE)
    if weights is None:
        return False
    write_blend_weights(mesh, weights)
    return True
