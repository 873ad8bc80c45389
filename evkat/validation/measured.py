"""The measured-sky mode (:mod:`evkat.sky.measured`): its fit, and every figure held out.

    PYTHONPATH=. python -m evkat.validation.measured     # the comparison table, both modes

What is fitted, on what (nothing else is):

- Kider 2014 (daylight): the channel gains (R, B) as the median over every direction of the
  measured-to-model B/G and R/G (the measured L450/L550, L680/L550 divided by the solar ratio, as
  :func:`evkat.validation.comparison.chromaticity_errors`), and the shape coefficients (horizon
  a; lobe b, c) by linear least squares on ln[(L/Lz)measured/(L/Lz)model] over the distribution
  metric's directions. Held out: leave one scan out (each scan's figures from a fit on the 19
  others).
- Cork SQM nights and the paper's Table 1 (twilight): the three rates (mag per degree) of the
  measured zenith twilight (correction 3 of :mod:`evkat.sky.measured`), by least squares in
  magnitudes on the clear moonless twilight readings (Sun below
  the horizon, above −18°; each 1° bin of Sun elevation weighted as one point, each Table 1 row
  as one point), with the channel gains of the Kider fit. Held out: leave one night out (each
  night's readings from a fit without that night; its site SQM as in
  :mod:`evkat.validation.moon`, from the other nights).
- Never fitted: the Patat et al. 2006 Paranal fit, which tests the twilight (and its independence
  of altitude) held out entirely.

Both modes are run as a caller would: the paper mode at the paper's defaults (300 DU), the
measured mode with the SBUV ozone of the place and date (Cork, Kider) or the latitude's yearly
mean (Paranal, whose dates the fit does not give); T = 3 and sea level on Kider (as the rest of
the validation), the site's altitude at Cork (80 m) and Paranal (2.635 km).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from evkat.astro.ozone import sbuv_ozone_du
from evkat.sky import measured as msky
from evkat.sky import paper
from evkat.sky.photometry import luminance_to_mag
from evkat.sky.floor import artificial_glow
from evkat.validation import comparison, kider, photometry

#: The base of the fit: the mode's structural changes (floor, altitude) with no coefficient yet.
BASE = msky.MeasuredSky()
#: Paranal's latitude (ESO), degrees.
PARANAL_LATITUDE = -24.627
#: The goals of issue 13 (held out).
GOALS = {"kider_rms": 0.12, "zenith_ratio": (0.9, 1.1), "colour": 0.05, "patat_rms": 0.3,
         "cork_bin": 0.3, "worse_mag": 0.1, "worse_rms": 0.02}
#: The 1° bins of Sun elevation of the Cork goal, degrees (upper edges −4 … −17).
CORK_BINS = tuple(range(-4, -18, -1))


def month_of(date_iso, hours=12.0):
    """Fractional calendar month (0 at 1 January 0h) of a date."""
    d = _dt.date.fromisoformat(date_iso)
    start = _dt.date(d.year, 1, 1)
    days = (d - start).days + hours / 24.0
    return 12.0 * days / (365.0 + (d.year % 4 == 0))


# ---------------------------------------------------------------------------------------------
# Kider: the daylight distribution and the colour


@dataclass(frozen=True)
class KiderBase:
    """One scan's measured-mode base: per-channel luminance without coefficients, and the
    shape basis (ln m0 and the lobe's three terms, each less its zenith value)."""

    geometry: comparison.Geometry
    Y: np.ndarray  # (81, 3) cd/m²
    basis: np.ndarray  # (81, 4)
    meas_BG: np.ndarray
    meas_RG: np.ndarray


def kider_bases(geometries, astm_path):
    from evkat.validation import chromaticity

    out = []
    e = chromaticity.solar_spectrum(astm_path, np.array([450.0, 550.0, 680.0]))
    for g in geometries:
        du = float(sbuv_ozone_du(kider.LATITUDE, month_of(g.scan.date)))
        Y = msky.measured_channels(g.sun_zenith, g.view_zenith, g.delta_azimuth, ozone_du=du,
                                   params=BASE)
        c = np.cos(np.radians(g.sun_angle))
        one = np.ones_like(c)
        B = np.stack([np.log(msky.shape_factor(g.sun_zenith, g.view_zenith, c, 1.0, (0.0, 0.0, 0.0)))]
                     + [np.log(msky.shape_factor(g.sun_zenith, one * 0.0, c, 0.0, unit))
                        for unit in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))], axis=-1)
        m = np.array([np.interp([450.0, 550.0, 680.0], kider.WAVELENGTHS, row) for row in g.scan.spectral])
        out.append(KiderBase(g, Y, B, m[:, 0] / m[:, 1] / (e[0] / e[1]), m[:, 2] / m[:, 1] / (e[2] / e[1])))
    return out


