"""The paper's semi-analytical single-pass clear/turbid sky model.

Every equation here is one of the Appendix of the paper (``sky-model-paper.txt``, restated in
``equations.md``); section numbers refer to the paper. Nothing is precomputed and nothing is
integrated numerically. The code follows the Appendix's refresh column:

- :func:`scene_terms` holds what depends on the Sun, the observer and the atmosphere only
  (air masses in the Sun's direction, Mie coefficients, twilight coefficients, ...).
- :func:`row_terms` adds what depends on the view zenith angle θv (view air masses, two-stream
  transmittances, scatter ratio, Rayleigh indicatrix, Venus-belt scale). The per-row equations
  are written once, in the scalar kernel :func:`row_F` (compiled with numba): :func:`row_terms`
  maps it over arrays, the renderer inlines it into its row loop.
- :func:`cos_incidence` and :func:`pixel_indicatrix` add what depends on the azimuth too
  (the incidence angle γ, phase functions, Mie indicatrix, aureole, Sun disc). The per-pixel
  equations are written once, in the scalar kernel :func:`pixel_F` (compiled with numba):
  :func:`pixel_indicatrix` maps it over arrays, the renderer inlines it into its loops.

:func:`indicatrix`, :func:`luminance` and the renderer all use these same pieces, so each
equation has exactly one implementation. ``docs/model.md`` maps every Appendix variable to the
name that computes it and lists the choices made where the paper is silent.

Conventions: angles in degrees; azimuths from north through east; altitudes in km; zenith
angles may exceed 90° (Sun below the horizon, view below the astronomical horizon of an elevated
observer). The three colour channels are R, G, B (680, 550, 440 nm), always on the last axis.
All inputs broadcast against each other with the usual numpy rules.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import guvectorize, njit

from ..errors import EvkatError, check_range
from .. import jit  # first: numba caches these kernels where evkat/jit.py says

EARTH_RADIUS_KM = 6371.0
#: Highest observer altitude accepted, km. The model's exponential layers are thin air above
#: this (the Kármán line); the paper's examples go to 20 km.
MAX_ALTITUDE_KM = 100.0
#: CIE/ITU weights that turn per-channel values into one photometric value (Section 3.15).
LUMA_WEIGHTS = np.array([0.2125, 0.7154, 0.0721])

_RAD = math.pi / 180.0


# --------------------------------------------------------------------------------------------
# The atmosphere


@dataclass(frozen=True)
class Atmosphere:
    """The composition of an atmosphere: the coefficients the model takes as constants.

    Attributes
    ----------
    name : str
        A label for printing.
    rayleigh : tuple of 3 floats
        Rayleigh attenuation coefficients R(λ) for R, G, B: the vertical optical depth of the
        molecular layer at sea level (Section 3.3: 0.04, 0.09, 0.25).
    ozone_per_du : tuple of 3 floats
        Ozone absorption per Dobson unit, O(λ)/DU (Section 3.10: 5e-5, 5e-5, 5e-6).
    mie : tuple of 3 floats or None
        Fixed Mie coefficients M(λ) (Mars, Section 5). ``None`` derives them from the turbidity
        with the dynamic Ångström exponent of Section 3.11.
    rayleigh_indicatrix : bool
        False sets the Rayleigh indicatrix FR to zero (Mars: the gas is too thin to scatter,
        but R(λ) still attenuates).
    has_ozone : bool
        False disables ozone absorption (DU = 0) whatever ozone is asked for.
    albedo : float
        The aerosol single-scatter albedo ωM in (0, 1] (Section 3.10): 0.9 by default; about
        0.95 rural, 0.75 urban, 0.98 maritime. FM is proportional to 3·ωM.
    """

    name: str = "Earth"
    rayleigh: tuple = (0.04, 0.09, 0.25)
    ozone_per_du: tuple = (5e-5, 5e-5, 5e-6)
    mie: tuple | None = None
    rayleigh_indicatrix: bool = True
    has_ozone: bool = True
    albedo: float = 0.9

    def __post_init__(self):
        if not (isinstance(self.albedo, (int, float)) and 0.0 < self.albedo <= 1.0):
            raise EvkatError(f"albedo must be a single-scatter albedo in (0, 1], got {self.albedo!r}")

    def with_albedo(self, albedo: float) -> "Atmosphere":
        """The same atmosphere with another aerosol single-scatter albedo ωM."""
        try:
            value = float(albedo)
        except (TypeError, ValueError):
            raise EvkatError(f"albedo must be a single-scatter albedo in (0, 1], got {albedo!r}") from None
        return dataclasses.replace(self, albedo=value)


#: The paper's Earth atmosphere (its defaults give exactly the paper's numbers).
EARTH = Atmosphere()
#: The Martian adaptation of Section 5: no Rayleigh indicatrix, no ozone, R = 0.1,
#: M = (0.25, 0.2, 0.15).
MARS = Atmosphere(
    name="Mars",
    rayleigh=(0.1, 0.1, 0.1),
    ozone_per_du=(0.0, 0.0, 0.0),
    mie=(0.25, 0.2, 0.15),
    rayleigh_indicatrix=False,
    has_ozone=False,
)
#: Aerosol single-scatter albedos named in Section 3.10.
ALBEDOS = {"default": 0.9, "rural": 0.95, "urban": 0.75, "maritime": 0.98}


# --------------------------------------------------------------------------------------------
# Input checks


def horizon_dip(altitude_km):
    """Dip of the horizon Δe in degrees for an observer at ``altitude_km`` (Section 3.7).

    cos Δe = 6371 / (6371 + H).
    """
    h = check_range("altitude_km", altitude_km, 0.0, MAX_ALTITUDE_KM, f"0 to {MAX_ALTITUDE_KM:g} km")
    return np.degrees(np.arccos(EARTH_RADIUS_KM / (EARTH_RADIUS_KM + h)))


def check_view_zenith(view_zenith, altitude_km=0.0):
    """``view_zenith`` as an array, checked against 0…90°+Δe (the dipped horizon)."""
    top = 90.0 + horizon_dip(altitude_km)
    arr = check_range("view_zenith", view_zenith, 0.0, np.inf, "0 to 90°+dip degrees")
    if (arr > top + 1e-9).any():
        raise EvkatError(
            f"view_zenith = {arr[arr > top + 1e-9].flat[0]:g} is below the horizon; allowed: 0 to "
            f"{float(np.max(top)):.4g} degrees (90° plus the horizon dip at this altitude)"
        )
    return arr


# --------------------------------------------------------------------------------------------
# Air masses (Sections 3.6, 3.7, 3.13)


# The two array kernels below are guvectorize with scalar cores, which broadcast as ufuncs do:
# numba caches a gufunc's loop wrapper with its kernel, but builds a vectorize ufunc's wrapper
# with LLVM again in every process (40-60 ms each, in every later `evkat tonight`).
@jit.lazy(guvectorize(["void(f8, f8, f8[:])"], "(),()->()", cache=True))
def relative_air_mass(cos_zenith, ratio, out):
    """Homogeneous spherical air mass m0(θ) = √(r²cos²θ + 2r + 1) − r·cosθ (Section 3.6).

    ``ratio`` r is Earth radius over layer height: 500 Rayleigh, 1500 Mie, 125 ozone. A numpy
    (generalized) ufunc of the two, built on its first call (:func:`evkat.jit.lazy`); compiled
    code (:func:`row_F`) calls the scalar kernel ``_relative_air_mass``.
    """
    out[0] = _relative_air_mass(cos_zenith, ratio)


@njit(cache=True)
def _relative_air_mass(cos_zenith, ratio):
    return math.sqrt(ratio * ratio * cos_zenith * cos_zenith + 2.0 * ratio + 1.0) - ratio * cos_zenith


@jit.lazy(guvectorize(["void(f8, f8, f8[:])"], "(),()->()", cache=True))
def tangent_height(altitude_km, zenith_deg, out):
    """Altitude corrected for a ray below the astronomical horizon, km (Sections 3.7, 3.13).

    H if cos θ > 0, else H + 6371 − 6371/sin θ: the height of the ray's lowest point above
    sea level (negative for the Sun once it is below the dipped horizon, θs > 90° + Δe: the
    straight line to the Sun then passes −Hs km below sea level; W1 and W2 turn that depth
    into darkness). A numpy (generalized) ufunc of the two, built on its first call
    (:func:`evkat.jit.lazy`); compiled code (:func:`row_F`) calls the scalar kernel
    ``_tangent_height``.
    """
    out[0] = _tangent_height(altitude_km, zenith_deg)


@njit(cache=True)
def _tangent_height(altitude_km, zenith_deg):
    z = zenith_deg * (math.pi / 180.0)
    if math.cos(z) > 0.0:
        return altitude_km
    return altitude_km + EARTH_RADIUS_KM - EARTH_RADIUS_KM / math.sin(z)


# --------------------------------------------------------------------------------------------
# Per scene


@dataclass(frozen=True)
class Scene:
    """The per-scene terms of the Appendix. Scalars have the scene's shape S, per-channel terms
    S + (3,). Build with :func:`scene_terms`."""

    atmosphere: Atmosphere
    sun_zenith: np.ndarray
    altitude_km: np.ndarray
    cos_sun: np.ndarray
    sin_sun: np.ndarray
    dip: np.ndarray  # Δe, degrees
    Hs: np.ndarray  # tangent height in the Sun's direction, km
    msR: np.ndarray
    msM: np.ndarray
    mO: np.ndarray
    R: np.ndarray  # (3,)
    M: np.ndarray  # S+(3,)
    MH: np.ndarray
    d: np.ndarray  # multi-scatter degrader
    g: np.ndarray  # Mie anisotropy
    tau_sR: np.ndarray
    tau_sM: np.ndarray
    tau_O: np.ndarray
    TO: np.ndarray  # e^(−τO): the ozone transmittance shared by ŤA and S, S+(3,)
    W1: np.ndarray
    W2: np.ndarray
    W3: np.ndarray
    V0: np.ndarray  # Venus-belt shadow threshold, degrees
    V1: np.ndarray
    V2_scale: np.ndarray  # V1/(1 − cos V0) when V0 < 0 (V2 = V2_scale·sin(91°+Δe−θv)), else 0
    CTG: np.ndarray  # deep-twilight cutoff
    CR: np.ndarray  # 21/(3+d), the Rayleigh indicatrix's factor (0 without one: Mars)
    CM: np.ndarray  # 3·ωM·(1−g²)/(3+d+2dg²), the Mie phase normalisation times 3ωM
    Z: np.ndarray  # zenith Rayleigh floor, S+(3,)
    #: The row terms at θv = 0 that Z comes from (V2, refracted zenith, FR, FM, ŤA: the
    #: row kernel's outputs 3, 4, 8, 9, 10), kept for whoever needs the zenith's F.
    zenith_row: tuple = field(default=None, repr=False, compare=False)

    @property
    def sun_transmittance(self):
        """Ťs = e^(−τO − τsR − τsM), per channel (Section 3.12)."""
        return np.exp(-self.tau_O - self.tau_sR - self.tau_sM)


def scene_terms(sun_zenith, *, altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=EARTH):
    """Compute the per-scene terms of the Appendix.

    Parameters
    ----------
    sun_zenith : array_like
        Sun's astronomical (airless) zenith angle θs, degrees, 0…180.
    altitude_km : array_like
        Observer altitude H above sea level, km, 0…100.
    turbidity : array_like
        Ineichen–Linke turbidity T ≥ 1 (1: no aerosols; 3: clear temperate sky). Ignored for
        an atmosphere with fixed Mie coefficients (Mars).
    ozone_du : array_like
        Ozone column, Dobson units, ≥ 0 (Section 3.10). Ignored for an atmosphere without
        ozone (Mars).
    atmosphere : Atmosphere
        :data:`EARTH` (default), :data:`MARS`, or your own.

    Returns
    -------
    Scene
    """
    if not isinstance(atmosphere, Atmosphere):
        raise EvkatError(f"atmosphere must be an evkat.sky.Atmosphere (EARTH, MARS, ...), got {atmosphere!r}")
    ts = check_range("sun_zenith", sun_zenith, 0.0, 180.0, "0 to 180 degrees")
    H = check_range("altitude_km", altitude_km, 0.0, MAX_ALTITUDE_KM, f"0 to {MAX_ALTITUDE_KM:g} km")
    T = check_range("turbidity", turbidity, 1.0, np.inf, "a finite number >= 1 (1 = pure Rayleigh)")
    if _any_inf(T):
        raise EvkatError("turbidity is infinite; allowed: a finite number >= 1 (1 = pure Rayleigh)")
    DU = check_range("ozone_du", ozone_du, 0.0, np.inf, "a finite number of Dobson units >= 0")
    if _any_inf(DU):
        raise EvkatError("ozone_du is infinite; allowed: a finite number of Dobson units >= 0")
    if not atmosphere.has_ozone:
        DU = np.zeros_like(DU)

    # One scene (every input a number): the air-mass and tangent-height kernels are called
    # directly, the same compiled code as their ufuncs without a ufunc call's ~3–6 µs each.
    one = ts.ndim == 0 and H.ndim == 0 and T.ndim == 0 and DU.ndim == 0
    zs = ts * _RAD
    cos_s, sin_s = np.cos(zs), np.sin(zs)
    dip = horizon_dip(H)
    if one:
        jit.target_ready()  # maybe the process's first numba code: set up without scipy's BLAS probe
        Hs = np.float64(_tangent_height(float(H), float(ts)))
        air_mass = lambda c, r: np.float64(_relative_air_mass(float(c), r))  # noqa: E731
    else:
        Hs = tangent_height(H, ts)
        air_mass = relative_air_mass
    # The Sun's air masses are limited after the altitude factor (Section 3.13).
    with np.errstate(over="ignore"):
        msR = np.minimum(air_mass(cos_s, 500.0) * np.exp(-Hs / 8.4), 75.0)
        msM = np.minimum(air_mass(cos_s, 1500.0) * np.exp(-Hs / 1.2), 200.0)
        mO = np.minimum(air_mass(cos_s, 125.0) * np.exp(-Hs / 40.0), 25.0)

    R = np.asarray(atmosphere.rayleigh, dtype=float)
    O = np.asarray(atmosphere.ozone_per_du, dtype=float) * DU[..., None]
    if atmosphere.mie is None:
        MG = 0.06 * (T - 2.0 + 1.0 / T)  # Section 3.11
    else:
        MG = np.full(np.shape(T), float(atmosphere.mie[1]))
    MH = MG * np.exp(-H / 1.2)
    d = 0.94 * np.exp(-MH)  # Section 3.10
    g = d * np.exp(-0.02 * msM)
    if atmosphere.mie is None:
        k = 0.89 - 0.11 * g  # dynamic Ångström exponent (Section 3.11)
        M = (np.array([MG * k, MG, MG / k]) if one
             else np.stack(np.broadcast_arrays(MG * k, MG, MG / k), axis=-1))
    else:
        M = np.broadcast_to(np.asarray(atmosphere.mie, dtype=float), np.shape(g) + (3,))

    tau_sR = R * msR[..., None]
    tau_sM = M * msM[..., None]
    tau_O = O * mO[..., None]

    W1 = 0.03 * np.maximum(-Hs, 0.0)  # Section 3.13
    W2 = 0.03 * W1 * W1
    W3 = np.exp(0.3 - 0.05 * msR - 1.7 * W1) + 1e-5
    V0 = 89.0 - dip - ts  # Section 3.14
    V1 = (2.0 + dip) / 120.0
    shadow = V0 < 0.0
    with np.errstate(divide="ignore", invalid="ignore"):  # V0 = 0 casts no shadow
        V2_scale = np.where(shadow, V1 / (1.0 - np.cos(V0 * _RAD)), 0.0)
    CTG = 0.002 * np.exp(-H / 8.4)
    CR = 21.0 / (3.0 + d) if atmosphere.rayleigh_indicatrix else np.zeros_like(d)
    CM = 3.0 * atmosphere.albedo * (1.0 - g * g) / (3.0 + d + 2.0 * d * g * g)

    shape = () if one else np.broadcast_shapes(ts.shape, H.shape, T.shape, DU.shape)
    TO = np.exp(-tau_O)
    # Z = FR at θv = 0: the zenith Rayleigh term, without the Venus division (row_terms's
    # kernel on the terms it reads, so that the Scene is built once).
    zenith_row = _row_terms_array(np.zeros(shape), H, dip, msR, msM, W1, W2, V0, V2_scale, CR,
                                  CM, R, M, TO)
    Z = zenith_row[8]
    terms = dict(sun_zenith=ts, altitude_km=H, cos_sun=cos_s, sin_sun=sin_s, dip=dip, Hs=Hs,
                 msR=msR, msM=msM, mO=mO, MH=MH, d=d, g=g, W1=W1, W2=W2, W3=W3, V0=V0, V1=V1,
                 V2_scale=V2_scale, CTG=CTG, CR=CR, CM=CM)
    channels = dict(M=M, tau_sR=tau_sR, tau_sM=tau_sM, tau_O=tau_O, TO=TO)
    if one:  # each term a read-only view into one array (27 arrays made read-only cost ~15 µs)
        terms = dict(zip(terms, _read_only(list(terms.values()))))
        channels = dict(zip(channels, _read_only(list(channels.values()))))
    else:  # each term broadcast to the scene's shape (a read-only view)
        terms = {k: _broadcast(a, shape) for k, a in terms.items()}
        channels = {k: _broadcast(a, shape + (3,)) for k, a in channels.items()}
    return Scene(atmosphere=atmosphere, R=R, Z=Z, **terms, **channels,
                 zenith_row=tuple(zenith_row[i] for i in (3, 4, 8, 9, 10)))


def _read_only(arrays):
    """Read-only views, one per element of ``arrays`` (all of one shape), into one new array."""
    a = np.array(arrays)
    a.flags.writeable = False
    return [a[i, ...] for i in range(len(arrays))]


def _any_inf(a):
    """Whether the float array ``a`` holds an infinity (math's test for one number: numpy's
    isinf().any() costs ~2 µs a call)."""
    return math.isinf(float(a)) if a.ndim == 0 else bool(np.isinf(a).any())


def _broadcast(a, shape):
    """``np.broadcast_to(a, shape)``: a read-only view of ``a`` with that shape. A term that has
    the shape already (every term of a single scene) skips numpy's general routine, whose ~2 µs
    a call, 27 calls, were a third of a one-scene :func:`scene_terms`."""
    a = np.asarray(a)
    if a.shape != shape:
        return np.broadcast_to(a, shape)
    v = a.view()
    v.flags.writeable = False
    return v


# --------------------------------------------------------------------------------------------
# Per row


@dataclass(frozen=True)
class Rows:
    """The per-row terms of the Appendix: shape broadcast(S, view) and that + (3,)."""

    view_zenith: np.ndarray
    Hv: np.ndarray
    mvR: np.ndarray
    mvM: np.ndarray
    tau_vR: np.ndarray
    tau_vM: np.ndarray
    S: np.ndarray  # scatter ratio with the twilight terms
    FR: np.ndarray  # Rayleigh indicatrix (before the Venus division)
    FM_row: np.ndarray  # CM·τvM·ŤM·S: the Mie indicatrix without its angular factor
    TA: np.ndarray  # aureole transmittance ŤA
    V2: np.ndarray  # Venus-belt vertical scale (inf when the Earth casts no shadow)
    refracted_zenith: np.ndarray  # θv + ζ, ζ = mvR/57 (Section 3.8), degrees


class RowScene(NamedTuple):
    """The scene terms :func:`row_F` reads, as floats (:class:`Scene`'s names; R, M and TO are
    (R, G, B) tuples). A numba-typed named tuple: compiled code reads its fields by name.
    Build one for a single scene with :func:`row_scene`."""

    altitude_km: float
    dip: float
    msR: float
    msM: float
    W1: float
    W2: float
    V0: float
    V2_scale: float
    CR: float
    CM: float
    R: tuple
    M: tuple
    TO: tuple


class RowChannel(NamedTuple):
    """One channel's per-row terms from :func:`row_F` (:class:`Rows`' names)."""

    tau_vR: float
    tau_vM: float
    S: float
    FR: float
    FM_row: float
    TA: float


class RowValues(NamedTuple):
    """The per-row terms :func:`row_F` returns for one view direction (:class:`Rows`' names);
    ``channels`` holds a :class:`RowChannel` for R, G and B."""

    Hv: float
    mvR: float
    mvM: float
    V2: float
    refracted_zenith: float
    channels: tuple


def _channels(a):
    return tuple(np.asarray(a, dtype=float).reshape(3).tolist())  # Python floats, one call


def row_scene(scene: Scene) -> RowScene:
    """The :class:`RowScene` of a single (scalar) scene, for :func:`row_F`."""
    f = float
    return RowScene(f(scene.altitude_km), f(scene.dip), f(scene.msR), f(scene.msM), f(scene.W1),
                    f(scene.W2), f(scene.V0), f(scene.V2_scale), f(scene.CR), f(scene.CM),
                    _channels(scene.R), _channels(scene.M), _channels(scene.TO))


@njit(inline="always", cache=True)
def _row_channel(R, M, mvR, mvM, rR, rM, fS, TO, CR, CM):
    """One channel's row terms (see :func:`row_F`)."""
    tau_vR, tau_vM = R * mvR, M * mvM
    tau_v = tau_vR + tau_vM
    # Scatter ratio with ozone and the twilight indicatrix (3.9, 3.10, 3.13):
    # (1 − e^(−τvR−τvM))/(7τvR + τvM)·e^(−τO − W1/mvR − W2); e^(−τO) is the scene's TO.
    S = -math.expm1(-tau_v) / (7.0 * tau_vR + tau_vM) * TO * fS
    # Two-stream transmittances (3.10): ŤR = 2/(2 + √τvR·√τsR), ŤM = e^(−√τvM·√τsM/6), with
    # √τv·√τs = R·√(mvR·msR) (and M·√(mvM·msM)): rR, rM are the root air masses.
    FR = CR * tau_vR * 2.0 / (2.0 + R * rR) * S
    FM = CM * tau_vM * math.exp(-M * rM / 6.0) * S
    return RowChannel(tau_vR, tau_vM, S, FR, FM, TO * math.exp(-tau_v))


@njit(inline="always", cache=True)
def row_F(tv, s):
    """The Appendix's per-row terms for one apparent view zenith angle ``tv`` (degrees).

    ``s`` is the scene's :class:`RowScene`. Returns a :class:`RowValues`. This scalar function
    is the one implementation of the per-row equations (Sections 3.6–3.14): :func:`row_terms`
    maps it over arrays and the renderer inlines it into its row loops.
    """
    cos_v = math.cos(tv * (math.pi / 180.0))
    Hv = _tangent_height(s.altitude_km, tv)
    # View air masses (3.6), limited before the altitude factor (3.7, 3.13).
    mvR = min(_relative_air_mass(cos_v, 500.0), 75.0) * math.exp(-Hv / 8.4)
    mvM = min(_relative_air_mass(cos_v, 1500.0), 200.0) * math.exp(-Hv / 1.2)
    fS = math.exp(-s.W1 / mvR - s.W2)
    rR, rM = math.sqrt(mvR * s.msR), math.sqrt(mvM * s.msM)
    # Venus-belt vertical scale (3.14): ∞ when the Earth casts no shadow (V0 ≥ 0).
    V2 = s.V2_scale * math.sin((91.0 + s.dip - tv) * (math.pi / 180.0)) if s.V0 < 0.0 else math.inf
    R, M, TO = s.R, s.M, s.TO
    return RowValues(Hv, mvR, mvM, V2, tv + mvR / 57.0, (
        _row_channel(R[0], M[0], mvR, mvM, rR, rM, fS, TO[0], s.CR, s.CM),
        _row_channel(R[1], M[1], mvR, mvM, rR, rM, fS, TO[1], s.CR, s.CM),
        _row_channel(R[2], M[2], mvR, mvM, rR, rM, fS, TO[2], s.CR, s.CM)))


@jit.lazy(guvectorize(["void(f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8[:], f8[:], "
                       "f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], "
                       "f8[:], f8[:])"],
                      "(),(),(),(),(),(),(),(),(),(),(),(n),(n),(n)"
                      "->(),(),(),(),(),(n),(n),(n),(n),(n),(n)", cache=True))
def _row_terms_array(tv, H, dip, msR, msM, W1, W2, V0, V2_scale, CR, CM, R, M, TO,
                     Hv, mvR, mvM, V2, zr, tau_vR, tau_vM, S, FR, FM, TA):
    r = row_F(tv, RowScene(H, dip, msR, msM, W1, W2, V0, V2_scale, CR, CM, (R[0], R[1], R[2]),
                           (M[0], M[1], M[2]), (TO[0], TO[1], TO[2])))
    Hv[0], mvR[0], mvM[0], V2[0], zr[0] = r.Hv, r.mvR, r.mvM, r.V2, r.refracted_zenith
    for c in range(3):
        ch = r.channels[c]
        tau_vR[c], tau_vM[c], S[c], FR[c], FM[c], TA[c] = (ch.tau_vR, ch.tau_vM, ch.S, ch.FR,
                                                            ch.FM_row, ch.TA)


def row_terms(scene: Scene, view_zenith, *, checked=True) -> Rows:
    """Compute the per-row terms for apparent view zenith angles ``view_zenith`` (degrees).

    ``view_zenith`` broadcasts against the scene's shape; it must lie in 0…90°+Δe. The terms:
    view air masses mvR, mvM limited before the altitude factor (Sections 3.6, 3.7, 3.13),
    two-stream transmittances ŤR, ŤM and the aureole's ŤA (3.10, 3.12), the scatter ratio S
    with ozone and the twilight terms (3.9, 3.10, 3.13), the Rayleigh indicatrix FR (3.10; zero
    when the atmosphere has none, Section 5) and the Venus-belt scale V2 (3.14): :func:`row_F`
    over arrays.
    """
    tv = check_view_zenith(view_zenith, scene.altitude_km) if checked else np.asarray(view_zenith, float)
    Hv, mvR, mvM, V2, zr, tau_vR, tau_vM, S, FR, FM, TA = _row_terms_array(
        tv, scene.altitude_km, scene.dip, scene.msR, scene.msM, scene.W1, scene.W2, scene.V0,
        scene.V2_scale, scene.CR, scene.CM, scene.R, scene.M, scene.TO)
    return Rows(view_zenith=_broadcast(tv, Hv.shape), Hv=Hv, mvR=mvR, mvM=mvM,
                tau_vR=tau_vR, tau_vM=tau_vM, S=S, FR=FR, FM_row=FM, TA=TA, V2=V2,
                refracted_zenith=zr)


# --------------------------------------------------------------------------------------------
# Per pixel


def cos_incidence(scene: Scene, rows: Rows, delta_azimuth):
    """cos γ between the refracted view direction and the Sun (Section 3.8).

    cos γ = sin θs·sin(θv+ζ)·cos(φv−φs) + cos θs·cos(θv+ζ), clipped to [−1, 1] against rounding.
    """
    z = rows.refracted_zenith * _RAD
    dphi = check_range("delta_azimuth", delta_azimuth, -np.inf, np.inf, "any finite angle in degrees")
    if _any_inf(dphi):
        raise EvkatError("delta_azimuth is infinite; allowed: any finite angle in degrees")
    c = scene.sin_sun * np.sin(z) * np.cos(dphi * _RAD) + scene.cos_sun * np.cos(z)
    return np.minimum(np.maximum(c, -1.0), 1.0)  # np.clip's values; np.clip costs ~5 µs more


#: Stand-in for V2 = ∞ (no Earth shadow) in the compiled per-pixel kernel: s/(1+s) with
#: s = 1e300 ± 1 is exactly 1.0 in float64 (the Appendix's V = 1), and no infinity reaches
#: the renderer's fast-math loops.
NO_SHADOW = 1e300


class PixelScene(NamedTuple):
    """The scene terms :func:`pixel_F` reads, as floats (:class:`Scene`'s names; Z is an
    (R, G, B) tuple). Build one for a single scene with :func:`pixel_scene`."""

    g: float
    d: float
    MH: float
    Z: tuple
    CTG: float


def pixel_scene(scene: Scene) -> PixelScene:
    """The :class:`PixelScene` of a single (scalar) scene, for :func:`pixel_F`."""
    return PixelScene(float(scene.g), float(scene.d), float(scene.MH), _channels(scene.Z),
                      float(scene.CTG))


@njit(inline="always", cache=True)
def pixel_F(c, V2, FR, FM, TA, p):
    """F (R, G, B) for one direction: the Appendix's per-pixel terms, for one pixel.

    ``c`` is cos γ (clipped to [−1, 1] here too), ``V2`` the row's Venus-belt scale
    (:data:`NO_SHADOW` for ∞), ``FR``, ``FM``, ``TA`` the row's Rayleigh indicatrix, Mie
    indicatrix without its angular factor and aureole transmittance as (R, G, B) tuples, ``p``
    the scene's :class:`PixelScene`. This scalar function is the one implementation of the
    per-pixel equations: numba inlines it into the renderer's loops and
    :func:`pixel_indicatrix` maps it over arrays.
    """
    g, d = p.g, p.d
    c = min(max(c, -1.0), 1.0)
    # Venus belt (3.14): 1/V = s/(1+s), s = max(V2 + cos γ, 0); 0 in the shadow.
    s = max(V2 + c, 0.0)
    inv_V = s / (1.0 + s)
    # Phase function (3.10, 3.13): d on the solar side, g on the anti-solar side.
    psi = 1.0 + (d if c >= 0.0 else g) * c * c
    # Cornette–Shanks angular factor of FM (3.10): (1 + g² − 2g·cos γ)^−1.5.
    q = 1.0 + g * g - 2.0 * g * c
    PM = 1.0 / (q * math.sqrt(q))
    # Aureole, or the limb-darkened disc where cos γ > 0.99999 (3.12). The max() only keeps
    # the side not taken finite: 1 − c ≥ 1e-5 wherever the aureole is used.
    PA = p.MH * g / 10.0 / max(1.0 - c, 1e-5) if c <= 0.99999 else 7.2e9 * c - 7.19988e9
    # F = [max(FR/V, Z, CTG) + FM + FA]·Ψ (3.14).
    Z, CTG = p.Z, p.CTG
    F0 = (max(max(FR[0] * inv_V, Z[0]), CTG) + FM[0] * PM + TA[0] * PA) * psi
    F1 = (max(max(FR[1] * inv_V, Z[1]), CTG) + FM[1] * PM + TA[1] * PA) * psi
    F2 = (max(max(FR[2] * inv_V, Z[2]), CTG) + FM[2] * PM + TA[2] * PA) * psi
    return F0, F1, F2


@jit.lazy(guvectorize(["void(f8, f8, f8[:], f8[:], f8[:], f8, f8, f8, f8[:], f8, f8[:])"],
                      "(),(),(n),(n),(n),(),(),(),(n),()->(n)", cache=True))
def _pixel_F_array(c, V2, FR, FM, TA, g, d, MH, Z, CTG, F):
    F[0], F[1], F[2] = pixel_F(c, V2, (FR[0], FR[1], FR[2]), (FM[0], FM[1], FM[2]),
                               (TA[0], TA[1], TA[2]),
                               PixelScene(g, d, MH, (Z[0], Z[1], Z[2]), CTG))


def pixel_indicatrix(scene: Scene, rows: Rows, cos_gamma):
    """The total indicatrix F per channel from the row terms and cos γ (Appendix, per pixel).

    F = [max(FR/V, Z, CTG) + FM + FA]·Ψ (Section 3.14), with the Venus-belt coefficient V
    (3.14), the zenith floor Z (3.14) and deep-twilight cutoff CTG (3.13), the phase function
    Ψ (d on the solar side, g on the anti-solar side: 3.10, 3.13), the Cornette–Shanks Mie
    indicatrix FM (3.10), and the aureole/limb-darkened Sun disc FA (3.12): :func:`pixel_F`
    over arrays. Dimensionless, shape broadcast(rows, cos_gamma) + (3,).
    """
    c = np.asarray(cos_gamma, dtype=float)
    return _pixel_F_array(c, np.minimum(rows.V2, NO_SHADOW), rows.FR, rows.FM_row, rows.TA,
                          scene.g, scene.d, scene.MH, scene.Z, scene.CTG)


# --------------------------------------------------------------------------------------------
# The public functions


def indicatrix(sun_zenith, view_zenith, delta_azimuth, *, altitude_km=0.0, turbidity=3.0,
               ozone_du=300.0, atmosphere=EARTH):
    """Total scatter indicatrix F (R, G, B) of the sky in a view direction (Appendix).

    Parameters
    ----------
    sun_zenith : array_like
        Sun's astronomical zenith angle θs, degrees (0…180; > 90 below the horizon).
    view_zenith : array_like
        Apparent view zenith angle θv, degrees, 0 … 90 + Δe (Δe: horizon dip at the altitude).
    delta_azimuth : array_like
        View azimuth minus Sun azimuth φv − φs, degrees (periodic).
    altitude_km, turbidity, ozone_du, atmosphere
        See :func:`scene_terms`.

    Returns
    -------
    ndarray, shape ``broadcast(sun_zenith, view_zenith, delta_azimuth, ...) + (3,)``
        F per channel: dimensionless; the luminance is 1e4·W3·F cd/m² (:func:`luminance`), the
        displayed pixel is a tone map of F (Section 3.15).
    """
    scene = scene_terms(sun_zenith, altitude_km=altitude_km, turbidity=turbidity,
                        ozone_du=ozone_du, atmosphere=atmosphere)
    rows = row_terms(scene, view_zenith)
    return pixel_indicatrix(scene, rows, cos_incidence(scene, rows, delta_azimuth))


def channel_luminance(sun_zenith, view_zenith, delta_azimuth, **kwargs):
    """Absolute luminance of each channel Y = 1e4·W3·F, cd/m², shape as :func:`indicatrix`.

    Section 3.13: W3 scales the displayed indicatrix to the measured twilight brightness.
    """
    scene = scene_terms(sun_zenith, **kwargs)
    rows = row_terms(scene, view_zenith)
    F = pixel_indicatrix(scene, rows, cos_incidence(scene, rows, delta_azimuth))
    return absolute_luminance(scene, F)


def absolute_luminance(scene: Scene, F):
    """Y = 1e4·W3·F per channel, cd/m², for indicatrix values ``F`` of ``scene``."""
    return 1e4 * scene.W3[..., None] * F


def luminance(sun_zenith, view_zenith, delta_azimuth, **kwargs):
    """Photometric sky luminance in cd/m²: 0.2125·Y(R) + 0.7154·Y(G) + 0.0721·Y(B).

    Same arguments as :func:`indicatrix`; the result has its shape without the channel axis.
    """
    return channel_luminance(sun_zenith, view_zenith, delta_azimuth, **kwargs) @ LUMA_WEIGHTS


def zenith_luminance(sun_zenith, **kwargs):
    """Luminance of the zenith sky, cd/m², for (arrays of) Sun zenith angles (Table 1 of
    Section 3.13 measures it in twilight)."""
    return luminance(sun_zenith, 0.0, 0.0, **kwargs)


def sun_color(sun_zenith, *, altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=EARTH):
    """Normalised RGB tint of the Sun disc vs = 255·Ťs/Ťs(R) (Section 3.12), shape S + (3,).

    As written, this assumes red is the least attenuated channel (the paper's footnote 7). That
    holds on Earth up to about 20 km; on Mars (M(B) < M(R)) and above ~50 km with ozone (which
    absorbs red more than blue, and the air is too thin to redden) G and B exceed 255: clip or
    rescale before using it as a byte colour.
    """
    Ts = scene_terms(sun_zenith, altitude_km=altitude_km, turbidity=turbidity, ozone_du=ozone_du,
                     atmosphere=atmosphere).sun_transmittance
    return 255.0 * Ts / Ts[..., :1]


# --------------------------------------------------------------------------------------------
# Turbidity and visibility (Section 3.11)

#: Meteorological range of an aerosol-free atmosphere (T = 1), km.
MAX_RANGE_KM = 4.7 / 0.017


def meteorological_range(turbidity):
    """Meteorological range Rm in km for an Ineichen–Linke turbidity (Section 3.11).

    From Koschmieder's k·Rm = 3.9 at 520 nm: M(G) = 4.7/Rm − 0.017, with
    M(G) = 0.06·(T − 2 + 1/T); so Rm = 4.7 / (M(G) + 0.017). T = 1 gives the aerosol-free
    276 km. (The paper's rougher correlation T·Rm ≈ 65 is not used, so that this function and
    :func:`turbidity_from_range` are exact inverses.)
    """
    T = check_range("turbidity", turbidity, 1.0, np.inf, "a finite number >= 1")
    if np.isinf(T).any():
        raise EvkatError("turbidity is infinite; allowed: a finite number >= 1")
    return 4.7 / (0.06 * (T - 2.0 + 1.0 / T) + 0.017)


def turbidity_from_range(range_km):
    """Ineichen–Linke turbidity for a meteorological range (visibility) in km (Section 3.11).

    Inverts :func:`meteorological_range`: M(G) = 4.7/Rm − 0.017, then T − 2 + 1/T = M(G)/0.06,
    taking the root T ≥ 1.
    """
    Rm = check_range("visibility (range_km)", range_km, 1e-9, MAX_RANGE_KM + 1e-9,
                  f"more than 0 and at most {MAX_RANGE_KM:.0f} km (the aerosol-free range)")
    c = np.maximum(4.7 / Rm - 0.017, 0.0) / 0.06 + 2.0
    return (c + np.sqrt(c * c - 4.0)) / 2.0
