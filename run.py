"""A run: subdivide the selected meshes in place, everything or nothing.

A run works in two phases: first every mesh is read and subdivided by the
engine (:func:`compute_all`); only when all of them succeeded is anything
written (:func:`write_job`).  An error therefore cancels with every object
untouched.

Every run reads an object's cage (its original mesh, see :mod:`cage`) when it
has one, so running again or changing a setting never compounds subdivisions.
:func:`apply` is the one path for the operator, Live (a setting changed in
the panel re-applies at once, :func:`live_update`) and Edit Cage's Finish.

Words: a *job* (:class:`MeshJob`) is one mesh datablock of a run; *props* is
a holder of the Blender properties (the operator, or an object's
``subdivision_shading``); *settings* is the engine's ``ops_subdiv.Settings``.
"""

import contextlib
import dataclasses
from dataclasses import dataclass, field

import bpy

import numpy as np

from . import attributes, cage, compat, deform, mesh_io, messages, preferences, visualize
from .cache import ResultCache, content_digest, result_key, topology_key
from .names import DEFORM_SETTING_NAMES, RESERVED_NAMES, SETTING_NAMES
from .ops_subdiv import SCHEMES, Settings, SubdivisionError, subdivide, threads
from .ops_subdiv.pages import pages_for
from .ops_subdiv.sharp import faceted_warning
from .ops_subdiv.stencils import release_scratch


class Cancel(Exception):
    """Stops the run with a user-ready error message; nothing is written."""


@dataclass
class RunRecord:
    """What the last run did: the command reports it (an operator returns only its state)."""

    ok: bool = False
    reports: list = field(default_factory=list)  # (level, text), ordered
    n_objects: int = 0
    faces_in: int = 0  # of the meshes read (the cages, where the objects have one)
    faces_out: int = 0


#: The last run's record (:func:`apply` fills it).
LAST_RUN = RunRecord()

#: The largest output (faces) for runs of the command (``--max-faces``); None:
#: the preferences' limit.
MAX_FACES_OVERRIDE = None


def max_output_faces(context):
    """The output-size limit of a run: the command's, else the preferences'."""
    if MAX_FACES_OVERRIDE is not None:
        return MAX_FACES_OVERRIDE
    return preferences.max_output_faces(context)


@dataclass
class MeshJob:
    """One mesh datablock to subdivide, and the objects of the run using it."""

    mesh: bpy.types.Mesh  # written
    cage: bpy.types.Mesh | None = None  # read, when the objects have one
    objects: list = field(default_factory=list)
    output: mesh_io.MeshOutput | None = None
    faces_in: int = 0
    faces_out: int = 0
    blend_weights: object = None  # (V',) final blend weights, for visualize
    result: object = None  # the engine's result (finished while writing)
    cache_key: tuple = ()  # its keys in RESULTS
    signature: tuple = ()  # (topology, data) of the output, see write_job
    keep: str | None = None  # what the write keeps of the mesh (reusable)
    unchanged: bool = False  # the mesh holds this very output: nothing to write
    carried: str = ""  # signature of what decides the data written (compute_job)
    verified: bool = False  # the mesh's data was checked against the stored digest
    settings: object = None  # the engine settings of its run, 'AUTO' resolved (compute_job)
    follows: bool = False  # it follows its deformation (deform.follows; compute_job)
    corners_out: int = 0  # its output's face corners, foreseen (compute_all)

    @property
    def source(self):
        """The mesh that is read: the cage, or the mesh itself on a first run."""
        return self.cage if self.cage is not None else self.mesh


# --- Properties and engine settings ---------------------------------------------

def settings_from(props):
    """Build the engine settings from the properties.

    Parameters
    ----------
    props : properties.SettingsMixin or any object with the setting names
        The operator, an object's ``subdivision_shading``, or the command's options.

    Returns
    -------
    ops_subdiv.Settings

    Raises
    ------
    ops_subdiv.SubdivisionError
        When the combination is invalid (e.g. Normal Level above Levels).
    """
    return Settings(**{f.name: getattr(props, f.name) for f in dataclasses.fields(Settings)})


def copy_settings(src, dst):
    """Copy every Subdivision Shading setting from one holder to another.

    Parameters
    ----------
    src, dst : properties.SettingsMixin
        Operator or property group.
    """
    for name in SETTING_NAMES + DEFORM_SETTING_NAMES:
        value = getattr(src, name)
        if getattr(dst, name) != value:  # a set tags the object, even to the same value
            setattr(dst, name, value)