def _keep(b):
    return np.arange(81) != kider.BAD_SAMPLE


def fit_kider(bases):
    """(gains, horizon, lobe) from the given scans (module docstring)."""
    bg = np.concatenate([(b.Y[:, 2] / b.Y[:, 1] / b.meas_BG)[_keep(b)] for b in bases])
    rg = np.concatenate([(b.Y[:, 0] / b.Y[:, 1] / b.meas_RG)[_keep(b)] for b in bases])
    gains = (1.0 / float(np.median(rg)), 1.0, 1.0 / float(np.median(bg)))
    X, y = [], []
    for b in bases:
        L = (b.Y * gains) @ paper.LUMA_WEIGHTS
        meas = b.geometry.scan.luminance
        res = np.log(meas / meas[kider.ZENITH_SAMPLE]) - np.log(L / L[kider.ZENITH_SAMPLE])
        X.append(b.basis[b.geometry.mask])
        y.append(res[b.geometry.mask])
    coef, *_ = np.linalg.lstsq(np.concatenate(X), np.concatenate(y), rcond=None)
    # The basis columns are ln of the factors at unit coefficient (ln m0, then the lobe's three
    # terms less their zenith values), so the coefficients are (a, b, c, d) directly.
    return gains, float(coef[0]), (float(coef[1]), float(coef[2]), float(coef[3]))


def kider_predict(b, gains, horizon, lobe):
    """Measured-mode luminance (81,) and channels (81, 3) of one scan from its base."""
    c = np.cos(np.radians(b.geometry.sun_angle))
    S = msky.shape_factor(b.geometry.sun_zenith, b.geometry.view_zenith, c, horizon, lobe)
    Y = b.Y * np.asarray(gains) * S[:, None]
    return Y @ paper.LUMA_WEIGHTS, Y


def kider_figures(bases, fits):
    """Per-scan RMS, zenith ratio, and the colour ratios (medians over all directions) for a
    list of (gains, horizon, lobe), one per scan (held out) — or one fit for all."""
    rms, zr, bg, rg = [], [], [], []
    for b, (gains, horizon, lobe) in zip(bases, fits):
        L, Y = kider_predict(b, gains, horizon, lobe)
        rms.append(float(comparison.distribution_rms(L, b.geometry)))
        zr.append(float(L[kider.ZENITH_SAMPLE] / b.geometry.scan.luminance[kider.ZENITH_SAMPLE]))
        bg.append((Y[:, 2] / Y[:, 1] / b.meas_BG)[_keep(b)])
        rg.append((Y[:, 0] / Y[:, 1] / b.meas_RG)[_keep(b)])
    return {"rms": np.array(rms), "zenith_ratio": np.array(zr),
            "BG": float(np.median(np.concatenate(bg))), "RG": float(np.median(np.concatenate(rg)))}


def leave_one_scan_out(bases):
    """One fit per scan, each on the other scans only."""
    return [fit_kider([b for j, b in enumerate(bases) if j != i]) for i in range(len(bases))]


# ---------------------------------------------------------------------------------------------
# Cork and Table 1: the twilight


@dataclass(frozen=True)
class Twilight:
    """Zenith components of the twilight fit's points (all arrays of the points)."""

    sun_zenith: np.ndarray
    sun: np.ndarray  # measured-mode scattered sunlight at the zenith, no twilight offset, cd/m²
    floor: np.ndarray  # natural + artificial, cd/m²
    measured: np.ndarray  # mag/arcsec²
    night: np.ndarray  # Cork night number, −1 for Table 1 rows
    weight: np.ndarray


def _sun_zenith_light(sun_zenith, gains, **air):
    p = BASE.replace(gains=gains, floor=True)
    Y = msky.measured_channels(sun_zenith, 0.0, 0.0, params=p, **air)
    floor = msky.natural_glow(0.0, zenith_mag=p.floor_zenith_mag,
                              altitude_km=air.get("altitude_km", 0.0))
    return Y @ paper.LUMA_WEIGHTS - floor, floor


