"""Subdivision shading, level by level (Alexa & Boubekeur 2008).

The pipeline:

0. Check the input (:mod:`.cleanup`): non-manifold edges and vertices are
   kept connected, as Blender's modifier keeps them, and noted in the
   result's warnings.
1. Build each level's stencil table from the topology (:mod:`.schemes`:
   :mod:`.loop`, :mod:`.butterfly`, :mod:`.catmull_clark`), once per
   topology: a :class:`~.plan.Plan`.
2. Push positions through the scheme's tables (or, with ``geometry='FLAT'``,
   through the linear tables of the same connectivity: paper Fig. 8).
3. At level ``normal_level`` compute base normals from that level's mesh
   (§4.1, Fig. 4), then push them through every further level's scheme table,
   normalizing (or taking the spherical average, §3) after each level.
4. With ``use_limit_surface`` (Catmull-Clark, Loop), one more table, the
   limit masks of :mod:`.limit`: positions move to the limit surface and the
   subdivided normals to the limit of their field.
5. Compute the surface normals of the finest mesh (with the limit: the exact
   limit normals from the tangent masks), carry the blend weights to it
   (§4.2), and blend:
   ``n = normalize(n_surf + f * b * (n_sub - n_surf))`` (f < 0: Fig. 6), in
   a :class:`~.result.SubdivisionResult` (:mod:`.result`).

:func:`subdivide` does it all; :func:`evaluate` does steps 2 to 5 with a
plan built before.
"""

import time
from dataclasses import replace

import numpy as np

from .clock import Clock
from .errors import SubdivisionError, first_indices
from .normals import (flipped_faces, flipped_warning, linear_average, normal_warnings,
                      normalize, opposed_rows, spherical_average, vertex_normals_checked)
from .pages import pages_for
from .plan import Plan, as_vertex_values, carry_blend_weights
from .result import SubdivisionResult
from .schemes import SCHEMES
from .settings import Settings


def subdivide(positions, corner_verts, face_offsets, settings=None, *,
              base_normals=None, base_corner_normals=None, blend_weights=None,
              sharp_edges=None, creases=None, plan=None, timings=None, defer_surface=False,
              **overrides):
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
        The input mesh's normals, used with ``normal_weighting='CUSTOM'`` (and 'AUTO').
    base_corner_normals : (C, 3) float, optional
        The input mesh's normal of every corner (a file's or an artist's
        custom normals), instead of ``base_normals``: each vertex of the mesh
        the normals live on averages its own corners' normals, so on a mesh
        cut along sharp edges each side of a hard edge keeps its own normal.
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
        into ``'topology'`` and ``'stencils'``: see :class:`.Plan`) plus those of
        :func:`evaluate`.
    defer_surface : bool
        See :func:`evaluate`.
    **overrides
        Fields of :class:`.Settings` to set (on ``settings``, or on the
        defaults).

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
    with pages_for(_corners_after(settings, corner_verts, face_offsets)):  # (pages.py)
        if plan is None or not plan.fits(settings, corner_verts, face_offsets, sharp_edges,
                                         creases):
            start = time.perf_counter()
            plan = Plan(p.shape[0], corner_verts, face_offsets, settings, sharp_edges, creases,
                        timings)
            if timings is not None:
                timings["plan"] = timings.get("plan", 0.0) + time.perf_counter() - start
        return evaluate(plan, p, settings, base_normals=base_normals,
                        base_corner_normals=base_corner_normals, blend_weights=blend_weights,
                        timings=timings, defer_surface=defer_surface)


