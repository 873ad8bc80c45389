"""`evkat tonight` with its report, and `evkat plot zenith`: the real command in a subprocess,
its files, JSON and numbers checked against the sky model and PyEphem."""

import csv
import datetime as dt
import json
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np
import pytest
from conftest import REPO
from mounts import (UNWRITABLE, full_dir, nearly_full_dir, never, readonly_dir,  # noqa: F401
                    refused_in_one_line, stopped_midway, unwritable)
from PIL import Image

from evkat import sky

ephem = pytest.importorskip("ephem")

EVENTS = ("sunset", "civil_dusk", "nautical_dusk", "astronomical_dusk", "astronomical_dawn",
          "nautical_dawn", "civil_dawn", "sunrise")


def evkat(*args, cwd=None, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(REPO), **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "evkat", *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=300, cwd=cwd)


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def pyephem_elevation(lat, lon, height, when_utc):
    obs = ephem.Observer()
    obs.lat, obs.lon, obs.elevation = str(lat), str(lon), height
    obs.pressure = 0  # geometric, as the CSV's
    obs.date = when_utc.replace(tzinfo=None)
    sun = ephem.Sun(obs)
    return np.degrees(float(sun.alt)), np.degrees(float(sun.az))


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href"):
                self.links.append(v)


@pytest.fixture(scope="module", params=[None, "paper"], ids=["default", "paper"])
def greenwich(tmp_path_factory, request):
    """One real report: the default site on a winter night (all eight events happen), in the
    default model (no --model: the measured mode) and with --model paper; the checks below
    hold each against its own model."""
    tmp = tmp_path_factory.mktemp("greenwich")
    model = () if request.param is None else ("--model", request.param)
    r = evkat("tonight", "--site", "greenwich", "--date", "2026-12-14", "-o", tmp / "rep",
              "--json", *model)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    from evkat.limits import PREDICTION_MODEL

    assert data["model"] == (request.param or PREDICTION_MODEL)
    return tmp / "rep", data


def test_json_has_events_atmosphere_and_report(greenwich):
    folder, data = greenwich
    for name in EVENTS:
        assert re.fullmatch(r"2026-12-1[45]T\d\d:\d\d:\d\d\+00:00", data[name]), name
    air = data["atmosphere"]
    assert air["turbidity"] == 3 and air["turbidity_source"] == "default"
    # Ozone: the model's source (the paper's estimate, the measured mode's SBUV climatology)
    # for the latitude and the season at solar midnight.
    from evkat.astro.position import ecliptic_longitude, ozone_du

    midnight = dt.datetime.fromisoformat(data["solar_midnight"])
    expected = ozone_du(51.477811, ecliptic_longitude(midnight),
                        source=sky.OZONE_SOURCE[data["model"]])
    assert air["ozone_du"] == pytest.approx(expected, abs=0.001)
    assert air["altitude_km"] == pytest.approx(0.046)
    assert data["report"] == str(folder / "index.html")


