"""Subdivision Shading: subdivide meshes and shade them with subdivided normals.

Vertex normals are subdivided with the same masks as the positions
(Alexa & Boubekeur, "Subdivision Shading", 2008) and written as custom
normals.  The operator is in the 3D View sidebar, tab "Subdivision Shading".
"""

from . import preferences, properties, operators, panels

_MODULES = (preferences, properties, operators, panels)


def register():
    """Register the preferences, the property group, the operators and the panel."""
    for module in _MODULES:
        module.register()


def unregister():
    """Unregister everything, in reverse order."""
    for module in reversed(_MODULES):
        module.unregister()
