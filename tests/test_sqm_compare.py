"""Measured beside predicted: the clear-spell criterion, the meter's beam, ``evkat sqm
compare`` and ``evkat sqm annotate`` (Dask, Parquet) on the Cork logger's real nights."""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import evkat
from evkat import cli
from evkat.devices.sqm import read_log
from evkat.devices.sqm.clear import clear_mask, smooth_mask
from evkat.night import comparison
from evkat.night.prediction import beam_directions, zenith_prediction

DATA = Path(__file__).parent / "data" / "sqm"
NIGHT = DATA / "20190428_193528_AK06E436.dat"      # 2019-04-19/20, full Moon
SHORT = DATA / "20190601_140112_AK06E436.dat"      # 2019-05-30/31 (its first reading 22:05 local)
CORK = (52.2533, -8.3605, 80.0)


# --- clear spells ------------------------------------------------------------------------------

def _smooth_by_polyfit(seconds, mag, half=4, rms=0.03, max_gap_s=360):
    """The criterion written the slow, obvious way: numpy.polyfit window by window."""
    out = np.zeros(seconds.size, bool)
    for j in range(half, seconds.size - half):
        w = slice(j - half, j + half + 1)
        if np.max(np.diff(seconds[w])) > max_gap_s:
            continue
        x = (seconds[w] - seconds[j]) / 3600.0
        fit = np.polyval(np.polyfit(x, mag[w], 2), x)
        out[j] = np.sqrt(np.mean((mag[w] - fit) ** 2)) < rms
    return out


@pytest.mark.parametrize("path", [NIGHT, SHORT])
def test_vectorized_smoothness_is_polyfits_on_real_nights(path):
    log = read_log(path)
    seconds = log.utc.astype("datetime64[ms]").astype(np.int64) / 1000.0
    expected = _smooth_by_polyfit(seconds, log.msas)
    assert expected.any() and not expected.all()
    assert np.array_equal(smooth_mask(log.utc, log.msas), expected)


def test_clear_spells_are_runs_of_six_and_order_does_not_matter():
    t = np.arange(0.0, 60 * 300.0, 300.0)
    sky = 21.0 - 0.5 * ((t - t.mean()) / np.ptp(t)) ** 2
    cloudy = sky.copy()
    cloudy[20:40] += np.random.default_rng(3).normal(0.0, 0.3, 20)
    mask = clear_mask(t, cloudy)
    assert mask[4:14].all() and not mask[17:43].any() and mask[46:-4].all()
    # A single smooth stretch shorter than six readings is no spell.
    short = np.r_[cloudy[:10] + np.random.default_rng(4).normal(0, 0.3, 10), sky[10:15],
                  cloudy[15:25] + 0.5]
    assert not clear_mask(t[:25], short).any()
    shuffled = np.random.default_rng(5).permutation(t.size)
    assert np.array_equal(clear_mask(t[shuffled], cloudy[shuffled]), mask[shuffled])


# --- the beam ----------------------------------------------------------------------------------

@pytest.mark.parametrize("model", ["paper", "measured"])
def test_beam_rule_matches_a_fine_numerical_integral_of_the_sky(model):
    """The 7-point rule against a brute-force Gaussian-weighted sum over a 0.25° grid of the
    sky around the zenith, in twilight and under the Moon (independent quadrature), in either
    sky model."""
    from evkat.astro.moon import moon_position
    from evkat.astro.position import sun_position
    from evkat.sky.glow import night_sky

    fwhm = 20.0
    sigma = fwhm / (2 * np.sqrt(2 * np.log(2)))
    g = np.arange(-4 * sigma, 4 * sigma + 1e-9, 0.25)
    x, y = np.meshgrid(g, g)
    r = np.hypot(x, y)
    w = np.exp(-0.5 * (r / sigma) ** 2)
    vz, va = r.ravel(), np.degrees(np.arctan2(x, y)).ravel() % 360.0
    for when in ("2019-04-19T20:45", "2019-04-20T01:00", "2019-05-04T21:30"):
        t = np.array([np.datetime64(when)])
        s, m = sun_position(t, *CORK), moon_position(t, *CORK)
        brute = night_sky(vz, va, s.zenith, s.azimuth, m.zenith, m.azimuth, m.magnitude,
                          altitude_km=0.08, sqm=21.2, model=model).total
        expected = np.sum(w.ravel() * brute) / w.sum()
        p = zenith_prediction(t, *CORK, sqm=21.2, fov_deg=fwhm, ozone_du=300.0, model=model)
        assert p.total[0] == pytest.approx(expected, rel=0.01), when


