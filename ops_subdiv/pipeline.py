"""Subdivision shading, level by level (Alexa & Boubekeur 2008).

The pipeline:

1. Build each level's stencil table from the topology (:mod:`.loop`,
   :mod:`.butterfly`, :mod:`.catmull_clark`).
2. Push positions through the scheme's tables (or, with ``geometry='FLAT'``,
   through the linear tables of the same connectivity: paper Fig. 8).
3. At level ``normal_level`` compute base normals from that level's mesh
   (§4.1, Fig. 4), then push them through every further level's scheme table,
   normalizing (or taking the spherical average, §3) after each level.
4. Compute the surface normals of the final mesh, carry the blend weights to
   the final mesh (§4.2), and blend:
   ``n = normalize(n_surf + f * b * (n_sub - n_surf))`` (f < 0: Fig. 6).
"""

from dataclasses import dataclass, field, replace

import numpy as np

from . import butterfly, catmull_clark, loop
from .errors import SubdivisionError, first_indices
from .normals import linear_average, normalize, spherical_average, vertex_normals
from .settings import REGULAR_VALENCE, Settings
from .topology import INDEX, Topology


@dataclass
class SubdivisionResult:
    """The refined mesh and its normals.

    Attributes
    ----------
    positions : (V, 3) float64
    corner_verts : (C,) int64
    face_offsets : (F + 1,) int64
    edges : (E, 2) int64
        Unique edges of the refined mesh, each row sorted.
    normals : (V, 3) float64
        The shading normals: blended, unit length.
    subdivided_normals : (V, 3) float64
        The subdivided normals before blending.
    surface_normals : (V, 3) float64
        Vertex normals of the refined geometry.
    blend_weights : (V,) float64
        The blend weights carried to the refined mesh, in [0, 1].
    face_origin : (F,) int64
        The input face each refined face lies in.
    levels : list of Refinement
        One entry per level, with its stencil tables.
    spherical_iterations : int
        Iterations the slowest spherical average needed (0 for ``'LINEAR'``).
    """

    positions: np.ndarray
    corner_verts: np.ndarray
    face_offsets: np.ndarray
    edges: np.ndarray
    normals: np.ndarray
    subdivided_normals: np.ndarray
    surface_normals: np.ndarray
    blend_weights: np.ndarray
    face_origin: np.ndarray
    levels: list = field(repr=False)
    settings: Settings = None
    spherical_iterations: int = 0

    @property
    def n_faces(self):
        return self.face_offsets.size - 1

    def interpolate_corners(self, values):
        """Carry per-corner (face-varying) data, e.g. a UV map, to the refined corners.

        Linear interpolation inside each coarse face.

        Parameters
        ----------
        values : (C_in,) or (C_in, k) array, one row per input corner

        Returns
        -------
        (C,) or (C, k) float64
        """
        for level in self.levels:
            values = level.corners.apply(values)
        return values

    def interpolate_vertices(self, values, rule="LINEAR"):
        """Carry per-vertex data to the refined vertices.

        Parameters
        ----------
        values : (V_in,) or (V_in, k) array
        rule : {'LINEAR', 'SUBDIVISION'}
            Linear interpolation on the coarse faces, or the scheme's masks.

        Returns
        -------
        (V,) or (V, k) float64
        """
        for level in self.levels:
            values = (level.linear if rule == "LINEAR" else level.stencil).apply(values)
        return values


_REFINE = {
    "LOOP": lambda topo, s: loop.refine(topo),
    "BUTTERFLY": lambda topo, s: butterfly.refine(topo),
    "CATMULL_CLARK": lambda topo, s: catmull_clark.refine(topo, s.boundary_smooth),
}


def irregular_vertices(topo, scheme):
    """Extraordinary vertices for ``scheme``'s face type.

    A vertex is regular with valence 6 inside and 4 on the boundary for the
    triangle schemes, 4 and 3 for Catmull-Clark; vertices in no face are not
    counted as irregular.

    Returns
    -------
    (V,) bool
    """
    inside, border = REGULAR_VALENCE[scheme]
    regular = np.where(topo.boundary_vert, border, inside)
    return (topo.valence != regular) & (topo.valence > 0)


def _as_positions(positions):
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SubdivisionError(f"positions must have shape (V, 3); got {p.shape}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise SubdivisionError(
            f"{int(bad.sum())} vertex position(s) are not finite numbers "
            f"(vertices {first_indices(bad)})")
    return p


