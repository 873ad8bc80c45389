"""evkat.sky.moonlight: Krisciunas & Schaefer 1991 against an independent implementation's
documented value and the paper's published constants; the paper-driven Moon against the
paper itself; properties both must have (phase, symmetry, scaling with the Moon's light)."""

import numpy as np
import pytest

from evkat.astro.moon import moon_magnitude
from evkat.errors import EvkatError
from evkat.sky import paper, photometry
from evkat.sky.moonlight import (MOON_COLOUR, NANOLAMBERT, NIGHTGLOW_W3, ks_air_mass,
                                 ks_moon_illuminance, ks_moonlight, ks_moonlight_nl,
                                 ks_scattering, mag_to_nanolamberts, moon_sun_ratio,
                                 nanolamberts_to_mag, paper_extinction, paper_moonlight,
                                 paper_moonlight_channels, scattered_channels, separation)


# --- Krisciunas & Schaefer 1991 ----------------------------------------------------------------

def test_ks_matches_specsim_documented_example():
    # specsim (DESI's spectral simulator) documents its independent implementation of K&S 1991:
    # krisciunas_schaefer(obs_zenith=20°, moon_zenith=70°, separation=50°, moon_phase=0.25,
    # k=0.15) = 19.855 mag/arcsec². Its moon_phase 0.25 is a phase angle of 45°.
    # (specsim.readthedocs.io, specsim.atmosphere.krisciunas_schaefer.)
    b = ks_moonlight_nl(20.0, 70.0, 50.0, moon_magnitude(45.0), extinction=0.15)
    assert float(nanolamberts_to_mag(b)) == pytest.approx(19.855, abs=0.0005)


def test_ks_published_constants():
    # Eq. 3 at the horizon: X(90°) = 1/√0.04 = 5; eq. 9 and eq. 8 at full Moon.
    assert float(ks_air_mass(90.0)) == pytest.approx(5.0)
    assert float(ks_air_mass(0.0)) == 1.0
    assert float(ks_moon_illuminance(-12.73)) == pytest.approx(10 ** (-0.4 * 3.84))
    # Eq. 21 at 90°: the Rayleigh term 10^5.36·1.06 plus the Mie term 10^(6.15 − 2.25).
    assert float(ks_scattering(90.0)) == pytest.approx(10 ** 5.36 * 1.06 + 10 ** 3.9)
    # The small-angle branch (eq. 19) below 10°.
    assert float(ks_scattering(5.0)) == pytest.approx(10 ** 5.36 * (1.06 + np.cos(np.radians(5)) ** 2)
                                                       + 6.2e7 / 25.0)


def test_ks_conversion_agrees_with_the_papers_independent_one():
    # K&S eq. 1 (nanolamberts) and the sky paper's Yz = 108·10^(−0.4·Iz) kcd/m² (its ref. [73])
    # are two published conversions of V mag/arcsec²: within 1 % over the night's range.
    v = np.linspace(15.0, 23.0, 33)
    ks = mag_to_nanolamberts(v) * NANOLAMBERT
    assert np.max(np.abs(ks / photometry.mag_to_luminance(v) - 1.0)) < 0.01
    assert np.allclose(nanolamberts_to_mag(mag_to_nanolamberts(v)), v, atol=1e-12)


def test_ks_properties():
    rng = np.random.default_rng(4)
    z, zm, rho = rng.uniform(0, 89, 200), rng.uniform(0, 89, 200), rng.uniform(1, 179, 200)
    # Scales with the Moon's light: one magnitude brighter is 10^0.4 times the moonlight.
    assert np.allclose(ks_moonlight(z, zm, rho, -12.0) / ks_moonlight(z, zm, rho, -11.0), 10 ** 0.4)
    # Fainter with phase (eq. 9 increases with |α|), brighter near the Moon.
    phases = np.linspace(0.0, 170.0, 30)
    b = ks_moonlight(30.0, 40.0, 60.0, moon_magnitude(phases))
    assert np.all(np.diff(b) < 0.0)
    # f(ρ) falls from the Moon out to 90° (the Rayleigh term's minimum) and rises again
    # toward the anti-Moon point (Rayleigh backscatter).
    assert np.all(np.diff(ks_scattering(np.linspace(10.0, 90.0, 50))) < 0.0)
    assert float(ks_scattering(179.0)) > float(ks_scattering(120.0))
    # Zero with the Moon below the horizon.
    assert float(ks_moonlight(30.0, 95.0, 60.0, -12.7)) == 0.0


def test_ks_bad_inputs_are_one_line_errors():
    for call in (lambda: ks_moonlight(30, 40, 60, -12.7, extinction=-0.1),
                 lambda: ks_moonlight(30, 40, 200, -12.7),
                 lambda: ks_moonlight(np.nan, 40, 60, -12.7)):
        with pytest.raises(EvkatError) as e:
            call()
        assert "\n" not in str(e.value)


# --- the paper's model with the Moon as the source ---------------------------------------------

def test_scattered_light_plus_the_nightglow_constant_is_the_papers_luminance():
    # No double counting: the sunlight component is the paper's luminance less exactly
    # 1e4·1e-5·F, the term the night floor replaces.
    ts, tv, dphi = np.array([30.0, 95.0, 110.0]), np.array([0.0, 40.0, 80.0]), np.array([0, 90, 180])
    F = paper.indicatrix(ts, tv, dphi)
    total = paper.channel_luminance(ts, tv, dphi)
    assert np.allclose(scattered_channels(ts, tv, dphi) + 1e4 * NIGHTGLOW_W3 * F, total, rtol=1e-12)