#: Bright twilight (Sun above −7°): the SQM changes by 1–1.5 mag per 5 minutes, too fast for the
#: 45-minute quadratic of :func:`evkat.validation.moon.clear_mask`, which finds no clear reading
#: above −6°. There a reading counts as clear when the same test over 5 readings (20 min) passes
#: and a clear spell of the standard test on the same night lies within :data:`BRIGHT_NEAR_S`.
BRIGHT_ELEVATION = -7.0
BRIGHT_HALF_WINDOW = 2
BRIGHT_NEAR_S = 3600.0


def twilight_clear(r):
    """The clear readings of :class:`evkat.validation.moon.Readings` with the bright-twilight
    extension (:data:`BRIGHT_ELEVATION`): the standard clear spells, and readings with the Sun
    above −7° that pass the short test next to a standard spell of the same night."""
    from evkat.validation import moon as cork

    short = cork.clear_mask(r.seconds, r.measured, half=BRIGHT_HALF_WINDOW)
    near = np.zeros(r.seconds.size, bool)
    for k in np.unique(r.night[r.clear]):
        t = r.seconds[r.clear & (r.night == k)]
        here = np.flatnonzero(r.night == k)
        near[here] = np.min(np.abs(r.seconds[here][:, None] - t[None, :]), axis=1) <= BRIGHT_NEAR_S
    return r.clear | (short & near & (r.sun_elevation > BRIGHT_ELEVATION))


def cork_selection(r):
    """Clear (:func:`twilight_clear`) moonless twilight readings (Sun −18°…0°, Moon below −2°)
    with a held-out site SQM."""
    s = r.sun_elevation
    return (twilight_clear(r) & (s < 0.0) & (s > -18.0) & (r.moon_elevation < -2.0)
            & np.isfinite(r.held_out_sqm))


def twilight_points(r, gains):
    """The Cork readings (:func:`cork_selection`) and Table 1's rows as :class:`Twilight`."""
    from evkat.validation import moon as cork

    sel = cork_selection(r)
    ts = 90.0 - r.sun_elevation[sel]
    months = np.array([month_of(_dt.datetime.fromtimestamp(t, _dt.timezone.utc).date().isoformat())
                       for t in r.seconds[sel]])
    du = sbuv_ozone_du(cork.SITE["latitude"], months)
    sun, nat = _sun_zenith_light(ts, gains, ozone_du=du, altitude_km=cork.SITE["height_m"] / 1000.0)
    art = np.array([float(artificial_glow(0.0, min(q, 22.5))) for q in r.held_out_sqm[sel]])
    bins = np.floor(r.sun_elevation[sel])
    counts = {b: np.sum(bins == b) for b in np.unique(bins)}
    w = np.array([1.0 / counts[b] for b in bins])
    t1 = np.array(list(photometry.TABLE_1))
    sun1, nat1 = _sun_zenith_light(t1, gains)
    return Twilight(np.r_[ts, t1], np.r_[sun, sun1], np.r_[nat + art, nat1 + 0.0 * t1],
                    np.r_[r.measured[sel], list(photometry.TABLE_1.values())],
                    np.r_[r.night[sel], -np.ones(t1.size, int)], np.r_[w, np.ones(t1.size)])


def twilight_mag(points, rates, select=slice(None), knots=msky.TWILIGHT_KNOTS):
    dm = msky.twilight_offset(points.sun_zenith[select], rates, knots)
    L = points.sun[select] * 10.0 ** (-0.4 * dm) + points.floor[select]
    return luminance_to_mag(L)


def fit_twilight(points, select=None, knots=msky.TWILIGHT_KNOTS):
    """The twilight rates (mag per degree, one per range between ``knots``) by weighted least
    squares in magnitudes over the selected points."""
    sel = np.ones(points.sun.size, bool) if select is None else select
    w = np.sqrt(points.weight[sel])

    def resid(p):
        return w * (twilight_mag(points, p, sel, knots) - points.measured[sel])

    return tuple(float(v) for v in least_squares(resid, np.ones(len(knots) - 1)).x)


def leave_one_night_out(points, knots=msky.TWILIGHT_KNOTS):
    """Per Cork point: the predicted mag from a fit without its night (Table 1 rows: NaN)."""
    out = np.full(points.sun.size, np.nan)
    for k in np.unique(points.night[points.night >= 0]):
        p = fit_twilight(points, points.night != k, knots)
        sel = points.night == k
        out[sel] = twilight_mag(points, p, sel, knots)
    return out


