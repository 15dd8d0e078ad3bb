"""Subdivision shading, level by level (Alexa & Boubekeur 2008).

The pipeline:

0. Make the input manifold where it is not (:mod:`.cleanup`), noting each
   change in the result's warnings.
1. Build each level's stencil table from the topology (:mod:`.loop`,
   :mod:`.butterfly`, :mod:`.catmull_clark`), once per topology: a
   :class:`Plan`.
2. Push positions through the scheme's tables (or, with ``geometry='FLAT'``,
   through the linear tables of the same connectivity: paper Fig. 8).
3. At level ``normal_level`` compute base normals from that level's mesh
   (§4.1, Fig. 4), then push them through every further level's scheme table,
   normalizing (or taking the spherical average, §3) after each level.
4. Compute the surface normals of the final mesh, carry the blend weights to
   the final mesh (§4.2), and blend:
   ``n = normalize(n_surf + f * b * (n_sub - n_surf))`` (f < 0: Fig. 6).
"""

import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import butterfly, catmull_clark, loop
from .cleanup import clean
from .clock import NO_CLOCK, Clock
from .facevarying import UV_SMOOTH, smooth_corners
from .errors import SubdivisionError, first_indices
from .normals import (linear_average, normalize, opposed_rows, spherical_average,
                      vertex_normals_checked)
