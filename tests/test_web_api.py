"""The web API of ``evkat serve``: each endpoint with good and bad parameters, static files,
path traversal, 200 concurrent requests, and the command line.

The server runs in a thread on an ephemeral port of 127.0.0.1 for the whole module.
"""

import contextlib
import http.client
import io
import json
import os
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from conftest import REPO
from PIL import Image

from evkat import sky
from evkat.errors import EvkatError
from evkat.web.server import running


@pytest.fixture(scope="module")
def server():
    with running() as srv:
        yield srv


def get(server, path, method="GET"):
    """(status, headers, body bytes) of one request on a fresh connection."""
    host, port = server.server_address[:2]
    conn = http.client.HTTPConnection(host, port, timeout=60)
    try:
        conn.request(method, path)
        r = conn.getresponse()
        return r.status, dict(r.getheaders()), r.read()
    finally:
        conn.close()


def get_json(server, path):
    status, headers, body = get(server, path)
    assert headers["Content-Type"] == "application/json"
    return status, json.loads(body)


def png(body):
    assert body[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(body)).convert("RGB"))


# --------------------------------------------------------------------------------------------
# Static files


@pytest.mark.parametrize("path, ctype", [("/", "text/html"), ("/index.html", "text/html"),
                                         ("/app.js", "text/javascript"), ("/style.css", "text/css")])
def test_static_files_are_served(server, path, ctype):
    status, headers, body = get(server, path)
    assert status == 200 and headers["Content-Type"].startswith(ctype) and len(body) > 500


def test_page_loads_nothing_from_elsewhere(server):
    """Works offline: every script, style and request is the server's own (CSP says so too)."""
    status, headers, html = get(server, "/")
    csp = headers["Content-Security-Policy"]
    assert "default-src 'self'" in csp and "script-src 'self'" in csp
    text = html.decode()
    for attr in ("src=", "href="):
        for part in text.split(attr)[1:]:
            url = part[1:].split(part[0])[0]
            assert "//" not in url, f"the page refers to {url}"
    for name in ("app.js", "style.css"):
        assert "http://" not in get(server, f"/{name}")[2].decode()
        assert "https://" not in get(server, f"/{name}")[2].decode()


@pytest.mark.parametrize("path", [
    "/../pyproject.toml", "/static/../server.py", "/%2e%2e/%2e%2e/pyproject.toml", "/server.py",
    "/api.py", "/..%2fapi.py", "//etc/passwd", "/app.js/../api.py", "/static/app.js",
    "/index.html/", "/APP.JS", "/app.js%00",
])
def test_no_path_reaches_other_files(server, path):
    status, headers, body = get(server, path)
    assert status == 404
    assert headers["Content-Type"] == "application/json"
    assert b"import" not in body and b"root:" not in body


def test_unknown_endpoint_and_method(server):
    status, body = get_json(server, "/api/nothing")
    assert status == 404 and "no such" in body["error"]
    status, headers, body = get(server, "/api/render.png", method="POST")
    assert status == 405 and headers["Allow"] == "GET, HEAD"
    assert "not allowed" in json.loads(body)["error"]


def test_head_sends_headers_only(server):
    status, headers, body = get(server, "/app.js", method="HEAD")
    assert status == 200 and body == b"" and int(headers["Content-Length"]) > 500


# --------------------------------------------------------------------------------------------
# /api/render.png


def test_render_panorama_default_size(server):
    status, headers, body = get(server, "/api/render.png?sun_elevation=10&sun_azimuth=120")
    assert status == 200 and headers["Content-Type"] == "image/png"
    assert headers["Cache-Control"] == "no-store"
    image = png(body)
    assert image.shape == (200, 800, 3)
    assert image.std() > 5  # a sky, not a flat fill


def test_render_fisheye_and_sizes(server):
    image = png(get(server, "/api/render.png?view=fisheye&size=256&sun_elevation=30")[2])
    assert image.shape == (256, 256, 3)
    assert (image[0, 0] == 0).all()  # the corner is outside the sky circle
    image = png(get(server, "/api/render.png?width=321&height=77")[2])
    assert image.shape == (77, 321, 3)


