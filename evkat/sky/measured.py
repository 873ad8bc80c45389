"""The measured-sky mode: the paper's model with the few corrections that measured skies call for.

The paper's model (:mod:`evkat.sky.paper`) stays exact; this mode starts from its scattered
sunlight and changes only what a measurement contradicts. Each change is one factor, named in
:class:`MeasuredSky`, with the measurement that calls for it (``docs/validation.md``, "The
measured-sky mode", gives what each bought, held out):

1. **Night floor independent of altitude.** The paper's floor (W3's 10⁻⁵ with the cut-off
   CTG = 0.002·e^(−H/8.4)) reads 21.80 mag/arcsec² at sea level and 22.16 at 2.635 km, although
   the paper's own Section 3.13 says the night glow does not depend on the observer's altitude.
   The mode drops W3's constant (:func:`evkat.sky.moonlight.without_nightglow`) and adds the
   natural night glow of :func:`evkat.sky.floor.natural_glow` (21.9 mag/arcsec² at the zenith,
   grey: the same luminance in each channel).
2. **Twilight that does not darken with altitude.** In twilight the sunlit air lies above the
   Earth's shadow, tens of km up, above every observer; the paper's view air masses
   (∝ e^(−H/8.4)) darken it from a mountain (0.84 mag at ζ = 95° for 2.635 km, against the
   measured Paranal twilight). Once the shadow's height at the zenith, h = R·(sec δ − 1) for a Sun
   δ below the horizon, exceeds the observer's altitude, the mode gives the zenith twilight of sea
   level (per channel; the factor (Lz(H=0)/Lz(H))^w, w = min(h/H, 1), is 1 in daylight).
3. **Twilight brightness against the Sun's depression.** The paper's twilight terms darken as
   the square of the depression (through the tangent height, W1 = 0.03·(−Hs)) and break where
   the cut-off CTG takes over (ζ ≈ 100°); the measured zenith (Cork SQM, the paper's Table 1)
   is brighter than the model at δ = 6°–8° by 0.5–0.7 mag and darker at 10°–15° by up to
   0.8 mag. The mode takes the zenith twilight curve of the standard atmosphere (T = 3, 300 DU,
   sea level) from measurement: the sunlight at the zenith darkens at a rate (mag per degree of
   depression) that is constant over each of three ranges of δ, 0°–5°, 5°–10°, 10°–18°
   (:data:`TWILIGHT_KNOTS`; m(δ) continuous, piecewise linear, anchored at the paper's m(0)),
   and the paper's angular distribution and its dependence on turbidity, ozone and altitude are
   kept (:func:`twilight_offset`; 0 in daylight, held beyond 18°, where the sunlight is far
   below the floor). docs/validation.md compares the other forms tried (one rate; quadratic
   and cubic in δ; other knots).
4. **Channel balance.** Against the Kider 2014 spectra the model's B/G is 0.89× and its R/G
   1.19× the measured: the channels are scaled by gains (R, 1, B).
5. **Horizon brightness.** The horizon ring is 10 % too dark (median) and the error grows as the
   logarithm of the view air mass (−9.9 % at 12°, −3.9 % at 34°, −1.5 % at 53°, −0.7 % at 72°):
   a factor m0(θv)^a, m0 the homogeneous Rayleigh air mass (Section 3.6; 1 at the zenith).
   Multiple scattering along the long low paths, which a single pass leaves out.
6. **The scattering lobe.** 15°–45° from the Sun the model is 11 % too dark, 45°–90° 5 % too
   dark, 90°–135° 6 % too bright and 135°–180° 8 % too dark: the measured phase function is
   broader forward and rises more towards the anti-Sun than the paper's. A factor
   exp[b·cos γ + d·cos²γ − c·e^(−γ/20°)] (a Rayleigh-like cos² term, a linear term, and an
   inner term that keeps the zone 15°–25° from brightening with the rest), held constant within
   15° of the Sun, where nothing was measured (the paper's aureole keeps its shape).

Factors 5 and 6 are normalised at the zenith, so they change the sky's distribution and never
its zenith luminance; factor 2 and 3 are scene-wide (one number per channel per scene). The
mode's coefficients (:data:`MEASURED`) are the fit of :mod:`evkat.validation.measured` on all the
data (Kider 2014, Cork SQM, Table 1; never the Patat 2006 fit, which stays held out); the
validation reports every figure with the fit held out (leave one scan, one night out).

Ozone: the mode's default source is the measured SBUV climatology
(:data:`OZONE_SOURCE`, :func:`evkat.astro.position.ozone_du` with ``source="sbuv"``); the sky
functions take the column in DU, so the caller that knows the place and date looks it up.
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import guvectorize, njit

from .. import jit
from ..errors import EvkatError
# The sky models a caller can choose, and the one predictions default to: defined with the
# product's choices (evkat.limits), where the faces read them without loading the kernels.
from ..limits import MODELS, PREDICTION_MODEL  # noqa: F401 - re-exported
from ..astro.position import lagrange_terms, lagrange_weights
from . import paper, photometry
from .floor import NATURAL_ZENITH_MAG, natural_glow
from .moonlight import (MOON_COLOUR, NIGHTGLOW_W3, moon_sun_ratio, paper_extinction,
                        without_nightglow)

#: The ozone source (:func:`evkat.astro.position.ozone_du`) each model uses by default.
OZONE_SOURCE = {"paper": "paper", "measured": "sbuv"}
#: Depressions of the Sun (degrees) between which the measured twilight darkens at one rate;
#: beyond the last the correction is held constant.
TWILIGHT_KNOTS = (0.0, 5.0, 10.0, 18.0)
TWILIGHT_MAX_DEPRESSION = TWILIGHT_KNOTS[-1]
#: e-folding angle of the inner term of the forward-lobe factor, degrees.
AUREOLE_SCALE_DEG = 20.0
#: Angle from the Sun within which the forward-lobe factor is held constant, degrees: the
#: Kider comparison leaves the directions within 15° of the Sun out, so nothing measured says
#: how the aureole should change.
LOBE_INNER_DEG = 15.0
LOBE_INNER_COS = math.cos(math.radians(LOBE_INNER_DEG))


def check_model(model):
    """``model`` if it is one of :data:`MODELS`, else EvkatError saying what is allowed."""
    if model not in MODELS:
        raise EvkatError(f"sky model {model!r} is not known: allowed {', '.join(map(repr, MODELS))}")
    return model


@dataclass(frozen=True)
class MeasuredSky:
    """The measured-sky mode's coefficients (module docstring: one field per correction).

    Attributes
    ----------
    floor : bool
        1. the natural night floor (:func:`evkat.sky.floor.natural_glow`) instead of the paper's.
    floor_zenith_mag : float
        Its zenith brightness, mag/arcsec².
    altitude_twilight : bool
        2. twilight independent of the observer's altitude.
    twilight : tuple of 3 floats, or None
        3. the rates of the measured zenith twilight, mag per degree of the Sun's depression,
        over the ranges of :data:`TWILIGHT_KNOTS` (None: the paper's curve).
    gains : tuple of 3 floats
        4. channel gains (R, G, B).
    horizon : float
        5. exponent a of m0(θv)^a.
    lobe : tuple of 3 floats
        6. (b, c, d) of exp[b·cos γ + d·cos²γ − c·e^(−γ/20°)] (:func:`shape_factor`).
    """

    floor: bool = True
    floor_zenith_mag: float = NATURAL_ZENITH_MAG
    altitude_twilight: bool = True
    twilight: tuple | None = None
    gains: tuple = (1.0, 1.0, 1.0)
    horizon: float = 0.0
    lobe: tuple = (0.0, 0.0, 0.0)

    def replace(self, **changes) -> "MeasuredSky":
        return dataclasses.replace(self, **changes)


#: No correction at all but the floor's bookkeeping off: equal to the paper's scattered light
#: plus its own floor (used by the tests to pin the mode's continuity with the paper).
NONE = MeasuredSky(floor=False, altitude_twilight=False)

#: The fitted mode (:func:`evkat.validation.measured.fit_all`, all of Kider 2014, the Cork SQM
#: nights and Table 1; rounded). tests/test_measured.py checks that the fit gives these.
MEASURED = MeasuredSky(
    twilight=(1.0048, 1.2449, 0.9423),
    gains=(0.8397, 1.0, 1.1271),
    horizon=0.1502,
    lobe=(0.3024, 1.0956, 0.2548),
)


# ---------------------------------------------------------------------------------------------
# The factors, one function each


def standard_twilight_mag(sun_zenith):
    """The paper's zenith brightness of scattered sunlight alone (no nightglow), mag/arcsec², in
    its standard atmosphere (T = 3, 300 DU, sea level): the curve correction 3 replaces."""
    scene = without_nightglow(paper.scene_terms(sun_zenith))
    with np.errstate(divide="ignore"):
        return photometry.luminance_to_mag(_zenith_channels(scene) @ paper.LUMA_WEIGHTS)


#: Step of the tabulated standard curve, degrees (linear interpolation: below 1e-4 mag).
_STANDARD_STEP = 0.002


@functools.lru_cache(maxsize=4)
def _standard_table(top):
    zenith = np.arange(90.0, top + _STANDARD_STEP / 2, _STANDARD_STEP)
    return zenith, standard_twilight_mag(zenith)


def twilight_offset(sun_zenith, rates, knots=TWILIGHT_KNOTS):
    """Δm(δ), mag (positive: darker), for the Sun's zenith angle θs (degrees): correction 3.

    The measured zenith twilight m(δ) = m_std(0) + ∫₀^δ r(x) dx, r constant between the
    ``knots`` (:data:`TWILIGHT_KNOTS`; one more than the rates), takes the place of the
    paper's m_std(δ) (:func:`standard_twilight_mag`) in its standard atmosphere:
    Δm = m(δ) − m_std(δ), δ = θs − 90° clipped to 0…the last knot (so Δm = 0 in daylight and is
    held beyond 18°).
    ``rates`` None: 0 (the paper's curve).
    """
    if rates is not None and knots is TWILIGHT_KNOTS and np.ndim(sun_zenith) == 0:
        return np.float64(_twilight_offset_one(float(sun_zenith), rates))  # a picture's Sun
    knots, at_knots = _knot_magnitudes(None if rates is None else tuple(map(float, rates)),
                                       tuple(map(float, knots)))
    # np.minimum/np.maximum: np.clip's values, ~5 µs less for the one Sun of a picture.
    d = np.minimum(np.maximum(np.asarray(sun_zenith, float) - 90.0, 0.0), knots[-1])
    if rates is None:
        return np.zeros(d.shape)
    zenith, m_std = _standard_table(90.0 + float(knots[-1]))
    return m_std[0] + np.interp(d, knots, at_knots) - np.interp(90.0 + d, zenith, m_std)


def _twilight_offset_one(sun_zenith: float, rates) -> float:
    """:func:`twilight_offset` of one θs with :data:`TWILIGHT_KNOTS` (a picture's Sun), in
    floats: the same value (np.interp's formula, cell by cell), ~1.5 µs instead of ~6 µs of
    numpy wrappers."""
    knots, at, zenith, m_std = _one_sun_tables(
        rates if isinstance(rates, tuple) else tuple(map(float, rates)))
    d = min(max(sun_zenith - 90.0, 0.0), knots[-1])
    return m_std[0] + _interp1(d, knots, at) - _interp1(90.0 + d, zenith, m_std,
                                                        step=_STANDARD_STEP)


@functools.lru_cache(maxsize=8)
def _one_sun_tables(rates):
    """The knots, m(δ) − m_std(0) at them and the standard table, as lists, for ``rates`` (a
    tuple: a MeasuredSky's): looked up once per set of rates."""
    knots, at = _knot_magnitudes(tuple(map(float, rates)), tuple(map(float, TWILIGHT_KNOTS)))
    zenith, m_std = _standard_table(90.0 + float(knots[-1]))
    return knots.tolist(), at.tolist(), zenith.tolist(), m_std.tolist()


def _interp1(x, xp, fp, step=None):
    """np.interp(x, xp, fp) for one float x in xp[0]…xp[-1] (lists, xp increasing; ``step``:
    xp's spacing when uniform, to find the cell without a search): the same value."""
    if x >= xp[-1]:
        return fp[-1]
    if step is None:
        j = bisect.bisect_right(xp, x) - 1
    else:
        j = min(int((x - xp[0]) / step), len(xp) - 2)
        while j > 0 and x < xp[j]:
            j -= 1
        while x >= xp[j + 1]:
            j += 1
    j = max(j, 0)
    return (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]) * (x - xp[j]) + fp[j]


@functools.lru_cache(maxsize=8)
def _knot_magnitudes(rates, knots):
    """The knots (array) and m(δ) − m_std(0) at them, 0 at the first (None without rates):
    the same for every picture of a mode, so made once (~4 µs of numpy a picture)."""
    k = np.array(knots, float)
    k.setflags(write=False)  # shared between calls
    if rates is None:
        return k, None
    at = np.concatenate(([0.0], np.cumsum(np.asarray(rates, float) * np.diff(k))))
    at.setflags(write=False)
    return k, at


def shadow_height(sun_zenith):
    """Height of the Earth's geometric shadow above the zenith, km: R·(sec δ − 1) for a Sun δ
    below the astronomical horizon (0 when it is above)."""
    d = np.minimum(np.maximum(np.asarray(sun_zenith, float) - 90.0, 0.0), 89.0)  # np.clip, faster
    return paper.EARTH_RADIUS_KM * (1.0 / np.cos(np.radians(d)) - 1.0)


def _zenith_F(scene):
    """The paper's F at the zenith per channel (S + (3,)). It does not read W3, so a scene and
    its :func:`without_nightglow` share it (a picture computes it once for both).

    :func:`~evkat.sky.paper.row_terms`, :func:`~evkat.sky.paper.cos_incidence` and
    :func:`~evkat.sky.paper.pixel_indicatrix` at θv = 0, Δφ = 0, with their compiled kernels
    called directly: the same values, without a Rows and the checks of angles that are 0 here
    (~14 → ~9 µs for a picture's scene, which a twilight picture above sea level pays twice).
    """
    s = scene
    if s.zenith_row is not None:  # scene_terms keeps the zenith's row terms (Z's)
        V2, zr, FR, FM, TA = s.zenith_row
    else:
        _, _, _, V2, zr, _, _, _, FR, FM, TA = paper._row_terms_array(
            np.zeros(s.sun_zenith.shape), s.altitude_km, s.dip, s.msR, s.msM, s.W1, s.W2, s.V0,
            s.V2_scale, s.CR, s.CM, s.R, s.M, s.TO)
    z = zr * (np.pi / 180.0)
    c = np.minimum(np.maximum(s.sin_sun * np.sin(z) + s.cos_sun * np.cos(z), -1.0), 1.0)
    return paper._pixel_F_array(c, np.minimum(V2, paper.NO_SHADOW), FR, FM, TA, s.g, s.d, s.MH,
                                s.Z, s.CTG)


def _zenith_channels(scene, F=None):
    """The zenith luminance per channel, cd/m² (S + (3,)); ``F``: :func:`_zenith_F` of the
    scene (or of one that differs only in W3), if the caller has it."""
    return paper.absolute_luminance(scene, _zenith_F(scene) if F is None else F)


def altitude_factor(scene, sea_level=None, *, zenith=None, sea_zenith=None):
    """Correction 2, per channel (S + (3,)): (Lz(H = 0)/Lz(H))^w, w = min(h/H, 1), h the shadow
    height (:func:`shadow_height`); 1 in daylight and at sea level. ``scene`` and ``sea_level``
    are the scattered-light scenes (no nightglow) at the observer's altitude and at 0 km;
    ``zenith``, ``sea_zenith``: Lz(H) and Lz(0), their zenith channels, if the caller has them
    (then only ``scene``'s Sun and altitude are read, and ``sea_level`` is not needed)."""
    H = scene.altitude_km
    own = _zenith_channels(scene) if zenith is None else zenith
    sea = _zenith_channels(sea_level) if sea_zenith is None else sea_zenith
    if np.ndim(H) == 0 and np.ndim(scene.sun_zenith) == 0:
        # One scene (a picture's): the same in floats, a fifth of the numpy's ~12 µs.
        H, d = float(H), min(max(float(scene.sun_zenith) - 90.0, 0.0), 89.0)
        if not H > 0.0:
            return np.ones(3)
        w = min(paper.EARTH_RADIUS_KM * (1.0 / math.cos(math.radians(d)) - 1.0) / H, 1.0)
        out = np.ones(3)
        for i in range(3):
            r = float(sea[i]) / float(own[i]) if float(own[i]) != 0.0 else math.inf
            if math.isfinite(r) and r > 0.0:
                out[i] = r ** w
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(H > 0.0, np.minimum(shadow_height(scene.sun_zenith) / H, 1.0), 0.0)
        ratio = np.where(np.isfinite(ratio := sea / own) & (ratio > 0.0), ratio, 1.0)
    return ratio ** w[..., None]


def sea_level_zenith(sun_zenith, *, turbidity=3.0, ozone_du=300.0, atmosphere=paper.EARTH,
                     floor=True):
    """Lz(H = 0): the paper's zenith luminance per channel at sea level, cd/m² (S + (3,)), the
    reference of correction 2 (:func:`altitude_factor`); with ``floor`` of its scattered light
    alone (W3 without the nightglow constant, as the mode's own floor replaces it)."""
    sea = paper.scene_terms(sun_zenith, altitude_km=0.0, turbidity=turbidity, ozone_du=ozone_du,
                            atmosphere=atmosphere)
    return _scattered_zenith(sea.W3, _zenith_F(sea), floor)


def _scattered_zenith(W3, F, floor):
    """1e4·W3·F, cd/m² (S + (3,)): the zenith luminance of a scene from its W3 and zenith F
    (:func:`_zenith_F`); with ``floor``, of the scattered light alone (W3 without its nightglow
    constant, as :func:`evkat.sky.moonlight.without_nightglow` gives it, without a new Scene)."""
    W = np.asarray(W3, float)
    return 1e4 * (np.maximum(W - NIGHTGLOW_W3, 0.0) if floor else W)[..., None] * F


#: :func:`_sea_level_zenith_at`'s table: its step in θs (degrees), the cells of one chunk (a
#: chunk is made on first use), and what a cell's cubic may be off by, as a share of the value,
#: at the points it is checked at before its moments are computed directly instead.
SEA_STEP_DEG = 0.05
SEA_CHUNK_CELLS = 40
SEA_TOLERANCE = 1e-7


def _sea_level_zenith_at(sun_zenith, turbidity, ozone_du, atmosphere, floor):
    """:func:`sea_level_zenith` for one Sun zenith angle θs > 90°, (3,): a picture of the
    twilight above sea level needs it, and the direct value costs a second scene (~75 µs, a
    tenth of the picture). So for each air it is tabulated in θs, every :data:`SEA_STEP_DEG`, a
    chunk of :data:`SEA_CHUNK_CELLS` cells at a time as pictures need them (one vectorised
    evaluation of 163 θs, ~0.9 ms), and interpolated cubically in its logarithm (4-point
    Lagrange). Each cell checks itself when its chunk is made: at its quarter, middle and
    three-quarter points the table must be within :data:`SEA_TOLERANCE` of the direct value
    in every channel, or the cell's θs are computed directly (the model's kinks in θs, e.g.
    at 91.0°, 91.8° and 92.35° for T = 3, and light that underflows to 0, from ~113°).
    tests/test_measured.py checks the table against the direct value at random θs and airs."""
    step = SEA_STEP_DEG * SEA_CHUNK_CELLS
    k = int((sun_zenith - 90.0) // step)
    logs, good = _sea_chunk(k, float(turbidity), float(ozone_du), atmosphere, bool(floor))
    f = (sun_zenith - 90.0 - k * step) / SEA_STEP_DEG
    cell = min(int(f), SEA_CHUNK_CELLS - 1)
    if not good[cell]:
        return sea_level_zenith(sun_zenith, turbidity=turbidity, ozone_du=ozone_du,
                                atmosphere=atmosphere, floor=floor)
    w = lagrange_terms(f - cell)  # in floats: the stacked weights' numpy costs 5 µs more
    return np.exp(w[0] * logs[cell] + w[1] * logs[cell + 1] + w[2] * logs[cell + 2]
                  + w[3] * logs[cell + 3])


@functools.lru_cache(maxsize=256)
def _sea_chunk(k, turbidity, ozone_du, atmosphere, floor):
    """Chunk k of :func:`_sea_level_zenith_at`'s table: (log Lz at the nodes 90° + (k·cells + i)·
    step, i = −1 … cells + 1, shape (cells + 3, 3); whether each cell passed its check)."""
    n = SEA_CHUNK_CELLS
    theta0 = 90.0 + k * n * SEA_STEP_DEG
    nodes = theta0 + np.arange(-1, n + 2) * SEA_STEP_DEG
    probes = (np.arange(n)[:, None] + np.array([0.25, 0.5, 0.75])[None, :]).ravel()
    air = dict(turbidity=turbidity, ozone_du=ozone_du, atmosphere=atmosphere, floor=floor)
    both = sea_level_zenith(np.minimum(np.r_[nodes, theta0 + probes * SEA_STEP_DEG], 180.0), **air)
    L, want = both[:nodes.size], both[nodes.size:].reshape(n, 3, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        logs = np.log(L)
        w = lagrange_weights(probes.reshape(n, 3) - np.arange(n)[:, None])  # (n, 3, 4)
        taps = logs[np.arange(n)[:, None] + np.arange(4)[None, :]]  # (n, 4, 3)
        est = np.exp(np.einsum("npt,ntc->npc", w, taps))
        off = np.abs(est / want - 1.0)
    good = np.all(np.isfinite(logs[np.arange(n)[:, None] + np.arange(4)]), axis=(1, 2)) & np.all(
        np.isfinite(off) & (off <= SEA_TOLERANCE), axis=(1, 2)) & (nodes[n + 2] <= 180.0)
    logs.setflags(write=False)
    return logs, good


@njit(cache=True)
def _lobe_exponent(cos_gamma, b, c, d):
    """b·cos γ′ + d·cos²γ′ − c·e^(−γ′/20°), γ′ = max(γ, :data:`LOBE_INNER_DEG`)."""
    gamma = max(math.acos(min(max(cos_gamma, -1.0), 1.0)) * (180.0 / math.pi), LOBE_INNER_DEG)
    cg = math.cos(gamma * (math.pi / 180.0))
    return b * cg + d * cg * cg - c * math.exp(-gamma / AUREOLE_SCALE_DEG)


# guvectorize with a scalar core, not vectorize: numba caches a gufunc's loop wrapper but
# builds a vectorize ufunc's again in every process (sky.paper.relative_air_mass says more).
@jit.lazy(guvectorize(["void(f8, f8, f8, f8, f8, f8[:])"], "(),(),(),(),()->()", cache=True))
def _lobe(cos_gamma, cos_sun, b, c, d, out):
    """The forward-lobe factor at cos γ, normalised at the zenith (γ = θs, cos θs given)."""
    out[0] = math.exp(_lobe_exponent(cos_gamma, b, c, d) - _lobe_exponent(cos_sun, b, c, d))


def shape_factor(sun_zenith, view_zenith, cos_gamma, horizon, lobe):
    """Corrections 5 and 6, normalised at the zenith (shape broadcast(...)):

    m0(θv)^a·exp[ℓ(γ) − ℓ(θs)],  ℓ(γ) = b·cos γ′ + d·cos²γ′ − c·e^(−γ′/20°),
    γ′ = max(γ, 15°)

    m0 the Rayleigh relative air mass (Section 3.6, limited to 75 as the paper does), γ the angle
    from the Sun, θs its zenith angle (the zenith's γ); ``lobe`` = (b, c, d). Within 15° of the
    Sun (the aureole, which the measurements leave out) the factor is held at its 15° value, so
    the paper's aureole keeps its shape. The horizon factor is computed on the view zenith
    angles as given (once per row), the lobe per direction (a compiled ufunc).
    """
    ts = np.asarray(sun_zenith, float)
    b, c, d = lobe
    m0 = np.minimum(paper.relative_air_mass(np.cos(np.radians(view_zenith)), 500.0), 75.0)
    lobe_f = _lobe(cos_gamma, np.cos(np.radians(ts)), float(b), float(c), float(d))
    return m0 ** float(horizon) * lobe_f


# ---------------------------------------------------------------------------------------------
# The sky


def check_params(params):
    """``params`` if it is a :class:`MeasuredSky`, else EvkatError."""
    if not isinstance(params, MeasuredSky):
        raise EvkatError(f"params must be an evkat.sky.measured.MeasuredSky, got {params!r}")
    return params


def _scattered(scene, view_zenith, delta_azimuth, params):
    """The paper's scattered light of ``scene``'s source, cd/m² (..., 3), with the shape
    corrections 5 and 6 about that source (the air's, whatever lights it)."""
    rows = paper.row_terms(scene, view_zenith)
    c = paper.cos_incidence(scene, rows, delta_azimuth)
    Y = paper.absolute_luminance(scene, paper.pixel_indicatrix(scene, rows, c))
    if params.horizon or any(params.lobe):
        Y = Y * shape_factor(scene.sun_zenith, view_zenith, c, params.horizon,
                             params.lobe)[..., None]
    return Y


def sunlight_channels(sun_zenith, view_zenith, delta_azimuth, *, altitude_km=0.0, turbidity=3.0,
                      ozone_du=300.0, atmosphere=paper.EARTH, params=MEASURED):
    """The measured mode's scattered sunlight per channel, cd/m² (..., 3), without any floor:

    Y_c = g_c·A_c·10^(−0.4·Δm(δ))·S(θv, γ)·1e4·(W3 − 10⁻⁵)·F_c

    with F the paper's indicatrix (Appendix), g the channel gains (4), A the altitude factor (2),
    Δm the twilight offset (3) and S the shape factor (5, 6) of the module docstring. The
    ``sun`` component for a sum of named components (:mod:`evkat.sky.glow`); with
    ``params.floor`` False the paper's W3 (its 10⁻⁵ floor included) is kept instead.
    Arguments as :func:`evkat.sky.paper.indicatrix`; ``params`` a :class:`MeasuredSky`.
    """
    check_params(params)
    air = dict(turbidity=turbidity, ozone_du=ozone_du, atmosphere=atmosphere)
    scene = paper.scene_terms(sun_zenith, altitude_km=altitude_km, **air)
    if params.floor:
        scene = without_nightglow(scene)
    Y = _scattered(scene, view_zenith, delta_azimuth, params)
    scale = np.asarray(params.gains, float) * 10.0 ** (
        -0.4 * twilight_offset(scene.sun_zenith, params.twilight))[..., None]
    if params.altitude_twilight and np.any(scene.altitude_km > 0.0) and np.any(scene.sun_zenith > 90.0):
        sea = paper.scene_terms(scene.sun_zenith, altitude_km=0.0, **air)
        scale = scale * altitude_factor(scene, without_nightglow(sea) if params.floor else sea)
    return Y * scale  # S + (3,) against broadcast(S, view) + (3,): numpy's right alignment


def measured_channels(sun_zenith, view_zenith, delta_azimuth, *, altitude_km=0.0, turbidity=3.0,
                      ozone_du=300.0, atmosphere=paper.EARTH, params=MEASURED):
    """Per-channel luminance (cd/m², shape broadcast(...) + (3,)) of the measured-sky mode:
    :func:`sunlight_channels` plus the natural night glow L_floor(θv) (correction 1, grey:
    :func:`evkat.sky.floor.natural_glow` with the extinction of the paper's air,
    :func:`evkat.sky.moonlight.paper_extinction`, the same luminance in each channel). With :data:`NONE`
    it is the paper's :func:`evkat.sky.paper.channel_luminance` exactly."""
    Y = sunlight_channels(sun_zenith, view_zenith, delta_azimuth, altitude_km=altitude_km,
                          turbidity=turbidity, ozone_du=ozone_du, atmosphere=atmosphere,
                          params=params)
    if not params.floor:
        return Y
    # On the view zenith angles as given (numpy broadcasts the sum): once per row, not per pixel.
    floor = _natural_floor(np.asarray(view_zenith, float), altitude_km, turbidity, ozone_du,
                           params.floor_zenith_mag)
    return Y + np.asarray(floor)[..., None]


def _natural_floor(view_zenith, altitude_km, turbidity, ozone_du, zenith_mag):
    """Correction 1's floor, cd/m²: :func:`natural_glow` with the extinction of the paper's
    air (:func:`~evkat.sky.moonlight.paper_extinction`), as :func:`evkat.sky.glow.night_sky`
    uses for the same floor."""
    return natural_glow(view_zenith, zenith_mag=zenith_mag,
                        extinction=paper_extinction(altitude_km, turbidity, ozone_du),
                        altitude_km=altitude_km)


def moonlight_channels(moon_zenith, view_zenith, delta_azimuth, moon_magnitude, *,
                       altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=paper.EARTH,
                       params=MEASURED):
    """The measured mode's moonlight per channel, cd/m² (..., 3), without any floor:

    Y_c = g_c·S(θv, γm)·1e4·(W3m − 10⁻⁵)·F_c(θm, θv, φv − φm)·10^(−0.4·(V_moon − V_sun))·C_c

    the paper's model driven by the Moon (:func:`evkat.sky.moonlight.paper_moonlight_channels`)
    with the corrections that belong to the air, whatever source lights it: the channel gains g
    (4) and the shape factor S (5, 6) about the Moon (its zenith angle θm, the angle γm from it).
    Corrections 2 and 3 are the Sun's twilight below the horizon and do not apply: a Moon below
    the horizon lights nothing that counts (its W3 falls to 0 a few degrees down). Arguments as
    :func:`evkat.sky.moonlight.paper_moonlight_channels`; ``params`` a :class:`MeasuredSky`.
    """
    check_params(params)
    scene = without_nightglow(paper.scene_terms(moon_zenith, altitude_km=altitude_km,
                                                turbidity=turbidity, ozone_du=ozone_du,
                                                atmosphere=atmosphere))
    Y = _scattered(scene, view_zenith, delta_azimuth, params)
    colour = np.asarray(params.gains, float) * MOON_COLOUR
    return Y * (np.asarray(moon_sun_ratio(moon_magnitude))[..., None] * colour)


# ---------------------------------------------------------------------------------------------
# For pictures: the mode as per-row and per-picture terms on top of the paper's F


#: Degree of each of the lobe's two polynomials in w = √(1 − |cos γ′|) (:func:`lobe_polynomial`).
LOBE_DEGREE = 10  # lobe_factor's Horner steps are written out for exactly this degree
#: Length of :attr:`PictureTerms.lobe`: the coefficients of the two polynomials.
LOBE_TERMS = 2 * (LOBE_DEGREE + 1)
#: Largest relative error allowed of the pictures' lobe against the formula (checked when made):
#: 100 times below what rounding the fitted coefficients to 4 decimals moves the lobe by (5e-5)
#: and 8 000 times below an 8-bit step (4e-3), so the pictures still equal the array API to 1e-6.
#: Degree 10 (2.1e-7 for MEASURED) rather than 12 (3.6e-8, which met 1e-7): the 800×200 loop
#: 0.550 → 0.530 ms (the 22 coefficients, not 26, leave the vector registers to the kernel).
LOBE_POLYNOMIAL_TOLERANCE = 5e-7


class PictureTerms(NamedTuple):
    """The measured mode for one picture (one scene), on top of the paper's indicatrix F:

    F_measured,c = F_c·gain[c]·row_shape[k]·lobe(cos γ) + row_floor[k]

    in the paper's indicatrix units (luminance / (1e4·W3), W3 the paper's), for the rows k of
    the view zenith angles given; lobe(cos γ) by :func:`lobe_factor` of ``lobe``. The gain
    per channel is scene-wide (corrections 2, 3, 4 and the floor's bookkeeping) and the row's
    shape one number (5 and the lobe's normalisation): a renderer carries 3 + 1 numbers per
    row, not 3 per row (:attr:`row_gain` is their product).

    ``exposure``: the mode's own brightness scale relative to the paper's, s = Lz,measured /
    Lz,paper (photometric zenith luminances of the Sun's sky, each with its own floor; colour
    gains left out, :func:`exposure_scale`). A picture exposed like the paper's (its F over
    1e4·W3) divides its F by s: the paper's W3 falls abruptly just after sunset, where the
    mode's twilight (corrections 2, 3) does not, and F over the paper's W3 alone would brighten
    for minutes after sunset."""

    gain: np.ndarray  # (3,)
    row_shape: np.ndarray  # (n,)
    row_floor: np.ndarray  # (n,)
    lobe: tuple  # (LOBE_TERMS,) floats: lobe_polynomial of the coefficients
    exposure: float = 1.0

    @property
    def row_gain(self) -> np.ndarray:
        """gain[c]·row_shape[k], (n, 3)."""
        return self.gain[None, :] * self.row_shape[:, None]


def picture_terms(sun_zenith, view_zenith, *, altitude_km=0.0, turbidity=3.0, ozone_du=300.0,
                  atmosphere=paper.EARTH, params=MEASURED, scene=None) -> PictureTerms:
    """:class:`PictureTerms` of one scene (scalars) for the view zenith angles ``view_zenith``
    (1-D, degrees): what a renderer needs to draw the measured mode with the paper's kernels
    (the same values as :func:`indicatrix` with ``model="measured"``, the lobe a polynomial).
    ``scene``: the paper's :func:`~evkat.sky.paper.scene_terms` of these arguments, if the caller
    has it (it is not computed again)."""
    air = dict(turbidity=turbidity, ozone_du=ozone_du, atmosphere=atmosphere)
    if scene is None:
        scene = paper.scene_terms(sun_zenith, altitude_km=altitude_km, **air)
    tv = np.asarray(view_zenith, float)
    W3 = float(scene.W3)
    ts = float(scene.sun_zenith)
    # The scene-wide factors of sunlight_channels, divided by the paper's 1e4·W3: the
    # brightness ones (2, 3 and the floor's bookkeeping), then the colour gains (4).
    grey = 1.0  # the grey factors (numpy on (3,) arrays costs ~1 µs an operation here)
    if ts > 90.0 and params.twilight is not None:
        grey = 10.0 ** (-0.4 * float(twilight_offset(ts, params.twilight)))
    if params.floor:
        grey *= max(W3 - NIGHTGLOW_W3, 0.0) / W3
    bright = grey
    Fz = _zenith_F(scene)  # the zenith's F, for correction 2 and the exposure alike
    if params.altitude_twilight and float(scene.altitude_km) > 0.0 and ts > 90.0:
        bright = bright * altitude_factor(
            scene, zenith=_scattered_zenith(W3, Fz, params.floor),
            sea_zenith=_sea_level_zenith_at(ts, turbidity, ozone_du, atmosphere, params.floor))
    gain = np.asarray(params.gains, float) * bright
    shape, floor = _rows(tv, float(scene.altitude_km), turbidity, ozone_du, params)
    row_floor = floor / (1e4 * W3) if params.floor else np.zeros(tv.shape)
    zenith_floor = (_zenith_floor(float(scene.altitude_km), float(turbidity), float(ozone_du),
                                  float(params.floor_zenith_mag)) if params.floor else 0.0)
    return PictureTerms(gain, shape * _lobe_norm(ts, params), row_floor,
                        lobe_polynomial(*(float(v) for v in params.lobe)),
                        exposure_scale(scene, bright, zenith_floor,
                                       zenith=_zenith_channels(scene, Fz)))


def exposure_scale(scene, brightness, zenith_floor, *, zenith=None):
    """s = Lz,measured / Lz,paper for the Sun's sky of ``scene`` (the paper's Scene, one scene):

    s = [Σc wc·bc·Lz,c + L_floor(0)] / Σc wc·Lz,c

    Lz the paper's zenith channels (its W3 with the nightglow constant), b the mode's
    scene-wide brightness factors per channel (corrections 2, 3 and W3's constant dropped), w
    the luminance weights and L_floor(0) the mode's zenith floor, cd/m². The colour gains (4)
    and the shape (5, 6, 1 at the zenith) are left out: they change the colour and the pattern,
    not how bright the scene is. 1 − s is ~1e-5 in daylight; in twilight s is the mode's
    twilight against the paper's (:class:`PictureTerms`). ``zenith``: Lz, if the caller has it."""
    Lz = _zenith_channels(scene) if zenith is None else zenith
    paper_z = float(Lz @ paper.LUMA_WEIGHTS)
    if not paper_z > 0.0:
        return 1.0
    return (float((np.asarray(brightness) * Lz) @ paper.LUMA_WEIGHTS) + float(zenith_floor)) / paper_z


def moonlight_picture_terms(moon_zenith, moon_magnitude, view_zenith, picture_W3, *,
                            altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=paper.EARTH,
                            params=MEASURED, scene=None) -> PictureTerms:
    """:class:`PictureTerms` of the mode's moonlight (:func:`moonlight_channels`) on top of the
    paper's F of the Moon's scene, in the units of a picture whose paper W3 is ``picture_W3``
    (the Sun's scene's, so that the two sources share one exposure): the gain
    g_c·(W3m − 10⁻⁵)/W3·10^(−0.4·(V_moon − V_sun))·C_c, the row shape m0(θv)^a·e^(−ℓ(θm)), the
    lobe about the Moon by :func:`lobe_factor`, no floor (the whole sky's floor is counted once,
    apart).
    ``scene``: the paper's scene of the Moon as the source, if the caller has it."""
    if scene is None:
        scene = paper.scene_terms(moon_zenith, altitude_km=altitude_km, turbidity=turbidity,
                                  ozone_du=ozone_du, atmosphere=atmosphere)
    tv = np.asarray(view_zenith, float)
    gain = (np.asarray(params.gains, float) * MOON_COLOUR * float(moon_sun_ratio(moon_magnitude))
            * max(float(scene.W3) - NIGHTGLOW_W3, 0.0) / float(picture_W3))
    shape, _ = _rows(tv, float(scene.altitude_km), turbidity, ozone_du, params)
    return PictureTerms(gain, shape * _lobe_norm(float(scene.sun_zenith), params),
                        np.zeros(tv.shape), lobe_polynomial(*(float(v) for v in params.lobe)))


@functools.lru_cache(maxsize=16)
def _zenith_floor(altitude_km, turbidity, ozone_du, floor_zenith_mag):
    """The natural floor at the zenith, cd/m² (correction 1, :func:`natural_glow` at θv = 0 with
    the paper's air's extinction): it depends on the air only, so it is cached (~25 µs a
    picture otherwise)."""
    return float(_natural_floor(0.0, altitude_km, turbidity, ozone_du, floor_zenith_mag))


def _rows(view_zenith, altitude_km, turbidity, ozone_du, params):
    """The picture's per-row terms that do not depend on the source: the horizon factor
    m0(θv)^a (correction 5) and the natural floor L_floor(θv), cd/m² (correction 1), for 1-D
    view zenith angles; cached by the angles' bytes (a time-lapse or a server draws the same
    rows frame after frame: :func:`natural_glow` alone is a third of the mode's per-picture
    cost in daylight)."""
    tv = np.ascontiguousarray(view_zenith, dtype=np.float64)
    return _rows_cached(tv.tobytes(), float(altitude_km), float(turbidity), float(ozone_du),
                        float(params.horizon), float(params.floor_zenith_mag))


@functools.lru_cache(maxsize=16)
def _rows_cached(tv_bytes, altitude_km, turbidity, ozone_du, horizon, floor_zenith_mag):
    tv = np.frombuffer(tv_bytes, dtype=np.float64)
    m0 = np.minimum(paper.relative_air_mass(np.cos(np.radians(tv)), 500.0), 75.0)
    floor = _natural_floor(tv, altitude_km, turbidity, ozone_du, floor_zenith_mag)
    out = (m0 ** horizon, np.asarray(floor, dtype=np.float64))
    for a in out:
        a.setflags(write=False)  # shared between pictures
    return out


def _lobe_norm(source_zenith, params):
    """e^(−ℓ(θsrc)): the lobe's normalisation at the zenith (γ = the source's zenith angle), a
    scene constant, so it goes into the row gains and the lobe polynomial depends on the
    coefficients only (made once)."""
    b, c, d = (float(v) for v in params.lobe)
    return math.exp(-_lobe_exponent(math.cos(math.radians(source_zenith)), b, c, d))


_INNER_RAD = math.radians(LOBE_INNER_DEG)
#: √(1 − cos 15°): the smallest w on the Sun's side (γ′ ≥ 15°).
_INNER_W = math.sqrt(1.0 - LOBE_INNER_COS)


def _lobe_w(cos_gamma):
    """w = √(1 − |cos γ′|), cos γ′ = min(cos γ, cos 15°), as :func:`lobe_factor` computes it:
    the square root in float32 (numpy arrays; the variable of :func:`lobe_polynomial`)."""
    cg = np.minimum(np.clip(np.asarray(cos_gamma, float), -1.0, 1.0), LOBE_INNER_COS)
    return cg, np.sqrt((1.0 - np.abs(cg)).astype(np.float32)).astype(np.float64)


@functools.lru_cache(maxsize=8)
def lobe_polynomial(b, c, d):
    """The unnormalised lobe exp ℓ(γ′) (:func:`shape_factor`), γ′ = max(γ, 15°), as two
    polynomials of degree :data:`LOBE_DEGREE` in w = √(1 − |cos γ′|): one for the Sun's half of
    the sky (cos γ′ ≥ 0, w = √(1 − cos γ′) = √2·sin(γ′/2), 15° ≤ γ′ ≤ 90°), one for the
    anti-Sun's (cos γ′ < 0, w = √(1 + cos γ′) = √2·cos(γ′/2)), each the Chebyshev interpolant
    of the formula on its interval (numpy.polynomial.Chebyshev.interpolate) in power form in w,
    lowest coefficient first; :data:`LOBE_TERMS` floats, the Sun's half first.

    Why two halves in w: γ = 2·asin(w/√2) is analytic in w except at w = √2, so on each half
    (w ≤ 1) the interpolants converge fast (2.1e-7 at degree 10, 3.6e-8 at 12 for
    :data:`MEASURED`), where one polynomial in √(1 − cos γ) stalls at 3e-5 (degree 16: the
    branch point at γ = 180° sits on its interval's end) and one in cos γ is still 9e-4 at
    degree 16 (the branch point at γ = 0 is 0.034 from the 15° end). And why w at all: one
    square root and Horner's rule are vectorisable arithmetic without an arccos, where the
    renderer's loops would otherwise read a table (a gather the compiler does not vectorise)
    or call acos and exp (scalar libm calls: numba has no SVML).

    Checked when made against the formula at 20 001 angles and both ends, evaluated as
    :func:`lobe_factor` does (its float32 square root included): an error above
    :data:`LOBE_POLYNOMIAL_TOLERANCE` (coefficients far from any fit) is an EvkatError."""
    from numpy.polynomial import Chebyshev, Polynomial, polynomial

    def exact(cos_g):
        g = np.maximum(np.arccos(np.clip(cos_g, -1.0, 1.0)), _INNER_RAD)
        return np.exp(b * np.cos(g) + d * np.cos(g) ** 2 - c * np.exp(-np.degrees(g) / AUREOLE_SCALE_DEG))

    def power(f, lo):
        cheb = Chebyshev.interpolate(f, LOBE_DEGREE, domain=[lo, 1.0])
        return cheb.convert(kind=Polynomial, domain=[-1.0, 1.0]).coef  # power series in w

    sun = power(lambda w: exact(1.0 - w * w), _INNER_W)
    anti = power(lambda w: exact(w * w - 1.0), 0.0)
    x = np.r_[np.cos(np.linspace(0.0, math.pi, 20001)), -1.0, 1.0]
    cg, w = _lobe_w(x)
    got = np.where(cg >= 0.0, polynomial.polyval(w, sun), polynomial.polyval(w, anti))
    with np.errstate(over="ignore", invalid="ignore"):
        err = float(np.max(np.abs(got / exact(x) - 1.0)))
    if not err <= LOBE_POLYNOMIAL_TOLERANCE:
        raise EvkatError(f"lobe coefficients {(b, c, d)} are too steep for the pictures' lobe "
                         f"polynomial (error {err:.1e}); allowed: an error of at most "
                         f"{LOBE_POLYNOMIAL_TOLERANCE:g}")
    return tuple(float(v) for v in np.r_[sun, anti])


@njit(inline="always", cache=True)
def lobe_factor(poly, cos_gamma):
    """The (unnormalised) lobe factor exp ℓ(γ′) at cos γ from :attr:`PictureTerms.lobe`
    (:func:`lobe_polynomial`): cos γ held at cos 15° within 15° of the source,
    w = √(1 − |cos γ′|), then Horner's rule on the half's coefficients, written out so that the
    compiled loops vectorise it (the half chosen per coefficient: a blend, no branch). The
    square root is float32's: the per-pixel kernel's own square root and three divisions
    already keep the divider busy, and a float64 one cost as much again (a test loop of
    800×200's half: 0.206 ms without a lobe, 0.246 with this one, 0.282 with the old float64
    arccos); its error (relative 1e-7 in w) moves the lobe by under 3e-8, counted in the check
    of :func:`lobe_polynomial`. To 2.1e-7 of the formula for :data:`MEASURED`, under
    :data:`LOBE_POLYNOMIAL_TOLERANCE` for any coefficients :func:`lobe_polynomial` accepts."""
    cg = min(max(cos_gamma, -1.0), LOBE_INNER_COS)
    w = float(math.sqrt(np.float32(1.0 - abs(cg))))
    sun = cg >= 0.0  # else the anti-Sun's half: the second 11 coefficients
    p = poly[10] if sun else poly[21]
    p = p * w + (poly[9] if sun else poly[20])
    p = p * w + (poly[8] if sun else poly[19])
    p = p * w + (poly[7] if sun else poly[18])
    p = p * w + (poly[6] if sun else poly[17])
    p = p * w + (poly[5] if sun else poly[16])
    p = p * w + (poly[4] if sun else poly[15])
    p = p * w + (poly[3] if sun else poly[14])
    p = p * w + (poly[2] if sun else poly[13])
    p = p * w + (poly[1] if sun else poly[12])
    return p * w + (poly[0] if sun else poly[11])


# The written-out Horner steps above read poly[10] … poly[0] and poly[21] … poly[11]: a
# different degree must rewrite them.
assert LOBE_DEGREE == 10, "lobe_factor's Horner steps are written for degree 10"


# ---------------------------------------------------------------------------------------------
# One choice for every sky function: model="paper" | "measured"


def channel_luminance(sun_zenith, view_zenith, delta_azimuth, *, model="paper", params=MEASURED,
                      **kwargs):
    """Per-channel luminance, cd/m² (..., 3), of the chosen ``model`` ("paper": the Appendix
    exactly, :func:`evkat.sky.paper.channel_luminance`; "measured": :func:`measured_channels`)."""
    if check_model(model) == "paper":
        return paper.channel_luminance(sun_zenith, view_zenith, delta_azimuth, **kwargs)
    return measured_channels(sun_zenith, view_zenith, delta_azimuth, params=params, **kwargs)


def luminance(sun_zenith, view_zenith, delta_azimuth, *, model="paper", params=MEASURED, **kwargs):
    """Photometric luminance, cd/m², of the chosen ``model`` (0.2125·R + 0.7154·G + 0.0721·B)."""
    return channel_luminance(sun_zenith, view_zenith, delta_azimuth, model=model, params=params,
                             **kwargs) @ paper.LUMA_WEIGHTS


def zenith_luminance(sun_zenith, *, model="paper", params=MEASURED, **kwargs):
    """Zenith luminance, cd/m², of the chosen ``model`` for (arrays of) Sun zenith angles."""
    return luminance(sun_zenith, 0.0, 0.0, model=model, params=params, **kwargs)


def indicatrix(sun_zenith, view_zenith, delta_azimuth, *, model="paper", params=MEASURED,
               **kwargs):
    """The dimensionless sky the renderer tone-maps: the paper's F in paper mode; in measured
    mode the luminance divided by the paper's 1e4·W3 (so both modes share one exposure scale)."""
    if check_model(model) == "paper":
        return paper.indicatrix(sun_zenith, view_zenith, delta_azimuth, **kwargs)
    scene = paper.scene_terms(sun_zenith, **{k: v for k, v in kwargs.items()
                                              if k in ("altitude_km", "turbidity", "ozone_du",
                                                       "atmosphere")})
    Y = measured_channels(sun_zenith, view_zenith, delta_azimuth, params=params, **kwargs)
    return Y / (1e4 * scene.W3[..., None])


__all__ = ["MODELS", "PREDICTION_MODEL", "OZONE_SOURCE", "check_model", "MeasuredSky", "MEASURED", "NONE",
           "standard_twilight_mag", "twilight_offset", "shadow_height", "altitude_factor", "shape_factor",
           "PictureTerms", "picture_terms", "moonlight_picture_terms", "lobe_polynomial", "lobe_factor", "sunlight_channels", "measured_channels",
           "moonlight_channels", "channel_luminance", "luminance", "zenith_luminance", "indicatrix"]
