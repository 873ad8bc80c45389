"""Sky pictures: the equirectangular panorama and the fisheye of Section 4, and the tone maps of
Section 3.15.

The physics is :mod:`evkat.sky`: :func:`evkat.sky.scene_terms` once per picture and
:func:`evkat.sky.row_F`, the model's per-row kernel (which :func:`evkat.sky.row_terms` maps
over arrays), once per distinct view zenith angle (a panorama row, a fisheye radius). Per
pixel, the loops here compute cos γ and call :func:`evkat.sky.pixel_F`, the model's own
per-pixel kernel (which :func:`evkat.sky.pixel_indicatrix` maps over arrays), compiled once
with the loops' flags (:func:`_pixel_F`), inlined into them by LLVM and fused with the tone
map, because evaluating it with numpy temporaries is ten times slower than the paper's
JavaScript budget allows. ``tests/test_render.py`` checks
that the float pictures equal :func:`evkat.sky.indicatrix` in the same directions to 1e-12
relative. The compiled loops are cached where :mod:`evkat.jit` says, in a folder named by a
hash of this file and the model's, so an edit to either never meets old machine code.

Orientation
-----------
- :func:`panorama`: azimuth increases from left to right (north, east, south, west, as seen
  from inside the sky dome), centred on the Sun's azimuth unless ``center_azimuth`` is given;
  the top row looks at the zenith (or, zoomed, at the top of the field), the bottom row at the
  dipped horizon 90° + Δe.
- :func:`fisheye`: a polar equidistant view looking up, as a fisheye photograph pointed at the
  zenith: zenith at the centre, the dipped horizon on the circle, **north up and east on the
  left**. Pixels outside the circle are black (transparent with ``alpha=True``).
- :func:`environment_map`: a full-sphere 2:1 equirectangular map for 3D and game engines, left
  edge north, centre south; the ground below the dipped horizon is black (the model has no
  ground).

Pixel values: with a tone map the result is 8-bit RGB, shape (height, width, 3); with
``tone=None`` it is the float indicatrix F per channel (multiply by 1e4·W3 for cd/m²,
:func:`evkat.sky.absolute_luminance`).

Stars, planets and the Moon (``objects=``) are a separate pass, :mod:`evkat.pictures.objects`,
over the float picture before it is shown; ``display=`` picks the paper's tone maps or the
camera and eye modes of :mod:`evkat.pictures.display`. Either renders the sky in float first.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .. import jit  # noqa: F401 - before numba compiles: Evkat's cache folder
from .. import sky
from ..errors import EvkatError
from . import display as _display
from . import objects as _objects
from ..sky.measured import LOBE_TERMS, lobe_factor as _lobe_factor

#: Tone maps of Section 3.15 and their default brightness B.
TONES = {"linear": 150.0, "srgb": 150.0, "reinhard": 300.0, "soft": 300.0}
_TONE_CODE = {"linear": 0, "srgb": 1, "reinhard": 2, "soft": 3}
#: The Reinhard (2002) key: the display value the log-average luminance is mapped to.
DEFAULT_KEY = 0.18
#: Largest picture accepted, pixels (a 16384×4096 panorama); beyond it memory runs out.
MAX_PIXELS = 16384 * 4096

# fastmath (reassociation, contraction, approximate reciprocals; no NaN/inf: the loops see
# none, see _row_arrays) and numpy's error model (no ZeroDivisionError checks) let LLVM vectorise
# the per-pixel loops; both are needed, measured in benchmarks/bench_render.py. nogil lets other
# Python threads (a web server's) run while a picture is computed.
_JIT = dict(cache=True, fastmath=True, error_model="numpy", nogil=True)
_NO_SHADOW = sky.NO_SHADOW

# The columns of the packed row terms (_row_arrays), named: sin and cos of the refracted view
# zenith angle θv + ζ, V2, then FR, FM_row and ŤA for R, G, B.
_SIN_Z, _COS_Z, _V2, _FR, _FM, _TA = 0, 1, 2, 3, 6, 9
_ROW_WIDTH = 12


# --------------------------------------------------------------------------------------------
# The per-pixel combination is evkat.sky.pixel_F (Appendix, "per pixel"), compiled here once
# with the loops' fast-math flags and called by them.


@njit(**_JIT)
def _pixel_F(c, V2, FR, FM, TA, p):
    """sky.pixel_F, compiled once as a function of its own that the loops below call: LLVM
    inlines it into each of their pixel loops (which vectorise as before), while numba's own
    inlining (sky.pixel_F is inline="always") copied and re-typed its IR at every call site,
    most of a first run's compile time."""
    return sky.pixel_F(c, V2, FR, FM, TA, p)


@njit(**_JIT)
def _lobe(poly, c):
    """sky.measured.lobe_factor, called as :func:`_pixel_F` is, for the same reason."""
    return _lobe_factor(poly, c)


# Called, not inlined: once a row its loops run alone, vectorised all the same; inlined into
# each of its four callers it cost compile time on a first run (0.3–0.7 s) for no speed
# (benchmarks/bench_render.py: the same minima, 0.75 and 2.06 ms).
@njit(**_JIT)
def _tone_row(b0, b1, b2, n, kind, B, h):
    """Vividness then the tone map of Section 3.15, in place on n values per channel.

    F′(R) = F(R)·{[F(R)/F(G) − 1]·h + 1}, F′(G) = F(G), F′(B) likewise; then linear B·F′,
    sRGB, Reinhard B·F′/(1+F′) or soft Reinhard B·F′/(1 + B·F′/256).
    """
    if h != 0.0:
        for j in range(n):
            b0[j] = b0[j] * ((b0[j] / b1[j] - 1.0) * h + 1.0)
            b2[j] = b2[j] * ((b2[j] / b1[j] - 1.0) * h + 1.0)
    for b in (b0, b1, b2):
        if kind == 2:
            for j in range(n):
                b[j] = B * b[j] / (1.0 + b[j])
        elif kind == 3:
            for j in range(n):
                b[j] = B * b[j] / (1.0 + B * b[j] / 256.0)
        elif kind == 0:
            for j in range(n):
                b[j] = B * b[j]
        else:
            for j in range(n):
                v = b[j]
                # max() keeps the unused branch's power of a negative number out of fast math.
                b[j] = (B * 12.92 * v if v <= 0.0031308
                        else B * (1.055 * max(v, 0.0031308) ** (5.0 / 12.0) - 0.055))


@njit(inline="always", **_JIT)
def _byte(v):
    """A display value clipped to 0…255 and rounded to the nearest integer."""
    return np.uint8(min(max(v, 0.0), 255.0) + 0.5)


@njit(inline="always", **_JIT)
def _store(out, i, j0, b0, b1, b2, n, toned):
    """Interleave n values per channel into out[i, j0:j0+n] (bytes when ``toned``).

    Through the row's flat view: the three stores at 3j, 3j + 1, 3j + 2 are then one interleaved
    group that LLVM vectorises; with o[j, c] the row's strides are run-time values and it does
    not (800×200 bytes: 0.30 → 0.13 ms, benchmarks/bench_render.py's loops)."""
    o = out[i].reshape(-1)
    if toned:  # the test outside the loops: inside, it kept them scalar
        for j in range(n):
            k = 3 * (j0 + j)
            o[k], o[k + 1], o[k + 2] = _byte(b0[j]), _byte(b1[j]), _byte(b2[j])
    else:
        for j in range(n):
            k = 3 * (j0 + j)
            o[k], o[k + 1], o[k + 2] = b0[j], b1[j], b2[j]


