"""The Subdivision Shading operators: subdivide selected meshes in place.

A run works in two phases: first every selected mesh is read and subdivided
by the engine; only when all of them succeeded is anything written.  An error
therefore cancels with every object untouched.

Every run reads an object's cage (its original mesh, see :mod:`cage`) when it
has one, so running again or changing a setting never compounds subdivisions.
:func:`apply` is the one path for the operator, the Live option (a setting
changed in the panel re-applies at once) and Edit Cage's Finish.
"""

from dataclasses import dataclass, field

import bpy

import numpy as np

from . import attributes, cage, compat, mesh_io, preferences, visualize
from .cache import ResultCache, content_digest, result_key, topology_key
from .ops_subdiv import SubdivisionError, subdivide
from .ops_subdiv.stencils import release_scratch
from .panels import draw_settings
from .properties import (
    BLEND_WEIGHTS_ATTRIBUTE,
    SettingsMixin,
    copy_settings,
    settings_from,
    suspend_live,
)

#: Schemes that need triangles, with the name used in messages.
TRIANGLE_SCHEMES = {'LOOP': "Loop", 'BUTTERFLY': "Butterfly"}

#: Reports are given in this order (stable within a level).
REPORT_ORDER = {'INFO': 0, 'WARNING': 1, 'ERROR': 2}



class Cancel(Exception):
    """Stops the operator with a user-ready error message; nothing is written."""


@dataclass
class Job:
    """One mesh datablock to subdivide, and the selected objects using it."""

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

    @property
    def source(self):
        """The mesh that is read: the cage, or the mesh itself on a first run."""
        return self.cage if self.cage is not None else self.mesh


# --- Messages (pure functions, unit-tested) -----------------------------------

def ordered_reports(messages):
    """Sort ``(level, text)`` reports by rising severity, stable within a level.

    The UI shows the last report, so warnings and errors come after infos.
    """
    return sorted(messages, key=lambda message: REPORT_ORDER[message[0]])


def triangulation_message(obj_name, n_faces, scheme):
    """INFO text after triangulating faces for a triangle scheme."""
    return f"Triangulated {n_faces} faces of '{obj_name}' for {TRIANGLE_SCHEMES[scheme]}"


def skipped_message(names):
    """WARNING text for selected objects that are not meshes."""
    listed = ", ".join(f"'{name}'" for name in names)
    noun = "object" if len(names) == 1 else "objects"
    return f"Skipped {len(names)} non-mesh {noun}: {listed}"


def no_faces_message(names):
    """WARNING text for selected meshes that have no faces."""
    listed = ", ".join(f"'{name}'" for name in names)
    return f"Skipped meshes without faces: {listed}"


def custom_normals_fallback_message(obj_name):
    """WARNING text when CUSTOM weighting finds no custom normals."""
    return (f"'{obj_name}' has no custom normals; its own normals were used "
            f"as base normals")


def dropped_data_message(obj_name, names):
    """WARNING text for mesh data that is not carried over."""
    return f"'{obj_name}': not carried over: {', '.join(names)}"


def object_message(obj_name, error):
    """A report about one object: its name, then the engine's text."""
    return f"'{obj_name}': {error}"


def summary_message(n_meshes, n_objects, faces_in, faces_out):
    """INFO text after a successful run."""
    meshes = "mesh" if n_meshes == 1 else "meshes"
    objects = "object" if n_objects == 1 else "objects"
    return (f"Subdivision Shading: {n_meshes} {meshes} ({n_objects} {objects}), "
            f"{faces_in} -> {faces_out} faces")


def too_large_message(name, faces, levels, limit):
    """ERROR text for a result over the output-size limit, with the estimate."""
    gigabytes = faces * preferences.BYTES_PER_FACE / 1e9
    return (f"'{name}' would get about {faces:,} faces at {levels} levels (about "
            f"{gigabytes:.1f} GB while computing); the limit is {limit:,} faces "
            f"(Preferences > Add-ons > Subdivision Shading): lower Levels")


def linked_message(obj):
    """ERROR text for an object or mesh that cannot be edited, or None."""
    mesh = obj.data
    if obj.library is not None:
        return f"'{obj.name}' is linked from library '{obj.library.filepath}'; make it local first"
    if mesh.library is not None:
        return (f"'{obj.name}' uses mesh '{mesh.name}' linked from library "
                f"'{mesh.library.filepath}'; make it local first")
    if mesh.override_library is not None:
        return (f"'{obj.name}' uses mesh '{mesh.name}', a library override; "
                f"make it local first")
    return None