# --- Live: a changed setting re-applies at once ---------------------------------

_live_suspended = 0


@contextlib.contextmanager
def suspend_live():
    """Within this block, setting properties does not re-apply (Live).

    Used when the add-on itself writes settings (after a run, or a status).
    """
    global _live_suspended
    _live_suspended += 1
    try:
        yield
    finally:
        _live_suspended -= 1


def live_suspended():
    """True inside :func:`suspend_live`."""
    return _live_suspended > 0


def live_update(obj, context):
    """Re-apply an object's stored settings after one of them changed (Live).

    The outcome is kept in ``obj.subdivision_shading.status`` for the panel,
    since a property update cannot report.
    """
    props = obj.subdivision_shading
    if obj.type != 'MESH':
        return
    if obj.mode != 'OBJECT':  # the change is kept; it applies on the next change or Apply
        with suspend_live():
            props.status = messages.live_not_applied_message(obj.name, obj.mode)
        return
    ok, reports = apply(context, [obj], props)
    level, message = reports[-1]
    status = message if ok or level != 'ERROR' else "Error: " + message
    if props.status != status:
        with suspend_live():
            props.status = status


# --- Phase one: check and compute -----------------------------------------------

def collect_jobs(objects):
    """Group the objects by mesh datablock.

    Parameters
    ----------
    objects : iterable of bpy.types.Object

    Returns
    -------
    jobs : list of MeshJob
        One per mesh (and cage) with faces, each mesh once however many
        objects share it.
    non_mesh : list of str
        Names of the objects that are not meshes.
    no_faces : list of str
        Names of the mesh objects without faces.
    """
    jobs, non_mesh, no_faces = {}, [], []
    for obj in objects:
        if obj.type != 'MESH':
            non_mesh.append(obj.name)
        elif len(cage.source_mesh(obj).polygons) == 0:
            no_faces.append(obj.name)
        else:
            obj_cage = cage.cage_of(obj)
            key = (obj.data.as_pointer(), obj_cage and obj_cage.as_pointer())
            jobs.setdefault(key, MeshJob(mesh=obj.data, cage=obj_cage)).objects.append(obj)
    return list(jobs.values()), non_mesh, no_faces


def check_job(job, settings, limit):
    """Refuse a mesh that cannot or should not be rewritten.

    Raises
    ------
    Cancel
    """
    name = job.objects[0].name
    for obj in job.objects:
        if (message := messages.linked_message(obj)) is not None:
            raise Cancel(message)
    if job.mesh.is_editmode:
        raise Cancel(f"'{name}' is in Edit Mode; switch to Object Mode")
    holders = cage.cage_users(job.mesh)
    if holders:
        raise Cancel(messages.cage_as_data_message(
            [obj.name for obj in job.objects], job.mesh.name, holders[0].name))
    # positions, faces and normals here; the rest before a write that rewrites it
    if job.cage is not None and (message := cage.edited_message(job.objects[0], full=False)):
        raise Cancel(message)
    source = job.source
    check_names(job.objects[0], source)
    estimate = SCHEMES[settings.scheme].faces_after(
        len(source.polygons), len(source.loops), settings.levels)
    data = messages.carried_values(*data_counts(job.objects[0], source))
    if messages.run_bytes(estimate, data) > messages.run_bytes(limit):
        raise Cancel(messages.too_large_message(name, estimate, settings.levels, limit, data))


def check_names(obj, mesh):
    """Refuse vertex groups whose names the result's attributes take (``position``,
    ``custom_normal``, a UV map's or an attribute's name, an internal ``.`` name):
    writing them would clobber that data.

    Raises
    ------
    Cancel
    """
    taken = {attribute.name for attribute in mesh.attributes} | set(RESERVED_NAMES)
    for group in obj.vertex_groups:
        if group.name.startswith(".") or group.name in taken:
            raise Cancel(messages.reserved_group_message(obj.name, group.name))