# --------------------------------------------------------------------------------------------
# The light of a picture: one or two sources and a floor. A source (a _Light: the Sun, or the
# Moon of the whole night sky) is the paper's F of its own scene, from its packed row terms
# (_row_arrays), times a scene-wide gain per channel (1 × 3), a per-row shape (rows, or 1 when
# the same for every row) and, in the measured mode, the lobe about it (sky.measured.lobe_factor
# of cos γ); the floor is grey, per row (rows, or 1). Per pixel: F = floor + Σ gain·shape·
# [lobe(cos γ)]·F_source; per row and per pixel group a fisheye gathers two numbers (the shape,
# the floor), not 3 + 3. The paper's Sun-only picture is gain 1, shape 1, floor 0: 0 + 1·F, the
# paper's F to 4e-16 (fast math's contractions
# differ in the last bit; the 8-bit pictures are the same bytes). A loop of its own for it,
# writing F directly, measured no faster (0.546 against 0.543 ms for the 800×200 loop).


@njit(inline="always", **_JIT)
def _at(a, r):
    """Row r of a per-row array, or its only row (a term the same for every row)."""
    return a[r if a.shape[0] > 1 else 0]


@njit(inline="always", **_JIT)
def _row_source(b0, b1, b2, n, i, cos_dphi, src, lobe, add, fl):
    """One source on the first n pixels of panorama row i: b = floor + its light, or with
    ``add`` b += its light; with the lobe (a polynomial, vectorised with the kernel in one
    loop). An unused source leaves the floor (or, with ``add``, b as it is)."""
    if not src.use:
        if not add:
            for j in range(n):
                b0[j], b1[j], b2[j] = fl, fl, fl
        return
    row = src.rows[i]
    a, b = src.sin * row[_SIN_Z], src.cos * row[_COS_Z]
    V2 = row[_V2]
    FR = (row[_FR], row[_FR + 1], row[_FR + 2])
    FM = (row[_FM], row[_FM + 1], row[_FM + 2])
    TA = (row[_TA], row[_TA + 1], row[_TA + 2])
    g, sh = src.gain[0], _at(src.shape, i)
    g0, g1, g2 = g[0] * sh, g[1] * sh, g[2] * sh
    f0 = f1 = f2 = fl
    p = src.p
    if src.lobe:
        for j in range(n):
            c = a * cos_dphi[j] + b
            s0, s1, s2 = _pixel_F(c, V2, FR, FM, TA, p)
            w = _lobe(lobe, c)
            b0[j] = (b0[j] if add else f0) + g0 * w * s0
            b1[j] = (b1[j] if add else f1) + g1 * w * s1
            b2[j] = (b2[j] if add else f2) + g2 * w * s2
    else:
        for j in range(n):
            s0, s1, s2 = _pixel_F(a * cos_dphi[j] + b, V2, FR, FM, TA, p)
            b0[j] = (b0[j] if add else f0) + g0 * s0
            b1[j] = (b1[j] if add else f1) + g1 * s1
            b2[j] = (b2[j] if add else f2) + g2 * s2


@njit(**_JIT)
def _panorama_loop(out, toned, kind, B, h, mirror, first, cos_dphi1, half1, second, cos_dphi2,
                   floor, lobe):
    """Rows × columns, the sources ``first`` and ``second`` (_Light) with their columns'
    cos(φv − φsource). With ``mirror`` (every source evaluated is symmetric about the picture's
    centre) only the left half is computed and copied to the right; else with ``half1`` the
    first source alone is, and copied within the row before the second is added."""
    rows, width = out.shape[0], out.shape[1]
    ncol = (width + 1) // 2 if mirror else width
    n1 = (width + 1) // 2 if half1 else ncol
    b0, b1, b2 = np.empty(ncol), np.empty(ncol), np.empty(ncol)
    for i in range(rows):
        fl = _at(floor, i)
        # One call site for both sources: _row_source's loops are inlined (and compiled) once.
        for s in range(2):
            _row_source(b0, b1, b2, n1 if s == 0 else ncol, i, cos_dphi1 if s == 0 else cos_dphi2,
                        first if s == 0 else second, lobe, s == 1, fl)
            if s == 0:
                for j in range(n1, ncol):
                    k = width - 1 - j
                    b0[j], b1[j], b2[j] = b0[k], b1[k], b2[k]
        if toned:
            _tone_row(b0, b1, b2, ncol, kind, B, h)
        _store(out, i, 0, b0, b1, b2, ncol, toned)
        o = out[i]
        for j in range(ncol, width):
            k = width - 1 - j
            o[j, 0], o[j, 1], o[j, 2] = o[k, 0], o[k, 1], o[k, 2]


@njit(inline="always", **_JIT)
def _disc_source(b0, b1, b2, m, P, Q, go, an, ae, cn, ce, src, lobe, add):
    """:func:`_row_source` on m gathered fisheye pixels: P the source's gathered row terms, Q
    row go its gathered shape and row 2 the floor, (an, ae) the pixels' azimuth vectors and
    (cn, ce) the source's (signs flipped for a mirror image)."""
    if not src.use:
        if not add:
            for k in range(m):
                b0[k], b1[k], b2[k] = Q[2, k], Q[2, k], Q[2, k]
        return
    s, co, p = src.sin, src.cos, src.p
    g = src.gain[0]
    g0, g1, g2 = g[0], g[1], g[2]
    if src.lobe:
        for k in range(m):
            c = s * P[_SIN_Z, k] * (an[k] * cn + ae[k] * ce) + co * P[_COS_Z, k]
            F0, F1, F2 = _gathered_F(c, P, k, p)
            w = _lobe(lobe, c) * Q[go, k]
            f = Q[2, k]
            b0[k] = (b0[k] if add else f) + g0 * w * F0
            b1[k] = (b1[k] if add else f) + g1 * w * F1
            b2[k] = (b2[k] if add else f) + g2 * w * F2
    else:
        for k in range(m):
            F0, F1, F2 = _gathered_F(
                s * P[_SIN_Z, k] * (an[k] * cn + ae[k] * ce) + co * P[_COS_Z, k], P, k, p)
            sh, f = Q[go, k], Q[2, k]
            b0[k] = (b0[k] if add else f) + g0 * sh * F0
            b1[k] = (b1[k] if add else f) + g1 * sh * F1
            b2[k] = (b2[k] if add else f) + g2 * sh * F2


@njit(inline="always", **_JIT)
def _gathered_F(c, P, k, p):
    """sky.pixel_F at cos γ = c with the row terms gathered in column k of P."""
    return _pixel_F(c, P[_V2, k], (P[_FR, k], P[_FR + 1, k], P[_FR + 2, k]),
                       (P[_FM, k], P[_FM + 1, k], P[_FM + 2, k]),
                       (P[_TA, k], P[_TA + 1, k], P[_TA + 2, k]), p)


