"""The Sun from time and place: elevation, azimuth, ecliptic longitude, and the ozone estimate.

The sky model (:mod:`evkat.sky`) takes *astronomical* (airless) angles and applies its own
refraction (paper, footnote 2 and Section 3.8), so :func:`sun_position` returns the geometric
topocentric elevation by default; ``apparent=True`` adds atmospheric refraction as NREL's SPA
does.

How it is computed (and why it is fast): the Sun's apparent geocentric place (IAU 2000B
precession-nutation, within 3 mas of the IAU 2006/2000A that astropy's own
``get_body('sun')`` → ``AltAz`` uses, at a twelfth of the cost; annual aberration; ERFA's
``epv00`` Earth ephemeris, as astropy) varies slowly, so it is evaluated with ERFA only at nodes
two days apart and interpolated (4-point Lagrange, error 0.01″, 3·10⁻⁶°). The fast parts —
Earth rotation angle from UT1, hour angle, parallax and the rotation into the local horizon of
the WGS84 observer — are numpy over every time. UTC → TT uses ERFA's leap seconds, UT1 − UTC
the IERS table astropy-iers-data installs (:func:`ut1_minus_utc`); astropy itself is not
imported unless a ``Time`` is passed. The result agrees with astropy's full ``AltAz``
transform (pressure 0) to 0.0002° (0.0005° worst, before 1960); left out are polar motion and
diurnal aberration (each ≤ 0.3″). See docs/position.md.
"""

from __future__ import annotations

import datetime as _dt
import functools
import sys
from dataclasses import dataclass

import erfa
import numpy as np

from . import offline
from .events import SUNSET_ELEVATION
from ..errors import EvkatError, check_range
from .sites import check_latitude, place

_RAD = np.pi / 180.0
_AU_M = erfa.DAU  # astronomical unit, metres
_C_AU_DAY = erfa.DC  # speed of light, AU per day

#: Node spacing (days) for the slowly varying apparent place of the Sun (the cubic's error,
#: measured at 200 000 random dates of 1900–2099: 0.011″ in direction and 0.016″ in ecliptic
#: longitude; 0.0007″ and 0.001″ at 1 day, for twice the nodes and their Earth ephemeris).
SUN_NODE_DAYS = 2.0
_NODE_EPOCH = 2451545.0  # J2000, an exact origin for the node grid


# ---------------------------------------------------------------------------------------------
# Inputs: every time Evkat takes becomes two-part UTC Julian dates here, and only here


def erfa_checked(name, *args):
    """ERFA routine ``name`` (its :mod:`erfa.ufunc`), its status checked here. Every ERFA call
    of Evkat that returns a status goes through this.

    Status +1 is ERFA's "dubious year" (before 1960, when UTC did not exist, or years past
    its leap-second table) and, for ``epv00``, "outside 1900–2100" at the nodes a day beyond
    Evkat's span: expected for the years Evkat accepts (:func:`check_epoch` bounds them), so
    not a warning. pyerfa's own wrappers would send it through the process-wide
    :mod:`warnings` filters, which a library should leave to its user. Negative statuses
    (an impossible date) are an :class:`EvkatError`.
    """
    *out, status = getattr(erfa.ufunc, name)(*args)
    if np.any(np.asarray(status) < 0):
        raise EvkatError(f"a date is not acceptable to ERFA's {name}: allowed 1900-01-01 … "
                         "2099-12-31")
    return out[0] if len(out) == 1 else tuple(out)


def _naive_error(value):
    return EvkatError(
        f"time {value!s} has no time zone: give one, e.g. '2024-06-21T22:00+02:00' or "
        "'2024-06-21T20:00Z', or an aware datetime"
    )


def _posix_seconds(value):
    """An aware datetime or ISO 8601 string with a zone → POSIX seconds (UTC)."""
    if type(value) is _dt.datetime and value.tzinfo is not None:  # the common case, fast
        if value.utcoffset() is not None:
            return value.timestamp()
    if isinstance(value, str):
        text = value.strip()
        try:
            parsed = _dt.datetime.fromisoformat(text.replace("z", "Z"))
        except ValueError:
            raise EvkatError(
                f"time {value!r} is not an ISO 8601 time: use e.g. 2024-06-21T22:00+02:00"
            ) from None
        value = parsed
    if isinstance(value, _dt.datetime):
        if value.tzinfo is None or value.utcoffset() is None:
            raise _naive_error(value)
        return value.timestamp()
    if isinstance(value, _dt.date):
        raise EvkatError(f"time {value!s} is a date: give a time with a zone, e.g. {value}T22:00Z")
    if isinstance(value, np.datetime64):
        return _posix_seconds_of_datetime64(value)
    raise EvkatError(
        f"time {value!r} is not understood: give an astropy Time, an aware datetime, an "
        "ISO 8601 string with a zone, numpy datetime64 (UTC) or a time-zone aware pandas "
        "DatetimeIndex"
    )


