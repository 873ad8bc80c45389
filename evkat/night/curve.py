"""The night's zenith curve as data: :class:`ZenithCurve` (the samples, their components, the
Sun's and the Moon's elevations) and what is read from it (the darkest span, the Sun's
crossings, the sky states, dark time, the CSV).

:mod:`evkat.night.twilight` computes it; this module holds no sky model, so that a curve can
be read, drawn or unpickled without numba (the report's figure is drawn in a second process:
:mod:`evkat.night.figure_process`).
"""

from __future__ import annotations

import csv
import datetime as _dt
from dataclasses import dataclass, field

import numpy as np

from ..astro.events import SKY_STATES
from ..errors import EvkatError
from ..limits import PREDICTION_MODEL
from ..sky.measurements import TABLE1
from ..sky.photometry import luminance_to_mag, mag_to_luminance

#: The zenith's named components (:class:`evkat.night.prediction.ZenithPrediction`), in the
#: order the CSV, the JSON and the plot give them.
COMPONENTS = ("sun", "moon", "natural", "artificial")


@dataclass(frozen=True)
class Crossing:
    """A time at which the Sun's elevation passes through ``elevation`` (degrees)."""

    elevation: float
    time: _dt.datetime  # aware, in the curve's zone
    rising: bool

    @property
    def sun_zenith(self) -> float:
        return 90.0 - self.elevation

    def __repr__(self) -> str:
        way = "rising" if self.rising else "setting"
        return (f"<Crossing Sun {self.elevation:+.1f}° {way} "
                f"{self.time:%Y-%m-%d %H:%M:%S %Z}>")


@dataclass(frozen=True)
class ZenithCurve:
    """The zenith sky brightness sampled over one night at one site.

    Arrays share one length: ``time_utc`` (numpy datetime64[ns], UTC), ``sun_elevation`` and
    ``sun_azimuth`` (degrees, geometric; azimuth from north through east), ``luminance`` (the
    total zenith luminance, cd/m², photometric) and ``mag`` (the same as a surface brightness,
    mag/arcsec²). ``components`` holds the total's parts in cd/m² by name (``sun``, ``moon``,
    ``natural``, ``artificial``; :data:`COMPONENTS`), ``moon_elevation`` and
    ``moon_semidiameter`` the Moon's centre (degrees, geometric). ``sqm`` is the site darkness
    the artificial light was made from (mag/arcsec², None: none). ``local`` holds the times as
    aware datetimes in the site's zone. ``model`` is the sky model it was computed with
    ("paper" or "measured", :mod:`evkat.sky.measured`).
    """

    site: object
    date: _dt.date
    time_utc: np.ndarray
    local: tuple
    sun_elevation: np.ndarray
    sun_azimuth: np.ndarray
    luminance: np.ndarray
    turbidity: float
    ozone_du: float
    altitude_km: float
    night: object = field(default=None, repr=False)
    moon_elevation: np.ndarray | None = field(default=None, repr=False)
    moon_semidiameter: np.ndarray | None = field(default=None, repr=False)
    components: dict | None = field(default=None, repr=False)
    sqm: float | None = None
    model: str = PREDICTION_MODEL

    @property
    def mag(self) -> np.ndarray:
        """Zenith surface brightness, mag/arcsec² (L = 108000·10^(−0.4·m) cd/m²)."""
        return luminance_to_mag(self.luminance)

    @property
    def tz(self):
        return self.local[0].tzinfo

    def __len__(self) -> int:
        return len(self.time_utc)

    def __repr__(self) -> str:
        m = self.mag
        a, b, dark = self.darkest()
        return (f"<ZenithCurve {getattr(self.site, 'name', self.site)} night of {self.date}: "
                f"{len(self)} samples {self.local[0]:%H:%M}–{self.local[-1]:%H:%M}, "
                f"zenith {np.nanmin(m):.1f}–{dark:.1f} mag/arcsec² "
                f"(darkest {a:%H:%M}–{b:%H:%M}), "
                f"T={self.turbidity:g}, ozone={self.ozone_du:.0f} DU>")

    def darkest(self, within: float = 0.05) -> tuple[_dt.datetime, _dt.datetime, float]:
        """When the zenith is darkest: (first, last local time within ``within`` mag/arcsec² of
        the darkest, the darkest brightness in mag/arcsec²).

        A span, not a moment: once the Sun is ~18° down and the Moon has set the zenith is flat
        (the night floor), so the single darkest sample would be arbitrary. One unbroken span:
        the longest run of samples within ``within`` of the darkest, so a Moon up in the middle
        of the night is never inside it (of two equal runs, the first).
        """
        m = self.mag
        near = np.concatenate([[False], m >= np.nanmax(m) - within, [False]])
        edges = np.flatnonzero(near[1:] != near[:-1])  # starts and ends (exclusive) of the runs
        starts, ends = edges[0::2], edges[1::2]
        k = int(np.argmax(ends - starts))
        return self.local[starts[k]], self.local[ends[k] - 1], float(np.nanmax(m))

    def crossings(self, elevation: float) -> list[Crossing]:
        """Times at which the Sun's elevation passes ``elevation`` degrees, in time order.

        Linear interpolation between samples: with 1-minute samples the Sun's elevation curve
        is straight to better than 0.001°, so the time is good to about a second.
        """
        return _crossings(self.time_utc, self.sun_elevation, elevation, self.tz)

    def table1_markers(self) -> list[tuple[Crossing, float]]:
        """Table 1's measured zenith brightness placed at the night's times: a list of
        (crossing, luminance cd/m²) for each θs the Sun reaches, evening and morning."""
        out = []
        for zenith, mag in TABLE1:
            for c in self.crossings(90.0 - zenith):
                out.append((c, float(mag_to_luminance(mag))))
        return sorted(out, key=lambda item: item[0].time)

    def states(self) -> list[tuple[str, _dt.datetime, _dt.datetime]]:
        """The sky states (day, civil/nautical/astronomical twilight, night) as contiguous
        (name, start, end) spans covering the curve, boundaries at the interpolated crossings."""
        return _states(self)

    def dark_windows(self) -> list[tuple[_dt.datetime, _dt.datetime]]:
        """Dark time: the spans with the Sun below −18° and the Moon's upper limb below the
        horizon (:func:`evkat.astro.moon.dark_windows`), as (start, end) local times in time
        order; [] when there is none."""
        from ..astro.moon import dark_windows

        if self.moon_elevation is None:
            raise EvkatError("this curve has no Moon: dark windows need its elevation")
        return dark_windows(self.local, self.sun_elevation, self.moon_elevation,
                            self.moon_semidiameter)

    def write_csv(self, path) -> None:
        """Write the samples as CSV: UTC time, local time, Sun elevation and azimuth, the Moon's
        elevation, the zenith luminance by component (cd/m²: sun, moon, natural, artificial),
        the total and its surface brightness."""
        from .. import files

        parts = self.components or {}
        names = [n for n in COMPONENTS if n in parts]
        # A curve made without the Moon (a test's, a study's) has no Moon column.
        moon = [] if self.moon_elevation is None else [self.moon_elevation]
        with files.atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["time_utc", "time_local", "sun_elevation_deg", "sun_azimuth_deg"]
                       + ["moon_elevation_deg"] * len(moon) + [f"{n}_cd_m2" for n in names]
                       + ["zenith_luminance_cd_m2", "zenith_mag_arcsec2"])
            utc = np.datetime_as_string(self.time_utc, unit="s")
            cols = [parts[n] for n in names]
            for i, (u, loc, el, az, lum, mag) in enumerate(zip(
                    utc, self.local, self.sun_elevation, self.sun_azimuth, self.luminance,
                    self.mag)):
                # Enough digits that the luminance can be recomputed from the elevation.
                w.writerow([u + "Z", loc.isoformat(timespec="seconds"), f"{el:.6f}", f"{az:.6f}"]
                           + [f"{m[i]:.6f}" for m in moon] + [f"{c[i]:.8g}" for c in cols]
                           + [f"{lum:.8g}", f"{mag:.5f}"])