def test_paper_moonlight_is_the_suns_sky_scaled_and_reddened():
    rng = np.random.default_rng(8)
    zm, tv, dphi = rng.uniform(0, 88, 100), rng.uniform(0, 88, 100), rng.uniform(-180, 180, 100)
    m = -12.0
    moon = paper_moonlight_channels(zm, tv, dphi, m)
    sun = scattered_channels(zm, tv, dphi)
    assert np.allclose(moon / sun, moon_sun_ratio(m) * MOON_COLOUR, rtol=1e-12)
    assert MOON_COLOUR[0] > MOON_COLOUR[1] > MOON_COLOUR[2]  # redder than sunlight
    # The full Moon's illuminance is about 2.3e-6 of the Sun's (−12.7 against −26.74).
    assert float(moon_sun_ratio(-12.73)) == pytest.approx(10 ** (-0.4 * 14.01))


def test_paper_moonlight_properties():
    rng = np.random.default_rng(9)
    zm, tv, dphi = rng.uniform(0, 85, 100), rng.uniform(0, 85, 100), rng.uniform(0, 180, 100)
    # Symmetric about the Moon's vertical.
    assert np.allclose(paper_moonlight(zm, tv, dphi, -12.0), paper_moonlight(zm, tv, -dphi, -12.0))
    # Scales with the Moon's light; fainter with phase.
    assert np.allclose(paper_moonlight(zm, tv, dphi, -12.0) / paper_moonlight(zm, tv, dphi, -11.0),
                       10 ** 0.4)
    b = paper_moonlight(40.0, 0.0, 0.0, moon_magnitude(np.linspace(0.0, 170.0, 30)))
    assert np.all(np.diff(b) < 0.0)
    # Fades continuously through moonset and is negligible once the Moon is well down.
    zs = np.linspace(80.0, 110.0, 61)
    lz = paper_moonlight(zs, 0.0, 0.0, -12.7)
    assert np.all(np.diff(lz) < 0.0)
    assert float(photometry.luminance_to_mag(paper_moonlight(100.0, 0.0, 0.0, -12.7))) > 30.0


def test_the_two_models_agree_for_a_high_moon():
    # Two independent derivations (the paper's analytic sky, K&S's Mauna Kea fit) of the zenith
    # moonlight for a Moon 20°–70° from the zenith, both with the paper's sea-level extinction.
    k = float(paper_extinction())
    assert 0.15 < k < 0.3
    for zm in (20.0, 40.0, 60.0, 70.0):
        p = photometry.luminance_to_mag(paper_moonlight(zm, 0.0, 0.0, -12.0))
        q = photometry.luminance_to_mag(ks_moonlight(0.0, zm, zm, -12.0, k))
        assert abs(float(p - q)) < 0.5, (zm, p, q)


def test_separation():
    assert float(separation(0.0, 0.0, 40.0, 123.0)) == pytest.approx(40.0)
    assert float(separation(90.0, 0.0, 90.0, 90.0)) == pytest.approx(90.0)


# --- the Cork SQM validation ---------------------------------------------------------------------

def test_clear_spell_detector_on_constructed_series():
    from evkat.validation.moon import clear_mask

    t = np.arange(0.0, 60 * 300.0, 300.0)  # five-minute readings
    smooth = 21.0 - 0.5 * ((t - t.mean()) / np.ptp(t)) ** 2 + 0.005 * np.sin(t / 900.0)
    assert clear_mask(t, smooth)[4:-4].all()
    cloudy = smooth.copy()
    cloudy[20:40] += np.random.default_rng(1).normal(0.0, 0.3, 20)  # passing clouds
    mask = clear_mask(t, cloudy)
    assert not mask[22:38].any() and mask[4:14].all() and mask[46:-4].all()
    gap = np.delete(t, np.s_[30:33])  # a 20-minute gap breaks a spell
    assert not clear_mask(gap, np.delete(smooth, np.s_[30:33]))[26:30].any()


def test_moonlight_explains_the_moonlit_cork_nights(shared):
    # Real readings: adding the Moon must bring the moonlit nights from magnitudes off to
    # within a magnitude, and must not change the moonless ones beyond the floor's 0.1 mag.
    from evkat.validation.moon import compute, summary

    r = compute(shared / "data" / "sqm" / "cork-2019")
    rows = {row["class"]: row for row in summary(r)}
    # Every reading of the 42 nights, read by Evkat's one SQM log reader (read_log).
    assert r.measured.size == 4026 and np.unique(r.night).size == 42
    lit = rows["moonlit night, all"]
    assert lit["nights"] >= 5 and lit["readings"] > 50
    assert lit["sun only (today)"][0] > 1.5
    for model in ("Evkat (paper Moon)", "K&S 1991"):
        assert abs(lit[model][0]) < 1.0 and lit[model][1] < 1.0
    dark = rows["moonless night"]
    assert abs(dark["Evkat (paper Moon)"][0] - dark["sun only (today)"][0]) < 0.15


def test_generated_moon_results_match_a_fresh_run(shared):
    # docs/validation/results.json's "moon_cork" is what docs/validation.md quotes: regenerate
    # (python -m evkat.validation) when this fails.
    import json

    from conftest import REPO
    from evkat.validation.moon import compute, headline

    saved = json.loads((REPO / "docs" / "validation" / "results.json").read_text())["moon_cork"]
    fresh = headline(compute(shared / "data" / "sqm" / "cork-2019"))
    assert fresh["clear_readings"] == saved["clear_readings"]
    for name in ("moonless night", "moonlit night, all", "twilight (Sun −18°…−6°, Moon down)"):
        for model in ("Evkat (paper Moon)", "K&S 1991 + site SQM (held out)"):
            assert fresh[name][model]["median"] == pytest.approx(saved[name][model]["median"],
                                                                 abs=0.005)