@njit(inline="always", **_JIT)
def _gather(P1, P2, Q, an, ae, j, radius, cos_az, sin_az, m, first, second, floor):
    """Pixels j…j+m−1 of a fisheye row (``radius`` etc. its rows of the layout) into the
    first m columns of the buffers: both sources' row terms, their per-row shapes and the
    floor (Q rows 0, 1, 2; the constant ones are there already) and the azimuth vectors.
    One loop per array: no test per pixel."""
    for k in range(m):
        r = radius[j + k]
        for q in range(_ROW_WIDTH):
            P1[q, k] = first.rows[r, q]
        an[k], ae[k] = cos_az[j + k], sin_az[j + k]
    if second.use:
        for k in range(m):
            for q in range(_ROW_WIDTH):
                P2[q, k] = second.rows[radius[j + k], q]
    for o, a in ((0, first.shape), (1, second.shape), (2, floor)):
        if a.shape[0] > 1:
            for k in range(m):
                Q[o, k] = a[radius[j + k]]


@njit(**_JIT)
def _fisheye_loop(out, toned, kind, B, h, spans, radius, cos_az, sin_az, first, az1, second,
                  az2, floor, lobe):
    """The pixels inside the circle, a quadrant at a time: the four mirror images of a pixel
    about the picture's axes share their distance (so their row terms, gains and floor,
    gathered once) and their azimuth vector up to signs; each source's (north, east) azimuth
    vector az1, az2 is flipped to match. The zenith pixel of an odd size, which has no
    azimuth, is done last, with each source's own."""
    n = out.shape[0]
    half = (n + 1) // 2
    P1, P2 = np.empty((_ROW_WIDTH, half)), np.empty((_ROW_WIDTH, half))
    Q = np.empty((3, half))
    for o, a in ((0, first.shape), (1, second.shape), (2, floor)):
        Q[o, :] = a[0]  # the terms the same for every row: never gathered
    an, ae = np.empty(half), np.empty(half)
    b0, b1, b2 = np.empty(half), np.empty(half), np.empty(half)
    for i in range(half + n % 2):
        zenith = i == half  # the zenith pixel of an odd size, after the quadrants
        # r: the picture's row of these pixels (the zenith's is the middle one). One call site
        # of each inlined helper: numba copies and types its IR once per site (compile time).
        r = n // 2 if zenith else i
        j0 = n // 2 if zenith else spans[i, 0]
        m = 1 if zenith else half - j0
        _gather(P1, P2, Q, an, ae, j0, radius[r], cos_az[r], sin_az[r], m, first, second, floor)
        if zenith:
            an[0], ae[0] = 1.0, 0.0
        for v in range(1 if zenith else 4):
            flip_i, flip_j = v >= 2, v % 2 == 1
            if flip_i and n - 1 - i == i:
                continue  # the middle row of an odd size is its own mirror image
            # Mirroring a row flips north, mirroring a column flips east; the zenith pixel's
            # vector (1, 0) against (1, 0) gives each source's own azimuth.
            sn, se = -1.0 if flip_i else 1.0, -1.0 if flip_j else 1.0
            u1 = (1.0, 0.0) if zenith else (sn * az1[0], se * az1[1])
            u2 = (1.0, 0.0) if zenith else (sn * az2[0], se * az2[1])
            # Two call sites (one, choosing the source per pass as _panorama_loop does, made
            # this loop 1.7× slower: 1.0 → 1.7 ms for 400×400; again with _pixel_F called,
            # 2.07 → 2.85 ms, for 0.4 s less compiling).
            _disc_source(b0, b1, b2, m, P1, Q, 0, an, ae, u1[0], u1[1], first, lobe, False)
            _disc_source(b0, b1, b2, m, P2, Q, 1, an, ae, u2[0], u2[1], second, lobe, True)
            if toned:
                # np.int64(m): a literal 1 would compile a second _tone_row for the type
                # Literal[int](1) (0.3 s of a first run).
                _tone_row(b0, b1, b2, np.int64(m), kind, B, h)
            # flat, tests outside: as _store (the zenith pixel too: row r, column j0, not flipped)
            o = (out[n - 1 - i] if flip_i else out[r]).reshape(-1)
            if toned:
                for k in range(m):
                    j = 3 * (n - 1 - (j0 + k) if flip_j else j0 + k)
                    o[j], o[j + 1], o[j + 2] = _byte(b0[k]), _byte(b1[k]), _byte(b2[k])
            else:
                for k in range(m):
                    j = 3 * (n - 1 - (j0 + k) if flip_j else j0 + k)
                    o[j], o[j + 1], o[j + 2] = b0[k], b1[k], b2[k]


@njit(**_JIT)
def _tone_loop(F, out, kind, B, h, scale):
    n = F.shape[1]
    b0, b1, b2 = np.empty(n), np.empty(n), np.empty(n)
    for i in range(F.shape[0]):
        for j in range(n):
            b0[j], b1[j], b2[j] = F[i, j, 0] * scale, F[i, j, 1] * scale, F[i, j, 2] * scale
        _tone_row(b0, b1, b2, n, kind, B, h)
        _store(out, i, 0, b0, b1, b2, n, True)


@njit(**_JIT)
def _tone_pixels(F, out, kind, B, h):
    """_tone_row's vividness and tone map (Section 3.15) pixel by pixel on contiguous (n, 3)
    floats into bytes: one pass, no row buffers (the pictures with objects are toned after
    the objects are added)."""
    for k in range(F.shape[0]):
        r, g, b = F[k, 0], F[k, 1], F[k, 2]
        if h != 0.0:
            r = r * ((r / g - 1.0) * h + 1.0)
            b = b * ((b / g - 1.0) * h + 1.0)
        for c in range(3):
            v = r if c == 0 else (g if c == 1 else b)
            if kind == 2:
                v = B * v / (1.0 + v)
            elif kind == 3:
                v = B * v / (1.0 + B * v / 256.0)
            elif kind == 0:
                v = B * v
            else:
                v = (B * 12.92 * v if v <= 0.0031308
                     else B * (1.055 * max(v, 0.0031308) ** (5.0 / 12.0) - 0.055))
            out[k, c] = _byte(v)


@njit(cache=True)
def _log_average(F, mask):
    """exp(mean(ln L)) with L = 0.2125·F(R) + 0.7154·F(G) + 0.0721·F(B) over ``mask``."""
    total, n = 0.0, 0
    for i in range(F.shape[0]):
        for j in range(F.shape[1]):
            if mask[i, j]:
                L = 0.2125 * F[i, j, 0] + 0.7154 * F[i, j, 1] + 0.0721 * F[i, j, 2]
                total += math.log(max(L, 1e-12))
                n += 1
    return math.exp(total / n) if n else 1.0


# --------------------------------------------------------------------------------------------
# Tone mapping (Section 3.15)