def estimate_output_faces(n_faces, n_corners, scheme, levels):
    """Number of faces after subdivision, without running it.

    Parameters
    ----------
    n_faces, n_corners : int
        Of the input mesh.
    scheme : str
    levels : int

    Returns
    -------
    int
        Catmull-Clark makes one quad per corner, then 4 per quad; Loop and
        Butterfly make 4 triangles per triangle, after triangulation
        (``n_corners - 2 * n_faces`` triangles).
    """
    if scheme == 'CATMULL_CLARK':
        return n_corners * 4 ** (levels - 1)
    return (n_corners - 2 * n_faces) * 4 ** levels


# --- Context checks -------------------------------------------------------------

def poll_problem(context):
    """Why the operator cannot run in this context, or None.

    Returns
    -------
    str or None
    """
    if context.mode != 'OBJECT':
        return "Only available in Object Mode"
    if not any(obj.type == 'MESH' for obj in getattr(context, "selected_objects", ())):
        return "Select at least one mesh object"
    return None


def poll_with_message(cls, problem):
    """What an operator's ``poll`` returns for ``problem`` (a reason, or None).

    A reason becomes the disabled button's tooltip (``poll_message_set``).
    """
    if problem is not None:
        cls.poll_message_set(problem)
        return False
    return True


def settings_source(context):
    """The object whose stored settings the UI call uses.

    Returns
    -------
    bpy.types.Object or None
        The active object if it is a mesh, else the first selected mesh.
    """
    active = context.active_object
    if active is not None and active.type == 'MESH':
        return active
    return next((obj for obj in context.selected_objects if obj.type == 'MESH'), None)


