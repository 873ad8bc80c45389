"""Time-lapse of the sky through twilight: frames from the fast renderer, a clock on each,
written as an animated GIF (Pillow) or an MP4 (ffmpeg, when it is on the PATH).

>>> times = frame_times(start, end, parse_step("1min"))                 # doctest: +SKIP
>>> write_video("dusk.gif", render_frames(site, times, view="panorama"))  # doctest: +SKIP

Frames stream from the renderer to the encoder one at a time and each is written to the file
as soon as it is encoded, so a whole night at one frame a minute needs no more memory than a
few frames (docs/performance.md). Everything is written to a temporary file beside the target
and renamed at the end (:mod:`evkat.files`): an interrupted run, a full disk or a failed
frame leaves no half-written video.
"""

from __future__ import annotations

import datetime as _dt
import functools
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from .. import files
from ..astro.events import EVENTS as ALL_EVENTS
from ..errors import EvkatError
from ..limits import PREDICTION_MODEL

#: Video containers by extension.
VIDEO_FORMATS = (".gif", ".mp4")
#: The largest GIF side, px: the format stores width and height in 16 bits.
GIF_MAX_SIDE = 65535
#: Most frames one time-lapse may have (a whole day at one frame every 20 s).
MAX_FRAMES = 5000
VIEWS = ("panorama", "fisheye")

#: The names :func:`parse_when` accepts for the night's events, and their Night attribute:
#: the Sun's events of evkat.astro.events, in time order ("civil dusk": "civil_dusk").
EVENTS = {e.label.lower(): e.name for e in ALL_EVENTS if e.body == "sun"}

_UNITS = {"s": 1, "sec": 1, "secs": 1, "second": 1, "seconds": 1,
          "m": 60, "min": 60, "mins": 60, "minute": 60, "minutes": 60,
          "h": 3600, "hr": 3600, "hour": 3600, "hours": 3600}
_STEP = re.compile(r"^\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+))\s*([a-z]+)\s*$")


def parse_step(text: str) -> _dt.timedelta:
    """A time step such as ``"1min"``, ``"30s"``, ``"2 minutes"`` or ``"0.5h"``."""
    m = _STEP.match(str(text).lower())
    if not m or m.group(2) not in _UNITS:
        raise EvkatError(f"step {text!r} is not a time step; allowed: a positive number with "
                         "a unit s, min or h (e.g. 30s, 1min, 0.5h)", parameter="step")
    step = _dt.timedelta(seconds=float(m.group(1)) * _UNITS[m.group(2)])
    if step <= _dt.timedelta(0):
        raise EvkatError(f"step {text!r} is not positive; allowed: a positive time step",
                         parameter="step")
    return step


def parse_when(text: str, night, *, name: str = "start") -> _dt.datetime:
    """An event of ``night`` by name ("sunset", "civil dusk", ...; case, '-' and '_' do not
    matter) or a time: ISO 8601 (a time without an offset is the site's local time) or a clock
    time HH:MM (afternoon and evening on the night's date, morning on the next day).

    Returns an aware datetime in the night's zone. Errors name the parameter ``name``
    (``start`` or ``end``); local times go through :mod:`evkat.astro.localtime` (a time in a
    daylight-saving gap is an error, a repeated one is taken as the first, with a warning).
    """
    from ..astro.localtime import localize, parse_time

    key = re.sub(r"[\s_\-]+", " ", str(text).strip().lower())
    tz = night.site.zone
    if key in EVENTS:
        when = getattr(night, EVENTS[key])
        if when is None:
            reason = night.reason(EVENTS[key])
            raise EvkatError(f"{name} {text!r}: {key} does not happen on the night of "
                             f"{night.date}" + (f" ({reason})" if reason else ""), parameter=name)
        return when
    clock = re.fullmatch(r"(\d{1,2}):(\d{2})(?::(\d{2}))?", key)
    if clock:
        h, mi, se = int(clock.group(1)), int(clock.group(2)), int(clock.group(3) or 0)
        if h > 23 or mi > 59 or se > 59:
            raise EvkatError(f"{name} {text!r} is not a clock time; allowed: HH:MM, 00:00 to "
                             "23:59", parameter=name)
        day = night.date + _dt.timedelta(days=0 if h >= 12 else 1)
        return localize(_dt.datetime.combine(day, _dt.time(h, mi, se)), tz, name=name)
    try:
        _dt.datetime.fromisoformat(str(text).strip())
    except ValueError:
        raise EvkatError(f"{name} {text!r} is neither an event nor a time; allowed: "
                         + ", ".join(EVENTS) + ", an ISO 8601 time (2026-06-21T22:30) or "
                         "HH:MM", parameter=name) from None
    return parse_time(text, tz, name=name)