def _tone_parameters(tone, brightness, vividness):
    if not isinstance(tone, str) or tone not in TONES:
        raise EvkatError(f"tone = {tone!r} is unknown; allowed: {', '.join(TONES)} (or None for float)")
    B = TONES[tone] if brightness is None else brightness
    if not (isinstance(B, (int, float, np.floating, np.integer)) and math.isfinite(B) and B > 0):
        raise EvkatError(f"brightness = {brightness!r} is not allowed; allowed: a finite number > 0")
    if not (isinstance(vividness, (int, float, np.floating, np.integer)) and math.isfinite(vividness)):
        raise EvkatError(f"vividness = {vividness!r} is not allowed; allowed: a finite number (0 = off)")
    return _TONE_CODE[tone], float(B), float(vividness)


def log_average_luminance(F, mask=None):
    """Reinhard's (2002) log-average exp(mean(ln L)) of L = 0.2125·F(R) + 0.7154·F(G) + 0.0721·F(B).

    ``mask`` (boolean, the picture's shape) selects the pixels that are sky (a fisheye's disc).
    """
    F = np.ascontiguousarray(F, dtype=np.float64)
    if mask is None:
        mask = np.ones(F.shape[:2], dtype=bool)
    return _log_average(F, np.ascontiguousarray(mask, dtype=bool))


def exposure_scale(F, exposure, key=DEFAULT_KEY, mask=None):
    """The factor F is multiplied by before the tone map.

    ``exposure`` None: 1 (the paper's fixed exposure); ``"auto"``: key / log-average luminance
    (Reinhard et al. 2002, which the paper skipped for speed); a number > 0: that factor.
    """
    if exposure is None:
        return 1.0
    if isinstance(exposure, str):
        if exposure != "auto":
            raise EvkatError(f"exposure = {exposure!r} is unknown; allowed: 'auto' or a number > 0")
        if not (math.isfinite(key) and key > 0):
            raise EvkatError(f"key = {key!r} is not allowed; allowed: a finite number > 0 (0.18 is middle grey)")
        return key / log_average_luminance(F, mask)
    try:
        scale = float(exposure)
    except (TypeError, ValueError):
        raise EvkatError(f"exposure = {exposure!r} is not allowed; allowed: 'auto' or a number > 0") from None
    if not (math.isfinite(scale) and scale > 0):
        raise EvkatError(f"exposure = {exposure!r} is not allowed; allowed: 'auto' or a finite number > 0")
    return scale


def tone_map(F, tone="reinhard", *, brightness=None, vividness=0.0, exposure=None,
             key=DEFAULT_KEY, mask=None):
    """8-bit display values from the indicatrix F (Section 3.15).

    F′(R) = F(R)·{[F(R)/F(G) − 1]·h + 1}, F′(G) = F(G), F′(B) likewise (vividness h), then

    - ``linear``: B·F′ (B = 150 by default)
    - ``srgb``: B·12.92·F′ if F′ ≤ 0.0031308, else B·(1.055·F′^(5/12) − 0.055) (B = 150)
    - ``reinhard``: B·F′/(1 + F′) (B = 300)
    - ``soft``: B·F′/(1 + B·F′/256) (B = 300)

    clipped to 0…255 and rounded to the nearest integer. ``exposure`` scales F first (see
    :func:`exposure_scale`).

    Parameters
    ----------
    F : array_like, shape (h, w, 3)
        Indicatrix per channel (dimensionless).

    Returns
    -------
    ndarray of uint8, shape (h, w, 3)
    """
    kind, B, h = _tone_parameters(tone, brightness, vividness)
    F = np.asarray(F, dtype=np.float64)
    if F.ndim != 3 or F.shape[2] != 3:
        raise EvkatError(f"F has shape {F.shape}; allowed: (height, width, 3)")
    if not np.isfinite(F).all():
        raise EvkatError("F holds values that are not finite; allowed: finite numbers")
    scale = exposure_scale(F, exposure, key, mask)
    out = np.empty(F.shape, dtype=np.uint8)
    _tone_loop(np.ascontiguousarray(F), out, kind, B, h, scale)
    if mask is not None:
        out[~np.asarray(mask, dtype=bool)] = 0
    return out


# --------------------------------------------------------------------------------------------
# Geometry


class Directions(NamedTuple):
    """View directions of a picture's pixels, degrees: azimuth from north through east (0…360)
    and elevation above the astronomical horizon (negative down to −Δe). NaN outside a
    fisheye's circle."""

    azimuth: np.ndarray
    elevation: np.ndarray


def _int(name, value, low, high):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
        raise EvkatError(f"{name} = {value!r} is not allowed; allowed: an integer {low} to {high}")
    return int(value)


def _finite(name, value, allowed, low=-math.inf):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise EvkatError(f"{name} = {value!r} is not a number; allowed: {allowed}") from None
    if not math.isfinite(v) or v < low:
        raise EvkatError(f"{name} = {value!r} is not allowed; allowed: {allowed}")
    return v


def _dip(altitude_km):
    H = _finite("altitude_km", altitude_km, f"0 to {sky.MAX_ALTITUDE_KM:g} km", 0.0)
    return float(sky.horizon_dip(H))


def _panorama_axes(width, height, zoom, center_azimuth, dip):
    """Column azimuths relative to the centre (degrees) and row view zenith angles."""
    span_az = 360.0 / zoom
    rel_az = ((np.arange(width) + 0.5) / width - 0.5) * span_az
    bottom = 90.0 + dip
    span_z = bottom / zoom
    # Rows include both ends: the top row looks at the field's top (the zenith when Z = 1), the
    # bottom row exactly at the dipped horizon.
    frac = np.arange(height) / (height - 1) if height > 1 else np.ones(1)
    view_zenith = bottom - span_z + frac * span_z
    view_zenith[-1] = bottom
    return rel_az, view_zenith


def _check_panorama(width, height, zoom):
    width = _int("width", width, 1, MAX_PIXELS)
    height = _int("height", height, 1, MAX_PIXELS)
    if width * height > MAX_PIXELS:
        raise EvkatError(f"width×height = {width}×{height} is too large; allowed: at most {MAX_PIXELS} pixels")
    zoom = _finite("zoom", zoom, "a finite number >= 1 (1 = the whole sky)", 1.0)
    return width, height, zoom


def panorama_directions(width=800, height=200, *, zoom=1.0, center_azimuth=0.0, altitude_km=0.0):
    """The view direction of every :func:`panorama` pixel, as :class:`Directions` of shape
    (height, width)."""
    width, height, zoom = _check_panorama(width, height, zoom)
    center = _finite("center_azimuth", center_azimuth, "a finite angle in degrees")
    rel_az, view_zenith = _panorama_axes(width, height, zoom, center, _dip(altitude_km))
    az = np.broadcast_to(np.mod(center + rel_az, 360.0), (height, width))
    el = np.broadcast_to((90.0 - view_zenith)[:, None], (height, width))
    return Directions(az, el)


