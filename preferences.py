"""Add-on preferences: the output-size limit that keeps a run from exhausting memory,
and the threads the engine may use."""

import bpy
from bpy.props import IntProperty

from .ops_subdiv import threads as engine_threads

#: Default largest output, in faces.  Measured peak memory while computing is
#: about 1.3 KB per output face (messages.BYTES_PER_FACE, measured with
#: benchmarks/bench_blender.py), so the default
#: stays near 10 GB: safe on a typical 32 GB workstation.
DEFAULT_MAX_FACES = 8_000_000



class SubdivisionShadingPreferences(bpy.types.AddonPreferences):
    """Preferences > Add-ons > Subdivision Shading."""

    bl_idname = __package__

    max_output_faces: IntProperty(
        name="Largest Output (faces)",
        description=(
            "Refuse runs whose result would have more faces than this, before "
            "computing anything (about 1.3 KB of memory per face while computing)"
        ),
        default=DEFAULT_MAX_FACES, min=1000, soft_max=100_000_000,
    )

    threads: IntProperty(
        name="Threads",
        description=(
            "Threads the subdivision may use: 0 uses every core of this machine; fewer "
            "leave cores to other work. The result is the same for any count"
        ),
        default=0, min=0, soft_max=64,
        update=lambda self, _context: apply_threads(self),
    )

    def draw(self, context):
        self.layout.prop(self, "max_output_faces")
        self.layout.prop(self, "threads")


def max_output_faces(context):
    """The limit from the preferences, or the default when they are not available
    (the add-on registered without being enabled, as in tests)."""
    addon = context.preferences.addons.get(__package__)
    if addon is None or addon.preferences is None:
        return DEFAULT_MAX_FACES
    return addon.preferences.max_output_faces


def apply_threads(prefs):
    """Cap the engine's threads at the preference (``ops_subdiv.threads``; 0 = every core)."""
    engine_threads.set_max_threads(prefs.threads)


def _preferences():
    """This add-on's preferences, or None when it is registered without being enabled."""
    addon = bpy.context.preferences.addons.get(__package__)
    return None if addon is None else addon.preferences


_register, _unregister = bpy.utils.register_classes_factory((SubdivisionShadingPreferences,))


def register():
    _register()
    prefs = _preferences()
    if prefs is not None:  # the stored thread count, applied as Blender starts
        apply_threads(prefs)


def unregister():
    _unregister()
    engine_threads.set_max_threads(None)
