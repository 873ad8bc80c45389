"""The Moon from time and place: elevation, azimuth, distance, phase, bright limb, magnitude.

The Moon's geocentric place is ERFA's ``moon98`` (Meeus's abridged ELP-2000/82 series, the
same series astropy's built-in ephemeris uses for ``get_body('moon')``), rotated from GCRS to
CIRS with the IAU 2000B matrix (:func:`evkat.astro.position.celestial_to_intermediate`, within
3 mas of the 2006/2000A one astropy uses). It is evaluated at nodes six hours
apart and interpolated (:func:`evkat.astro.position.interpolate_nodes`, 4-point Lagrange: error
≈ 0.03″), so a night of minutes costs a handful of ERFA calls; the Earth rotation, parallax
and local horizon are :func:`evkat.astro.position.topocentric`, shared with the Sun.

Aberration is not applied: astropy adds the annual aberration of the Earth's motion (≈ 20″)
but also moves the Moon back by its 1.3 s of light time, and since the Moon travels with the
Earth the two nearly cancel; what is left, the Moon's geocentric motion over its light time,
is under 1″. Left out too: polar motion and diurnal aberration (≤ 0.3″ each). The result is
within 5″ of astropy's ``get_body('moon')`` → ``AltAz(pressure=0)`` (tests/test_moon.py).

Photometric facts (all from geocentric Sun and Moon vectors, as the almanacs give them):

- phase angle i: the angle Sun–Moon–Earth; illuminated fraction k = (1 + cos i)/2 (Meeus,
  *Astronomical Algorithms*, 2nd ed., eq. 48.1);
- position angle χ of the bright limb, from celestial north through east (Meeus eq. 48.5);
- apparent V magnitude: Allen's phase law as Krisciunas & Schaefer (1991, PASP 103, 1033,
  eq. 9) write it, V = −12.73 + 0.026·|i| + 4·10⁻⁹·i⁴ (i in degrees, at the mean distances),
  plus the inverse-square distance term 5·log₁₀(r/1 au · d/384 400 km), r the Sun–Moon and d
  the observer–Moon distance. The opposition surge near full Moon (K&S: up to 35 % brighter
  for |i| < 7°) is not in the formula and is not added here.
"""

from __future__ import annotations

from dataclasses import dataclass

import erfa
import numpy as np

from ..errors import EvkatError, check_range
from .position import (Placed, SunPosition, celestial_to_intermediate, interpolate_nodes, refracted,
                       sun_track, topocentric, tt_ut1, utc_jd)
from .sites import place


_RAD = np.pi / 180.0
_AU_KM = erfa.DAU / 1000.0
#: Node spacing (days) for the Moon's geocentric place (13°/day: the cubic's error is 0.03″ in
#: direction and 5·10⁻⁷ of the distance at 6 hours, measured against moon98 itself at every
#: 7 minutes of 300 days in 1901, 2000 and 2082; 0.002″ at 3 hours, for twice the nodes).
MOON_NODE_DAYS = 1.0 / 4.0
#: Mean radius of the Moon, km (IAU 2015).
MOON_RADIUS_KM = 1737.4
#: The mean Earth–Moon distance at which Allen's −12.73 (full Moon) applies, km.
MEAN_DISTANCE_KM = 384_400.0


def moon_gcrs(tt1, tt2):
    """The Moon's geocentric position (AU), GCRS, from ERFA's moon98 (no aberration: the Moon
    moves with the Earth, so the net effect is under 1″; see the module docstring)."""
    return erfa.moon98(tt1, tt2)["p"]


def moon_cirs(tt1, tt2):
    """The Moon's geocentric position (AU) in CIRS (the true equator and CIO of date)."""
    return np.einsum("nij,nj->ni", celestial_to_intermediate(tt1, tt2), moon_gcrs(tt1, tt2))


# ---------------------------------------------------------------------------------------------
# The photometric quantities, as pure functions of the geometry


