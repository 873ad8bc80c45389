"""The whole night sky's zenith brightness at given moments and a place, by component.

One vectorized function, :func:`zenith_prediction`, that every product asking "how bright is
the zenith at these times?" calls: the night's zenith curve, a Sky Quality Meter's reading
beside its prediction, an archive of readings annotated at scale. It takes the Sun's and the
Moon's places (:mod:`evkat.astro.position`, :mod:`evkat.astro.moon`) and sums the sky's
named components (:func:`evkat.sky.glow.night_sky`: sunlight, moonlight, natural glow,
artificial light), each counted once; for an archive's batch of 50 000 moments or more, from
tables of the zenith's sky checked against it (:func:`zenith_sky`). No per-sample Python
loop: numpy arrays of times (``datetime64``, astropy ``Time``, aware datetimes) go in, arrays
come out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import jit  # noqa: F401 - numba's cache in Evkat's folder (evkat.jit), before any kernel

from ..astro.moon import sun_and_moon
from ..astro.position import lagrange_weights, ozone_du as ozone_estimate
from ..astro.sites import place
from ..sky import luminance_to_mag
from ..sky.glow import night_sky
from ..sky.measured import PREDICTION_MODEL


@dataclass(frozen=True)
class ZenithPrediction:
    """The zenith at each moment: the Sun's and the Moon's geometric elevations (degrees), the
    Sun's azimuth and the Moon's semidiameter (degrees), the Moon's illuminated fraction
    (0…1), and the sky's luminance by component in cd/m²
    (``sun``, ``moon``, ``natural``, ``artificial``; ``total`` their sum, ``mag`` the total in
    mag/arcsec²). Arrays shaped like the times."""

    sun_elevation: np.ndarray
    moon_elevation: np.ndarray
    moon_illuminated: np.ndarray
    sun: np.ndarray
    moon: np.ndarray
    natural: np.ndarray
    artificial: np.ndarray
    sun_azimuth: np.ndarray | None = None
    moon_semidiameter: np.ndarray | None = None

    @property
    def total(self) -> np.ndarray:
        return self.sun + self.moon + self.natural + self.artificial

    @property
    def mag(self) -> np.ndarray:
        return luminance_to_mag(self.total)

    def components(self) -> dict:
        """{'sun', 'moon', 'natural', 'artificial', 'total'} → cd/m²."""
        return {"sun": self.sun, "moon": self.moon, "natural": self.natural,
                "artificial": self.artificial, "total": self.total}


def zenith_prediction(times, latitude, longitude=None, height_m=None, *, sqm=None, bortle=None,
                      turbidity=3.0, ozone_du=None, altitude_km=None, model=PREDICTION_MODEL,
                      moon_model="paper", atmosphere=None, fov_deg=None,
                      params=None) -> ZenithPrediction:
    """The zenith's brightness at ``times`` from a place, Sun, Moon, natural glow and
    artificial light together.

    Parameters
    ----------
    times : what :func:`evkat.astro.position.utc_jd` takes (numpy ``datetime64`` as UTC, astropy
        ``Time``, aware datetimes, ISO 8601 strings with a zone), one or an array.
    latitude, longitude, height_m : the place, as :func:`evkat.astro.sites.place` takes it
        (degrees and metres, Quantities, an ``EarthLocation`` or a ``Site``).
    sqm, bortle : the site's darkness (the darkest moonless zenith an SQM reads, or a Bortle
        class; :func:`evkat.sky.floor.site_sqm`); neither: no artificial light.
    turbidity : Ineichen–Linke turbidity (Section 3.11).
    ozone_du : Dobson units; default the model's source at each moment
        (:data:`evkat.sky.measured.OZONE_SOURCE`: the paper's estimate, Section 4, in paper
        mode; the SBUV climatology in measured mode).
    altitude_km : the observer's altitude for the model; default the place's height (≥ 0).
    model : the sky model, "paper" or "measured" (:func:`evkat.sky.glow.night_sky`); default
        the predictions' (:data:`evkat.sky.measured.PREDICTION_MODEL`, docs/validation.md).
    moon_model : "paper" (the model with the Moon as the source) or "ks"
        (Krisciunas & Schaefer 1991).
    atmosphere : :class:`evkat.sky.Atmosphere`; default the Earth's.
    fov_deg : a zenith meter's field of view, degrees (full width at half maximum of its
        angular response; an SQM-L's is ~20°): the sky's luminance is averaged over that beam
        (:func:`beam_directions`). None: the zenith's own luminance (a pencil beam).
    params : the measured mode's coefficients (:class:`evkat.sky.measured.MeasuredSky`);
        default the shipped ones (a study's held-out fit passes its own).
    """
    from .. import sky
    from ..sky.measured import OZONE_SOURCE, check_model

    check_model(model)
    lat, lon, h = place(latitude, longitude, height_m)
    # One time conversion and one set of the Sun's nodes for the Sun, the Moon and the season.
    sun, moon, omega = sun_and_moon(times, lat, lon, h)
    if ozone_du is None:
        ozone_du = ozone_estimate(lat, omega, source=OZONE_SOURCE[model])
    if altitude_km is None:
        altitude_km = np.maximum(h, 0.0) / 1000.0
    air = dict(model=model, moon_model=moon_model, altitude_km=altitude_km, turbidity=turbidity,
               atmosphere=sky.EARTH if atmosphere is None else atmosphere, params=params)
    parts = zenith_sky(sun.zenith, sun.azimuth, moon.zenith, moon.azimuth, moon.magnitude,
                       ozone_du=ozone_du, sqm=sqm, bortle=bortle, **air)
    gains = (1.0, 1.0, 1.0, 1.0) if fov_deg is None else beam_gains(
        fov_deg, sun.zenith, moon.zenith, sqm=sqm, bortle=bortle,
        # One ozone for the tables, whatever the moments: the same reading gets the same gain
        # in any batch (annotate's) it is computed with.
        ozone_du=float(ozone_du) if np.ndim(ozone_du) == 0 else 300.0, **air)
    return ZenithPrediction(
        sun_elevation=np.asarray(sun.elevation, float),
        moon_elevation=np.asarray(moon.elevation, float),
        moon_illuminated=np.asarray(moon.illuminated_fraction, float),
        sun=parts.sun * gains[0], moon=parts.moon * gains[1],
        natural=parts.natural * gains[2], artificial=parts.artificial * gains[3],
        sun_azimuth=np.asarray(sun.azimuth, float),
        moon_semidiameter=np.asarray(moon.semidiameter, float))


#: :func:`zenith_sky`'s tables: their steps in the Sun's and the Moon's zenith angle (degrees)
#: and in ozone (Dobson units), and the fewest moments for which they are used (below, the
#: sky is computed moment by moment: the tables cost ~3·10⁴ sky evaluations).
ZENITH_STEP_DEG = 0.1
OZONE_STEP_DU = 50.0
TABLE_MIN_MOMENTS = 50_000
#: What a table may be off by at a cell's middle, as a share of the source's light plus the
#: night floor, before the moments of that cell are computed directly.
TABLE_TOLERANCE = 1e-4
#: The Moon's magnitude the moonlight table is made for (moonlight scales as 10^(−0.4·V)).
_TABLE_MOON_MAG = -12.0


def zenith_sky(sun_zenith, sun_azimuth, moon_zenith, moon_azimuth, moon_magnitude, *,
               ozone_du=300.0, sqm=None, bortle=None, **air):
    """The sky at the zenith by component (:class:`evkat.sky.glow.NightSky`) for the Sun's
    and the Moon's places (degrees) and the Moon's V magnitude: what
    ``night_sky(0, 0, ...)`` returns, for many moments at a fraction of its cost.

    At the zenith a source's light depends on its zenith angle θ, the ozone and, through the
    model's refraction of the view (ζ = 0.017° at the zenith, Section 3.8), on cos Δφ of its
    azimuth to first order in ζ; moonlight is proportional to the Moon's illuminance
    10^(−0.4·V), and the night floor's components change with nothing but the ozone. So for
    :data:`TABLE_MIN_MOMENTS` or more moments, the paper's moonlight and a scalar air, each
    source's light is tabulated at azimuths 0° and 180° over the zenith angles and ozone the
    moments span, every :data:`ZENITH_STEP_DEG` and :data:`OZONE_STEP_DU`, interpolated
    cubically in the logarithm (4-point Lagrange in both) and combined linearly in cos Δφ.
    The tables check themselves: at every cell's middle (in θ, and in ozone) the sky is also
    computed directly at Δφ = 90°, and the moments in a cell where the table is off by more
    than :data:`TABLE_TOLERANCE` of the source's light plus the floor's (a kink of the model,
    the aureole of a source near the zenith) are computed directly. Light below 10⁻¹⁵ of the
    floor (a source far below the horizon) is tabulated at that level. tests/test_sqm_compare.py
    checks the result against the sky moment by moment (at 50 000 random moments, in both
    models: within 0.001 mag; 0.0004 mag is typical of the worst). Otherwise, and for the K&S
    moonlight, :func:`evkat.sky.glow.night_sky` moment by moment. ``air``: its model and air.
    """
    from ..sky.glow import NightSky

    zs, zm = np.asarray(sun_zenith, float), np.asarray(moon_zenith, float)
    V = np.asarray(moon_magnitude, float)
    if (zs.ndim != 1 or zs.size < TABLE_MIN_MOMENTS or air.get("moon_model", "paper") != "paper"
            or any(np.ndim(air.get(k, 0.0)) for k in ("altitude_km", "turbidity"))
            or zm.shape != zs.shape or V.shape != zs.shape or np.ndim(ozone_du) > 1
            or np.size(ozone_du) not in (1, zs.size)):
        return night_sky(0.0, 0.0, sun_zenith, sun_azimuth, moon_zenith, moon_azimuth,
                         moon_magnitude, ozone_du=ozone_du, sqm=sqm, bortle=bortle, **air)
    oz = np.broadcast_to(np.asarray(ozone_du, float), zs.shape)

    def direct(sel):
        return night_sky(0.0, 0.0, zs[sel], np.broadcast_to(sun_azimuth, zs.shape)[sel], zm[sel],
                         np.broadcast_to(moon_azimuth, zs.shape)[sel], V[sel],
                         ozone_du=oz[sel], sqm=sqm, bortle=bortle, **air)

    # Both axes on fixed grids (multiples of the steps) and each cell checked on its own: a
    # moment's value does not depend on the other moments of the call (annotate's batches).
    angle = _table_axis(np.r_[zs.min(), zs.max(), zm.min(), zm.max()], ZENITH_STEP_DEG, 0.0, 180.0)
    ozone = _table_axis(np.r_[oz.min(), oz.max()], OZONE_STEP_DU, 0.0, 1e4)

    def sky_at(z, o, azimuth):  # Sun and Moon at the same places in one call: independent parts
        return night_sky(0.0, 0.0, z, azimuth, z, azimuth, _TABLE_MOON_MAG, ozone_du=o,
                         sqm=sqm, bortle=bortle, **air)

    t0, t180 = sky_at(angle[:, None], ozone[None, :], 0.0), sky_at(angle[:, None], ozone[None, :], 180.0)
    tiny = 1e-15 * (t0.natural + t0.artificial)[..., None]
    # log luminance at (θ node, ozone node, Δφ 0° | 180°).
    logs = {k: np.log(np.maximum(np.stack([getattr(t0, k), getattr(t180, k)], axis=-1), tiny))
            for k in ("sun", "moon")}

    def interpolate(k, z, o, cos_dphi, ozone_taps=None):  # the tables at (θ, ozone, cos Δφ)
        wz, iz = _taps(z, angle)
        wo, io = _taps(o, ozone) if ozone_taps is None else ozone_taps
        return _log_bicubic(logs[k], wz, iz[:, 0], wo, io[:, 0],
                            np.broadcast_to(np.asarray(cos_dphi, float), z.shape))

    def cell(x, nodes):
        return np.clip(np.floor((x - nodes[0]) / (nodes[1] - nodes[0])).astype(np.int64), 0,
                       nodes.size - 2)

    # The self-check, at Δφ = 90° (the azimuth term's middle), in the middle of every cell
    # along θ (at the ozone nodes) and along the ozone (at the θ nodes); a miss condemns the
    # cells on both sides of its point.
    bad = {k: np.zeros((angle.size - 1, ozone.size - 1), bool) for k in ("sun", "moon")}
    for z_mid, o_mid in (((angle[:-1] + angle[1:]) / 2.0, ozone),
                         (angle, (ozone[:-1] + ozone[1:]) / 2.0)):
        zz, oo = (a.ravel() for a in np.meshgrid(z_mid, o_mid, indexing="ij"))
        check = sky_at(zz, oo, 90.0)
        floor = check.natural + check.artificial
        for k in ("sun", "moon"):
            want = getattr(check, k)
            off = np.abs(interpolate(k, zz, oo, 0.0) - want) > TABLE_TOLERANCE * (want + floor)
            for dz, do in ((0.0, 0.0), (-1e-9, -1e-9), (-1e-9, 1e-9), (1e-9, -1e-9), (1e-9, 1e-9)):
                bad[k][cell(zz[off] + dz, angle), cell(oo[off] + do, ozone)] = True

    co = cell(oz, ozone)
    redo = bad["sun"][cell(zs, angle), co] | bad["moon"][cell(zm, angle), co]
    rad = np.pi / 180.0
    wo, io = taps = _taps(oz, ozone)
    sun = interpolate("sun", zs, oz, np.cos(np.asarray(sun_azimuth, float) * rad), taps)
    moon = interpolate("moon", zm, oz, np.cos(np.asarray(moon_azimuth, float) * rad), taps) * 10.0 ** (
        -0.4 * (V - _TABLE_MOON_MAG))
    natural = np.sum(wo * t0.natural[0][io], axis=-1)
    artificial = np.sum(wo * t0.artificial[0][io], axis=-1)
    if np.any(redo):
        d = direct(redo)
        sun[redo], moon[redo], natural[redo], artificial[redo] = d.sun, d.moon, d.natural, d.artificial
    return NightSky(sun=sun, moon=moon, natural=natural, artificial=artificial,
                    moon_model="paper", model=t0.model)


def _table_axis(values, step, lo, hi):
    """Nodes every ``step`` (on multiples of it, within ``lo``…``hi``) over ``values``, with
    one more below and two above for the cubic, at least four."""
    k0 = max(int(np.floor(np.min(values) / step)) - 1, int(np.ceil(lo / step)))
    k1 = min(int(np.floor(np.max(values) / step)) + 2, int(np.floor(hi / step)))
    if k1 - k0 < 3:
        k0, k1 = (k0, k0 + 3) if k0 + 3 <= hi / step else (k1 - 3, k1)
    return np.arange(k0, k1 + 1) * step


@njit(cache=True)
def _log_bicubic(logs, wz, kz, wo, ko, cos_dphi):
    """exp of the 4 × 4-point interpolation of ``logs`` (Nθ, No, 2) at each moment (weights
    ``wz``, ``wo`` (n, 4) on the nodes from ``kz``, ``ko`` on), for Δφ 0° and 180°, combined
    as a + b·cos Δφ. One compiled pass: numpy's gathers of 32 values a moment cost more than
    the sky they replace."""
    out = np.empty(kz.size)
    for i in range(kz.size):
        v0 = 0.0
        v1 = 0.0
        for a in range(4):
            for b in range(4):
                w = wz[i, a] * wo[i, b]
                v0 += w * logs[kz[i] + a, ko[i] + b, 0]
                v1 += w * logs[kz[i] + a, ko[i] + b, 1]
        e0, e1 = math.exp(v0), math.exp(v1)
        out[i] = 0.5 * (e0 + e1) + 0.5 * (e0 - e1) * cos_dphi[i]
    return out


def _taps(x, nodes):
    """(weights (n, 4), node indices (n, 4)) of a 4-point Lagrange interpolation at ``x`` on
    the uniform ``nodes`` (the edge cells extrapolate from their nearest four)."""
    f = (x - nodes[0]) / (nodes[1] - nodes[0])
    k = np.clip(np.floor(f).astype(np.int64), 1, nodes.size - 3)
    return lagrange_weights(f - k), k[:, None] + np.arange(-1, 3)


#: The Sun's and Moon's zenith-angle step of :func:`beam_gains`' tables, degrees.
GAIN_STEP_DEG = 0.25


def beam_gains(fov_deg, sun_zenith, moon_zenith, *, ozone_du=300.0, sqm=None, bortle=None,
               **air):
    """Beam-averaged over zenith luminance, per component: (sun, moon, natural, artificial)
    gains, arrays shaped like the zenith angles (the glows' are scalars).

    The average over the beam (:func:`beam_directions`) divided by the zenith's own value. With
    the beam's six outer points spread evenly in azimuth, a component's gain depends on its
    source's zenith angle alone (the azimuth enters only through the 6th harmonic), and not on
    the source's brightness, which scales every direction alike. So it is tabulated every
    :data:`GAIN_STEP_DEG` of the Sun's and the Moon's zenith angle over the span the moments
    need (7 sky evaluations a node, not a moment) and interpolated linearly; the natural and
    artificial glows' gains are constants. ``ozone_du``: one value for the table (its effect
    on a ratio is second order); ``air``: :func:`evkat.sky.glow.night_sky`'s air and model.
    ``tests/test_sqm_compare.py`` checks the tables against the direct 7-point average at
    every moment of the Cork nights.
    """
    vz, va, w = beam_directions(fov_deg)
    vz, va = vz[:, None], va[:, None]

    def table(zenith):
        z = np.asarray(zenith, float)
        lo, hi = np.floor(np.min(z) / GAIN_STEP_DEG), np.ceil(np.max(z) / GAIN_STEP_DEG)
        return np.arange(lo, hi + 1) * GAIN_STEP_DEG

    zs, zm = table(sun_zenith), table(moon_zenith)
    big = 180.0                                   # the other source far below: no light
    sun_only = night_sky(vz, va, zs, 0.0, big, 0.0, 0.0, ozone_du=ozone_du, sqm=sqm,
                         bortle=bortle, **air)
    moon_only = night_sky(vz, va, big, 0.0, zm, 0.0, -12.0, ozone_du=ozone_du, **air)

    def gain(part):
        part = np.asarray(part, float)
        with np.errstate(invalid="ignore", divide="ignore"):
            g = np.tensordot(w, part, axes=1) / part[0]
        return np.where(np.isfinite(g), g, 1.0)  # a dark component: its gain is moot

    g_sun = np.interp(sun_zenith, zs, gain(sun_only.sun))
    g_moon = np.interp(moon_zenith, zm, gain(moon_only.moon))
    return (g_sun, g_moon, float(gain(sun_only.natural)[0]),
            float(gain(sun_only.artificial)[0]) if np.any(sun_only.artificial) else 1.0)


def beam_directions(fov_deg):
    """The directions and weights that average the sky over a zenith meter's beam.

    The beam is taken as a circular Gaussian of full width at half maximum ``fov_deg`` about
    the zenith, σ = FWHM / (2 √(2 ln 2)), in the tangent plane (small-angle). It is integrated
    with a 7-point centre-and-hexagon cubature: weight 1/2 at the centre and 1/12 at six
    points at radius 2σ, 60° apart. The weights and the radius match the Gaussian's radial
    moments E[r²] = 2σ² and E[r⁴] = 8σ⁴, and six equally spaced azimuths integrate every
    azimuthal harmonic below the 6th, so the rule is exact for polynomials of the direction
    up to degree 5 (the sky's gradient and curvature across the beam included).

    Returns (view_zenith (7,), view_azimuth (7,), weights (7,)), degrees; or
    (0, 0, None) for ``fov_deg`` None (the zenith alone).
    """
    if fov_deg is None:
        return 0.0, 0.0, None
    from ..errors import check_range

    fwhm = float(check_range("fov_deg", fov_deg, 0.0, 60.0, "0…60 degrees"))
    sigma = fwhm / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    zenith = np.r_[0.0, np.full(6, 2.0 * sigma)]
    azimuth = np.r_[0.0, np.arange(6) * 60.0]
    weights = np.r_[0.5, np.full(6, 1.0 / 12.0)]
    return zenith, azimuth, weights