def test_report_folder_is_complete_and_self_contained(greenwich):
    folder, data = greenwich
    names = sorted(p.name for p in folder.iterdir())
    assert {"index.html", "zenith.png", "zenith.csv"} <= set(names)
    pano = [n for n in names if n.endswith("-panorama.png")]
    fish = [n for n in names if n.endswith("-fisheye.png")]
    assert len(pano) == len(fish) == 8
    html = (folder / "index.html").read_text(encoding="utf-8")
    parser = _Links()
    parser.feed(html)
    assert "script" not in parser.tags
    for link in parser.links:
        assert "://" not in link and not link.startswith("/"), link
        assert (folder / link).is_file(), link
    assert set(pano + fish + ["zenith.png", "zenith.csv"]) <= set(parser.links)
    for name in EVENTS:  # the table shows each event's local time, to the nearest minute
        t = dt.datetime.fromisoformat(data[name])
        nearest = (t + dt.timedelta(seconds=30)).replace(second=0)
        assert f"{nearest:%H:%M} GMT" in html
        if t.second >= 30:  # rounded, not truncated
            assert f"{t:%a %d %b %H:%M} GMT" not in html
    # The page's Table 1: the paper's values, the model's at the same θs, tonight's times.
    table = html[html.index('<table class="t1">'):]
    table = table[:table.index("</table>")]
    rows = re.findall(r"<tr><td>(\d+)°</td><td>[^<]+</td><td>(\d+)</td><td>([\d.]+)</td>"
                      r"<td>([^<]+)</td><td>([^<]+)</td></tr>", table)
    assert [(int(z), int(m)) for z, m, *_ in rows] == [(90, 7), (93, 10), (96, 13), (99, 17),
                                                        (102, 20), (105, 22)]
    air = data["atmosphere"]
    for z, _, model, evening, morning in rows:
        expected = sky.luminance_to_mag(sky.zenith_luminance(
            float(z), altitude_km=air["altitude_km"], turbidity=air["turbidity"],
            ozone_du=air["ozone_du"], model=data["model"]))
        assert float(model) == pytest.approx(expected, abs=0.051)
    # −6°, −12° are civil and nautical dusk/dawn: the curve's crossing and the ephemeris's
    # event agree to the minute (rounding may differ by one).
    for (z, _, _, evening, morning), (dusk, dawn) in zip(
            [r for r in rows if r[0] in ("96", "102")],
            [("civil_dusk", "civil_dawn"), ("nautical_dusk", "nautical_dawn")]):
        for shown, key in ((evening, dusk), (morning, dawn)):
            t = dt.datetime.fromisoformat(data[key])
            h, m = map(int, shown.split(":"))
            diff = (h * 60 + m) - (t.hour * 60 + t.minute)
            assert diff in (-1, 0, 1), (key, shown, data[key])
    with Image.open(folder / pano[0]) as im:
        assert im.size == (800, 200)
    with Image.open(folder / "zenith.png") as im:
        assert im.size[0] >= 1000
    # No temporary folder left beside the report.
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]


def test_csv_is_the_model_at_the_ephemeris_sun(greenwich):
    folder, data = greenwich
    rows = read_csv(folder / "zenith.csv")
    air = data["atmosphere"]
    el = np.array([float(r["sun_elevation_deg"]) for r in rows])
    lum = np.array([float(r["zenith_luminance_cd_m2"]) for r in rows])
    mag = np.array([float(r["zenith_mag_arcsec2"]) for r in rows])
    model = sky.zenith_luminance(90.0 - el, altitude_km=air["altitude_km"],
                                 turbidity=air["turbidity"], ozone_du=air["ozone_du"],
                                 model=data["model"])
    # The total is its components, each counted once (Issue 11).
    parts = {n: np.array([float(r[f"{n}_cd_m2"]) for r in rows])
             for n in ("sun", "moon", "natural", "artificial")}
    np.testing.assert_allclose(sum(parts.values()), lum, rtol=1e-6)
    # The sunlight is the report's model at the ephemeris's Sun (less the paper's W3 nightglow
    # constant, which the natural glow replaces: a few 1e-4 of it in daylight).
    day = el > 0.0
    np.testing.assert_allclose(parts["sun"][day], model[day], rtol=1e-3)
    # After moonset (21:14), with no artificial light given, the darkest zenith is the natural
    # floor: Benn & Ellison's (1998) moonless La Palma V 21.9 mag/arcsec².
    assert mag.max() == pytest.approx(21.9, abs=0.01)
    np.testing.assert_allclose(mag, sky.luminance_to_mag(lum), atol=1e-3)
    utc = [dt.datetime.fromisoformat(r["time_utc"].replace("Z", "+00:00")) for r in rows]
    assert all(b - a == dt.timedelta(minutes=1) for a, b in zip(utc, utc[1:]))
    sunset = dt.datetime.fromisoformat(data["sunset"])
    sunrise = dt.datetime.fromisoformat(data["sunrise"])
    # From an hour before sunset to an hour after sunrise (the JSON's times are to the second,
    # the samples on whole minutes).
    hour, minute = dt.timedelta(hours=1), dt.timedelta(minutes=1)
    assert abs(sunset - hour - utc[0]) <= minute and abs(utc[-1] - (sunrise + hour)) <= minute
    assert utc[0] <= sunset - hour and utc[-1] >= sunrise + hour - dt.timedelta(seconds=1)
    assert all(t.second == 0 and t.microsecond == 0 for t in utc)
    for i in range(0, len(rows), 97):
        e, a = pyephem_elevation(51.477811, -0.001475, 46.0, utc[i])
        assert float(rows[i]["sun_elevation_deg"]) == pytest.approx(e, abs=0.01)
        assert float(rows[i]["sun_azimuth_deg"]) == pytest.approx(a, abs=0.02)
        local = dt.datetime.fromisoformat(rows[i]["time_local"])
        assert local == utc[i] and local.utcoffset() == dt.timedelta(0)