#: The forms of the twilight curve that were tried (knots, degrees of depression).
TWILIGHT_FORMS = {"one rate": (0.0, 18.0), "6°, 12°": (0.0, 6.0, 12.0, 18.0),
                  "5°, 10° (the mode)": msky.TWILIGHT_KNOTS, "4°, 8°, 12°": (0.0, 4.0, 8.0, 12.0, 18.0)}


def twilight_forms(points, fit):
    """For each of :data:`TWILIGHT_FORMS`: (worst held-out Cork bin, Patat RMS at 2.635 km)."""
    out = {}
    is_cork = points.night >= 0
    for name, knots in TWILIGHT_FORMS.items():
        lono = leave_one_night_out(points, knots)
        bins = cork_bins(90.0 - points.sun_zenith[is_cork], (lono - points.measured)[is_cork])
        rates = fit_twilight(points, knots=knots)
        ts, pv, _ = patat(fit)
        base = fit.replace(twilight=None)
        L = msky.zenith_luminance(ts, model="measured", params=base,
                                  altitude_km=photometry.PARANAL_ALTITUDE_KM, ozone_du=paranal_ozone())
        floor = msky.natural_glow(0.0, altitude_km=photometry.PARANAL_ALTITUDE_KM)
        dm = msky.twilight_offset(ts, rates, knots)
        m = luminance_to_mag((L - floor) * 10.0 ** (-0.4 * dm) + floor)
        out[name] = (max(v[1] for v in bins.values() if v[0]), float(np.sqrt(np.mean((m - pv) ** 2))))
    return out


def cork_bins(elevation, diff):
    """{upper edge: (readings, median |diff|)} over :data:`CORK_BINS` (NaN where empty)."""
    out = {}
    for e in CORK_BINS:
        sel = (elevation <= e) & (elevation > e - 1) & np.isfinite(diff)
        out[e] = (int(sel.sum()), float(np.median(np.abs(diff[sel]))) if sel.any() else float("nan"))
    return out


#: The names of the measured mode's columns in the Cork whole-night comparison
#: (:func:`evkat.validation.moon.summary`), beside the paper mode's.
CORK_MEASURED = "measured mode"
CORK_MEASURED_SITE = "measured mode + site SQM (held out)"


def cork_whole_night(r, fit, points):
    """The measured mode at every Cork reading (:class:`evkat.validation.moon.Readings`), held
    out night by night: each night's readings from the mode with twilight rates fitted without
    that night (:func:`fit_twilight` on ``points`` less the night; the Kider coefficients of
    ``fit`` never saw Cork), alone and with the night's held-out site SQM (as the paper mode's
    column): :func:`evkat.night.prediction.zenith_prediction` with ``model="measured"`` and the
    night's coefficients (the SBUV ozone of the place and date, the site's 80 m).
    {column name: mag/arcsec² per reading}."""
    from evkat.night.prediction import zenith_prediction
    from evkat.validation import moon as cork

    times = (r.seconds * 1e9).astype("int64").astype("datetime64[ns]")
    place = (cork.SITE["latitude"], cork.SITE["longitude"], cork.SITE["height_m"])
    alone, site = np.full(r.seconds.shape, np.nan), np.full(r.seconds.shape, np.nan)
    for k in np.unique(r.night):
        sel = r.night == k
        params = fit.replace(twilight=fit_twilight(points, points.night != k))
        alone[sel] = zenith_prediction(times[sel], *place, model="measured", params=params).mag
        sqm = r.held_out_sqm[sel][0]
        if np.isfinite(sqm):
            site[sel] = zenith_prediction(times[sel], *place, model="measured", params=params,
                                          sqm=min(sqm, 22.5)).mag
    return {CORK_MEASURED: alone, CORK_MEASURED_SITE: site}


# ---------------------------------------------------------------------------------------------
# Patat (held out) and Table 1


def paranal_ozone():
    return float(np.mean(sbuv_ozone_du(PARANAL_LATITUDE, np.arange(12) + 0.5)))


def patat(params, ts=None):
    """(ζ, Patat V, measured-mode zenith mag) at Paranal's altitude and SBUV ozone."""
    ts = np.linspace(*photometry.PATAT_ZENITH, 101) if ts is None else ts
    m = luminance_to_mag(msky.zenith_luminance(
        ts, model="measured", params=params, altitude_km=photometry.PARANAL_ALTITUDE_KM,
        ozone_du=paranal_ozone()))
    return ts, photometry.patat_zenith_v(ts), m


# ---------------------------------------------------------------------------------------------
# Everything


