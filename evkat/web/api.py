"""The web API's endpoints: checked parameters in, PNG bytes or JSON-ready values out.

Every function here takes the parsed query string (``urllib.parse.parse_qs`` output) and
returns ``(content_type, body)`` where body is ``bytes`` (an image) or a JSON-ready ``dict``.
They raise :class:`~evkat.web.params.ParameterError` for bad parameters; the HTTP layer
(:mod:`evkat.web.server`) knows nothing of the sky. The physics all lives elsewhere: the sky
model (:mod:`evkat.sky`), the renderer (:mod:`evkat.pictures.render`,
:mod:`evkat.pictures.output`), the Sun, the night and the atmosphere
(:mod:`evkat.night.service`, which every command uses too).

The parameters are documented in ``docs/web.md``.
"""

from __future__ import annotations

import functools
import math
from datetime import datetime, timedelta, timezone

import numpy as np

from .. import sky
from ..errors import EvkatError
from ..limits import MODELS, default_model
from .params import Choice, Instant, Number, ParameterError, Text
from .params import parse as _parse_query

# --------------------------------------------------------------------------------------------
# Parameters

#: The sky model, as ``--model``: absent, :func:`evkat.limits.default_model` (:func:`parse`;
#: the page sends its control's, whose first value is ``evkat serve --model``'s, /api/config).
MODEL = Choice(MODELS, None)
#: What shapes the sky: the Sun, the observer and the atmosphere.
SKY_PARAMETERS = {
    "model": MODEL,
    "sun_elevation": Number.of("sun_elevation", 30.0),
    "sun_azimuth": Number.of("sun_azimuth", 180.0),
    "altitude_km": Number.of("altitude_km", 0.0),
    "turbidity": Number.of("turbidity", 3.0),
    "atmosphere": Choice(("earth", "mars"), "earth"),
    "albedo": Number.of("albedo", sky.ALBEDOS["default"]),
    "ozone_du": Number.of("ozone_du", 300.0),
    # The whole night sky (live mode): the Moon as a second source (all three, from /api/sun)
    # and the site's darkness for the night floor; absent, the paper's picture of the Sun's sky.
    "moon_elevation": Number(-90.0, 90.0, None, unit="degrees"),
    "moon_azimuth": Number(-360.0, 360.0, None, unit="degrees"),
    "moon_magnitude": Number(-14.0, 0.0, None, unit="V magnitude"),
    "sqm": Number.of("sqm", None),
    "bortle": Number.of("bortle", None),
}
#: How the sky is drawn. Sizes are capped so one request cannot take the server's memory.
VIEW_PARAMETERS = {
    "view": Choice(("panorama", "fisheye"), "panorama"),
    "tone": Choice(("reinhard", "srgb", "linear", "soft"), "reinhard"),
    "brightness": Number.of("brightness", None),
    "vividness": Number.of("vividness", 0.0),
    "zoom": Number.of("zoom", 1.0),
    "center_azimuth": Number.of("center_azimuth", None),
    "width": Number(16, 4096, 800, integer=True, unit="pixels"),
    "height": Number(16, 2048, 200, integer=True, unit="pixels"),
    "size": Number(16, 2048, 400, integer=True, unit="pixels"),
    "display": Choice(("paper", "camera", "eye"), "paper"),
}
#: With a time and a place the stars, planets and Moon of that moment are drawn.
OBJECT_PARAMETERS = {
    "time": Instant(None),
    "lat": Number.of("latitude", None),
    "lon": Number.of("longitude", None),
    "height_m": Number.of("height_m", 0.0),
    "labels": Choice(("0", "1"), "0"),
}
RENDER_PARAMETERS = {**SKY_PARAMETERS, **VIEW_PARAMETERS, **OBJECT_PARAMETERS}
PIXEL_PARAMETERS = {
    **RENDER_PARAMETERS,
    "x": Number(0.0, 4096.0, unit="pixels from the left edge"),
    "y": Number(0.0, 2048.0, unit="pixels from the top edge"),
}
PLACE_PARAMETERS = {
    "lat": Number.of("latitude"),
    "lon": Number.of("longitude"),
    "height_m": Number.of("height_m", 0.0),
}
SUN_PARAMETERS = {**PLACE_PARAMETERS, "time": Instant(), "model": MODEL}
NIGHT_PARAMETERS = {
    **PLACE_PARAMETERS,
    "model": MODEL,
    "time": Instant(),
    "tz": Text(64, None),
    # No default here: absent, the night service's own (3) applies and says so, as on the CLI.
    "turbidity": Number(1.0, 64.0, None),
    "samples": Number(16, 2000, 240, integer=True),
    # The site's darkness, one or neither (none: no artificial light), as --sqm and --bortle;
    # the page sends the chosen site's own (its "sqm" in /api/sites) unless the user sets one.
    "sqm": Number.of("sqm", None),
    "bortle": Number.of("bortle", None),
}