def test_render_follows_the_parameters(server):
    """Every sky and view parameter changes the picture (each against the same base)."""
    # The paper's model as the base: Mars takes no other (the measured mode is the Earth's).
    base = {"width": "200", "height": "50", "sun_elevation": "5", "sun_azimuth": "90",
            "center_azimuth": "0", "model": "paper"}

    def image(**change):
        query = "&".join(f"{k}={v}" for k, v in {**base, **change}.items())
        return png(get(server, f"/api/render.png?{query}")[2]).astype(int)

    ref = image()
    for name, value in [("sun_elevation", 40), ("sun_azimuth", -90), ("turbidity", 8),
                        ("atmosphere", "mars"), ("albedo", 0.6), ("ozone_du", 600),
                        ("altitude_km", 15), ("tone", "linear"), ("brightness", 900),
                        ("vividness", 1.5), ("zoom", 4), ("center_azimuth", 270),
                        ("model", "measured")]:
        other = image(**{name: value})
        assert np.abs(other - ref).mean() > 0.5, f"{name}={value} did not change the image"


def test_mars_sky_is_not_blue(server):
    """Section 5: without the Rayleigh indicatrix the Martian day sky is butterscotch, not blue
    (the paper's model: the measured mode's corrections are the Earth's, refused on Mars)."""
    earth = png(get(server, "/api/render.png?sun_elevation=40&width=200&height=50&model=paper")[2])
    mars = png(get(server, "/api/render.png?sun_elevation=40&width=200&height=50&atmosphere=mars"
                           "&model=paper")[2])
    top = (slice(0, 10), slice(None))
    assert earth[top][..., 2].mean() > earth[top][..., 0].mean()
    assert mars[top][..., 0].mean() > mars[top][..., 2].mean()


BAD_RENDER = [
    ("sun_elevation=100", "sun_elevation"), ("sun_elevation=abc", "sun_elevation"),
    ("sun_elevation=nan", "sun_elevation"), ("sun_elevation=", "sun_elevation"),
    ("sun_azimuth=inf", "sun_azimuth"), ("altitude_km=-1", "altitude_km"),
    ("altitude_km=101", "altitude_km"), ("turbidity=0.5", "turbidity"),
    ("atmosphere=venus", "atmosphere"), ("albedo=0", "albedo"), ("albedo=1.2", "albedo"),
    ("ozone_du=-5", "ozone_du"), ("view=cylinder", "view"), ("tone=aces", "tone"),
    ("brightness=0", "brightness"), ("vividness=-1", "vividness"), ("zoom=0.5", "zoom"),
    ("center_azimuth=1e9", "center_azimuth"), ("width=5000", "width"), ("width=12.5", "width"),
    ("height=0", "height"), ("height=3000", "height"), ("size=4096", "size"),
    ("colour=red", "colour"), ("turbidity=3&turbidity=4", "turbidity"),
    ("model=bogus", "model"), ("model=", "model"),
    ("atmosphere=mars&model=measured", "model"),  # the measured mode is the Earth's
]


def test_mars_takes_the_papers_model_when_none_is_asked(server):
    status, _, body = get(server, "/api/render.png?atmosphere=mars&width=64&height=16")
    assert status == 200
    assert Image.open(io.BytesIO(body)).text["model"] == "paper"
    status, _, body = get(server, "/api/render.png?width=64&height=16")
    assert status == 200 and Image.open(io.BytesIO(body)).text["model"] == "measured"


@pytest.mark.parametrize("query, name", BAD_RENDER)
def test_render_rejects_bad_parameters(server, query, name):
    status, body = get_json(server, f"/api/render.png?{query}")
    assert status == 400
    assert body["parameter"] == name
    assert body["error"].startswith(name) or repr(name) in body["error"]
    assert "allowed" in body["error"] and "\n" not in body["error"]


# --------------------------------------------------------------------------------------------
# /api/pixel


