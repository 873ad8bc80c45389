"""The naked-eye threshold (Crumey 2014) against the numbers its paper states.

The values below are those of Crumey 2014 (MNRAS 442, 2600), Section 3.1 and eqs. 51, 54, 55:
for a dark sky of 2·10⁻⁴ cd/m² (21.83 mag/arcsec²) the limiting magnitude is 6.93 for F = 1,
7.0 for F = 0.94, 6.57 for F = 1.4, 6.18 for F = 2 and 5.98 for F = 2.4; the linear fits
m ≈ 0.3834 μ − 1.4400 − 2.5 log F (20 < μ < 22, error < 0.01) and m ≈ 0.4260 μ − 2.3650
− 2.5 log F (21 < μ < 25, error < 0.04); ξ₁ = 1.150·10⁻⁴ sr at the dark floor. Surface
brightness μ and luminance B convert as the paper does: μ = −2.5 log₁₀ B + 12.58.
See docs/visibility.md for where these were read.
"""

import numpy as np
import pytest

from evkat.errors import EvkatError
from evkat.sky import vision
from evkat.sky.photometry import MAG0_LUMINANCE


def _luminance(mu):
    return 10.0 ** ((12.58 - np.asarray(mu, float)) / 2.5)


@pytest.mark.parametrize("field, limit", [(1.0, 6.93), (0.94, 7.00), (1.4, 6.57), (2.0, 6.18),
                                          (2.4, 5.98)])
def test_dark_sky_limits_of_section_3_1(field, limit):
    # Section 3.1 uses the scotopic branch (eq. 53), Evkat's "piecewise" form below 0.07 cd/m².
    m = vision.limiting_magnitude(_luminance(21.83), field_factor=field, branch="piecewise")
    assert m == pytest.approx(limit, abs=0.005)  # the paper rounds to 0.01
    combined = vision.limiting_magnitude(_luminance(21.83), field_factor=field)
    assert combined == pytest.approx(limit, abs=0.015)


@pytest.mark.parametrize("field", [1.0, 2.0])
def test_the_papers_linear_fits_hold_over_their_ranges(field):
    mu = np.linspace(20.0, 22.0, 201)
    m = vision.limiting_magnitude(_luminance(mu), field, branch="piecewise")
    assert np.abs(m - (0.3834 * mu - 1.4400 - 2.5 * np.log10(field))).max() < 0.01  # eq. 54
    mu = np.linspace(21.0, 25.0, 401)
    m = vision.limiting_magnitude(_luminance(mu), field, branch="piecewise")
    assert np.abs(m - (0.4260 * mu - 2.3650 - 2.5 * np.log10(field))).max() < 0.04  # eq. 55


def test_the_dark_floor():
    # eq. 51: ξ₁ = (10^(5/4) r₁ + r₂)² = 1.150·10⁻⁴ sr is R at B = 10⁻⁵ cd/m²; darker skies
    # are no darker for the eye.
    assert vision.ricco_factor(1e-5, "piecewise") == pytest.approx(1.150e-4, abs=5e-8)
    zeta = -2.5 * np.log10(1.150e-9) - 13.99  # eq. 52's threshold illuminance as a magnitude
    for branch, tol in (("piecewise", 0.002), ("combined", 0.01)):
        dark = vision.limiting_magnitude([0.0, 1e-7, 1e-5], 1.0, branch)
        assert np.ptp(dark) == 0.0
        assert dark[0] == pytest.approx(zeta, abs=tol)


def test_branches_meet_and_agree_at_night():
    split = vision.BRANCH_SPLIT
    below = vision.ricco_factor(split * (1 - 1e-9), "piecewise")
    above = vision.ricco_factor(split * (1 + 1e-9), "piecewise")
    assert above == pytest.approx(below, rel=2e-3)
    night = np.logspace(-5, np.log10(5e-3), 50)
    d = (vision.limiting_magnitude(night, branch="combined")
         - vision.limiting_magnitude(night, branch="piecewise"))
    assert np.abs(d).max() < 0.06


def test_properties():
    b = np.logspace(-5, 5, 400)
    for branch in vision.BRANCHES:
        m = vision.limiting_magnitude(b, branch=branch)
        # A brighter sky hides more, except across the rod–cone break (0.02–0.07 cd/m²),
        # where both of Crumey's fits rise a little.
        outside = (b[1:] < 0.015) | (b[:-1] > 0.08)
        assert np.all(np.diff(m)[outside] < 0)
        assert np.diff(m)[~outside].max() < (0.035 if branch == "piecewise" else 0.006)
        assert -5.0 < m[b == b[b <= 1e4][-1]][0] < -4.0  # daylight: only Venus-bright points
    m = vision.limiting_magnitude(b)
    # The field factor is a pure brightness factor.
    shift = vision.limiting_magnitude(b, 2.5) - vision.limiting_magnitude(b, 1.0)
    np.testing.assert_allclose(shift, -2.5 * np.log10(2.5), atol=1e-12)
    assert vision.limiting_magnitude(np.zeros((2, 3))).shape == (2, 3)
    # The paper's 12.58 zero point is Evkat's sky model's 108 000 cd/m² at 0 mag/arcsec².
    assert 10 ** (12.58 / 2.5) == pytest.approx(MAG0_LUMINANCE, rel=0.005)


@pytest.mark.parametrize("kwargs, words", [
    (dict(sky_luminance=-1.0), "sky luminance -1"),
    (dict(sky_luminance=np.nan), "sky luminance nan"),
    (dict(sky_luminance=1.0, field_factor=0.0), "field factor 0"),
    (dict(sky_luminance=1.0, branch="hecht"), "branch 'hecht'"),
])
def test_bad_input(kwargs, words):
    with pytest.raises(EvkatError, match=words):
        vision.limiting_magnitude(**kwargs)
