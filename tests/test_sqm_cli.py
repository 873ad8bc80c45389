"""``evkat sqm`` against the fake meter: readings printed and logged, the Sun's elevation
beside them checked with PyEphem, Ctrl-C without losing a row, a restart continuing the log,
and one-line errors with exit status 2."""

from __future__ import annotations

import datetime as dt
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evkat import cli
from evkat.commands.sqm import PREDICTION, predicted_zenith_mag
from evkat.devices.sqm import read_log
from test_sqm_meter import RX, FakeMeter, PtyMeter

REPO = Path(__file__).resolve().parent.parent
PLACE = ["--lat", "52.2533", "--lon", "-8.3605", "--alt", "80", "--tz", "Europe/Dublin"]


@pytest.fixture
def meter():
    pty = PtyMeter(FakeMeter())
    yield pty
    pty.close()


def test_live_readings_logged_and_printed(meter, tmp_path, capsys):
    log_path = tmp_path / "night.dat"
    code = cli.main(["sqm", "--port", meter.path, "--every", "0.1s", "--count", "3",
                     "--log", str(log_path), *PLACE])
    out, err = capsys.readouterr()
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith(f"SQM-LU serial 4475 (firmware 4-6-61) on {meter.path}")
    assert lines[1] == f"predicted: {PREDICTION}, measured model"  # the predictions' default
    rows = lines[2:]
    assert len(rows) == 3 and "3 readings" in err and "3 rows written" in err
    log = read_log(log_path)
    assert len(log) == 3 and log.variant == "ida"
    assert log.meta.serial_number == "4475" and log.meta.firmware == "4-6-61"
    assert log.meta.ix == "i,00000004,00000006,00000061,00004475"
    assert log.meta.timezone == "Europe/Dublin" and log.meta.latitude == 52.2533
    from evkat.devices.sqm import parse_reading
    expected = [parse_reading(r) for r in RX[:4]]       # rx of the header, then 3 readings
    assert log.meta.rx == RX[0]
    assert np.array_equal(log.msas, [r.mag for r in expected[:3]])
    assert np.array_equal(log.frequency, [r.frequency_hz for r in expected[:3]])
    for row, utc, r in zip(rows, log.utc, expected):
        stamp, mag = row.split()[0], float(row.split()[1])
        assert np.datetime64(stamp.rstrip("Z")) == utc and mag == r.mag


def test_json_and_the_suns_elevation_against_pyephem(meter, capsys):
    ephem = pytest.importorskip("ephem")
    code = cli.main(["sqm", "--port", meter.path, "--every", "0.1s", "--count", "2",
                     "--json", *PLACE])
    out, _ = capsys.readouterr()
    assert code == 0
    for line in out.splitlines():
        row = json.loads(line)
        assert row["prediction"] == "night-sky" and row["model"] == "measured"
        obs = ephem.Observer()
        obs.lat, obs.lon, obs.elevation = "52.2533", "-8.3605", 80
        obs.pressure = 0                      # geometric elevation, as the model takes
        obs.date = dt.datetime.fromisoformat(row["utc"].rstrip("Z"))
        sun = ephem.Sun(obs)
        assert row["sun_elevation_deg"] == pytest.approx(np.degrees(sun.alt), abs=0.02)
        assert row["mag_arcsec2"] in [float(r.split("m,")[0][2:]) for r in RX]


def test_prediction_follows_the_sun():
    """Darker as the Sun sinks, near the paper's measured Table 1 (Sun zenith 96° → 13,
    102° → 20 mag/arcsec²; 1-minute samples put the zenith within 0.15° of those), flat
    once the Sun is 20° down on a night the Moon is down (2019-05-04, new Moon)."""
    from evkat.sky.measurements import TABLE1
    # 2019-05-04, Cork: evening twilight spans these UTC times; the new Moon is down.
    t = np.datetime64("2019-05-04T19:30") + np.arange(0, 300) * np.timedelta64(1, "m")
    mag, sun = predicted_zenith_mag(t, 52.2533, -8.3605, 80.0)
    assert np.all(np.diff(mag[sun > -18]) > 0)      # darker as the Sun sinks
    assert np.ptp(mag[sun < -20]) < 0.05            # the floor
    table = dict(TABLE1)
    for zenith in (96.0, 102.0):
        i = np.argmin(abs((90 - sun) - zenith))
        assert mag[i] == pytest.approx(table[zenith], abs=1.0)


