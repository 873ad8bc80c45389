"""The measured-sky mode (evkat.sky.measured): its properties, the held-out procedure, and the
goal figures of issue 13 (held out; skipped without ../shared)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from evkat import sky
from evkat.errors import EvkatError
from evkat.sky import measured as msky
from evkat.sky import paper, photometry
from evkat.sky.floor import NATURAL_ZENITH_MAG

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
HAVE_DATA = (SHARED / "clear-sky").is_dir() and (SHARED / "sqm" / "cork-2019").is_dir()
needs_data = pytest.mark.skipif(not HAVE_DATA, reason="needs ../shared/data/clear-sky and "
                                "../shared/data/sqm/cork-2019 (the measured skies the mode is fitted on)")

TS = np.array([20.0, 60.0, 85.0, 92.0, 97.0, 103.0, 110.0])
TV = np.array([0.0, 30.0, 60.0, 80.0, 89.5])[:, None, None]
DPHI = np.array([0.0, 45.0, 120.0, 180.0])[:, None]


# --- paper mode unchanged ---------------------------------------------------------------------


def test_paper_mode_is_the_paper_exactly():
    for kw in ({}, {"altitude_km": 2.0, "turbidity": 5.0, "ozone_du": 250.0}):
        for f, g in ((sky.luminance, paper.luminance), (sky.channel_luminance, paper.channel_luminance),
                     (sky.indicatrix, paper.indicatrix)):
            assert np.array_equal(f(TS, TV, DPHI, **kw), g(TS, TV, DPHI, **kw))
            assert np.array_equal(f(TS, TV, DPHI, model="paper", **kw), g(TS, TV, DPHI, **kw))
        assert np.array_equal(sky.zenith_luminance(TS, **kw), paper.zenith_luminance(TS, **kw))


def test_no_correction_is_the_paper():
    """With every correction off the mode's formula gives the paper's channels exactly."""
    got = msky.measured_channels(TS, TV, DPHI, altitude_km=1.0, params=msky.NONE)
    assert np.array_equal(got, paper.channel_luminance(TS, TV, DPHI, altitude_km=1.0))


def test_unknown_model_is_one_clear_error():
    with pytest.raises(EvkatError, match="allowed 'paper', 'measured'"):
        sky.luminance(30.0, 0.0, 0.0, model="measure")
    with pytest.raises(EvkatError, match="MeasuredSky"):
        msky.measured_channels(30.0, 0.0, 0.0, params={"horizon": 0.1})


# --- the mode's properties ----------------------------------------------------------------------


@pytest.mark.parametrize("H", [0.0, 1.0, 2.635, 5.0])
def test_night_floor_independent_of_altitude(H):
    """Sun 30° down: the zenith is the natural glow, 21.9 mag/arcsec², at every altitude (the
    paper's floor is 21.80 at sea level and 22.16 at 2.635 km)."""
    m = photometry.luminance_to_mag(sky.zenith_luminance(120.0, model="measured", altitude_km=H))
    assert m == pytest.approx(NATURAL_ZENITH_MAG, abs=0.005)


def test_paper_floor_depends_on_altitude():
    """The paper's own floor moves with altitude (what correction 1 removes), as documented."""
    m = photometry.luminance_to_mag(paper.zenith_luminance(120.0, altitude_km=np.array([0.0, 2.635])))
    assert m[0] == pytest.approx(21.80, abs=0.01) and m[1] == pytest.approx(22.16, abs=0.01)


@pytest.mark.parametrize("ts", [96.0, 98.0, 100.0, 103.0])
def test_twilight_does_not_darken_with_altitude(ts):
    """Once the Earth's shadow at the zenith is above the observer, the zenith twilight is sea
    level's, per channel (correction 2)."""
    assert msky.shadow_height(ts) > 5.0
    Y = [sky.channel_luminance(ts, 0.0, 0.0, model="measured", altitude_km=H) for H in (0.0, 2.635, 5.0)]
    np.testing.assert_allclose(Y[1], Y[0], rtol=1e-4)
    np.testing.assert_allclose(Y[2], Y[0], rtol=1e-4)
    # ... where the paper's zenith darkens by 0.3–0.9 mag from 0 to 2.635 km.
    drop = photometry.luminance_to_mag(paper.zenith_luminance(ts, altitude_km=2.635) / paper.zenith_luminance(ts) * 108000.0)
    assert drop > 0.25


def test_daylight_altitude_factor_is_one():
    p = msky.MEASURED
    a = msky.measured_channels(TS[:3], TV, DPHI, altitude_km=2.0, params=p)
    b = msky.measured_channels(TS[:3], TV, DPHI, altitude_km=2.0,
                               params=p.replace(altitude_twilight=False))
    assert np.array_equal(a, b)


def test_shape_corrections_keep_the_zenith():
    """Corrections 5 and 6 are normalised at the zenith: the zenith luminance does not change."""
    p = msky.MEASURED
    flat = p.replace(horizon=0.0, lobe=(0.0, 0.0))
    for H in (0.0, 1.5):
        np.testing.assert_allclose(sky.zenith_luminance(TS, model="measured", params=p, altitude_km=H),
                                   sky.zenith_luminance(TS, model="measured", params=flat, altitude_km=H),
                                   rtol=1e-3)


def test_channel_gains_act_on_the_sunlight_only():
    p = msky.MEASURED
    Y = msky.measured_channels(40.0, TV, DPHI, params=p)
    Y1 = msky.measured_channels(40.0, TV, DPHI, params=p.replace(gains=(1.0, 1.0, 1.0)))
    floor = msky.natural_glow(np.broadcast_to(TV, Y.shape[:-1]))[..., None]
    np.testing.assert_allclose((Y - floor) / (Y1 - floor), np.broadcast_to(p.gains, Y.shape), rtol=1e-9)


def _max_step(values):
    """Largest jump in ln L between neighbouring samples."""
    return np.abs(np.diff(np.log(values))).max()


def _continuous(f, lo, hi, step):
    """A jump does not shrink when the step is halved; a continuous curve's steps do."""
    coarse = _max_step(f(np.arange(lo, hi, step)))
    fine = _max_step(f(np.arange(lo, hi, step / 2.0)))
    return fine < 0.6 * coarse, coarse, fine


@pytest.mark.parametrize("H", [0.0, 2.635])
def test_continuous_in_the_sun_zenith_angle(H):
    """No jump at sunset, at the twilight knots (95°, 100°, 108°) or anywhere between 80° and
    115°: halving the step of θs halves the largest change of ln L."""
    for tv, dphi in ((0.0, 0.0), (80.0, 30.0), (85.0, 180.0)):
        f = lambda ts: sky.luminance(ts, tv, dphi, model="measured", altitude_km=H)  # noqa: E731
        assert np.all(np.isfinite(f(np.arange(80.0, 115.0, 0.01))))
        ok, coarse, fine = _continuous(f, 80.0, 115.0, 0.004)
        assert ok, (tv, dphi, coarse, fine)


def test_continuous_over_the_sky():
    for ts in (30.0, 75.0, 95.0):
        ok, *steps = _continuous(lambda tv: sky.luminance(ts, tv, 20.0, model="measured"), 0.0, 90.0, 0.02)
        assert ok, steps
        ok, *steps = _continuous(lambda d: sky.luminance(ts, 60.0, d, model="measured"), 0.0, 360.0, 0.05)
        assert ok, steps


def test_twilight_offset_is_zero_in_daylight_and_held_beyond_18():
    r = msky.MEASURED.twilight
    assert np.all(msky.twilight_offset(np.array([0.0, 45.0, 90.0]), r) == 0.0)
    held = msky.twilight_offset(np.array([108.0, 115.0, 170.0]), r)
    assert np.all(held == held[0])


def test_shadow_height():
    """R·(sec δ − 1): 0 at sunset, 24.3 km at δ = 5°, 144 km at 12°."""
    assert msky.shadow_height(np.array([80.0, 90.0, 95.0, 102.0])) == pytest.approx(
        [0.0, 0.0, 24.30, 142.0], abs=0.5)


# --- the fit and the held-out procedure (the data) --------------------------------------------


@pytest.fixture(scope="module")
def comparison():
    from evkat.validation import measured as vm

    return vm.compute()


@needs_data
def test_shipped_coefficients_are_the_fit(comparison):
    f, m = comparison.fit, msky.MEASURED
    assert f.twilight == pytest.approx(m.twilight, abs=1e-3)
    assert f.gains == pytest.approx(m.gains, abs=1e-3)
    assert f.horizon == pytest.approx(m.horizon, abs=1e-3)
    assert f.lobe == pytest.approx(m.lobe, abs=1e-3)


@needs_data
def test_a_held_out_scan_never_reaches_its_fit():
    """Change scan i's measurements: fold i's fit is unchanged, the folds that saw it move."""
    from evkat.validation import comparison as cmp, kider, measured as vm

    csv = kider.find_csv()
    bases = vm.kider_bases([cmp.geometry(s) for s in kider.load_scans(csv)[:6]],
                           csv.parent.parent / "bruneton-inputs" / "astm-g173.txt")
    before = vm.leave_one_scan_out(bases)
    g = bases[2].geometry
    scan = dataclasses.replace(g.scan, luminance=g.scan.luminance * (1.0 + 0.5 * np.cos(np.radians(g.sun_angle))))
    bent = bases[:2] + [dataclasses.replace(bases[2], geometry=dataclasses.replace(g, scan=scan),
                                            meas_BG=bases[2].meas_BG * 1.3)] + bases[3:]
    after = vm.leave_one_scan_out(bent)
    assert after[2] == before[2]
    for i in (0, 1, 3, 4, 5):
        assert after[i] != before[i]


@needs_data
def test_a_held_out_night_never_reaches_its_prediction(comparison):
    from evkat.validation import measured as vm, moon as cork

    r = cork.compute()
    pts = vm.twilight_points(r, comparison.fit.gains)
    k = int(np.bincount(pts.night[pts.night >= 0]).argmax())
    before = vm.leave_one_night_out(pts)
    bent = dataclasses.replace(pts, measured=np.where(pts.night == k, pts.measured + 1.0, pts.measured))
    after = vm.leave_one_night_out(bent)
    sel = pts.night == k
    np.testing.assert_array_equal(after[sel], before[sel])
    assert not np.allclose(after[~sel & (pts.night >= 0)], before[~sel & (pts.night >= 0)])


@needs_data
def test_the_whole_night_comparison_is_the_mode_and_held_out(comparison, monkeypatch):
    """The Cork whole-night column (every class: twilight, moonless, moonlit) is what
    zenith_prediction(model="measured") gives for the shipped coefficients, and one night's
    readings never reach that night's prediction."""
    from evkat.night.prediction import zenith_prediction
    from evkat.validation import measured as vm, moon as cork

    r = comparison.cork
    pts = vm.twilight_points(r, comparison.fit.gains)
    k = int(np.bincount(pts.night[pts.night >= 0]).argmax())
    sel = r.night == k
    before = vm.cork_whole_night(r, comparison.fit, pts)
    bent = dataclasses.replace(pts, measured=np.where(pts.night == k, pts.measured + 1.0, pts.measured))
    after = vm.cork_whole_night(r, comparison.fit, bent)
    for name in (vm.CORK_MEASURED, vm.CORK_MEASURED_SITE):
        np.testing.assert_array_equal(after[name][sel], before[name][sel])
        assert not np.allclose(after[name][~sel], before[name][~sel])
    # With the shipped rates for every night, the column is the library's measured mode.
    monkeypatch.setattr(vm, "fit_twilight", lambda points, select=None: msky.MEASURED.twilight)
    shipped = vm.cork_whole_night(r, msky.MEASURED, pts)
    times = (r.seconds * 1e9).astype("int64").astype("datetime64[ns]")
    expect = zenith_prediction(times, cork.SITE["latitude"], cork.SITE["longitude"],
                               cork.SITE["height_m"], model="measured").mag
    np.testing.assert_allclose(shipped[vm.CORK_MEASURED], expect, atol=1e-9)


@needs_data
def test_paper_mode_figures_are_the_documented_ones(comparison):
    """The paper-mode side of the table is docs/validation.md's (16.9 %, 1.11, 0.89×, 1.19×,
    0.78 mag at Paranal)."""
    kp = comparison.kider_paper
    assert np.median(kp["rms"]) == pytest.approx(0.169, abs=0.001)
    assert np.median(kp["zenith_ratio"]) == pytest.approx(1.11, abs=0.005)
    assert kp["BG"] == pytest.approx(0.89, abs=0.01) and kp["RG"] == pytest.approx(1.19, abs=0.01)
    ts, pv, m = comparison.patat_paper
    assert np.sqrt(np.mean((m - pv) ** 2)) == pytest.approx(0.78, abs=0.01)


@needs_data
def test_goals_held_out(comparison):
    """Issue 13's goals, every figure held out (leave one scan out, one night out; Patat never
    fitted)."""
    goals = comparison.goals()
    missed = {name: value for name, (value, met) in goals.items() if not met}
    assert not missed, missed
    # Every Cork bin from −4° to −18° has readings (the bright-twilight extension).
    from evkat.validation import measured as vm

    bins = vm.cork_bins(comparison.cork_elevation, comparison.cork_measured)
    assert all(n >= 5 for n, _ in bins.values())


def test_sunlight_plus_floor_is_the_mode():
    """The sunlight component (for sums of named components, sky.glow) plus the natural glow is
    the mode; at night the sunlight is gone."""
    Y = msky.measured_channels(TS, TV, DPHI, altitude_km=1.0)
    sun = msky.sunlight_channels(TS, TV, DPHI, altitude_km=1.0)
    from evkat.sky.moonlight import paper_extinction

    floor = msky.natural_glow(np.broadcast_to(TV, Y.shape[:-1]).astype(float), altitude_km=1.0,
                              extinction=paper_extinction(1.0))
    np.testing.assert_allclose(Y, sun + floor[..., None], rtol=1e-12)
    assert np.all(msky.sunlight_channels(125.0, TV[:, 0, 0], 0.0) < 1e-9)


@pytest.mark.parametrize("ts,H", [(35.0, 0.0), (80.0, 1.2), (95.0, 2.635), (101.0, 0.0),
                                  (91.02, 2.0), (103.3, 5.0)])
def test_picture_terms_give_the_mode(ts, H):
    """What a renderer draws from the paper's F and the picture terms is the mode's indicatrix
    (the lobe a polynomial: to 1e-6; an 8-bit step is 4e-3)."""
    tv = np.array([0.0, 10.0, 45.0, 80.0, 89.9])
    dphi = np.array([0.0, 5.0, 30.0, 90.0, 150.0, 180.0])[:, None]
    t = msky.picture_terms(ts, tv, altitude_km=H)
    F = paper.indicatrix(ts, tv, dphi, altitude_km=H)
    scene = paper.scene_terms(ts, altitude_km=H)
    c = paper.cos_incidence(scene, paper.row_terms(scene, tv), dphi)
    lobe = np.vectorize(lambda x: msky.lobe_factor(t.lobe, x))(c)
    got = F * t.row_gain * lobe[..., None] + t.row_floor[:, None]
    np.testing.assert_allclose(got, sky.indicatrix(ts, tv, dphi, model="measured", altitude_km=H),
                               rtol=1e-6)


def test_the_pictures_sea_level_zenith_table_is_the_direct_value():
    """Correction 2's sea-level zenith, tabulated per air for pictures, against the direct
    value at 4 000 random θs over all of twilight and night and random airs: within 3e-7 (its
    cells are checked to 1e-7 at three points each; 1.7e-7 measured between them), exact (the
    direct value) in the cells that fail their check, e.g. at the model's kink near 91°."""
    rng = np.random.default_rng(2026)
    worst = 0.0
    for _ in range(4000):
        ts = float(rng.uniform(90.0, 180.0))
        air = dict(turbidity=float(rng.uniform(2.0, 8.0)), ozone_du=float(rng.choice([220.0, 300.0, 380.0])))
        floor = bool(rng.integers(2))
        got = msky._sea_level_zenith_at(ts, air["turbidity"], air["ozone_du"], paper.EARTH, floor)
        want = msky.sea_level_zenith(ts, **air, floor=floor)
        assert got.shape == (3,) and np.all(np.isfinite(got))
        scale = np.where(want > 0.0, want, 1.0)
        worst = max(worst, float(np.max(np.abs(got - want) / scale)))
    assert worst <= 3e-7
    # The cells that fail their check (the kinks from 90° to 92.4° at T = 3) are computed
    # directly: the same bits.
    chunk = msky.SEA_STEP_DEG * msky.SEA_CHUNK_CELLS
    _, good = msky._sea_chunk(0, 3.0, 300.0, paper.EARTH, True)
    assert 0 < np.count_nonzero(~good) < good.size
    for cell in np.nonzero(~good)[0][:5]:
        ts = 90.0 + (cell + 0.37) * msky.SEA_STEP_DEG
        assert ts < 90.0 + chunk
        np.testing.assert_array_equal(msky._sea_level_zenith_at(ts, 3.0, 300.0, paper.EARTH, True),
                                      msky.sea_level_zenith(ts))


def test_a_pictures_twilight_offset_is_the_arrays():
    """The one-Sun path of correction 3 (floats, for pictures) gives twilight_offset's bits at
    random θs, at the knots and on every node of the standard table."""
    rng = np.random.default_rng(11)
    ts = np.r_[rng.uniform(85.0, 130.0, 5000), 90.0 + np.array(msky.TWILIGHT_KNOTS),
               90.0 + np.arange(0.0, 18.0, 0.002)]
    want = msky.twilight_offset(ts, msky.MEASURED.twilight)
    got = np.array([msky.twilight_offset(float(t), msky.MEASURED.twilight) for t in ts])
    np.testing.assert_array_equal(got, want)
    assert msky.twilight_offset(100.0, None) == 0.0


def test_the_altitude_factor_of_one_scene_is_the_arrays():
    """altitude_factor's one-scene path (floats) equals its array path at random scenes."""
    rng = np.random.default_rng(7)
    ts, H = rng.uniform(80.0, 130.0, 400), rng.choice([0.0, 0.5, 2.0, 5.0], 400)
    many = msky.altitude_factor(paper.scene_terms(ts, altitude_km=H), paper.scene_terms(ts))
    for i in range(ts.size):
        one = msky.altitude_factor(paper.scene_terms(ts[i], altitude_km=H[i]),
                                   paper.scene_terms(ts[i]))
        np.testing.assert_allclose(one, many[i], rtol=1e-15, atol=0)


# --- the renderer ---------------------------------------------------------------------------------

RENDER_SCENES = [dict(sun_zenith=35.0, sun_azimuth=120.0, altitude_km=0.0),
                 dict(sun_zenith=88.0, sun_azimuth=250.0, altitude_km=1.5, turbidity=5.0),
                 dict(sun_zenith=97.0, sun_azimuth=300.0, altitude_km=2.635, ozone_du=250.0)]


@pytest.mark.parametrize("scene", RENDER_SCENES)
@pytest.mark.parametrize("center", [None, 47.0])
def test_panorama_measured_equals_the_mode(scene, center):
    """The float panorama in measured mode is sky.indicatrix(model="measured") in its
    directions (the lobe a polynomial: to 1e-6), mirrored or not."""
    from evkat.pictures import render

    kw = dict(scene)
    zs, az = kw.pop("sun_zenith"), kw.pop("sun_azimuth")
    F = render.panorama(zs, az, width=41, height=13, center_azimuth=center, tone=None,
                        dtype=np.float64, model="measured", **kw)
    d = render.panorama_directions(41, 13, center_azimuth=az if center is None else center,
                                   altitude_km=kw["altitude_km"])
    ref = sky.indicatrix(zs, 90.0 - d.elevation, d.azimuth - az, model="measured", **kw)
    np.testing.assert_allclose(F, ref, rtol=1e-6)
    # The paper mode is untouched by the new argument.
    assert np.array_equal(render.panorama(zs, az, width=41, height=13, center_azimuth=center,
                                          tone=None, dtype=np.float64, **kw),
                          render.panorama(zs, az, width=41, height=13, center_azimuth=center,
                                          tone=None, dtype=np.float64, model="paper", **kw))


@pytest.mark.parametrize("scene", RENDER_SCENES)
@pytest.mark.parametrize("size", [1, 16, 33])
def test_fisheye_and_environment_map_measured_equal_the_mode(scene, size):
    from evkat.pictures import render

    kw = dict(scene)
    zs, az = kw.pop("sun_zenith"), kw.pop("sun_azimuth")
    F = render.fisheye(zs, az, size=size, tone=None, dtype=np.float64, model="measured", **kw)
    d = render.fisheye_directions(size, altitude_km=kw["altitude_km"])
    inside = render.fisheye_mask(size)
    if size % 2:
        d.azimuth[size // 2, size // 2] = az
    ref = sky.indicatrix(zs, 90.0 - d.elevation[inside], d.azimuth[inside] - az, model="measured", **kw)
    np.testing.assert_allclose(F[inside], ref, rtol=1e-6)
    env = render.environment_map(zs, az, width=2 * size + 2, dtype=np.float64, model="measured", **kw)
    paper_env = render.environment_map(zs, az, width=2 * size + 2, dtype=np.float64, **kw)
    assert ((env == 0) == (paper_env == 0)).all()  # the same rows are sky
    u8 = render.fisheye(zs, az, size=size, model="measured", **kw)
    assert u8.dtype == np.uint8 and u8.shape == (size, size, 3)


def test_render_unknown_model_is_one_clear_error():
    from evkat.pictures import render

    with pytest.raises(EvkatError, match="allowed 'paper', 'measured'"):
        render.panorama(40.0, 0.0, width=8, height=4, model="Measured")


@pytest.mark.parametrize("lobe", [msky.MEASURED.lobe, (0.0, 0.0, 0.0), (-0.3, 1.0, 0.5)])
def test_the_pictures_lobe_polynomial_is_the_formula(lobe):
    """The renderer's lobe (two degree-10 polynomials in w = √(1 − |cos γ′|), w in float32) is
    the formula exp ℓ(γ′) with math.acos and math.exp to 5e-7 (LOBE_POLYNOMIAL_TOLERANCE) at
    every angle, the inner 15°, both ends and both sides of γ = 90° (where the halves meet)
    included."""
    b, c, d = lobe
    poly = msky.lobe_polynomial(b, c, d)
    x = np.r_[np.cos(np.radians(np.linspace(0.0, 180.0, 3601))), -1.0, 1.0, msky.LOBE_INNER_COS,
              np.linspace(-1e-6, 1e-6, 21), np.nextafter(0.0, -1.0)]
    got = np.array([msky.lobe_factor(poly, v) for v in x])
    want = np.exp([msky._lobe_exponent(v, b, c, d) for v in x])
    np.testing.assert_allclose(got, want, rtol=5e-7)


def test_a_lobe_too_steep_for_the_polynomial_is_one_clear_error():
    with pytest.raises(EvkatError, match="too steep"):
        msky.lobe_polynomial(0.0, 400.0, 0.0)


def test_measured_pictures_darken_steadily_after_sunset():
    """A tone-mapped picture of the measured mode is exposed by the mode's own brightness
    (PictureTerms.exposure), not the paper's W3, whose steep fall 1°-2° below the horizon the
    mode corrects: the picture darkens monotonically with the Sun's depression, as its zenith
    luminance does, and its zenith pixel keeps the paper's exposure."""
    from evkat.pictures import render

    depressions = np.arange(0.0, 8.01, 0.25)
    means = [render.panorama(90.0 + d, 240.0, width=160, height=40, model="measured").mean()
             for d in depressions]
    lz = [float(msky.zenith_luminance(90.0 + d, model="measured")) for d in depressions]
    assert all(b < a for a, b in zip(lz, lz[1:]))
    assert all(b < a for a, b in zip(means, means[1:])), np.round(means, 2)


def test_float_pictures_keep_the_papers_units_in_the_measured_mode():
    """F = luminance / (1e4·W3) with the paper's W3 for a float picture (what FITS and EXR
    convert to cd/m² with the header's W3), whatever the exposure of a toned one."""
    from evkat.pictures import render

    F = render.panorama(92.0, 240.0, width=64, height=16, model="measured", tone=None,
                        dtype=np.float64)
    d = render.panorama_directions(64, 16, center_azimuth=240.0)
    scene = paper.scene_terms(92.0)
    want = msky.measured_channels(92.0, 90.0 - d.elevation, d.azimuth - 240.0) / (
        1e4 * float(scene.W3))
    np.testing.assert_allclose(F, want, rtol=1e-6)