def test_pixel_top_row_is_near_the_zenith(server):
    status, r = get_json(server, "/api/pixel?sun_elevation=20&sun_azimuth=100&x=400&y=0")
    assert status == 200 and r["sky"] is True
    assert r["elevation"] > 89.0
    assert r["mag_arcsec2"] == pytest.approx(-2.5 * np.log10(r["luminance_cd_m2"] / 108000.0), abs=1e-9)


@pytest.mark.parametrize("model", ["paper", "measured", None])
def test_pixel_reads_the_model_in_its_direction(server, model):
    """The readout is the model's luminance at the direction reported for that pixel (no
    ``model``: the predictions' default)."""
    from evkat.limits import PREDICTION_MODEL

    q = "" if model is None else f"&model={model}"
    status, r = get_json(server, f"/api/pixel?sun_elevation=3&sun_azimuth=250&turbidity=4&x=123&y=150{q}")
    assert status == 200
    expected = sky.luminance(87.0, 90.0 - r["elevation"], r["azimuth"] - 250.0, turbidity=4.0,
                             model=model or PREDICTION_MODEL)
    assert r["luminance_cd_m2"] == pytest.approx(float(expected), rel=1e-9)


def test_pixel_towards_the_sun_is_brighter(server):
    """Panorama centred on the Sun: the centre column near the horizon outshines the edge."""
    q = "/api/pixel?sun_elevation=5&sun_azimuth=180&y=190"
    near = get_json(server, f"{q}&x=400")[1]
    away = get_json(server, f"{q}&x=0")[1]
    assert abs(near["azimuth"] - 180.0) < 1.0 and (away["azimuth"] < 1.0 or away["azimuth"] > 359.0)
    assert near["luminance_cd_m2"] > 3 * away["luminance_cd_m2"]


def test_pixel_outside_the_fisheye_circle(server):
    status, r = get_json(server, "/api/pixel?view=fisheye&size=400&x=1&y=1")
    assert status == 200 and r["sky"] is False
    status, r = get_json(server, "/api/pixel?view=fisheye&size=400&x=200&y=200")
    assert r["sky"] is True and r["elevation"] > 89.0


@pytest.mark.parametrize("query, name", [
    ("x=800&y=0", "x"), ("x=0&y=200", "y"), ("x=-1&y=0", "x"), ("y=0", "x"), ("x=0", "y"),
    ("x=10&y=10&view=fisheye&size=100&width=800&x2=1", "x2"),
])
def test_pixel_rejects_bad_parameters(server, query, name):
    status, body = get_json(server, f"/api/pixel?{query}")
    assert status == 400 and body["parameter"] == name


# --------------------------------------------------------------------------------------------
# /api/sun


def test_sun_matches_pvlib(server):
    """The Sun's airless elevation and azimuth agree with pvlib's SPA to 0.02°."""
    pvlib = pytest.importorskip("pvlib")
    import pandas as pd

    when = "2026-06-21T05:30:00Z"
    status, r = get_json(server, f"/api/sun?lat=41.0082&lon=28.9784&height_m=40&time={when}")
    assert status == 200
    spa = pvlib.solarposition.get_solarposition(pd.DatetimeIndex([when]), 41.0082, 28.9784, 40)
    assert r["elevation"] == pytest.approx(float(spa["elevation"].iloc[0]), abs=0.02)
    assert r["azimuth"] == pytest.approx(float(spa["azimuth"].iloc[0]), abs=0.02)


def test_sun_ecliptic_longitude_and_ozone(server):
    """At the December solstice (2026-12-21 20:50 UTC) Ω = 270°; on the equator the paper's
    ozone estimate is 250 DU whatever the season (sin²(1.3·0) = 0); the measured mode's (the
    default) is the SBUV climatology's for the equator in late December."""
    from evkat.astro.ozone import sbuv_ozone_du

    status, r = get_json(server, "/api/sun?lat=0&lon=0&time=2026-12-21T20:50:00Z&model=paper")
    assert status == 200
    assert r["ecliptic_longitude"] == pytest.approx(270.0, abs=0.05)
    assert r["ozone_du"] == pytest.approx(250.0, abs=1e-6) and r["model"] == "paper"
    assert r["time"] == "2026-12-21T20:50:00Z"
    status, r = get_json(server, "/api/sun?lat=0&lon=0&time=2026-12-21T20:50:00Z")
    assert r["model"] == "measured"
    # Ω = 270° is the December solstice: 11.67 months into the year.
    assert r["ozone_du"] == pytest.approx(float(sbuv_ozone_du(0.0, 11.67)), abs=0.5)


