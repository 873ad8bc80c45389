"""evkat.night.twilight: the night's zenith brightness, checked against the paper, PyEphem and the
sky model itself."""

import datetime as dt
import re
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np
import pytest

from evkat import sky
from evkat.astro.events import SKY_STATES, SUNSET_ELEVATION
from evkat.night import curve as zcurve, twilight
from evkat.sky.measurements import TABLE1
from evkat.errors import EvkatError

ephem = pytest.importorskip("ephem")

VIENNA = ZoneInfo("Europe/Vienna")


def _ramp(start, minutes, el0, rate, tz=VIENNA):
    """Synthetic samples: the Sun's elevation falling linearly (degrees a minute)."""
    t0 = np.datetime64(start.astimezone(dt.timezone.utc).replace(tzinfo=None), "ns")
    times = t0 + np.arange(minutes + 1) * np.timedelta64(60, "s")
    return times, el0 + rate * np.arange(minutes + 1, dtype=float)


TABLE1_EXCERPT = Path(__file__).resolve().parent / "data" / "paper" / "table1.txt"


def _table1_rows(block):
    return tuple(tuple(map(float, m)) for m in re.findall(r"^\s*(\d+)\s+(\d+)\s*$", block, re.M))


def test_table1_is_the_papers():
    """Table 1 as the paper prints it (tests/data/paper/table1.txt, the table quoted verbatim)."""
    text = TABLE1_EXCERPT.read_text(encoding="utf-8")
    assert _table1_rows(text[:text.index("Table 1")]) == TABLE1


def test_table1_excerpt_is_quoted_verbatim(shared):
    """The shipped excerpt is the paper's own text, byte for byte."""
    paper = (shared / "paper" / "sky-model-paper.txt").read_text(encoding="utf-8")
    assert TABLE1_EXCERPT.read_text(encoding="utf-8").rstrip("\n") in paper


def test_sample_times_across_a_daylight_saving_change():
    # Vienna springs forward at 02:00 on 2026-03-29: 18:00 to 06:00 on the clock is 11 hours.
    start = dt.datetime(2026, 3, 28, 18, 0, tzinfo=VIENNA)
    end = dt.datetime(2026, 3, 29, 6, 0, tzinfo=VIENNA)
    t = twilight.sample_times(start, end)
    assert len(t) == 11 * 60 + 1
    assert np.all(np.diff(t) == np.timedelta64(60, "s"))
    local = twilight.to_local(t, VIENNA)
    assert local[0] == start and local[-1] == end
    assert local[-1].utcoffset() - local[0].utcoffset() == dt.timedelta(hours=1)


def test_sample_times_includes_an_end_off_the_grid():
    start = dt.datetime(2026, 1, 1, 18, 0, tzinfo=VIENNA)
    t = twilight.sample_times(start, start + dt.timedelta(minutes=2, seconds=30))
    assert len(t) == 4 and t[-1] - t[-2] == np.timedelta64(30, "s")
    with pytest.raises(EvkatError):
        twilight.sample_times(start.replace(tzinfo=None), start)


def test_crossings_of_a_linear_ramp_are_exact():
    start = dt.datetime(2026, 1, 1, 16, 0, tzinfo=VIENNA)
    times, el = _ramp(start, 120, 3.0, -0.2)  # 3° to −21° in two hours
    for level in (0.0, -6.0, -12.0, -18.0, -7.3):
        (c,) = zcurve._crossings(times, el, level, VIENNA)
        expected = start + dt.timedelta(minutes=(3.0 - level) / 0.2)
        assert abs((c.time - expected).total_seconds()) < 1e-3
        assert not c.rising and c.time.tzinfo is VIENNA
    assert zcurve._crossings(times, el, 10.0, VIENNA) == []


def _curve(times, el, tz=VIENNA):
    return zcurve.ZenithCurve(
        site=None, date=dt.date(2026, 1, 1), time_utc=times, local=twilight.to_local(times, tz),
        sun_elevation=el, sun_azimuth=np.zeros_like(el), luminance=sky.zenith_luminance(90 - el),
        turbidity=3.0, ozone_du=300.0, altitude_km=0.0)