from .settings import REGULAR_VALENCE, Settings
from .sharp import SharpPlan, sharp_half_edges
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
    corner_edges : (C,) int64
        The edge of every corner's outgoing half-edge (Blender's ``.corner_edge``).
    normals : (V, 3) float64
        The shading normals: blended, unit length (None until
        :meth:`finish` when the surface normals were deferred).
    subdivided_normals : (V, 3) float64
        The subdivided normals before blending.
    surface_normals : (V, 3) float64
        Vertex normals of the refined geometry (None until :meth:`finish`
        when they were deferred).  When the blend leaves the subdivided
        normals as they are (factor 1, every weight 1, no sharp edges) they
        are not needed for the result and are computed on first access.
    blend_weights : (V,) float64
        The blend weights carried to the refined mesh, in [0, 1].
    face_origin : (F,) int64
        The input face each refined face lies in.
    levels : list of Refinement
        One entry per level, with its stencil tables.
    spherical_iterations : int
        Iterations the slowest spherical average needed (0 for ``'LINEAR'``).
    plan : Plan
        The tables the result was computed with, reusable for new positions.
    warnings : list of str
        What was adapted to subdivide this mesh (see :mod:`.cleanup`), and
        normals that needed a fallback; empty for a clean mesh.
    corner_normals : (C, 3) float64
        The shading normal of every corner (a property).  Without sharp
        edges it is the corner's vertex normal, gathered when asked for;
        with them, each side of a sharp edge has its own (and
        :attr:`normals` is their per-vertex mean).  With sharp edges,
        ``subdivided_normals`` and ``surface_normals`` are given per fan of
        the cut mesh (see :mod:`.sharp`).
    sharp_edges : (E,) bool or None
        Which edges of the result are sharp (the children of sharp edges).
    """

    positions: np.ndarray
    corner_verts: np.ndarray
    face_offsets: np.ndarray
    edges: np.ndarray
    corner_edges: np.ndarray
    normals: np.ndarray
    subdivided_normals: np.ndarray
    _surface: np.ndarray  # see the surface_normals property
    blend_weights: np.ndarray
    face_origin: np.ndarray
    levels: list = field(repr=False)
    settings: Settings = None
    spherical_iterations: int = 0
    plan: "Plan" = field(default=None, repr=False)
    warnings: list = field(default_factory=list)
    split_corner_normals: np.ndarray = field(default=None, repr=False)  # with sharp edges
    sharp_edges: np.ndarray = None
    _surface_lazy: bool = field(default=False, repr=False)  # computed on first access

    @property
    def surface_normals(self):
        """(V, 3) float64: vertex normals of the refined geometry (see the class)."""
        if self._surface is None and self._surface_lazy:
            warnings = list(self.warnings)
            self._surface = self._engine_surface_normals(warnings)
            self.warnings, self._surface_lazy = warnings, False
        return self._surface

    def _engine_surface_normals(self, warnings):
        """The engine's vertex normals of the refined mesh.

        Vertices without one (see :func:`vertex_normals_checked`) add their
        warning to the list ``warnings``, once.
        """
        weighting = self.settings.normal_weighting
        topo, where = self.plan.normal_space(len(self.plan.levels))
        surface, undefined = vertex_normals_checked(
            topo, self.positions[where], "ANGLE" if weighting == "CUSTOM" else weighting)
        if undefined and _undefined_warning(undefined) not in warnings:
            warnings.append(_undefined_warning(undefined))
        return surface

    @property
    def corner_normals(self):
        """(C, 3) float64: the shading normal of every corner."""
        if self.split_corner_normals is not None:
            return self.split_corner_normals
        if self.normals is None:
            return None
        return self.normals[self.corner_verts]

    @property
    def n_faces(self):
        return self.face_offsets.size - 1

    def interpolate_corners(self, values, uv_smooth="NONE"):
        """Carry per-corner (face-varying) data, e.g. a UV map, to the refined corners.

        Parameters
        ----------
        values : (C_in,) or (C_in, k) array, one row per input corner
        uv_smooth : {'NONE', 'PRESERVE_BOUNDARIES'}
            ``'NONE'``: linear inside each coarse face.  ``'PRESERVE_BOUNDARIES'``
            (Blender's default for UV maps): the scheme's masks inside each UV
            island, linear along seams and boundaries (:mod:`.facevarying`;
            Catmull-Clark and Loop; Butterfly always interpolates linearly).

        Returns
        -------
        (C,) or (C, k) float64; float32 with ``'PRESERVE_BOUNDARIES'``
            The smoothing is computed in float32, the precision Blender
            stores UV maps in and OpenSubdiv computes them in.
        """
        if uv_smooth not in UV_SMOOTH:
            raise SubdivisionError(
                f"uv_smooth must be one of {', '.join(UV_SMOOTH)}; got {uv_smooth!r}")
        values = np.asarray(values)
        key = (uv_smooth, values.shape, values.dtype.str, values.tobytes())
        cache = self.plan.corner_cache  # corner data depends on the faces only, not positions
        if key in cache:  # a redo, or a deformed cage with the same UVs
            return cache[key]
        if uv_smooth == "PRESERVE_BOUNDARIES" and self.settings.scheme != "BUTTERFLY":
            out = smooth_corners(self.plan, values, single=True)
        else:
            out = self.plan.per_corner(values)
            for level in self.levels:
                out = level.carry_corners(out)
        while len(cache) >= 4:  # a few UV maps; drop the oldest
            cache.pop(next(iter(cache)))
        cache[key] = out
        return out

    def finish(self, surface_normals=None):
        """The result with its surface normals and final (blended) normals.

        Parameters
        ----------
        surface_normals : (V, 3) float, optional
            Vertex normals of the refined mesh computed elsewhere (with the
            same weighting); by default the engine computes them.

        Returns
        -------
        SubdivisionResult
        """
        warnings = list(self.warnings)
        if surface_normals is not None:
            surface = normalize(surface_normals)
        elif not self.needs_surface_normals:
            # the final normals are the subdivided ones: surface normals only on demand
            return replace(self, _surface=None, _surface_lazy=True, warnings=warnings,
                           normals=self.subdivided_normals, split_corner_normals=None)
        else:
            surface = self._engine_surface_normals(warnings)
        return self._blended(_surface=surface, _surface_lazy=False, warnings=warnings)

    def _blended(self, **changes):
        """The result with ``changes`` and its final normals blended anew (§4.2).

        With sharp edges the subdivided and surface normals live on the cut
        mesh (one per fan), so the blend weights are looked up there and the
        final normals come out per corner.
        """
        if "_surface" not in changes:  # computed once, on this result, if still pending
            changes.update(_surface=self.surface_normals, _surface_lazy=False)
        r = replace(self, **changes)
        topo, where = r.plan.normal_space(len(r.plan.levels))
        cut = blend(r.surface_normals, r.subdivided_normals, r.blend_weights[where],
                    r.settings.blend_factor)
        if r.plan.sharp is None:
            return replace(r, normals=cut, split_corner_normals=None)
        corner = cut[topo.corner_verts]
        summed = np.zeros((r.positions.shape[0], 3))
        for k in range(3):
            summed[:, k] = np.bincount(r.corner_verts, weights=corner[:, k],
                                       minlength=r.positions.shape[0])
        return replace(r, normals=normalize(summed), split_corner_normals=corner)

    def reblend(self, blend_factor=None, blend_source=None, blend_weights=None,
                blend_interpolation=None, defer_surface=False):
        """The same subdivision with other blend settings, without subdividing again.

        Only the blend weights and the final normals are recomputed (paper
        §4.2); positions, subdivided and surface normals are reused.

        Parameters
        ----------
        defer_surface : bool
            If the surface normals have not been computed yet (the default
            blend needs none), leave them and the final normals to the
            caller, as :func:`evaluate` does: ``normals`` is None until
            :meth:`finish`.

        Returns
        -------
        SubdivisionResult
        """
        changes = {k: v for k, v in dict(blend_factor=blend_factor, blend_source=blend_source,
                                         blend_interpolation=blend_interpolation).items()
                   if v is not None}
        settings = replace(self.settings, **changes)
        b = carry_blend_weights(self.plan, settings, blend_weights)
        if defer_surface and self._surface is None and self.plan.sharp is None:
            return replace(self, settings=settings, blend_weights=b, normals=None,
                           _surface_lazy=False, split_corner_normals=None)
        return self._blended(settings=settings, blend_weights=b)

    @property
    def needs_surface_normals(self):
        """Whether :meth:`finish` needs surface normals for the final ones
        (False for the default blend, which leaves the subdivided normals)."""
        return self.plan.sharp is not None or not is_identity_blend(
            self.settings.blend_factor, self.blend_weights)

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
        values = self.plan.per_vertex(values)
        for level in self.levels:
            values = (level.linear if rule == "LINEAR" else level.stencil).apply(values)
        return values


_REFINE = {
    "LOOP": lambda topo, s, es, vs, clock: loop.refine(topo, es, vs, clock=clock),
    "BUTTERFLY": lambda topo, s, es, vs, clock: butterfly.refine(topo, es, vs, clock=clock),
    "CATMULL_CLARK": lambda topo, s, es, vs, clock: catmull_clark.refine(
        topo, s.boundary_smooth, es, vs, clock=clock),
}


def _refine_all(topo, settings, levels, edge_sharpness=None, vertex_sharpness=None,
                clock=NO_CLOCK):
    """Refine ``levels`` times, carrying crease sharpness down (Catmull-Clark)."""
    refine = _REFINE[settings.scheme]
    out = []
    for _ in range(levels):
        level = refine(topo, settings, edge_sharpness, vertex_sharpness, clock)
        out.append(level)
        edge_sharpness = getattr(level, "child_edge_sharpness", None)
        vertex_sharpness = getattr(level, "child_vertex_sharpness", None)
        topo = level.topology
    return out


def _crease_arrays(topo, vertex_origin, creases):
    """Per-edge and per-vertex sharpness of ``topo`` from ``creases`` (or None, None)."""
    if creases is None:
        return None, None
    pairs, edge_values, vertex_values = creases
    es = np.zeros(topo.n_edges)
    hit = topo.find_edges(pairs, vertex_origin)
    es[hit >= 0] = np.asarray(edge_values, dtype=np.float64)[hit[hit >= 0]]
    vs = np.zeros(topo.n_verts)
    if vertex_values is not None:
        origin = np.arange(topo.n_verts) if vertex_origin is None else vertex_origin
        vs = np.asarray(vertex_values, dtype=np.float64)[origin]
    return es, vs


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
    if settings.blend_source == "IRREGULAR":
        return irregular_vertices(topo, settings.scheme).astype(np.float64)
    return np.clip(_per_vertex(blend_weights, topo.n_verts, "blend_weights"), 0.0, 1.0)


class Plan:
    """Every level's connectivity and stencil tables for one mesh topology.

    Building the plan is the part of subdivision that depends only on the
    connectivity and the scheme; :func:`evaluate` then pushes any positions,
    normals and blend weights through it.  A deforming mesh (same faces, new
    positions every frame) builds its plan once.

    The input faces are first made manifold (:func:`.cleanup.clean`: merged
    repeated corners, dropped degenerate and duplicate faces, cuts at
    non-manifold edges and vertices); ``cleaned.warnings`` says what changed.

    Parameters
    ----------
    n_verts : int
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    settings : Settings
        Only ``scheme``, ``levels`` and ``boundary_smooth`` matter here.
    sharp_edges, creases : optional
        As for :func:`subdivide`.
    timings : dict, optional
        Filled with seconds per phase: ``'topology'`` (clean-up, the input's
        connectivity and every level's split) and ``'stencils'`` (the
        scheme's masks as tables).

    Raises
    ------
    SubdivisionError
        If the scheme cannot subdivide this mesh.
    """

    def __init__(self, n_verts, corner_verts, face_offsets, settings, sharp_edges=None,
                 creases=None, timings=None):
        clock = Clock(timings)
        with clock("topology"):  # clean-up and the input's connectivity
            self.key = plan_key(settings)
            self.input_creases = _as_creases(creases, n_verts)
            #: interpolated corner data (UV maps) by input, reused by every result of the plan
            self.corner_cache = {}
            self.input_sharp = (None if sharp_edges is None
                                else np.array(sharp_edges, dtype=INDEX).reshape(-1, 2))
            self.n_input_verts = int(n_verts)
            self.input_corner_verts = np.array(corner_verts, dtype=INDEX)
            self.input_face_offsets = np.array(face_offsets, dtype=INDEX)
            self.cleaned = clean(n_verts, corner_verts, face_offsets)
            c = self.cleaned
            self.base = Topology(c.n_verts, c.corner_verts, c.face_offsets, c.edge_groups)
            es, vs = _crease_arrays(self.base, c.vertex_origin, self.input_creases)
        self.levels = _refine_all(self.base, settings, settings.levels, es, vs, clock)
        origin = (np.arange(self.base.n_faces, dtype=INDEX) if c.face_origin is None
                  else c.face_origin)
        for level in self.levels:
            origin = origin[level.face_parent]
        self.face_origin = origin
        self.sharp = None
        if self.input_sharp is not None and self.input_sharp.size:
            cut = sharp_half_edges(self.base, c.vertex_origin, self.input_sharp)
            if cut.any():
                self.sharp = SharpPlan(self, cut, lambda t, origin: _refine_all(
                    t, settings, settings.levels,
                    *_crease_arrays(t, _compose(c.vertex_origin, origin), self.input_creases),
                    clock))

    def normal_space(self, depth):
        """Where the normals of level ``depth`` live: the topology, and for each of
        its vertices the vertex of the whole mesh (cut along sharp edges, or not)."""
        if self.sharp is None:
            topo = self.topology(depth)
            return topo, np.arange(topo.n_verts, dtype=INDEX)
        return self.sharp.topology(depth), self.sharp.to_plain[depth]

    def normal_stencil(self, depth):
        """The table that carries normals from level ``depth`` to ``depth + 1``."""
        levels = self.levels if self.sharp is None else self.sharp.levels
        return levels[depth].stencil

    @property
    def final(self):
        """Topology of the finest level."""
        return self.levels[-1].topology if self.levels else self.base

    def topology(self, depth):
        """Topology of level ``depth`` (0 = the input mesh)."""
        return self.base if depth == 0 else self.levels[depth - 1].topology

    def fits(self, settings, corner_verts=None, face_offsets=None, sharp_edges=None,
             creases=None):
        """Whether this plan serves ``settings`` (and, if given, these faces and
        sharp edges)."""
        if self.key != plan_key(settings):
            return False
        if corner_verts is not None:
            if not _same_creases(self.input_creases, _as_creases(creases, self.n_input_verts)):
                return False
            theirs = None if sharp_edges is None else np.asarray(sharp_edges).reshape(-1, 2)
            if (self.input_sharp is None) != (theirs is None) or (
                    theirs is not None and not np.array_equal(self.input_sharp, theirs)):
                return False
        return corner_verts is None or (
            np.array_equal(self.input_corner_verts, corner_verts)
            and np.array_equal(self.input_face_offsets, face_offsets))

    def per_vertex(self, values):
        """Input per-vertex values for the cleaned base mesh (copies for cut vertices)."""
        origin = self.cleaned.vertex_origin
        return values if values is None or origin is None else np.asarray(values)[origin]

    def per_corner(self, values):
        """Input per-corner values for the cleaned base mesh."""
        origin = self.cleaned.corner_origin
        return values if origin is None else np.asarray(values)[origin]


def _as_creases(creases, n_verts):
    """``(pairs (S, 2), edge sharpness (S,), vertex sharpness (V,) or None)`` or None."""
    if creases is None:
        return None
    pairs, edge_values, vertex_values = creases
    pairs = np.asarray(pairs if pairs is not None else np.zeros((0, 2)), dtype=INDEX).reshape(-1, 2)
    edge_values = np.asarray(edge_values if edge_values is not None else np.zeros(0), dtype=np.float64)
    if edge_values.shape != (pairs.shape[0],):
        raise SubdivisionError(
            f"crease sharpness must have one value per crease edge ({pairs.shape[0]}); "
            f"got shape {edge_values.shape}")
    if vertex_values is not None:
        vertex_values = _per_vertex(vertex_values, n_verts, "vertex sharpness")
    if np.any(edge_values < 0) or (vertex_values is not None and np.any(vertex_values < 0)):
        raise SubdivisionError("crease sharpness must not be negative")
    if not np.any(edge_values > 0) and (vertex_values is None or not np.any(vertex_values > 0)):
        return None
    return pairs, edge_values, vertex_values


def _same_creases(a, b):
    if a is None or b is None:
        return a is None and b is None
    return (np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            and ((a[2] is None and b[2] is None)
                 or (a[2] is not None and b[2] is not None and np.array_equal(a[2], b[2]))))


def _compose(first, second):
    """Vertex map ``second`` followed by ``first`` (either may be None = identity)."""
    if first is None:
        return second
    return first[second]


def plan_key(settings):
    """The settings a plan depends on."""
    smooth = settings.boundary_smooth if settings.scheme == "CATMULL_CLARK" else None
    return (settings.scheme, settings.levels, smooth)


def carry_blend_weights(plan, settings, blend_weights=None):
    """Blend weights of the finest level (paper §4.2).

    Base weights from ``settings.blend_source`` are carried level by level with
    the linear or the scheme's tables, clamped to [0, 1]; with ``'IRREGULAR'``
    the extraordinary vertices that refinement creates (Catmull-Clark face
    points of non-quad faces) get weight 1 as well.

    Returns
    -------
    (V,) float64
    """
    if settings.blend_source == "ALL":
        return np.ones(plan.final.n_verts)  # affine maps keep a constant 1
    if blend_weights is not None:
        blend_weights = plan.per_vertex(
            _per_vertex(blend_weights, plan.n_input_verts, "blend_weights"))
    b = _base_blend_weights(plan.base, settings, blend_weights)
    linear = settings.blend_interpolation == "LINEAR"
    for level in plan.levels:
        b = np.clip((level.linear if linear else level.stencil).apply(b), 0.0, 1.0)
        if settings.blend_source == "IRREGULAR":
            b[level.new_irregular] = 1.0
    return b


def is_identity_blend(factor, weights):
    """Whether blending gives the subdivided normals themselves (f = 1, every b = 1)."""
    return float(factor) == 1.0 and bool(np.all(np.asarray(weights) == 1.0))


def blend(surface, subdivided, weights, factor):
    """``normalize(n_surf + f * b * (n_sub - n_surf))`` (paper §4.2, Fig. 6 for f < 0).

    With f = 1 and every weight 1 (the defaults) that is ``n_sub`` itself,
    which is returned as it is (it is unit already).
    """
    if is_identity_blend(factor, weights):
        return subdivided
    out = np.subtract(subdivided, surface)  # one (V, 3) array, worked in place
    out *= (float(factor) * weights)[:, None]
    out += surface
    return normalize(out, in_place=True)


def evaluate(plan, positions, settings, *, base_normals=None, blend_weights=None,
             timings=None, defer_surface=False):
    """Push positions and normals through a plan (see :func:`subdivide`).

    Parameters
    ----------
    plan : Plan
        Built for this mesh's connectivity with the same scheme, levels and
        boundary rule as ``settings``.
    positions : (V, 3) float
    settings : Settings
    base_normals, blend_weights : optional
        As for :func:`subdivide`.
    timings : dict, optional
        Filled with seconds per phase: ``'positions'``, ``'normals'``
        (base and subdivided), ``'surface'``, ``'blend'``.
    defer_surface : bool
        Leave the surface normals (and so the final normals) to the caller,
        who passes them to :meth:`SubdivisionResult.finish`.  Blender, for
        example, computes angle-weighted vertex normals of the written mesh
        in multithreaded C++.

    Returns
    -------
    SubdivisionResult
    """
    if not plan.fits(settings):
        raise SubdivisionError("the plan was built for other scheme, levels or boundary settings")
    p = _as_positions(positions)
    if p.shape[0] != plan.n_input_verts:
        raise SubdivisionError(
            f"positions must have shape ({plan.n_input_verts}, 3) for this plan; got {p.shape}")
    p = plan.per_vertex(p)
    clock = Clock(timings)
    flat = settings.geometry == "FLAT"
    with clock("normals"):
        if settings.normal_weighting == "CUSTOM":
            normals = normalize(plan.per_vertex(
                _per_vertex(base_normals, plan.n_input_verts, "base_normals", 3)))
            normals = normals[plan.normal_space(0)[1]]
    iterations = n_opposed = n_cancelled = undefined = 0
    for depth in range(settings.levels + 1):
        if depth == settings.normal_level and settings.normal_weighting != "CUSTOM":
            with clock("normals"):
                topo_n, where = plan.normal_space(depth)
                normals, undefined = vertex_normals_checked(topo_n, p[where],
                                                            settings.normal_weighting)
        if depth == settings.levels:
            break
        level = plan.levels[depth]
        with clock("positions"):
            p = (level.linear if flat else level.stencil).apply(p)
        if depth >= settings.normal_level:
            with clock("normals"):
                coarse = normals
                table = plan.normal_stencil(depth)
                normals, cancelled = linear_average(table, coarse, count_fallbacks=True)
                n_cancelled += cancelled
                if settings.averaging == "SPHERICAL":
                    # the spherical average needs the mask's normals in a common
                    # hemisphere (§4.1): rows without one keep the linear average
                    opposed = opposed_rows(table, coarse, normals)
                    n_opposed += int(opposed.sum())
                    spherical, it = spherical_average(table, coarse,
                                                      settings.spherical_tolerance,
                                                      settings.spherical_iterations)
                    normals[~opposed] = spherical[~opposed]
                    iterations = max(iterations, it)
    topo = plan.final
    with clock("blend"):
        b = carry_blend_weights(plan, settings, blend_weights)
    result = SubdivisionResult(
        positions=p, corner_verts=topo.corner_verts, face_offsets=topo.face_offsets,
        edges=topo.edges, corner_edges=topo.corner_edge, normals=None,
        subdivided_normals=normals, _surface=None, blend_weights=b,
        face_origin=plan.face_origin, levels=plan.levels, settings=settings,
        spherical_iterations=iterations, plan=plan,
        warnings=plan.cleaned.warnings + _normal_warnings(n_opposed, n_cancelled, undefined),
        sharp_edges=None if plan.sharp is None else plan.sharp.sharp_edges)
    if defer_surface:
        return result
    with clock("surface"):
        return result.finish()


def _undefined_warning(count):
    return (f"{count} vertex normal(s) could not be defined (only zero-area faces "
            "around them); they point along +Z")


def _normal_warnings(n_opposed, n_cancelled, undefined):
    """What the normal computation had to fall back on, as sentences."""
    out = []
    if undefined:
        out.append(_undefined_warning(undefined))
    if n_cancelled:
        out.append(f"{n_cancelled} subdivided normal(s) cancelled out (the normals in their "
                   "mask point opposite ways) and took the normal of their heaviest mask "
                   "vertex: raise Normal Level to start from a finer mesh's normals")
    if n_opposed:
        out.append(f"{n_opposed} spherical average(s) kept the linear average: the normals in "
                   "their mask lie more than 90 degrees from their mean, so they share no "
                   "hemisphere around it (paper §4.1); raise Normal Level to start from a "
                   "finer mesh's normals")
    return out


def subdivide(positions, corner_verts, face_offsets, settings=None, *,
              base_normals=None, blend_weights=None, sharp_edges=None, creases=None,
              plan=None, timings=None, defer_surface=False, **overrides):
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
    sharp_edges : (S, 2) int, optional
        Vertex pairs of edges to keep sharp: the normal field is refined on
        the mesh cut along them (:mod:`.sharp`), and the result's
        ``corner_normals`` differ on their two sides.
    creases : tuple, optional
        ``(pairs, edge_sharpness, vertex_sharpness)``: vertex pairs (S, 2) of
        crease edges, their sharpness (S,), and a sharpness per vertex (V,)
        or None, in OpenSubdiv's units (an edge of sharpness s stays a crease
        for s levels; Blender's crease c in [0, 1] is ``10 c**2``).
        All three schemes (Butterfly: see :func:`.butterfly.refine`).
    plan : Plan, optional
        A plan built earlier (e.g. ``previous_result.plan``); it is used when
        it was built for the same faces, sharp edges, creases, scheme, levels
        and boundary rule, which skips rebuilding the stencil tables.
    timings : dict, optional
        Filled with seconds per phase: ``'plan'`` (a new plan's total, split
        into ``'topology'`` and ``'stencils'``: see :class:`Plan`) plus those of
        :func:`evaluate`.
    defer_surface : bool
        See :func:`evaluate`.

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
    if plan is None or not plan.fits(settings, corner_verts, face_offsets, sharp_edges, creases):
        start = time.perf_counter()
        plan = Plan(p.shape[0], corner_verts, face_offsets, settings, sharp_edges, creases,
                    timings)
        if timings is not None:
            timings["plan"] = timings.get("plan", 0.0) + time.perf_counter() - start
    return evaluate(plan, p, settings, base_normals=base_normals,
                    blend_weights=blend_weights, timings=timings, defer_surface=defer_surface)