@pytest.mark.parametrize("query, name", [
    ("lon=0&time=2026-01-01T00:00:00Z", "lat"), ("lat=91&lon=0&time=2026-01-01T00:00:00Z", "lat"),
    ("lat=0&lon=400&time=2026-01-01T00:00:00Z", "lon"), ("lat=0&lon=0", "time"),
    ("lat=0&lon=0&time=2026-01-01T00:00:00", "time"), ("lat=0&lon=0&time=yesterday", "time"),
    ("lat=0&lon=0&time=3000-01-01T00:00:00Z", "time"),
    ("lat=0&lon=0&height_m=-1000&time=2026-01-01T00:00:00Z", "height_m"),
])
def test_sun_rejects_bad_parameters(server, query, name):
    status, body = get_json(server, f"/api/sun?{query}")
    assert status == 400 and body["parameter"] == name and "allowed" in body["error"]


# --------------------------------------------------------------------------------------------
# /api/night


def test_night_events_and_curve(server):
    ephem = pytest.importorskip("ephem")
    q = "lat=41.0082&lon=28.9784&height_m=40&tz=Europe/Istanbul&turbidity=3&samples=121"
    # 23:00 UTC is 02:00 in Istanbul: the night that began on the evening of 14 December.
    status, r = get_json(server, f"/api/night?{q}&time=2026-12-14T23:00:00Z")
    assert status == 200
    n = r["night"]
    order = ["sunset", "civil_dusk", "nautical_dusk", "astronomical_dusk", "astronomical_dawn",
             "nautical_dawn", "civil_dawn", "sunrise"]
    times = [datetime.fromisoformat(n[k]) for k in order]
    assert times == sorted(times)
    # The evening of the 14th, local time, and its sunset as PyEphem computes it (2 minutes).
    assert times[0].astimezone(timezone.utc).date().isoformat() == "2026-12-14"
    obs = ephem.Observer()
    obs.lat, obs.lon, obs.elevation = "41.0082", "28.9784", 40
    obs.date = "2026/12/14 12:00"
    obs.pressure = 1010
    setting = obs.next_setting(ephem.Sun()).datetime().replace(tzinfo=timezone.utc)
    assert abs((times[0] - setting).total_seconds()) < 120
    curve = r["curve"]
    assert len(curve["time"]) == 121 and curve["time"][0] == r["start"] and curve["time"][-1] == r["end"]
    # The report's curve: from the whole minute an hour before sunset to an hour after sunrise.
    start, end = datetime.fromisoformat(r["start"]), datetime.fromisoformat(r["end"])
    assert timedelta(0) <= times[0] - timedelta(hours=1) - start < timedelta(minutes=1)
    assert timedelta(0) <= end - (times[-1] + timedelta(hours=1)) < timedelta(minutes=1)
    el = np.array(curve["sun_elevation"])
    mag = np.array(curve["mag_arcsec2"], dtype=float)
    assert 5 < el[0] < 10 and 5 < el[-1] < 10 and el.min() < -18
    # The zenith darkens from sunset to the middle of the night.
    assert mag[el.argmin()] > mag[0] + 5
    L = np.array(curve["luminance_cd_m2"])
    assert np.allclose(mag, -2.5 * np.log10(L / 108000.0), atol=2e-3)


def test_night_daytime_means_the_coming_night(server):
    q = "lat=41.0082&lon=28.9784&tz=Europe/Istanbul&samples=16"
    a = get_json(server, f"/api/night?{q}&time=2026-12-14T10:00:00Z")[1]   # 13:00 local
    b = get_json(server, f"/api/night?{q}&time=2026-12-14T20:00:00Z")[1]   # 23:00 local
    assert a["night"]["sunset"] == b["night"]["sunset"]
    assert datetime.fromisoformat(a["start"]) > datetime(2026, 12, 14, 10, tzinfo=timezone.utc)