def data_counts(obj, mesh):
    """What a run carries besides the geometry (for the size estimate).

    Returns
    -------
    point, corner, face : int
        Values per element of the carried attributes of each domain (UV maps
        count as corner values, shape keys as three point values each).
    groups : int
        Vertex groups.
    """
    point = corner = face = 0
    for attribute in mesh.attributes:
        if (attribute.name.startswith(".") or attribute.name in mesh_io.HANDLED_ATTRIBUTES
                or not attributes.carried(attribute)):
            continue
        width = attributes.LAYOUT[attribute.data_type][1]
        if attribute.domain == 'POINT':
            point += width
        elif attribute.domain == 'CORNER':
            corner += width
        else:
            face += width
    if len(mesh.uv_layers):
        corner -= 2  # the first UV map is part of the plain run's memory
    if mesh.shape_keys is not None:
        point += 3 * len(mesh.shape_keys.key_blocks)
    return point, corner, face, (len(obj.vertex_groups) if obj is not None else 0)


#: Plans and results of recent runs (see cache.py): redo with other blend
#: settings reblends, a deformed mesh with the same faces reuses its plan.
RESULTS = ResultCache(capacity=2)

#: Weightings whose surface normals Blender computes itself (angle-weighted).
BLENDER_SURFACE_WEIGHTINGS = {'ANGLE', 'CUSTOM'}


def release_plans():
    """Drop the kept plans and results (:data:`RESULTS`) and the engine's work arrays.

    For work that is never re-run, e.g. each conversion of the command: a plan
    holds several times the size of the output mesh (docs/speed.md).
    """
    RESULTS.clear()
    release_scratch()


def cached_subdivide(mesh_input, settings, base_normals, blend_weights):
    """``subdivide`` through :data:`RESULTS`.

    With angle-weighted surface normals the result is left unfinished
    (``normals`` None): :func:`write_job` finishes it with Blender's own
    vertex normals of the written mesh, and stores it under ``key``.

    Returns
    -------
    result : ops_subdiv.SubdivisionResult
    key : tuple
        The result's cache key (see :mod:`cache`).

    Raises
    ------
    SubdivisionError
    """
    sharp, creases = mesh_input.sharp_edges, mesh_input.creases
    plan_key = topology_key(mesh_input.corner_verts, mesh_input.face_offsets,
                            len(mesh_input.positions), settings, sharp,
                            *(creases if creases is not None else ()))
    key = (plan_key, result_key(plan_key, mesh_input.positions, base_normals, settings))
    previous = RESULTS.result(key[1])
    if previous is not None:
        return previous.reblend(settings.blend_factor, settings.blend_source,
                                blend_weights, settings.blend_interpolation,
                                defer_surface=settings.normal_weighting
                                in BLENDER_SURFACE_WEIGHTINGS), key
    # Blender's vertex normals serve as surface normals unless sharp edges split them
    defer = settings.normal_weighting in BLENDER_SURFACE_WEIGHTINGS and sharp is None
    result = subdivide(mesh_input.positions, mesh_input.corner_verts,
                       mesh_input.face_offsets, settings, base_corner_normals=base_normals,
                       blend_weights=blend_weights, sharp_edges=sharp, creases=creases,
                       plan=RESULTS.plan(plan_key), defer_surface=defer)
    return result, key


def finish_with_blender_normals(mesh, result):
    """Complete a deferred result with Blender's vertex normals of ``mesh``.

    ``mesh`` holds the result's geometry and is about to get the result's
    custom normals (any it has are dropped first).  The default blend needs
    no surface normals and reads none.  Blender's vertex normals are
    angle-weighted like the engine's ``'ANGLE'``; where Blender has no unit
    normal (degenerate faces) the engine computes all of them instead, with
    its documented fallbacks.
    """
    if not result.needs_surface_normals or result.has_limit_normals:
        # the default blend reads no surface normals; on the limit surface the engine's
        # exact limit normals are used, not Blender's of the refined mesh
        return result.finish(None)
    surface = compat.read_surface_normals(mesh, drop_custom=True)
    squared = np.einsum("ij,ij->i", surface, surface)
    if not np.all(np.abs(squared - 1.0) < 2e-3):  # |n| within about 1e-3 of 1
        return result.finish(None)
    return result.finish(surface.astype(np.float64))