def frame_times(start: _dt.datetime, end: _dt.datetime, step: _dt.timedelta) -> list:
    """Times from ``start`` to ``end`` every ``step`` (``end`` included when it falls on a step),
    as aware datetimes in ``start``'s zone."""
    if end <= start:
        raise EvkatError(f"end ({end:%Y-%m-%d %H:%M %Z}) is not after the start "
                         f"({start:%Y-%m-%d %H:%M %Z}); allowed: a span forward in time",
                         parameter="end")
    # In UTC: Python subtracts and adds aware datetimes of one zone on the wall clock, which
    # is an hour off across a daylight-saving change.
    a, b = start.astimezone(_dt.timezone.utc), end.astimezone(_dt.timezone.utc)
    n = int((b - a) / step) + 1
    if n > MAX_FRAMES:
        raise EvkatError(f"step {step} gives {n} frames from {start:%H:%M} to {end:%H:%M}: too "
                         f"many; allowed: at most {MAX_FRAMES} (a longer step)", parameter="step")
    tz = start.tzinfo
    return [(a + i * step).astimezone(tz) for i in range(n)]


# --------------------------------------------------------------------------------------------
# Labels on images


@functools.lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def label_image(image: np.ndarray, lines, *, corner: str = "left", scale: float = 1.0):
    """``image`` (uint8 H×W×3) with ``lines`` of text in its top left or right corner (``corner``
    "left" or "right"): white with a dark
    outline, so it reads on a bright day sky and a black night alike. Returns a new array.

    The first line is written larger (a clock, an event name); the font scales with the image.
    """
    from PIL import Image, ImageDraw

    im = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(im)
    base = max(10, int(round(min(im.width, im.height * 4) / 40 * scale)))
    pad = max(4, base // 2)
    y = pad
    for i, line in enumerate(lines):
        font = _font(int(base * (1.45 if i == 0 else 1.0)))
        left, top, right, bottom = draw.textbbox((0, 0), line, font=font, stroke_width=2)
        w, h = right - left, bottom - top
        x = pad if corner == "left" else im.width - pad - w
        draw.text((x - left, y - top), line, font=font, fill=(255, 255, 255),
                  stroke_width=2, stroke_fill=(20, 20, 30))
        y += h + pad // 2
    return np.asarray(im)


# --------------------------------------------------------------------------------------------
# Frames


def night_objects(site, times, *, altitude_km=0.0, turbidity=3.0, ozone_du=300.0):
    """The :class:`evkat.pictures.objects.NightObjects` of ``site`` for frames at ``times``
    (what is constant over them computed once)."""
    from ..pictures.objects import NightObjects

    return NightObjects(min(times), max(times), float(site.latitude), float(site.longitude),
                        float(site.height_m), altitude_km=altitude_km, turbidity=turbidity,
                        ozone_du=ozone_du)


def render_frames(site, times, *, view: str = "panorama", width: int = 800, height: int = 200,
                  size: int = 400, center_azimuth: float | None = None, turbidity: float = 3.0,
                  ozone_du: float = 300.0, altitude_km: float = 0.0, clock: bool = True,
                  sqm: float | None = None, objects: bool = True, display: str = "paper",
                  labels: bool = False, model: str = PREDICTION_MODEL):
    """Yield one uint8 frame for each time in ``times`` (aware datetimes): the whole sky at
    ``site`` (the Sun's light, the Moon's, the natural glow and the artificial light of a site
    whose darkest zenith reads ``sqm``; :func:`evkat.pictures.render.panorama`) rendered by
    :mod:`evkat.pictures.render` (a panorama facing ``center_azimuth``, default the Sun's
    azimuth at the first frame, or a fisheye), with the local time written on it.

    The Sun's and the Moon's positions for all frames come from one vectorized ephemeris call
    each. With ``objects`` the stars, planets and Moon are drawn (named with ``labels``);
    ``display``: 'paper', 'camera' or 'eye' (:mod:`evkat.pictures.display`); ``model``: the
    sky model, "paper" or "measured" (default the predictions',
    :data:`evkat.limits.PREDICTION_MODEL`).
    """
    from ..astro.moon import moon_position
    from ..pictures import render
    from .twilight import sun_at

    if view not in VIEWS:
        raise EvkatError(f"view {view!r} is unknown; allowed: {', '.join(VIEWS)}")
    from ..sky.measured import check_model

    check_model(model)
    when = np.array(times, dtype=object)
    sun = sun_at(site, when)
    moon = moon_position(when, site.latitude, site.longitude, site.height_m)
    elevation = np.asarray(sun.elevation, dtype=float).reshape(-1)
    azimuth = np.asarray(sun.azimuth, dtype=float).reshape(-1)
    moons = zip(*(np.asarray(v, dtype=float).reshape(-1)
                  for v in (moon.zenith, moon.azimuth, moon.magnitude)))
    if center_azimuth is None:
        center_azimuth = float(azimuth[0])
    air = dict(altitude_km=altitude_km, turbidity=turbidity, ozone_du=ozone_du)
    sky_objects = night_objects(site, times, **air) if objects and len(times) else None
    air["model"] = model
    for t, el, az, m in zip(times, elevation, azimuth, moons):
        shown = dict(display=display)
        if sky_objects is not None:
            shown.update(objects=sky_objects.at(t), labels=labels)
        if view == "panorama":
            frame = render.panorama(90.0 - el, az, width=width, height=height,
                                    center_azimuth=center_azimuth, moon=m, sqm=sqm, **air,
                                    **shown)
        else:
            frame = render.fisheye(90.0 - el, az, size=size, moon=m, sqm=sqm, **air, **shown)
        if clock:
            frame = label_image(frame, [f"{t:%H:%M} {t:%Z}".strip(),
                                        f"{t:%Y-%m-%d} · Sun {el:+.1f}° az {az:.0f}°"])
        yield frame


def with_progress(frames, total: int, desc: str = "Rendering"):
    """``frames`` wrapped in a terminal progress bar (tqdm; silent when stderr is not a
    terminal)."""
    from tqdm import tqdm

    return tqdm(frames, total=total, desc=desc, unit="frame", disable=None, leave=False)


# --------------------------------------------------------------------------------------------
# Writing


def check_video_path(path) -> Path:
    """``path`` as a Path, checked: a .gif or .mp4 that can be written
    (:func:`evkat.files.check_writable`), and ffmpeg on the PATH for .mp4. Checked before any
    frame is rendered."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in VIDEO_FORMATS:
        raise EvkatError(f"path {str(path)!r}: cannot write a time-lapse as "
                         f"{ext or 'no extension'}; allowed: {', '.join(VIDEO_FORMATS)}",
                         parameter="path")
    files.check_writable(path)
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise EvkatError("writing .mp4 needs ffmpeg, which is not on the PATH; install it "
                         "(e.g. apt-get install ffmpeg) or write a .gif")
    return path


def check_frame_size(path, width: int, height: int) -> None:
    """:class:`EvkatError` unless frames of ``width`` × ``height`` px fit the container of
    ``path``: a GIF side is at most 65,535 px. Checked before any frame is rendered."""
    if Path(path).suffix.lower() == ".gif" and max(width, height) > GIF_MAX_SIDE:
        raise EvkatError(f"a {width}×{height} px frame is too large for a GIF; allowed: at most "
                         f"{GIF_MAX_SIDE} px a side (or write an .mp4)")


def write_video(path, frames, *, fps: float = 10.0, metadata=None) -> Path:
    """Encode ``frames`` (an iterable of equal-sized uint8 H×W×3 arrays) to ``path``: an
    animated GIF through Pillow or an H.264 MP4 through ffmpeg, by extension. ``metadata``
    (a dict, e.g. the sky model and the site) is recorded in the file as one line of
    ``key=value`` pairs (:func:`describe`): the GIF's comment extension, the MP4's ``comment``
    tag (``ffprobe -show_entries format_tags=comment``)."""
    path = check_video_path(path)
    if not fps > 0:
        raise EvkatError(f"fps {fps} is not positive; allowed: frames per second > 0",
                         parameter="fps")
    first, rest = _first(frames)
    check_frame_size(path, first.shape[1], first.shape[0])
    comment = describe(metadata)
    with files.atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            _write_gif(tmp, first, rest, fps, comment)
        else:
            _write_mp4(tmp, first, rest, fps, comment, target=path)
    return path


def describe(metadata) -> str:
    """``metadata`` as one line, ``key=value`` pairs joined by ``"; "`` (the values as the
    picture files write them, :func:`evkat.pictures.output.metadata_text`), as a video
    records it; "" for none."""
    from ..pictures.output import metadata_text

    return "; ".join(f"{k}={v}" for k, v in metadata_text(metadata).items())


def _first(frames):
    """The first frame and an iterator over the rest."""
    it = iter(frames)
    try:
        return next(it), it
    except StopIteration:
        raise EvkatError("no frames to write") from None


def _same_size(frame, shape):
    if frame.shape[:2] != shape:
        raise EvkatError(f"a frame of {frame.shape[1]}×{frame.shape[0]} px among frames of "
                         f"{shape[1]}×{shape[0]} px; allowed: frames of one size")


def _write_gif(tmp, first, rest, fps, comment=""):
    """Write the GIF frame by frame with Pillow's GIF encoder (``getheader``/``getdata``).

    ``Image.save(save_all=True, append_images=...)`` keeps every frame in memory until the last
    one, so memory grew by a frame per frame. Here each frame is written as it comes, with its
    own palette as a local colour table, cropped as Pillow does to the rectangle that differs
    from the frame before (at night often only the clock): only that one frame is kept.
    """
    from PIL import GifImagePlugin, Image

    def paletted(frame):
        # GIF has 256 colours a frame: a median-cut palette of the frame with Floyd–Steinberg
        # dithering keeps the smooth sky gradients from banding into rings.
        im = Image.fromarray(np.ascontiguousarray(frame[..., :3]))
        palette = im.quantize(256, method=Image.Quantize.MEDIANCUT)
        return im.quantize(palette=palette, dither=Image.Dither.FLOYDSTEINBERG)

    duration = int(round(1000.0 / fps))
    shape = first.shape[:2]
    shown = None  # the picture on screen after the last frame written (RGB)
    with open(tmp, "wb") as fp:
        for i, frame in enumerate(_chain(first, rest)):
            _same_size(frame, shape)
            im = paletted(frame)
            rgb = np.asarray(im.convert("RGB"))
            if shown is None:
                # The first frame's palette is the global colour table; loop=0: forever.
                info = {"loop": 0, "duration": duration, "optimize": False}
                if comment:
                    info["comment"] = comment.encode("utf-8")
                header, _ = GifImagePlugin.getheader(im, info=info)
                fp.writelines(header)
                chunks = GifImagePlugin.getdata(im, duration=duration)
            else:
                # Frames are drawn over the one before (no disposal): the rectangle that
                # differs is enough; an unchanged frame still takes its time (one pixel).
                changed = np.any(rgb != shown, axis=2)
                rows = np.nonzero(changed.any(axis=1))[0]
                cols = np.nonzero(changed.any(axis=0))[0]
                box = (0, 0, 1, 1)
                if rows.size:
                    box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
                chunks = GifImagePlugin.getdata(im.crop(box), offset=box[:2], duration=duration,
                                                include_color_table=True)
            fp.writelines(chunks)
            shown = rgb
        fp.write(b";")  # the GIF trailer


def _write_mp4(tmp, first, rest, fps, comment="", *, target):
    h, w = first.shape[:2]
    # H.264 in yuv420p needs even sides; pad the odd row/column rather than scale.
    cmd = [shutil.which("ffmpeg"), "-loglevel", "error", "-y", "-f", "rawvideo",
           "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
           "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
           "-movflags", "+faststart", *(("-metadata", f"comment={comment}") if comment else ()),
           "-f", "mp4", str(tmp)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        for frame in _chain(first, rest):
            _same_size(frame, (h, w))
            proc.stdin.write(np.ascontiguousarray(frame, dtype=np.uint8).tobytes())
        proc.stdin.close()
    except BrokenPipeError:
        pass  # ffmpeg stopped: its exit status and message say why
    except BaseException:
        # A failed frame or an interrupt: stop ffmpeg now (it would wait for more input).
        proc.kill()
        proc.wait()
        raise
    err = proc.stderr.read().decode(errors="replace").strip()
    code = proc.wait()
    if code != 0:
        last = err.splitlines()[-1] if err else f"exit status {code}"
        # ffmpeg names the temporary file; the user knows the target.
        raise EvkatError(f"cannot write {str(target)!r}: ffmpeg: "
                         + last.replace(str(tmp), str(target)))


def _chain(first, rest):
    yield first
    yield from rest