@pytest.mark.parametrize("model", ["paper", "measured"])
def test_tabulated_beam_gains_are_the_direct_average_at_every_cork_moment(model):
    """The gains tabulated by the source's zenith angle against the 7-point average computed
    moment by moment (the Sun's and the Moon's true azimuths, each moment's ozone from the
    model's source), in either sky model."""
    from evkat.sky.measured import OZONE_SOURCE
    from evkat.astro.moon import moon_position
    from evkat.astro.position import ecliptic_longitude, ozone_du, sun_position
    from evkat.sky.glow import night_sky

    t = np.concatenate([read_log(NIGHT).utc, read_log(SHORT).utc])
    s, m = sun_position(t, *CORK), moon_position(t, *CORK)
    vz, va, w = beam_directions(20.0)
    direct = night_sky(vz[:, None], va[:, None], s.zenith, s.azimuth, m.zenith, m.azimuth,
                       m.magnitude, altitude_km=0.08, sqm=21.5, model=model,
                       ozone_du=ozone_du(CORK[0], ecliptic_longitude(t),
                                         source=OZONE_SOURCE[model]))
    expected = -2.5 * np.log10(np.tensordot(w, direct.total, axes=1) / direct.total[0])
    p = zenith_prediction(t, *CORK, sqm=21.5, fov_deg=20.0, model=model)
    got = p.mag - zenith_prediction(t, *CORK, sqm=21.5, model=model).mag
    assert np.max(np.abs(got - expected)) < 0.002
    assert np.all(got < 0.0)          # the sky brightens away from the zenith, every moment


def test_a_zero_beam_is_the_zenith_and_the_weights_sum_to_one():
    t = np.datetime64("2019-04-19T21:00") + np.arange(50) * np.timedelta64(10, "m")
    pencil = zenith_prediction(t, *CORK, sqm=21.0)
    zero = zenith_prediction(t, *CORK, sqm=21.0, fov_deg=0.0)
    assert np.allclose(zero.mag, pencil.mag, atol=1e-9)
    one = zenith_prediction(t[3], *CORK, sqm=21.0, fov_deg=20.0)   # a single moment: a scalar
    assert np.shape(one.mag) == () and np.shape(one.sun_elevation) == ()
    assert beam_directions(20.0)[2].sum() == pytest.approx(1.0)
    with pytest.raises(Exception, match="fov_deg"):
        beam_directions(200.0)


# --- compare -----------------------------------------------------------------------------------

def test_compare_columns_against_pyephem():
    ephem = pytest.importorskip("ephem")
    cols = comparison.compare_log(read_log(NIGHT))
    assert tuple(cols) == comparison.COLUMNS
    obs = ephem.Observer()
    obs.lat, obs.lon, obs.elevation, obs.pressure = "52.2533", "-8.3605", 80, 0
    for i in range(0, len(cols["utc"]), 17):
        obs.date = dt.datetime.fromisoformat(str(cols["utc"][i])[:26])
        sun, moon = ephem.Sun(obs), ephem.Moon(obs)
        assert cols["sun_elevation"][i] == pytest.approx(np.degrees(sun.alt), abs=0.02)
        assert cols["moon_elevation"][i] == pytest.approx(np.degrees(moon.alt), abs=0.1)
        assert cols["moon_illuminated"][i] == pytest.approx(moon.phase / 100.0, abs=0.005)


def test_summary_counts_are_the_classes_clear_readings():
    cols = comparison.compare_log(read_log(NIGHT), sqm=21.2)
    rows = {r["class"]: r for r in comparison.summary(cols)}
    s, m, clear = cols["sun_elevation"], cols["moon_elevation"], cols["clear"]
    assert rows["moonlit night"]["count"] == np.count_nonzero(clear & (s < -18) & (m > 5))
    assert rows["moonless night"]["count"] == 0            # a full Moon up all night
    d = (cols["measured_mag"] - cols["predicted_mag"])[clear & (s < -18) & (m > 5)]
    assert rows["moonlit night"]["median"] == pytest.approx(np.median(d))