def test_night_without_sunset(server):
    """Midsummer north of the Arctic Circle: no sunset, the curve spans the day around midnight."""
    status, r = get_json(server, "/api/night?lat=78.22&lon=15.65&time=2026-06-21T12:00:00Z&samples=49")
    assert status == 200
    assert r["night"]["sunset"] is None
    span = datetime.fromisoformat(r["end"]) - datetime.fromisoformat(r["start"])
    assert span.total_seconds() == pytest.approx(86400, abs=60)  # widened to whole minutes
    assert min(r["curve"]["sun_elevation"]) > 0


def test_night_in_the_polar_night(server):
    """Midwinter at Longyearbyen: the Sun neither sets nor rises; 24 hours, all below -5°."""
    status, r = get_json(server, "/api/night?lat=78.22&lon=15.65&time=2026-12-21T12:00:00Z&samples=49")
    assert status == 200
    assert r["night"]["sunset"] is None and r["night"]["sunrise"] is None
    span = datetime.fromisoformat(r["end"]) - datetime.fromisoformat(r["start"])
    assert span.total_seconds() == pytest.approx(86400, abs=60)  # widened to whole minutes
    assert max(r["curve"]["sun_elevation"]) < -5


@pytest.mark.parametrize("query, name", [
    ("lat=41&lon=29&time=2026-12-14T23:00:00Z&tz=Mars/Olympus", "tz"),
    ("lat=41&lon=29&time=2026-12-14T23:00:00Z&tz=../../etc/passwd", "tz"),
    ("lat=41&lon=29&time=2026-12-14T23:00:00Z&samples=5", "samples"),
    ("lat=41&lon=29&time=2026-12-14T23:00:00Z&turbidity=0", "turbidity"),
    ("lat=41&lon=29", "time"),
    ("lat=41&lon=29&time=2026-12-14T23:00:00Z&model=ks", "model"),
])
def test_night_rejects_bad_parameters(server, query, name):
    status, body = get_json(server, f"/api/night?{query}")
    assert status == 400 and body["parameter"] == name
    assert body["error"].count("\n") == 0 and "allowed" in body["error"]


def test_night_says_its_model_and_paper_is_the_papers(server):
    """/api/night names its model (default the predictions', measured); model=paper is the
    paper's: its curve's sunlight is the Appendix's zenith luminance at the curve's Sun."""
    q = "lat=41.0082&lon=28.9784&height_m=40&tz=Europe/Istanbul&time=2026-12-14T23:00:00Z"
    status, r = get_json(server, f"/api/night?{q}&samples=200")
    assert status == 200 and r["night"]["model"] == "measured"
    status, p = get_json(server, f"/api/night?{q}&samples=200&model=paper")
    assert status == 200 and p["night"]["model"] == "paper"
    el = np.array(p["curve"]["sun_elevation"])
    air = p["night"]["atmosphere"]
    paper = sky.zenith_luminance(90.0 - el, altitude_km=air["altitude_km"],
                                 turbidity=air["turbidity"], ozone_du=air["ozone_du"])
    day = el > 0.0
    # Less W3's 1e-5 nightglow constant, which the natural glow replaces (a few 1e-4 by day).
    np.testing.assert_allclose(np.array(p["curve"]["components_cd_m2"]["sun"])[day], paper[day],
                               rtol=2e-3)
    assert r["curve"]["mag_arcsec2"] != p["curve"]["mag_arcsec2"]


def test_render_png_records_its_model(server):
    for q, model in (("", "measured"), ("&model=paper", "paper")):
        status, headers, body = get(server, f"/api/render.png?sun_elevation=10&width=64&height=16{q}")
        assert status == 200
        with Image.open(io.BytesIO(body)) as im:
            assert im.text["model"] == model


# --------------------------------------------------------------------------------------------
# /api/sites, /api/config, /api/gps