def _per_vertex(values, n_verts, name, width=None):
    if values is None:
        raise SubdivisionError(f"{name} are needed for these settings but none were given")
    v = np.asarray(values, dtype=np.float64)
    shape = (n_verts,) if width is None else (n_verts, width)
    if v.shape != shape:
        raise SubdivisionError(f"{name} must have shape {shape}; got {v.shape}")
    if not np.isfinite(v).all():
        raise SubdivisionError(f"{name} contain values that are not finite numbers")
    return v


def _base_blend_weights(topo, settings, blend_weights):
    if settings.blend_source == "ALL":
        return np.ones(topo.n_verts)
    if settings.blend_source == "IRREGULAR":
        return irregular_vertices(topo, settings.scheme).astype(np.float64)
    return np.clip(_per_vertex(blend_weights, topo.n_verts, "blend_weights"), 0.0, 1.0)


def subdivide(positions, corner_verts, face_offsets, settings=None, *,
              base_normals=None, blend_weights=None, **overrides):
    """Subdivide a polygon mesh and its normals (subdivision shading).

    Parameters
    ----------
    positions : (V, 3) float
    corner_verts : (C,) int
        Vertex of every face corner, faces one after another (Blender's
        ``.corner_vert``).
    face_offsets : (F + 1,) int
        First corner of every face, then ``C`` (Blender's ``loop_start``
        values followed by the corner count).
    settings : Settings, optional
        Defaults to ``Settings()``; keyword ``overrides`` replace single fields,
        e.g. ``subdivide(p, cv, fo, scheme='LOOP', levels=3)``.
    base_normals : (V, 3) float, optional
        The input mesh's normals, used with ``normal_weighting='CUSTOM'``.
    blend_weights : (V,) float, optional
        Per-vertex blend weights, used with ``blend_source='ATTRIBUTE'``;
        clamped to [0, 1].

    Returns
    -------
    SubdivisionResult

    Raises
    ------
    SubdivisionError
        For invalid settings or a mesh the scheme cannot subdivide; the
        message says what and where.
    """
    if settings is None:
        settings = Settings(**overrides)
    elif overrides:
        settings = replace(settings, **overrides)
    p = _as_positions(positions)
    topo = Topology(p.shape[0], corner_verts, face_offsets)
    refine = _REFINE[settings.scheme]
    flat = settings.geometry == "FLAT"
    linear_blend = settings.blend_interpolation == "LINEAR"

    b = _base_blend_weights(topo, settings, blend_weights)
    if settings.normal_weighting == "CUSTOM":
        normals = normalize(_per_vertex(base_normals, topo.n_verts, "base_normals", 3))
    surface_weighting = ("ANGLE" if settings.normal_weighting == "CUSTOM"
                         else settings.normal_weighting)

    levels, origin, iterations = [], np.arange(topo.n_faces, dtype=INDEX), 0
    for depth in range(settings.levels + 1):
        if depth == settings.normal_level and settings.normal_weighting != "CUSTOM":
            normals = vertex_normals(topo, p, settings.normal_weighting)
        if depth == settings.levels:
            break
        level = refine(topo, settings)
        levels.append(level)
        p = (level.linear if flat else level.stencil).apply(p)
        if depth >= settings.normal_level:
            if settings.averaging == "SPHERICAL":
                normals, it = spherical_average(level.stencil, normals,
                                                settings.spherical_tolerance,
                                                settings.spherical_iterations)
                iterations = max(iterations, it)
            else:
                normals = linear_average(level.stencil, normals)
        if settings.blend_source == "ALL":
            b = np.ones(level.n_verts)  # affine maps keep a constant 1
        else:
            b = np.clip((level.linear if linear_blend else level.stencil).apply(b), 0.0, 1.0)
        if settings.blend_source == "IRREGULAR":
            b[level.new_irregular] = 1.0
        origin = origin[level.face_parent]
        topo = level.topology

    surface = vertex_normals(topo, p, surface_weighting)
    f = float(settings.blend_factor)
    final = normalize(surface + (f * b)[:, None] * (normals - surface))
    return SubdivisionResult(
        positions=p, corner_verts=topo.corner_verts, face_offsets=topo.face_offsets,
        edges=topo.edges, normals=final, subdivided_normals=normals,
        surface_normals=surface, blend_weights=b, face_origin=origin, levels=levels,
        settings=settings, spherical_iterations=iterations)