def evaluate(plan, positions, settings, *, base_normals=None, base_corner_normals=None,
             blend_weights=None, timings=None, defer_surface=False):
    """Push positions and normals through a plan (see :func:`subdivide`).

    Parameters
    ----------
    plan : Plan
        Built for this mesh's connectivity with the same scheme, levels and
        boundary rule as ``settings``.
    positions : (V, 3) float
    settings : Settings
    base_normals : (V, 3) float, optional
        As for :func:`subdivide`.
    base_corner_normals : (C, 3) float, optional
        As for :func:`subdivide`.
    blend_weights : (V,) float, optional
        As for :func:`subdivide`.
    timings : dict, optional
        Filled with seconds per phase: ``'positions'``, ``'normals'``
        (base and subdivided), ``'limit'`` (positions and normals through
        the limit table, with ``use_limit_surface``), ``'surface'``, ``'blend'``.
    defer_surface : bool
        Leave the surface normals (and so the shading normals) to the
        caller, who passes them to :meth:`.SubdivisionResult.finish`.
        Blender, for example, computes angle-weighted vertex normals of the
        written mesh in multithreaded C++.  On the limit surface the engine's
        exact limit normals are used instead
        (:attr:`.SubdivisionResult.has_limit_normals`).

    Returns
    -------
    SubdivisionResult

    Raises
    ------
    SubdivisionError
        If the plan does not fit ``settings``, or for invalid positions,
        base normals or blend weights.
    """
    if not plan.fits(settings):
        raise SubdivisionError("the plan was built for other scheme, levels or boundary settings")
    settings = settings.resolved(base_normals is not None or base_corner_normals is not None)
    p = _as_positions(positions)
    if p.shape[0] != plan.n_input_verts:
        raise SubdivisionError(
            f"positions must have shape ({plan.n_input_verts}, 3) for this plan; got {p.shape}")
    p = base_positions = plan.per_vertex(p)
    clock = Clock(timings)
    flat = settings.geometry == "FLAT"
    with clock("normals"):
        if settings.normal_weighting == "CUSTOM" and base_corner_normals is not None:
            normals = _corner_normals_per_vertex(plan, base_corner_normals)
        elif settings.normal_weighting == "CUSTOM":
            normals = normalize(plan.per_vertex(
                as_vertex_values(base_normals, plan.n_input_verts, "base_normals", 3)))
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
                normals, cancelled, opposed, it = _average_normals(
                    plan.normal_stencil(depth), normals, settings)
                n_cancelled, n_opposed = n_cancelled + cancelled, n_opposed + opposed
                iterations = max(iterations, it)
    refined = None
    if settings.use_limit_surface and plan.has_limit:
        # the limit: one more table at the finest level, for positions and normals
        with clock("limit"):
            # the normals first: the subdivided ones go before the limit positions come
            normals, cancelled, opposed, it = _average_normals(
                plan.normal_limit_stencil(), normals, settings)
            n_cancelled, n_opposed = n_cancelled + cancelled, n_opposed + opposed
            iterations = max(iterations, it)
            if not flat:  # FLAT positions lie on the coarse faces, their own limit
                refined, p = p, plan.limit_stencils().position.apply(p)
    topo = plan.final
    with clock("blend"):
        b = carry_blend_weights(plan, settings, blend_weights)
    result = SubdivisionResult(
        positions=p, corner_verts=topo.corner_verts, face_offsets=topo.face_offsets,
        edges=topo.edges, corner_edges=topo.corner_edge, normals=None,
        subdivided_normals=normals, _surface=None, blend_weights=b,
        face_origin=plan.face_origin, levels=plan.levels, settings=settings,
        spherical_iterations=iterations, plan=plan,
        warnings=plan.cleaned.warnings + normal_warnings(n_opposed, n_cancelled, undefined)
        + _flip_warnings(plan, settings, base_positions, p),
        sharp_edges=None if plan.sharp is None else plan.sharp.sharp_edges,
        refined_positions=refined, on_limit_surface=refined is not None)
    if defer_surface:
        return result
    with clock("surface"):
        return result.finish()


def _corners_after(settings, corner_verts, face_offsets):
    """The output's corner count, foreseen (:meth:`.Scheme.corners_after`); 0 for input
    that is no sequence (:class:`.Plan` says what is wrong with it)."""
    try:
        return SCHEMES[settings.scheme].corners_after(len(face_offsets) - 1, len(corner_verts),
                                                      settings.levels)
    except TypeError:
        return 0


def _corner_normals_per_vertex(plan, corner_normals):
    """Base normals from corner normals: per vertex of the normals' base mesh (cut along
    the sharp edges, if any), the normalized sum of its corners' unit normals."""
    n = as_vertex_values(corner_normals, plan.input_corner_verts.size, "base_corner_normals", 3)
    topo, _ = plan.normal_space(0)
    sums = np.zeros((topo.n_verts, 3))
    np.add.at(sums, topo.corner_verts, normalize(plan.per_corner(n)))
    return normalize(sums, in_place=True)


def _flip_warnings(plan, settings, base_positions, positions):
    """Butterfly's faces turned inside out, as a warning (:func:`.normals.flipped_faces`)."""
    if settings.scheme != "BUTTERFLY" or settings.geometry == "FLAT":
        return []
    n = flipped_faces(plan.base, base_positions, plan.final, plan.face_origin, positions)
    return flipped_warning(n, plan.final.n_faces)


def _average_normals(table, coarse, settings):
    """Normals through one table: the linear average, or the spherical one (§3).

    Returns
    -------
    normals : (table.n_rows, 3) float64
    cancelled : int
        Rows whose linear sum vanished (:func:`.normals.linear_average`).
    opposed : int
        Rows that kept the linear average (:func:`.normals.opposed_rows`).
    iterations : int
        Of the spherical average (0 for ``'LINEAR'``).
    """
    normals, cancelled = linear_average(table, coarse, count_fallbacks=True)
    if settings.averaging != "SPHERICAL":
        return normals, cancelled, 0, 0
    # the spherical average needs the mask's normals in a common
    # hemisphere (§4.1): rows without one keep the linear average
    opposed = opposed_rows(table, coarse, normals)
    spherical, iterations = spherical_average(table, coarse, settings.spherical_tolerance,
                                              settings.spherical_iterations)
    normals[~opposed] = spherical[~opposed]
    return normals, cancelled, int(opposed.sum()), iterations


def _as_positions(positions):
    """Positions as a (V, 3) float64 array, or :class:`SubdivisionError`."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise SubdivisionError(f"positions must have shape (V, 3); got {p.shape}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise SubdivisionError(
            f"{int(bad.sum())} vertex position(s) are not finite numbers "
            f"(vertices {first_indices(bad)})")
    return p


__all__ = ["subdivide", "evaluate"]
