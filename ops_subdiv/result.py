"""The result of subdivision shading, and its blend (Alexa & Boubekeur 2008, §4.2).

:class:`SubdivisionResult` holds the refined mesh, its subdivided and surface
normals and the shading normals blended from them,
``n = normalize(n_surf + f * b * (n_sub - n_surf))`` (:func:`blend`; f < 0:
paper Fig. 6).  :meth:`~SubdivisionResult.reblend` blends anew with other
settings without subdividing again, and the ``interpolate_*`` methods carry
other per-vertex and per-corner data through the result's :class:`~.plan.Plan`.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from .errors import SubdivisionError
from .facevarying import UV_SMOOTH, smooth_corners
from .normals import normal_warnings, normalize, vertex_normals_checked
from .pages import pages_for
from .plan import Plan, carry_blend_weights
from .settings import Settings


@dataclass
class SubdivisionResult:
    """The refined mesh and its normals.

    Attributes
    ----------
    positions : (V, 3) float64
        (float32 in a :meth:`one_shot` result).
    corner_verts : (C,) int32
    face_offsets : (F + 1,) int32
    edges : (E, 2) int32
        Unique edges of the refined mesh, each row sorted.
    corner_edges : (C,) int32
        The edge of every corner's outgoing half-edge (Blender's ``.corner_edge``).
        The connectivity is in Blender's dtype (:data:`.topology.LEVEL_INDEX`).
    normals : (V, 3) float64
        The shading normals: blended, unit length (None until
        :meth:`finish` when the surface normals were deferred; float32 in
        a :meth:`one_shot` result).
    subdivided_normals : (V, 3) float64
        The subdivided normals before blending (None in a :meth:`one_shot`
        result).
    surface_normals : (V, 3) float64
        Vertex normals of the refined geometry (None until :meth:`finish`
        when they were deferred); on the limit surface its exact normals,
        ``normalize(t1 x t2)`` of the tangent masks (:mod:`.limit`).  When the blend leaves the subdivided
        normals as they are (factor 1, every weight 1, no sharp edges) they
        are not needed for the result and are computed on first access.
    blend_weights : (V,) float64
        The blend weights carried to the refined mesh, in [0, 1].
    face_origin : (F,) int32
        The input face each refined face lies in.
    levels : list of Refinement
        One entry per level, with its map (a stencil table, or the same map
        applied without one).
    settings : Settings
        The settings the result was computed (or last reblended) with.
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
    refined_positions : (V, 3) float64 or None
        With ``use_limit_surface`` (Catmull-Clark, Loop, smooth geometry):
        the finest level's positions before the limit mask moved them to
        :attr:`positions`; the tangent masks act on them.  None otherwise,
        and in a :meth:`one_shot` result.
    on_limit_surface : bool
        Whether :attr:`positions` lie on the limit surface (see
        :attr:`has_limit_normals`).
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
    plan: Plan = field(default=None, repr=False)
    warnings: list = field(default_factory=list)
    split_corner_normals: np.ndarray = field(default=None, repr=False)  # with sharp edges
    sharp_edges: np.ndarray = None
    _surface_lazy: bool = field(default=False, repr=False)  # computed on first access
    refined_positions: np.ndarray = field(default=None, repr=False)
    on_limit_surface: bool = False

    @property
    def has_limit_normals(self):
        """bool: whether the positions lie on the limit surface, so that the
        surface normals are its exact normals (:mod:`.limit`) and a caller's
        (:meth:`finish`) are not needed."""
        return self.on_limit_surface

    def one_shot(self, release=False):
        """This result as a run that writes it once needs it: nothing kept for a re-blend.

        A run that makes its result final (Blender's *Keep Cage* off,
        ``keep_cage=False``) writes it and lets it go, so the shading normals
        are finished now and what only :meth:`reblend` reads is dropped: the
        refined positions (which the tangent masks of the limit surface read),
        the subdivided and the surface normals.  Positions and shading normals
        are kept in float32, as Blender stores them.  At 500k faces out that
        is 48 MB of float64 vertex arrays down to 12 MB, before the UV maps
        and the write, the steps that hold the most.

        Where the surface normals are to be the caller's and are still
        deferred (:meth:`finish` with Blender's normals of the written mesh:
        a blend other than the default's, off the limit surface) the result
        is returned as it is.

        Parameters
        ----------
        release : bool
            The caller lets this result go: it rebinds its name to the result
            returned and holds no other reference to this one or its arrays.
            This result's arrays are then dropped from it before the float32
            ones are made, so the float64 and float32 copies and the refined
            positions are not all held at once (Loop at 94k faces out: 14.3 ->
            13.7 MiB, the run's peak).  This result is left without positions
            or normals.

        Returns
        -------
        SubdivisionResult
            :meth:`reblend` on it raises :class:`SubdivisionError`.
        """
        if self.subdivided_normals is None:  # one_shot already
            return self
        if self.normals is None and self.needs_surface_normals and not self.has_limit_normals:
            return self
        done = self if self.normals is not None else self.finish()
        split = done.split_corner_normals
        final = replace(done, subdivided_normals=None, _surface=None, _surface_lazy=False,
                        refined_positions=None, split_corner_normals=None)
        if release:  # the arrays held by these alone go now (done may be self)
            for r in (self, done):
                r.positions = r.normals = r.subdivided_normals = r._surface = None
                r.refined_positions = r.split_corner_normals = None
            del done
        final.positions = _single(final.positions)  # each float64 array goes as it is replaced
        final.normals = _single(final.normals)
        if split is not None:
            final.split_corner_normals = _single(split)
        return final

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
        if self.has_limit_normals:  # t1 x t2 of the tangent masks, at the refined vertices
            surface, undefined = self.plan.limit_stencils().surface_normals(
                self.refined_positions, topo, where)
        else:
            surface, undefined = vertex_normals_checked(
                topo, self.positions[where], "ANGLE" if weighting == "CUSTOM" else weighting)
        for sentence in normal_warnings(undefined=undefined):
            if sentence not in warnings:
                warnings.append(sentence)
        return surface

    @property
    def corner_normals(self):
        """(C, 3) float64: the shading normal of every corner."""
        if self.split_corner_normals is not None:
            return self.split_corner_normals
        if self.normals is None:
            return None
        return self.normals[self.corner_verts]

    def detached(self):
        """This result without its plan: the mesh and its normals alone, for a write.

        A :meth:`one_shot` result whose UV maps and other data are carried
        already needs its plan no more, and the write is a step that holds the
        output mesh twice (here and in Blender): without the plan the coarser
        levels and the maps (at 500k faces out, Catmull-Clark, 39 MB) go before
        it.  The ``interpolate_*`` methods, :meth:`finish` and :meth:`reblend`
        need the plan; ``corner_normals`` and the arrays do not.

        Returns
        -------
        SubdivisionResult
        """
        return replace(self, plan=None, levels=[])

    @property
    def n_faces(self):
        """int: faces of the refined mesh."""
        return self.face_offsets.size - 1

    def interpolate_corners(self, values, uv_smooth="NONE"):
        """Carry per-corner (face-varying) data, e.g. a UV map, to the refined corners.

        Parameters
        ----------
        values : (C_in,) or (C_in, k) array
            One row per input corner.
        uv_smooth : {'NONE', 'PRESERVE_BOUNDARIES'}
            ``'NONE'``: linear inside each coarse face.  ``'PRESERVE_BOUNDARIES'``
            (Blender's default for UV maps): the scheme's masks inside each UV
            island, linear along seams and boundaries (:mod:`.facevarying`;
            Catmull-Clark and Loop; Butterfly always interpolates linearly),
            taken to their limit inside the islands when the positions are on
            the limit surface, as Blender's modifier does.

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
        limit = uv_smooth == "PRESERVE_BOUNDARIES" and self.has_limit_normals
        key = (uv_smooth, limit, values.shape, values.dtype.str, values.tobytes())
        cache = self.plan.corner_cache  # corner data depends on the faces only, not positions
        if key in cache:  # a redo, or a deformed cage with the same UVs
            return cache[key]
        with pages_for(self.corner_verts.size):  # huge pages off for the largest (pages.py)
            if uv_smooth == "PRESERVE_BOUNDARIES" and self.settings.scheme != "BUTTERFLY":
                out = smooth_corners(self.plan, values, single=True, limit=limit)
            else:
                out = self.plan.per_corner(values)
                for level in self.levels:
                    out = level.carry_corners(out)
        while len(cache) >= 4:  # a few UV maps; drop the oldest
            cache.pop(next(iter(cache)))
        cache[key] = out
        return out

    def finish(self, surface_normals=None):
        """The result with its surface normals and shading (blended) normals.

        Parameters
        ----------
        surface_normals : (V, 3) float, optional
            Vertex normals of the refined mesh computed elsewhere (with the
            same weighting); by default the engine computes them.  Not used
            on the limit surface (:attr:`has_limit_normals`): its exact
            normals are the engine's.

        Returns
        -------
        SubdivisionResult
        """
        if self.subdivided_normals is None:  # one_shot: finished already
            return self
        warnings = list(self.warnings)
        if surface_normals is not None and not self.has_limit_normals:
            surface = normalize(surface_normals)
        elif not self.needs_surface_normals:
            # the shading normals are the subdivided ones: surface normals only on demand
            return replace(self, _surface=None, _surface_lazy=True, warnings=warnings,
                           normals=self.subdivided_normals, split_corner_normals=None)
        else:
            surface = self._engine_surface_normals(warnings)
        return self._blended(_surface=surface, _surface_lazy=False, warnings=warnings)

    def _blended(self, **changes):
        """The result with ``changes`` and its shading normals blended anew (§4.2).

        With sharp edges the subdivided and surface normals live on the cut
        mesh (one per fan), so the blend weights are looked up there and the
        shading normals come out per corner.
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

        Only the blend weights and the shading normals are recomputed (paper
        §4.2); positions, subdivided and surface normals are reused.

        Parameters
        ----------
        blend_factor : float, optional
        blend_source : {'ALL', 'IRREGULAR', 'ATTRIBUTE'}, optional
        blend_weights : (V_in,) float, optional
            Per input vertex, for ``blend_source='ATTRIBUTE'``.
        blend_interpolation : {'LINEAR', 'SUBDIVISION'}, optional
            The settings to change (see :class:`.settings.Settings`); None
            keeps the result's own.
        defer_surface : bool
            If the surface normals have not been computed yet (the default
            blend needs none), leave them and the shading normals to the
            caller, as :func:`.pipeline.evaluate` does: ``normals`` is None
            until :meth:`finish`.

        Returns
        -------
        SubdivisionResult
        """
        if self.subdivided_normals is None:
            raise SubdivisionError("this result was made to be written once (one_shot) and "
                                   "keeps no subdivided normals to blend anew: subdivide again")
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
        """Whether :meth:`finish` needs surface normals for the shading normals
        (False for the default blend, which leaves the subdivided normals)."""
        return self.plan.sharp is not None or not is_identity_blend(
            self.settings.blend_factor, self.blend_weights)

    def interpolate_vertices(self, values, rule="LINEAR"):
        """Carry per-vertex data to the refined vertices.

        Parameters
        ----------
        values : (V_in,) or (V_in, k) array
        rule : {'LINEAR', 'SUBDIVISION'}
            Linear interpolation on the coarse faces, or the scheme's masks
            (and the limit mask when the positions are on the limit surface,
            so that e.g. shape keys stay on the positions).

        Returns
        -------
        (V,) or (V, k) float64
        """
        values = self.plan.per_vertex(values)
        for level in self.levels:
            values = (level.linear if rule == "LINEAR" else level.stencil).apply(values)
        if rule != "LINEAR" and self.has_limit_normals:  # where the positions went
            values = self.plan.limit_stencils().position.apply(values)
        return values


def _single(values):
    """``values`` in float32, C-contiguous (Blender's float arrays)."""
    return np.ascontiguousarray(values, dtype=np.float32)


def is_identity_blend(factor, weights):
    """Whether blending gives the subdivided normals themselves (f = 1, every b = 1).

    Parameters
    ----------
    factor : float
        ``f``, the blend factor.
    weights : (V,) float
        ``b``, the blend weights.

    Returns
    -------
    bool
    """
    return float(factor) == 1.0 and bool(np.all(np.asarray(weights) == 1.0))


def blend(surface, subdivided, weights, factor):
    """``normalize(n_surf + f * b * (n_sub - n_surf))`` (paper §4.2, Fig. 6 for f < 0).

    With f = 1 and every weight 1 (the defaults) that is ``n_sub`` itself,
    which is returned as it is (it is unit already).

    Parameters
    ----------
    surface : (V, 3) float
        ``n_surf``, unit surface normals.
    subdivided : (V, 3) float
        ``n_sub``, unit subdivided normals.
    weights : (V,) float
        ``b``, the blend weights.
    factor : float
        ``f``.

    Returns
    -------
    (V, 3) float64
    """
    if is_identity_blend(factor, weights):
        return subdivided
    out = np.subtract(subdivided, surface)  # one (V, 3) array, worked in place
    out *= (float(factor) * weights)[:, None]
    out += surface
    return normalize(out, in_place=True)


__all__ = ["SubdivisionResult", "blend", "is_identity_blend"]