def join_job(job, mesh_input, props, custom_normals, reports):
    """The job's mesh input with its split vertices joined (``join_split_vertices``).

    ``custom_normals`` are the mesh's corner normals when it has custom ones
    (None otherwise: every joined edge stays sharp).  An object that follows
    its deformation is not joined: its modifier reads the cage's own vertices.
    """
    if not props.join_split_vertices or job.follows:
        return mesh_input
    try:
        mesh_input, joined = mesh_io.join_split_vertices(mesh_input, custom_normals)
    except SubdivisionError as error:
        raise Cancel(messages.object_message(job.objects[0].name, error)) from error
    name = job.objects[0].name
    if joined.n_joined:
        reports.append(('INFO', messages.joined_message(name, joined.n_joined, joined.n_seams)))
    if joined.differing:
        reports.append(('WARNING', messages.joined_differing_message(name, joined.differing)))
    return mesh_input


def base_normals_of(mesh, mesh_input, settings, custom_normals, name, reports):
    """The base normals a run gives the engine, and its settings with Auto resolved.

    'CUSTOM' takes the mesh's corner normals (its own normals when it has no
    custom ones, with a WARNING); 'AUTO' takes ``custom_normals`` (the mesh's
    custom corner normals, or None) when they are authored
    (:func:`mesh_io.authored_normals`) and Normal Level is 0, else it is 'ANGLE'.

    Returns
    -------
    settings : ops_subdiv.Settings
        With ``normal_weighting`` never 'AUTO'.
    base_corner_normals : (C, 3) float32 array or None
        Per engine corner.
    """
    weighting = settings.normal_weighting
    corners = None
    if weighting == 'CUSTOM':
        corners = custom_normals
        if corners is None:
            corners = compat.read_corner_normals(mesh)
            reports.append(('WARNING', messages.custom_normals_fallback_message(name)))
    elif weighting == 'AUTO' and settings.normal_level == 0:
        corners, faceted = mesh_io.authored_normals(mesh, custom_normals)
        if corners is not None:
            reports.append(('INFO', messages.custom_normals_kept_message(name)))
        elif faceted:
            reports.append(('INFO', messages.faceted_normals_message(name)))
    if corners is not None:
        corners = corners[mesh_input.corner_source]
    return settings.resolved(corners is not None), corners


def compute_job(job, settings, props, reports, keep_cage=True):
    """Read one mesh and subdivide it; fill ``job.output``.

    Parameters
    ----------
    job : MeshJob
    settings : ops_subdiv.Settings
    props : properties.SettingsMixin
        For ``blend_attribute``, ``store_blend_weights`` and the Blender-side settings.
    reports : list of (str, str)
        ``(level, text)`` reports are appended here.
    keep_cage : bool
        False for a final result: it is written once and not kept, so it keeps
        nothing for a re-blend (``SubdivisionResult.one_shot``).

    Raises
    ------
    Cancel
    """
    mesh, obj = job.source, job.objects[0]
    mesh_input = mesh_io.read_mesh(mesh, triangles_only=SCHEMES[settings.scheme].needs_triangles,
                                   obj=obj, use_sharp_edges=props.use_sharp_edges,
                                   use_creases=props.use_creases)
    if mesh_input.n_triangulated:
        reports.append(('INFO', messages.triangulation_message(
            obj.name, mesh_input.n_triangulated, settings.scheme)))
    job.follows = deform.follows(props, job.objects, mesh, keep_cage)
    custom_normals = compat.read_corner_normals(mesh) if mesh.has_custom_normals else None
    mesh_input = join_job(job, mesh_input, props, custom_normals, reports)
    if mesh_input.sharp_edges is not None:
        faceted = faceted_warning(len(mesh_input.positions), mesh_input.corner_verts,
                                  mesh_input.face_offsets, mesh_input.sharp_edges)
        if faceted:
            reports.append(('WARNING', messages.object_message(obj.name, faceted)))

    settings, base_normals = base_normals_of(mesh, mesh_input, settings, custom_normals,
                                             obj.name, reports)
    job.settings = settings
    blend_weights = None
    if settings.blend_source == 'ATTRIBUTE':
        try:
            blend_weights = mesh_io.read_blend_weights(obj, mesh, props.blend_attribute)
        except mesh_io.BlendWeightsError as error:
            raise Cancel(str(error)) from error

    try:
        result, job.cache_key = cached_subdivide(mesh_input, settings, base_normals,
                                                 blend_weights)
    except SubdivisionError as error:
        raise Cancel(messages.object_message(obj.name, error)) from error

    overflow = mesh_io.overflowing_vertices(result)
    if overflow:
        raise Cancel(messages.overflow_message(obj.name, overflow, settings.scheme))
    for warning in result.warnings:
        reports.append(('WARNING', messages.object_message(obj.name, warning)))
    for user in job.objects:
        seam = mesh_io.mirror_seam_vertices(user, mesh_input)
        if seam:
            reports.append(('WARNING', messages.mirror_message(user.name, seam)))
    dropped = mesh_io.dropped_data(mesh)
    if dropped:
        reports.append(('WARNING', messages.dropped_data_message(obj.name, dropped)))
    if not keep_cage:  # final: written once, never re-blended (RESULTS keeps only cages')
        # rebound here, so the full result goes now (a helper given it would keep this
        # frame's reference alive through the UV maps: 124 -> 158 MB at 500k faces);
        # released, so its float64 arrays go before the float32 ones are made
        result = result.one_shot(release=True)
    release_scratch()  # the engine's work arrays: not needed for the UV maps and the rest
    job.output = mesh_io.build_output(mesh_input, result, props.store_blend_weights,
                                      props.uv_smooth)
    if not keep_cage and result.normals is not None:  # its data are carried: no plan to write
        job.output.result = result = result.detached()
    job.faces_in = mesh_input.n_faces
    job.faces_out = result.n_faces
    job.blend_weights = result.blend_weights
    job.result = result
    # what decides the data written (not the positions): the plan, the settings but
    # the blend ones, and the cage's UV maps, attributes, shape keys and vertex groups
    job.carried = content_digest((
        repr(job.cache_key[0]), job.cache_key[1][2], props.uv_smooth,
        mesh_input.material_index, mesh_input.uv_maps, mesh_input.attributes,
        mesh_input.shape_keys, mesh_input.vertex_groups))
    job.signature = (repr(job.cache_key[0]), content_digest((job.cache_key[1], job.carried)))