def test_compare_cli_csv_json_and_plot(tmp_path, capsys):
    out, png = tmp_path / "c.csv", tmp_path / "c.png"
    code = cli.main(["sqm", "compare", str(NIGHT), "--sqm-dark", "21.2", "--csv", str(out),
                     "--plot", str(png)])
    text = capsys.readouterr().out
    assert code == 0 and "moonlit night" in text
    rows = list(csv.reader(io.StringIO(out.read_text())))
    assert rows[0] == ["utc", "measured_mag", "predicted_mag", "sun_elevation",
                       "moon_elevation", "moon_illuminated", "clear"]
    log = read_log(NIGHT)
    assert len(rows) - 1 == len(log)
    assert [float(r[1]) for r in rows[1:]] == list(log.msas)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cli.main(["sqm", "compare", str(NIGHT), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["readings"] == len(log) and facts["fov_deg"] == 20.0
    assert facts["logs"] == [str(NIGHT)] and facts["model"] == "measured"  # the default
    # --model paper: the predictions are zenith_prediction(model="paper")'s over the beam.
    assert cli.main(["sqm", "compare", str(NIGHT), "--sqm-dark", "21.2", "--csv", str(out),
                     "--model", "paper"]) == 0
    assert "paper model" in capsys.readouterr().out
    rows = list(csv.reader(io.StringIO(out.read_text())))[1:]
    m = log.meta
    p = zenith_prediction(log.utc, m.latitude, m.longitude, m.elevation_m or 0.0, sqm=21.2,
                          fov_deg=m.field_of_view, model="paper")
    np.testing.assert_allclose([float(r[2]) for r in rows], p.mag, atol=6e-4)
    with pytest.raises(SystemExit) as stop:  # argparse's choice check: status 2, one line
        cli.main(["sqm", "compare", str(NIGHT), "--model", "bogus"])
    assert stop.value.code == 2
    assert "--model: invalid choice: 'bogus'" in capsys.readouterr().err
    # A place given overrides the header's: the Sun's elevation moves with it.
    assert cli.main(["sqm", "compare", str(NIGHT), "--lat", "0", "--lon", "0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["latitude"] == 0.0


def test_compare_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    assert cli.main(["sqm", "compare", str(tmp_path / "none.dat")]) == 2
    assert cli.main(["sqm", "compare", str(DATA / "observatory-sqm-lu-first-200.csv")]) == 2
    err = capsys.readouterr().err
    assert "gives no position" in err and "Traceback" not in err
    assert cli.main(["sqm"]) == 2


def test_plot_zenith_measured_one_panel_a_night(tmp_path):
    png = tmp_path / "z.png"
    assert cli.main(["plot", "zenith", "--measured", str(NIGHT), "-o", str(png)]) == 0
    assert png.stat().st_size > 10_000
    assert cli.main(["plot", "zenith", "--measured", str(NIGHT), "--date", "2019-04-19",
                     "-o", str(png)]) == 0
    assert cli.main(["plot", "zenith", "--measured", str(NIGHT), "--date", "2019-05-01",
                     "-o", str(png)]) == 2


def test_a_multi_night_log_gives_a_panel_a_night(tmp_path):
    from evkat.devices.sqm import new_log, write_log
    from evkat.night.comparison_plots import measured_figure

    a, b = read_log(NIGHT), read_log(SHORT)
    both = tmp_path / "two-nights.dat"
    write_log(both, new_log(a.meta, np.r_[a.utc, b.utc], np.r_[a.msas, b.msas],
                            temperature=np.r_[a.temperature, b.temperature]))
    log = read_log(both)
    cols = comparison.compare_log(log)
    fig = measured_figure(cols, *CORK, tz="Europe/Dublin", fov_deg=20.0)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert [t.split()[2] for t in titles] == ["2019-04-19", "2019-05-30"]
    one = measured_figure(cols, *CORK, tz="Europe/Dublin", dates=["2019-05-30"])
    assert len([ax for ax in one.axes if ax.get_visible()]) == 1
    png = tmp_path / "z.png"
    assert cli.main(["plot", "zenith", "--measured", str(both), "-o", str(png)]) == 0


# --- annotate ----------------------------------------------------------------------------------

@pytest.fixture
def pq():
    pytest.importorskip("dask", reason="evkat sqm annotate needs the scale extra")
    return pytest.importorskip("pyarrow.parquet")


def _same_as_compare(table, paths):
    got = table.to_pydict()
    for p in paths:
        sel = np.array(got["file"]) == str(p)
        cols = comparison.compare_log(read_log(p))
        assert sel.sum() == len(cols["utc"])
        for k in ("measured_mag", "predicted_mag", "sun_elevation", "moon_elevation",
                  "moon_illuminated", "clear"):
            assert np.allclose(np.array(got[k])[sel], cols[k], rtol=0, atol=1e-9), k
        utc = np.array([np.datetime64(t.replace(tzinfo=None), "ns")
                        for t in np.array(got["utc"], dtype=object)[sel]])
        assert np.array_equal(utc.astype("datetime64[ms]"), cols["utc"].astype("datetime64[ms]"))


def test_annotate_parquet_is_compare_for_every_file(tmp_path, pq):
    out = tmp_path / "a.parquet"
    code = cli.main(["sqm", "annotate", str(NIGHT), str(SHORT), "--out", str(out),
                     "--workers", "2", "--quiet"])
    assert code == 0
    table = pq.read_table(out)
    assert table.column_names == ["file", *comparison.COLUMNS]
    _same_as_compare(table, [NIGHT, SHORT])
    # The file says how it was predicted: the default model, no place or darkness given.
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(out).metadata.items()
            if k.startswith(b"evkat.")}
    assert meta == {"evkat.software": f"evkat {evkat.__version__}", "evkat.model": "measured"}


def test_annotate_parquet_records_the_model_place_and_darkness(tmp_path, pq):
    out = tmp_path / "a.parquet"
    assert cli.main(["sqm", "annotate", str(SHORT), "--out", str(out), "--model", "paper",
                     "--lat", "51.9", "--lon", "-8.5", "--alt", "20", "--sqm", "20.4",
                     "--quiet"]) == 0
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(out).metadata.items()}
    assert (meta["evkat.model"], meta["evkat.latitude"], meta["evkat.longitude"],
            meta["evkat.height_m"], meta["evkat.sqm"]) == ("paper", "51.9", "-8.5", "20", "20.4")


def test_annotate_csv_from_a_folder(tmp_path, pq):
    folder = tmp_path / "logs"
    folder.mkdir()
    for p in (NIGHT, SHORT):
        (folder / p.name).write_bytes(p.read_bytes())
    out = tmp_path / "a.csv"
    assert cli.main(["sqm", "annotate", str(folder), "--out", str(out), "--quiet"]) == 0
    lines = out.read_text().splitlines()
    assert lines[0].replace('"', "").split(",") == ["file", *comparison.COLUMNS]
    assert len(lines) - 1 == len(read_log(NIGHT)) + len(read_log(SHORT))


def test_annotate_reports_bad_rows_and_goes_on(tmp_path, pq, capsys):
    lines = NIGHT.read_text(encoding="latin-1").splitlines(keepends=True)
    end = next(i for i, x in enumerate(lines) if x.startswith("# END OF HEADER"))
    lines[end + 5] = lines[end + 5].replace(";", ";x", 1)      # one bad row
    bad = tmp_path / "bad.dat"
    bad.write_text("".join(lines), encoding="latin-1")
    out = tmp_path / "a.parquet"
    assert cli.main(["sqm", "annotate", str(bad), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"{bad}: 1 bad rows set aside, the first line {end + 6}:" in err
    assert pq.read_table(out).num_rows == len(read_log(NIGHT)) - 1


def test_annotate_on_a_dask_cluster(tmp_path, pq):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "a.parquet"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        code = cli.main(["sqm", "annotate", str(NIGHT), "--out", str(out),
                         "--scheduler", cluster.scheduler_address, "--quiet"])
    assert code == 0
    _same_as_compare(pq.read_table(out), [NIGHT])


def test_annotate_without_the_extra_says_how_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dask", None)
    assert cli.main(["sqm", "annotate", str(NIGHT), "--out", str(tmp_path / "a.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'evkat[scale]'" in err[0]


def test_annotate_the_whole_cork_archive(shared, tmp_path, pq):
    folder = shared / "data" / "sqm" / "cork-2019"
    dats = sorted(folder.glob("*.dat"))
    out = tmp_path / "cork.parquet"
    assert cli.main(["sqm", "annotate", *map(str, dats), "--out", str(out), "--quiet"]) == 0
    table = pq.read_table(out)
    assert table.num_rows == sum(len(read_log(p)) for p in dats)
    _same_as_compare(table, dats[::10])


# --- the zenith's sky tabulated for many moments (annotate's batches) ---------------------------

@pytest.mark.parametrize("model", ["paper", "measured"])
@pytest.mark.parametrize("altitude_km", [0.08, 2.4])
def test_tabulated_zenith_sky_is_the_direct_sky_at_random_moments(model, altitude_km):
    """zenith_sky's tables (with their self-check) against night_sky moment by moment, over
    every zenith angle of the Sun and the Moon, any azimuth, phase and seasonal ozone."""
    from evkat.night.prediction import TABLE_MIN_MOMENTS, zenith_sky
    from evkat.sky import luminance_to_mag
    from evkat.sky.glow import night_sky

    rng = np.random.default_rng(12)
    n = TABLE_MIN_MOMENTS
    zs, zm = rng.uniform(0.0, 180.0, n), rng.uniform(0.0, 180.0, n)
    azs, azm = rng.uniform(0.0, 360.0, n), rng.uniform(-180.0, 180.0, n)
    V, oz = rng.uniform(-12.9, -4.0, n), rng.uniform(240.0, 460.0, n)
    air = dict(model=model, altitude_km=altitude_km, sqm=21.0)
    want = night_sky(0.0, 0.0, zs, azs, zm, azm, V, ozone_du=oz, **air)
    got = zenith_sky(zs, azs, zm, azm, V, ozone_du=oz, **air)
    floor = want.natural + want.artificial
    for k in ("sun", "moon"):
        assert np.max(np.abs(getattr(got, k) - getattr(want, k)) / (getattr(want, k) + floor)) < 1e-3
    for k in ("natural", "artificial"):
        np.testing.assert_allclose(getattr(got, k), getattr(want, k), rtol=1e-12)
    assert np.max(np.abs(luminance_to_mag(got.total) - luminance_to_mag(want.total))) < 0.001


def test_a_big_batch_predicts_within_a_thousandth_of_a_magnitude_of_moment_by_moment(monkeypatch):
    """zenith_prediction on 51 740 moments (tabulated sky) against the same moments below the
    tables' threshold (night_sky at each), the Cork nights moved on by a lunation at a time;
    and a moment's value does not depend on the others in the batch."""
    from evkat.night import prediction

    one = np.concatenate([read_log(NIGHT).utc, read_log(SHORT).utc])
    t = (one[None, :] + np.arange(-260, 0)[:, None] * np.timedelta64(29 * 86400, "s")).ravel()
    assert t.size >= prediction.TABLE_MIN_MOMENTS
    for model in ("paper", "measured"):
        kw = dict(sqm=21.5, fov_deg=20.0, model=model)
        tab = zenith_prediction(t, *CORK, **kw)
        part = zenith_prediction(t[: prediction.TABLE_MIN_MOMENTS], *CORK, **kw)
        np.testing.assert_allclose(part.mag, tab.mag[: prediction.TABLE_MIN_MOMENTS], rtol=1e-12)
        monkeypatch.setattr(prediction, "TABLE_MIN_MOMENTS", 10 ** 9)
        direct = zenith_prediction(t, *CORK, **kw)
        monkeypatch.undo()
        assert np.max(np.abs(tab.mag - direct.mag)) < 0.001
        np.testing.assert_array_equal(tab.sun_elevation, direct.sun_elevation)
