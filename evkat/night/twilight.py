"""Zenith sky brightness over a night: the ephemeris's Sun and Moon joined to the sky model.

The question this module answers is "how dark does the zenith get tonight, and when?". It
samples the night and asks :func:`evkat.night.prediction.zenith_prediction` (the one function
for every zenith brightness) for the whole sky at each sample: sunlight, moonlight, the natural
night glow and the site's artificial light, each a named component, and keeps them with the
Sun's and the Moon's elevations, so that a plot, a CSV or a test can read the same numbers.

>>> from evkat.astro.sites import default_site
>>> curve = zenith_curve(default_site(), "2026-03-20")        # doctest: +SKIP
>>> curve.darkest()                                           # doctest: +SKIP

Sun elevations are geometric (airless), which is what the sky model takes (Section 3.13: θs is
the astronomical zenith angle; the model applies refraction itself) and what the twilight
definitions use (civil, nautical, astronomical: the Sun's centre 6°, 12°, 18° below the
astronomical horizon).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np

from .. import sky
from ..errors import EvkatError
from ..limits import PREDICTION_MODEL
from .curve import COMPONENTS, ZenithCurve

#: Time step of the curve. One minute: the Sun's elevation changes by at most 0.25° a minute, so
#: the curve through twilight (a factor 10 in luminance every ~3°) is smooth on any plot.
DEFAULT_STEP = _dt.timedelta(minutes=1)
#: How much of the day the curve shows either side of sunset and sunrise.
DAYLIGHT_MARGIN = _dt.timedelta(hours=1)
def sample_times(start: _dt.datetime, end: _dt.datetime, step: _dt.timedelta = DEFAULT_STEP):
    """UTC times from ``start`` to ``end`` (aware datetimes) every ``step``, both ends included,
    as numpy datetime64[ns]."""
    if start.tzinfo is None or end.tzinfo is None:
        raise EvkatError("start and end must be time-zone aware datetimes")
    if step <= _dt.timedelta(0):
        raise EvkatError(f"step = {step} is not positive; allowed: a positive time step")
    a = np.datetime64(start.astimezone(_dt.timezone.utc).replace(tzinfo=None), "ns")
    b = np.datetime64(end.astimezone(_dt.timezone.utc).replace(tzinfo=None), "ns")
    dt = np.timedelta64(int(step.total_seconds() * 1e9), "ns")
    n = int((b - a) // dt)
    times = a + dt * np.arange(n + 1)
    return times if times[-1] == b else np.append(times, b)


def night_window(night) -> tuple[_dt.datetime, _dt.datetime]:
    """The span a night's curve covers: an hour of daylight either side of sunset and sunrise,
    or, without a sunset or sunrise (polar day or night), 12 hours either side of solar
    midnight; widened to whole minutes."""
    utc = _dt.timezone.utc
    tz = night.solar_midnight.tzinfo
    mid = night.solar_midnight.astimezone(utc)
    half = _dt.timedelta(hours=12)
    # In UTC: arithmetic on aware datetimes of one zone follows the wall clock.
    start = night.sunset.astimezone(utc) - DAYLIGHT_MARGIN if night.sunset else mid - half
    end = night.sunrise.astimezone(utc) + DAYLIGHT_MARGIN if night.sunrise else mid + half
    # Whole minutes, so the samples (and the CSV's rows) fall on the clock's minutes.
    minute = _dt.timedelta(minutes=1)
    start = start.replace(second=0, microsecond=0)
    if end.second or end.microsecond:
        end = end.replace(second=0, microsecond=0) + minute
    return start.astimezone(tz), end.astimezone(tz)


def sun_at(site, time_utc):
    """The Sun's geometric position (:class:`evkat.astro.position.SunPosition`) at ``site`` for
    numpy datetime64 UTC times (or aware datetimes), in one vectorized ephemeris call."""
    from ..astro.position import sun_position

    return sun_position(time_utc, site.latitude, site.longitude, site.height_m)


def to_local(time_utc, tz) -> tuple:
    """numpy datetime64 UTC times as aware datetimes in ``tz``."""
    secs = time_utc.astype("datetime64[us]").astype(np.int64) / 1e6
    return tuple(_dt.datetime.fromtimestamp(s, _dt.timezone.utc).astimezone(tz) for s in secs)


def default_ozone(site, when: _dt.datetime, model: str = PREDICTION_MODEL) -> float:
    """The ozone column (DU) for the site's latitude at the season of ``when`` from the
    ``model``'s source (:data:`evkat.sky.measured.OZONE_SOURCE`): the paper's estimate
    (Section 4) for "paper", the SBUV climatology for "measured"."""
    from ..astro.position import ecliptic_longitude, ozone_du
    from ..sky.measured import OZONE_SOURCE, check_model

    check_model(model)
    return float(ozone_du(site.latitude, ecliptic_longitude(when), source=OZONE_SOURCE[model]))


#: How each ozone source is named where the atmosphere is shown (the report, ``tonight``).
OZONE_SOURCE_TEXT = {"paper": "estimated from latitude and season",
                     "sbuv": "SBUV climatology for latitude and month"}


@dataclass(frozen=True)
class AirSettings:
    """The atmosphere a night is modelled with, and where each number came from."""

    turbidity: float
    ozone_du: float
    altitude_km: float
    visibility_km: float  # meteorological range matching the turbidity (Section 3.11)
    ozone_source: str  # "given", or the default's source (OZONE_SOURCE_TEXT)
    turbidity_source: str  # "given", "default" or "from visibility ... km"

    def as_dict(self) -> dict:
        return {
            "turbidity": round(self.turbidity, 4), "turbidity_source": self.turbidity_source,
            "visibility_km": round(self.visibility_km, 2),
            "ozone_du": round(self.ozone_du, 3), "ozone_source": self.ozone_source,
            "altitude_km": round(self.altitude_km, 4),
        }


def air_settings(site, when: _dt.datetime, *, turbidity: float | None = None,
                 visibility_km: float | None = None, ozone_du: float | None = None,
                 altitude_km: float | None = None, model: str = PREDICTION_MODEL) -> AirSettings:
    """Resolve the night's atmosphere: turbidity (default 3, or from a visibility in km,
    Section 3.11), ozone (default the ``model``'s source for the site's latitude and the season
    at ``when``, :func:`default_ozone`: the paper's estimate, Section 4, or the SBUV
    climatology) and the observer's altitude (default the site's height).

    Raises EvkatError naming the parameter when a value is out of range.
    """
    from ..sky.measured import check_model

    check_model(model)
    if turbidity is not None and visibility_km is not None:
        raise EvkatError(f"visibility_km {visibility_km:g} and turbidity {turbidity:g} exclude "
                         "each other; allowed: one of them", parameter="visibility_km")
    if visibility_km is not None:
        T = float(sky.turbidity_from_range(visibility_km))
        t_source = f"from visibility {visibility_km:g} km"
    else:
        T = 3.0 if turbidity is None else float(turbidity)
        t_source = "default" if turbidity is None else "given"
    rng = float(sky.meteorological_range(T))
    if ozone_du is None:
        from ..sky.measured import OZONE_SOURCE

        du = default_ozone(site, when, model)
        o_source = OZONE_SOURCE_TEXT[OZONE_SOURCE[model]]
    else:
        du, o_source = float(ozone_du), "given"
    H = max(site.height_m, 0.0) / 1000.0 if altitude_km is None else float(altitude_km)
    # Let the model check the ranges (EvkatErrors naming the parameter).
    sky.scene_terms(90.0, altitude_km=H, turbidity=T, ozone_du=du)
    return AirSettings(T, du, H, rng, o_source, t_source)


def zenith_curve(site, date=None, *, night=None, step: _dt.timedelta = DEFAULT_STEP,
                 turbidity: float = 3.0, ozone_du: float | None = None,
                 altitude_km: float | None = None, atmosphere=sky.EARTH, sqm=None,
                 bortle=None, moon_model: str = "paper",
                 model: str = PREDICTION_MODEL) -> ZenithCurve:
    """The whole sky's zenith brightness (Sun, Moon, natural glow, artificial light) over the
    night that starts on the evening of ``date`` at ``site``.

    Parameters
    ----------
    site : evkat.astro.sites.Site, or an astropy EarthLocation
        Where: latitude, longitude (degrees), height (m) and time zone.
    date : datetime.date or str (YYYY-MM-DD), optional
        The night that starts that evening, in the site's local time; default tonight.
    night : evkat.astro.ephemeris.Night, optional
        The night's events if already computed (saves computing them again).
    step : datetime.timedelta
        Sample spacing (default 1 minute).
    turbidity : float
        Ineichen–Linke turbidity T ≥ 1 (Section 3.11).
    ozone_du : float, optional
        Ozone column in Dobson units; default the ``model``'s source for the latitude and the
        season at solar midnight (:func:`default_ozone`).
    altitude_km : float, optional
        Observer altitude for the model, km; default the site's height.
    sqm, bortle : the site's darkness (:func:`evkat.sky.floor.site_sqm`); neither: none (the
        caller decides whether the site's own value applies: :func:`evkat.night.service.night_sky`).
    moon_model : "paper" or "ks" (:func:`evkat.night.prediction.zenith_prediction`).
    model : the sky model, "paper" or "measured" (default the predictions',
        :data:`evkat.sky.measured.PREDICTION_MODEL`).

    Returns
    -------
    ZenithCurve
    """
    from ..astro.ephemeris import night as night_of
    from ..astro.sites import as_site
    from ..sky.floor import site_sqm
    from .prediction import zenith_prediction

    site = as_site(site)
    sqm = site_sqm(sqm, bortle)  # checked before anything is computed
    if night is None:
        night = night_of(site, date=date)
    start, end = night_window(night)
    times = sample_times(start, end, step)
    if ozone_du is None:
        ozone_du = default_ozone(site, night.solar_midnight, model)
    if altitude_km is None:
        altitude_km = max(site.height_m, 0.0) / 1000.0
    p = zenith_prediction(times, site.latitude, site.longitude, site.height_m, sqm=sqm,
                          turbidity=turbidity, ozone_du=ozone_du, altitude_km=altitude_km,
                          moon_model=moon_model, atmosphere=atmosphere, model=model)
    parts = {name: np.asarray(p.components()[name], dtype=float) for name in COMPONENTS}
    return ZenithCurve(
        site=site, date=night.date, time_utc=times,
        local=to_local(times, start.tzinfo), sun_elevation=p.sun_elevation,
        sun_azimuth=np.asarray(p.sun_azimuth, dtype=float), luminance=np.asarray(p.total, float),
        turbidity=float(turbidity), ozone_du=float(ozone_du), altitude_km=float(altitude_km),
        night=night, moon_elevation=p.moon_elevation, moon_semidiameter=p.moon_semidiameter,
        components=parts, sqm=sqm, model=model,
    )