def test_the_report_records_its_model(greenwich):
    """The sky model is in the JSON, on the page (its table and footer) and in every preview's
    PNG text; without --model it is the measured mode (the predictions' default)."""
    from evkat.limits import PREDICTION_MODEL

    folder, data = greenwich
    html = (folder / "index.html").read_text(encoding="utf-8")
    pngs = sorted(folder.glob("sky-*.png"))
    assert len(pngs) == 16
    if data["model"] == "paper":
        assert "<th>Sky model</th><td>paper (the paper" in html
        assert "measured-sky corrections" not in html
    else:
        assert data["model"] == PREDICTION_MODEL == "measured"
        assert "<th>Sky model</th><td>measured" in html and "measured-sky corrections" in html
    for png in pngs:
        with Image.open(png) as im:
            assert im.text["model"] == data["model"], png.name


def test_csv_local_times_follow_daylight_saving(tmp_path):
    # Vienna springs forward at 01:00 UTC on 2026-03-29, in the middle of this night.
    r = evkat("tonight", "--lat", 48.2082, "--lon", 16.3738, "--date", "2026-03-28",
              "-o", tmp_path / "v")
    assert r.returncode == 0, r.stderr
    rows = read_csv(tmp_path / "v" / "zenith.csv")
    zone = ZoneInfo("Europe/Vienna")
    offsets = set()
    for row in rows:
        utc = dt.datetime.fromisoformat(row["time_utc"].replace("Z", "+00:00"))
        local = dt.datetime.fromisoformat(row["time_local"])
        assert local == utc and local.utcoffset() == utc.astimezone(zone).utcoffset()
        offsets.add(local.utcoffset())
    assert offsets == {dt.timedelta(hours=1), dt.timedelta(hours=2)}


def test_midnight_sun_night(tmp_path):
    r = evkat("tonight", "--site", "tromso", "--date", "2026-06-21", "-o", tmp_path / "t",
              "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    for name in EVENTS:
        assert data[name] is None and data[name + "_reason"], name
    html = (tmp_path / "t" / "index.html").read_text(encoding="utf-8")
    assert html.count("does not happen tonight") >= 8
    # No event, so one preview at solar midnight; the curve covers the whole day.
    assert sorted(p.name for p in (tmp_path / "t").glob("sky-*")) == [
        "sky-01-solar-midnight-fisheye.png", "sky-01-solar-midnight-panorama.png"]
    rows = read_csv(tmp_path / "t" / "zenith.csv")
    assert len(rows) in (24 * 60 + 1, 24 * 60 + 2)  # 12 h either side, widened to minutes
    assert min(float(r["sun_elevation_deg"]) for r in rows) > 0


def test_polar_night_keeps_its_twilight(tmp_path):
    # Longyearbyen at midwinter: the Sun stays below −6° but rises above −12° at noon.
    r = evkat("tonight", "--site", "longyearbyen", "--date", "2026-12-21", "-o", tmp_path / "l",
              "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["sunset"] is None and data["civil_dusk"] is None
    rows = read_csv(tmp_path / "l" / "zenith.csv")
    el = np.array([float(r["sun_elevation_deg"]) for r in rows])
    assert el.max() < -6.0 and el.min() > -40.0


def test_no_report_writes_nothing(tmp_path):
    r = evkat("tonight", "--site", "greenwich", "--date", "2026-12-14", "--no-report",
              cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "ozone" in r.stdout and "turbidity" in r.stdout
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, words", [
    (["--lat", 95, "--lon", 0], "--lat: 95 is out of range"),
    (["--site", "no-such-observatory-anywhere"], "no-such-observatory"),
    (["--date", "2026-13-45"], "--date"),
    (["--gps", "/dev/evkat-no-such-port"], "/dev/evkat-no-such-port"),
    (["--visibility", 0], "visibility"),
    (["--turbidity", 0.5], "turbidity"),
    (["--ozone", -5], "ozone"),
])
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, args, words):
    r = evkat("tonight", *args, "-o", tmp_path / "rep", cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.strip().count("\n") == 0 and words in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_refuses_a_folder_that_is_not_a_report_and_replaces_one_that_is(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    r = evkat("tonight", "--site", "greenwich", "--date", "2026-12-14", "-o", mine)
    assert r.returncode == 2 and f"-o {str(mine)!r} exists and is not an Evkat report" in r.stderr
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]

    rep = tmp_path / "rep"
    for turbidity in (3, 5):
        r = evkat("tonight", "--site", "greenwich", "--date", "2026-12-14", "-o", rep,
                  "--turbidity", turbidity)
        assert r.returncode == 0, r.stderr
    assert "<th>Turbidity</th><td>5 (given" in (rep / "index.html").read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "rep"]


