"""The night's events at a site: sunset, twilights, solar midnight, sunrise, and the Moon.

:func:`night` covers the night that begins on the evening of a date (in the site's time
zone): the window from the Sun's upper transit (solar noon) on that date to the next one, so
that every dusk of the night falls after its start and every dawn before its end, however far
the zone's clock is from solar time. Conventions:

- sunset / sunrise: the Sun's centre at −50′ (−0.8333°) *geometric* elevation (34′ of
  standard refraction plus 16′ of semidiameter: the USNO convention);
- civil, nautical, astronomical dusk and dawn: the centre at −6°, −12°, −18°;
- solar midnight: the Sun's lower transit (hour angle 180°); ``lowest_elevation`` is the Sun's
  lowest geometric elevation in the window;
- moonrise / moonset: the Moon's upper limb on the horizon with 34′ of refraction, i.e. its
  topocentric centre at −(34′ + semidiameter); the Moon from ERFA's ``moon98`` (the series
  behind astropy's built-in ephemeris); ``moon_illumination`` is its illuminated fraction at
  solar midnight (at the middle of the window when there is none).

An event that does not happen is ``None``, and ``reasons[name]`` says why in words ("the Sun
does not set (lowest +3.2°)", "no astronomical night (lowest −14.2°)"). Times are aware
datetimes in the site's zone, so daylight-saving changes are handled by ``zoneinfo``.

The events and their levels are listed once, in :mod:`evkat.astro.events`.

Method: the Sun's and Moon's geocentric apparent places are tabulated across the window
(:class:`evkat.astro.position.NodeSeries`); each elevation is sampled every 10 minutes, its
turning points are refined and merged in, and every crossing between two nodes is refined by
bisection to 0.01 s (:mod:`evkat.astro.search`): an excursion shorter than the step, such as
a Sun that dips 0.003° below −18° for six minutes, is found like any other.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field

import erfa
import numpy as np

from . import events
from ..errors import EvkatError
from .moon import moon_cirs, illuminated_fraction, phase_angle
from .search import crossings, profile
from .position import (SUN_NODE_DAYS, NodeSeries, sun_cirs, topocentric, tt_to_utc_datetimes,
                       tt_ut1, utc_jd)
from .sites import Site, as_site

_RAD = np.pi / 180.0
_MOON_RADIUS_AU = 1737.4e3 / erfa.DAU
_REFRACTION_DEG = 34.0 / 60.0
_STEP_DAYS = 10.0 / 1440.0
_MOON_NODE_DAYS = 1.0 / 8.0

# The events and their levels are listed once, in evkat.astro.events.
SUN_EVENTS, EVENT_NAMES = events.SUN_EVENTS, events.EVENT_NAMES


def _deg(value, decimals=1):
    """'−14.2°': signed degrees with a true minus sign, as the reasons print them."""
    text = f"{value:+.{decimals}f}°" if decimals else f"{value:+g}°"
    return text.replace("-", "\u2212")


def _format(dt):
    if dt is None:
        return "—"
    return dt.strftime("%Y-%m-%d %H:%M:%S ") + dt.strftime("%z")[:3] + ":" + dt.strftime("%z")[3:]


@dataclass(frozen=True)
class Night:
    """The events of one night at one site (see the module docstring for the conventions).

    Each event attribute is an aware datetime in the site's zone, or None with the reason in
    ``reasons``. ``as_dict()`` gives the JSON form; ``str()`` a table.
    """

    site: Site
    date: _dt.date
    sunset: _dt.datetime | None
    civil_dusk: _dt.datetime | None
    nautical_dusk: _dt.datetime | None
    astronomical_dusk: _dt.datetime | None
    astronomical_dawn: _dt.datetime | None
    nautical_dawn: _dt.datetime | None
    civil_dawn: _dt.datetime | None
    sunrise: _dt.datetime | None
    solar_midnight: _dt.datetime | None
    lowest_elevation: float
    moonrise: _dt.datetime | None
    moonset: _dt.datetime | None
    moon_illumination: float
    reasons: dict = field(default_factory=dict)
    window: tuple = ()

    def reason(self, name):
        """Why event ``name`` is None ('' when it happens)."""
        return self.reasons.get(name, "")

    def as_dict(self):
        """JSON-ready: each event an ISO 8601 time with offset, or null with ``<name>_reason``."""
        out = {"site": self.site.as_dict(), "date": self.date.isoformat(), "tz": self.site.tz}
        for name in EVENT_NAMES:
            value = getattr(self, name)
            out[name] = value.isoformat(timespec="seconds") if value is not None else None
            if value is None:
                out[name + "_reason"] = self.reasons.get(name, "")
            if name == "solar_midnight":
                out["lowest_elevation"] = round(self.lowest_elevation, 4)
        out["moon_illumination"] = round(self.moon_illumination, 4)
        return out

    def __str__(self):
        lines = [f"Night of {self.date.isoformat()} at {self.site}"]
        for name in EVENT_NAMES:
            value = getattr(self, name)
            label = name.replace("_", " ")
            text = _format(value) if value is not None else f"—  {self.reasons.get(name, '')}"
            if name == "solar_midnight":
                text += f"  (Sun at {_deg(self.lowest_elevation, 2)}, its lowest)" if value else ""
            lines.append(f"  {label:<18} {text}")
        lines.append(f"  {'moon illuminated':<18} {100.0 * self.moon_illumination:.0f} %")
        return "\n".join(lines)


def _as_date(date, zone):
    if isinstance(date, _dt.datetime):
        return date.date()
    if isinstance(date, _dt.date):
        return date
    if not isinstance(date, str):  # an instant as astropy or numpy holds it: its local date
        u1, u2 = utc_jd(date)
        if np.size(u1) != 1:
            raise EvkatError("date must be one date or time, not an array")
        seconds = (float(np.ravel(u1)[0]) - 2440587.5 + float(np.ravel(u2)[0])) * 86400.0
        return _dt.datetime.fromtimestamp(seconds, _dt.timezone.utc).astimezone(zone).date()
    try:
        return _dt.date.fromisoformat(str(date).strip())
    except ValueError:
        raise EvkatError(f"date {date!r} is not a date: use YYYY-MM-DD, e.g. 2024-06-21") from None


def _site(latitude_or_site, longitude, height_m, tz):
    # With a Site or an EarthLocation, the default height 0 is not a second height.
    if longitude is None and np.ndim(height_m) == 0 and height_m == 0.0:
        height_m = None
    return as_site(latitude_or_site, longitude, height_m, tz)


class _Window:
    """Fast evaluation of the Sun's and Moon's topocentric places over one noon-to-noon window,
    in days τ since the window start (TT)."""

    def __init__(self, site, start_utc, end_utc):
        tt1, tt2, ut1_1, ut1_2 = tt_ut1(*utc_jd([start_utc, end_utc]))
        self.tt0 = (tt1[0] - _NODE) + tt2[0]  # days since _NODE
        self.length = float((tt1[1] - tt1[0]) + (tt2[1] - tt2[0]))
        # UT1 − TT drifts by ~1 ms a day: linear across the window is exact enough.
        d = (ut1_1 - tt1) + (ut1_2 - tt2)
        self.dut0, self.dut_rate = float(d[0]), float((d[1] - d[0]) / self.length)
        self.site = site
        tt_a, tt_b = _NODE + self.tt0 - 0.1, _NODE + self.tt0 + self.length + 0.1
        self.sun = NodeSeries(sun_cirs, tt_a, tt_b, SUN_NODE_DAYS)  # the Sun's places' own spacing
        self._moon = None
        self._range = (tt_a, tt_b)

    @property
    def moon(self):
        if self._moon is None:
            self._moon = NodeSeries(moon_cirs, *self._range, _MOON_NODE_DAYS)
        return self._moon

    def tt(self, tau):
        return _NODE + (self.tt0 + np.asarray(tau, float))

    def _ut1(self, tau):
        tau = np.asarray(tau, float)
        return np.full(tau.shape, _NODE), self.tt0 + tau + self.dut0 + self.dut_rate * tau

    def topo(self, series, tau):
        tau = np.atleast_1d(np.asarray(tau, float))
        cirs = series(self.tt(tau))
        u1, u2 = self._ut1(tau)
        s = self.site
        return topocentric(cirs, u1, u2, s.latitude, s.longitude, s.height_m), cirs

    def sun_elevation(self, tau):
        return self.topo(self.sun, tau)[0][0]

    def sun_hour_angle(self, tau):
        return self.topo(self.sun, tau)[0][2]

    def moon_height_above_horizon(self, tau):
        """Topocentric altitude of the Moon's centre minus that at rise/set (degrees)."""
        (elev, _, _), cirs = self.topo(self.moon, tau)
        dist = np.sqrt(np.sum(cirs * cirs, axis=-1))  # geocentric: the semidiameter to 0.02′
        sd = np.arcsin(_MOON_RADIUS_AU / dist) / _RAD
        return elev + _REFRACTION_DEG + sd

    def to_datetime(self, taus, zone):
        """TT offsets (days) → aware datetimes in ``zone``."""
        taus = np.asarray(taus, float)
        if taus.size == 0:
            return []
        return [d.astimezone(zone) for d in
                tt_to_utc_datetimes(np.full(taus.size, _NODE), self.tt0 + taus)]