def parse(query, spec):
    """:func:`evkat.web.params.parse`, with an absent ``model`` filled in as the command line
    fills it (:func:`evkat.limits.default_model`: the predictions' default, the paper's on Mars)."""
    p = _parse_query(query, spec)
    if "model" in spec and p["model"] is None:
        p["model"] = default_model(p.get("atmosphere") == "mars")
    return p


def _atmosphere(p):
    from ..night.service import atmosphere

    try:
        return atmosphere(p["atmosphere"] == "mars", p["albedo"], p["model"])
    except EvkatError as exc:  # a 400 naming the parameter, as parse() would
        raise ParameterError(exc.parameter or "atmosphere", str(exc)) from None


def _sky_kwargs(p):
    return dict(altitude_km=p["altitude_km"], turbidity=p["turbidity"], ozone_du=p["ozone_du"],
                atmosphere=_atmosphere(p), model=p["model"])


def _night_kwargs(p):
    """The renderer's whole-sky keywords (moon, sqm, bortle) from checked parameters."""
    moon = [p[k] for k in ("moon_elevation", "moon_azimuth", "moon_magnitude")]
    given = [k for k, v in zip(("moon_elevation", "moon_azimuth", "moon_magnitude"), moon)
             if v is not None]
    if given and len(given) < 3:
        missing = next(k for k in ("moon_elevation", "moon_azimuth", "moon_magnitude")
                       if k not in given)
        raise ParameterError(missing, f"{missing} is missing; allowed: moon_elevation, "
                                      "moon_azimuth and moon_magnitude together, or none")
    if p["sqm"] is not None and p["bortle"] is not None:
        raise ParameterError("bortle", "sqm and bortle exclude each other; allowed: one of them")
    if p["atmosphere"] == "mars":
        given = []  # the Moon lights the Earth's sky only
    return dict(moon=(90.0 - moon[0], moon[1], moon[2]) if given else None, sqm=p["sqm"],
                bortle=p["bortle"])


_NIGHT_HOURS = 12.0  # a cached NightObjects serves ±12 h around its middle


@functools.lru_cache(maxsize=8)
def _night_objects(lat, lon, height_m, middle_hours, altitude_km, turbidity, ozone_du):
    """The stars' places, planets' track and air table for a day around ``middle_hours``
    (hours since 1970, a multiple of 12), cached: building one takes about 0.25 s, a frame
    from it a few ms, so the slider stays fast."""
    from ..pictures.objects import NightObjects

    mid = datetime.fromtimestamp(middle_hours * 3600.0, tz=timezone.utc)
    span = timedelta(hours=_NIGHT_HOURS)
    return NightObjects(mid - span, mid + span, lat, lon, height_m, altitude_km=altitude_km,
                        turbidity=turbidity, ozone_du=ozone_du)


def _objects(p):
    """The SkyObjects of ``p``'s time and place, or None without them (or on Mars)."""
    given = [p[k] is not None for k in ("time", "lat", "lon")]
    if not any(given) or p["atmosphere"] != "earth":
        return None
    if not all(given):
        raise ParameterError("time", "objects need time, lat and lon together; allowed: all "
                             "three or none")
    hours = p["time"].timestamp() / 3600.0
    middle = round(hours / _NIGHT_HOURS) * _NIGHT_HOURS
    # The ozone is the scene's; round it so the slider's live ozone does not miss the cache.
    night = _night_objects(float(p["lat"]), float(p["lon"]), float(p["height_m"]), middle,
                           float(p["altitude_km"]), float(p["turbidity"]),
                           round(float(p["ozone_du"]), -1))
    return night.at(p["time"])