# --------------------------------------------------------------------------------------------
# evkat plot zenith


@pytest.mark.parametrize("ext, magic, model", [(".png", b"\x89PNG", "measured"),
                                               (".svg", b"<?xml", "paper"),
                                               (".pdf", b"%PDF", "measured")])
def test_plot_zenith_formats(tmp_path, ext, magic, model):
    out = tmp_path / f"z{ext}"
    r = evkat("plot", "zenith", "--site", "greenwich", "--date", "2026-06-01", "-o", out,
              *(["--model", "paper"] if model == "paper" else []))
    assert r.returncode == 0, r.stderr
    data = out.read_bytes()
    assert data[:len(magic)] == magic
    assert [p.name for p in tmp_path.iterdir()] == [out.name]
    # The file says what it shows and with which sky model (the default: measured).
    said = ("zenith sky brightness, Royal Observatory Greenwich, night of 2026-06-01; "
            f"sky model: {model}")
    if ext == ".png":
        with Image.open(out) as im:
            assert im.text["Description"] == said and im.text["Software"].startswith("evkat ")
    elif ext == ".svg":
        assert f"<dc:description>{said}</dc:description>".encode() in data
    else:
        assert f"/Subject ({said})".encode() in data


def test_plot_zenith_range_of_nights(tmp_path):
    out = tmp_path / "june.png"
    r = evkat("plot", "zenith", "--site", "greenwich", "--date", "2026-06-01", "--until",
              "2026-06-30", "--every", 7, "-o", out)
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.size[0] >= 1000
        assert im.text["Description"] == ("zenith sky brightness, Royal Observatory Greenwich, "
                                          "nights of 2026-06-01 to 2026-06-29; sky model: measured")


@pytest.mark.parametrize("args, words", [
    (["-o", "z.gif"], "extension"),
    (["--date", "2026-06-10", "--until", "2026-06-01"], "--until"),
    (["--date", "2026-06-01", "--until", "2026-06-10", "--every", 0], "--every"),
    (["--date", "yesterday"], "--date"),
])
def test_plot_zenith_bad_input(tmp_path, args, words):
    r = evkat("plot", "zenith", "--site", "greenwich", *args, cwd=tmp_path)
    assert r.returncode == 2 and words in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_failure_midway_leaves_the_earlier_report_and_no_temporary_folder(tmp_path,
                                                                            monkeypatch):
    from evkat.night import report, twilight
    from evkat.astro.ephemeris import night
    from evkat.errors import EvkatError
    from evkat.astro.sites import get_site

    site = get_site("greenwich")
    n = night(site, date="2026-12-14")
    air = twilight.air_settings(site, n.solar_midnight)
    curve = twilight.zenith_curve(site, night=n, ozone_du=air.ozone_du)
    target = tmp_path / "rep"
    report.write_report(target, site=site, night=n, curve=curve, air=air)
    before = sorted(p.name for p in target.iterdir())
    stamp = (target / "index.html").read_text(encoding="utf-8")

    def broken(*args, **kwargs):
        raise EvkatError("renderer failed")

    monkeypatch.setattr(report, "render_previews", broken)
    with pytest.raises(EvkatError, match="renderer failed"):
        report.write_report(target, site=site, night=n, curve=curve, air=air)
    assert sorted(p.name for p in target.iterdir()) == before
    assert (target / "index.html").read_text(encoding="utf-8") == stamp
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    with pytest.raises(EvkatError, match="renderer failed"):
        report.write_report(tmp_path / "new", site=site, night=n, curve=curve, air=air)
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


@pytest.fixture(scope="module")
def night_sky_now():
    """A real night's sky at Greenwich and a "now" inside its curve."""
    from evkat.astro.sites import get_site
    from evkat.night.service import night_sky

    result = night_sky(get_site("greenwich"), date=dt.date(2026, 12, 14))
    return result, result.curve.local[400]


def _plot(result, now):
    return dict(now=now, dark_windows=result.dark_windows,
                limit=(result.seen.times, result.seen.zenith_limit))


