"""evkat.astro.position against outside references: NREL SPA, astropy's full AltAz transform,
pvlib's SPA and PyEphem; plus the input rules and the ``evkat sun`` command."""

import datetime as dt
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from evkat.errors import EvkatError
from evkat.astro.position import check_date, ecliptic_longitude, ozone_du, refraction, sun_position


def sky_separation(el1, az1, el2, az2):
    """Angle (degrees) between two directions given as elevation/azimuth."""
    r = np.radians
    c = (np.sin(r(el1)) * np.sin(r(el2))
         + np.cos(r(el1)) * np.cos(r(el2)) * np.cos(r(np.asarray(az1) - az2)))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


# NREL SPA test vector: Reda & Andreas (2004), NREL/TP-560-34302, Table A4.1 / A5.1.
SPA_TIME = "2003-10-17T12:30:30-07:00"
SPA_SITE = (39.742476, -105.1786, 1830.14)


def test_nrel_spa_vector_airless():
    p = sun_position(SPA_TIME, *SPA_SITE)
    assert abs(float(p.elevation) - 39.872046) < 0.003
    assert abs(float(p.azimuth) - 194.34024) < 0.003


def test_nrel_spa_vector_refracted_zenith():
    # The SPA report's zenith includes refraction for 820 mbar and 11 °C.
    p = sun_position(SPA_TIME, *SPA_SITE, apparent=True, pressure_hpa=820.0, temperature_c=11.0)
    assert abs(float(p.zenith) - 50.11162) < 0.003
    assert p.apparent


def _random_cases(n, seed):
    from astropy.time import Time

    rng = np.random.default_rng(seed)
    jd = rng.uniform(Time("1900-01-01").jd, Time("2099-12-31").jd, n)
    lat = rng.uniform(-89.9, 89.9, n)
    lon = rng.uniform(-180.0, 180.0, n)
    h = rng.uniform(-100.0, 5000.0, n)
    return Time(jd, format="jd", scale="utc"), lat, lon, h


def _astropy_altaz(t, lat, lon, h):
    import astropy.units as u
    from astropy.coordinates import AltAz, EarthLocation, get_body

    loc = EarthLocation.from_geodetic(lon * u.deg, lat * u.deg, h * u.m)
    aa = get_body("sun", t).transform_to(AltAz(obstime=t, location=loc, pressure=0 * u.hPa))
    return aa.alt.deg, aa.az.deg


def test_random_times_and_places_match_astropy_altaz():
    t, lat, lon, h = _random_cases(300, 2026)
    p = sun_position(t, lat, lon, h)
    alt, az = _astropy_altaz(t, lat, lon, h)
    assert np.max(np.abs(p.elevation - alt)) < 0.001
    assert np.max(sky_separation(p.elevation, p.azimuth, alt, az)) < 0.001


def test_dense_day_matches_astropy_altaz():
    # 1440 times: the interpolated (node) path rather than the per-time one.
    import astropy.units as u
    from astropy.time import Time

    t = Time("2031-03-20T00:00:00", scale="utc") + np.arange(1440) * u.min
    p = sun_position(t, -33.9, 18.4, 10.0)
    alt, az = _astropy_altaz(t, np.full(1440, -33.9), np.full(1440, 18.4), np.full(1440, 10.0))
    assert np.max(np.abs(p.elevation - alt)) < 0.001
    assert np.max(sky_separation(p.elevation, p.azimuth, alt, az)) < 0.001


def test_random_times_and_places_match_pvlib_spa():
    from pvlib import spa

    t, lat, lon, h = _random_cases(300, 7)
    p = sun_position(t, lat, lon, h)
    unix = (t.utc.jd - 2440587.5) * 86400.0
    years = np.array([int(s[:4]) for s in t.utc.isot])
    months = np.array([int(s[5:7]) for s in t.utc.isot])
    delta_t = spa.calculate_deltat(years, months)
    for i in range(len(lat)):
        _, _, _, e0, phi, _ = spa.solar_position_numpy(
            np.array([unix[i]]), lat[i], lon[i], h[i], 1013.25, 12.0, delta_t[i], 0.5667,
            numthreads=1)
        assert abs(float(p.elevation[i]) - e0[0]) < 0.005
        assert sky_separation(p.elevation[i], p.azimuth[i], e0[0], phi[0]) < 0.005


def test_matches_pyephem():
    import ephem

    t, lat, lon, h = _random_cases(100, 11)
    p = sun_position(t, lat, lon, h)
    for i, iso in enumerate(t.utc.iso):
        o = ephem.Observer()
        o.lat, o.lon, o.elevation = np.radians(lat[i]), np.radians(lon[i]), h[i]
        o.pressure = 0
        o.date = iso.replace("-", "/")
        s = ephem.Sun(o)
        assert sky_separation(p.elevation[i], p.azimuth[i], np.degrees(s.alt),
                              np.degrees(s.az)) < 0.005