def _image(p):
    """The rendered image (uint8 H×W×3) for checked render parameters ``p``."""
    from ..pictures import render

    sun_zenith = 90.0 - p["sun_elevation"]
    common = dict(_sky_kwargs(p), tone=p["tone"], brightness=p["brightness"],
                  vividness=p["vividness"], display=p["display"], **_night_kwargs(p))
    objects = _objects(p)
    if objects is not None:
        common.update(objects=objects, labels=p["labels"] == "1")
    if p["view"] == "fisheye":
        return render.fisheye(sun_zenith, p["sun_azimuth"], size=p["size"], **common)
    return render.panorama(sun_zenith, p["sun_azimuth"], width=p["width"], height=p["height"],
                           zoom=p["zoom"], center_azimuth=p["center_azimuth"], **common)


# --------------------------------------------------------------------------------------------
# Endpoints


def render_png(query):
    """``/api/render.png``: the sky as a PNG image.

    A panorama also carries ``X-Evkat-Azimuth-Range: LEFT RIGHT``, the view azimuths of its
    first and last columns' centres (degrees, 0…360, from the renderer's own geometry), so that
    the page can draw an azimuth scale: columns are evenly spaced in azimuth.
    """
    p = parse(query, RENDER_PARAMETERS)
    from ..pictures.output import png_bytes

    # Level 1: on a local connection the larger file costs nothing, level 6 costs 3-4x the time.
    body = png_bytes(_image(p), {"model": p["model"]}, compress_level=1)
    if p["view"] != "panorama":
        return "image/png", body
    azimuth = _panorama_directions(p).azimuth
    left, right = float(azimuth[0, 0]) % 360.0, float(azimuth[0, -1]) % 360.0
    return "image/png", body, {"X-Evkat-Azimuth-Range": f"{left:.6f} {right:.6f}"}


def _panorama_directions(p):
    """The renderer's view directions of the panorama ``p`` describes."""
    from ..pictures import render

    # The panorama centres on the Sun unless told otherwise.
    center = p["sun_azimuth"] if p["center_azimuth"] is None else p["center_azimuth"]
    return render.panorama_directions(p["width"], p["height"], zoom=p["zoom"],
                                      center_azimuth=center, altitude_km=p["altitude_km"])


def pixel(query):
    """``/api/pixel``: direction and luminance of the sky at one pixel of the rendered view."""
    p = parse(query, PIXEL_PARAMETERS)
    from ..pictures import render

    fisheye = p["view"] == "fisheye"
    width, height = (p["size"], p["size"]) if fisheye else (p["width"], p["height"])
    for name, value, top in (("x", p["x"], width), ("y", p["y"], height)):
        if value >= top:
            raise ParameterError(name, f"{name} = {value:g} is outside the image; allowed: 0 to "
                                       f"below {top} pixels")
    col, row = int(p["x"]), int(p["y"])
    if fisheye:
        azimuth, elevation = render.fisheye_directions(p["size"], altitude_km=p["altitude_km"])
    else:
        azimuth, elevation = _panorama_directions(p)
    az, el = float(azimuth[row, col]), float(elevation[row, col])
    if not (math.isfinite(az) and math.isfinite(el)):
        return "application/json", {"x": col, "y": row, "sky": False}
    night = _night_kwargs(p)
    if night["moon"] is None and night["sqm"] is None and night["bortle"] is None:
        L = float(sky.luminance(90.0 - p["sun_elevation"], 90.0 - el, az - p["sun_azimuth"],
                                **_sky_kwargs(p)))
    else:  # the whole sky, as the picture shows it
        from ..sky.glow import night_sky

        mz, ma, mm = night["moon"] or (None, None, None)
        L = float(night_sky(90.0 - el, az, 90.0 - p["sun_elevation"], p["sun_azimuth"], mz, ma,
                            mm, sqm=night["sqm"], bortle=night["bortle"],
                            **_sky_kwargs(p)).total)
    return "application/json", {
        "x": col, "y": row, "sky": True, "azimuth": az % 360.0, "elevation": el,
        "luminance_cd_m2": L, "mag_arcsec2": _finite(sky.luminance_to_mag(L)),
    }