def test_the_zenith_figures_panels_share_one_clock(night_sky_now):
    """The panels are not matplotlib-shared (to spare the upper ones half-hour ticks): they must
    still show the same span, with the hours at the same places, labelled on the lowest only."""
    from evkat.night import plots

    result, now = night_sky_now
    fig = plots.zenith_figure(result.curve, **_plot(result, now))
    fig.canvas.draw()
    panels = [a for a in fig.axes if a.get_subplotspec() is not None]
    assert len(panels) == 3
    assert len({a.get_xlim() for a in panels}) == 1
    assert len({tuple(a.get_xticks()) for a in panels}) == 1
    labels = [[t.get_text() for t in a.get_xticklabels() if t.get_visible() and t.get_text()]
              for a in panels]
    assert labels[0] == labels[1] == [] and "00:00" in labels[2]
    assert len(panels[2].get_xticks(minor=True)) > 0


def test_tonight_leaves_the_garbage_collector_as_it_found_it(tmp_path, capsys):
    """`tonight` freezes its long-lived objects out of the collector while it runs: afterwards,
    done or refused, nothing is frozen and collection is on, for a caller in the same process."""
    import gc

    from evkat import cli

    (tmp_path / "file").write_text("x")
    for args, status in ((["-o", tmp_path / "file"], 2), (["--no-report"], 0)):
        assert cli.main(["tonight", "--site", "greenwich", "--date", "2026-12-14",
                         *map(str, args)]) == status
        assert gc.get_freeze_count() == 0 and gc.isenabled()
    capsys.readouterr()


@pytest.fixture
def spare_core(monkeypatch):
    """A second process whatever the machine (a test machine's job may be pinned to one core)."""
    from evkat.night import figure_process

    monkeypatch.setattr(figure_process, "spare_core", lambda: True)


def test_the_figure_drawn_in_a_second_process_is_the_one_drawn_here(night_sky_now, spare_core):
    from evkat.night import plots
    from evkat.night.figure_process import FigureProcess

    result, now = night_sky_now
    with FigureProcess() as figure:
        assert figure.submit(result.curve, **_plot(result, now))
        png = figure.result()
    here = plots.figure_png(plots.zenith_figure(result.curve, **_plot(result, now)),
                            plots.zenith_metadata(result.curve))
    assert png is not None and png == here
    assert Image.open(__import__("io").BytesIO(png)).size == (1210, 962)