_NODE = 2451545.0


def night(latitude_or_site, longitude=None, date=None, height_m=0.0, tz=None) -> Night:
    """The events of the night that begins on the evening of ``date`` at a site.

    Parameters
    ----------
    latitude_or_site : a :class:`evkat.astro.sites.Site`, or the latitude in degrees.
    longitude : degrees east (when a latitude is given).
    date : ``datetime.date``, 'YYYY-MM-DD', or None for tonight by the clock (the night whose
        darkness has not ended yet: :func:`tonight`); an instant (astropy ``Time``, numpy
        ``datetime64``) means its date in the site's zone.
    height_m : metres (when a latitude is given).
    tz : IANA zone name; default the site's (or the one found from the coordinates).

    Returns a :class:`Night`; see the module docstring for conventions and accuracy.
    """
    site = _site(latitude_or_site, longitude, height_m, tz)
    if date is None:
        return tonight(site)
    return _night_of(site, _as_date(date, site.zone))


def _night_of(site, day) -> Night:
    w, t_start, t_end = _noon_to_noon(site, day)
    times, reasons = {}, {}
    lowest = _sun_events(w, t_start, t_end, times, reasons)
    _solar_midnight(w, t_start, t_end, times, reasons)
    _moon_events(w, t_start, t_end, times, reasons)
    t_ref = times.get("solar_midnight", 0.5 * (t_start + t_end))
    zone = site.zone
    names = list(times)
    stamps = dict(zip(names, w.to_datetime([times[k] for k in names], zone)))
    return Night(
        site=site, date=day,
        **{name: stamps.get(name) for name in EVENT_NAMES},
        lowest_elevation=lowest,
        moon_illumination=_moon_illumination(w, t_ref),
        reasons=reasons,
        window=tuple(w.to_datetime([t_start, t_end], zone)),
    )