@dataclass
class Comparison:
    """Both modes on every dataset, held out (:func:`compute`)."""

    fit: msky.MeasuredSky  # on all the data
    kider_paper: dict
    kider_measured: dict  # leave one scan out
    kider_fits: list
    cork_elevation: np.ndarray
    cork_paper: np.ndarray  # paper − measured reading, mag
    cork_paper_site: np.ndarray  # paper scattering + natural + site SQM (moon.py's model)
    cork_measured: np.ndarray  # leave one night out
    cork_nights: np.ndarray
    patat_paper: tuple
    patat_measured: tuple
    table_1_paper: np.ndarray
    table_1_measured: np.ndarray  # fitted on (not held out)
    steps: list = dataclasses.field(default_factory=list)
    forms: dict = dataclasses.field(default_factory=dict)  # twilight forms tried (twilight_forms)
    cork: object = None  # the Cork readings (moon.Readings), both modes' columns (cork_whole_night)

    def goals(self):
        """Goal → (value, met?) (module docstring; all held out)."""
        g = GOALS
        km, kp = self.kider_measured, self.kider_paper
        pm = np.sqrt(np.mean((self.patat_measured[2] - self.patat_measured[1]) ** 2))
        pp = np.sqrt(np.mean((self.patat_paper[2] - self.patat_paper[1]) ** 2))
        bins_m = cork_bins(self.cork_elevation, self.cork_measured)
        bins_p = cork_bins(self.cork_elevation, self.cork_paper)
        worst = max((v[1] for v in bins_m.values() if v[0]), default=float("nan"))
        worse = max((bins_m[e][1] - bins_p[e][1] for e in bins_m if bins_m[e][0]), default=0.0)
        rms_m, rms_p = float(np.median(km["rms"])), float(np.median(kp["rms"]))
        zr = float(np.median(km["zenith_ratio"]))
        return {
            "Kider RMS median ≤ 12 %": (rms_m, rms_m <= g["kider_rms"]),
            "Kider zenith ratio median 0.9–1.1": (zr, g["zenith_ratio"][0] <= zr <= g["zenith_ratio"][1]),
            "Kider B/G within 5 %": (km["BG"], abs(km["BG"] - 1.0) <= g["colour"]),
            "Kider R/G within 5 %": (km["RG"], abs(km["RG"] - 1.0) <= g["colour"]),
            "Patat 2.635 km RMS ≤ 0.3 mag": (float(pm), pm <= g["patat_rms"]),
            "Cork every 1° bin −4°…−18° median |Δ| ≤ 0.3 mag": (
                worst, all(v[0] and v[1] <= g["cork_bin"] for v in bins_m.values())),
            "never > 0.1 mag worse than paper on a Cork bin (worst excess, mag)": (worse, worse <= g["worse_mag"]),
            "never > 0.1 mag worse than paper at Paranal (RMS excess, mag)": (float(pm - pp), pm - pp <= g["worse_mag"]),
            "never > 2 % RMS worse than paper on Kider (excess, %)": (
                100 * (rms_m - rms_p), rms_m - rms_p <= g["worse_rms"]),
        }


