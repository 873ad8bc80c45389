"""The night service: a site, a moment (or a date) and an atmosphere in, the night out.

Every face asks here: ``evkat tonight``, ``plot``, ``timelapse``, ``sun`` and ``render``, the
web API and, through ``evkat tonight``, the report. So the CLI, the report and the web cannot
disagree about which night "tonight" is, when its events fall or how dark its zenith gets.

>>> from evkat.astro.sites import get_site
>>> sky_tonight = night_sky(get_site("calar alto"), date="2026-12-14")   # doctest: +SKIP
>>> print(sky_tonight)                                                   # doctest: +SKIP

:class:`NightSky` holds the night's parts by name: ``events`` (the ephemeris's
:class:`~evkat.astro.ephemeris.Night`), ``air`` (the :class:`~evkat.night.twilight.AirSettings`
it is modelled with), ``darkness`` (the site's darkness, :class:`Darkness`), ``curve`` (the
:class:`~evkat.night.curve.ZenithCurve`: the whole sky, Sun, Moon, natural glow and
artificial light) and ``dark_windows`` (dark time: the Sun below −18° and the Moon down). A
new part (the objects up tonight) is one more field, computed in :func:`night_sky` and named in
``as_dict``.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np

from .. import sky
from ..astro import ephemeris
from ..errors import EvkatError
from ..limits import LIMITS, PREDICTION_MODEL, default_model
from . import twilight
from .curve import COMPONENTS, ZenithCurve

#: How each sky model is named where a night is shown (``evkat tonight``, the report).
MODEL_TEXT = {"paper": "paper (the paper's Appendix exactly)",
              "measured": "measured (the paper's with corrections fitted on measured skies)"}
#: A darkest-zenith span this long or longer is written with its dates: its clock times alone
#: could repeat ("from 00:01 to 00:02").
_LONG_SPAN = _dt.timedelta(hours=24)


def atmosphere(mars: bool = False, albedo=None, model: str | None = None):
    """The model's atmosphere: the Earth's (or Mars's, Section 5), with the aerosol
    single-scatter albedo ``albedo`` (a number in (0, 1], or a name in ``sky.ALBEDOS``: rural,
    urban, maritime, default; None keeps the atmosphere's own). ``model``: the sky model it is
    for (None: :func:`evkat.limits.default_model`); Mars takes the paper's only (the measured
    mode's corrections are fitted on the Earth's skies), an EvkatError naming ``model`` otherwise."""
    if model is None:
        model = default_model(mars)
    if mars and sky.check_model(model) != "paper":
        raise EvkatError(f"model {model!r} is fitted on the Earth's skies; allowed on Mars: "
                         "'paper' (the paper's Section 5)", parameter="model")
    base = sky.MARS if mars else sky.EARTH
    if albedo is None:
        return base
    limit = LIMITS["albedo"]
    if isinstance(albedo, str):
        name = albedo.strip().lower()
        if name in sky.ALBEDOS:
            return base.with_albedo(sky.ALBEDOS[name])
        try:
            albedo = float(name)
        except ValueError:
            raise EvkatError(f"albedo {name!r} is not allowed; allowed: {limit.allowed()} or "
                             + ", ".join(sky.ALBEDOS), parameter="albedo") from None
    albedo = limit.check("albedo", albedo)
    return base.with_albedo(albedo)


@dataclass(frozen=True)
class SunNow:
    """The Sun at one moment and place: geometric and refracted elevation, azimuth (degrees,
    from north through east), true ecliptic longitude Ω, the ozone (DU) the ``model`` takes by
    default there and then (:func:`evkat.night.twilight.default_ozone`), and that model."""

    time: _dt.datetime
    elevation: float
    apparent_elevation: float
    azimuth: float
    ecliptic_longitude: float
    ozone_du: float
    model: str = PREDICTION_MODEL


def sun_now(site, when: _dt.datetime, model: str = PREDICTION_MODEL) -> SunNow:
    """Where the Sun is at ``when`` (aware) seen from ``site``, and the ozone of ``model``."""
    from ..astro.position import ecliptic_longitude, refraction, standard_pressure, sun_position

    geo = sun_position(when, site.latitude, site.longitude, site.height_m)
    elevation = float(geo.elevation)
    return SunNow(
        time=when, elevation=elevation,
        apparent_elevation=elevation + float(refraction(elevation,
                                                        standard_pressure(site.height_m))),
        azimuth=float(geo.azimuth) % 360.0, ecliptic_longitude=float(ecliptic_longitude(when)),
        ozone_du=twilight.default_ozone(site, when, model), model=model)


@dataclass(frozen=True)
class Darkest:
    """When the zenith is darkest: from ``start`` to ``end`` (aware, local), at ``mag``
    mag/arcsec²; ``all_night`` when that is the whole curve (the polar night's flat floor)."""

    start: _dt.datetime
    end: _dt.datetime
    mag: float
    all_night: bool

    def span(self) -> str:
        """'from 22:01 to 05:59' (to the nearest minute), 'all night', or with the dates when
        the span is a day or longer."""
        if self.all_night:
            return "all night"
        fmt = "%a %d %b %H:%M" if self.end - self.start >= _LONG_SPAN else "%H:%M"
        return f"from {nearest_minute(self.start):{fmt}} to {nearest_minute(self.end):{fmt}}"

    def as_dict(self) -> dict:
        return {"mag_arcsec2": round(self.mag, 2),
                "from": self.start.isoformat(timespec="seconds"),
                "until": self.end.isoformat(timespec="seconds"),
                "all_night": self.all_night}


def darkest_zenith(curve) -> Darkest:
    """The darkest span of a :class:`~evkat.night.curve.ZenithCurve`."""
    a, b, m = curve.darkest()
    return Darkest(a, b, m, all_night=a == curve.local[0] and b == curve.local[-1])


def nearest_minute(t: _dt.datetime) -> _dt.datetime:
    """``t`` rounded to the nearest minute (07:18:50 → 07:19), in its own zone. Rounded in
    UTC, so a time beside a daylight-saving change keeps its true offset."""
    utc = t.astimezone(_dt.timezone.utc) + _dt.timedelta(seconds=30)
    return utc.replace(second=0, microsecond=0).astimezone(t.tzinfo)


@dataclass(frozen=True)
class Darkness:
    """The site's darkness a night is modelled with: ``sqm`` (the darkest moonless zenith,
    mag/arcsec²; None: no artificial light), and where it came from: ``source`` "given" (an
    SQM reading), "Bortle N" (a class), "site" (the site's own value: the user's config or the
    built-in list) or "none"."""

    sqm: float | None
    source: str

    def as_dict(self) -> dict:
        return {"sqm": self.sqm, "source": self.source}

    def __str__(self) -> str:
        if self.sqm is None:
            return "not given (no artificial light)"
        return f"SQM {self.sqm:.2f} mag/arcsec² ({self.source})"


def darkness(site, *, sqm=None, bortle=None) -> Darkness:
    """The site's darkness: ``sqm`` or ``bortle`` when given (one of them), else the site's own
    (:attr:`evkat.astro.sites.Site.sqm` / ``bortle``, from the config or the built-in list),
    else none. Raises EvkatError for a bad value."""
    from ..sky.floor import site_sqm

    if sqm is not None or bortle is not None:
        value = site_sqm(sqm, bortle)
        return Darkness(value, "given" if sqm is not None else f"Bortle {int(bortle)}")
    own = site_sqm(getattr(site, "sqm", None), getattr(site, "bortle", None))
    if own is None:
        return Darkness(None, "none")
    b = getattr(site, "bortle", None)
    return Darkness(own, "site" if b is None else f"site, Bortle {int(b)}")


def iso_windows(windows) -> list[dict]:
    """Dark windows as JSON: [{"start": ISO 8601, "end": ISO 8601}, …] in time order."""
    return [{"start": a.isoformat(timespec="seconds"), "end": b.isoformat(timespec="seconds")}
            for a, b in windows]


@dataclass(frozen=True)
class NightSky:
    """One night at one site: its events, the air and the site's darkness it is modelled
    with, its zenith curve (the whole sky by component) and its dark time."""

    events: object  # evkat.astro.ephemeris.Night
    air: twilight.AirSettings
    curve: ZenithCurve
    darkness: Darkness = Darkness(None, "none")
    seen: object = None  # evkat.night.visibility.Visibility: what the eye sees, when

    @property
    def dark_windows(self) -> list[tuple[_dt.datetime, _dt.datetime]]:
        """Dark time: (start, end) local times with the Sun below −18° and the Moon's upper
        limb below the horizon, in time order (:meth:`ZenithCurve.dark_windows`)."""
        return self.curve.dark_windows()

    @property
    def site(self):
        return self.events.site

    @property
    def date(self) -> _dt.date:
        return self.events.date

    @property
    def darkest(self) -> Darkest:
        return darkest_zenith(self.curve)

    def darkest_components(self) -> dict:
        """The zenith's components at the darkest moment, mag/arcsec² (None for a component
        that is zero): {'sun', 'moon', 'natural', 'artificial', 'total'}."""
        c = self.curve
        i = int(np.nanargmax(c.mag))
        out = {}
        for name in COMPONENTS + ("total",):
            value = float(c.luminance[i] if name == "total" else c.components[name][i])
            out[name] = round(float(sky.luminance_to_mag(value)), 3) if value > 0 else None
        return out

    @property
    def model(self) -> str:
        """The sky model the night is computed with ("paper" or "measured")."""
        return self.curve.model

    def as_dict(self) -> dict:
        """The JSON form (what ``evkat tonight --json`` prints): the events
        (:meth:`~evkat.astro.ephemeris.Night.as_dict`), ``model`` (the sky model), ``atmosphere``,
        ``site_darkness``, ``darkest_zenith`` (with ``components_mag_arcsec2``, the zenith's
        parts then), ``dark_windows`` ([{"start", "end"}] ISO 8601, in time order) and
        ``visibility``."""
        out = {**self.events.as_dict(), "model": self.model, "atmosphere": self.air.as_dict(),
               "site_darkness": self.darkness.as_dict(),
               "darkest_zenith": {**self.darkest.as_dict(),
                                  "components_mag_arcsec2": self.darkest_components()},
               "dark_windows": iso_windows(self.dark_windows)}
        if self.seen is not None:
            out["visibility"] = self.seen.as_dict()
        return out

    def __str__(self) -> str:
        a, d = self.air, self.darkest
        windows = self.dark_windows
        dark = (", ".join(f"{nearest_minute(s):%H:%M}–{nearest_minute(e):%H:%M}"
                          for s, e in windows) if windows
                else "none (the Moon is up, or the Sun never 18° down)")
        return "\n".join([
            str(self.events),
            f"  {'sky model':<18} {MODEL_TEXT[self.model]}",
            f"  {'turbidity':<18} {a.turbidity:.3g} ({a.turbidity_source}; visibility "
            f"{a.visibility_km:.0f} km)",
            f"  {'ozone':<18} {a.ozone_du:.0f} DU ({a.ozone_source})",
            f"  {'site darkness':<18} {self.darkness}",
            f"  {'dark time':<18} {dark}",
            f"  {'darkest zenith':<18} {d.mag:.1f} mag/arcsec² {d.span()}"]
            + ([] if self.seen is None else self.seen.lines()))


def events(site, *, date=None, now: _dt.datetime | None = None):
    """The night's events: of the night beginning on the evening of ``date``, or without a
    date the night "tonight" means at ``now`` (default the clock): the one whose darkness has
    not ended (:func:`evkat.astro.ephemeris.tonight`)."""
    if date is not None:
        return ephemeris.night(site, date=date)
    return ephemeris.tonight(site, now)


def night_sky(site, *, date=None, now: _dt.datetime | None = None, night=None,
              turbidity: float | None = None, visibility_km: float | None = None,
              ozone_du: float | None = None, altitude_km: float | None = None,
              atmosphere=sky.EARTH, step: _dt.timedelta = twilight.DEFAULT_STEP,
              sqm: float | None = None, bortle: int | None = None,
              model: str = sky.PREDICTION_MODEL) -> NightSky:
    """The night at ``site``: of ``date``, or "tonight" at ``now`` (see :func:`events`), or of
    the already computed events ``night``.

    The atmosphere: ``turbidity`` (default 3) or ``visibility_km``, ``ozone_du`` (default the
    paper's estimate for the latitude and the season at solar midnight), ``altitude_km``
    (default the site's height); see :func:`evkat.night.twilight.air_settings`. The site's
    darkness: ``sqm`` or ``bortle``, else the site's own (:func:`darkness`). The zenith
    curve is sampled every ``step`` from an hour before sunset to an hour after sunrise.
    ``model``: the sky model, "paper" or "measured" (default the predictions',
    :data:`evkat.sky.measured.PREDICTION_MODEL`; the ozone's default source follows it).
    """
    sky.check_model(model)
    dark = darkness(site if night is None else night.site, sqm=sqm, bortle=bortle)
    if night is None:
        night = events(site, date=date, now=now)
    when = night.solar_midnight or night.window[0] + (night.window[1] - night.window[0]) / 2
    air = twilight.air_settings(site, when, turbidity=turbidity, visibility_km=visibility_km,
                                ozone_du=ozone_du, altitude_km=altitude_km, model=model)
    curve = twilight.zenith_curve(site, night=night, step=step, turbidity=air.turbidity,
                                  ozone_du=air.ozone_du, altitude_km=air.altitude_km,
                                  atmosphere=atmosphere, sqm=dark.sqm, model=model)
    seen = None
    if atmosphere is sky.EARTH and (night.sunset or night.window) and (night.sunrise or night.window):
        from . import visibility

        try:
            seen = visibility.visibility(night, turbidity=air.turbidity, ozone_du=air.ozone_du,
                                         altitude_km=air.altitude_km, sqm=dark.sqm, model=model)
        except EvkatError:  # no sunset-to-sunrise span (polar day): nothing to see
            seen = None
    return NightSky(night, air, curve, dark, seen)
