"""The engine's settings, validated once, with the operator's names and values."""

from dataclasses import dataclass, fields, replace

from .catmull_clark import BOUNDARY_SMOOTH
from .errors import SubdivisionError
from .normals import NORMAL_WEIGHTING
from .schemes import SCHEMES

CHOICES = {
    "scheme": tuple(SCHEMES),
    "normal_weighting": (*NORMAL_WEIGHTING, "CUSTOM", "AUTO"),
    "averaging": ("LINEAR", "SPHERICAL"),
    "blend_source": ("ALL", "IRREGULAR", "ATTRIBUTE"),
    "blend_interpolation": ("LINEAR", "SUBDIVISION"),
    "boundary_smooth": BOUNDARY_SMOOTH,
    "geometry": ("SMOOTH", "FLAT"),
}


@dataclass(frozen=True)
class Settings:
    """What to compute; the same names and values as the Blender operator.

    Attributes
    ----------
    scheme : {'LOOP', 'BUTTERFLY', 'CATMULL_CLARK'}
    levels : int
        Subdivision levels of the geometry, >= 1.
    normal_level : int
        The level whose mesh gives the base normals (0 = the input mesh);
        subdivision of normals runs from there to ``levels`` (paper §4.1, Fig. 4).
    normal_weighting : {'ANGLE', 'AREA', 'UNIFORM', 'CUSTOM', 'AUTO'}
        How base and surface normals weight the faces; ``'CUSTOM'`` takes the
        caller's ``base_normals`` (only with ``normal_level == 0``);
        ``'AUTO'`` is ``'CUSTOM'`` when the caller gives ``base_normals`` and
        ``normal_level`` is 0, else ``'ANGLE'`` (:meth:`resolved`): authored
        normals are kept when there are any.
    averaging : {'LINEAR', 'SPHERICAL'}
        Combine normals linearly and normalize, or take the spherical average
        of Buss & Fillmore (paper §3).
    spherical_tolerance : float
        Stop the spherical iteration when a normal moves less than this (radians).
    spherical_iterations : int
        Cap on the spherical iterations.
    blend_source : {'ALL', 'IRREGULAR', 'ATTRIBUTE'}
        Base blend weights (paper §4.2): 1 everywhere; 1 at extraordinary
        vertices and 0 elsewhere; or the caller's ``blend_weights``.
    blend_interpolation : {'LINEAR', 'SUBDIVISION'}
        Carry blend weights to new vertices by linear interpolation or by the
        scheme's own masks (clamped to [0, 1]).
    blend_factor : float
        ``f`` in ``n = normalize(n_surf + f * b * (n_sub - n_surf))``: 1 gives
        subdivision shading, 0 surface normals, < 0 exaggerated shading (Fig. 6).
    use_limit_surface : bool
        Move the finest level's vertices to their points on the limit surface
        (Catmull-Clark and Loop; Butterfly interpolates, so nothing changes),
        take the subdivided normals to their limit with the same masks, and
        blend with the exact limit normals (:mod:`.limit`).  True by default,
        as in Blender's Subdivision Surface modifier; False gives the level's
        refinement, as the modifier does with its option off.
    boundary_smooth : {'ALL', 'PRESERVE_CORNERS'}
        Catmull-Clark boundary corners smoothed, or kept in place.
    geometry : {'SMOOTH', 'FLAT'}
        ``'FLAT'`` keeps the coarse shape (positions interpolated linearly on
        the coarse faces) and subdivides only the normals (paper Fig. 8).
    """

    scheme: str = "CATMULL_CLARK"
    levels: int = 2
    normal_level: int = 0
    normal_weighting: str = "AUTO"
    averaging: str = "LINEAR"
    spherical_tolerance: float = 1e-6
    spherical_iterations: int = 20
    blend_source: str = "ALL"
    blend_interpolation: str = "LINEAR"
    blend_factor: float = 1.0
    use_limit_surface: bool = True
    boundary_smooth: str = "ALL"
    geometry: str = "SMOOTH"

    def __post_init__(self):
        for name, allowed in CHOICES.items():
            value = getattr(self, name)
            if value not in allowed:
                raise SubdivisionError(
                    f"{name} must be one of {', '.join(allowed)}; got {value!r}")
        for name in ("levels", "normal_level", "spherical_iterations"):
            if not isinstance(getattr(self, name), int) or isinstance(getattr(self, name), bool):
                raise SubdivisionError(f"{name} must be an integer; got {getattr(self, name)!r}")
        if not isinstance(self.use_limit_surface, bool):
            raise SubdivisionError(
                f"use_limit_surface must be True or False; got {self.use_limit_surface!r}")
        if self.levels < 1:
            raise SubdivisionError(f"levels must be at least 1; got {self.levels}")
        if not 0 <= self.normal_level <= self.levels:
            raise SubdivisionError(
                f"normal_level ({self.normal_level}) must be between 0 and levels ({self.levels})")
        if self.normal_weighting == "CUSTOM" and self.normal_level != 0:
            raise SubdivisionError(
                "normal_weighting 'CUSTOM' uses the input mesh's normals, so normal_level "
                f"must be 0; got {self.normal_level}")
        if self.spherical_iterations < 1:
            raise SubdivisionError(
                f"spherical_iterations must be at least 1; got {self.spherical_iterations}")
        if not 0 < float(self.spherical_tolerance) < 1:
            raise SubdivisionError(
                f"spherical_tolerance must be in (0, 1) radians; got {self.spherical_tolerance}")
        if not abs(float(self.blend_factor)) < float("inf"):
            raise SubdivisionError(f"blend_factor must be finite; got {self.blend_factor}")

    def resolved(self, has_base_normals):
        """These settings with ``'AUTO'`` weighting made concrete.

        Parameters
        ----------
        has_base_normals : bool
            The caller has the mesh's own (authored) normals to give as
            ``base_normals``.

        Returns
        -------
        Settings
            ``self`` unless ``normal_weighting`` is ``'AUTO'``; then a copy
            with ``'CUSTOM'`` (base normals given, ``normal_level`` 0) or
            ``'ANGLE'``.
        """
        if self.normal_weighting != "AUTO":
            return self
        custom = has_base_normals and self.normal_level == 0
        return replace(self, normal_weighting="CUSTOM" if custom else "ANGLE")

    @classmethod
    def names(cls):
        """The setting names, in declaration order."""
        return tuple(f.name for f in fields(cls))