def _noon_to_noon(site, day):
    """The night's window: a :class:`_Window` and the Sun's upper transits (solar noons) on
    ``day`` and the next day, in its days."""
    # From solar noon to solar noon, so every dusk of the night comes after the start and every
    # dawn before the end, however far the zone's clock is from solar time. Mean solar noon at
    # the site's longitude first: the one nearest the zone's clock noon (Kiritimati keeps
    # UTC+14 at 157° W).
    zone = site.zone
    clock_noon = _dt.datetime.combine(day, _dt.time(12, 0), tzinfo=zone)
    mean_noon = (_dt.datetime.combine(day, _dt.time(12, 0), tzinfo=_dt.timezone.utc)
                 - _dt.timedelta(hours=site.longitude / 15.0))
    mean_noon += _dt.timedelta(days=round((clock_noon - mean_noon) / _dt.timedelta(days=1)))
    margin = _dt.timedelta(hours=2)
    w = _Window(site, mean_noon - margin, mean_noon + _dt.timedelta(days=1) + margin)
    transits = np.array([2.0 / 24.0, 1.0 + 2.0 / 24.0])
    for _ in range(2):  # Newton on the hour angle (≈ 360° a day): 16 min → < 1 s → ms
        transits = transits - w.sun_hour_angle(transits) / 360.0
    return w, float(transits[0]), float(transits[1])


def _sun_events(w, t_start, t_end, times, reasons) -> float:
    """The Sun's level events into ``times`` (or their reasons); returns the lowest elevation.

    The evening events are the first crossing downwards, the morning ones the last upwards."""
    t, y = profile(w.sun_elevation, t_start, t_end, _STEP_DAYS)
    lowest, highest = float(y.min()), float(y.max())
    found = crossings(w.sun_elevation, t, y, [e.level for e in SUN_EVENTS])
    for event, (when, rising) in zip(SUN_EVENTS, found):
        picked = when[rising] if event.direction == "up" else when[~rising]
        if picked.size:
            times[event.name] = float(picked[-1] if event.direction == "up" else picked[0])
        else:
            reasons[event.name] = _why_not(event, lowest, highest)
    return lowest