# --------------------------------------------------------------------------------------------


def _crossings(time_utc, elevation, level, tz) -> list[Crossing]:
    e = np.asarray(elevation, dtype=float) - level
    s = np.signbit(e)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    t = time_utc.astype("datetime64[ns]").astype(np.int64).astype(float)
    out = []
    for i in idx:
        frac = e[i] / (e[i] - e[i + 1])
        ns = t[i] + frac * (t[i + 1] - t[i])
        when = _dt.datetime.fromtimestamp(ns / 1e9, _dt.timezone.utc).astimezone(tz)
        out.append(Crossing(float(level), when, rising=bool(e[i + 1] > e[i])))
    return out


def state_of(elevation) -> np.ndarray:
    """Index into :data:`SKY_STATES` of the sky state for each Sun elevation (degrees)."""
    el = np.asarray(elevation, dtype=float)
    bounds = np.array([low for _, low in SKY_STATES[:-1]])
    # Count the state boundaries at or above the elevation.
    return np.sum(el[..., None] < bounds, axis=-1)


def _states(curve: ZenithCurve):
    which = state_of(curve.sun_elevation)
    change = np.nonzero(which[1:] != which[:-1])[0]
    spans, start = [], curve.local[0]
    for i in change:
        a, b = int(which[i]), int(which[i + 1])
        # The boundary between two neighbouring states is the lower bound of the brighter.
        level = SKY_STATES[min(a, b)][1]
        sub = _crossings(curve.time_utc[i:i + 2], curve.sun_elevation[i:i + 2], level, curve.tz)
        end = sub[0].time if sub else curve.local[i + 1]
        spans.append((SKY_STATES[a][0], start, end))
        start = end
    spans.append((SKY_STATES[int(which[-1])][0], start, curve.local[-1]))
    return spans