def note_context(job, settings, reports):
    """INFO reports on what the run does to an object's other data."""
    if job.follows:
        reports.extend(deform.notes(job.objects[0], settings))
    else:
        for obj in job.objects:
            if len(obj.modifiers):
                reports.append(('INFO', messages.modifiers_message(obj.name,
                                                                   len(obj.modifiers))))
    settings = job.settings or settings
    if job.source.has_custom_normals and settings.normal_weighting != 'CUSTOM':
        reports.append(('INFO', messages.custom_normals_replaced_message(job.objects[0].name)))


def compute_all(objects, props, reports, limit=preferences.DEFAULT_MAX_FACES, progress=None,
                keep_cage=True):
    """Phase one: check and compute every mesh of ``objects``, writing nothing.

    ``limit`` is the largest output (faces) allowed for one mesh.
    ``progress`` (a :class:`Progress`) is begun with two steps per mesh, one
    to compute and one to write, and advanced after each computed mesh.
    ``keep_cage`` False makes every result final (:func:`compute_job`).

    Returns
    -------
    list of MeshJob
        Every job has its output.

    Raises
    ------
    Cancel
    """
    try:
        settings = settings_from(props)
    except SubdivisionError as error:
        raise Cancel(f"Invalid settings: {error}") from error
    jobs, non_mesh, no_faces = collect_jobs(objects)
    if non_mesh:
        reports.append(('WARNING', messages.skipped_message(non_mesh)))
    if no_faces:
        reports.append(('WARNING', messages.no_faces_message(no_faces)))
    if not jobs:
        raise Cancel("No selected mesh has faces")
    for job in jobs:
        check_job(job, settings, limit)
    if progress is not None:
        progress.begin(2 * len(jobs))
    for step, job in enumerate(jobs, start=1):
        source = job.source
        job.corners_out = SCHEMES[settings.scheme].corners_after(
            len(source.polygons), len(source.loops), settings.levels)
        with pages_for(job.corners_out):  # huge pages off for the largest (ops_subdiv.pages)
            compute_job(job, settings, props, reports, keep_cage)
        note_context(job, settings, reports)
        if progress is not None:
            progress.update(step)
    return jobs


# --- Phase two: write -----------------------------------------------------------