def test_the_figure_is_drawn_without_numba_and_the_model(night_sky_now, tmp_path):
    """What the second process does (:func:`evkat.night.figure_process.serve`: unpickle the
    curve, draw it, encode the PNG) imports neither numba nor the sky model: the curve's class
    (:mod:`evkat.night.curve`) and the figure need only the numba-free conversion
    (:mod:`evkat.sky.photometry`) and Table 1. That spares the process 0.15-0.2 s of CPU."""
    import pickle

    result, now = night_sky_now
    job = tmp_path / "job.pickle"
    job.write_bytes(pickle.dumps((result.curve, _plot(result, now))))
    code = ("import pickle, sys; from evkat.night.plots import figure_png, zenith_figure; "
            f"curve, kw = pickle.loads(open({str(job)!r}, 'rb').read()); "
            "assert figure_png(zenith_figure(curve, **kw)).startswith(b'\\x89PNG'); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite') "
            "or m in ('evkat.sky.paper', 'evkat.night.twilight')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


@pytest.mark.parametrize("cores, spare", [(1, False), (2, True), (8, True)])
def test_a_second_process_only_with_a_second_core(cores, spare, night_sky_now, monkeypatch):
    """Whatever the load average (the second process paid at every load measured)."""
    from evkat.night import figure_process

    monkeypatch.setattr(figure_process, "_cores", lambda: cores)
    monkeypatch.setattr(os, "getloadavg", lambda: (9.0, 9.0, 9.0))
    assert figure_process.spare_core() is spare
    if not spare:
        result, now = night_sky_now
        with figure_process.FigureProcess() as figure:
            assert figure._proc is None
            assert figure.submit(result.curve, **_plot(result, now)) is False
            assert figure.result() is None


def test_a_cpu_quota_counts_as_fewer_cores(tmp_path, monkeypatch):
    """A control group's cap on CPU time (a container's ``--cpus``), cgroup v2 or v1, the
    smallest along the group's parents: under one CPU's worth no second process is started."""
    from evkat.night import figure_process

    v2 = tmp_path / "v2"
    (v2 / "a" / "b").mkdir(parents=True)
    (v2 / "a" / "b" / "cpu.max").write_text("max 100000\n")
    (v2 / "a" / "cpu.max").write_text("100000 100000\n")
    (v2 / "cgroup").write_text("0::/a/b\n")
    assert figure_process.cpu_quota(v2, v2 / "cgroup") == 1.0
    v1 = tmp_path / "v1"
    (v1 / "cpu,cpuacct" / "docker" / "x").mkdir(parents=True)
    (v1 / "cpu,cpuacct" / "docker" / "x" / "cpu.cfs_quota_us").write_text("150000\n")
    (v1 / "cpu,cpuacct" / "docker" / "x" / "cpu.cfs_period_us").write_text("100000\n")
    (v1 / "cgroup").write_text("5:memory:/docker/x\n4:cpu,cpuacct:/docker/x\n")
    assert figure_process.cpu_quota(v1, v1 / "cgroup") == 1.5
    (v1 / "cpu,cpuacct" / "docker" / "x" / "cpu.cfs_quota_us").write_text("-1\n")
    assert figure_process.cpu_quota(v1, v1 / "cgroup") is None  # no cap
    assert figure_process.cpu_quota(tmp_path, tmp_path / "none") is None  # not Linux
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    for quota, cores in ((None, 4), (1.0, 1), (0.5, 1), (1.5, 2), (16.0, 4)):
        monkeypatch.setattr(figure_process, "cpu_quota", lambda q=quota: q)
        assert figure_process._cores() == cores
        assert figure_process.spare_core() is (cores >= 2)


def test_a_second_process_that_died_leaves_the_figure_to_this_one(night_sky_now, tmp_path,
                                                                  spare_core):
    """Killed before the job is sent, or after: the report is complete either way, with the
    figure drawn here (the same bytes)."""
    from evkat.night import plots, report
    from evkat.night.figure_process import FigureProcess

    result, now = night_sky_now
    here = plots.figure_png(plots.zenith_figure(result.curve, **_plot(result, now)),
                            plots.zenith_metadata(result.curve))
    for when in ("before", "after"):
        class Dying(FigureProcess):
            def submit(self, curve, **kw):
                if when == "before":
                    self._proc.kill()
                    self._proc.wait()
                sent = super().submit(curve, **kw)
                if when == "after":
                    self._proc.kill()
                assert sent is True  # the sender finds out, not submit
                return sent

        with Dying() as figure:
            out = report.write_report(tmp_path / when, site=result.events.site,
                                      night=result.events, curve=result.curve, air=result.air,
                                      now=now, dark_windows=result.dark_windows, seen=result.seen,
                                      figure=figure)
        assert (out / "zenith.png").read_bytes() == here
        assert sorted(p.name for p in out.iterdir())[-2:] == ["zenith.csv", "zenith.png"]


# --------------------------------------------------------------------------------------------
# Where the report and the plot cannot be written, and what a report folder may hold


@pytest.mark.parametrize("what, words", UNWRITABLE)
def test_plot_unwritable_output_is_one_line_before_computing(what, words, tmp_path, request,
                                                             monkeypatch, capsys):
    from evkat.night import twilight

    monkeypatch.setattr(twilight, "zenith_curve", never)
    path = unwritable(what, "z.png", tmp_path, request)
    refused_in_one_line(["plot", "zenith", "--site", "greenwich", "--date", "2026-06-01", "-o",
                         path], words, capsys)


def test_plot_default_name_in_an_unwritable_folder_is_checked_first(readonly_dir, monkeypatch,
                                                                    capsys):
    from evkat import cli
    from evkat.night import twilight

    monkeypatch.setattr(twilight, "zenith_curve", None)  # would be a TypeError if called
    monkeypatch.chdir(readonly_dir)
    assert cli.main(["plot", "zenith", "--site", "greenwich", "--date", "2026-06-01"]) == 2
    assert "read-only file system" in capsys.readouterr().err


@pytest.mark.parametrize("what, words", [w for w in UNWRITABLE if w[0] != "folder"])
def test_tonight_unwritable_report_folder_is_one_line_before_computing(
        what, words, tmp_path, request, monkeypatch, capsys):
    from evkat.night import twilight

    monkeypatch.setattr(twilight, "zenith_curve", never)
    path = unwritable(what, "rep", tmp_path, request)
    refused_in_one_line(["tonight", "--site", "greenwich", "--date", "2026-12-14", "-o", path],
                        words, capsys)


def test_a_full_disk_midway_leaves_no_report(tmp_path):
    from mounts import fill, tmpfs

    with tmpfs(tmp_path / "disk", size="256k") as disk:
        fill(disk, leave=64 * 1024)  # room for the plot, not for the previews
        r = evkat("tonight", "--site", "greenwich", "--date", "2026-12-14", "-o", disk / "rep")
        assert r.returncode == 2, r.stderr
        assert r.stderr.strip().endswith("no space left on device"), r.stderr
        assert r.stderr.strip().count("\n") == 0
        assert [p.name for p in disk.iterdir()] == ["filler"]


@pytest.fixture(scope="module")
def one_report():
    """Writes a real report into a folder: write(target)."""
    from evkat.astro.ephemeris import night
    from evkat.astro.sites import get_site
    from evkat.night import report, twilight

    site = get_site("greenwich")
    n = night(site, date="2026-12-14")
    air = twilight.air_settings(site, n.solar_midnight)
    curve = twilight.zenith_curve(site, night=n, ozone_du=air.ozone_du)
    return lambda target: report.write_report(target, site=site, night=n, curve=curve, air=air)


def test_a_report_with_the_users_files_in_it_is_not_replaced(tmp_path, one_report):
    from evkat.errors import EvkatError

    rep = tmp_path / "rep"
    one_report(rep)
    (rep / "my-notes.txt").write_text("seeing 2 arcsec")
    (rep / "photos").mkdir()
    before = sorted(p.name for p in rep.iterdir())
    with pytest.raises(EvkatError, match=r"my-notes\.txt, photos\); replacing it would delete"):
        one_report(rep)
    assert sorted(p.name for p in rep.iterdir()) == before
    r = evkat("tonight", "--site", "greenwich", "--date", "2026-12-14", "-o", rep, "--json")
    assert r.returncode == 2 and "my-notes.txt" in r.stderr and r.stderr.count("\n") == 1
    assert (rep / "my-notes.txt").read_text() == "seeing 2 arcsec"


def test_a_symlinked_report_folder_is_replaced_through_the_link(tmp_path, one_report):
    (tmp_path / "data").mkdir()
    one_report(tmp_path / "data" / "rep")
    (tmp_path / "rep").symlink_to("data/rep")
    one_report(tmp_path / "rep")
    assert (tmp_path / "rep").is_symlink() and (tmp_path / "rep" / "index.html").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "rep"]
    assert [p.name for p in (tmp_path / "data").iterdir()] == ["rep"]  # no .old left