def compute(kider_data=None, cork_folder=None, *, forms=False, readings=None):
    """Fit on all the data, then every figure held out (a few seconds); ``forms``: also the
    twilight forms tried (:func:`twilight_forms`, a few seconds more). ``readings``: the Cork
    readings already computed (:func:`evkat.validation.moon.compute`), which gain the measured
    mode's columns (:func:`cork_whole_night`) in place."""
    from evkat.validation import moon as cork

    csv = kider.find_csv(kider_data)
    astm = csv.parent.parent / "bruneton-inputs" / "astm-g173.txt"
    geometries = [comparison.geometry(s) for s in kider.load_scans(csv)]
    bases = kider_bases(geometries, astm)
    gains, horizon, lobe = fit_kider(bases)
    loso = leave_one_scan_out(bases)
    km = kider_figures(bases, loso)
    kp = comparison.evaluate("Evkat", geometries, comparison.DEFAULT_TURBIDITY)
    Yp = [paper.channel_luminance(g.sun_zenith, g.view_zenith, g.delta_azimuth,
                                  turbidity=comparison.DEFAULT_TURBIDITY) for g in geometries]
    ratio = lambda i, j, meas: float(np.median(np.concatenate(  # noqa: E731
        [(Y[:, i] / Y[:, j] / getattr(b, meas))[_keep(b)] for Y, b in zip(Yp, bases)])))
    kpaper = {"rms": kp.rms, "zenith_ratio": kp.zenith_ratio, "BG": ratio(2, 1, "meas_BG"),
              "RG": ratio(0, 1, "meas_RG")}

    r = readings if readings is not None else cork.compute(cork.DATA if cork_folder is None
                                                           else cork_folder)
    points = twilight_points(r, gains)
    twilight = fit_twilight(points)
    lono = leave_one_night_out(points)
    sel = cork_selection(r)
    is_cork = points.night >= 0
    fit = BASE.replace(gains=gains, horizon=horizon, lobe=lobe, twilight=twilight)
    t1 = np.array(list(photometry.TABLE_1))
    out = Comparison(
        fit=fit, kider_paper=kpaper, kider_measured=km, kider_fits=loso,
        cork_elevation=r.sun_elevation[sel],
        cork_paper=(r.models["sun only (today)"] - r.measured)[sel],
        cork_paper_site=(r.models["Evkat (paper Moon) + site SQM (held out)"] - r.measured)[sel],
        cork_measured=(lono - points.measured)[is_cork], cork_nights=r.night[sel],
        patat_paper=photometry.patat_comparison(altitude_km=photometry.PARANAL_ALTITUDE_KM)[:3],
        patat_measured=patat(fit),
        table_1_paper=photometry.table_1_comparison()[2],
        table_1_measured=luminance_to_mag(msky.zenith_luminance(t1, model="measured", params=fit)))
    r.models.update(cork_whole_night(r, fit, points))
    out.cork = r
    out.steps = steps(bases, points, fit)
    if forms:
        out.forms = twilight_forms(points, fit)
    return out


def steps(bases, points, fit):
    """What each change bought: the figures with the changes added one at a time (on all the
    data, not held out; the held-out figures are the table's)."""
    none = (1.0, 1.0, 1.0), 0.0, (0.0, 0.0, 0.0)
    rows = []
    stages = [
        ("natural floor (1)", none, None, False),
        ("+ measured twilight rates (3)", none, fit.twilight, False),
        ("+ twilight independent of altitude (2)", none, fit.twilight, True),
        ("+ channel gains (4)", (fit.gains, 0.0, (0.0, 0.0, 0.0)), fit.twilight, True),
        ("+ horizon m0^a (5)", (fit.gains, fit.horizon, (0.0, 0.0, 0.0)), fit.twilight, True),
        ("+ scattering lobe (6) = the measured mode", (fit.gains, fit.horizon, fit.lobe), fit.twilight, True),
    ]
    for label, kf, tw, alt in stages:
        k = kider_figures(bases, [kf] * len(bases))
        p = fit.replace(gains=kf[0], horizon=kf[1], lobe=kf[2], twilight=tw, altitude_twilight=alt)
        ts, pv, m = patat(p)
        cork_pts = points.night >= 0
        d = twilight_mag(points, tw, cork_pts) - points.measured[cork_pts]
        rows.append({"step": label, "kider_rms": float(np.median(k["rms"])),
                     "zenith_ratio": float(np.median(k["zenith_ratio"])), "BG": k["BG"], "RG": k["RG"],
                     "patat_rms": float(np.sqrt(np.mean((m - pv) ** 2))),
                     "cork_median_abs": float(np.median(np.abs(d)))})
    return rows


