"""What the naked eye can see tonight, and when: the first planets and bright stars of the
evening, the last of the morning, and the limiting magnitude at the zenith through the night.

An object is visible at a moment when it is above the horizon (apparent elevation > 0) and its
magnitude after the air is brighter than the naked-eye limit against the sky *in its own
direction*:

- its V outside the air (stars: the Yale Bright Star Catalogue; planets: Mallama & Hilton 2018,
  :mod:`evkat.astro.planets`), dimmed by the model's own V (G channel) transmittance for its
  zenith angle (:func:`evkat.pictures.objects.transmittance_table`, the paper's air masses and
  optical depths);
- the sky's luminance there from :func:`evkat.sky.glow.night_sky`: the Sun's scattered light,
  the Moon's, the natural floor and artificial light together (not the Sun alone);
- the limit from Crumey 2014 (:func:`evkat.sky.vision.limiting_magnitude`, field factor F = 2
  by default, a typical observer).

The night is sampled every ``step`` (2 min by default) from sunset to sunrise; "first visible"
is the first sample after sunset at which the object is visible, "last visible" the last before
sunrise — a resolution of ``step``. Everything is vectorized over (time, object).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np

from .. import sky
from ..astro import planets as planets_mod
from ..astro import stars as stars_mod
from ..astro.moon import moon_position
from ..astro.position import refracted, sun_position
from ..errors import EvkatError
from ..pictures.objects import transmittance, transmittance_table
from ..sky import vision
from ..sky.glow import night_sky

#: Named stars at least this bright (V) are followed.
STAR_LIMIT = 1.5
DEFAULT_STEP = _dt.timedelta(minutes=2)


@dataclass(frozen=True)
class ObjectVisibility:
    """One object's night: ``first_visible`` in the evening and ``last_visible`` in the morning
    (aware datetimes in the site's zone, None if never), ``vmag`` outside the air at the first
    sample, ``kind`` 'planet' or 'star'; ``at_sunset``/``at_sunrise``: already (still) visible
    at the first (last) sample, so the time is a bound, not the moment it appears."""

    name: str
    kind: str
    vmag: float
    first_visible: _dt.datetime | None
    last_visible: _dt.datetime | None
    at_sunset: bool = False
    at_sunrise: bool = False

    def as_dict(self):
        iso = lambda t: None if t is None else t.isoformat(timespec="seconds")  # noqa: E731
        return {"name": self.name, "kind": self.kind, "vmag": round(self.vmag, 2),
                "first_visible": iso(self.first_visible), "last_visible": iso(self.last_visible),
                "visible_at_sunset": self.at_sunset, "visible_at_sunrise": self.at_sunrise}


@dataclass(frozen=True)
class PlanetPlace:
    """A planet at a named moment (``event``: 'civil_dusk' or 'nautical_dusk'): apparent
    elevation and azimuth (degrees), V outside the air, and whether the eye sees it then."""

    event: str
    name: str
    elevation: float
    azimuth: float
    vmag: float
    visible: bool

    def as_dict(self):
        return {"event": self.event, "name": self.name, "elevation": round(self.elevation, 2),
                "azimuth": round(self.azimuth, 2), "vmag": round(self.vmag, 2),
                "visible": bool(self.visible)}


@dataclass(frozen=True)
class Visibility:
    """The night's visibility: ``objects`` (:class:`ObjectVisibility`), ``planets_at_dusk``
    (:class:`PlanetPlace` for each planet above the horizon at civil and nautical dusk),
    ``times`` (aware datetimes) and ``zenith_limit`` (naked-eye limiting V at the zenith),
    ``field_factor``."""

    objects: tuple
    planets_at_dusk: tuple
    times: tuple
    zenith_limit: np.ndarray
    field_factor: float

    def as_dict(self):
        return {"field_factor": self.field_factor,
                "objects": [o.as_dict() for o in self.objects],
                "planets_at_dusk": [p.as_dict() for p in self.planets_at_dusk],
                "zenith_limit": {"times": [t.isoformat(timespec="seconds") for t in self.times],
                                 "vmag": [round(float(v), 2) for v in self.zenith_limit]}}

    def lines(self):
        """Text lines for ``evkat tonight``."""
        fmt = lambda t: "—" if t is None else t.strftime("%H:%M")  # noqa: E731
        out = [f"  naked eye (Crumey 2014, field factor {self.field_factor:g}): first seen / "
               "last seen (≤: already at sunset, ≥: still at sunrise)"]
        for o in self.objects:
            if o.first_visible is None and o.last_visible is None:
                continue
            a = ("≤" if o.at_sunset else " ") + fmt(o.first_visible)
            b = ("≥" if o.at_sunrise else " ") + fmt(o.last_visible)
            out.append(f"    {o.name:<16} {o.kind:<6} V {o.vmag:+5.1f}  {a:>6} / {b}")
        for p in self.planets_at_dusk:
            out.append(f"    {p.name} at {p.event.replace('_', ' ')}: elevation {p.elevation:.1f}°, "
                       f"azimuth {p.azimuth:.0f}°" + ("" if p.visible else " (not yet visible)"))
        if len(self.zenith_limit):
            out.append(f"    zenith limit: faintest V {np.nanmax(self.zenith_limit):.1f}")
        return out


def _sample_times(night, step):
    start = night.sunset or night.window[0]
    end = night.sunrise or night.window[-1]
    if start is None or end is None or not end > start:
        raise EvkatError("the night has no span from sunset to sunrise to sample")
    n = int((end - start) / step) + 1
    return [start + k * step for k in range(n)]


def sky_luminance(times, elevation, azimuth, latitude, longitude, height_m, *, altitude_km,
                  turbidity, ozone_du, sqm=None, bortle=None, model=sky.PREDICTION_MODEL):
    """The sky's luminance (cd/m², shape (times, objects)) in the directions (``elevation``,
    ``azimuth``, apparent, degrees, (times, objects)), from Sun, Moon, natural floor and
    artificial light (:func:`evkat.sky.glow.night_sky`) of the sky ``model`` ("paper" or
    "measured"). Directions below the dipped horizon are evaluated at it."""
    sun = sun_position(times, latitude, longitude, height_m)
    moon = moon_position(times, latitude, longitude, height_m)
    dip = float(sky.horizon_dip(altitude_km))
    vz = np.clip(90.0 - elevation, 0.0, 90.0 + dip)
    col = lambda a: np.asarray(a, float)[:, None]  # noqa: E731
    parts = night_sky(vz, azimuth, col(sun.zenith), col(sun.azimuth), col(moon.zenith),
                      col(moon.azimuth), col(moon.magnitude), altitude_km=altitude_km,
                      turbidity=turbidity, ozone_du=ozone_du, sqm=sqm, bortle=bortle,
                      model=model)
    return parts.total


def visibility(night, *, turbidity=3.0, ozone_du=300.0, altitude_km=None, sqm=None,
               bortle=None, field_factor=vision.TYPICAL_FIELD_FACTOR, step=DEFAULT_STEP,
               star_limit=STAR_LIMIT, model=sky.PREDICTION_MODEL) -> Visibility:
    """The :class:`Visibility` of the five planets and the named stars of V ≤ ``star_limit``
    for ``night`` (:class:`evkat.astro.ephemeris.Night`); the air as
    :func:`evkat.sky.scene_terms`, the site's darkness as ``sqm`` or ``bortle`` (neither: no
    artificial light), the observer's ``field_factor`` (Crumey's F, typical 2), the sky
    ``model`` ("paper" or "measured", :func:`evkat.sky.glow.night_sky`)."""
    sky.check_model(model)
    site = night.site
    lat, lon, h = float(site.latitude), float(site.longitude), float(site.height_m)
    alt = max(h, 0.0) / 1000.0 if altitude_km is None else altitude_km
    times = _sample_times(night, step)
    utc = [t.astimezone(_dt.timezone.utc) for t in times]
    tarr = np.array([t.replace(tzinfo=None) for t in utc], dtype="datetime64[us]")

    stars = stars_mod.catalogue().subset(stars_mod.named_stars(brighter_than=star_limit))
    places = stars_mod.apparent_places(utc[len(utc) // 2], stars)
    sp = stars_mod.star_positions(tarr, lat, lon, h, places=places, stars=stars)
    pp = planets_mod.planet_positions(tarr, lat, lon, h)
    el = np.concatenate([pp.elevation, np.atleast_2d(sp.elevation).reshape(len(times), -1)], axis=1)
    az = np.concatenate([pp.azimuth, np.atleast_2d(sp.azimuth).reshape(len(times), -1)], axis=1)
    vmag = np.concatenate([pp.magnitude, np.broadcast_to(stars.vmag, (len(times), stars.vmag.size))],
                          axis=1)
    names = list(planets_mod.PLANETS) + [str(n) for n in stars.name]
    kinds = ["planet"] * 5 + ["star"] * stars.vmag.size

    apparent = refracted(el, h)
    table = transmittance_table(alt, turbidity, ozone_du)
    dimmed = vmag - 2.5 * np.log10(transmittance(np.clip(90.0 - el, 0.0, None), table)[..., 1])
    # The zenith is one more direction of the same call: the Sun and the Moon are computed
    # once for the night's times, not once for the objects and again for the zenith.
    L = sky_luminance(tarr, np.column_stack([apparent, np.full(len(times), 90.0)]),
                      np.column_stack([az, np.zeros(len(times))]), lat, lon, h, altitude_km=alt,
                      turbidity=turbidity, ozone_du=ozone_du, sqm=sqm, bortle=bortle, model=model)
    limit = vision.limiting_magnitude(L[:, :-1], field_factor)
    seen = (apparent > 0.0) & (dimmed < limit)

    middle = len(times) // 2
    objects = []
    for k, name in enumerate(names):
        ev = np.nonzero(seen[:middle + 1, k])[0]
        mo = np.nonzero(seen[middle:, k])[0]
        objects.append(ObjectVisibility(
            name, kinds[k], float(vmag[0, k]),
            times[ev[0]] if ev.size else None, times[middle + mo[-1]] if mo.size else None,
            bool(seen[0, k]), bool(seen[-1, k])))

    zenith_limit = vision.limiting_magnitude(L[:, -1], field_factor)

    dusk = []
    for event in ("civil_dusk", "nautical_dusk"):
        t = getattr(night, event)
        if t is None:
            continue
        p = planets_mod.planet_positions(t, lat, lon, h, apparent=True)
        geo = planets_mod.planet_positions(t, lat, lon, h)
        Lp = sky_luminance([t], p.elevation[None, :], p.azimuth[None, :], lat, lon, h,
                           altitude_km=alt, turbidity=turbidity, ozone_du=ozone_du, sqm=sqm,
                           bortle=bortle, model=model)[0]
        mp = p.magnitude - 2.5 * np.log10(
            transmittance(np.clip(90.0 - geo.elevation, 0.0, None), table)[..., 1])
        lim = vision.limiting_magnitude(Lp, field_factor)
        for i, name in enumerate(planets_mod.PLANETS):
            if p.elevation[i] > 0.0:
                dusk.append(PlanetPlace(event, name, float(p.elevation[i]), float(p.azimuth[i]),
                                        float(p.magnitude[i]), bool(mp[i] < lim[i])))
    return Visibility(tuple(objects), tuple(dusk), tuple(times), zenith_limit, float(field_factor))
