"""Add-on preferences: the output-size limit that keeps a run from exhausting memory."""

import bpy
from bpy.props import IntProperty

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

    def draw(self, context):
        self.layout.prop(self, "max_output_faces")


def max_output_faces(context):
    """The limit from the preferences, or the default when they are not available
    (the add-on registered without being enabled, as in tests)."""
    addon = context.preferences.addons.get(__package__)
    if addon is None or addon.preferences is None:
        return DEFAULT_MAX_FACES
    return addon.preferences.max_output_faces


register, unregister = bpy.utils.register_classes_factory((SubdivisionShadingPreferences,))
