"""evkat.night.timelapse: steps, frames, the clock overlay and the GIF/MP4 writers."""

import datetime as dt
import os
import shutil
import stat
import subprocess
from zoneinfo import ZoneInfo

import numpy as np
import pytest
from mounts import (UNWRITABLE, full_dir, nearly_full_dir, never, readonly_dir,  # noqa: F401
                    refused_in_one_line, stopped_midway, unwritable)
from PIL import Image

from evkat.night import timelapse as tl
from evkat.errors import EvkatError


@pytest.mark.parametrize("text, seconds", [("1min", 60), ("30s", 30), ("2 minutes", 120),
                                           ("0.5h", 1800), ("90S", 90), ("1.5min", 90)])
def test_parse_step(text, seconds):
    assert tl.parse_step(text) == dt.timedelta(seconds=seconds)


@pytest.mark.parametrize("text", ["", "1", "min", "-1min", "0s", "1 fortnight", "1e3s"])
def test_parse_step_rejects(text):
    # The library names its parameter, never the command line's flag (the CLI maps it).
    with pytest.raises(EvkatError, match="^step ") as info:
        tl.parse_step(text)
    assert info.value.parameter == "step" and "--" not in str(info.value)


def test_frame_times_step_through_a_daylight_saving_change():
    tz = ZoneInfo("Europe/Vienna")
    # 2026-10-25 03:00 CEST falls back to 02:00 CET: 01:30 to 03:30 on the clock is 3 hours.
    start = dt.datetime(2026, 10, 25, 1, 30, tzinfo=tz)
    end = dt.datetime(2026, 10, 25, 3, 30, tzinfo=tz)
    times = tl.frame_times(start, end, dt.timedelta(minutes=30))
    assert len(times) == 7
    utc = [t.astimezone(dt.timezone.utc) for t in times]
    assert all(b - a == dt.timedelta(minutes=30) for a, b in zip(utc, utc[1:]))
    with pytest.raises(EvkatError, match="not after"):
        tl.frame_times(end, start, dt.timedelta(minutes=1))
    with pytest.raises(EvkatError, match="too many"):
        tl.frame_times(start, start + dt.timedelta(days=2), dt.timedelta(seconds=1))


def _frames(n=6, h=60, w=90):
    # Distinct frames (a level that rises frame by frame) so no encoder merges any.
    return [np.full((h, w, 3), 30 + 30 * i, np.uint8) for i in range(n)]


def test_label_image_writes_white_text_and_keeps_the_size():
    frame = np.zeros((200, 800, 3), np.uint8)
    out = tl.label_image(frame, ["21:05 CET", "Sun -4.0°"])
    assert out.shape == frame.shape and out.dtype == np.uint8
    ink = np.all(out > 200, axis=2)
    assert ink.any()
    ys, xs = np.nonzero(ink)
    assert ys.max() < 100 and xs.max() < 400  # in the top left, where it was asked for
    assert not np.any(frame)  # the input is untouched


def test_gif_has_every_frame_at_the_frame_rate(tmp_path):
    path = tl.write_video(tmp_path / "a.gif", iter(_frames()), fps=4,
                          metadata={"model": "paper", "turbidity": 2.5, "site": "Ondřejov"})
    with Image.open(path) as im:
        assert im.n_frames == 6 and im.size == (90, 60)
        assert im.info["duration"] == 250 and im.info["loop"] == 0
        # Pillow reads the comment extension back (the description, UTF-8).
        assert im.info["comment"].decode() == "model=paper; turbidity=2.5; site=Ondřejov"
        im.seek(5)
        assert np.asarray(im.convert("RGB"))[0, 0, 0] == 180
    assert [p.name for p in tmp_path.iterdir()] == ["a.gif"]


@pytest.mark.skipif(shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
                    reason="ffmpeg is not installed")
def test_mp4_has_every_frame(tmp_path):
    path = tl.write_video(tmp_path / "a.mp4", _frames(7, 61, 91), fps=7)
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-show_entries",
         "stream=codec_name,width,height,nb_read_frames,r_frame_rate", "-of",
         "default=nw=1", str(path)], capture_output=True, text=True, check=True).stdout
    fields = dict(line.split("=", 1) for line in probe.split())
    assert fields["codec_name"] == "h264" and fields["nb_read_frames"] == "7"
    assert (fields["width"], fields["height"]) == ("92", "62")  # padded to even sides
    assert fields["r_frame_rate"] == "7/1"


@pytest.mark.skipif(shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
                    reason="ffmpeg is not installed")