def reusable(job):
    """What of the object's current mesh a write can keep.

    The mesh holds the output of the last run from the cage (check_job made
    sure it was not edited since).  When that output had the same topology
    (plan), only positions and data are written; when also every input but
    the blend settings was the same (a reblend), only the normals are.

    Returns
    -------
    None, 'TOPOLOGY' or 'DATA'
        See :func:`mesh_io.write_mesh`.
    """
    stored = job.objects[0].subdivision_shading
    if job.cage is None or not stored.result_digest:
        return None
    topology, data = job.signature
    if stored.result_topology != topology:
        return None
    return 'DATA' if stored.result_data == data else 'TOPOLOGY'


#: Properties of a props holder that are not settings of the result.
NOT_SETTINGS = frozenset({"rna_type", "name", "live", "cage", "result_digest", "result_topology",
                          "result_data", "result_name", "editing_cage", "status", "keep_cage"})


def settings_signature(props):
    """Hash of every setting of a props holder (the operator's or an object's)."""
    rna = getattr(props, "properties", props).bl_rna  # an operator's are on .properties
    names = sorted(prop.identifier for prop in rna.properties
                   if prop.identifier not in NOT_SETTINGS and not prop.identifier.startswith("bl_"))
    return content_digest(tuple((name, getattr(props, name)) for name in names))


def start_geometry_digest(job, owner, keep):
    """Begin hashing the positions and faces about to be written, on a pool thread
    (:func:`threads.start`: hashlib lets go of the interpreter lock, so the hash runs
    while Blender takes the arrays; 56 MB at 2M faces).

    Returns
    -------
    concurrent.futures.Future or None
        Of :func:`cage.mesh_digest` of the output; None where :func:`written_digest`
        keeps the stored one (a reblend).
    """
    stored = cage.split_digest(owner.subdivision_shading.result_digest)
    if stored is not None and keep == 'DATA':
        return None
    # made here, once, not by two threads at a time (cached properties)
    positions, corner_verts = job.output.positions, job.output.corner_verts
    return threads.start(lambda: cage.mesh_digest(positions, corner_verts))


def written_digest(job, owner, keep, props, geometry_hash):
    """The ``result_digest`` of a mesh just written (:func:`cage.compose_digest`).

    Hashing a large mesh takes time, so what is known is not read back: a
    reblend (``keep == 'DATA'``) wrote only the normals and blend weights, and a
    write of the same carried data (``job.carried``) over data that was checked
    against the stored digest wrote that data again; the positions and faces are
    hashed from the arrays just written (``geometry_hash``, begun by
    :func:`start_geometry_digest`; None where it keeps the stored one).
    """
    stored = cage.split_digest(owner.subdivision_shading.result_digest)
    mesh = job.mesh
    if geometry_hash is None:  # a reblend over a stored digest (start_geometry_digest)
        geometry = stored["geometry"]
    else:
        geometry = content_digest((geometry_hash.result(), len(mesh.vertices),
                                   len(mesh.edges), len(mesh.polygons), len(mesh.loops)))
    if stored is not None and (keep == 'DATA' or (job.verified
                                                  and stored["carried"] == job.carried)):
        data, weights = stored["data"], stored["weights"]
    else:
        data = cage.data_digest(owner, mesh)
        weights = cage.weights_digest(attributes.read_all_vertex_group_weights(owner, mesh))
    return cage.compose_digest(geometry=geometry, data=data, ours=cage.ours_digest(mesh),
                               weights=weights, settings=settings_signature(props),
                               carried=job.carried)


def plan_writes(jobs, props, keep_cage):
    """Before anything is written: what each write keeps, which meshes already hold
    their output (a run with unchanged settings on an unchanged cage writes
    nothing, so a depsgraph handler that runs the operator settles), and for a
    write that rewrites the data (all but a reblend) the check of everything the
    mesh carries, vertex-group weights included (read in bulk only here: that
    makes temporary data).

    Raises
    ------
    Cancel
    """
    signature = settings_signature(props)
    for job in jobs:
        job.keep = reusable(job)
        owner = job.objects[0]
        static = job.cage is not None and job.cage != job.mesh
        parts = cage.split_digest(owner.subdivision_shading.result_digest)
        job.unchanged = (keep_cage and static and job.keep == 'DATA' and parts is not None
                         and parts["settings"] == signature)
        if static and not job.unchanged and job.keep != 'DATA':
            message = cage.edited_message(owner, full=True, geometry=False,  # checked before
                                          read_weights=attributes.read_all_vertex_group_weights)
            if message is not None:
                raise Cancel(message)
            job.verified = True


