"""evkat.sky.glow: the natural floor against Benn & Ellison 1998's measured brightening with air
mass, van Rhijn's limits, the SQM/Bortle artificial floor reproducing the reading it is given,
the sum of the components, and the one-line errors for bad values."""

import numpy as np
import pytest

from evkat.errors import EvkatError
from evkat.sky import paper, photometry
from evkat.sky.floor import (BORTLE_SQM, BORTLE_SQM_RANGES, NATURAL_ZENITH_MAG, artificial_glow,
                             bortle_to_sqm, natural_glow, site_sqm, van_rhijn)
from evkat.sky.glow import night_sky


def mag(x):
    return photometry.luminance_to_mag(x)


def test_natural_zenith_is_the_default_and_independent_of_altitude():
    for h in (0.0, 2.4, 5.0):
        assert float(mag(natural_glow(0.0, altitude_km=h))) == pytest.approx(NATURAL_ZENITH_MAG)


def test_brightening_at_air_mass_1_5_matches_benn_ellison_1998():
    # La Palma (2.3 km): "0.25 mag brighter at airmass 1.5" (Benn & Ellison 1998, TN 115), with
    # La Palma's V extinction, 0.10–0.15 mag per air mass.
    z = np.degrees(np.arccos(1.0 / 1.5))
    for k in (0.10, 0.13, 0.15):
        gain = float(mag(natural_glow(0.0, extinction=k, altitude_km=2.3))
                     - mag(natural_glow(z, extinction=k, altitude_km=2.3)))
        assert gain == pytest.approx(0.25, abs=0.05)


def test_van_rhijn_limits():
    z = np.linspace(0.0, 85.0, 30)
    assert float(van_rhijn(0.0)) == 1.0
    # A layer at the ground is seen through sec Z; a layer infinitely high not at all brighter.
    assert np.allclose(van_rhijn(z, layer_height_km=1e-9 + 1.0, altitude_km=1.0),
                       1.0 / np.cos(np.radians(z)), rtol=1e-6)
    assert np.allclose(van_rhijn(z, layer_height_km=1e12), 1.0, atol=1e-9)
    # 90 km: R/(R+h) = 6371/6461, so V(90°) = 1/√(1 − 0.98607²).
    assert float(van_rhijn(90.0)) == pytest.approx(1.0 / np.sqrt(1.0 - (6371.0 / 6461.0) ** 2))
    assert np.all(np.diff(van_rhijn(z)) > 0.0)


def test_artificial_floor_reproduces_the_sqm_reading():
    for sqm in (17.0, 19.5, 20.8, 21.5):
        zen = natural_glow(0.0) + artificial_glow(0.0, sqm)
        assert float(mag(zen)) == pytest.approx(sqm, abs=1e-9)
        z = np.linspace(0.0, 85.0, 20)
        assert np.all(np.diff(artificial_glow(z, sqm)) > 0.0)  # brighter toward the horizon
    # A reading darker than the natural default: no artificial light.
    assert float(artificial_glow(0.0, 22.2)) == 0.0
    assert np.all(artificial_glow(np.array([0.0, 45.0]), None) == 0.0)


def test_bortle_table():
    assert [bortle_to_sqm(c) for c in range(1, 10)] == [BORTLE_SQM[c] for c in range(1, 10)]
    values = [BORTLE_SQM[c] for c in range(1, 10)]
    assert all(a > b for a, b in zip(values, values[1:]))
    for c, (lo, hi) in BORTLE_SQM_RANGES.items():
        assert lo < BORTLE_SQM[c] < hi
    assert site_sqm(bortle=5) == BORTLE_SQM[5] and site_sqm(sqm=20.8) == 20.8
    assert site_sqm() is None