def _why_not(event, lowest, highest) -> str:
    """Why the Sun event ``event`` does not happen in a night whose Sun spans lowest…highest."""
    low, high, level = _deg(lowest), _deg(highest), _deg(event.level, 0)
    if lowest > event.level:
        return (f"the Sun does not set (lowest {low})" if event.kind is None
                else f"no {event.kind} night (lowest {low})")
    if highest < event.level:
        return (f"the Sun does not rise (highest {high})" if event.kind is None
                else f"the Sun stays below {level} (highest {high})")
    verb = "go below" if event.direction == "down" else "rise above"
    return (f"the Sun does not {verb} {level} between noon and noon "
            f"(it is {'below' if event.direction == 'down' else 'above'} it at noon)")


def _solar_midnight(w, t_start, t_end, times, reasons) -> None:
    """The Sun's lower transit: sin(hour angle) falls through zero at 180°."""
    def sin_hour_angle(tau):
        return np.sin(w.sun_hour_angle(tau) * _RAD)

    t, y = profile(sin_hour_angle, t_start, t_end, _STEP_DAYS)
    ((when, rising),) = crossings(sin_hour_angle, t, y, [0.0])
    if (~rising).any():
        times["solar_midnight"] = float(when[~rising][0])
    else:
        reasons["solar_midnight"] = "no lower transit of the Sun between noon and noon"


def _moon_events(w, t_start, t_end, times, reasons) -> None:
    """Moonrise and moonset: the first crossing of the Moon's rise/set altitude each way."""
    t, y = profile(w.moon_height_above_horizon, t_start, t_end, _STEP_DAYS)
    ((when, rising),) = crossings(w.moon_height_above_horizon, t, y, [0.0])
    for event in (events.BY_NAME["moonrise"], events.BY_NAME["moonset"]):
        picked = when[rising] if event.direction == "up" else when[~rising]
        if picked.size:
            times[event.name] = float(picked[0])
        elif y.min() > 0.0:
            reasons[event.name] = "the Moon is up from noon to noon"
        elif y.max() < 0.0:
            reasons[event.name] = "the Moon is down from noon to noon"
        else:
            verb = "rise" if event.direction == "up" else "set"
            reasons[event.name] = f"the Moon does not {verb} between noon and noon"


def _moon_illumination(w, t_ref) -> float:
    """The Moon's illuminated fraction at ``t_ref``: (1 + cos i)/2, i the phase angle."""
    moon_v = w.moon(w.tt([t_ref]))[0]
    sun_v = w.sun(w.tt([t_ref]))[0]
    return float(illuminated_fraction(phase_angle(moon_v, sun_v)))


def darkness_end(n: Night) -> _dt.datetime:
    """When the darkness of night ``n`` ends: the morning crossing of the deepest level the Sun
    reaches that night (astronomical dawn; nautical, civil dawn or sunrise where the Sun does
    not get that low), or the window's end (the next solar noon) when the Sun crosses none of
    the levels (polar day, polar night, a Sun that stays between two levels)."""
    for event in reversed(events.DUSKS):  # deepest first
        dawn = getattr(n, events.dawn_of(event).name)
        if dawn is not None:
            return dawn
    return n.window[1]


def tonight(site: Site, now: _dt.datetime | None = None) -> Night:
    """The night "tonight" means at ``now`` (an aware datetime; default the clock): the
    earliest night, from the one that began the evening before the local date of ``now``,
    whose darkness (:func:`darkness_end`) has not ended: the night in progress, otherwise the
    coming one.

    At Calar Alto at 06:30 CET on 15 December 2026 it is still astronomically dark (until
    06:43): the night of the 14th. At 07:00 it is the night of the 15th.
    """
    now = now or _dt.datetime.now(_dt.timezone.utc)
    if now.tzinfo is None:
        raise EvkatError("now must be a time-zone aware datetime")
    today = now.astimezone(site.zone).date()
    # Usually the night of yesterday's evening or of today's. Where the zone's clock is far
    # from solar time (UTC kept at 179° E) today's night can be over by the local evening:
    # then the next one.
    for days in (-1, 0, 1):
        n = _night_of(site, today + _dt.timedelta(days=days))
        if now < darkness_end(n):
            return n
    return n