def collect_jobs(objects):
    """Group the selected objects by mesh datablock.

    Parameters
    ----------
    objects : iterable of bpy.types.Object

    Returns
    -------
    jobs : list of Job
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
            jobs.setdefault(key, Job(mesh=obj.data, cage=obj_cage)).objects.append(obj)
    return list(jobs.values()), non_mesh, no_faces


def check_job(job, settings, limit):
    """Refuse a mesh that cannot or should not be rewritten.

    Raises
    ------
    Cancel
    """
    mesh = job.mesh
    name = job.objects[0].name
    for obj in job.objects:
        if (message := linked_message(obj)) is not None:
            raise Cancel(message)
    if mesh.is_editmode:
        raise Cancel(f"'{name}' is in Edit Mode; switch to Object Mode")
    if job.cage is not None and (message := cage.edited_message(job.objects[0])) is not None:
        raise Cancel(message)
    source = job.source
    estimate = estimate_output_faces(
        len(source.polygons), len(source.loops), settings.scheme, settings.levels)
    if estimate > limit:
        raise Cancel(too_large_message(name, estimate, settings.levels, limit))


# --- The two phases -------------------------------------------------------------

#: Plans and results of recent runs (see cache.py): redo with other blend
#: settings reblends, a deformed mesh with the same faces reuses its plan.
RESULTS = ResultCache(capacity=2)


#: Weightings whose surface normals Blender computes itself (angle-weighted).
BLENDER_SURFACE_WEIGHTINGS = {'ANGLE', 'CUSTOM'}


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
                       mesh_input.face_offsets, settings, base_normals=base_normals,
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
    if not result.needs_surface_normals:  # the default blend: Blender's normals are not read
        return result.finish(None)
    surface = compat.read_surface_normals(mesh, drop_custom=True)
    squared = np.einsum("ij,ij->i", surface, surface)
    if not np.all(np.abs(squared - 1.0) < 2e-3):  # |n| within about 1e-3 of 1
        return result.finish(None)
    return result.finish(surface.astype(np.float64))


def compute_job(job, settings, props, messages):
    """Read one mesh and subdivide it; fill ``job.output``.

    Parameters
    ----------
    job : Job
    settings : ops_subdiv.Settings
    props : properties.SettingsMixin
        For ``blend_attribute`` and ``store_blend_weights``.
    messages : list of (str, str)
        ``(level, text)`` reports are appended here.

    Raises
    ------
    Cancel
    """
    mesh, obj = job.source, job.objects[0]
    mesh_input = mesh_io.read_mesh(mesh, triangles_only=settings.scheme in TRIANGLE_SCHEMES,
                                   obj=obj, use_sharp_edges=props.use_sharp_edges,
                                   use_creases=props.use_creases)
    if mesh_input.n_triangulated:
        messages.append(('INFO', triangulation_message(
            obj.name, mesh_input.n_triangulated, settings.scheme)))

    base_normals = blend_weights = None
    if settings.normal_weighting == 'CUSTOM':
        base_normals, had_custom = mesh_io.read_base_normals(mesh)
        if not had_custom:
            messages.append(('WARNING', custom_normals_fallback_message(obj.name)))
    if settings.blend_source == 'ATTRIBUTE':
        try:
            blend_weights = mesh_io.read_blend_weights(obj, mesh, props.blend_attribute)
        except mesh_io.BlendWeightsError as error:
            raise Cancel(str(error)) from error

    try:
        result, job.cache_key = cached_subdivide(mesh_input, settings, base_normals,
                                                 blend_weights)
    except SubdivisionError as error:
        raise Cancel(object_message(obj.name, error)) from error

    for warning in result.warnings:
        messages.append(('WARNING', object_message(obj.name, warning)))
    dropped = mesh_io.dropped_data(mesh)
    if dropped:
        messages.append(('WARNING', dropped_data_message(obj.name, dropped)))
    job.output = mesh_io.build_output(mesh_input, result, props.store_blend_weights,
                                      props.uv_smooth)
    job.faces_in = mesh_input.n_faces
    job.faces_out = result.n_faces
    job.blend_weights = result.blend_weights
    job.result = result
    job.signature = (repr(job.cache_key[0]), content_digest((
        job.cache_key[1], props.uv_smooth, mesh_input.material_index, mesh_input.uv_maps,
        mesh_input.attributes, mesh_input.shape_keys, mesh_input.vertex_groups)))


def note_context(job, settings, messages):
    """INFO reports on what the run does to an object's other data."""
    for obj in job.objects:
        if len(obj.modifiers):
            messages.append(('INFO', modifiers_message(obj.name, len(obj.modifiers))))
    if job.source.has_custom_normals and settings.normal_weighting != 'CUSTOM':
        messages.append(('INFO', f"'{job.objects[0].name}': its custom normals were "
                                 "replaced by the subdivision shading normals"))


def modifiers_message(obj_name, count):
    """INFO text: the base mesh was subdivided, the modifiers stay on top of it."""
    return (f"'{obj_name}': subdivided its base mesh; its {count} modifier(s) now act "
            f"on the subdivided mesh")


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


def write_job(job, props, keep_cage=True):
    """Write one computed mesh and store the settings on its objects.

    On a first run with ``keep_cage`` the mesh is first copied into a cage;
    without ``keep_cage`` an existing cage is released (the result is final).
    A re-run from the cage rewrites only what changed (:func:`reusable`).
    """
    def final_normals(mesh):
        if job.result.normals is None:
            job.result = finish_with_blender_normals(mesh, job.result)
        RESULTS.store(*job.cache_key, job.result)
        return job.result.normals

    owner = job.objects[0]
    new_cage = job.cage
    if keep_cage and new_cage is None:
        new_cage = cage.make_cage(job.mesh)
    keep = reusable(job)
    if keep != 'DATA' and (job.output.shape_keys or owner.data.shape_keys is not None):
        owner.shape_key_clear()  # recreated below at the new vertex count
    mesh_io.write_mesh(job.mesh, job.output, BLEND_WEIGHTS_ATTRIBUTE, final_normals, keep)
    if keep != 'DATA':
        attributes.write_shape_keys(owner, job.output.shape_keys)
        attributes.write_vertex_groups(owner, job.output.vertex_groups)
    visualize.write_after_run(job.mesh, props.visualize, job.blend_weights)
    with suspend_live():
        for obj in job.objects:
            if obj.subdivision_shading != props:
                copy_settings(props, obj.subdivision_shading)
        if keep_cage:  # the cage is the mesh's: every user of it gets it
            # 'DATA': the positions and faces the stored digest was checked against
            digest = (owner.subdivision_shading.result_digest if keep == 'DATA'
                      else cage.mesh_digest(job.output.positions, job.output.corner_verts))
            cage.remember(cage.sharing_objects(job.mesh, (None, job.cage)), new_cage,
                          digest, job.signature)
        elif job.cage is not None:  # every user of the mesh, as when it was made
            cage.release(job.cage, cage.sharing_objects(job.mesh, (job.cage,)))