def test_apparent_elevation_matches_spa_refraction():
    from pvlib import spa

    t, lat, lon, h = _random_cases(60, 5)
    p = sun_position(t, lat, lon, h, apparent=True, pressure_hpa=1000.0, temperature_c=15.0)
    g = sun_position(t, lat, lon, h)
    unix = (t.utc.jd - 2440587.5) * 86400.0
    for i in range(len(lat)):
        _, _, e, _, _, _ = spa.solar_position_numpy(
            np.array([unix[i]]), lat[i], lon[i], h[i], 1000.0, 15.0, 69.0, 0.5667, numthreads=1)
        refr_spa = e[0] - spa.solar_position_numpy(
            np.array([unix[i]]), lat[i], lon[i], h[i], 1000.0, 15.0, 69.0, 0.5667,
            numthreads=1)[3][0]
        refr_ours = float(p.elevation[i] - g.elevation[i])
        assert abs(refr_ours - refr_spa) < 0.005 * max(1.0, abs(refr_spa))


def test_refraction_is_standard_at_the_horizon_and_zero_below():
    # Sæmundsson: about 29′ at 0° true elevation for 1010 hPa / 10 °C; none below −0.8333°.
    assert abs(float(refraction(0.0)) * 60.0 - 28.98) < 0.3
    assert float(refraction(-5.0)) == 0.0
    assert float(refraction(90.0)) < 1e-6


def test_time_inputs_agree():
    from astropy.time import Time

    aware = dt.datetime(2024, 6, 21, 22, 0, tzinfo=dt.timezone(dt.timedelta(hours=2)))
    a = sun_position(aware, 48.2, 16.4)
    b = sun_position("2024-06-21T20:00:00Z", 48.2, 16.4)
    c = sun_position(Time("2024-06-21T20:00:00", scale="utc"), 48.2, 16.4)
    d = sun_position(Time("2024-06-21T20:01:09.184", scale="tt"), 48.2, 16.4)
    for other in (b, c, d):
        assert abs(float(a.elevation) - float(other.elevation)) < 1e-7
        assert abs(float(a.azimuth) - float(other.azimuth)) < 1e-7


def test_naive_times_are_refused_with_a_hint():
    with pytest.raises(EvkatError, match="no time zone"):
        sun_position(dt.datetime(2024, 6, 21, 22, 0), 48.2, 16.4)
    with pytest.raises(EvkatError, match="no time zone"):
        sun_position("2024-06-21T22:00", 48.2, 16.4)
    with pytest.raises(EvkatError, match="ISO 8601"):
        sun_position("tomorrow", 48.2, 16.4)


@pytest.mark.parametrize("kwargs, match", [
    (dict(latitude=91.0, longitude=0.0), "latitude 91"),
    (dict(latitude=np.nan, longitude=0.0), "latitude nan"),
    (dict(latitude=0.0, longitude=-181.0), "longitude -181"),
    (dict(latitude=0.0, longitude=0.0, height_m=-600.0), "height -600"),
    (dict(latitude=0.0, longitude=0.0, height_m=2e5), "height 200000"),
])
def test_bad_places_name_the_value(kwargs, match):
    with pytest.raises(EvkatError, match=match):
        sun_position("2024-01-01T00:00Z", **kwargs)


def test_longitude_0_360_is_normalised():
    a = sun_position("2024-01-01T12:00Z", 10.0, 350.0)
    b = sun_position("2024-01-01T12:00Z", 10.0, -10.0)
    assert float(a.azimuth) == pytest.approx(float(b.azimuth), abs=1e-9)


def test_broadcasting_over_times_and_places():
    times = ["2024-01-01T12:00Z", "2024-07-01T12:00Z"]
    p = sun_position(np.array(times)[:, None], np.array([[0.0, 45.0, -45.0]]), 0.0)
    assert p.elevation.shape == (2, 3)
    q = sun_position(times[1], -45.0, 0.0)
    assert float(p.elevation[1, 2]) == pytest.approx(float(q.elevation), abs=1e-9)
    assert "Sun elevation" in str(q) and "azimuth" in str(q)


def test_ecliptic_longitude_at_equinoxes_and_solstices():
    import ephem

    # Instants from PyEphem's almanac (apparent longitude 0/90/180/270°); the true (geometric)
    # longitude leads the apparent one by the aberration, 20.5″ = 0.0057°.
    instants = [ephem.next_vernal_equinox("2024"), ephem.next_summer_solstice("2024"),
                ephem.next_autumnal_equinox("2024"), ephem.next_winter_solstice("2024")]
    iso = [ephem.Date(d).datetime().isoformat() + "Z" for d in instants]
    omega = ecliptic_longitude(iso)
    expected = np.array([0.0, 90.0, 180.0, 270.0]) + 0.0057
    diff = (omega - expected + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(diff)) < 0.001


