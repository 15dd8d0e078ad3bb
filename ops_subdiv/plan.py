"""The plan: every level's connectivity and stencil tables for one mesh topology.

Building the tables is the part of subdivision shading (Alexa & Boubekeur
2008) that depends only on the connectivity and the scheme: a :class:`Plan`
checks the input (:mod:`.cleanup`), refines it level by level with
the scheme (:mod:`.schemes`), and, with sharp edges, refines the mesh cut
along them for the normals (:mod:`.sharp`).  It also carries the blend
weights to the finest level (:func:`carry_blend_weights`, paper §4.2), which
depend on the tables and the settings but not on the positions.
"""

import numpy as np

from . import stencils, threads
from .cleanup import clean
from .clock import Clock
from .creases import crease_sharpness
from .errors import SubdivisionError
from .limit import LIMIT_SCHEMES, LimitStencils, finest_sharpness
from .schemes import irregular_vertices, refine_all
from .sharp import CutMesh, sharp_half_edges
from .topology import INDEX, LEVEL_INDEX


class Plan:
    """Every level's connectivity and stencil tables for one mesh topology.

    Building the plan is the part of subdivision that depends only on the
    connectivity and the scheme; :func:`.pipeline.evaluate` then pushes any
    positions, normals and blend weights through it.  A deforming mesh (same
    faces, new positions every frame) builds its plan once.

    The input faces are taken as Blender's modifier takes them
    (:func:`.cleanup.clean`: faces of fewer than three corners dropped,
    non-manifold edges and vertices kept connected as creases and corners);
    ``cleaned.warnings`` says what was found.

    Parameters
    ----------
    n_verts : int
        ``V``: vertices of the input mesh.
    corner_verts : (C,) int
    face_offsets : (F + 1,) int
    settings : Settings
        Only ``scheme``, ``levels`` and ``boundary_smooth`` matter here (with
        ``use_limit_surface`` the limit tables are built at once rather than
        on first use: :meth:`limit_stencils`).
    sharp_edges : (S, 2) int, optional
        As for :func:`.pipeline.subdivide`.
    creases : tuple, optional
        As for :func:`.pipeline.subdivide`.
    timings : dict, optional
        Filled with seconds per phase: ``'topology'`` (clean-up, the input's
        connectivity and every level's split) and ``'stencils'`` (the
        scheme's masks as tables) and, with ``use_limit_surface``,
        ``'limit_stencils'`` (the limit masks of the finest level; on a large
        mesh with more than one thread they are built beside the evaluation,
        so this phase overlaps ``'positions'`` and ``'normals'``).

    Attributes
    ----------
    key : tuple
        :func:`plan_key` of the settings it was built for.
    cleaned : Cleaned
        The checked input (:func:`.cleanup.clean`), with its warnings.
    base : Topology
        Connectivity of the cleaned input (level 0).
    base_vertex_sharpness : (V,) float or None
        The vertex sharpness of ``base`` (creases, non-manifold corners),
        None without either.
    levels : list of Refinement
        One per level, with its map (``stencil``: a stencil table, or the same map
        applied without one, :class:`.stencils.TablelessMap`).
    face_origin : (F',) int
        The input face under every face of the finest level.
    sharp : CutMesh or None
        The mesh cut along the sharp edges, with its own levels for the
        normals (:mod:`.sharp`); None without sharp edges.
    corner_cache : dict
        Interpolated corner data (UV maps) by input, shared by every result
        of the plan.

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
            self.input_creases = as_creases(creases, n_verts)
            self.corner_cache = {}  # corner data depends on the faces only, not positions
            self.input_sharp = (None if sharp_edges is None
                                else np.array(sharp_edges, dtype=INDEX).reshape(-1, 2))
            self.n_input_verts = int(n_verts)
            self.input_corner_verts = np.array(corner_verts, dtype=INDEX)
            self.input_face_offsets = np.array(face_offsets, dtype=INDEX)
            self.cleaned = clean(n_verts, corner_verts, face_offsets)
            c = self.cleaned
            self.base = c.topology
            es, vs = crease_sharpness(self.base, c.vertex_origin, self.input_creases,
                                      two_edge_vertices=settings.scheme == "CATMULL_CLARK")
            self.base_vertex_sharpness = vs  # the normals' cut mesh takes it (sharp.py)
        self.levels = refine_all(self.base, settings.scheme, settings.levels,
                                 settings.boundary_smooth, es, vs, clock)
        origin = (np.arange(self.base.n_faces, dtype=LEVEL_INDEX) if c.face_origin is None
                  else c.face_origin.astype(LEVEL_INDEX))
        for level in self.levels:
            if level.face_parent is None:  # each parent face's children in a row
                origin = np.repeat(origin, level.topology.n_faces // max(level.parent.n_faces, 1))
            else:
                origin = origin[level.face_parent]
        self.face_origin = origin
        self.sharp = None
        if self.input_sharp is not None and self.input_sharp.size:
            cut = sharp_half_edges(self.base, c.vertex_origin, self.input_sharp)
            if cut.any():
                self.sharp = CutMesh(self, cut, settings, clock)
        self._limits = {}
        self._limits_job = None
        if settings.use_limit_surface and self.has_limit:
            # one more table at the finest level (and the cut mesh's); on a large mesh it
            # is built by a pool thread while the caller pushes positions and normals
            # through the levels (the first limit_stencils() call waits for it)
            grain = stencils.MIN_ENTRIES_PER_THREAD
            if threads.threads_for(self.final.n_corners, grain) > 1:
                self._limits_job = threads.pool().submit(self._build_limits, timings)
            else:
                self._build_limits(timings)

    def normal_space(self, depth):
        """Where the normals of level ``depth`` live (cut along sharp edges, or not).

        Parameters
        ----------
        depth : int
            0 = the base mesh.

        Returns
        -------
        topology : Topology
            The mesh the normals are computed and refined on.
        where : (V_n,) int
            For each of its vertices, the vertex of the whole mesh.
        """
        if self.sharp is None:
            topo = self.topology(depth)
            return topo, np.arange(topo.n_verts, dtype=INDEX)
        return self.sharp.topology(depth), self.sharp.to_plain[depth]

    def normal_stencil(self, depth):
        """The table that carries normals from level ``depth`` to ``depth + 1``.

        Parameters
        ----------
        depth : int

        Returns
        -------
        StencilTable
            The scheme's table, of the mesh cut along sharp edges if there are any.
        """
        levels = self.levels if self.sharp is None else self.sharp.levels
        return levels[depth].stencil

    @property
    def has_limit(self):
        """bool: whether the scheme's vertices move to a limit (not Butterfly's, which
        interpolates: :mod:`.limit`)."""
        return self.key[0] in LIMIT_SCHEMES

    def limit_stencils(self, cut=False):
        """The limit masks of the finest level (:class:`.limit.LimitStencils`), built
        on first use and kept.

        Parameters
        ----------
        cut : bool
            Those of the mesh cut along sharp edges (for the normals) instead.

        Returns
        -------
        LimitStencils
        """
        job = self._limits_job
        if job is not None:  # being built beside the evaluation: wait for it
            self._limits_job = None
            job.result()
        return self._limit_stencils_now(cut)

    def _build_limits(self, timings):
        """Build the limit tables of the positions and the normals (a clock of its
        own: it may run in a pool thread beside the caller's)."""
        with Clock(timings)("limit_stencils"):
            self._limit_stencils_now(False), self._limit_stencils_now(True)

    def _limit_stencils_now(self, cut):
        """:meth:`limit_stencils`, built here if not yet."""
        cut = cut and self.sharp is not None
        if cut not in self._limits:
            levels = self.sharp.levels if cut else self.levels
            self._limits[cut] = LimitStencils(levels[-1].topology, self.key[0],
                                              self.key[2] or "ALL", *finest_sharpness(levels),
                                              levels=self.key[1])
        return self._limits[cut]

    def normal_limit_stencil(self):
        """StencilTable: the limit mask of the normals' finest level (cut along
        sharp edges if there are any), as :meth:`normal_stencil` is of a level."""
        return self.limit_stencils(cut=True).position

    @property
    def final(self):
        """Topology of the finest level."""
        return self.levels[-1].topology if self.levels else self.base

    def topology(self, depth):
        """Topology of level ``depth``.

        Parameters
        ----------
        depth : int
            0 = the cleaned input mesh.

        Returns
        -------
        Topology
        """
        return self.base if depth == 0 else self.levels[depth - 1].topology

    def fits(self, settings, corner_verts=None, face_offsets=None, sharp_edges=None,
             creases=None):
        """Whether this plan serves ``settings`` (and, if given, these faces,
        sharp edges and creases).

        Parameters
        ----------
        settings : Settings
        corner_verts : (C,) int, optional
            With ``face_offsets``: compare the faces, sharp edges and creases
            too (else only the settings).
        face_offsets : (F + 1,) int, optional
        sharp_edges : (S, 2) int, optional
        creases : tuple, optional
            As for :func:`.pipeline.subdivide`.

        Returns
        -------
        bool
        """
        if self.key != plan_key(settings):
            return False
        if corner_verts is not None:
            if not _same_creases(self.input_creases, as_creases(creases, self.n_input_verts)):
                return False
            theirs = None if sharp_edges is None else np.asarray(sharp_edges).reshape(-1, 2)
            if (self.input_sharp is None) != (theirs is None) or (
                    theirs is not None and not np.array_equal(self.input_sharp, theirs)):
                return False
        return corner_verts is None or (
            np.array_equal(self.input_corner_verts, corner_verts)
            and np.array_equal(self.input_face_offsets, face_offsets))

    def per_vertex(self, values):
        """Input per-vertex values for the cleaned base mesh (copies for cut vertices).

        Parameters
        ----------
        values : (V_in,) or (V_in, k) array or None

        Returns
        -------
        (V,) or (V, k) array or None
            ``values`` itself when the clean-up copied no vertex.
        """
        origin = self.cleaned.vertex_origin
        return values if values is None or origin is None else np.asarray(values)[origin]

    def per_corner(self, values):
        """Input per-corner values for the cleaned base mesh.

        Parameters
        ----------
        values : (C_in,) or (C_in, k) array

        Returns
        -------
        (C,) or (C, k) array
            ``values`` itself when the clean-up removed no corner.
        """
        origin = self.cleaned.corner_origin
        return values if origin is None else np.asarray(values)[origin]


def plan_key(settings):
    """The settings a :class:`Plan` depends on.

    Parameters
    ----------
    settings : Settings

    Returns
    -------
    tuple
        ``(scheme, levels, boundary_smooth)``, the boundary rule None where
        the scheme does not read it (all but Catmull-Clark).
    """
    smooth = settings.boundary_smooth if settings.scheme == "CATMULL_CLARK" else None
    return (settings.scheme, settings.levels, smooth)


def carry_blend_weights(plan, settings, blend_weights=None):
    """Blend weights of the finest level (paper §4.2).

    Base weights from ``settings.blend_source`` are carried level by level with
    the linear or the scheme's tables, clamped to [0, 1]; with ``'IRREGULAR'``
    the extraordinary vertices that refinement creates (Catmull-Clark face
    points of non-quad faces) get weight 1 as well.

    Parameters
    ----------
    plan : Plan
    settings : Settings
        Its ``blend_source``, ``blend_interpolation`` and ``scheme``.
    blend_weights : (V_in,) float, optional
        Per input vertex, for ``blend_source='ATTRIBUTE'``.

    Returns
    -------
    (V,) float64
        Per vertex of the finest level.

    Raises
    ------
    SubdivisionError
        If ``'ATTRIBUTE'`` weights are missing, of another shape or not finite.
    """
    if settings.blend_source == "ALL":
        return np.ones(plan.final.n_verts)  # affine maps keep a constant 1
    if blend_weights is not None:
        blend_weights = plan.per_vertex(
            as_vertex_values(blend_weights, plan.n_input_verts, "blend_weights"))
    b = _base_blend_weights(plan.base, settings, blend_weights)
    linear = settings.blend_interpolation == "LINEAR"
    for level in plan.levels:
        b = np.clip((level.linear if linear else level.stencil).apply(b), 0.0, 1.0)
        if settings.blend_source == "IRREGULAR":
            b[level.new_irregular] = 1.0
    return b


def _base_blend_weights(topo, settings, blend_weights):
    """Blend weights of the base mesh, before any level (``blend_source`` not ``'ALL'``)."""
    if settings.blend_source == "IRREGULAR":
        return irregular_vertices(topo, settings.scheme).astype(np.float64)
    return np.clip(as_vertex_values(blend_weights, topo.n_verts, "blend_weights"), 0.0, 1.0)


def as_creases(creases, n_verts):
    """Check the caller's creases.

    Parameters
    ----------
    creases : tuple or None
        ``(pairs, edge_sharpness, vertex_sharpness)`` as for
        :func:`.pipeline.subdivide`.
    n_verts : int
        ``V``: vertices of the input mesh.

    Returns
    -------
    tuple or None
        ``(pairs (S, 2) int64, edge_sharpness (S,) float64, vertex_sharpness
        (V,) float64 or None)``; None when no sharpness is above 0.

    Raises
    ------
    SubdivisionError
        For sharpness of the wrong shape, negative or not finite.
    """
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
        vertex_values = as_vertex_values(vertex_values, n_verts, "vertex sharpness")
    if np.any(edge_values < 0) or (vertex_values is not None and np.any(vertex_values < 0)):
        raise SubdivisionError("crease sharpness must not be negative")
    if not np.any(edge_values > 0) and (vertex_values is None or not np.any(vertex_values > 0)):
        return None
    return pairs, edge_values, vertex_values


def _same_creases(a, b):
    """Whether two results of :func:`as_creases` are equal."""
    if a is None or b is None:
        return a is None and b is None
    return (np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            and ((a[2] is None and b[2] is None)
                 or (a[2] is not None and b[2] is not None and np.array_equal(a[2], b[2]))))


def as_vertex_values(values, n_verts, name, width=None):
    """Check caller-given per-vertex values: present, of shape (V,) or (V, width), finite.

    Parameters
    ----------
    values : (V,) or (V, width) float or None
    n_verts : int
        ``V``: vertices of the input mesh.
    name : str
        What the values are, for the message.
    width : int, optional

    Returns
    -------
    (V,) or (V, width) float64

    Raises
    ------
    SubdivisionError
        If ``values`` is None, of another shape, or not finite.
    """
    if values is None:
        raise SubdivisionError(f"{name} are needed for these settings but none were given")
    v = np.asarray(values, dtype=np.float64)
    shape = (n_verts,) if width is None else (n_verts, width)
    if v.shape != shape:
        raise SubdivisionError(f"{name} must have shape {shape}; got {v.shape}")
    if not np.isfinite(v).all():
        raise SubdivisionError(f"{name} contain values that are not finite numbers")
    return v


__all__ = ["Plan", "plan_key", "carry_blend_weights", "as_creases", "as_vertex_values"]