def plan(objects, props, messages, limit=preferences.DEFAULT_MAX_FACES, progress=None):
    """Phase one: check and compute every selected mesh, writing nothing.

    ``limit`` is the largest output (faces) allowed for one mesh.
    ``progress`` (a :class:`Progress`) is begun with two steps per mesh, one
    to compute and one to write, and advanced after each computed mesh.

    Returns
    -------
    list of Job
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
        messages.append(('WARNING', skipped_message(non_mesh)))
    if no_faces:
        messages.append(('WARNING', no_faces_message(no_faces)))
    if not jobs:
        raise Cancel("No selected mesh has faces")
    for job in jobs:
        check_job(job, settings, limit)
    if progress is not None:
        progress.begin(2 * len(jobs))
    for step, job in enumerate(jobs, start=1):
        compute_job(job, settings, props, messages)
        note_context(job, settings, messages)
        if progress is not None:
            progress.update(step)
    return jobs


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
    messages : list of (str, str)
        ``(level, text)`` reports, ordered for display.
    """
    messages = []
    try:
        return _apply(context, objects, props, keep_cage, messages)
    finally:
        release_scratch()  # the engine's work array (ops_subdiv.stencils)


def _apply(context, objects, props, keep_cage, messages):
    """:func:`apply` without the clean-up."""
    with Progress(context) as progress:
        try:
            jobs = plan(objects, props, messages, preferences.max_output_faces(context),
                        progress)
        except Cancel as error:
            messages.append(('ERROR', str(error)))
            return False, ordered_reports(messages)
        for step, job in enumerate(jobs, start=len(jobs) + 1):
            write_job(job, props, keep_cage)
            progress.update(step)
    messages.append(('INFO', summary_message(
        len(jobs), sum(len(job.objects) for job in jobs),
        sum(job.faces_in for job in jobs), sum(job.faces_out for job in jobs))))
    return True, ordered_reports(messages)


def live_update(obj, context):
    """Re-apply an object's stored settings after one of them changed (Live).

    The outcome is kept in ``obj.subdivision_shading.status`` for the panel,
    since a property update cannot report.
    """
    settings = obj.subdivision_shading
    if obj.type != 'MESH' or obj.mode != 'OBJECT':
        return
    ok, messages = apply(context, [obj], settings)
    level, text = messages[-1]
    with suspend_live():
        settings.status = text if ok or level != 'ERROR' else "Error: " + text


class OBJECT_OT_subdivision_shading(SettingsMixin, bpy.types.Operator):
    """Subdivide the selected meshes and shade them with subdivided vertex normals"""

    bl_idname = "object.subdivision_shading"
    bl_label = "Subdivision Shading"
    bl_options = {'REGISTER', 'UNDO'}

    keep_cage: bpy.props.BoolProperty(
        name="Keep Cage",
        description=(
            "Keep each object's original mesh (its cage, saved in the .blend) so a "
            "later run, a changed setting or Restore Cage starts from it; off makes "
            "the result final, like applying a modifier"
        ),
        default=True,
        options={'SKIP_SAVE'},
    )

    @classmethod
    def poll(cls, context):
        """Object Mode with at least one selected mesh."""
        return poll_with_message(cls, poll_problem(context))

    def invoke(self, context, event):
        """Take the settings stored on the active mesh object, then execute."""
        source = settings_source(context)
        if source is not None:
            copy_settings(source.subdivision_shading, self)
        return self.execute(context)

    def execute(self, context):
        """Subdivide every selected mesh, or none if any of them fails."""
        ok, messages = apply(context, list(context.selected_objects), self, self.keep_cage)
        for level, text in messages:
            self.report({level}, text)
        return {'FINISHED'} if ok else {'CANCELLED'}

    def draw(self, context):
        """Redo panel: the same layout as the sidebar panel."""
        draw_settings(self.layout, self)
        self.layout.prop(self, "keep_cage")