def test_states_tile_the_night_at_the_twilight_thresholds():
    start = dt.datetime(2026, 1, 1, 16, 0, tzinfo=VIENNA)
    t1, down = _ramp(start, 150, 5.0, -0.2)  # to −25°
    t2 = t1[-1] + (t1 - t1[0])[1:] + np.timedelta64(60, "s")
    up = -25.0 + 0.2 * np.arange(1, 151, dtype=float)
    curve = _curve(np.concatenate([t1, t2]), np.concatenate([down, up]))
    spans = curve.states()
    names = [s[0] for s in spans]
    assert names == ["day", "civil twilight", "nautical twilight", "astronomical twilight",
                     "night", "astronomical twilight", "nautical twilight", "civil twilight",
                     "day"]
    assert spans[0][1] == curve.local[0] and spans[-1][2] == curve.local[-1]
    for (_, _, end), (_, begin, _) in zip(spans, spans[1:]):
        assert end == begin
    # Evening boundaries sit where the ramp passes −0.833, −6, −12 and −18°.
    for (_, _, end), level in zip(spans, (SUNSET_ELEVATION, -6, -12, -18)):
        expected = start + dt.timedelta(minutes=(5.0 - level) / 0.2)
        assert abs((end - expected).total_seconds()) < 1e-3


def test_state_of_elevation():
    names = [SKY_STATES[i][0] for i in zcurve.state_of([10, -0.5, -1, -6.5, -13, -40])]
    assert names == ["day", "day", "civil twilight", "nautical twilight",
                     "astronomical twilight", "night"]


def test_table1_markers_carry_the_measured_luminance():
    start = dt.datetime(2026, 1, 1, 16, 0, tzinfo=VIENNA)
    times, el = _ramp(start, 150, 5.0, -0.2)
    markers = _curve(times, el).table1_markers()
    assert [round(c.sun_zenith) for c, _ in markers] == [90, 93, 96, 99, 102, 105]
    for (c, lum), (_, mag) in zip(markers, TABLE1):
        # Yz = 108·10^(−0.4·Iz) kcd/m² (Section 3.13).
        assert lum == pytest.approx(108e3 * 10 ** (-0.4 * mag))


def test_csv_round_trip(tmp_path):
    start = dt.datetime(2026, 1, 1, 16, 0, tzinfo=VIENNA)
    curve = _curve(*_ramp(start, 30, 2.0, -0.25))
    curve.write_csv(tmp_path / "z.csv")
    lines = (tmp_path / "z.csv").read_text().splitlines()
    assert lines[0].split(",") == ["time_utc", "time_local", "sun_elevation_deg",
                                   "sun_azimuth_deg", "zenith_luminance_cd_m2",
                                   "zenith_mag_arcsec2"]
    first = lines[1].split(",")
    assert first[0] == "2026-01-01T15:00:00Z" and first[1] == "2026-01-01T16:00:00+01:00"
    assert len(lines) == 32


# --------------------------------------------------------------------------------------------
# The real night: evkat.astro.ephemeris and evkat.astro.position joined to the model

#: Sites from the equator to the polar circles, both hemispheres, and a night for each.
SITES = [
    ("equator", 0.0, 32.0, "Africa/Kampala", "2026-03-20"),
    ("Singapore", 1.35, 103.82, "Asia/Singapore", "2026-12-14"),
    ("Cape Town", -33.92, 18.42, "Africa/Johannesburg", "2026-06-21"),
    ("Vienna", 48.21, 16.37, "Europe/Vienna", "2026-03-28"),
    ("Reykjavik", 64.15, -21.94, "Atlantic/Reykjavik", "2026-09-01"),
    ("Arctic Circle", 66.5, 25.7, "Europe/Helsinki", "2026-12-21"),
    ("Antarctic Circle", -66.5, 140.0, "Antarctica/DumontDUrville", "2026-03-01"),
]


def _observer(site):
    obs = ephem.Observer()
    obs.lat, obs.lon, obs.elevation = str(site.latitude), str(site.longitude), site.height_m
    obs.pressure = 0
    return obs


def _pyephem_elevation(site, when):
    obs = _observer(site)
    obs.date = when.astimezone(dt.timezone.utc).replace(tzinfo=None)
    return np.degrees(float(ephem.Sun(obs).alt))


@pytest.fixture(scope="module", params=SITES, ids=[s[0] for s in SITES])
def night_curve(request):
    sites = pytest.importorskip("evkat.astro.sites")
    name, lat, lon, tz, date = request.param
    site = sites.Site(name, lat, lon, 0.0, tz)
    return site, twilight.zenith_curve(site, date, model="paper")  # checked against the paper's


