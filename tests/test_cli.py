"""The command-line dispatcher: every listed command is there, and errors are one line."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

from evkat import cli


def run(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "evkat", *args], capture_output=True, text=True,
                          env=env, timeout=120)


def test_every_command_is_registered():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(cli.COMMANDS)


def test_the_evkat_command_freezes_its_objects_before_exiting(monkeypatch):
    """pyproject's ``evkat`` script and ``python -m evkat`` are one function: :func:`cli.main`,
    then ``gc.freeze`` (the interpreter's collections at exit then skip numba's and
    matplotlib's objects: 0.1-0.2 s of a later run). ``main`` itself does not freeze: a
    caller in the same process goes on."""
    import gc
    import tomllib

    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"evkat": "evkat.cli:console"}
    assert "console()" in (REPO / "evkat" / "__main__.py").read_text()
    calls = []
    monkeypatch.setattr(cli, "main", lambda: calls.append("main") or 3)
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    assert cli.console() == 3 and calls == ["main", "freeze"]


def test_unknown_command_is_a_one_line_error():
    r = run("no-such-command")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "invalid choice" in r.stderr


def test_a_closed_pipe_ends_quietly():
    """``evkat tonight | head -1``: the reader closes the pipe before the table is written.
    The read end is closed before the program writes anything, so the write always fails."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    read, write = os.pipe()
    p = subprocess.Popen([sys.executable, "-m", "evkat", "tonight", "--site", "greenwich",
                          "--date", "2026-12-14", "--no-report"], stdout=write,
                         stderr=subprocess.PIPE, text=True, env=env)
    os.close(write)
    os.close(read)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 141 and "Traceback" not in err and "Exception" not in err, err


_RENDER = ("render", "--sun-elevation", "10", "-o", "x.png")


@pytest.mark.parametrize("argv, words", [
    # The web API's limits, from the one table (evkat.limits), on the command line too.
    (_RENDER + ("--turbidity", "1e308"), "--turbidity: 1e308 is out of range; allowed: a number from 1 to 64"),
    (_RENDER + ("--ozone", "1e308"), "--ozone: 1e308 is out of range; allowed: a number from 0 to 1000 DU"),
    (_RENDER + ("--vivid", "-1"), "--vivid: -1 is out of range; allowed: a number from 0 to 5"),
    (_RENDER + ("--zoom", "1e308"), "--zoom: 1e308 is out of range; allowed: a number from 1 to 32"),
    (_RENDER + ("--brightness", "1e308"), "--brightness: 1e308 is out of range"),
    (_RENDER + ("--sun-azimuth", "1e308"), "--sun-azimuth: 1e308 is out of range"),
    (_RENDER + ("--albedo", "0.01"), "--albedo 0.01 is out of range; allowed: a number from 0.05 to 1"),
    (("render", "--sun-elevation", "-95", "-o", "x.png"), "--sun-elevation: -95 is out of range"),
    # Negative values after a space: the range message, not "expected one argument".
    (("sun", "--lat", "0", "--lon", "-inf"), "--lon: -inf is out of range"),
    (("sun", "--lat", "-1e3", "--lon", "0"), "--lat: -1e3 is out of range"),
    (("sun", "--lat", "-nan", "--lon", "0"), "--lat: -nan is out of range"),
    # One date rule, named after the ephemeris, the web's too.
    (("tonight", "--date", "2100-01-01", "--no-report"),
     "--date 2100-01-01 is outside the supported years: allowed 1900-01-01 … 2099-12-31 "
     "(the span of ERFA's Earth ephemeris)"),
    (("sun", "--time", "1899-12-31T23:00"), "--time 1899-12-31 is outside the supported years"),
    # A local time that never existed (the clocks went from 01:00 GMT to 02:00 BST).
    (("sun", "--site", "greenwich", "--time", "2026-03-29T01:30"),
     "--time 2026-03-29T01:30 does not exist in Europe/London: the clocks go from 01:00 GMT to "
     "02:00 BST on 2026-03-29"),
    (("render", "--site", "greenwich", "--time", "2026-03-29T01:59", "-o", "x.png"),
     "--time 2026-03-29T01:59 does not exist"),
])
def test_bad_input_is_one_line_naming_the_flag(evkat, argv, words):
    status, out, err = evkat(*argv)
    assert status == 2 and words in err, err
    assert err.count("\n") == 1 and out == ""


def test_negative_values_still_parse(evkat):
    status, out, _ = evkat("sun", "--json", "--lat", "-30", "--lon", "-70.5e0", "--time",
                           "2026-06-21T12:00Z")
    got = json.loads(out)
    assert status == 0 and (got["site"]["latitude"], got["site"]["longitude"]) == (-30.0, -70.5)


def test_a_repeated_local_time_says_which_it_took(evkat):
    status, out, err = evkat("sun", "--json", "--site", "greenwich", "--time", "2026-10-25T01:30")
    assert status == 0 and json.loads(out)["time"] == "2026-10-25T01:30:00+01:00"
    assert err == ("evkat sun: warning: --time 2026-10-25T01:30 happens twice in Europe/London: "
                   "taken as the first, 2026-10-25T01:30+01:00 (BST); for the second give "
                   "2026-10-25T01:30+00:00\n")
    status, out, err = evkat("sun", "--json", "--site", "greenwich", "--time", "2026-10-25T01:30+00:00")
    assert status == 0 and json.loads(out)["time_utc"] == "2026-10-25T01:30:00Z" and err == ""


def test_the_last_supported_night_computes(evkat):
    # Its morning is in 2100: the ephemeris reaches two days past its span for that.
    status, out, err = evkat("tonight", "--json", "--no-report", "--site", "greenwich",
                             "--date", "2099-12-31")
    assert status == 0, err
    assert json.loads(out)["sunrise"].startswith("2100-01-01T")


def test_library_errors_name_parameters_and_the_cli_maps_them(evkat):
    from evkat.commands.common import cli_message
    from evkat.errors import EvkatError

    parser = cli.build_parser()
    args = parser.parse_args(["timelapse", "-o", "x.gif", "--from", "sunset", "--turbidity", "3",
                              "--ozone", "300"])
    for parameter, flag in (("start", "--from"), ("step", "--step"), ("path", "-o"),
                            ("turbidity", "--turbidity"), ("ozone_du", "--ozone")):
        exc = EvkatError(f"{parameter} 'x' is wrong; allowed: y", parameter=parameter)
        assert cli_message(exc, args) == f"{flag} 'x' is wrong; allowed: y"
    # A parameter the user did not give (a latitude from --gps, a config file) stays named.
    exc = EvkatError("latitude 91 is out of range", parameter="latitude")
    assert cli_message(exc, args) == "latitude 91 is out of range"


def test_the_limits_table_stays_inside_the_models_own_ranges():
    # evkat/limits.py sits below the sky model, so it cannot import these: keep them in step.
    from evkat import sky
    from evkat.limits import LIMITS

    assert LIMITS["altitude_km"].high == sky.MAX_ALTITUDE_KM
    assert LIMITS["visibility_km"].high <= sky.MAX_RANGE_KM
    assert min(sky.ALBEDOS.values()) >= LIMITS["albedo"].low
    for name in ("turbidity", "ozone_du", "altitude_km"):  # the ends give a finite sky
        for end in (LIMITS[name].low, LIMITS[name].high):
            kw = {name: end}
            assert np.isfinite(sky.indicatrix(60.0, 45.0, 30.0, **kw)).all(), kw
