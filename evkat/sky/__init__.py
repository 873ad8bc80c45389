"""Light: the sky's radiance per direction.

- :mod:`evkat.sky.paper`: the paper's semi-analytical single-pass clear/turbid sky model (scene,
  row and pixel terms). Its public names are re-exported here, so ``from evkat import sky;
  sky.luminance(...)`` reads as the question (each module is imported when one of its names is
  first used).

- :mod:`evkat.sky.measured`: the measured-sky mode, the paper's model with the few corrections
  measured skies call for. :func:`luminance`, :func:`channel_luminance`,
  :func:`zenith_luminance` and :func:`indicatrix` here take ``model="paper"`` (the default: the
  paper's functions exactly) or ``model="measured"``.

New sources of light (moonlight, the night glow, light pollution, a measured-sky mode) are
modules beside :mod:`~evkat.sky.paper`; pictures (:mod:`evkat.pictures`) and the night's
products (:mod:`evkat.night`) sit above this layer and are never imported by it.
"""

import importlib

# The public names, by the module that holds them; each module is imported at the first use of
# one of its names (PEP 562), so that a numba-free part (:mod:`~evkat.sky.photometry`,
# :mod:`~evkat.sky.measurements`) can be imported without the model and numba: the report's
# figure, drawn in a second process, needs the conversion and Table 1 only.
_PUBLIC = {
    "paper": (
        "EARTH_RADIUS_KM", "MAX_ALTITUDE_KM", "LUMA_WEIGHTS", "Atmosphere", "EARTH", "MARS",
        "ALBEDOS", "horizon_dip", "check_view_zenith", "relative_air_mass", "tangent_height",
        "Scene", "scene_terms", "Rows", "RowScene", "RowChannel", "RowValues", "row_scene",
        "row_F", "row_terms", "cos_incidence", "NO_SHADOW", "PixelScene", "pixel_scene",
        "pixel_F", "pixel_indicatrix", "absolute_luminance", "sun_color", "MAX_RANGE_KM",
        "meteorological_range", "turbidity_from_range"),
    "photometry": ("MAG0_LUMINANCE", "luminance_to_mag", "mag_to_luminance"),
    # The model choice: these four dispatch on model="paper" | "measured" (the paper's own
    # functions by default; evkat.sky.paper has them undispatched).
    "measured": (
        "MODELS", "PREDICTION_MODEL", "OZONE_SOURCE", "check_model", "MeasuredSky", "MEASURED",
        "sunlight_channels", "measured_channels",
        "luminance", "channel_luminance", "zenith_luminance", "indicatrix"),
}
_HOME = {name: module for module, names in _PUBLIC.items() for name in names}
#: The modules, reachable as attributes (``sky.measured``) before anything imported them.
_MODULES = ("paper", "photometry", "measured", "measurements", "moonlight", "floor", "glow",
            "vision")
__all__ = sorted(_HOME)


def __getattr__(name):
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value  # found directly from now on
    return value


def __dir__():
    return sorted(set(globals()) | set(_HOME) | set(_MODULES))
