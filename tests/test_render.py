"""The renderer: the same F as evkat.sky in the same directions, orientation, zoom, tone maps."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evkat.pictures import render
from evkat import sky
from evkat.errors import EvkatError


def _reference(sun_zenith, sun_azimuth, directions, **kw):
    """sky.indicatrix and cos γ in the pictures' directions (the independent numpy path)."""
    view_zenith = 90.0 - directions.elevation
    dphi = directions.azimuth - sun_azimuth
    scene = sky.scene_terms(sun_zenith, **kw)
    rows = sky.row_terms(scene, view_zenith)
    c = sky.cos_incidence(scene, rows, dphi)
    return sky.indicatrix(sun_zenith, view_zenith, dphi, **kw), c


def _assert_same_F(F, ref, c):
    """1e-12 relative away from the Sun. Within 1° of it the aureole 1/(1 − cos γ) and the disc
    7.2e9·cos γ − 7.19988e9 amplify the last bit of cos γ (computed in another order here) by
    up to 1e11 relative, so there the bound is that conditioning times 1e-16."""
    near = c > math.cos(math.radians(1.0))
    rel = np.abs(F / ref - 1.0)
    assert rel[~near].max(initial=0.0) < 1e-12
    if near.any():
        assert rel[near].max() < 1e-5


scenes = st.fixed_dictionaries({
    "sun_zenith": st.floats(0.0, 120.0),
    "sun_azimuth": st.floats(0.0, 360.0),
    "altitude_km": st.floats(0.0, 20.0),
    "turbidity": st.floats(1.0, 60.0),
    "ozone_du": st.floats(0.0, 500.0),
})


@settings(max_examples=40, deadline=None)
@given(scenes, st.floats(1.0, 8.0), st.sampled_from([None, 77.0, 180.0, -180.0]))
def test_panorama_F_equals_sky_indicatrix(scene, zoom, offset):
    # Centred on the Sun or the anti-Sun the loop mirrors half the columns; elsewhere not.
    az = scene.pop("sun_azimuth")
    center = None if offset is None else (az + offset) % 360.0
    F = render.panorama(scene["sun_zenith"], az, width=37, height=11, zoom=zoom,
                        center_azimuth=center, tone=None, dtype=np.float64, **{
                            k: v for k, v in scene.items() if k != "sun_zenith"})
    d = render.panorama_directions(37, 11, zoom=zoom, center_azimuth=az if center is None else center,
                                   altitude_km=scene["altitude_km"])
    kw = {k: v for k, v in scene.items() if k != "sun_zenith"}
    ref, c = _reference(scene["sun_zenith"], az, d, **kw)
    _assert_same_F(F, ref, c)


