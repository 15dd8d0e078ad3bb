"""The Subdivision Shading operator: subdivide selected meshes in place.

The operator works in two phases: first every selected mesh is read and
subdivided by the engine; only when all of them succeeded is anything
written.  An error therefore cancels with every object untouched.
"""

from dataclasses import dataclass, field

import bpy

import numpy as np

from . import attributes, compat, mesh_io, preferences, visualize
from .cache import ResultCache, result_key, topology_key
from .ops_subdiv import SubdivisionError, subdivide
from .panels import draw_settings
from .properties import (
    BLEND_WEIGHTS_ATTRIBUTE,
    SettingsMixin,
    copy_settings,
    settings_from,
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

    mesh: bpy.types.Mesh
    objects: list = field(default_factory=list)
    output: mesh_io.MeshOutput | None = None
    faces_in: int = 0
    faces_out: int = 0
    blend_weights: object = None  # (V',) final blend weights, for visualize
    result: object = None  # the engine's result (finished while writing)
    cache_key: tuple = ()  # its keys in RESULTS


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
        One per mesh with faces, each mesh once however many objects share it.
    non_mesh : list of str
        Names of the objects that are not meshes.
    no_faces : list of str
        Names of the mesh objects without faces.
    """
    jobs, non_mesh, no_faces = {}, [], []
    for obj in objects:
        if obj.type != 'MESH':
            non_mesh.append(obj.name)
        elif len(obj.data.polygons) == 0:
            no_faces.append(obj.name)
        else:
            key = obj.data.as_pointer()
            jobs.setdefault(key, Job(mesh=obj.data)).objects.append(obj)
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
    estimate = estimate_output_faces(
        len(mesh.polygons), len(mesh.loops), settings.scheme, settings.levels)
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
                                blend_weights, settings.blend_interpolation), key
    # Blender's vertex normals serve as surface normals unless sharp edges split them
    defer = settings.normal_weighting in BLENDER_SURFACE_WEIGHTINGS and sharp is None
    result = subdivide(mesh_input.positions, mesh_input.corner_verts,
                       mesh_input.face_offsets, settings, base_normals=base_normals,
                       blend_weights=blend_weights, sharp_edges=sharp, creases=creases,
                       plan=RESULTS.plan(plan_key), defer_surface=defer)
    return result, key


def finish_with_blender_normals(mesh, result):
    """Complete a deferred result with Blender's vertex normals of ``mesh``.

    Blender's vertex normals are angle-weighted like the engine's
    ``'ANGLE'``; where Blender has no unit normal (degenerate faces) the
    engine computes all of them instead, with its documented fallbacks.
    """
    surface = compat.read_vertex_normals(mesh).astype(np.float64)
    length = np.linalg.norm(surface, axis=1)
    if not np.all(np.abs(length - 1.0) < 1e-3):
        surface = None
    return result.finish(surface)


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
    mesh, obj = job.mesh, job.objects[0]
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
    job.faces_out = job.output.loop_starts.size
    job.blend_weights = result.blend_weights
    job.result = result


def note_context(job, settings, messages):
    """INFO reports on what the run does to an object's other data."""
    for obj in job.objects:
        if len(obj.modifiers):
            messages.append(('INFO', modifiers_message(obj.name, len(obj.modifiers))))
    if job.mesh.has_custom_normals and settings.normal_weighting != 'CUSTOM':
        messages.append(('INFO', f"'{job.objects[0].name}': its custom normals were "
                                 "replaced by the subdivision shading normals"))


def modifiers_message(obj_name, count):
    """INFO text: the base mesh was subdivided, the modifiers stay on top of it."""
    return (f"'{obj_name}': subdivided its base mesh; its {count} modifier(s) now act "
            f"on the subdivided mesh")


def write_job(job, props):
    """Write one computed mesh and store the settings on its objects."""
    def final_normals(mesh):
        if job.result.normals is None:
            job.result = finish_with_blender_normals(mesh, job.result)
        RESULTS.store(*job.cache_key, job.result)
        return job.result.normals

    owner = job.objects[0]
    if job.output.shape_keys:
        owner.shape_key_clear()  # recreated below at the new vertex count
    mesh_io.write_mesh(job.mesh, job.output, BLEND_WEIGHTS_ATTRIBUTE, final_normals)
    attributes.write_shape_keys(owner, job.output.shape_keys)
    attributes.write_vertex_groups(owner, job.output.vertex_groups)
    visualize.write_after_run(job.mesh, props.visualize, job.blend_weights)
    for obj in job.objects:
        copy_settings(props, obj.subdivision_shading)


def plan(objects, props, messages, limit=preferences.DEFAULT_MAX_FACES):
    """Phase one: check and compute every selected mesh, writing nothing.

    ``limit`` is the largest output (faces) allowed for one mesh.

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
    for job in jobs:
        compute_job(job, settings, props, messages)
        note_context(job, settings, messages)
    return jobs


class OBJECT_OT_subdivision_shading(SettingsMixin, bpy.types.Operator):
    """Subdivide the selected meshes and shade them with subdivided vertex normals"""

    bl_idname = "object.subdivision_shading"
    bl_label = "Subdivision Shading"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        """Object Mode with at least one selected mesh."""
        problem = poll_problem(context)
        if problem is not None:
            cls.poll_message_set(problem)
            return False
        return True

    def invoke(self, context, event):
        """Take the settings stored on the active mesh object, then execute."""
        source = settings_source(context)
        if source is not None:
            copy_settings(source.subdivision_shading, self)
        return self.execute(context)

    def execute(self, context):
        """Subdivide every selected mesh, or none if any of them fails."""
        messages = []
        try:
            jobs = plan(context.selected_objects, self, messages,
                        preferences.max_output_faces(context))
        except Cancel as error:
            messages.append(('ERROR', str(error)))
            self._report_all(messages)
            return {'CANCELLED'}
        for job in jobs:
            write_job(job, self)
        messages.append(('INFO', summary_message(
            len(jobs), sum(len(job.objects) for job in jobs),
            sum(job.faces_in for job in jobs), sum(job.faces_out for job in jobs))))
        self._report_all(messages)
        return {'FINISHED'}

    def draw(self, context):
        """Redo panel: the same layout as the sidebar panel."""
        draw_settings(self.layout, self)

    def _report_all(self, messages):
        for level, text in ordered_reports(messages):
            self.report({level}, text)


register, _unregister_classes = bpy.utils.register_classes_factory(
    (OBJECT_OT_subdivision_shading, visualize.VIEW3D_OT_subdivision_shading_show))


def unregister():
    """Unregister the operators and drop the cached results."""
    RESULTS.clear()
    _unregister_classes()