def test_the_report_folder_respects_the_umask(tmp_path, one_report):
    import stat

    old = os.umask(0o027)
    try:
        rep = one_report(tmp_path / "rep")
    finally:
        os.umask(old)
    assert stat.S_IMODE(rep.stat().st_mode) == 0o750
    assert {stat.S_IMODE(p.stat().st_mode) for p in rep.iterdir()} == {0o640}


def test_sighup_mid_report_leaves_nothing(tmp_path):
    import signal

    status, err = stopped_midway(["tonight", "--site", "greenwich", "--date", "2026-12-14",
                                  "-o", "rep"], tmp_path, ".rep.", signal.SIGHUP)
    assert status == 128 + signal.SIGHUP, err
    assert err.strip() == "evkat tonight: stopped by SIGHUP"
    assert list(tmp_path.iterdir()) == []


_IMPORTS_PROBE = """
import sys
from evkat.cli import main
status = main(["tonight", "--date", "2026-12-14", "-o", sys.argv[1]])
print(status, sorted(m for m in sys.modules if m.split(".")[0] == "astropy"
                     or m.startswith("scipy.linalg") or m == "matplotlib.pyplot"))
"""


def test_tonight_with_its_report_imports_no_astropy_nor_scipy_linalg(tmp_path):
    """A later `evkat tonight` spends about a second importing: astropy (0.3 s with its first
    scale change; the stars' places need only ERFA) and scipy.linalg (0.2-0.3 s; numba imports
    it to probe for BLAS) are not needed and stay out; pyplot too (the figure uses the Agg
    canvas without it)."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-c", _IMPORTS_PROBE, str(tmp_path / "r")], env=env,
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "0 []"
    assert (tmp_path / "r" / "index.html").exists()