@functools.lru_cache(maxsize=8)
def _fisheye_geometry(size):
    """The fisheye's pixel layout, read-only: ``inside`` (size, size) mask; ``spans`` the
    [first, last+1) columns inside the circle on each row; ``radius`` (size, size) each pixel's
    index into ``l``, the distinct distances from the centre as fractions of the circle's
    radius; ``cos_az``, ``sin_az`` each pixel's unit azimuth vector (north, east components).

    Pixel centres sit at half-integers and the picture's centre at size/2, so an odd size has a
    pixel on the zenith (its azimuth vector is 0: fisheye() gives it the Sun's). Distances are
    grouped by the exact integer (2·dx)² + (2·dy)², so that pixels at the same distance share
    one evaluation of the row terms.
    """
    u = 2 * np.arange(size, dtype=np.int64) + 1 - size  # 2·(offset from the centre)
    k = u[:, None] ** 2 + u[None, :] ** 2
    inside = k <= size * size
    keys, inverse = np.unique(k[inside], return_inverse=True)
    radius = np.zeros((size, size), dtype=np.int32)
    radius[inside] = inverse.ravel()
    count = inside.sum(axis=1)
    first = np.argmax(inside, axis=1)
    spans = np.stack([first, first + count], axis=1).astype(np.int64)
    dx = np.broadcast_to(u[None, :].astype(np.float64), (size, size))  # to the right
    dy = np.broadcast_to(u[:, None].astype(np.float64), (size, size))  # downwards
    norm = np.hypot(dx, dy)
    norm[norm == 0] = np.inf
    # North up, east left: the north component is −dy, the east component −dx.
    cos_az, sin_az = np.where(inside, -dy / norm, 0.0), np.where(inside, -dx / norm, 0.0)
    geo = dict(inside=inside, spans=spans, radius=radius,
               l=np.sqrt(keys.astype(np.float64)) / size, cos_az=cos_az, sin_az=sin_az,
               centre=(size // 2, size // 2) if size % 2 else None)
    for v in geo.values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return geo


def fisheye_directions(size=400, *, altitude_km=0.0):
    """The view direction of every :func:`fisheye` pixel, as :class:`Directions` of shape
    (size, size); NaN outside the circle. North up, east left (looking up); the zenith pixel
    of an odd size, which has no azimuth, is given 0."""
    size = _int("size", size, 1, int(math.isqrt(MAX_PIXELS)))
    geo = _fisheye_geometry(size)
    inside = geo["inside"]
    az = np.mod(np.degrees(np.arctan2(geo["sin_az"], geo["cos_az"])), 360.0)
    el = 90.0 - geo["l"][geo["radius"]] * (90.0 + _dip(altitude_km))
    return Directions(np.where(inside, az, np.nan), np.where(inside, el, np.nan))


def fisheye_mask(size=400):
    """Boolean (size, size): True for the pixels inside the fisheye's circle."""
    size = _int("size", size, 1, int(math.isqrt(MAX_PIXELS)))
    return _fisheye_geometry(size)["inside"].copy()


@functools.lru_cache(maxsize=8)
def _rgb_inside(size):
    """The fisheye's circle as 0/1 bytes (size, size, 3): an 8-bit picture times it is black
    outside in ~20 µs for 400×400, where out[~mask] = 0 takes ~0.7 ms."""
    rgb = np.repeat(_fisheye_geometry(size)["inside"][..., None], 3, axis=2).astype(np.uint8)
    rgb.flags.writeable = False
    return rgb


# --------------------------------------------------------------------------------------------
# Pictures


def _scene(sun_zenith, altitude_km, turbidity, ozone_du, atmosphere):
    for name, v in (("sun_zenith", sun_zenith), ("altitude_km", altitude_km),
                    ("turbidity", turbidity), ("ozone_du", ozone_du)):
        if np.ndim(v) != 0:
            raise EvkatError(f"{name} must be a single number for a picture; got shape {np.shape(v)}")
    return sky.scene_terms(sun_zenith, altitude_km=altitude_km, turbidity=turbidity,
                           ozone_du=ozone_du, atmosphere=atmosphere)


@njit(cache=True, error_model="numpy", nogil=True)
def _pack_rows(view_zenith, s):
    n = view_zenith.shape[0]
    out = np.empty((n, _ROW_WIDTH))
    for k in range(n):
        r = sky.row_F(view_zenith[k], s)
        z = r.refracted_zenith * (math.pi / 180.0)
        out[k, _SIN_Z], out[k, _COS_Z] = math.sin(z), math.cos(z)
        out[k, _V2] = min(r.V2, _NO_SHADOW)
        for c in range(3):
            ch = r.channels[c]
            out[k, _FR + c], out[k, _FM + c], out[k, _TA + c] = ch.FR, ch.FM_row, ch.TA
    return out


def _row_arrays(scene, view_zenith):
    """sky.row_F for each view zenith angle, packed for the loops: (n, _ROW_WIDTH) rows, the
    columns named by _SIN_Z … _TA (V2 finite, see _NO_SHADOW). The angles come from the
    picture's geometry, inside 0…90°+Δe by construction."""
    return _pack_rows(np.ascontiguousarray(view_zenith, dtype=np.float64), sky.row_scene(scene))


class _Light(NamedTuple):
    """A source of the picture's light, as the loops take it (the comment above :func:`_at`)."""

    use: bool  # evaluated at all (a source of weight exactly 0 is skipped: no bit changes)
    rows: np.ndarray  # (rows, _ROW_WIDTH): _row_arrays of the source's own scene
    sin: float  # sin and cos of the source's zenith angle
    cos: float
    p: object  # sky.PixelScene of its scene
    gain: np.ndarray  # (1, 3): scene-wide, per channel
    shape: np.ndarray  # (rows,) or (1,): per row, one number for the three channels
    lobe: bool  # the measured mode's lobe about it


#: Gain 1, shape 1 and floor 0 for every row: the paper's Sun-only picture.
_ONE, _ONE_ROW, _ZERO = np.ones((1, 3)), np.ones(1), np.zeros(1)
#: The loops' lobe polynomial outside the measured mode (never read): the same type as the
#: measured mode's (sky.measured.lobe_polynomial), so that both modes run one compiled loop.
_NO_LOBE = (0.0,) * LOBE_TERMS


def _light(scene, rows, gain=_ONE, lobe=False, shape=_ONE_ROW):
    """The _Light of a source with the paper's ``scene``, used unless every gain is 0."""
    gain = np.ascontiguousarray(gain, dtype=np.float64).reshape(1, 3)
    return _Light(bool(gain.any()), rows, float(scene.sin_sun), float(scene.cos_sun),
                  sky.pixel_scene(scene), gain, np.ascontiguousarray(shape, dtype=np.float64), lobe)


def whole_sky(moon=None, sqm=None, bortle=None) -> bool:
    """Whether a picture is drawn as the whole night sky (a Moon, or a site darkness, given)
    rather than the paper's picture of the Sun's sky with its constant floor."""
    return moon is not None or sqm is not None or bortle is not None


def _moon_of(moon):
    """(zenith, azimuth, V magnitude) of a :class:`~evkat.astro.moon.MoonPosition` or a
    3-tuple, as floats."""
    if hasattr(moon, "magnitude"):
        z, a, m = moon.zenith, moon.azimuth, moon.magnitude
    else:
        z, a, m = moon
    return (_finite("moon_zenith", z, "0…180 degrees", 0.0), _finite("moon_azimuth", a,
            "a finite angle in degrees"), _finite("moon_magnitude", m, "a V magnitude"))


@functools.lru_cache(maxsize=16)
def _night_floor(tv_bytes, altitude_km, turbidity, ozone_du, natural_zenith_mag, site_sqm):
    """The whole sky's floor per row, cd/m² (rows; grey): natural_glow + artificial_glow
    with the paper's air's extinction, for the view zenith angles in ``tv_bytes``; cached (it
    does not depend on the Sun or the Moon: a time-lapse draws the same rows every frame)."""
    from ..sky import floor, moonlight

    tv = np.frombuffer(tv_bytes, dtype=np.float64)
    k = moonlight.paper_extinction(altitude_km, turbidity, ozone_du)
    L = (floor.natural_glow(tv, zenith_mag=natural_zenith_mag, extinction=k,
                            altitude_km=altitude_km)
         + floor.artificial_glow(tv, site_sqm, natural_zenith_mag=natural_zenith_mag,
                                 extinction=k))
    out = np.array(L, dtype=np.float64)
    out.setflags(write=False)
    return out


def _lights(scene, view_zenith, model, moon, sqm, bortle, turbidity, ozone_du, atmosphere,
            exposed=False, scene_used=True):
    """(sun, moon, floor, lobe, scene) of a picture for the loops: two _Light, the floor per
    row (rows, or 1; grey), the measured mode's lobe polynomial, in the paper's F units of the
    Sun's scene (luminance / (1e4·W3), Section 3.13, so the fixed exposure and the tone maps
    are the paper's in every case), and that scene. ``moon`` is :func:`_moon_of`'s or None.
    ``exposed`` (a picture that is tone-mapped): in the measured mode the units are the
    luminance over 1e4·W3·s instead, s the mode's own brightness scale
    (:attr:`evkat.sky.measured.PictureTerms.exposure`), and the scene returned has W3·s, so
    that the objects and the displays read the same units; float pictures keep the paper's W3.
    ``scene_used`` False (a picture with no objects and no display mode, which reads no scene
    after its loops): None is returned for the scene, which is then not rebuilt (~7 µs).

    - The paper's picture (no moon, sqm, bortle): F_sun, gain 1, no floor: the paper's F.
    - The measured mode: the Sun's gains, lobe and natural floor of
      :func:`evkat.sky.measured.picture_terms`.
    - The whole night sky (:func:`whole_sky`), as :func:`evkat.sky.glow.night_sky` sums it:
      F = k·F_sun + g ⊙ F_moon + L_floor(θv)/(1e4·W3). In the paper mode k = (W3 − 10⁻⁵)/W3
      drops the paper's nightglow constant from the Sun's light (the natural glow replaces
      it, :func:`evkat.sky.moonlight.without_nightglow`) and g_c = (W3m − 10⁻⁵)·
      10^(−0.4(V_moon − V_sun))·C_c / W3 is the paper's model driven by the Moon
      (:func:`evkat.sky.moonlight.paper_moonlight_channels`: the same kernels, the Moon's
      scene); in the measured mode k and g are the mode's row gains (picture_terms,
      :func:`evkat.sky.measured.moonlight_picture_terms`) and each source has its lobe. The floor
      is :func:`evkat.sky.floor.natural_glow` + :func:`~evkat.sky.floor.artificial_glow` per
      view zenith angle, grey (the same in R, G and B: the model has no colour for it).
    """
    from ..sky import floor as night_floor, measured, moonlight

    measured_mode = sky.check_model(model) == "measured"
    params = measured.MEASURED
    W3 = float(scene.W3)
    shown = scene if scene_used else None
    air = dict(altitude_km=float(scene.altitude_km), turbidity=turbidity, ozone_du=ozone_du,
               atmosphere=atmosphere)
    rows = _row_arrays(scene, view_zenith)
    whole = whole_sky(moon, sqm, bortle)
    if measured_mode:
        t = measured.picture_terms(float(scene.sun_zenith), view_zenith, params=params,
                                   scene=scene, **air)
        gain, floor = t.gain, t.row_floor
        if exposed and t.exposure != 1.0:
            W3 = W3 * t.exposure
            if scene_used:
                shown = dataclasses.replace(scene, W3=np.float64(W3))
            gain, floor = gain / t.exposure, floor / t.exposure
        sun, lobe = _light(scene, rows, gain, True, t.row_shape), t.lobe
    else:
        k_sun = max(W3 - moonlight.NIGHTGLOW_W3, 0.0) / W3 if whole else 1.0
        sun = _light(scene, rows, _ONE * k_sun) if whole else _light(scene, rows)
        lobe, floor = _NO_LOBE, _ZERO
    no_moon = _Light(False, *sun[1:])
    if not whole:
        return sun, no_moon, floor, lobe, shown
    H = float(scene.altitude_km)
    mag0 = params.floor_zenith_mag if measured_mode else night_floor.NATURAL_ZENITH_MAG
    floor = _night_floor(np.ascontiguousarray(view_zenith, dtype=np.float64).tobytes(), H,
                         float(turbidity), float(ozone_du), float(mag0),
                         night_floor.site_sqm(sqm, bortle)) / (1e4 * W3)
    if moon is None:
        return sun, no_moon, floor, lobe, shown
    mz, _, mag = moon
    mscene = _scene(mz, H, turbidity, ozone_du, atmosphere)
    if measured_mode:
        mt = measured.moonlight_picture_terms(mz, mag, view_zenith, W3, params=params,
                                              scene=mscene, **air)
        gain, shape = mt.gain, mt.row_shape
    else:
        gain = (max(float(mscene.W3) - moonlight.NIGHTGLOW_W3, 0.0) / W3
                * float(moonlight.moon_sun_ratio(mag)) * moonlight.MOON_COLOUR)
        shape = _ONE_ROW
    return (sun, _light(mscene, _row_arrays(mscene, view_zenith), gain, measured_mode, shape),
            floor, lobe, shown)


def _float_dtype(dtype):
    dt = np.dtype(dtype)
    if dt not in (np.float32, np.float64):
        raise EvkatError(f"dtype = {dtype!r} is not allowed; allowed: float32 or float64")
    return dt


def _out_dtype(tone, exposure, dtype):
    """uint8 when the tone map is fused into the loop; else the float type (the exposure
    pass keeps float64)."""
    if tone is None:
        return _float_dtype(dtype)
    return np.uint8 if exposure is None else np.float64


def panorama(sun_zenith, sun_azimuth, *, width=800, height=200, zoom=1.0, center_azimuth=None,
             altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=sky.EARTH,
             tone="reinhard", brightness=None, vividness=0.0, exposure=None, key=DEFAULT_KEY,
             dtype=np.float32, objects=None, labels=False, display="paper", model="paper",
             moon=None, sqm=None, bortle=None):
    """An equirectangular picture of the sky dome (Section 4, PanoRendo).

    Parameters
    ----------
    sun_zenith, sun_azimuth : float
        The Sun's astronomical zenith angle θs (0…180) and azimuth (from north through east),
        degrees.
    width, height : int
        Picture size in pixels.
    zoom : float
        Z ≥ 1 narrows the view to 360°/Z of azimuth by (90°+Δe)/Z of zenith angle, kept on the
        horizon: the bottom row stays the dipped horizon (for sunsets and the Venus belt).
    center_azimuth : float or None
        Azimuth of the middle of the picture, degrees; the Sun's by default.
    altitude_km, turbidity, ozone_du, atmosphere
        The scene, see :func:`evkat.sky.scene_terms`.
    tone : {'reinhard', 'soft', 'srgb', 'linear'} or None
        Tone map of Section 3.15 (:func:`tone_map`); None returns the float indicatrix F.
    brightness, vividness
        B (None: the tone's default) and h of Section 3.15.
    exposure, key
        None (the paper's fixed exposure), ``"auto"`` (scale F by key / log-average luminance)
        or a number, applied before the tone map.
    dtype : float32 or float64
        The float type of the result when ``tone`` is None (the arithmetic is float64 always).
    objects : :class:`evkat.pictures.objects.SkyObjects` or None
        Stars, planets and the Moon of the same moment and place, added to F before the tone
        map, energy-conserving (:mod:`evkat.pictures.objects`).
    labels : bool
        With ``objects`` and a tone map: write the names of the Moon, the planets and the
        brightest named stars onto the 8-bit picture.
    display : {'paper', 'camera', 'eye'}
        'paper': the tone map ``tone`` of Section 3.15; 'camera': exposed as a camera meters
        and shoots it; 'eye': as a dark-adapting observer sees it, with only the stars above
        the naked-eye threshold of their own patch of sky (:mod:`evkat.pictures.display`).
        'camera' and 'eye' ignore ``tone``'s curve but need 8-bit output (``tone`` not None).
    model : {'paper', 'measured'}
        The sky model (:mod:`evkat.sky.measured`); measured mode's F is its luminance over the
        paper's 1e4·W3, so the two share one exposure scale.
    moon, sqm, bortle
        The whole night sky (any of them given): the Moon as a second source (a
        :class:`~evkat.astro.moon.MoonPosition` or (zenith, azimuth, V magnitude), geometric
        degrees; None: no Moon) and the night floor, natural glow plus the artificial light of a
        site whose darkest zenith reads ``sqm`` (or Bortle class ``bortle``), in place of the
        paper's constant (:func:`_lights`). None of them: the paper's picture.

    Returns
    -------
    ndarray, shape (height, width, 3)
        uint8 display values, or F when ``tone`` is None. Columns are azimuths increasing to the
        right, at pixel centres; rows are view zenith angles from the field's top (the zenith
        when Z = 1) to the dipped horizon, both included (:func:`panorama_directions`).
    """
    width, height, zoom = _check_panorama(width, height, zoom)
    sun_az = _finite("sun_azimuth", sun_azimuth, "a finite angle in degrees")
    center = sun_az if center_azimuth is None else _finite(
        "center_azimuth", center_azimuth, "a finite angle in degrees")
    scene = _scene(sun_zenith, altitude_km, turbidity, ozone_du, atmosphere)
    sky.check_model(model)
    tp = _picture_tone(tone, brightness, vividness, exposure)

    rel_az, view_zenith = _panorama_axes(width, height, zoom, center, float(scene.dip))
    offset = center - sun_az
    cos_dphi = np.cos(np.radians(offset + rel_az))
    # The column grid is symmetric about its centre; so is cos(φv − φs) when the centre is the
    # Sun's or the anti-Sun's azimuth.
    mirror = math.isclose(math.cos(math.radians(offset)) ** 2, 1.0, rel_tol=0, abs_tol=1e-15)
    out, later, toned_now, tone_args = _canvas((height, width, 3), np.empty, tone, exposure,
                                               dtype, display, objects, tp)
    m = None if moon is None else _moon_of(moon)
    sun, moon_light, floor, lobe, scene = _lights(scene, view_zenith, model, m, sqm, bortle,
                                                  turbidity, ozone_du, atmosphere, tone is not None,
                                                  later)
    cos_dphi_m = cos_dphi if m is None else np.cos(np.radians(center - m[1] + rel_az))
    moon_mirror = m is not None and math.isclose(
        math.cos(math.radians(center - m[1])) ** 2, 1.0, rel_tol=0, abs_tol=1e-15)
    # A source's field is symmetric about the centre when the centre is its azimuth or the
    # opposite one (or it is not evaluated: the floor is per row).
    half_sun, half_moon = mirror or not sun.use, moon_mirror or not moon_light.use
    if moon_light.use and half_moon and not half_sun:  # the symmetric one first: computed on half the row
        _panorama_loop(out, *tone_args, False, moon_light, cos_dphi_m, True, sun, cos_dphi,
                       floor, lobe)
    else:
        _panorama_loop(out, *tone_args, half_sun and half_moon, sun, cos_dphi, half_sun,
                       moon_light, cos_dphi_m, floor, lobe)
    if later:
        proj = _objects.panorama_projection(width, height, zoom, center, float(scene.dip))
        return _with_objects(out, proj, objects, scene, tone, brightness, vividness, exposure,
                             key, dtype, None, labels, display)
    if toned_now:
        return out
    if tone is not None:
        return tone_map(out, tone, brightness=tp[1], vividness=tp[2], exposure=exposure, key=key)
    return out


def fisheye(sun_zenith, sun_azimuth, *, size=400, altitude_km=0.0, turbidity=3.0,
            ozone_du=300.0, atmosphere=sky.EARTH, tone="reinhard", brightness=None,
            vividness=0.0, exposure=None, key=DEFAULT_KEY, alpha=False, dtype=np.float32,
            objects=None, labels=False, display="paper", model="paper", moon=None, sqm=None,
            bortle=None):
    """A polar equidistant view of the whole sky looking up (Section 4: θv/(90°+Δe) = l/r).

    Zenith at the centre, the dipped horizon 90°+Δe on the circle of radius size/2, north up
    and east on the LEFT (a fisheye photograph pointed at the zenith). Every pixel centre inside
    the circle is evaluated; the others are black (alpha 0 with ``alpha=True``). An odd
    ``size`` puts a pixel exactly on the zenith. Other arguments (``objects``, ``labels``;
    ``moon``, ``sqm``, ``bortle``: the whole night sky) as :func:`panorama`.

    Returns
    -------
    ndarray, shape (size, size, 3) (4 with ``alpha``)
        uint8, or F (zero outside the circle) when ``tone`` is None.
    """
    size = _int("size", size, 1, int(math.isqrt(MAX_PIXELS)))
    sun_az = _finite("sun_azimuth", sun_azimuth, "a finite angle in degrees")
    scene = _scene(sun_zenith, altitude_km, turbidity, ozone_du, atmosphere)
    sky.check_model(model)
    tp = _picture_tone(tone, brightness, vividness, exposure)
    if alpha and tone is None:
        raise EvkatError("alpha needs a tone map (8-bit RGBA); allowed with tone=None: alpha=False")

    geo = _fisheye_geometry(size)
    view_zenith = geo["l"] * (90.0 + float(scene.dip))
    out, later, toned_now, tone_args = _canvas((size, size, 3), np.zeros, tone, exposure, dtype,
                                               display, objects, tp)
    m = None if moon is None else _moon_of(moon)
    sun, moon_light, floor, lobe, scene = _lights(scene, view_zenith, model, m, sqm, bortle,
                                                  turbidity, ozone_du, atmosphere, tone is not None,
                                                  later)
    moon_az = math.radians(sun_az if m is None else m[1])
    _fisheye_loop(out, *tone_args, geo["spans"], geo["radius"], geo["cos_az"], geo["sin_az"],
                  sun, (math.cos(math.radians(sun_az)), math.sin(math.radians(sun_az))),
                  moon_light, (math.cos(moon_az), math.sin(moon_az)), floor, lobe)
    if later:
        out = _with_objects(out, _objects.fisheye_projection(size, float(scene.dip)), objects,
                            scene, tone, brightness, vividness, exposure, key, dtype,
                            geo["inside"], labels, display)
    elif tone is None:
        return out
    elif not toned_now:
        out = tone_map(out, tone, brightness=tp[1], vividness=tp[2], exposure=exposure, key=key,
                       mask=geo["inside"])
    if alpha and tone is not None:
        a = np.where(geo["inside"], 255, 0).astype(np.uint8)[..., None]
        out = np.concatenate([out, a], axis=2)
    return out


def environment_map(sun_zenith, sun_azimuth, *, width=4096, center_azimuth=180.0,
                    altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=sky.EARTH,
                    dtype=np.float32, objects=None, model="paper"):
    """A full-sphere 2:1 equirectangular map of F for 3D and game engines (float, linear).

    Shape (width/2, width, 3). Pixel centres at half-integers, as texture samplers expect:
    row y looks at zenith angle (y + 0.5)/height·180°, column x at azimuth
    center_azimuth − 180° + (x + 0.5)/width·360° (so the left edge is north and the centre
    south by default). Rows below the dipped horizon 90°+Δe are black: the model has no ground,
    and mirroring the sky would invent a reflection that is not there. ``objects``: as
    :func:`panorama` (stars, planets, the Moon added, energy-conserving).
    """
    width = _int("width", width, 2, MAX_PIXELS)
    if width % 2:
        raise EvkatError(f"width = {width} is odd; allowed: an even number (the map is 2:1)")
    height = width // 2
    if width * height > MAX_PIXELS:
        raise EvkatError(f"width = {width} is too large; allowed: at most {math.isqrt(2 * MAX_PIXELS)}")
    sun_az = _finite("sun_azimuth", sun_azimuth, "a finite angle in degrees")
    center = _finite("center_azimuth", center_azimuth, "a finite angle in degrees")
    scene = _scene(sun_zenith, altitude_km, turbidity, ozone_du, atmosphere)
    sky.check_model(model)
    zenith = (np.arange(height) + 0.5) / height * 180.0
    sky_rows = int(np.count_nonzero(zenith <= 90.0 + float(scene.dip)))
    rel_az = ((np.arange(width) + 0.5) / width - 0.5) * 360.0
    offset = center - sun_az
    mirror = math.isclose(math.cos(math.radians(offset)) ** 2, 1.0, rel_tol=0, abs_tol=1e-15)
    dt = _float_dtype(dtype)
    out = np.zeros((height, width, 3), dtype=dt)
    sun, no_moon, floor, lobe, _ = _lights(scene, zenith[:sky_rows], model, None, None, None,
                                           turbidity, ozone_du, atmosphere)
    cos_dphi = np.cos(np.radians(offset + rel_az))
    _panorama_loop(out[:sky_rows], False, 0, 0.0, 0.0, mirror, sun, cos_dphi, mirror, no_moon,
                   cos_dphi, floor, lobe)
    if objects is not None:
        F = out.astype(np.float64)
        _objects.draw(F, _objects.sphere_projection(width, center, float(scene.dip)), objects, scene)
        F[sky_rows:] = 0.0  # no ground: what is below the dipped horizon stays black
        out = F.astype(dt)
    return out


def _picture_tone(tone, brightness, vividness, exposure):
    """(kind, B, h) of a picture's tone map (:func:`_tone_parameters`), or None for
    ``tone=None`` (a float picture, which takes no exposure)."""
    if tone is not None:
        return _tone_parameters(tone, brightness, vividness)
    if exposure is not None:
        raise EvkatError("exposure needs a tone map; allowed with tone=None: exposure=None")
    return None


def _canvas(shape, make, tone, exposure, dtype, display, objects, tone_parameters):
    """The picture's array (``make``: np.empty, or np.zeros where pixels stay unset) and what
    the loops take of the tone map: (out, later?, toned now?, (toned, kind, B, h)). The loops
    tone into bytes when a tone map is given with the paper's fixed exposure and nothing is
    drawn after (later: objects or a display mode, :func:`_check_display`, rendered in float64
    first); else they write floats."""
    later = _check_display(display, tone, objects)
    toned_now = tone is not None and exposure is None and not later
    out = make(shape, dtype=np.float64 if later else _out_dtype(tone, exposure, dtype))
    kind, B, h = tone_parameters if toned_now else (0, 0.0, 0.0)
    return out, later, toned_now, (toned_now, kind, B, h)


def _check_display(display, tone, objects):
    """True when the picture is rendered in float first (objects to add, or a display mode
    other than the paper's tone maps)."""
    if display not in _display.DISPLAYS:
        raise EvkatError(f"display = {display!r} is unknown; allowed: {', '.join(_display.DISPLAYS)}")
    if display != "paper" and tone is None:
        raise EvkatError(f"display = {display!r} makes an 8-bit picture; allowed with tone=None: "
                         "display='paper'")
    return objects is not None or display != "paper"


def _with_objects(F, proj, objects, scene, tone, brightness, vividness, exposure, key, dtype,
                  mask, labels, display="paper"):
    """The float picture F with ``objects`` drawn in, then shown by ``display`` (or cast to
    ``dtype`` when ``tone`` is None)."""
    seen = None
    if objects is not None:
        if display == "eye":
            objects = _objects.visible_to_eye(objects, F, proj, scene)
        if labels and tone is not None:
            # Only what an eye would find there is named (the Moon always), judged against the
            # sky alone: before the objects are drawn into F.
            seen = objects if display == "eye" else _objects.visible_to_eye(objects, F, proj, scene)
        _objects.draw(F, proj, objects, scene)  # never outside a fisheye's circle (Ω = 0 there)
    if tone is None:
        return F.astype(_float_dtype(dtype))
    if display != "paper":
        show = _display.camera if display == "camera" else _display.eye
        out = show(F * (1e4 * float(scene.W3)), mask)
    elif exposure is None:  # F is the renderer's own, finite: tone it directly
        kind, B, h = _tone_parameters(tone, brightness, vividness)
        out = np.empty(F.shape, dtype=np.uint8)
        _tone_pixels(F.reshape(-1, 3), out.reshape(-1, 3), kind, B, h)
        if mask is not None:  # only a fisheye's picture has one
            np.multiply(out, _rgb_inside(out.shape[0]), out=out)
    else:
        out = tone_map(F, tone, brightness=brightness, vividness=vividness, exposure=exposure,
                       key=key, mask=mask)
    if seen is not None:
        from . import labels as _labels

        out = _labels.draw_labels(out, proj, seen)
    return out