def test_mp4_records_its_description(tmp_path):
    path = tl.write_video(tmp_path / "a.mp4", _frames(2), fps=2,
                          metadata={"model": "measured", "ozone_du": 341.0})
    tags = subprocess.run(["ffprobe", "-v", "error", "-show_entries", "format_tags=comment",
                           "-of", "default=nw=1:nk=1", str(path)],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert tags == "model=measured; ozone_du=341"


def test_mp4_without_ffmpeg_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(EvkatError, match="ffmpeg"):
        tl.check_video_path(tmp_path / "a.mp4")


@pytest.mark.parametrize("name, words", [("a.avi", "cannot write a time-lapse as .avi"),
                                         ("a", "as no extension"),
                                         ("no-such-dir/a.gif", "folder .* does not exist")])
def test_bad_video_paths(tmp_path, name, words):
    with pytest.raises(EvkatError, match=words) as info:
        tl.check_video_path(tmp_path / name)
    if "folder" not in words:  # the folder's own check names the path, not a parameter
        assert info.value.parameter == "path"


def test_gif_frames_are_written_as_they_come(tmp_path):
    # Streaming: when frame k is asked for, the frames before it are already in the file.
    # (Pillow's save_all keeps every frame until the last, and memory grew by a frame a frame.)
    rng = np.random.default_rng(1)
    sizes = []

    def frames():
        for i in range(12):
            hidden = [p for p in tmp_path.iterdir() if p.name.startswith(".a.gif.")]
            sizes.append(hidden[0].stat().st_size if hidden else 0)
            yield rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)

    tl.write_video(tmp_path / "a.gif", frames(), fps=5)
    # Noise barely compresses: each frame adds well over Python's 8 KiB write buffer.
    assert all(b > a for a, b in zip(sizes[2:], sizes[3:])), sizes
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 12


def test_the_streamed_gif_reads_back_in_opencv(tmp_path):
    # Independent decoders: each frame (own palette as a local colour table) as it was drawn.
    cv2 = pytest.importorskip("cv2")
    frames = [np.full((40, 64, 3), v, np.uint8) for v in (20, 90, 160, 230, 230, 230)]
    frames[2][:, :32] = (200, 40, 10)
    frames[4][10:13, 50:52] = (0, 255, 0)  # only a small patch changes: a cropped frame
    path = tl.write_video(tmp_path / "a.gif", frames, fps=4)
    cap = cv2.VideoCapture(str(path))
    back = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        back.append(frame[..., ::-1])  # OpenCV gives BGR
    assert len(back) == 6
    for a, b in zip(frames, back):
        np.testing.assert_array_equal(a, b)


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_a_full_disk_midway_through_an_mp4_leaves_nothing(nearly_full_dir):
    rng = np.random.default_rng(3)
    frames = (rng.integers(0, 256, (200, 200, 3), dtype=np.uint8) for _ in range(30))
    out = nearly_full_dir / "a.mp4"
    with pytest.raises(EvkatError, match=f"cannot write {str(out)!r}: ffmpeg: .*No space left"):
        tl.write_video(out, frames, fps=5)
    assert [p.name for p in nearly_full_dir.iterdir()] == ["filler"]


def test_gif_sides_above_65535_px_are_refused_before_encoding(tmp_path):
    with pytest.raises(EvkatError, match="65535"):
        tl.check_frame_size(tmp_path / "a.gif", 65536, 10)
    tl.check_frame_size(tmp_path / "a.mp4", 65536, 10)  # not a GIF limit
    with pytest.raises(EvkatError, match="65535"):
        tl.write_video(tmp_path / "a.gif", [np.zeros((1, 65536, 3), np.uint8)])
    assert list(tmp_path.iterdir()) == []


def test_frames_of_another_size_are_refused_and_leave_nothing(tmp_path):
    with pytest.raises(EvkatError, match="one size"):
        tl.write_video(tmp_path / "a.gif", _frames(2) + _frames(1, h=61))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o002, 0o664)])
def test_a_video_respects_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        path = tl.write_video(tmp_path / "a.gif", _frames(2))
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == mode


def test_a_full_disk_midway_leaves_no_video(nearly_full_dir):
    rng = np.random.default_rng(2)
    frames = (rng.integers(0, 256, (100, 100, 3), dtype=np.uint8) for _ in range(10))
    with pytest.raises(EvkatError, match="no space left on device"):
        tl.write_video(nearly_full_dir / "a.gif", frames)
    assert [p.name for p in nearly_full_dir.iterdir()] == ["filler"]


def test_a_failed_encode_leaves_nothing(tmp_path):
    def frames():
        yield _frames(1)[0]
        raise EvkatError("render failed")

    with pytest.raises(EvkatError, match="render failed"):
        tl.write_video(tmp_path / "a.gif", frames())
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------
# With the real night (evkat.astro.ephemeris) and the command line