def phase_angle(moon_vector, sun_vector):
    """The phase angle i (degrees, 0 = full, 180 = new): the angle Sun–Moon–observer.

    ``moon_vector`` and ``sun_vector`` (..., 3) are the Moon's and the Sun's positions from the
    observer (any common unit). Meeus (1998) ch. 48: the angle at the Moon between the
    directions to the Sun and to the observer.
    """
    m = np.asarray(moon_vector, float)
    to_sun = np.asarray(sun_vector, float) - m
    c = np.sum(to_sun * -m, axis=-1) / (np.linalg.norm(to_sun, axis=-1) * np.linalg.norm(m, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def illuminated_fraction(phase_angle_deg):
    """Illuminated fraction k = (1 + cos i)/2 of the disc (Meeus 1998, eq. 48.1)."""
    return 0.5 * (1.0 + np.cos(np.asarray(phase_angle_deg, float) * _RAD))


def bright_limb_angle(moon_vector, sun_vector):
    """Position angle χ (degrees, 0…360, north through east) of the Moon's bright limb.

    tan χ = cos δ₀ sin(α₀ − α) / (sin δ₀ cos δ − cos δ₀ sin δ cos(α₀ − α)) (Meeus 1998,
    eq. 48.5), with α, δ the Moon's and α₀, δ₀ the Sun's right ascension and declination in
    the same equatorial frame (vectors (..., 3) in that frame).
    """
    m = np.asarray(moon_vector, float)
    s = np.asarray(sun_vector, float)
    a = np.arctan2(m[..., 1], m[..., 0])
    d = np.arctan2(m[..., 2], np.hypot(m[..., 0], m[..., 1]))
    a0 = np.arctan2(s[..., 1], s[..., 0])
    d0 = np.arctan2(s[..., 2], np.hypot(s[..., 0], s[..., 1]))
    chi = np.arctan2(np.cos(d0) * np.sin(a0 - a),
                     np.sin(d0) * np.cos(d) - np.cos(d0) * np.sin(d) * np.cos(a0 - a))
    return np.mod(np.degrees(chi), 360.0)


def moon_magnitude(phase_angle_deg, distance_km=MEAN_DISTANCE_KM, sun_distance_au=1.0):
    """The Moon's apparent V magnitude outside the atmosphere.

    V = −12.73 + 0.026·|i| + 4·10⁻⁹·i⁴ + 5·log₁₀(r · d/384 400 km)

    The phase law is Allen's, as Krisciunas & Schaefer (1991, PASP 103, 1033) give it in their
    eq. 9 (i the phase angle in degrees; −12.73 the full Moon at mean distances); the last term
    is the inverse square of the Sun–Moon distance r (au) and the observer–Moon distance d (km).
    The opposition surge (|i| < 7°) is not included (K&S 1991, Section 3).
    """
    i = np.abs(np.asarray(phase_angle_deg, float))
    d = check_range("distance_km", distance_km, 1.0, np.inf, "a distance in km > 0")
    r = check_range("sun_distance_au", sun_distance_au, 1e-3, np.inf, "a distance in au > 0")
    return -12.73 + 0.026 * i + 4e-9 * i ** 4 + 5.0 * np.log10(r * d / MEAN_DISTANCE_KM)


# ---------------------------------------------------------------------------------------------
# Public API


@dataclass(frozen=True)
class MoonPosition(Placed):
    """The Moon as seen from a place (arrays shaped like the broadcast inputs).

    ``elevation`` (geometric unless ``apparent``) and ``azimuth`` (north through east) of the
    centre, degrees; ``distance_km`` observer–Moon; ``phase_angle`` (degrees, 0 full, 180 new);
    ``illuminated_fraction`` (0…1); ``bright_limb_angle`` (degrees, north through east);
    ``magnitude`` (apparent V outside the atmosphere, :func:`moon_magnitude`);
    ``semidiameter`` (degrees, topocentric).
    """

    elevation: np.ndarray
    azimuth: np.ndarray
    distance_km: np.ndarray
    phase_angle: np.ndarray
    illuminated_fraction: np.ndarray
    bright_limb_angle: np.ndarray
    magnitude: np.ndarray
    semidiameter: np.ndarray
    apparent: bool = False

    def __str__(self):
        e, head = self._head("Moon")
        if e.ndim == 0:
            return (f"{head}, azimuth {float(self.azimuth):.4f}°,"
                    f" {float(self.distance_km):.0f} km, {100 * float(self.illuminated_fraction):.0f}"
                    f" % lit, V {float(self.magnitude):+.2f}")
        return head


def _observer_distance(cirs_au, ut1_1, ut1_2, latitude, longitude, height_m):
    """|Moon − observer| in AU: the observer's geocentric vector rotated into CIRS by the Earth
    rotation angle (as :func:`topocentric` does for the direction)."""
    xyz = erfa.gd2gc(1, longitude * _RAD, latitude * _RAD, height_m) / erfa.DAU
    theta = erfa.era00(ut1_1, ut1_2) + longitude * _RAD
    rho = np.hypot(xyz[..., 0], xyz[..., 1])
    obs = np.stack([rho * np.cos(theta), rho * np.sin(theta),
                    np.broadcast_to(xyz[..., 2], np.shape(theta))], axis=-1)
    return np.linalg.norm(cirs_au - obs, axis=-1)


def moon_state(utc, latitude, longitude, height_m):
    """Internal for the Moon's callers: geometric (elevation, azimuth) in degrees, observer
    distance (AU) and geocentric CIRS vectors of the Moon and the Sun (AU), broadcast shape."""
    return _state(tt_ut1(*utc), latitude, longitude, height_m)[:5]


def _state(tt_ut1_dates, latitude, longitude, height_m):
    """:func:`moon_state` from (tt1, tt2, ut1_1, ut1_2), and then the Sun's true ecliptic
    longitude (degrees, the times' shape) and the UT1 dates broadcast."""
    tt1, tt2, u1, u2 = tt_ut1_dates
    shape = np.broadcast_shapes(np.shape(tt1), np.shape(latitude), np.shape(longitude),
                                np.shape(height_m))
    moon = interpolate_nodes(moon_cirs, tt1, tt2, MOON_NODE_DAYS).reshape(np.shape(tt1) + (3,))
    sun, omega = sun_track(tt1, tt2)
    sun = np.broadcast_to(sun.reshape(np.shape(tt1) + (3,)), shape + (3,))
    moon = np.broadcast_to(moon, shape + (3,))
    u1, u2 = np.broadcast_to(u1, shape), np.broadcast_to(u2, shape)
    elevation, azimuth, _ = topocentric(moon, u1, u2, latitude, longitude, height_m)
    dist = _observer_distance(moon, u1, u2, latitude, longitude, height_m)
    return elevation, azimuth, dist, moon, sun, omega.reshape(np.shape(tt1)), u1, u2


def _moon_position(elevation, azimuth, dist_au, moon, sun, h, apparent, pressure_hpa,
                   temperature_c):
    """The :class:`MoonPosition` of :func:`moon_state`'s geometry (and refraction if asked)."""
    if apparent:
        elevation = refracted(elevation, h, pressure_hpa, temperature_c)
    i = phase_angle(moon, sun)
    distance_km = dist_au * _AU_KM
    sun_moon_au = np.linalg.norm(sun - moon, axis=-1)
    return MoonPosition(
        elevation=elevation, azimuth=azimuth, distance_km=distance_km, phase_angle=i,
        illuminated_fraction=illuminated_fraction(i), bright_limb_angle=bright_limb_angle(moon, sun),
        magnitude=moon_magnitude(i, distance_km, sun_moon_au),
        semidiameter=np.degrees(np.arcsin(MOON_RADIUS_KM / distance_km)),
        apparent=bool(apparent))


def moon_position(time, latitude, longitude, height_m=0.0, *, apparent=False,
                  pressure_hpa=None, temperature_c=10.0):
    """The Moon's topocentric place and photometric facts at ``time`` from a place.

    Parameters
    ----------
    time : astropy Time, aware datetime, ISO 8601 string with a zone, or an array of these.
    latitude, longitude : degrees (WGS84 geodetic, east positive; longitude 0…360 accepted).
    height_m : metres above the ellipsoid, −500 … 100 000.
    apparent : add atmospheric refraction to the elevation, with the Sun's refraction formula
        (:func:`evkat.astro.position.refraction`). Default False: geometric (airless), the
        angle the sky model expects.
    pressure_hpa, temperature_c : the air for ``apparent``; pressure defaults to the standard
        atmosphere at ``height_m``.

    Returns a :class:`MoonPosition`. All inputs broadcast against each other. Phase angle,
    fraction, bright limb and magnitude are geocentric (the almanac's; the topocentric phase
    angle differs by at most the Moon's parallax, ≈ 1°); the distance and semidiameter are
    topocentric.
    """
    lat, lon, h = place(latitude, longitude, height_m)
    return _moon_position(*moon_state(utc_jd(time), lat, lon, h), h, apparent, pressure_hpa,
                          temperature_c)


def sun_and_moon(time, latitude, longitude=None, height_m=None):
    """The Sun's and the Moon's geometric places at ``time`` from a place, and the Sun's true
    ecliptic longitude: (:class:`~evkat.astro.position.SunPosition`, :class:`MoonPosition`,
    Ω in degrees), each exactly what :func:`~evkat.astro.position.sun_position`,
    :func:`moon_position` and :func:`~evkat.astro.position.ecliptic_longitude` return.

    For callers that need all three at many times (a night's prediction, an archive of
    readings): the times are converted once and the Sun's nodes serve the Sun's place, the
    Moon's phase and the longitude alike. Arguments as :func:`moon_position` (or a ``Site``).
    """
    lat, lon, h = place(latitude, longitude, height_m)
    elevation, azimuth, dist, moon, sun, omega, u1, u2 = _state(tt_ut1(*utc_jd(time)), lat, lon,
                                                                 h)
    sun_el, sun_az, _ = topocentric(sun, u1, u2, lat, lon, h)
    return (SunPosition(elevation=sun_el, azimuth=sun_az),
            _moon_position(elevation, azimuth, dist, moon, sun, h, False, None, 10.0),
            omega if np.ndim(omega) else float(omega))


# ---------------------------------------------------------------------------------------------
# Dark time: astronomical darkness with the Moon down

#: The Moon's upper limb is on the horizon when its geometric centre is 34′ of refraction plus
#: its semidiameter below it (the moonrise/moonset convention of :mod:`evkat.astro.ephemeris`).
RISE_SET_REFRACTION_DEG = 34.0 / 60.0
#: The Sun's centre below this geometric elevation (degrees) is astronomical darkness.
ASTRONOMICAL_DARK_DEG = -18.0


def _as_seconds(times):
    """(POSIX seconds, back-converter) for an array of aware datetimes or of numbers."""
    import datetime as _dt

    values = list(np.ravel(np.asarray(times, dtype=object)))
    if values and isinstance(values[0], _dt.datetime):
        zone = values[0].tzinfo
        if zone is None or values[0].utcoffset() is None:
            raise EvkatError("dark_windows needs aware datetimes (with a time zone)")
        secs = np.array([v.timestamp() for v in values])
        return secs, lambda s: _dt.datetime.fromtimestamp(float(s), zone)
    return np.asarray(times, float), float


def _crossing(t0, t1, f0, f1):
    """Where the straight line through (t0, f0), (t1, f1) is zero."""
    return t0 + (t1 - t0) * f0 / (f0 - f1)


def dark_windows(times, sun_elevation, moon_elevation, moon_semidiameter=0.259, *,
                 sun_limit=ASTRONOMICAL_DARK_DEG, refraction_deg=RISE_SET_REFRACTION_DEG):
    """The spans of dark time in a sampled night: the Sun's centre below ``sun_limit``
    (−18°: astronomical darkness) and the Moon's upper limb below the horizon (its geometric
    centre below −(34′ + semidiameter), as moonrise and moonset are defined).

    Parameters
    ----------
    times : increasing aware datetimes or numbers (e.g. POSIX seconds), shape (n,).
    sun_elevation, moon_elevation : geometric elevations of the centres, degrees, shape (n,).
    moon_semidiameter : degrees, scalar or (n,) (:attr:`MoonPosition.semidiameter`).

    Returns a list of ``(start, end)`` in time order, of the same kind as ``times``; [] when
    there is none. Each boundary is where the margin that changes sign (the Sun's −18° or the
    Moon's limb) crosses zero, interpolated linearly between the samples (with one-minute
    samples: well under a second). A span that is dark at the first or last sample starts or
    ends there.
    """
    t, back = _as_seconds(times)
    sun = np.asarray(sun_elevation, float)
    moon = np.asarray(moon_elevation, float)
    if not (t.shape == sun.shape == moon.shape) or t.ndim != 1:
        raise EvkatError("dark_windows needs times, Sun and Moon elevations of one length")
    f_sun = sun_limit - sun  # > 0: dark enough
    f_moon = -(moon + np.asarray(moon_semidiameter, float) + refraction_deg)  # > 0: Moon down
    dark = (f_sun > 0.0) & (f_moon > 0.0)
    windows = []
    start = t[0] if dark.size and dark[0] else None
    for i in np.flatnonzero(dark[1:] != dark[:-1]):
        cands = []
        for f in (f_sun, f_moon):
            if (f[i] > 0.0) != (f[i + 1] > 0.0):
                cands.append(_crossing(t[i], t[i + 1], f[i], f[i + 1]))
        if not dark[i]:  # dark begins: the later of the margins that turned positive
            start = max(cands)
        else:  # dark ends: the first margin that turned negative
            windows.append((start, min(cands)))
            start = None
    if start is not None:
        windows.append((start, t[-1]))
    return [(back(a), back(b)) for a, b in windows if b > a]


def dark_windows_from_events(dark_start, dark_end, moon_up_at_start, moon_events):
    """Dark time from a night's events: the parts of astronomical darkness
    [``dark_start``, ``dark_end``] when the Moon is down.

    ``moon_up_at_start``: whether the Moon's upper limb is above the horizon at ``dark_start``;
    ``moon_events``: ``(time, "rise" | "set")`` pairs (any order; those outside the span are
    ignored). Times are any comparable values (aware datetimes, numbers). Returns a list of
    ``(start, end)`` in time order; [] when darkness never comes (``dark_start`` is None) or
    the Moon is up throughout.
    """
    if dark_start is None or dark_end is None or not dark_end > dark_start:
        return []
    up = bool(moon_up_at_start)
    windows, start = [], None if up else dark_start
    for when, kind in sorted(moon_events, key=lambda e: e[0]):
        if kind not in ("rise", "set"):
            raise EvkatError(f"moon event {kind!r} is not 'rise' or 'set'")
        if not dark_start < when < dark_end:
            continue
        if kind == "rise" and not up:
            windows.append((start, when))
            up, start = True, None
        elif kind == "set" and up:
            up, start = False, when
    if start is not None:
        windows.append((start, dark_end))
    return windows