def test_sites_and_config(server):
    from evkat.astro.sites import builtin_sites, default_site

    status, r = get_json(server, "/api/sites")
    assert status == 200
    assert [s["key"] for s in r["sites"]] == [b.key for b in builtin_sites()]
    assert r["default"]["name"] == default_site().name
    for s in r["sites"]:
        assert -90 <= s["latitude"] <= 90 and -180 <= s["longitude"] <= 180 and s["tz"]
    status, c = get_json(server, "/api/config")
    assert status == 200 and c["gps"] is False and c["model"] == "measured"
    assert c["brightness"]["reinhard"] > 0
    assert get_json(server, "/api/sites?x=1")[0] == 400


def test_gps_absent(server):
    status, r = get_json(server, "/api/gps")
    assert status == 404 and "--gps" in r["error"]


# --------------------------------------------------------------------------------------------
# Load


def test_200_concurrent_requests_all_succeed(server):
    paths = ["/api/render.png?sun_elevation={i}&width=800&height=200",
             "/api/pixel?sun_elevation=10&x={i}&y=100", "/api/render.png?view=fisheye&sun_elevation={i}",
             "/", "/app.js", "/api/sites", "/api/sun?lat=40&lon=30&time=2026-12-14T12:00:00Z"]
    start = threading.Barrier(200, timeout=60)

    def one(i):
        path = paths[i % len(paths)].format(i=i % 90)
        start.wait()
        return get(server, path)[0]

    with ThreadPoolExecutor(max_workers=200) as pool:
        statuses = list(pool.map(one, range(200)))
    assert statuses == [200] * 200


# --------------------------------------------------------------------------------------------
# The command line