@pytest.fixture(scope="module")
def greenwich_night():
    ephemeris = pytest.importorskip("evkat.astro.ephemeris")
    sites = pytest.importorskip("evkat.astro.sites")
    return ephemeris.night(sites.get_site("greenwich"), date="2026-12-14")


def test_parse_when(greenwich_night):
    n = greenwich_night
    london = ZoneInfo("Europe/London")
    assert tl.parse_when("Civil_Dusk", n) == n.civil_dusk
    assert tl.parse_when("astronomical-dawn", n) == n.astronomical_dawn
    assert tl.parse_when("21:30", n) == dt.datetime(2026, 12, 14, 21, 30, tzinfo=london)
    assert tl.parse_when("03:15", n) == dt.datetime(2026, 12, 15, 3, 15, tzinfo=london)
    assert tl.parse_when("2026-12-14T22:00", n) == dt.datetime(2026, 12, 14, 22, tzinfo=london)
    got = tl.parse_when("2026-12-14T22:00+01:00", n)
    assert got == dt.datetime(2026, 12, 14, 21, tzinfo=dt.timezone.utc) and got.tzinfo == london
    with pytest.raises(EvkatError, match="neither an event nor a time"):
        tl.parse_when("teatime", n, name="end")
    with pytest.raises(EvkatError, match="not a clock time"):
        tl.parse_when("25:00", n)


def test_an_event_that_does_not_happen_is_named_with_its_reason():
    ephemeris = pytest.importorskip("evkat.astro.ephemeris")
    sites = pytest.importorskip("evkat.astro.sites")
    n = ephemeris.night(sites.get_site("tromso"), date="2026-06-21")
    with pytest.raises(EvkatError, match=r"^start 'sunset': sunset does not happen .*\(.+\)"):
        tl.parse_when("sunset", n)