#: Settings of the object kept with a backup (a failed write puts them back).
STORED = ("cage", "result_digest", "result_topology", "result_data", "result_name",
          "editing_cage")


@dataclass
class Backup:
    """A mesh as it was before its write, and what its objects stored."""

    mesh: object
    copy: object
    stored: list  # (object, {name: value})


def back_up(job):
    """A copy of the mesh a write changes, and its objects' stored settings."""
    users = [obj for obj in bpy.data.objects if obj.data == job.mesh]
    stored = [(obj, {name: getattr(obj.subdivision_shading, name)
                     for name in STORED + SETTING_NAMES}) for obj in users]
    copy = job.mesh.copy()
    copy.name = job.mesh.name + " (backup)"
    return Backup(job.mesh, copy, stored)


def roll_back(backups, meshes_before):
    """Put every backed-up mesh back (under its name, for every user) and remove the
    cages the failed writes made."""
    with suspend_live():
        for backup in reversed(backups):
            name = backup.mesh.name
            backup.mesh.user_remap(backup.copy)
            bpy.data.meshes.remove(backup.mesh)
            backup.copy.name = name
            for obj, values in backup.stored:
                for key, value in values.items():
                    if getattr(obj.subdivision_shading, key) != value:
                        setattr(obj.subdivision_shading, key, value)
        for mesh in list(bpy.data.meshes):
            if mesh.as_pointer() not in meshes_before and mesh.users <= int(mesh.use_fake_user):
                bpy.data.meshes.remove(mesh)


def write_all(jobs, props, keep_cage, progress):
    """Phase two: write every job, or none: a write that raises puts every mesh
    written so far back as it was (from a copy made before its write).

    Returns
    -------
    list
        What the writes returned (objects of deforming results).

    Raises
    ------
    Cancel
    """
    backups, returned = [], []
    meshes_before = {mesh.as_pointer() for mesh in bpy.data.meshes}
    job = None
    try:
        for step, job in enumerate(jobs, start=len(jobs) + 1):
            if not job.unchanged and job.keep != 'DATA':
                backups.append(back_up(job))
            with pages_for(job.corners_out):
                returned += write_job(job, props, keep_cage) or []
            progress.update(step)
    except Exception as error:  # whatever failed: nothing of the run stays written
        roll_back(backups, meshes_before | {b.copy.as_pointer() for b in backups})
        backups = []
        raise Cancel(messages.write_failed_message(job.objects[0].name, error)) from error
    finally:
        for backup in backups:
            bpy.data.meshes.remove(backup.copy)
    return returned


def write_job(job, props, keep_cage=True):
    """Write one computed mesh and store the settings on its objects.

    On a first run with ``keep_cage`` the mesh is first copied into a cage;
    without ``keep_cage`` an existing cage is released (the result is final).
    A re-run from the cage rewrites only what changed (:func:`reusable`).
    """
    def final_normals(mesh):
        if job.result.normals is None:
            job.result = finish_with_blender_normals(mesh, job.result)
        if keep_cage:  # a final result starts no re-run: its plan is not kept (memory)
            RESULTS.store(*job.cache_key, job.result)
        return job.result.normals

    if deform.follows(props, job.objects, job.source, keep_cage):
        return write_deforming(job, props, final_normals)
    if job.cage is not None and job.cage == job.mesh:  # leaving the deforming result
        deform.release_all(job.mesh)
        for obj in cage.sharing_objects(job.mesh, (job.cage,)):
            cage.forget(obj.subdivision_shading)
        job.cage = None
    if job.unchanged:  # the mesh holds this very output: nothing is written (or tagged)
        return None
    owner = job.objects[0]
    new_cage = job.cage
    if keep_cage and new_cage is None:
        new_cage = cage.make_cage(job.mesh)
    keep = reusable(job)
    geometry_hash = start_geometry_digest(job, owner, keep) if keep_cage else None
    mesh_io.write_mesh(job.mesh, job.output, owner, final_normals, keep)
    visualize.write_after_run(job.mesh, props.visualize, job.blend_weights)
    with suspend_live():
        for obj in job.objects:
            if obj.subdivision_shading != props:
                copy_settings(props, obj.subdivision_shading)
        if keep_cage:  # the cage is the mesh's: every user of it gets it
            cage.remember(cage.sharing_objects(job.mesh, (None, job.cage)), new_cage,
                          written_digest(job, owner, keep, props, geometry_hash),
                          job.signature)
        elif job.cage is not None:  # every user of the mesh, as when it was made
            cage.release(job.cage, cage.sharing_objects(job.mesh, (job.cage,)))