def test_ozone_formula_of_section_4():
    # Values worked by hand from the paper's two formulas.
    assert ozone_du(0.0, 123.0) == pytest.approx(250.0)
    s78 = np.sin(np.radians(78.0)) ** 2  # 1.3 · 60°
    assert ozone_du(60.0, 0.0) == pytest.approx(250.0 + 50.0 * s78 * 4.0)
    assert ozone_du(60.0, 180.0) == pytest.approx(250.0 + 50.0 * s78 * 1.0)
    s90 = np.sin(np.radians(90.0)) ** 2  # 1.5 · −60°
    assert ozone_du(-60.0, 180.0) == pytest.approx(250.0 + 50.0 * s90 * 3.0)
    assert ozone_du(-60.0, 0.0) == pytest.approx(300.0)
    grid = ozone_du(np.array([[-30.0], [30.0]]), np.array([0.0, 90.0, 270.0]))
    assert grid.shape == (2, 3) and np.all((grid >= 250.0) & (grid <= 450.0))
    with pytest.raises(EvkatError, match="latitude"):
        ozone_du(100.0, 0.0)


def run_cli(*args, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(REPO), **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "evkat", *args], capture_output=True,
                          text=True, env=env, timeout=120, cwd=env.get("EVKAT_CONFIG_DIR"))