def _posix_seconds_of_datetime64(value):
    (d,) = _datetime64_values(np.asarray([value]))
    return float(d.astype("datetime64[us]").astype(np.int64)) / 1e6


def _is_astropy_time(value):
    mod = sys.modules.get("astropy.time")  # no Time object can exist before astropy.time loads
    return mod is not None and isinstance(value, mod.Time)


def _pandas_utc(time):
    """numpy datetime64 (UTC) of a pandas DatetimeIndex, datetime Series or DatetimeArray,
    or None for anything else. Duck-typed: Evkat does not import pandas."""
    values = getattr(time, "dt", time)  # a Series' datetime accessor, else the object
    if isinstance(time, _dt.datetime) or not hasattr(values, "tz_convert"):
        return None
    if getattr(values, "tz", None) is None:
        raise EvkatError(
            "times have no time zone (a naive pandas DatetimeIndex): localize them, e.g. "
            "index.tz_localize('UTC'), or pass numpy datetime64 values, which are UTC")
    return np.asarray(values.tz_convert(None))  # converted to UTC, the zone dropped


def _datetime64_values(values):
    """datetime64 values checked for NaT (which has no instant)."""
    bad = np.isnat(values)
    if np.any(bad):
        where = int(np.flatnonzero(bad.ravel())[0])
        raise EvkatError(f"time at index {where} is missing (NaT): give every time")
    return values


def utc_jd(time):
    """Two-part UTC Julian dates ``(utc1, utc2)`` (float arrays shaped like ``time``).

    ``time`` is one of

    - an astropy ``Time`` (any scale);
    - numpy ``datetime64`` values, taken as UTC (numpy's datetimes have no zone; any unit,
      nanoseconds kept);
    - a time-zone aware pandas ``DatetimeIndex``, datetime ``Series`` or ``DatetimeArray``
      (a naive one is refused, as a naive datetime is: the instant it means is ambiguous);
    - an aware :class:`datetime.datetime`, an ISO 8601 string with a UTC offset or ``Z``, or
      a sequence/array of those (or of astropy Times).

    Arrays of datetime64 (and pandas indexes) convert without a per-element Python loop;
    strings and datetime objects are read one by one. Nothing imports astropy unless a
    ``Time`` is passed.
    """
    if _is_astropy_time(time):
        offline.configure()
        with offline.quiet():
            utc = time.utc
        return np.asarray(utc.jd1, float), np.asarray(utc.jd2, float)
    values = _pandas_utc(time)
    if values is None and not isinstance(time, (str, _dt.datetime, _dt.date)):
        values = np.asarray(time)
        if values.size == 0:
            raise EvkatError("time is empty: give at least one time")
        if values.dtype.kind != "M":
            values = None
    if values is not None:
        return _utc_jd_from_datetime64(_datetime64_values(values))
    if isinstance(time, (str, _dt.datetime, _dt.date)):
        shape, items = (), [time]
    else:
        arr = np.asarray(time, dtype=object)
        shape, items = arr.shape, list(arr.ravel())
        mod = sys.modules.get("astropy.time")
        if mod is not None and any(isinstance(v, mod.Time) for v in items):
            from astropy.time import Time

            offline.configure()
            with offline.quiet():
                t = Time(items).utc
            return (np.asarray(t.jd1, float).reshape(shape),
                    np.asarray(t.jd2, float).reshape(shape))
    seconds = np.array([_posix_seconds(v) for v in items])
    d = np.round(seconds * 1e6).astype(np.int64).view("datetime64[us]")
    return tuple(x.reshape(shape) for x in _utc_jd_from_datetime64(d))


_UNIX_EPOCH_JD = 2440587.5  # 1970-01-01T00:00 UTC
_NS_PER_DAY = 86_400_000_000_000


def _leap_days():
    """Days (since 1970-01-01) at whose end TAI − UTC changes: from ERFA's leap-second table,
    the day before each of its dates (read each call: astropy may extend the table)."""
    table = erfa.leap_seconds.get()
    months = (table["year"].astype(np.int64) - 1970) * 12 + table["month"] - 1
    return months.astype("datetime64[M]").astype("datetime64[D]").astype(np.int64) - 1