def markdown(c: Comparison) -> str:
    """The docs/validation.md tables of the two modes (held out)."""
    kp, km = c.kider_paper, c.kider_measured
    t1 = np.array(list(photometry.TABLE_1.values()))
    rms = lambda a: f"{100 * np.median(a):.1f} % ({100 * a.min():.1f}–{100 * a.max():.1f} %)"  # noqa: E731
    zr = lambda a: f"{np.median(a):.2f} ({a.min():.2f}–{a.max():.2f})"  # noqa: E731
    pr = lambda t: float(np.sqrt(np.mean((t[2] - t[1]) ** 2)))  # noqa: E731
    pm = lambda t: float(np.mean(t[2] - t[1]))  # noqa: E731
    lines = ["| dataset, figure | paper mode | measured mode (held out) | goal |", "|---|---|---|---|",
             f"| Kider 2014, RMS error of L/Lz, median (range) | {rms(kp['rms'])} | {rms(km['rms'])} | ≤ 12 % |",
             f"| Kider 2014, zenith ratio, median (range) | {zr(kp['zenith_ratio'])} | {zr(km['zenith_ratio'])} | 0.9–1.1 |",
             f"| Kider 2014, B/G model/measured | {kp['BG']:.3f} | {km['BG']:.3f} | 0.95–1.05 |",
             f"| Kider 2014, R/G model/measured | {kp['RG']:.3f} | {km['RG']:.3f} | 0.95–1.05 |",
             f"| Patat 2006 at 2.635 km, 95°–105°: RMS (mean) | {pr(c.patat_paper):.2f} ({pm(c.patat_paper):+.2f}) mag "
             f"| {pr(c.patat_measured):.2f} ({pm(c.patat_measured):+.2f}) mag (never fitted) | ≤ 0.3 mag |",
             f"| Table 1 (sea level), max \\|Δ\\| | {np.max(np.abs(c.table_1_paper - t1)):.2f} mag "
             f"| {np.max(np.abs(c.table_1_measured - t1)):.2f} mag (fitted on) | — |"]
    bins = [cork_bins(c.cork_elevation, d) for d in (c.cork_paper, c.cork_measured)]
    worst = [max((v[1], e) for e, v in b.items() if v[0]) for b in bins]
    lines.append("| Cork twilight, worst 1° bin −4°…−18°, median \\|Δ\\| | "
                 + " | ".join(f"{m:.2f} mag ({e}°…{e - 1}°)" for m, e in worst) + " | ≤ 0.3 mag |")
    for name, (paper_row, measured_row) in cork_classes(c).items():
        lines.append(f"| Cork {name}, model − measured: median / RMS | {paper_row[0]:+.2f} / "
                     f"{paper_row[1]:.2f} mag | {measured_row[0]:+.2f} / {measured_row[1]:.2f} mag "
                     "| — |")
    bp, bs, bm = (cork_bins(c.cork_elevation, d) for d in (c.cork_paper, c.cork_paper_site, c.cork_measured))
    lines += ["", "Cork 2019, clear moonless twilight: median |model − measured| (mag) per 1° bin of Sun "
              "elevation, the measured mode held out night by night (its site SQM too):", "",
              "| Sun elevation | readings | paper mode | paper scattering + natural floor + site SQM | measured mode + site SQM |",
              "|---|---|---|---|---|"]
    for e in CORK_BINS:
        n = bm[e][0]
        f = lambda v: f"{v[1]:.2f}" if v[0] else "—"  # noqa: E731
        lines.append(f"| {e}° … {e - 1}° | {n} | {f(bp[e])} | {f(bs[e])} | {f(bm[e])} |")
    lines += ["", "Goals (issue 13, held out):", ""]
    for name, (value, met) in c.goals().items():
        lines.append(f"- {name}: {value:+.3f} — {'met' if met else '**not met**'}")
    lines += ["", "What each change bought (all the data, coefficients of the full fit; not held out):", "",
              "| step | Kider RMS | zenith ratio | B/G | R/G | Patat 2.635 km RMS | Cork median \\|Δ\\| |",
              "|---|---|---|---|---|---|---|"]
    for s in c.steps:
        lines.append(f"| {s['step']} | {100 * s['kider_rms']:.1f} % | {s['zenith_ratio']:.2f} | {s['BG']:.3f} "
                     f"| {s['RG']:.3f} | {s['patat_rms']:.2f} | {s['cork_median_abs']:.2f} |")
    if c.forms:
        lines += ["", "Twilight forms tried (knots of the piecewise-linear m(δ); held out):", "",
                  "| knots | worst Cork bin, median \\|Δ\\| | Patat 2.635 km RMS |", "|---|---|---|"]
        for name, (worst, rms_p) in c.forms.items():
            lines.append(f"| {name} | {worst:.2f} mag | {rms_p:.2f} mag |")
    f = c.fit
    rates = ", ".join(f"{v:.4f}" for v in f.twilight)
    lines += ["", f"Fit on all the data: twilight rates = ({rates}) mag per degree; gains (R, G, B) = "
              f"({f.gains[0]:.4f}, 1, {f.gains[2]:.4f}); horizon a = "
              f"{f.horizon:.4f}; lobe (b, c, d) = ({f.lobe[0]:.4f}, {f.lobe[1]:.4f}, {f.lobe[2]:.4f})."]
    return "\n".join(lines)


#: The Cork classes of the side-by-side table (:func:`evkat.validation.moon.classes`), and the
#: paper mode's column each is compared with: both with the held-out site SQM.
CORK_CLASSES = ("twilight (Sun −18°…−6°, Moon down)", "moonless night", "moonlit night, all",
                "moonlit, Moon 5°–20° up", "moonlit, Moon 20°–40° up", "moonlit, lit > 90 %")