# --- The cage -------------------------------------------------------------------

def cage_objects(context):
    """Selected mesh objects that have a cage (the active one first)."""
    active = context.active_object
    objects = [obj for obj in context.selected_objects
               if obj.type == 'MESH' and cage.cage_of(obj) is not None]
    if active is not None and active in objects:
        objects.remove(active)
        objects.insert(0, active)
    return objects


def cage_poll_problem(context):
    """Why a cage operator cannot run, or None."""
    if context.mode != 'OBJECT':
        return "Only available in Object Mode"
    if not cage_objects(context):
        return "No selected object has a cage (run Subdivision Shading first)"
    return None


class CageOperator:
    """Shared parts of Restore Cage and Keep Result: poll, and one action per cage."""

    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        """Object Mode, and a selected object with a cage."""
        return poll_with_message(cls, cage_poll_problem(context))

    def each_cage(self, context, action, done):
        """Call ``action(obj)`` once per cage of the selected objects, then report.

        Objects sharing a mesh share its cage: the first one handles it.
        """
        names = []
        for obj in cage_objects(context):
            if cage.cage_of(obj) is not None:
                action(obj)
                names.append(repr(obj.name))
        self.report({'INFO'}, f"{done} {', '.join(names)}")
        return {'FINISHED'}


class OBJECT_OT_subdivision_shading_restore_cage(CageOperator, bpy.types.Operator):
    """Bring back the original mesh of the selected objects (their settings stay)"""

    bl_idname = "object.subdivision_shading_restore_cage"
    bl_label = "Restore Cage"

    def execute(self, context):
        """Restore every selected object's cage."""
        return self.each_cage(context, cage.restore, "Restored the cage of")


class OBJECT_OT_subdivision_shading_keep_result(CageOperator, bpy.types.Operator):
    """Make the subdivided mesh final: forget and delete the selected objects' cages"""

    bl_idname = "object.subdivision_shading_keep_result"
    bl_label = "Keep Result"

    def execute(self, context):
        """Release every selected object's cage."""
        return self.each_cage(context, cage.keep_result, "Kept the subdivided mesh of")


def edit_cage_poll_problem(context):
    """Why Edit Cage (start or finish) cannot run, or None."""
    obj = context.active_object
    if obj is None or obj.type != 'MESH':
        return "The active object is not a mesh"
    if context.mode == 'EDIT_MESH':
        if obj.subdivision_shading.editing_cage:
            return None
        return "Not editing a Subdivision Shading cage"
    if context.mode != 'OBJECT' or cage.cage_of(obj) is None:
        return "The active object has no cage (run Subdivision Shading first)"
    return None


class OBJECT_OT_subdivision_shading_edit_cage(bpy.types.Operator):
    """Edit the original mesh: restore the cage and enter Edit Mode; run again
    (Finish) to leave Edit Mode and re-apply the stored settings"""

    bl_idname = "object.subdivision_shading_edit_cage"
    bl_label = "Edit Cage"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        """The active object has a cage (Object Mode) or is being edited as one."""
        return poll_with_message(cls, edit_cage_poll_problem(context))

    def execute(self, context):
        """Start editing the cage, or finish and re-apply."""
        obj = context.active_object
        settings = obj.subdivision_shading
        if context.mode == 'EDIT_MESH':
            bpy.ops.object.mode_set(mode='OBJECT')
            settings.editing_cage = False
            ok, messages = apply(context, [obj], settings)
            for level, text in messages:
                self.report({level}, text)
            return {'FINISHED'} if ok else {'CANCELLED'}
        cage.restore(obj)
        settings.editing_cage = True
        bpy.ops.object.mode_set(mode='EDIT')
        self.report({'INFO'}, f"Editing the cage of '{obj.name}': Finish re-applies "
                              f"Subdivision Shading")
        return {'FINISHED'}


register, _unregister_classes = bpy.utils.register_classes_factory(
    (OBJECT_OT_subdivision_shading, OBJECT_OT_subdivision_shading_restore_cage,
     OBJECT_OT_subdivision_shading_keep_result, OBJECT_OT_subdivision_shading_edit_cage,
     visualize.VIEW3D_OT_subdivision_shading_show))


def unregister():
    """Unregister the operators and drop the cached results."""
    RESULTS.clear()
    _unregister_classes()