@pytest.mark.parametrize("model, source", [((), "sbuv"), (("--model", "paper"), "paper")])
def test_sun_command_json(tmp_path, model, source):
    """The ozone is the one the sky model takes there and then: the SBUV climatology in the
    default (measured) model, the paper's estimate with --model paper (as /api/sun's)."""
    r = run_cli("sun", "--json", "--time", SPA_TIME, "--lat", "39.742476", "--lon", "-105.1786",
                "--alt", "1830.14", "--tz", "America/Denver", *model,
                env_extra={"EVKAT_CONFIG_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert abs(out["elevation"] - 39.872046) < 0.003
    assert abs(out["azimuth"] - 194.34024) < 0.003
    assert out["time"] == "2003-10-17T13:30:30-06:00"  # MDT in October
    assert out["ozone_du"] == pytest.approx(
        ozone_du(39.742476, out["ecliptic_longitude"], source=source), abs=0.01)
    assert out["model"] == ("paper" if source == "paper" else "measured")


def test_sun_command_reads_a_naive_time_in_the_site_zone(tmp_path):
    env = {"EVKAT_CONFIG_DIR": str(tmp_path)}
    a = json.loads(run_cli("sun", "--json", "--site", "paranal", "--time", "2024-06-21T22:00",
                           env_extra=env).stdout)
    b = json.loads(run_cli("sun", "--json", "--site", "paranal", "--time",
                           "2024-06-22T02:00:00Z", env_extra=env).stdout)
    assert a["time"] == "2024-06-21T22:00:00-04:00"
    assert a["elevation"] == b["elevation"]


@pytest.mark.parametrize("args, words", [
    (("--lat", "91", "--lon", "0"), "--lat: 91 is out of range"),
    (("--lat", "10"), "--lat and --lon"),
    (("--site", "Mauna Kia"), "mauna-kea"),
    (("--time", "2024-13-40T00:00Z"), "--time"),
    (("--tz", "Mars/Olympus_Mons"), "time zone"),
])
def test_sun_command_errors_are_one_line(tmp_path, args, words):
    r = run_cli("sun", *args, env_extra={"EVKAT_CONFIG_DIR": str(tmp_path)})
    assert r.returncode == 2
    assert words in r.stderr and r.stderr.strip().count("\n") == 0


def test_times_outside_1900_2100_are_refused():
    # Computations reach two days past the supported dates (the last night's morning), no more.
    with pytest.raises(EvkatError, match="1900-01-01 … 2099-12-31"):
        sun_position("1899-12-29T12:00Z", 0.0, 0.0)
    with pytest.raises(EvkatError, match="outside the supported years"):
        ecliptic_longitude("2100-01-03T12:00Z")
    # Inside the margin the Sun keeps moving as it should: about 1.02° a day near perihelion.
    step = float(ecliptic_longitude("2100-01-01T12:00Z") - ecliptic_longitude("2099-12-31T12:00Z"))
    assert 1.01 < step < 1.03
    with pytest.raises(EvkatError, match="date 2100-01-01 is outside the supported years"):
        check_date(dt.date(2100, 1, 1))
    assert check_date(dt.date(2099, 12, 31)) == dt.date(2099, 12, 31)
    assert np.isfinite(float(sun_position("1900-01-01T06:00Z", 0.0, 0.0).elevation))


def test_ut1_minus_utc_matches_astropy_iers():
    # Evkat reads the bundled IERS Bulletin A table itself (fast start-up); astropy's own
    # reader of the same file is the reference, including the edges it holds outside it.
    from astropy.time import Time

    from evkat.astro.position import ut1_minus_utc, utc_jd

    rng = np.random.default_rng(3)
    jd = np.concatenate([rng.uniform(Time("1973-01-03").jd, Time("2027-06-01").jd, 400),
                         [Time("1950-01-01").jd, Time("2040-01-01").jd,
                          Time("2016-12-31T12:00").jd, Time("2017-01-01T12:00").jd]])
    t = Time(jd, format="jd", scale="utc")
    ours = ut1_minus_utc(*utc_jd(t))
    # astropy substitutes the EOP C04 series for the B values: a few ms apart at most.
    assert np.max(np.abs(ours - t.delta_ut1_utc)) < 5e-3  # seconds


def test_refraction_air_is_checked():
    with pytest.raises(EvkatError, match="pressure -5"):
        sun_position("2024-01-01T12:00Z", 0.0, 0.0, apparent=True, pressure_hpa=-5.0)
    with pytest.raises(EvkatError, match="temperature 300"):
        sun_position("2024-01-01T12:00Z", 0.0, 0.0, apparent=True, temperature_c=300.0)


def test_local_times_in_a_clock_change():
    import warnings
    from zoneinfo import ZoneInfo

    from evkat.astro.localtime import localize, parse_time
    from evkat.errors import EvkatWarning

    # US rule (Energy Policy Act 2005): clocks go from 02:00 EST to 03:00 EDT on the second
    # Sunday of March; Samoa skipped 30 December 2011 when it crossed the date line.
    with pytest.raises(EvkatError, match="2026-03-08T02:30 does not exist in America/New_York: "
                                         "the clocks go from 02:00 EST to 03:00 EDT on 2026-03-08"):
        parse_time("2026-03-08T02:30", ZoneInfo("America/New_York"))
    with pytest.raises(EvkatError, match=r"from 00:00 -10 to 00:00 \+14 on 2011-12-30 \(the next "
                                         r"day, 2011-12-31\)"):
        localize(dt.datetime(2011, 12, 30, 12), ZoneInfo("Pacific/Apia"))
    # 01:30 on the first Sunday of November happens twice in New York: the first is EDT.
    with pytest.warns(EvkatWarning, match="taken as the first, 2026-11-01T01:30-04:00 .EDT.; for "
                                          "the second give 2026-11-01T01:30-05:00"):
        t = parse_time("2026-11-01T01:30", ZoneInfo("America/New_York"))
    assert t.utcoffset() == dt.timedelta(hours=-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an ordinary time warns nothing
        assert parse_time("2026-07-01T01:30", ZoneInfo("Europe/London")).utcoffset() == dt.timedelta(hours=1)
        assert parse_time("2026-11-01T01:30-05:00", ZoneInfo("America/New_York")).hour == 1


def test_the_2000b_matrix_is_within_5_mas_of_erfas_2006_2000a():
    # celestial_to_intermediate (IAU 2000B, what the Sun and the Moon use) against ERFA's full
    # IAU 2006/2000A c2i06a, the matrix astropy uses, at random dates of the supported span;
    # and the matrix the Sun's nodes build from the 2000B nutation (position._sun_nodes) is
    # c2i00b's own.
    import erfa

    from evkat.astro.position import celestial_to_intermediate

    rng = np.random.default_rng(2026)
    tt2 = rng.uniform(2415020.5, 2488069.5, 3000) - 2451545.0
    tt1 = np.full(tt2.size, 2451545.0)
    a, b = erfa.c2i06a(tt1, tt2), celestial_to_intermediate(tt1, tt2)
    d = np.einsum("nij,nkj->nik", a, b)  # a·bᵀ, a small rotation: its axis-angle vector
    w = np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]]) / 2
    assert np.max(np.degrees(np.linalg.norm(w, axis=0))) * 3.6e6 < 5.0
    built = erfa.c2ibpn(tt1, tt2, erfa.pn00(tt1, tt2, *erfa.nut00b(tt1, tt2))[-1])
    np.testing.assert_allclose(built, b, rtol=0, atol=1e-15)


def test_ecliptic_longitude_at_random_dates_matches_astropy_true_ecliptic():
    # astropy's apparent longitude of date (get_body's Sun in GeocentricTrueEcliptic) plus the
    # annual aberration, 20.4955″ / (distance in au), that the geometric longitude leads it by.
    from astropy.coordinates import GeocentricTrueEcliptic, get_body

    t, *_ = _random_cases(300, 33)
    ecl = get_body("sun", t).transform_to(GeocentricTrueEcliptic(equinox=t))
    expected = ecl.lon.deg + 20.4955 / 3600.0 / ecl.distance.au
    diff = (ecliptic_longitude(t) - expected + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(diff)) < 0.0002
