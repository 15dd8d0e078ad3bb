"""Subdivision Shading: subdivide meshes and shade them with subdivided normals.

Vertex normals are subdivided with the same masks as the positions
(Alexa & Boubekeur, "Subdivision Shading", 2008) and written as custom
normals.  The operator is in the 3D View sidebar, tab "Subdivision Shading".
"""

from . import preferences, properties, operators, panels, cli

_MODULES = (preferences, properties, operators, panels, cli)


def register():
    """Register the preferences, the property group, the operators, the panel and
    the command-line command (``blender -c subdivision_shading``)."""
    for module in _MODULES:
        module.register()


def unregister():
    """Unregister everything, in reverse order."""
    for module in reversed(_MODULES):
        module.unregister()