def _serve(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "evkat", "serve", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.parametrize("flags, model", [((), "measured"), (("--model", "paper"), "paper")])
def test_cli_serves_and_prints_its_address(flags, model):
    """... and gives the page its first sky model (--model, default the predictions')."""
    proc = _serve("--port", "0", *flags)
    try:
        line = proc.stdout.readline()
        assert line.startswith("evkat serve: open http://127.0.0.1:")
        port = int(line.split("127.0.0.1:")[1].split("/")[0])
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        conn.request("GET", "/api/config")
        r = conn.getresponse()
        assert r.status == 200 and json.loads(r.read())["model"] == model
        conn.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_cli_bad_model_is_a_one_line_error():
    proc = _serve("--port", "0", "--model", "bogus")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.strip().count("\n") == 0 and "--model: invalid choice: 'bogus'" in err


def test_cli_bad_port_is_a_one_line_error(server):
    for args in (["--port", "70000"], ["--port", str(server.server_address[1])]):
        proc = _serve(*args)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, err
        assert err.strip().count("\n") == 0 and "port" in err


@contextlib.contextmanager
def nmea_receiver(log: bytes):
    """A GPS receiver on ``socket://127.0.0.1:PORT`` (yielded) that keeps sending ``log``."""
    listener = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def serve(conn):
        # Again and again, as a receiver talks: pyserial drops what arrived before it opened.
        with conn:
            try:
                while not stop.is_set():
                    conn.sendall(log)
                    stop.wait(0.5)
            except OSError:
                pass

    def feed():  # every connection the reader opens gets the log
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except OSError:
                return
            threading.Thread(target=serve, args=(conn,), daemon=True).start()

    threading.Thread(target=feed, daemon=True).start()
    try:
        yield f"socket://127.0.0.1:{listener.getsockname()[1]}"
    finally:
        stop.set()
        listener.close()


def gpsd_fixes(nmea, name):
    """The TPV reports (with a position) gpsd's regression output gives for capture ``name``."""
    chk = (nmea / f"{name}.chk").read_text().splitlines()
    return [json.loads(line) for line in chk if '"TPV"' in line and '"lat"' in line]


def test_gps_fix_from_a_real_capture(nmea):
    """The server's GPS, fed a real receiver log over a socket, reports a fix gpsd reports."""
    from evkat.web.gps import GpsWatcher

    tpv = gpsd_fixes(nmea, "bu353s4.log")
    with nmea_receiver((nmea / "bu353s4.log").read_bytes()) as port:
        watcher = GpsWatcher(port, baud=4800, timeout=20, interval=60).start()
        try:
            with running(gps=watcher) as srv:
                assert get_json(srv, "/api/config")[1]["gps"] is True
                deadline = time.monotonic() + 30
                while True:
                    status, r = get_json(srv, "/api/gps")
                    if status == 200 or time.monotonic() > deadline:
                        break
                    assert status == 503 and r["error"]
                    time.sleep(0.2)
        finally:
            watcher.stop()
    assert status == 200, r
    fix = r["fix"]
    # One of the fixes gpsd reports for this log (the reader may join it mid-way).
    assert any(abs(fix["latitude"] - t["lat"]) < 1e-8 and abs(fix["longitude"] - t["lon"]) < 1e-8
               and abs(fix["altitude_msl"] - t["altMSL"]) < 1e-6 for t in tpv), fix
    # (The time is not compared: a live reader moves a 2014 date by the GPS week rollover.)
    assert fix["time"] is not None


def test_pixel_in_a_zoomed_panorama(server):
    """Zoom 4 around azimuth 90°: the centre column looks east, the top row no longer at the
    zenith, the bottom row at the horizon."""
    q = "/api/pixel?zoom=4&center_azimuth=90&width=800&height=200&x=400"
    top = get_json(server, f"{q}&y=0")[1]
    bottom = get_json(server, f"{q}&y=199")[1]
    assert abs(top["azimuth"] - 90.0) < 0.5
    assert 20.0 < top["elevation"] < 25.0  # a quarter of the 90° field
    assert abs(bottom["elevation"]) < 0.5


def test_cli_site_is_the_pages_first_place():
    """`evkat serve --site KEY` makes that site the page's first place (/api/sites default)."""
    from evkat.astro.sites import builtin_sites

    last = builtin_sites()[-1]
    proc = _serve("--port", "0", "--site", last.key)
    try:
        line = proc.stdout.readline()
        port = int(line.split("127.0.0.1:")[1].split("/")[0])
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        conn.request("GET", "/api/sites")
        default = json.loads(conn.getresponse().read())["default"]
        conn.close()
        assert default["name"] == last.site.name and default["latitude"] == last.site.latitude
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    proc = _serve("--port", "0", "--site", "no-such-place-at-all")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.strip().count("\n") == 0 and "site" in err


def test_azimuth_range_header_matches_the_readout(server):
    """The panorama's X-Evkat-Azimuth-Range is the readout's azimuth of its edge columns."""
    q = "sun_elevation=10&sun_azimuth=200&zoom=3&width=600&height=100"
    status, headers, _ = get(server, f"/api/render.png?{q}")
    left, right = map(float, headers["X-Evkat-Azimuth-Range"].split())
    assert get_json(server, f"/api/pixel?{q}&x=0&y=50")[1]["azimuth"] == pytest.approx(left, abs=1e-5)
    assert get_json(server, f"/api/pixel?{q}&x=599&y=50")[1]["azimuth"] == pytest.approx(right, abs=1e-5)
    assert (right - left) % 360 == pytest.approx(120.0 * 599 / 600, abs=1e-6)  # 360°/zoom
    assert "X-Evkat-Azimuth-Range" not in get(server, "/api/render.png?view=fisheye")[1]


# --------------------------------------------------------------------------------------------
# One set of limits and one time parser for the web and the command line


def test_the_supported_years_are_the_command_lines(server):
    # The first and last supported instants work (the last night's morning is computed), the
    # next day is refused with the command line's message, naming the ephemeris.
    for when in ("2099-12-31T23:00:00Z", "1900-01-01T00:00:00Z"):
        status, r = get_json(server, f"/api/sun?lat=0&lon=0&time={when}")
        assert status == 200, r
    status, r = get_json(server, "/api/night?lat=51.48&lon=0&time=2099-12-31T23:00:00Z&samples=16")
    assert status == 200 and r["night"]["sunrise"].startswith("2100-01-01"), r
    status, r = get_json(server, "/api/sun?lat=0&lon=0&time=2100-01-01T00:00:00Z")
    assert status == 400 and r["parameter"] == "time"
    assert r["error"] == ("time 2100-01-01 is outside the supported years: allowed 1900-01-01 … "
                          "2099-12-31 (the span of ERFA's Earth ephemeris)")


def test_web_limits_are_the_shared_table(server):
    from evkat.limits import LIMITS
    from evkat.web.api import RENDER_PARAMETERS, SUN_PARAMETERS

    for spec, names in ((RENDER_PARAMETERS, ("turbidity", "ozone_du", "zoom", "brightness",
                                              "vividness", "sun_azimuth", "altitude_km")),
                        (SUN_PARAMETERS, ("lat", "lon", "height_m"))):
        for name in names:
            key = {"lat": "latitude", "lon": "longitude"}.get(name, name)
            assert (spec[name].low, spec[name].high) == (LIMITS[key].low, LIMITS[key].high)
    status, r = get_json(server, "/api/render.png?turbidity=1e308")
    assert status == 400 and r["error"].endswith("allowed: " + LIMITS["turbidity"].allowed())


def test_gps_sentences_with_nan_fields_do_not_break_the_answer():
    """A receiver (or a hostile stream) sending nan/inf altitude and HDOP: those sentences are
    NMEAErrors, the rest still gives the fix, and /api/gps answers JSON (it was a 500)."""
    from functools import reduce
    from operator import xor

    from evkat.web.gps import GpsWatcher

    def synth(body):  # SYNTHETIC: the NMEA 0183 standard's example GGA/RMC, fields spoiled
        return f"${body}*{reduce(xor, body.encode(), 0):02X}\r\n".encode()

    epoch = (synth("GPGGA,123519,4807.038,N,01131.000,E,1,08,inf,nan,M,1e300,M,,")
             + synth("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230326,003.1,W"))
    with nmea_receiver(epoch * 200) as port:
        watcher = GpsWatcher(port, baud=4800, timeout=20, interval=60).start()
        try:
            with running(gps=watcher) as srv:
                deadline = time.monotonic() + 30
                while True:
                    status, r = get_json(srv, "/api/gps")
                    if status == 200 or time.monotonic() > deadline:
                        break
                    assert status == 503, r
                    time.sleep(0.2)
        finally:
            watcher.stop()
    assert status == 200, r
    assert r["fix"]["latitude"] == pytest.approx(48.1173)
    assert r["fix"]["altitude_msl"] is None and r["fix"]["hdop"] is None


def test_the_gps_watcher_keeps_the_latest_fix_or_error_as_one_line():
    """A receiver that fails (unplugged, then a message-less error) and then answers: the
    state says each error's first line (or its type), then the fix with the error cleared;
    every poll stamps "checked"; stop() ends the thread. Each poll waits at a gate the test
    opens, so every state is read between two polls."""
    from evkat.web.gps import GpsWatcher

    class Fix:
        def as_dict(self):
            return {"latitude": 1.0}

    answers = [OSError("no such port\nmore"), EvkatError(""), Fix(), Fix()]
    entered, gate = threading.Semaphore(0), threading.Semaphore(0)

    def reader(port, baud=None, timeout=None):
        entered.release()
        gate.acquire()
        answer = answers.pop(0)
        if isinstance(answer, Exception):
            raise answer
        return answer

    w = GpsWatcher("/dev/fake", interval=0.001, reader=reader).start()
    states = []
    try:
        for _ in range(4):
            assert entered.acquire(timeout=10)  # poll k is waiting: poll k-1 is stored
            states.append(w.state())
            if len(states) == 4:
                w.stop()
            gate.release()
    finally:
        w.stop()
        gate.release()
    w._thread.join(10)
    assert not w._thread.is_alive()
    assert [s["error"] for s in states] == ["waiting for a fix from /dev/fake", "no such port",
                                            "EvkatError", None]
    assert [s["fix"] for s in states] == [None, None, None, {"latitude": 1.0}]
    assert states[0]["checked"] is None and all(s["checked"] for s in states[1:])