def write_deforming(job, props, final_normals):
    """Write one computed mesh as a deforming result (deform.py).

    The objects keep the cage as their own mesh (a static result from an
    earlier run gives way to its cage first); the rest pose's result and the
    tables go to helper data that a Geometry Nodes modifier reads after the
    objects' deformers.  The cage is remembered as the object's own mesh.

    Returns
    -------
    list of bpy.types.Object
        The objects that got the deforming result.
    """
    if job.cage is not None and job.cage != job.mesh:
        job.mesh = cage.restore(job.objects[0])
    job.cage = job.mesh
    objects = cage.sharing_objects(job.mesh, (None, job.mesh))
    result_mesh = deform.write(job.mesh, objects, job.output, job.result, final_normals)
    visualize.write_after_run(result_mesh, props.visualize, job.blend_weights)
    with suspend_live():
        for obj in objects:
            if obj.subdivision_shading != props:
                copy_settings(props, obj.subdivision_shading)
        cage.remember(objects, job.mesh, "")
    return objects


class Progress:
    """The window manager's progress indicator over a run's steps.

    A context manager: :meth:`begin` shows it once the number of steps is
    known, leaving the block ends it.  Does nothing without a window manager.
    """

    def __init__(self, context):
        self.wm = getattr(context, "window_manager", None)
        self.total = None

    def __enter__(self):
        return self

    def begin(self, total):
        """Show the indicator for ``total`` steps."""
        self.total = total
        if self.wm is not None:
            self.wm.progress_begin(0, total)

    def update(self, step):
        """Show ``step`` of the total."""
        if self.wm is not None:
            self.wm.progress_update(step)

    def __exit__(self, *exc):
        if self.wm is not None and self.total is not None:
            self.wm.progress_end()
        return False


def apply(context, objects, props, keep_cage=True):
    """Subdivide ``objects`` with ``props``: everything, or nothing on an error.

    Parameters
    ----------
    context : bpy.types.Context
    objects : list of bpy.types.Object
    props : properties.SettingsMixin
        The operator's properties, or an object's stored settings (Live).
    keep_cage : bool
        Keep (or make) each object's cage.

    Returns
    -------
    ok : bool
    reports : list of (str, str)
        ``(level, text)`` reports, ordered for display.
    """
    global LAST_RUN, _running
    if _running:  # a handler (depsgraph, frame change) called the operator during a run
        return False, [('ERROR', messages.busy_message())]
    reports = []
    LAST_RUN = record = RunRecord()
    _running = True
    try:
        record.ok, record.reports = _apply(context, objects, props, keep_cage, reports, record)
        return record.ok, record.reports
    finally:
        _running = False
        release_scratch()  # the engine's work arrays (ops_subdiv.stencils), every thread's


_running = False


def _apply(context, objects, props, keep_cage, reports, record):
    """:func:`apply` without the clean-up; ``record`` gets the counts."""
    with Progress(context) as progress:
        try:
            jobs = compute_all(objects, props, reports, max_output_faces(context),
                               progress, keep_cage)
        except Cancel as error:
            reports.append(('ERROR', str(error)))
            return False, messages.ordered_reports(reports)
        release_scratch()  # the engine's work arrays, before the output meshes are made
        try:
            plan_writes(jobs, props, keep_cage)
            deforming = write_all(jobs, props, keep_cage, progress)
        except Cancel as error:
            reports.append(('ERROR', str(error)))
            return False, messages.ordered_reports(reports)
    for obj in deforming:  # the evaluated result tells whether the deformed cage fits
        if (message := deform.problem(obj, context.evaluated_depsgraph_get())) is not None:
            reports.append(('WARNING', message))
    record.n_objects = sum(len(job.objects) for job in jobs)
    record.faces_in = sum(job.faces_in for job in jobs)
    record.faces_out = sum(job.faces_out for job in jobs)
    reports.append(('INFO', messages.summary_message(
        len(jobs), record.n_objects, record.faces_in, record.faces_out)))
    return True, messages.ordered_reports(reports)