def _utc_jd_from_datetime64(d):
    """Two-part UTC Julian dates of UTC datetime64 values (any unit), vectorized.

    The day and the time of day are split in integers (the time of day in nanoseconds, below
    2⁴⁷, exact in a double): the day's Julian date is an exact half-integer and the fraction
    ``ns / 86 400 × 10⁹`` is rounded once (10⁻¹⁶ day, 10 ps). This is ERFA's ``dtf2d``
    convention, which on a day that ends with a leap second divides by that day's length
    (86 401 s); those few days go through ``dtf2d`` itself. (datetime64, like POSIX time,
    cannot name 23:59:60.)
    """
    shape = np.shape(d)
    day = np.atleast_1d(d).astype("datetime64[D]")
    ns = (np.atleast_1d(d) - day).astype("timedelta64[ns]").astype(np.int64)
    days = day.astype(np.int64)
    u1 = days + _UNIX_EPOCH_JD
    u2 = ns / _NS_PER_DAY
    leap = np.isin(days, _leap_days())
    if np.any(leap):
        u1[leap], u2[leap] = _dtf2d(day[leap], ns[leap])
    return u1.reshape(shape), u2.reshape(shape)


def _dtf2d(day, ns):
    """ERFA's ``dtf2d`` ("UTC") of datetime64[D] days and nanoseconds into them."""
    month = day.astype("datetime64[M]")
    year = month.astype("datetime64[Y]")
    sec = ns // 1_000_000_000
    return erfa_checked(
        "dtf2d", "UTC", year.astype(np.int64) + 1970, month.astype(np.int64) % 12 + 1,
        (day - month).astype(np.int64) + 1, sec // 3600, (sec // 60) % 60,
        (sec % 60) + (ns % 1_000_000_000) * 1e-9)


# ---------------------------------------------------------------------------------------------
# Earth orientation, offline: UT1 − UTC from the IERS table that astropy-iers-data installs