CORK_PAPER_SITE = "Evkat (paper Moon) + site SQM (held out)"


def cork_classes(c: Comparison) -> dict:
    """Class → ((median, RMS) paper mode, (median, RMS) measured mode) of model − measured,
    mag/arcsec², every clear Cork reading of the class, both with the held-out site SQM (the
    measured mode held out night by night, :func:`cork_whole_night`)."""
    from evkat.validation import moon as cork

    rows = {row["class"]: row for row in cork.summary(c.cork)}
    return {name: (rows[name][CORK_PAPER_SITE], rows[name][CORK_MEASURED_SITE])
            for name in CORK_CLASSES}


def _rounded(v, digits=5):
    """Plain floats rounded (results.json stays stable against last-digit noise)."""
    if isinstance(v, dict):
        return {k: _rounded(x, digits) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_rounded(x, digits) for x in v]
    if isinstance(v, (float, np.floating)):
        return round(float(v), digits) if np.isfinite(v) else None  # JSON has no NaN
    return v


def headline(c: Comparison) -> dict:
    """The numbers results.json keeps (plain floats, 5 decimals; held out)."""
    return _rounded(_headline(c))


def _headline(c: Comparison) -> dict:
    goals = {name: {"value": float(v), "met": bool(met)} for name, (v, met) in c.goals().items()}
    f = c.fit
    return {"fit": {"twilight_rates": list(f.twilight), "gains": list(f.gains), "horizon": f.horizon,
                    "lobe": list(f.lobe)},
            "goals": goals,
            "kider_rms_median": {"paper": float(np.median(c.kider_paper["rms"])),
                                 "measured": float(np.median(c.kider_measured["rms"]))},
            "kider_zenith_ratio_median": {"paper": float(np.median(c.kider_paper["zenith_ratio"])),
                                          "measured": float(np.median(c.kider_measured["zenith_ratio"]))},
            "cork_bins": {f"{e}": {"readings": n, "paper": p[1], "measured": m}
                          for (e, (n, m)), p in zip(cork_bins(c.cork_elevation, c.cork_measured).items(),
                                                    cork_bins(c.cork_elevation, c.cork_paper).values())},
            "cork_classes": {name: {"paper": {"median": p[0], "rms": p[1]},
                                    "measured": {"median": m[0], "rms": m[1]}}
                             for name, (p, m) in cork_classes(c).items()},
            "steps": c.steps}


def figure(c: Comparison, path):
    """Twilight at the zenith, both modes: Paranal (held out) and Cork per 1° bin → ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6))
    ts, pv, mp = c.patat_paper
    a.plot(ts, pv, "k-", lw=2, label="Patat et al. 2006 fit (Paranal)")
    a.fill_between(ts, pv - photometry.PATAT_RMS, pv + photometry.PATAT_RMS, color="0.8", lw=0)
    a.plot(ts, mp, "C3--", label="paper mode, 2.635 km")
    a.plot(*c.patat_measured[::2], "C0-", label="measured mode, 2.635 km (never fitted)")
    a.set_xlabel("Sun zenith distance ζ, degrees")
    a.set_ylabel("zenith V, mag/arcsec²")
    a.invert_yaxis()
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    e = np.array(CORK_BINS) - 0.5
    for d, style, label in ((c.cork_paper, "C3o--", "paper mode"),
                            (c.cork_paper_site, "C1s:", "paper scattering + floor + site SQM"),
                            (c.cork_measured, "C0o-", "measured mode + site SQM (held out)")):
        bins = cork_bins(c.cork_elevation, d)
        signed = [np.median(d[(c.cork_elevation <= k) & (c.cork_elevation > k - 1)]) if bins[k][0] else np.nan
                  for k in CORK_BINS]
        b.plot(e, signed, style, label=label)
    b.axhspan(-GOALS["cork_bin"], GOALS["cork_bin"], color="C2", alpha=0.12, lw=0, label="goal ±0.3 mag")
    b.axhline(0.0, color="k", lw=0.8)
    b.set_xlabel("Sun elevation, degrees (1° bins)")
    b.set_ylabel("median model − measured, mag")
    b.set_title("Cork 2019 SQM, clear moonless twilight")
    b.legend(fontsize=8)
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def main(argv=None):
    print(markdown(compute(forms=True)))


if __name__ == "__main__":
    main()