def test_curve_is_the_model_at_pyephems_sun(night_curve):
    """The curve's sunlight is the model's with the Sun where PyEphem puts it: each sampled
    value lies between the model's values for PyEphem's elevation ± 0.01°."""
    from evkat.sky.glow import night_sky

    site, curve = night_curve
    # The whole sky (Issue 11): the components sum to the total, each counted once; sunlight
    # is the paper's model without its nightglow constant, which the natural glow replaces.
    parts = curve.components
    np.testing.assert_allclose(sum(parts[n] for n in zcurve.COMPONENTS), curve.luminance,
                               rtol=1e-12)
    paper = sky.zenith_luminance(90.0 - curve.sun_elevation, altitude_km=curve.altitude_km,
                                 turbidity=curve.turbidity, ozone_du=curve.ozone_du)
    day = curve.sun_elevation > 0.0
    # In daylight the sunlight is the paper's zenith less W3's 1e-5 nightglow constant, which
    # sits inside the paper's sum and weighs at most a few 1e-4 of it there.
    np.testing.assert_allclose(parts["sun"][day], paper[day], rtol=1e-3)
    assert np.all(parts["sun"] <= paper * (1 + 1e-9))
    assert np.all(parts["artificial"] == 0.0)  # no darkness given: no artificial light
    kw = dict(altitude_km=curve.altitude_km, turbidity=curve.turbidity, ozone_du=curve.ozone_du)
    for i in range(0, len(curve), 111):
        el = _pyephem_elevation(site, curve.local[i])
        assert curve.sun_elevation[i] == pytest.approx(el, abs=0.01)
        # The sunlight component is the model's scattered sunlight (night_sky's "sun").
        lo, hi = sorted(night_sky(0.0, 0.0, 90.0 - np.array([el + 0.01, el - 0.01]), 0.0,
                                  **kw).sun)
        # (1e-6: in deep night the sunlight, ~1e-19 cd/m², is flat to rounding.)
        assert lo * (1 - 1e-6) <= parts["sun"][i] <= hi * (1 + 1e-6)


def test_table1_markers_sit_where_the_sun_is_at_those_depressions(night_curve):
    site, curve = night_curve
    markers = curve.table1_markers()
    assert markers  # the Sun reaches at least θs = 90° (or the night is polar: see below)
    for crossing, lum in markers:
        assert _pyephem_elevation(site, crossing.time) == pytest.approx(crossing.elevation,
                                                                        abs=0.01)
        assert crossing.elevation in (0, -3, -6, -9, -12, -15)


def test_twilight_crossings_agree_with_pyephem(night_curve):
    site, curve = night_curve
    for level in (-6.0, -12.0, -18.0):
        for c in curve.crossings(level):
            obs = _observer(site)
            obs.horizon = str(level)
            before = c.time - dt.timedelta(hours=2)
            obs.date = before.astimezone(dt.timezone.utc).replace(tzinfo=None)
            find = obs.next_rising if c.rising else obs.next_setting
            ref = ephem.Date(find(ephem.Sun(), use_center=True)).datetime()
            ref = ref.replace(tzinfo=dt.timezone.utc)
            assert abs((c.time - ref).total_seconds()) < 60, (level, c)


def test_air_settings():
    sites = pytest.importorskip("evkat.astro.sites")
    from evkat.astro.position import ecliptic_longitude, ozone_du

    site = sites.Site("x", 60.0, 25.0, 120.0, "Europe/Helsinki")
    when = dt.datetime(2026, 6, 21, 0, 0, tzinfo=dt.timezone.utc)
    from evkat.sky.measured import OZONE_SOURCE, PREDICTION_MODEL

    air = twilight.air_settings(site, when)
    assert air.turbidity == 3 and air.altitude_km == pytest.approx(0.12)
    # The default ozone is the predictions' model's source (the SBUV climatology in measured
    # mode), the paper's estimate (Section 4) in paper mode.
    assert air.ozone_du == pytest.approx(ozone_du(60.0, ecliptic_longitude(when),
                                                  source=OZONE_SOURCE[PREDICTION_MODEL]))
    paper = twilight.air_settings(site, when, model="paper")
    assert paper.ozone_du == pytest.approx(ozone_du(60.0, ecliptic_longitude(when)))
    assert paper.ozone_source == "estimated from latitude and season"
    with pytest.raises(EvkatError, match="sky model 'x' is not known"):
        twilight.air_settings(site, when, model="x")
    air = twilight.air_settings(site, when, visibility_km=20, ozone_du=280, altitude_km=1.5)
    assert air.turbidity == pytest.approx(float(sky.turbidity_from_range(20)))
    assert air.visibility_km == pytest.approx(20)
    assert (air.ozone_du, air.altitude_km, air.ozone_source) == (280, 1.5, "given")
    for kw, word in [({"turbidity": 0.5}, "turbidity"), ({"visibility_km": -1}, "visibility"),
                     ({"ozone_du": float("nan")}, "ozone"), ({"altitude_km": 500}, "altitude")]:
        with pytest.raises(EvkatError, match=word):
            twilight.air_settings(site, when, **kw)