def sun(query):
    """``/api/sun``: the Sun's position, the ecliptic longitude and the ozone the ``model``
    takes by default there and then (:func:`evkat.night.twilight.default_ozone`)."""
    p = parse(query, SUN_PARAMETERS)
    from ..astro.sites import Site
    from ..night.service import sun_now

    # The zone does not matter for one instant: UTC spares the zone look-up.
    site = Site("custom site", p["lat"], p["lon"], p["height_m"], "UTC")
    sun = sun_now(site, p["time"], p["model"])
    from ..astro.moon import moon_position

    moon = moon_position(p["time"], p["lat"], p["lon"], p["height_m"])
    return "application/json", {
        "time": _iso(p["time"]),
        "latitude": p["lat"], "longitude": p["lon"], "height_m": p["height_m"],
        "elevation": sun.elevation, "azimuth": sun.azimuth,
        "ecliptic_longitude": sun.ecliptic_longitude,
        "model": p["model"], "ozone_du": sun.ozone_du,
        # The Moon then (geometric, as the Sun's), for the live picture's moonlight.
        "moon": {"elevation": float(moon.elevation), "azimuth": float(moon.azimuth) % 360.0,
                 "magnitude": float(moon.magnitude),
                 "illuminated_fraction": float(moon.illuminated_fraction)},
    }


def night(query):
    """``/api/night``: tonight's events and the zenith brightness curve, from the night
    service (:func:`evkat.night.service.night_sky`), so the page, ``evkat tonight`` and its
    report show the same night.

    "Tonight" is the night ``time`` falls in: the one whose darkness has not ended at ``time``
    (docs/tonight.md). ``night`` is what ``evkat tonight --json`` prints (its events,
    atmosphere, site darkness, darkest zenith and dark windows); the curve is the report's
    one-minute curve (an hour of daylight either side of sunset and sunrise), thinned to at
    most ``samples`` evenly picked samples, its first and last included, with the total and
    its components (``components_cd_m2``: sun, moon, natural, artificial) and the Moon's
    elevation. The site's darkness: ``sqm`` or ``bortle`` (one of them), else none; the sky
    ``model`` ("paper" or "measured"; ``night.model`` says which).
    """
    p = parse(query, NIGHT_PARAMETERS)
    from ..astro.sites import Site
    from ..night.service import night_sky

    if p["sqm"] is not None and p["bortle"] is not None:
        raise ParameterError("bortle", "sqm and bortle exclude each other; allowed: one of them")
    try:
        site = Site("custom site", p["lat"], p["lon"], p["height_m"], p["tz"])
    except EvkatError as exc:  # the place was checked by parse(): what is left is the zone
        raise ParameterError("tz", str(exc)) from None
    result = night_sky(site, now=p["time"], turbidity=p["turbidity"], sqm=p["sqm"],
                       bortle=p["bortle"], model=p["model"])
    curve = result.curve
    pick = np.unique(np.round(np.linspace(0, len(curve) - 1, min(p["samples"], len(curve))))
                     .astype(int))
    times = [curve.local[i] for i in pick]
    return "application/json", {
        "tz": site.tz,
        "night": _jsonable(result.as_dict()),
        "start": _iso(times[0]), "end": _iso(times[-1]),
        "curve": {
            "time": [_iso(t) for t in times],
            "sun_elevation": [round(float(e), 4) for e in curve.sun_elevation[pick]],
            "luminance_cd_m2": [float(f"{v:.5g}") for v in curve.luminance[pick]],
            "mag_arcsec2": [_finite(round(float(m), 3)) for m in curve.mag[pick]],
            "moon_elevation": [round(float(e), 4) for e in curve.moon_elevation[pick]],
            "components_cd_m2": {name: [float(f"{v:.5g}") for v in values[pick]]
                                 for name, values in curve.components.items()},
        },
    }


def sites(query, default=None):
    """``/api/sites``: the built-in observing sites, and the page's first place: ``default``
    (a :class:`~evkat.astro.sites.Site`, from ``evkat serve --site ...``) or the user's default site."""
    parse(query, {})
    from ..astro import sites as site_list

    return "application/json", {
        "sites": [dict(key=b.key, **b.site.as_dict()) for b in site_list.builtin_sites()],
        "default": (default or site_list.default_site()).as_dict(),
    }


def warm_up():
    """Render two tiny pictures so that the renderer's compiled loops are loaded before the
    first request (the server calls this in a background thread at start-up)."""
    for view in ("panorama", "fisheye"):
        _image(parse({"view": [view], "width": ["16"], "height": ["16"], "size": ["16"]},
                     RENDER_PARAMETERS))


# --------------------------------------------------------------------------------------------
# Helpers


def _iso(t: datetime) -> str:
    return t.astimezone(timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def _finite(value):
    value = float(value)
    return value if math.isfinite(value) else None


def _jsonable(value):
    """``value`` with datetimes as ISO text, numpy scalars as floats and NaN/inf as null."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, datetime):
        return value.isoformat(timespec="seconds")
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _finite(value)
    return str(value)