@pytest.mark.parametrize("kwargs, words", [
    (dict(sqm=-1.0), "SQM reading -1"), (dict(sqm=float("nan")), "SQM reading nan"),
    (dict(sqm=15.9), "16…22.5"), (dict(sqm=22.6), "16…22.5"), (dict(sqm="dark"), "not a number"),
    (dict(bortle=0), "Bortle class 0"), (dict(bortle=10), "1…9"), (dict(bortle=4.5), "whole"),
    (dict(bortle=float("nan")), "Bortle class nan"), (dict(sqm=20.0, bortle=4), "not both"),
])
def test_bad_values_are_one_line_errors(kwargs, words):
    with pytest.raises(EvkatError) as e:
        site_sqm(**kwargs)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_night_sky_is_the_sum_of_its_components():
    vz = np.linspace(0.0, 85.0, 12)
    va = np.linspace(0.0, 330.0, 12)
    s = night_sky(vz, va, 100.0, 250.0, 40.0, 120.0, -12.0, sqm=20.5)
    parts = s.components()
    assert np.allclose(parts["total"], s.sun + s.moon + s.natural + s.artificial)
    assert np.all(s.sun > 0.0) and np.all(s.moon > 0.0) and np.all(s.artificial > 0.0)
    # Deep night, no Moon: the zenith is the SQM reading, whatever the altitude.
    for h in (0.0, 2.6):
        dark = night_sky(0.0, 0.0, 130.0, 0.0, sqm=20.8, altitude_km=h)
        assert float(dark.mag) == pytest.approx(20.8, abs=1e-6)
        assert float(dark.sun) < 1e-12


def test_night_sky_counts_the_floor_once():
    # At deep night the paper mode's own floor (1e4·1e-5·F) would be ≈ 21.8 mag/arcsec²; in the
    # sum it is replaced by the natural floor, so the total is the natural floor alone.
    sz = 125.0
    assert 21.0 < float(mag(paper.zenith_luminance(sz))) < 22.5
    s = night_sky(0.0, 0.0, sz, 0.0)
    assert float(s.total) == pytest.approx(float(natural_glow(0.0)), rel=1e-9)
    # In daylight the sum is the paper's sky to 1e-5 (the floor is negligible there).
    day = night_sky(30.0, 90.0, 40.0, 180.0)
    assert float(day.total) == pytest.approx(float(paper.luminance(40.0, 30.0, -90.0)), rel=1e-5)


def test_night_sky_moon_models():
    a = night_sky(0.0, 0.0, 130.0, 0.0, 40.0, 180.0, -12.0, moon_model="paper")
    b = night_sky(0.0, 0.0, 130.0, 0.0, 40.0, 180.0, -12.0, moon_model="ks")
    assert 17.0 < float(a.mag) < 19.5 and 17.0 < float(b.mag) < 19.5
    with pytest.raises(EvkatError, match="moon model"):
        night_sky(0.0, 0.0, 130.0, 0.0, 40.0, 180.0, -12.0, moon_model="walker")


# The whole sky in the measured-sky mode (evkat.sky.measured)

def test_measured_night_sky_is_the_modes_sunlight_plus_the_floor():
    from evkat.sky import measured

    vz = np.array([0.0, 25.0, 60.0, 88.0])
    for sun_zenith in (40.0, 97.0, 104.0):
        sky = night_sky(vz, 30.0, sun_zenith, 200.0, model="measured", altitude_km=1.2)
        want = measured.measured_channels(sun_zenith, vz, 30.0 - 200.0, altitude_km=1.2)
        np.testing.assert_allclose(sky.total, want @ paper.LUMA_WEIGHTS, rtol=1e-12)
        assert sky.model == "measured"


def test_measured_moonlight_keeps_the_airs_corrections_only():
    """Without the mode's gains and shape the Moon is the paper's Moon exactly; with them, the
    zenith (where the shape factor is normalised) is the paper's Moon times the channel gains."""
    from evkat.sky import measured, moonlight

    vz, dphi = np.array([0.0, 40.0, 80.0]), np.array([0.0, 90.0, 170.0])
    plain = measured.NONE
    np.testing.assert_allclose(
        measured.moonlight_channels(50.0, vz, dphi, -11.0, params=plain),
        moonlight.paper_moonlight_channels(50.0, vz, dphi, -11.0), rtol=1e-12)
    zen = measured.moonlight_channels(50.0, 0.0, 0.0, -11.0)
    # The shape factor is normalised at the geometric zenith; γ is taken from the refracted view
    # direction (Section 3.8), a few 1e-5 away.
    np.testing.assert_allclose(
        zen, moonlight.paper_moonlight_channels(50.0, 0.0, 0.0, -11.0) * measured.MEASURED.gains,
        rtol=2e-4)
    assert not np.allclose(zen, moonlight.paper_moonlight_channels(50.0, 0.0, 0.0, -11.0),
                           rtol=1e-2)


def test_unknown_model_is_a_one_line_error():
    with pytest.raises(EvkatError, match="allowed 'paper', 'measured'"):
        night_sky(0.0, 0.0, 100.0, 0.0, model="bogus")
    with pytest.raises(EvkatError, match="MeasuredSky"):
        night_sky(0.0, 0.0, 100.0, 0.0, model="measured", params="x")