def _evkat(*args, cwd, path=None):
    import os
    import sys

    from conftest import REPO

    env = dict(os.environ, PYTHONPATH=str(REPO))
    if path is not None:
        env["PATH"] = path
    return subprocess.run([sys.executable, "-m", "evkat", "timelapse", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


# Both models: the measured one's frames brightened for ten minutes after sunset while its
# exposure followed the paper's W3 (render._lights now divides by the mode's own scale, s).
@pytest.mark.parametrize("model", [pytest.param((), id="default"),
                                   pytest.param(("--model", "paper"), id="paper")])
def test_cli_gif_from_sunset_to_civil_dusk(tmp_path, greenwich_night, model):
    r = _evkat("--site", "greenwich", "--date", "2026-12-14", "--from", "sunset", "--to",
               "civil dusk", "--step", "5min", "-o", "dusk.gif", *model, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    n = greenwich_night
    expected = int((n.civil_dusk - n.sunset) / dt.timedelta(minutes=5)) + 1
    with Image.open(tmp_path / "dusk.gif") as im:
        assert im.n_frames == expected and im.size == (800, 200)
        means = []
        for i in range(im.n_frames):
            im.seek(i)
            means.append(np.asarray(im.convert("RGB"))[40:, :, :].mean())
        comment = dict(kv.split("=", 1) for kv in im.info["comment"].decode().split("; "))
    # The sky darkens from sunset to civil dusk, frame by frame.
    assert all(b < a for a, b in zip(means, means[1:])), means
    # The video says what drew it: the model (the predictions' default without --model).
    assert comment["model"] == ("paper" if model else "measured")
    assert comment["site"] == "Royal Observatory Greenwich" and comment["step"] == "5min"
    assert comment["start"] == n.sunset.isoformat(timespec="seconds")  # the first frame's
    assert [p.name for p in tmp_path.iterdir()] == ["dusk.gif"]


def test_cli_fisheye_size(tmp_path):
    r = _evkat("--site", "greenwich", "--date", "2026-12-14", "--from", "16:00", "--to",
               "16:02", "--step", "1min", "--view", "fisheye", "--size", 201, "-o", "f.gif",
               cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with Image.open(tmp_path / "f.gif") as im:
        assert im.n_frames == 3 and im.size == (201, 201)


def test_cli_default_model_is_the_measured_mode(tmp_path):
    """Without --model the frames are the measured mode's (the predictions' default): the
    same video as render_frames(model="measured") gives."""
    from evkat.astro.sites import get_site

    r = _evkat("--site", "greenwich", "--date", "2026-12-14", "--from", "16:00", "--to",
               "16:01", "--step", "1min", "--view", "fisheye", "--size", 64, "--no-clock",
               "-o", "m.gif", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    site = get_site("greenwich")
    start = dt.datetime(2026, 12, 14, 16, 0, tzinfo=site.zone)
    frames = list(tl.render_frames(site, [start, start + dt.timedelta(minutes=1)],
                                   view="fisheye", size=64, clock=False, model="measured"))
    paper = list(tl.render_frames(site, [start], view="fisheye", size=64, clock=False,
                                  model="paper"))
    with Image.open(tmp_path / "m.gif") as im:
        assert im.n_frames == len(frames)
        first = np.asarray(im.convert("RGB")).astype(int)
    # GIF's palette: near the measured frame, farther from the paper's.
    assert np.abs(first - frames[0]).mean() < np.abs(first - paper[0]).mean()


@pytest.mark.parametrize("args, words", [
    # Library errors name parameters; the command line puts its flags in their place.
    (["--from", "sunset", "--to", "sunset"], "GMT) is not after the start"),
    (["--from", "brunch"], "--from 'brunch' is neither an event nor a time"),
    (["--step", "fast"], "--step 'fast' is not a time step"),
    (["-o", "x.webm"], "-o 'x.webm': cannot write a time-lapse as .webm"),
    (["--lat", 95, "--lon", 0], "--lat: 95 is out of range"),
    # Negative values after a space reach the option's own check, not argparse's
    # "expected one argument"; the limits are the web API's.
    (["--step", "-1min"], "--step '-1min' is not positive"),
    (["--lon", "-inf", "--lat", 0], "--lon: -inf is out of range"),
    (["--fps", "1e9"], "--fps: 1e9 is out of range; allowed: a number from 0.1 to 100"),
    (["--turbidity", "1e308"], "--turbidity: 1e308 is out of range; allowed: a number from 1 to 64"),
    (["--ozone", "-1e308"], "--ozone: -1e308 is out of range"),
    (["--step", "1s", "--from", "12:00", "--to", "11:59"], "--step 0:00:01 gives 86341 frames"),
    # A clock time the change to summer time skips is named as such.
    (["--date", "2026-03-28", "--from", "00:30", "--to", "01:30"],
     "--to 2026-03-29T01:30 does not exist in Europe/London: the clocks go from 01:00 GMT to "
     "02:00 BST on 2026-03-29"),
])
def test_cli_bad_input(tmp_path, args, words):
    base = {"-o": "x.gif"}
    if "-o" not in args:
        args = args + ["-o", base["-o"]]
    r = _evkat("--date", "2026-12-14", *args, cwd=tmp_path)
    assert r.returncode == 2 and words in r.stderr, r.stderr
    assert r.stderr.strip().count("\n") == 0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("what, words", UNWRITABLE)
def test_cli_unwritable_output_is_one_line_before_rendering(what, words, tmp_path, request,
                                                           monkeypatch, capsys):
    monkeypatch.setattr(tl, "render_frames", never)
    path = unwritable(what, "x.gif", tmp_path, request)
    refused_in_one_line(["timelapse", "--site", "greenwich", "--date", "2026-12-14", "-o", path],
                        words, capsys)


def test_cli_too_wide_a_gif_is_refused_before_rendering(tmp_path):
    r = _evkat("--site", "greenwich", "--date", "2026-12-14", "--width", 70000, "--height", 10,
               "-o", "w.gif", cwd=tmp_path)
    assert r.returncode == 2 and "65535" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_cli_mp4_without_ffmpeg(tmp_path):
    r = _evkat("--site", "greenwich", "--date", "2026-12-14", "-o", "x.mp4", cwd=tmp_path,
               path=str(tmp_path))
    assert r.returncode == 2 and "ffmpeg" in r.stderr and r.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
                    reason="ffmpeg is not installed")
def test_cli_mp4(tmp_path):
    r = _evkat("--site", "greenwich", "--date", "2026-12-14", "--from", "civil dusk", "--to",
               "nautical dusk", "--step", "10min", "--fps", 5, "-o", "d.mp4", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-show_entries",
         "stream=width,height,nb_read_frames", "-of", "default=nw=1", str(tmp_path / "d.mp4")],
        capture_output=True, text=True, check=True).stdout
    fields = dict(line.split("=", 1) for line in probe.split())
    # Civil to nautical dusk (43 minutes) every 10 minutes: 5 frames.
    assert fields == {"width": "800", "height": "200", "nb_read_frames": "5"}


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGHUP"])
def test_cli_sigterm_and_sighup_mid_render_leave_nothing(tmp_path, sig):
    import signal

    signum = getattr(signal, sig)
    status, err = stopped_midway(
        ["timelapse", "--site", "greenwich", "--date", "2026-12-14", "--from", "sunset", "--to",
         "astronomical dusk", "--step", "10s", "-o", "x.gif"], tmp_path, ".x.gif.", signum)
    assert status == 128 + signum, err
    assert err.strip() == f"evkat timelapse: stopped by {sig}"
    assert list(tmp_path.iterdir()) == []