@settings(max_examples=25, deadline=None)
@given(scenes, st.integers(1, 40))
def test_fisheye_F_equals_sky_indicatrix(scene, size):
    az = scene.pop("sun_azimuth")
    zs = scene.pop("sun_zenith")
    F = render.fisheye(zs, az, size=size, tone=None, dtype=np.float64, **scene)
    d = render.fisheye_directions(size, altitude_km=scene["altitude_km"])
    inside = render.fisheye_mask(size)
    if size % 2:  # the zenith pixel takes the Sun's azimuth (tested below)
        d.azimuth[size // 2, size // 2] = az
    ref, c = _reference(zs, az, render.Directions(d.azimuth[inside], d.elevation[inside]), **scene)
    _assert_same_F(F[inside], ref, c)
    assert (F[~inside] == 0).all()


def test_mars_and_albedo_pass_through():
    atm = sky.MARS.with_albedo(0.75)
    F = render.panorama(90, 10, width=20, height=6, atmosphere=atm, tone=None, dtype=np.float64)
    d = render.panorama_directions(20, 6, center_azimuth=10)
    ref, c = _reference(90, 10, d, atmosphere=atm)
    _assert_same_F(F, ref, c)


@pytest.mark.parametrize("sun_zenith", [30.0, 88.0, 96.0])
def test_fisheye_centre_pixel_is_the_zenith(sun_zenith):
    F = render.fisheye(sun_zenith, 123.0, size=101, altitude_km=1.0, turbidity=3.0, ozone_du=330,
                       tone=None, dtype=np.float64)
    zenith = sky.indicatrix(sun_zenith, 0.0, 0.0, altitude_km=1.0, turbidity=3.0, ozone_du=330)
    np.testing.assert_allclose(F[50, 50], zenith, rtol=1e-12)


def test_fisheye_circle_is_the_dipped_horizon_and_outside_is_black():
    size, H = 201, 5.0
    d = render.fisheye_directions(size, altitude_km=H)
    inside = render.fisheye_mask(size)
    assert np.isnan(d.elevation[~inside]).all()
    # The outermost pixels on the row through the centre are half a pixel inside the circle.
    dip = float(sky.horizon_dip(H))
    edge = 90.0 - (size - 1) / size * (90.0 + dip)
    assert d.elevation[size // 2, 0] == pytest.approx(edge, abs=1e-9)
    img = render.fisheye(80, 0, size=size, altitude_km=H)
    assert (img[~inside] == 0).all() and (img[inside].max(axis=1) > 0).all()
    rgba = render.fisheye(80, 0, size=size, alpha=True)
    assert rgba.shape == (size, size, 4)
    assert (rgba[..., 3] == np.where(inside, 255, 0)).all()


def test_fisheye_orientation_north_up_east_left():
    d = render.fisheye_directions(101)
    assert d.azimuth[0, 50] == pytest.approx(0.0)  # top: north
    assert d.azimuth[50, 0] == pytest.approx(90.0)  # left: east
    assert d.azimuth[100, 50] == pytest.approx(180.0)  # bottom: south
    assert d.azimuth[50, 100] == pytest.approx(270.0)  # right: west
    # A Sun low in the east brightens the left edge of the circle.
    img = render.fisheye(80, 90, size=101, tone=None)
    assert img[50, 2].sum() > img[50, 98].sum()


def test_panorama_orientation_and_sun_column():
    w, h = 360, 60
    d = render.panorama_directions(w, h, center_azimuth=180.0)
    # Centred on south: north at the left edge, then east, south (middle), west, left to right.
    np.testing.assert_allclose(d.azimuth[0, [0, 90, 180, 270, 359]], [0.5, 90.5, 180.5, 270.5, 359.5])
    assert (d.azimuth == d.azimuth[0]).all()
    assert d.elevation[0, 0] == 90.0 and d.elevation[-1, 0] == 0.0
    # Daylight: the brightest pixel is in the Sun's column, and that is the middle.
    L = render.panorama(60.0, 200.0, width=w, height=h, tone=None) @ sky.LUMA_WEIGHTS
    i, j = np.unravel_index(np.argmax(L), L.shape)
    dd = render.panorama_directions(w, h, center_azimuth=200.0)
    assert abs(((dd.azimuth[i, j] - 200.0 + 180) % 360) - 180) <= 360 / w
    assert j in (w // 2 - 1, w // 2)
    # Centred elsewhere, the Sun moves with its azimuth: east of the centre is to the right.
    F2 = render.panorama(60.0, 200.0, width=w, height=h, center_azimuth=110.0, tone=None)
    j2 = np.unravel_index(np.argmax(F2 @ sky.LUMA_WEIGHTS), L.shape)[1]
    assert j2 - w // 2 == pytest.approx(90 / 360 * w, abs=1)


@settings(max_examples=30, deadline=None)
@given(st.floats(1.0, 50.0), st.floats(0.0, 50.0), st.integers(2, 64))
def test_zoom_keeps_the_bottom_row_on_the_dipped_horizon(zoom, altitude, height):
    d = render.panorama_directions(40, height, zoom=zoom, altitude_km=altitude)
    dip = float(sky.horizon_dip(altitude))
    assert d.elevation[-1, 0] == pytest.approx(-dip, abs=1e-9)
    assert d.elevation[0, 0] == pytest.approx(-dip + (90.0 + dip) / zoom, abs=1e-9)
    span = (d.azimuth[0, -1] - d.azimuth[0, 0]) % 360
    assert span == pytest.approx(360.0 / zoom * (1 - 1 / 40), rel=1e-9)


def test_mirror_symmetry_matches_the_unmirrored_loop():
    # Centred on the Sun the renderer computes half the columns; off-centre it computes all.
    a = render.panorama(85, 40.0, width=101, height=9, tone=None, dtype=np.float64)
    b = render.panorama(85, 40.0, width=101, height=9, center_azimuth=40.0 + 1e-7, tone=None,
                        dtype=np.float64)
    np.testing.assert_allclose(a, b, rtol=1e-6)
    np.testing.assert_array_equal(a, a[:, ::-1])


def test_environment_map_is_2_to_1_with_black_ground():
    H = 2.0
    env = render.environment_map(70, 100, width=64, altitude_km=H)
    assert env.shape == (32, 64, 3) and env.dtype == np.float32
    zen = (np.arange(32) + 0.5) / 32 * 180
    below = zen > 90 + float(sky.horizon_dip(H))
    assert (env[below] == 0).all() and (env[~below] > 0).all()
    ref = sky.indicatrix(70, zen[~below][:, None], (np.arange(64) + 0.5) / 64 * 360 - 100,
                         altitude_km=H)
    np.testing.assert_allclose(env[~below], ref, rtol=1e-5)


# --------------------------------------------------------------------------------------------
# Tone maps (Section 3.15) on hand values


def _one(F, **kw):
    return render.tone_map(np.array(F, dtype=float).reshape(1, 1, 3), **kw)[0, 0]


def test_tone_maps_on_hand_values():
    # Reinhard B·F/(1+F), B = 300: F = 1 → 150; F = 0.25 → 60; F = 10 → 272.7 → 255.
    assert list(_one([1.0, 0.25, 10.0])) == [150, 60, 255]
    # Soft: B·F/(1 + B·F/256): F = 1 → 300/(1 + 300/256) = 138.13 → 138; F = 0.1 → 30/1.1172 = 26.85 → 27.
    assert list(_one([1.0, 0.1, 0.0], tone="soft")) == [138, 27, 0]
    # Linear B·F, B = 150: 0.5 → 75; 1.7 → 255; 0.01 → 1.5 → 2 (rounded half up).
    assert list(_one([0.5, 1.7, 0.01], tone="linear")) == [75, 255, 2]
    # sRGB: 0.002 ≤ 0.0031308: 150·12.92·0.002 = 3.876 → 4; 0.5: 150·(1.055·0.5^(5/12) − 0.055) = 110.3.
    v = 150 * (1.055 * 0.5 ** (5 / 12) - 0.055)
    assert list(_one([0.002, 0.5, 1.0], tone="srgb")) == [4, round(v), 150]
    # Brightness overrides the default.
    assert list(_one([1.0, 1.0, 1.0], brightness=100)) == [50, 50, 50]


def test_vividness_on_hand_values():
    # F = (0.4, 0.2, 0.1), h = 1: F'(R) = 0.4·(2 − 1 + 1) = 0.8, F'(B) = 0.1·(0.5 − 1 + 1) = 0.05.
    got = _one([0.4, 0.2, 0.1], tone="linear", vividness=1.0)
    assert list(got) == [120, 30, round(150 * 0.05 + 1e-9)]
    # h = 0.5: F'(R) = 0.4·(0.5 + 1) = 0.6 → 90.
    assert _one([0.4, 0.2, 0.1], tone="linear", vividness=0.5)[0] == 90


def test_fused_tone_equals_tone_map_of_float_picture():
    for tone in render.TONES:
        for h in (0.0, 0.7):
            F = render.panorama(93, 0, width=50, height=20, tone=None, dtype=np.float64)
            a = render.panorama(93, 0, width=50, height=20, tone=tone, vividness=h)
            b = render.tone_map(F, tone, vividness=h)
            # The fused loop may differ in the last bit of F: a byte at most, rarely.
            diff = np.abs(a.astype(int) - b)
            assert diff.max() <= 1 and (diff > 0).mean() < 0.01
    img = render.panorama(60, 0)
    assert img.shape == (200, 800, 3) and img.dtype == np.uint8


def test_auto_exposure_is_reinhard_log_average():
    F = render.panorama(97, 0, width=60, height=20, tone=None, dtype=np.float64)
    L = F @ np.array([0.2125, 0.7154, 0.0721])
    logavg = math.exp(np.log(L).mean())
    assert render.log_average_luminance(F) == pytest.approx(logavg, rel=1e-12)
    a = render.panorama(97, 0, width=60, height=20, exposure="auto", key=0.18)
    b = render.tone_map(F * (0.18 / logavg), "reinhard")
    assert np.abs(a.astype(int) - b).max() <= 1
    # The scaled picture's log-average is the key.
    assert render.log_average_luminance(F * 0.18 / logavg) == pytest.approx(0.18, rel=1e-12)
    # A fisheye's exposure uses only the disc.
    fe = render.fisheye(97, 0, size=41, tone=None, dtype=np.float64)
    m = render.fisheye_mask(41)
    Lm = fe[m] @ np.array([0.2125, 0.7154, 0.0721])
    assert render.log_average_luminance(fe, m) == pytest.approx(math.exp(np.log(Lm).mean()), rel=1e-12)


@pytest.mark.parametrize("kwargs, word", [
    (dict(tone="gamma"), "tone"),
    (dict(brightness=-1.0), "brightness"),
    (dict(vividness=float("nan")), "vividness"),
    (dict(zoom=0.5), "zoom"),
    (dict(width=0), "width"),
    (dict(height=2.5), "height"),
    (dict(exposure="bright"), "exposure"),
    (dict(exposure=0.0), "exposure"),
    (dict(center_azimuth=float("inf")), "center_azimuth"),
    (dict(tone=None, exposure="auto"), "exposure"),
    (dict(width=100000, height=100000), "too large"),
])
def test_bad_arguments_are_one_line_errors(kwargs, word):
    with pytest.raises(EvkatError, match=word) as info:
        render.panorama(60, 0, **kwargs)
    assert "\n" not in str(info.value)


def test_model_range_errors_pass_through_as_value_errors():
    with pytest.raises(ValueError, match="turbidity"):
        render.panorama(60, 0, turbidity=0.5)
    with pytest.raises(EvkatError, match="single number"):
        render.panorama(np.array([60.0, 70.0]), 0)
    with pytest.raises(EvkatError, match="sun_azimuth"):
        render.fisheye(60, float("nan"))


def test_tone_map_refuses_non_finite_input():
    F = np.full((2, 2, 3), 0.5)
    F[1, 1, 2] = np.inf
    with pytest.raises(EvkatError, match="not finite"):
        render.tone_map(F)
    with pytest.raises(EvkatError, match="tone"):
        render.tone_map(np.ones((2, 2, 3)), ["reinhard"])


@settings(max_examples=60, deadline=None)
@given(st.floats(15.0, 87.0), st.floats(0.0, 360.0), st.floats(2.0, 10.0))
def test_daylight_sun_column_and_row_hold_the_brightest_pixel(sun_zenith, sun_azimuth, turbidity):
    # With aerosols (T ≥ 2) the aureole makes the Sun's surroundings the brightest sky. Without
    # them (T ≈ 1: MH = 0, no aureole) that holds only if a pixel falls on the 0.26° disc;
    # otherwise the Rayleigh horizon wins (θs = 50°, T = 1: the anti-solar horizon, F·L 0.7869
    # against 0.7865 below the Sun), so T = 1 is not a daylight case for this property.
    # Nor is a Sun within 3° of the horizon in very turbid air: there the aureole is
    # extinguished along the view and the Sun's vertical is nearly flat, its broad maximum some
    # degrees above the Sun (θs = 87.25°, T = 10: 8.6° above, L 1.278 against 1.267 a row above
    # the Sun; 4 of 561 (θs, T) on a 0.25° × 0.5 grid from 80° fail, all θs ≥ 87.25°, T ≥ 9;
    # none of 2 013 from 84° to 87°, every 0.05° and 0.25 in T).
    w, h = 800, 200
    L = render.panorama(sun_zenith, sun_azimuth, width=w, height=h, turbidity=turbidity,
                        tone=None) @ sky.LUMA_WEIGHTS
    i, j = np.unravel_index(np.argmax(L), L.shape)
    assert j in (w // 2 - 1, w // 2)  # the Sun's azimuth lies between the two middle columns
    # Rows are 90°/199 apart; refraction lifts the view by ζ = mvR/57 (< 0.7° here).
    d = render.panorama_directions(w, h)
    assert abs((90.0 - d.elevation[i, 0]) - sun_zenith) <= 90.0 / 199 + 0.7


# --------------------------------------------------------------------------------------------
# numba's cache (evkat.jit)

_CACHE_PROBE = """
import sys
from evkat.pictures import render
render.panorama(60.0, 180.0, width=16, height=8)
render.fisheye(60.0, 180.0, size=9)
from evkat import jit, sky
sky.zenith_luminance(96.0)  # the array kernels, built on first use
print(jit.cache_dir())
"""


def test_compiled_kernels_are_cached_outside_the_package(tmp_path):
    """Every compiled function of the model and the renderer goes to the user cache folder, none
    into the package (files there outlive `pip uninstall` and shadow a later editable install)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import evkat

    package = Path(evkat.__file__).resolve().parent
    before = {p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")}
    env = dict(os.environ, EVKAT_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", _CACHE_PROBE], env=env, check=True,
                         capture_output=True, text=True).stdout.strip()
    folder = Path(out)
    assert folder.parent == tmp_path and folder.name.startswith("numba-")
    cached = {p.name.split(".")[1].split("-")[0] for p in folder.glob("*.nbi")}
    assert {"_panorama_loop", "_fisheye_loop", "_pack_rows", "_row_terms_array",
            "_pixel_F_array"} <= cached
    assert {p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")} == before


_IMPORT_PROBE = """
import numba.core.registry as registry
import evkat.sky, evkat.pictures.render
from evkat import jit, sky
print(sorted(p.name for p in jit.cache_dir().glob("*")))
sky.zenith_luminance([96.0, 100.0])  # an array of scenes (one scene calls the scalar kernels)
print(sorted(p.name.rsplit("-", 1)[0] for p in jit.cache_dir().glob("*.nbi")))
"""


def test_importing_the_model_and_renderer_compiles_and_loads_nothing(tmp_path):
    """Kernels are built when first used (evkat.jit.lazy), not at import: with an empty cache
    an import writes no compiled code (an eager vectorize/guvectorize compiles and saves it),
    and the array kernels are built on their first call."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, EVKAT_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", _IMPORT_PROBE], env=env, check=True,
                         capture_output=True, text=True).stdout.splitlines()
    assert out[0] == "[]"
    assert out[1] == str(sorted(
        ["paper.relative_air_mass", "paper.tangent_height", "paper._relative_air_mass",
         "paper._tangent_height", "paper._row_terms_array", "guf-paper._row_terms_array",
         "paper._pixel_F_array", "guf-paper._pixel_F_array",
         # gufuncs: their loop wrappers are cached too (a vectorize ufunc's are rebuilt)
         "guf-paper.relative_air_mass", "guf-paper.tangent_height"]))
    import numpy as np

    from evkat import sky
    # m0 = √(r² + 2r + 1) − r = 1 at cos θ = 1.
    assert np.isclose(sky.relative_air_mass(1.0, 500.0), 1.0)
    assert sky.relative_air_mass.ufunc.nin == 2


def test_cache_folder_changes_with_either_kernel_file(tmp_path):
    """The renderer inlines sky.row_F and sky.pixel_F: an edit to the model alone must select a
    new cache folder, or numba would load the renderer's machine code with the old equations."""
    import shutil
    from pathlib import Path

    import evkat
    from evkat import jit

    package = Path(evkat.__file__).resolve().parent
    for name in jit.KERNEL_SOURCES:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(package / name, tmp_path / name)
    original = jit.sources_hash(tmp_path)
    assert original == jit.sources_hash(package) and jit.cache_dir().name == f"numba-{original}"
    seen = {original}
    for name in jit.KERNEL_SOURCES:
        text = (tmp_path / name).read_text(encoding="utf-8")
        (tmp_path / name).write_text(text.replace("1.0", "1.00", 1), encoding="utf-8")
        seen.add(jit.sources_hash(tmp_path))
        (tmp_path / name).write_text(text, encoding="utf-8")
    assert len(seen) == len(jit.KERNEL_SOURCES) + 1 and jit.sources_hash(tmp_path) == original


def test_kernels_take_named_fields():
    """sky.row_F and sky.pixel_F read the scene by name (RowScene, PixelScene) and give the row
    terms by name; they equal the array API's."""
    scene = sky.scene_terms(95.0, altitude_km=1.0, turbidity=4.0, ozone_du=280.0)
    rows = sky.row_terms(scene, 70.0)
    r = sky.row_F(70.0, sky.row_scene(scene))
    assert isinstance(r, sky.RowValues) and len(r.channels) == 3
    assert r.Hv == rows.Hv and r.mvR == rows.mvR and r.V2 == rows.V2
    for c, ch in enumerate(r.channels):
        assert (ch.tau_vR, ch.S, ch.FR, ch.FM_row, ch.TA) == (
            rows.tau_vR[c], rows.S[c], rows.FR[c], rows.FM_row[c], rows.TA[c])
    cg = float(sky.cos_incidence(scene, rows, 30.0))
    F = sky.pixel_F(cg, r.V2, tuple(rows.FR), tuple(rows.FM_row), tuple(rows.TA),
                    sky.pixel_scene(scene))
    assert np.array_equal(F, sky.pixel_indicatrix(scene, rows, cg))


# --- The whole night sky (Issue 11): the Moon as a second source, the night floor --------------


def _whole_sky_reference(el, az, sun, moon, sqm, **kw):
    from evkat.sky.glow import night_sky

    return night_sky(90.0 - el, az, sun[0], sun[1], *moon, sqm=sqm, **kw).total


WHOLE_SKY_SCENES = [
    ((125.0, 10.0), (40.0, 120.0, -12.0)),  # the Sun's weight 0 (W3 − 1e-5 underflows)
    ((100.0, 250.0), (75.0, 200.0, -8.5)),  # both sources
    ((130.0, 10.0), (40.0, 300.0, -12.0)),  # the Moon alone, centred: the mirrored loop
    ((100.0, 300.0), (160.0, 10.0, -10.0)),  # the Moon far below (weight 0): the Sun mirrored
    ((97.0, 300.0), (60.0, 80.0, -11.0)),  # the Sun centred, the Moon not: the Sun on half a row
    ((97.0, 120.0), (60.0, 300.0, -11.0)),  # the Moon centred, the Sun not: the Moon first
]


def _check_whole_sky(sun, moon, rtol, **kw):
    """Rendered F times 1e4·W3 of the Sun's scene (the picture's convention) against
    evkat.sky.glow.night_sky in every pixel's direction, panorama and fisheye."""
    from evkat.sky import LUMA_WEIGHTS

    air = {k: v for k, v in kw.items() if k != "model"}
    W3 = float(sky.scene_terms(sun[0], **air).W3)
    F = render.panorama(*sun, width=64, height=16, tone=None, dtype=np.float64, moon=moon,
                        sqm=20.5, center_azimuth=300.0, **kw)
    d = render.panorama_directions(64, 16, center_azimuth=300.0, altitude_km=kw.get("altitude_km", 0.0))
    ref = _whole_sky_reference(d.elevation, d.azimuth, sun, moon, 20.5, **kw)
    np.testing.assert_allclose(1e4 * W3 * (F @ LUMA_WEIGHTS), ref, rtol=rtol)
    # The fisheye (an even size: its zenith pixel has no azimuth convention to differ by).
    F = render.fisheye(*sun, size=32, tone=None, dtype=np.float64, moon=moon, sqm=20.5, **kw)
    az, el = render.fisheye_directions(32, altitude_km=kw.get("altitude_km", 0.0))
    inside = render.fisheye_mask(32)
    ref = _whole_sky_reference(el[inside], az[inside], sun, moon, 20.5, **kw)
    np.testing.assert_allclose(1e4 * W3 * (F[inside] @ LUMA_WEIGHTS), ref, rtol=rtol)


@pytest.mark.parametrize("sun, moon", WHOLE_SKY_SCENES)
def test_moonlit_pictures_are_the_whole_sky_model(sun, moon):
    """The paper mode's whole sky is evkat.sky.glow.night_sky (sunlight, moonlight by the
    paper's model with the Moon as the source, natural glow, artificial light)."""
    _check_whole_sky(sun, moon, 1e-9)


@pytest.mark.parametrize("sun, moon", WHOLE_SKY_SCENES)
@pytest.mark.parametrize("altitude_km", [0.0, 2.0])
def test_measured_moonlit_pictures_are_the_measured_whole_sky(sun, moon, altitude_km):
    """The measured mode's whole sky is night_sky(model="measured"): the mode's sunlight and
    moonlight (gains, horizon, lobe about each source; the twilight corrections for the Sun)
    and the floor, counted once (the lobe a polynomial: to 1e-6, as for the Sun-only mode)."""
    _check_whole_sky(sun, moon, 1e-6, model="measured", altitude_km=altitude_km)


def test_a_moonlit_sky_is_brighter_and_the_moon_side_brightest():
    night = (120.0, 0.0)  # the Sun 30° down
    dark = render.panorama(*night, sqm=21.5, center_azimuth=90.0)
    lit = render.panorama(*night, moon=(60.0, 90.0, -12.5), sqm=21.5, center_azimuth=90.0)
    assert lit.mean() > dark.mean() + 1.0
    # The picture centres on azimuth 90°, the Moon's: its half is brighter than the far side.
    w = lit.shape[1]
    assert lit[:, w // 4: 3 * w // 4].mean() > lit[:, : w // 8].mean()
    # Without the Moon or a darkness the picture is the paper's, unchanged.
    np.testing.assert_array_equal(render.panorama(*night), render.panorama(*night, moon=None))