@functools.lru_cache(maxsize=1)
def _eop_table():
    """(MJD, UT1 − UTC in seconds) from IERS Bulletin A ``finals2000A.all``, the file astropy's
    ``IERS_Auto`` reads offline (Bulletin B values where present, else A; predictions included).

    Read directly with numpy (fixed columns, ~10 ms) instead of through astropy's table
    reader, which costs about a second at start-up. (astropy further substitutes the EOP C04
    series for the B values; the two differ by under 5 ms of UT1, 0.00002° of hour angle.)
    """
    from astropy_iers_data import IERS_A_FILE

    raw = np.fromfile(IERS_A_FILE, dtype=np.uint8)
    width = int(np.argmax(raw == 10)) + 1  # fixed-width lines: 187 characters + newline
    rows = raw[: raw.size // width * width].reshape(-1, width)

    def column(a, b):  # 1-based inclusive columns of ReadMe.finals2000A
        text = np.char.strip(rows[:, a - 1:b].copy().view(f"S{b - a + 1}").ravel())
        out = np.full(text.shape, np.nan)
        ok = text != b""
        out[ok] = text[ok].astype(float)
        return out

    mjd = column(8, 15)
    ut1_a = column(59, 68)
    ut1_b = column(155, 165)
    ut1_utc = np.where(np.isfinite(ut1_b), ut1_b, ut1_a)
    ok = np.isfinite(mjd) & np.isfinite(ut1_utc)
    return mjd[ok], ut1_utc[ok]


def ut1_minus_utc(u1, u2):
    """UT1 − UTC (seconds) at two-part UTC Julian dates, from the bundled IERS table.

    Linear interpolation between the daily values with the leap-second jumps removed, as
    astropy does. Outside the table (before 1973, or past its year of predictions) the edge
    value is held, as astropy does with ``iers_degraded_accuracy = 'ignore'``; since
    |UT1 − UTC| < 0.9 s always, the Sun's hour angle is then uncertain by at most 0.004°.
    """
    mjd_t, dut_t = _eop_table()
    mjd = (np.asarray(u1, float) - 2400000.5) + np.asarray(u2, float)
    i = np.searchsorted(mjd_t, mjd, side="right")
    i1 = np.clip(i, 1, mjd_t.size - 1)
    i0 = i1 - 1
    step = dut_t[i1] - dut_t[i0]
    step = step - np.round(step)  # a leap second between the two days
    val = dut_t[i0] + (mjd - mjd_t[i0]) / (mjd_t[i1] - mjd_t[i0]) * step
    return np.where(i == 0, dut_t[0], np.where(i == mjd_t.size, dut_t[-1], val))


#: The supported dates, 1900-01-01 … 2099-12-31: the span of ERFA's Earth ephemeris (epv00).
#: Every date and time a user gives must fall on them (:func:`check_date`, one rule for the
#: command line and the web).
FIRST_DATE, LAST_DATE = _dt.date(1900, 1, 1), _dt.date(2099, 12, 31)
#: Computations may reach this many days beyond, so that the nights of the first and last
#: dates compute everywhere (the night of 2099-12-31 ends on 2100-01-01; at 180° E a night's
#: window starts the day before in UTC). The series drift imperceptibly over two days.
MARGIN_DAYS = 2.0
#: The span computations accept, TT Julian dates.
JD_RANGE = (2415020.5 - MARGIN_DAYS, 2488069.5 + MARGIN_DAYS)
_SUPPORTED = "allowed 1900-01-01 … 2099-12-31 (the span of ERFA's Earth ephemeris)"


def check_date(day: _dt.date, name: str = "date") -> _dt.date:
    """``day`` if it is a supported date (see :data:`FIRST_DATE`), else EvkatError naming
    ``name``."""
    if not FIRST_DATE <= day <= LAST_DATE:
        raise EvkatError(f"{name} {day.isoformat()} is outside the supported years: {_SUPPORTED}",
                         parameter=name)
    return day


def check_epoch(tt1, tt2=0.0):
    """Raise EvkatError for TT Julian dates outside 1900–2099 and the margin (see
    :data:`JD_RANGE`)."""
    jd = np.asarray(tt1, float) + np.asarray(tt2, float)
    bad = ~((jd >= JD_RANGE[0]) & (jd < JD_RANGE[1]))
    if np.any(bad):
        first = float(np.ravel(jd[bad] if jd.ndim else jd)[0])
        y, m, d, _ = erfa_checked("d2dtf", "TT", 0, first, 0.0)
        raise EvkatError(f"time {int(y):04d}-{int(m):02d}-{int(d):02d} is outside the supported "
                         f"years: {_SUPPORTED}")


def tt_ut1(u1, u2):
    """(tt1, tt2, ut1_1, ut1_2): TT and UT1 two-part Julian dates from UTC ones (ERFA)."""
    u1 = np.asarray(u1, float)
    u2 = np.asarray(u2, float)
    tt1, tt2 = erfa.taitt(*erfa_checked("utctai", u1, u2))
    check_epoch(tt1, tt2)
    b1, b2 = erfa_checked("utcut1", u1, u2, ut1_minus_utc(u1, u2))
    return tt1, tt2, b1, b2


def tt_to_utc_datetimes(tt1, tt2):
    """TT two-part Julian dates → aware UTC datetimes (microseconds; a leap second reads :59.999999)."""
    u1, u2 = erfa_checked("taiutc", *erfa.tttai(np.atleast_1d(tt1), np.atleast_1d(tt2)))
    y, mo, d, hmsf = erfa_checked("d2dtf", "UTC", 6, u1, u2)
    out = []
    for i in range(len(y)):
        h, mi, sec, frac = (int(v) for v in hmsf[i])
        if sec >= 60:
            sec, frac = 59, 999999
        out.append(_dt.datetime(int(y[i]), int(mo[i]), int(d[i]), h, mi, sec, frac,
                                tzinfo=_dt.timezone.utc))
    return out


# ---------------------------------------------------------------------------------------------
# The slowly varying part: apparent geocentric places at nodes


def celestial_to_intermediate(tt1, tt2):
    """The GCRS → CIRS rotation matrices (n, 3, 3) at TT dates: ERFA's ``c2i00b`` (IAU 2000
    precession with the frame bias, the 77-term IAU 2000B nutation). :func:`_sun_nodes`, which
    needs the nutation and the precession-nutation matrix too, builds the same matrix from
    ``erfa.nut00b`` and ``erfa.pn00`` (what ``c2i00b`` does inside; tests/test_position.py).

    Why 2000B and not 2006/2000A (``c2i06a``): it is a twelfth of the cost (4 µs against
    51 µs a date), and the two matrices differ by at most 3.1 mas over 1900–2099 (1.3 mas
    within 1950–2050; measured at 20 000 random dates): nothing beside the 1″ the Sun's and
    the Moon's places are good to (tests/test_position.py, tests/test_moon.py). The Sun's and
    the Moon's places (:mod:`evkat.astro.moon`) go through this one matrix.
    """
    return erfa.c2i00b(tt1, tt2)


def _sun_nodes(tt1, tt2):
    """The Sun at TT dates, (n, 6): its apparent geocentric CIRS position (AU, columns 0–2,
    :func:`sun_cirs`) and its geometric direction in the true ecliptic and equinox of date
    (columns 3–5, whose longitude is :func:`ecliptic_longitude`'s Ω): one Earth ephemeris and
    one nutation a date for both."""
    pvh, pvb = erfa_checked("epv00", tt1, tt2)
    p = -pvh["p"]
    dist = np.sqrt(np.sum(p * p, axis=-1))
    v = pvb["v"] / _C_AU_DAY
    bm1 = np.sqrt(1.0 - np.sum(v * v, axis=-1))
    proper = erfa.ab(p / dist[:, None], v, dist, bm1)
    dpsi, deps = erfa.nut00b(tt1, tt2)
    epsa, *_, rbpn = erfa.pn00(tt1, tt2, dpsi, deps)
    rc2i = erfa.c2ibpn(tt1, tt2, rbpn)
    cirs = np.einsum("nij,nj->ni", rc2i, proper) * dist[:, None]
    # True equator and equinox of date, then about the equinox by the true obliquity.
    q = np.einsum("nij,nj->ni", rbpn, p / dist[:, None])
    eps = epsa + deps
    ce, se = np.cos(eps), np.sin(eps)
    ecl = np.stack([q[:, 0], ce * q[:, 1] + se * q[:, 2], -se * q[:, 1] + ce * q[:, 2]], axis=-1)
    return np.concatenate([cirs, ecl], axis=-1)


def sun_cirs(tt1, tt2):
    """The Sun's apparent geocentric position in CIRS (AU, shape (n, 3)) at TT dates.

    Geometric vector from ERFA's ``epv00`` (the Earth's heliocentric position, reversed; the
    Sun's 8-minute light time moves it by < 0.01″), annual aberration (``erfa.ab``, the
    Earth's barycentric velocity), then GCRS → CIRS (:func:`celestial_to_intermediate`).
    TDB−TT (< 2 ms) is neglected.
    """
    return _sun_nodes(tt1, tt2)[:, :3]


def sun_track(tt1, tt2):
    """The Sun's apparent geocentric CIRS position (AU, (n, 3)) and true ecliptic longitude
    of date (degrees 0…360, (n,)) at TT dates, both interpolated from one set of nodes
    :data:`SUN_NODE_DAYS` apart (:func:`interpolate_nodes`)."""
    v = interpolate_nodes(_sun_nodes, tt1, tt2, SUN_NODE_DAYS)
    return v[:, :3], np.mod(np.arctan2(v[:, 4], v[:, 3]) / _RAD, 360.0)


def lagrange_weights(u):
    """The 4-point Lagrange weights (..., 4) for nodes k−1, k, k+1, k+2 of a uniform grid at
    offsets ``u`` from node k in units of the spacing (exact for cubics)."""
    return np.stack(lagrange_terms(np.asarray(u, float)), axis=-1)


def lagrange_terms(u):
    """:func:`lagrange_weights` as a tuple of four, for a float ``u`` as for an array (one
    point in floats costs a fifth of the stacked array's numpy)."""
    um2, um1, up1 = u - 2.0, u - 1.0, u + 1.0
    a, b = u * um1, up1 * um2
    return -a * um2 / 6.0, b * um1 / 2.0, -b * u / 2.0, a * up1 / 6.0


def _lagrange4(values, idx, u):
    """Cubic (4-point Lagrange) interpolation on a uniform grid.

    ``values[idx + j - 1]`` for j = 0…3 are the nodes k−1 … k+2 around each point, ``u`` its
    offset from node k in units of the spacing (0 ≤ u < 1).
    """
    w = lagrange_weights(u)[:, :, None]
    return sum(w[:, j] * values[idx + j - 1] for j in range(4))


def interpolate_nodes(func, tt1, tt2, spacing_days):
    """Evaluate a smooth vector function of TT ``func(tt1, tt2) -> (n, 3)`` at many dates.

    ``func`` runs at nodes on a uniform grid (``spacing_days`` apart, the grid anchored at
    J2000) and the result is interpolated with 4-point Lagrange polynomials. When the dates are
    too sparse for nodes to save work (fewer dates than needed nodes), ``func`` runs at the
    dates themselves. Returns an array of shape (len(tt1), 3).
    """
    tt1 = np.ravel(tt1)
    tt2 = np.ravel(tt2)
    x = ((tt1 - _NODE_EPOCH) + tt2) / spacing_days
    k = np.floor(x).astype(np.int64)
    cells = np.unique(k)
    needed = np.unique((cells[:, None] + np.arange(-1, 3)).ravel())
    if needed.size >= tt1.size:
        return func(tt1, tt2)
    values = func(np.full(needed.size, _NODE_EPOCH), needed * spacing_days)
    return _lagrange4(values, np.searchsorted(needed, k), x - k)


class NodeSeries:
    """A smooth vector function of TT, tabulated once over an interval and interpolated.

    For repeated evaluations in one window (a night's root finding): ``func(tt1, tt2) -> (n, 3)``
    runs at nodes ``spacing_days`` apart covering ``[tt_start, tt_end]`` (TT Julian dates);
    calling the series with TT dates inside that interval interpolates (4-point Lagrange).
    """

    def __init__(self, func, tt_start, tt_end, spacing_days):
        self.spacing = float(spacing_days)
        self.k0 = int(np.floor((tt_start - _NODE_EPOCH) / self.spacing)) - 1
        k1 = int(np.floor((tt_end - _NODE_EPOCH) / self.spacing)) + 2
        ks = np.arange(self.k0, k1 + 1)
        self.values = func(np.full(ks.size, _NODE_EPOCH), ks * self.spacing)

    def __call__(self, tt):
        x = (np.ravel(tt) - _NODE_EPOCH) / self.spacing
        k = np.floor(x).astype(np.int64)
        idx = np.clip(k - self.k0, 1, self.values.shape[0] - 3)
        return _lagrange4(self.values, idx, x - (idx + self.k0))


# ---------------------------------------------------------------------------------------------
# The fast part: Earth rotation, parallax, local horizon


def topocentric(cirs_au, ut1_1, ut1_2, latitude, longitude, height_m):
    """Topocentric (elevation, azimuth, hour angle) in degrees of geocentric CIRS vectors.

    ``cirs_au`` (..., 3) are apparent geocentric positions in CIRS (AU); the observer is at
    geodetic ``latitude``/``longitude`` (degrees, WGS84) and ``height_m``. The Earth rotation
    angle comes from UT1 (``erfa.era00``); polar motion (≤ 0.3″) is neglected. Parallax is the
    vector difference with the observer's geocentric position. Azimuth is from north through
    east, 0…360°; the hour angle is west-positive, −180…180°.
    """
    era = erfa.era00(ut1_1, ut1_2)
    lat = latitude * _RAD
    lon = longitude * _RAD
    xyz = erfa.gd2gc(1, lon, lat, height_m) / _AU_M
    rho = np.hypot(xyz[..., 0], xyz[..., 1])
    theta = era + lon
    c, s = np.cos(theta), np.sin(theta)
    x, y, z = cirs_au[..., 0], cirs_au[..., 1], cirs_au[..., 2]
    # Frame of the observer's meridian: x toward the meridian on the equator, y toward east.
    xm = x * c + y * s - rho
    ym = -x * s + y * c
    zm = z - xyz[..., 2]
    sl, cl = np.sin(lat), np.cos(lat)
    up = xm * cl + zm * sl
    north = -xm * sl + zm * cl
    elevation = np.arctan2(up, np.hypot(north, ym)) / _RAD
    azimuth = np.mod(np.arctan2(ym, north) / _RAD, 360.0)
    hour_angle = -np.arctan2(-x * s + y * c, x * c + y * s) / _RAD
    return elevation, azimuth, hour_angle


def refraction(elevation, pressure_hpa=1010.0, temperature_c=10.0):
    """Atmospheric refraction (degrees) to add to a geometric elevation (degrees).

    Sæmundsson's formula scaled for pressure and temperature, as NREL's SPA applies it
    (Reda & Andreas 2004, eq. 42): R = P/1010 · 283/(273 + T) · 1.02 / (60 · tan(e + 10.3/(e + 5.11))).
    Like SPA it is applied only while the Sun's upper limb is above the horizon
    (e ≥ −50′, the sunset level of :mod:`evkat.astro.events`); below that the apparent
    elevation is the geometric one.
    """
    e = np.asarray(elevation, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (np.asarray(pressure_hpa) / 1010.0 * 283.0 / (273.0 + np.asarray(temperature_c))
             * 1.02 / (60.0 * np.tan((e + 10.3 / (e + 5.11)) * _RAD)))
    return np.where(e >= SUNSET_ELEVATION, r, 0.0)


def standard_pressure(height_m):
    """Pressure (hPa) of the ICAO standard atmosphere at ``height_m`` metres."""
    h = np.minimum(np.asarray(height_m, dtype=float), 44_000.0)
    return 1013.25 * (1.0 - 2.25577e-5 * h) ** 5.25588


# ---------------------------------------------------------------------------------------------
# Public API


class Placed:
    """What a body's position seen from a place has besides its own fields (``elevation``,
    ``azimuth``, degrees, and ``apparent``): the zenith angle the sky model takes, and the
    start of how it prints."""

    @property
    def zenith(self):
        """90° − elevation, degrees."""
        return 90.0 - self.elevation

    def _head(self, body: str) -> tuple[np.ndarray, str]:
        """(elevation as an array, "<body> elevation ±e° (kind)" for one position or
        "<body> positions ×n (kind): elevation lo…hi°" for many)."""
        kind = "apparent" if self.apparent else "geometric"
        e = np.asarray(self.elevation)
        if e.ndim == 0:
            return e, f"{body} elevation {float(e):+.4f}° ({kind})"
        return e, (f"{body} positions ×{e.size} ({kind}): elevation {np.nanmin(e):+.2f}…"
                   f"{np.nanmax(e):+.2f}°")


@dataclass(frozen=True)
class SunPosition(Placed):
    """The Sun as seen from a place: angles in degrees (arrays shaped like the inputs).

    ``elevation`` is geometric (airless) unless ``apparent`` is True; ``azimuth`` is from north
    through east. ``zenith`` is 90° − elevation, the angle the sky model takes.
    """

    elevation: np.ndarray
    azimuth: np.ndarray
    apparent: bool = False

    def __str__(self):
        e, head = self._head("Sun")
        a = np.asarray(self.azimuth)
        if e.ndim == 0:
            return f"{head}, azimuth {float(a):.4f}°"
        return f"{head}, azimuth {np.nanmin(a):.2f}…{np.nanmax(a):.2f}°"


def _sun_state(utc, latitude, longitude, height_m):
    """Internal: (elevation, azimuth, hour angle) geometric, degrees, broadcast shape."""
    tt1, tt2, u1, u2 = tt_ut1(*utc)
    shape = np.broadcast_shapes(np.shape(tt1), np.shape(latitude), np.shape(longitude),
                                np.shape(height_m))
    cirs = sun_track(tt1, tt2)[0].reshape(np.shape(tt1) + (3,))
    cirs = np.broadcast_to(cirs, shape + (3,))
    return topocentric(cirs, np.broadcast_to(u1, shape), np.broadcast_to(u2, shape),
                       latitude, longitude, height_m)


def refracted(elevation, height_m, pressure_hpa=None, temperature_c=10.0):
    """Apparent elevation (degrees): geometric ``elevation`` plus :func:`refraction` for the air
    at the observer, the standard atmosphere at ``height_m`` (:func:`standard_pressure`) unless
    ``pressure_hpa`` is given. The one place every body's ``apparent=True`` goes through."""
    p = (standard_pressure(height_m) if pressure_hpa is None
         else check_range("pressure", pressure_hpa, 0.0, 1100.0, "0…1100 hPa"))
    t = check_range("temperature", temperature_c, -90.0, 60.0, "−90…60 °C")
    return elevation + refraction(elevation, p, t)


def sun_position(time, latitude, longitude=None, height_m=None, *, apparent=False,
                 pressure_hpa=None, temperature_c=10.0):
    """The Sun's topocentric elevation and azimuth (degrees) at ``time`` from a place.

    Parameters
    ----------
    time : what :func:`utc_jd` takes: astropy Time, numpy datetime64 (UTC), aware pandas
        DatetimeIndex, aware datetime, ISO 8601 string with a zone, or an array of these.
    latitude, longitude : degrees (WGS84 geodetic, east positive; longitude 0…360 accepted),
        or astropy angle Quantities; or ``latitude`` alone an astropy ``EarthLocation`` or an
        :class:`evkat.astro.sites.Site` (:func:`evkat.astro.sites.place`).
    height_m : metres above the ellipsoid, −500 … 100 000 (default 0), or a length Quantity.
    apparent : add atmospheric refraction (:func:`refraction`) to the elevation. Default False:
        the geometric (airless) elevation that :mod:`evkat.sky` expects (paper, footnote 2).
    pressure_hpa, temperature_c : the air for ``apparent``; pressure defaults to the standard
        atmosphere at ``height_m``.

    All of time, latitude, longitude and height broadcast against each other. Accuracy: within
    0.001° of astropy's full ``AltAz`` transform (see the module docstring).
    """
    lat, lon, h = place(latitude, longitude, height_m)
    elevation, azimuth, _ = _sun_state(utc_jd(time), lat, lon, h)
    if apparent:
        elevation = refracted(elevation, h, pressure_hpa, temperature_c)
    return SunPosition(elevation=elevation, azimuth=azimuth, apparent=bool(apparent))


def ecliptic_longitude(time):
    """The Sun's true ecliptic longitude Ω in degrees, 0…360 (0 at the March equinox).

    Geometric geocentric longitude on the true ecliptic and equinox of date (IAU 2000
    precession and 2000B nutation, ``erfa.pn00`` with ``erfa.nut00b``, rotated by the true
    obliquity), without aberration; from the nodes the Sun's place is interpolated on
    (:func:`sun_track`). This is the Ω of the paper's ozone estimate (Section 4): 90° at the June
    solstice, 180° at the September equinox, 270° at the December solstice.
    """
    tt1, tt2 = erfa.taitt(*erfa_checked("utctai", *utc_jd(time)))
    check_epoch(tt1, tt2)
    lon = sun_track(tt1, tt2)[1]
    return lon.reshape(np.shape(tt1)) if np.ndim(tt1) else float(lon[0])


#: Where :func:`ozone_du` takes its answer from.
OZONE_SOURCES = ("paper", "sbuv")


def ozone_du(latitude, ecliptic_longitude, *, source="paper"):
    """Total ozone (Dobson units) from latitude and season.

    ``source="paper"``: the paper's empirical formula (Section 4),

    Φ ≥ 0: DU = 250 + 50·sin²(1.3·Φ)·[4 − 3·sin²(Ω/2)];
    Φ < 0: DU = 250 + 50·sin²(1.5·Φ)·[1 + 2·sin²(Ω/2)],

    with Φ the latitude and Ω the Sun's true ecliptic longitude, both in degrees
    (:func:`ecliptic_longitude`). ``source="sbuv"``: the measured climatology of NOAA SBUV v8
    monthly zonal means (:mod:`evkat.astro.ozone`), at the time of year Ω stands for
    (:func:`month_of_longitude`). Vectorized; returns a float for scalar inputs.
    """
    phi = check_latitude(latitude)
    omega = np.asarray(ecliptic_longitude, dtype=float)
    if not np.all(np.isfinite(omega)):
        raise EvkatError("ecliptic longitude must be finite (degrees, 0…360)")
    if source == "sbuv":
        from .ozone import sbuv_ozone_du

        du = np.asarray(sbuv_ozone_du(phi, month_of_longitude(omega)))
        return float(du) if du.ndim == 0 else du
    if source != "paper":
        raise EvkatError(f"ozone source {source!r} is not known: allowed {', '.join(OZONE_SOURCES)}")
    s2 = np.sin(omega * _RAD / 2.0) ** 2
    north = 250.0 + 50.0 * np.sin(1.3 * phi * _RAD) ** 2 * (4.0 - 3.0 * s2)
    south = 250.0 + 50.0 * np.sin(1.5 * phi * _RAD) ** 2 * (1.0 + 2.0 * s2)
    du = np.where(phi >= 0.0, north, south)
    return float(du) if du.ndim == 0 else du


def month_of_longitude(ecliptic_longitude):
    """The fractional calendar month (0 at 1 January 0h, 12 at the year's end) at which the Sun
    stands at true ecliptic longitude Ω (degrees), to about a day.

    Inverts the low-precision solar theory of the Astronomical Almanac (section C): the mean
    longitude L = 280.460° + 0.9856474°·d (d days from J2000.0, 1 January 12h), and
    Ω = L + 1.915°·sin g + 0.020°·sin 2g with the mean anomaly g = L − 282.94° (two fixed-point
    steps). Years differ by up to a day (the leap cycle), which a monthly table cannot see.
    """
    omega = np.asarray(ecliptic_longitude, dtype=float)
    L = omega
    for _ in range(2):
        g = (L - 282.94) * _RAD
        L = omega - 1.915 * np.sin(g) - 0.020 * np.sin(2.0 * g)
    days = np.mod((L - 280.460) / 0.9856474 + 0.5, 365.2422)
    return days / 365.2422 * 12.0