def run_cli(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "evkat", "sqm", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, **kw)


def test_ctrl_c_keeps_every_row_and_a_restart_continues(meter, tmp_path):
    log_path = tmp_path / "live.dat"
    proc = run_cli(["--port", meter.path, "--every", "0.2s", "--log", str(log_path), *PLACE])
    printed = []
    for line in proc.stdout:
        if line[:2] == "20":
            printed.append(line)
        if len(printed) == 4:
            break
    proc.send_signal(signal.SIGINT)
    rest, err = proc.communicate(timeout=30)
    printed += [line for line in rest.splitlines(keepends=True) if line[:2] == "20"]
    assert proc.returncode == 0, err
    log = read_log(log_path)
    assert len(log) == len(printed) >= 4            # every printed reading is on disk
    assert f"{len(printed)} rows written" in err
    # Restart: the log carries on after its last row, header unchanged.
    header = log.meta.lines
    again = run_cli(["--port", meter.path, "--every", "0.1s", "--count", "2",
                     "--log", str(log_path), *PLACE])
    _, err2 = again.communicate(timeout=60)
    assert again.returncode == 0, err2
    log2 = read_log(log_path)
    assert len(log2) == len(printed) + 2 and log2.meta.lines == header
    assert np.all(np.diff(log2.utc) > np.timedelta64(0, "ns"))


@pytest.mark.parametrize("args, message", [
    (["--port", "/nonexistent/ttyUSB9", "--count", "1"], "SQM port /nonexistent/ttyUSB9 does "
                                                         "not exist"),
    (["--port", "/dev/null", "--every", "soon"], "--every must be a positive duration"),
    (["--port", "/dev/null", "--count", "0"], "--count must be a positive"),
])
def test_errors_are_one_line_with_status_2(capsys, args, message):
    code = cli.main(["sqm", *args, *PLACE])
    _, err = capsys.readouterr()
    assert code == 2 and message in err and err.count("\n") == 1, err


def test_a_silent_port_is_an_error(capsys):
    pty = PtyMeter(FakeMeter(mode="silent"))
    try:
        code = cli.main(["sqm", "--port", pty.path, "--timeout", "0.3s", "--count", "1",
                         *PLACE])
    finally:
        pty.close()
    _, err = capsys.readouterr()
    assert code == 2 and "no answer to 'ix'" in err and err.count("\n") == 1


def test_unplugged_meter_is_waited_for_and_the_log_goes_on(tmp_path, capsys):
    """The meter's by-id link vanishes mid-run and comes back on a new pty: the command says
    so on stderr, misses no more than the readings due while it was gone, and logs on."""
    import threading
    import time

    link = tmp_path / "sqm0"
    first = PtyMeter(FakeMeter())
    os.symlink(first.path, link)
    second = None
    log_path = tmp_path / "live.dat"

    def unplug_and_replug():
        nonlocal second
        end = time.monotonic() + 30
        while (not log_path.exists() or len(read_log(log_path)) < 2) and \
                time.monotonic() < end:
            time.sleep(0.05)
        os.remove(link)
        first.close()
        time.sleep(1.0)
        second = PtyMeter(FakeMeter())
        os.symlink(second.path, link)

    thread = threading.Thread(target=unplug_and_replug, daemon=True)
    thread.start()
    try:
        code = cli.main(["sqm", "--port", str(link), "--every", "0.3s", "--count", "6",
                         "--timeout", "0.5s", "--log", str(log_path), *PLACE])
    finally:
        thread.join(10)
        if second:
            second.close()
    _, err = capsys.readouterr()
    assert code == 0, err
    assert f"the meter on {link} is gone: reconnecting" in err and "the meter is back" in err
    log = read_log(log_path)
    assert len(log) == 6 and np.all(np.diff(log.utc) > np.timedelta64(0, "ns"))
