"""Tonight's report: one folder with an ``index.html`` that opens in any browser offline.

The folder holds the zenith-brightness plot (``zenith.png``), the data behind it
(``zenith.csv``), sky previews (a panorama facing the Sun and a fisheye) at sunset, at each dusk
and dawn event and at sunrise, and the page tying them together with relative links (no
network, no scripts, no CDN).

The report is built in a temporary folder beside the target and renamed into place at the end
(:func:`evkat.files.atomic_folder`), so a failure or an interrupt leaves nothing half-written.
An earlier report in the target is replaced only while it holds nothing but the files a report
is made of; any other folder, or a report to which the user added files, is left alone.
"""

from __future__ import annotations

import datetime as _dt
import html
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import SOFTWARE, files
from ..astro.events import BY_NAME, EVENTS, SUN_EVENTS
from ..errors import EvkatError
from ..limits import PREDICTION_MODEL
from .service import MODEL_TEXT, darkest_zenith, nearest_minute

#: The Night attributes a preview is made for, in time order, with their labels.
PREVIEW_EVENTS = tuple((e.name, e.label) for e in SUN_EVENTS)
#: The Moon's rows of the page's table.
MOON_EVENTS = tuple((e.name, e.label) for e in EVENTS if e.body == "moon")
#: Marks an index.html as one of ours: only such a folder is ever replaced.
GENERATOR = SOFTWARE
#: The footer's words for the sky model (the table's "Sky model" row names it too).
_MODEL_FOOTER = {"paper": "", "measured": ", with the measured-sky corrections (docs/model.md)"}
PANORAMA_SIZE = (800, 200)
FISHEYE_SIZE = 360


def slug(text: str) -> str:
    """``text`` as a file-name part: lower case, letters, digits and dashes."""
    s = re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-")
    return s or "site"


def default_folder(site, date: _dt.date) -> Path:
    """``evkat-tonight-<site>-<date>``, in the current folder."""
    name = site.name or f"{site.latitude:.3f}_{site.longitude:.3f}"
    return Path(f"evkat-tonight-{slug(name)}-{date:%Y-%m-%d}")


@dataclass(frozen=True)
class Preview:
    """A sky preview: the event, its time and the Sun's geometric position then, and the files."""

    key: str
    label: str
    time: _dt.datetime
    sun_elevation: float
    sun_azimuth: float
    panorama: str
    fisheye: str


def _is_ours(folder: Path) -> bool:
    index = folder / "index.html"
    try:
        head = index.read_text(encoding="utf-8", errors="replace")[:2000]
    except OSError:
        return False
    return '<meta name="generator" content="evkat' in head


#: The files a report is made of (see :func:`write_report`): only these are ever replaced.
REPORT_FILES = re.compile(r"index\.html|zenith\.(png|csv)|sky-\d{2}-[a-z-]+-(panorama|fisheye)\.png")


def check_target(folder) -> Path:
    """``folder`` as a Path if a report can be written there: it can be created in its parent
    (:func:`evkat.files.check_writable`), and it is absent, empty, or an earlier Evkat report
    holding only a report's files (which will be replaced)."""
    folder = Path(folder)
    if folder.exists():
        if not folder.is_dir():
            raise EvkatError(f"folder {str(folder)!r} is a file; allowed: a new folder or an "
                             "earlier Evkat report", parameter="folder")
        if any(folder.iterdir()) and not _is_ours(folder):
            raise EvkatError(f"folder {str(folder)!r} exists and is not an Evkat report; "
                             "allowed: a new or empty folder, or an earlier report (it is "
                             "replaced)", parameter="folder")
        extra = sorted(p.name for p in folder.iterdir() if not REPORT_FILES.fullmatch(p.name))
        if extra:
            shown = ", ".join(extra[:5]) + (f" and {len(extra) - 5} more" if len(extra) > 5 else "")
            raise EvkatError(f"folder {str(folder)!r} is an earlier report holding files a report "
                             f"does not make ({shown}); replacing it would delete them: move "
                             "them, or write the report elsewhere", parameter="folder")
    files.check_writable(folder, folder=True)
    return folder


def previews(site, night) -> list:
    """The events of ``night`` that happen, with the Sun's position at each (one vectorized
    ephemeris call): a list of (key, label, time, elevation, azimuth)."""
    from .twilight import sun_at

    events = [(k, label, getattr(night, k)) for k, label in PREVIEW_EVENTS
              if getattr(night, k, None) is not None]
    if not events:
        # Polar day or night: no event happens, so show the sky at the Sun's lowest.
        midnight = BY_NAME["solar_midnight"]
        events = [(midnight.name, midnight.label, night.solar_midnight)]
    sun = sun_at(site, np.array([t for _, _, t in events], dtype=object))
    el = np.asarray(sun.elevation, dtype=float).reshape(-1)
    az = np.asarray(sun.azimuth, dtype=float).reshape(-1)
    return [(k, label, t, float(e), float(a)) for (k, label, t), e, a in zip(events, el, az)]


def render_previews(folder: Path, events, *, turbidity: float, ozone_du: float,
                    altitude_km: float, site=None, sqm: float | None = None,
                    display: str = "paper", labels: bool = True,
                    model: str = PREDICTION_MODEL) -> list[Preview]:
    """Render and save the panorama (facing the Sun) and fisheye of each event into
    ``folder``, each labelled with the event, local time and the Sun's position. With
    ``site``, the whole sky: the Moon's light at each event's time and the night floor with
    the site's darkness ``sqm`` (:func:`evkat.pictures.render.panorama`), and the stars,
    planets and Moon drawn (named with ``labels``); ``display``: 'paper', 'camera' or 'eye'
    (:mod:`evkat.pictures.display`); ``model``: the sky model, "paper" or "measured" (the
    night's, :attr:`evkat.night.curve.ZenithCurve.model`)."""
    from ..pictures import render
    from ..pictures.output import save
    from .timelapse import label_image, night_objects

    out = []
    air = dict(altitude_km=altitude_km, turbidity=turbidity, ozone_du=ozone_du, model=model)
    moons = [None] * len(events)
    if site is not None and events:
        from ..astro.moon import moon_position

        m = moon_position(np.array([e[2] for e in events], dtype=object), site.latitude,
                          site.longitude, site.height_m)
        moons = list(zip(*(np.asarray(v, float).reshape(-1)
                           for v in (m.zenith, m.azimuth, m.magnitude))))
        air["sqm"] = sqm
    sky_objects = None
    if site is not None and events:
        sky_objects = night_objects(site, [e[2] for e in events], turbidity=air["turbidity"],
                                    ozone_du=air["ozone_du"], altitude_km=air["altitude_km"])
    for i, ((key, label, when, el, az), moon) in enumerate(zip(events, moons), 1):
        shown = nearest_minute(when)
        lines = [f"{label} {shown:%H:%M} {shown:%Z}".strip(), f"Sun {el:+.1f}° az {az:.0f}°"]
        if moon is not None and moon[0] < 90.0:
            lines[-1] += f" · Moon {90.0 - moon[0]:+.0f}°"
        w, h = PANORAMA_SIZE
        shown_kw = dict(display=display)
        if sky_objects is not None:
            shown_kw.update(objects=sky_objects.at(when), labels=labels)
        pano = render.panorama(90.0 - el, az, width=w, height=h, center_azimuth=az, moon=moon,
                               **air, **shown_kw)
        fish = render.fisheye(90.0 - el, az, size=FISHEYE_SIZE, moon=moon, **air, **shown_kw)
        stem = f"sky-{i:02d}-{key.replace('_', '-')}"
        meta = {"event": label, "time": when.isoformat(timespec="seconds"),
                "sun_elevation_deg": el, "sun_azimuth_deg": az, **air}
        # zlib level 1: the 16 previews encode in a third of the time, for files 1.5× larger.
        save(folder / f"{stem}-panorama.png", label_image(pano, lines), metadata=meta,
             compress_level=1)
        save(folder / f"{stem}-fisheye.png", label_image(fish, lines, scale=1.4), metadata=meta,
             compress_level=1)
        out.append(Preview(key, label, when, el, az, f"{stem}-panorama.png",
                           f"{stem}-fisheye.png"))
    return out


def write_report(folder, *, site, night, curve, air, now: _dt.datetime | None = None,
                 event_rows=None, moon_rows=None, dark_windows=None, darkness=None,
                 display: str = "paper", seen=None, figure=None) -> Path:
    """Write tonight's report into ``folder`` (replaced atomically) and return its path.

    ``curve`` is the night's :class:`evkat.night.curve.ZenithCurve`, ``air`` its
    :class:`evkat.night.twilight.AirSettings`; ``event_rows`` and ``moon_rows`` are the table's
    (label, text) rows (default: from the night); ``dark_windows`` the night service's dark
    time (default: the curve's), ``darkness`` its :class:`~evkat.night.service.Darkness`.
    The previews show the stars, planets and Moon, through ``display`` ('paper', 'camera' or
    'eye'); ``seen`` (the night's :class:`evkat.night.visibility.Visibility`) adds the
    zenith's limiting magnitude to the plot and the sightings to the page. ``figure``: a
    :class:`evkat.night.figure_process.FigureProcess` to draw the plot while the previews are
    rendered (else it is drawn here).
    """
    target = check_target(folder)
    if dark_windows is None and curve.moon_elevation is not None:
        dark_windows = curve.dark_windows()
    plot = dict(now=now, dark_windows=dark_windows,
                limit=None if seen is None else (seen.times, seen.zenith_limit))
    with files.atomic_folder(target) as tmp:
        elsewhere = figure is not None and figure.submit(curve, **plot)
        if not elsewhere:
            _zenith_png(tmp, curve, plot)
        curve.write_csv(tmp / "zenith.csv")
        kw = dict(turbidity=air.turbidity, ozone_du=air.ozone_du, altitude_km=air.altitude_km,
                  model=curve.model)
        shots = render_previews(tmp, previews(site, night), site=site, sqm=curve.sqm,
                                display=display, **kw)
        if elsewhere:
            png = figure.result()
            if png is None:  # the second process failed: as without it
                _zenith_png(tmp, curve, plot)
            else:
                files.write_bytes(tmp / "zenith.png", png)
        page = index_html(site=site, night=night, curve=curve, air=air, previews=shots,
                          event_rows=event_rows if event_rows is not None else night_rows(night),
                          moon_rows=moon_rows if moon_rows is not None else [],
                          dark_windows=dark_windows or [], darkness=darkness)
        if seen is not None:
            page = page.replace("</body>", visibility_html(seen) + "</body>", 1)
        files.write_bytes(tmp / "index.html", page.encode("utf-8"))
    return target


def _zenith_png(folder: Path, curve, plot: dict) -> None:
    from .plots import save_figure, zenith_figure, zenith_metadata

    save_figure(zenith_figure(curve, **plot), folder / "zenith.png", zenith_metadata(curve))


# --------------------------------------------------------------------------------------------
# The page


def fmt_time(t: _dt.datetime | None) -> str:
    """``Ddd dd Mon HH:MM Zone (UTC±hh:mm)`` to the nearest minute, for example
    ``Mon 14 Dec 15:51 GMT (UTC+00:00)`` (the date always); empty for None."""
    if t is None:
        return ""
    t = nearest_minute(t)
    off = t.strftime("%z")
    return f"{t:%a %d %b %H:%M} {t:%Z} (UTC{off[:3]}:{off[3:]})".replace("  ", " ")


def night_rows(night) -> list[tuple[str, str]]:
    """The twilight table's rows: (event, local time or why it does not happen)."""
    rows = []
    for key, label in PREVIEW_EVENTS:
        when = getattr(night, key, None)
        rows.append((label, fmt_time(when) if when is not None
                     else "does not happen tonight" + _why(night, key)))
    return rows


def moon_rows(night) -> list[tuple[str, str]]:
    """The Moon table's rows: rise and set (or why not), and the illuminated fraction."""
    rows = [(label, fmt_time(getattr(night, key)) or "does not happen tonight" + _why(night, key))
            for key, label in MOON_EVENTS]
    return rows + [("Illuminated", f"{100 * night.moon_illumination:.0f} %")]


def _why(night, key) -> str:
    reason = night.reason(key)
    return f" ({reason})" if reason else ""


_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0;
       background: #f4f6f9; color: #1b2330; }
header { background: linear-gradient(90deg, #0b1d3a, #2e5a8a); color: #fff; padding: 18px 28px; }
header h1 { margin: 0 0 4px; font-size: 24px; }
header p { margin: 0; opacity: .85; }
main { max-width: 1180px; margin: 0 auto; padding: 18px 24px 40px; }
section { background: #fff; border-radius: 8px; padding: 14px 20px; margin: 16px 0;
          box-shadow: 0 1px 3px rgba(0,0,0,.08); }
h2 { font-size: 18px; margin: 4px 0 10px; }
table { border-collapse: collapse; }
td, th { padding: 3px 14px 3px 0; text-align: left; vertical-align: top; }
th { font-weight: 600; color: #44516a; }
.cols { display: flex; flex-wrap: wrap; gap: 10px 48px; }
.none { color: #8a5a00; }
img { max-width: 100%; height: auto; display: block; }
.shots { display: grid; grid-template-columns: 1fr; gap: 18px; }
figure { margin: 0; }
.shot { display: flex; gap: 12px; align-items: center; flex-wrap: wrap; }
.shot img.pano { flex: 1 1 520px; min-width: 0; }
.shot img.fish { width: 240px; }
figcaption { font-size: 14px; color: #44516a; margin-top: 4px; }
footer { color: #6b7588; font-size: 13px; }
table.t1 td, table.t1 th { padding: 2px 14px 2px 0; text-align: right; }
"""


def visibility_html(seen) -> str:
    """The page's section on what the naked eye sees, when (evkat.night.visibility)."""
    fmt = lambda t: "—" if t is None else f"{t:%H:%M}"  # noqa: E731
    rows = [(o.name, o.kind, f"{o.vmag:+.1f}", ("≤ " if o.at_sunset else "") + fmt(o.first_visible),
             ("≥ " if o.at_sunrise else "") + fmt(o.last_visible))
            for o in seen.objects if o.first_visible is not None or o.last_visible is not None]
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in rows)
    dusk = "".join(f"<li>{_e(p.name)} at {_e(p.event.replace('_', ' '))}: elevation "
                   f"{p.elevation:.1f}°, azimuth {p.azimuth:.0f}°"
                   f"{'' if p.visible else ' (not yet visible)'}</li>" for p in seen.planets_at_dusk)
    return (f"<section><h2>What the naked eye sees, when</h2><p>Crumey 2014 threshold, field "
            f"factor {seen.field_factor:g}, against the sky's brightness in each object's "
            "direction (Sun, Moon and night floor); ≤: already at sunset, ≥: still at "
            "sunrise.</p><table><tr><th>object</th><th>kind</th><th>V</th><th>first seen</th>"
            f"<th>last seen</th></tr>{body}</table><ul>{dusk}</ul></section>\n")


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _table(rows) -> str:
    out = ["<table>"]
    for label, text in rows:
        cls = ' class="none"' if text.startswith("does not") else ""
        out.append(f"<tr><th>{_e(label)}</th><td{cls}>{_e(text)}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def table1_html(curve) -> str:
    """The paper's Table 1 beside the model at the same Sun zenith angles, with tonight's times
    (a dash when the Sun does not reach that depression tonight)."""
    from .. import sky
    from ..sky.measurements import TABLE1

    model = sky.luminance_to_mag(sky.zenith_luminance(
        [z for z, _ in TABLE1], altitude_km=curve.altitude_km, turbidity=curve.turbidity,
        ozone_du=curve.ozone_du, model=curve.model))
    rows = []
    for (zenith, measured), m in zip(TABLE1, model):
        times = {c.rising: c.time for c in curve.crossings(90.0 - zenith)}
        ev, mo = (f"{nearest_minute(times[k]):%H:%M}" if k in times else "—"
                  for k in (False, True))
        cells = [f"{zenith:.0f}°", f"{90 - zenith:.0f}°".replace("-", "−"), f"{measured:.0f}",
                 f"{m:.1f}", ev, mo]
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return ("<table class=\"t1\"><tr><th>θs</th><th>Sun elevation</th><th>measured "
            "(mag/arcsec²)</th><th>model</th><th>evening</th><th>morning</th></tr>\n"
            + "\n".join(rows) + "</table>")


def dark_rows(windows) -> list[tuple[str, str]]:
    """The dark-time table's rows: each window (Sun below −18°, Moon down) from … to …."""
    if not windows:
        return [("Dark time", "does not happen tonight (the Moon is up, or the Sun never "
                              "gets 18° down)")]
    return [("Dark time" if i == 0 else "", f"{fmt_time(a)} to {fmt_time(b)}")
            for i, (a, b) in enumerate(windows)]


def index_html(*, site, night, curve, air, previews, event_rows, moon_rows, dark_windows=(),
               darkness=None) -> str:
    """The report page: relative links only, no scripts, nothing fetched."""
    name = site.name or "Custom site"
    where = f"{site.coordinates()}, time zone {site.tz}"
    dark = darkest_zenith(curve)
    air_rows = [
        ("Sky model", MODEL_TEXT[curve.model]),
        ("Turbidity", f"{air.turbidity:.3g} ({air.turbidity_source}; visibility "
                      f"{air.visibility_km:.0f} km)"),
        ("Ozone", f"{air.ozone_du:.0f} DU ({air.ozone_source})"),
        ("Observer altitude", f"{air.altitude_km * 1000:.0f} m"),
        ("Site darkness", str(darkness) if darkness is not None else "not given"),
        ("Darkest zenith", f"{dark.mag:.1f} mag/arcsec², {dark.span()}"),
    ]
    shots = []
    for p in previews:
        cap = (f"{p.label}: {fmt_time(p.time)} · Sun elevation {p.sun_elevation:+.2f}°, "
               f"azimuth {p.sun_azimuth:.1f}°")
        shots.append(
            f'<figure><div class="shot"><a href="{_e(p.panorama)}"><img class="pano" '
            f'src="{_e(p.panorama)}" alt="{_e(p.label)}: panorama facing the Sun"></a>'
            f'<a href="{_e(p.fisheye)}"><img class="fish" src="{_e(p.fisheye)}" '
            f'alt="{_e(p.label)}: fisheye, zenith at the centre, north up"></a></div>'
            f"<figcaption>{_e(cap)}</figcaption></figure>")
    moon = f"<div><h2>Moon</h2>{_table(moon_rows)}</div>" if moon_rows else ""
    moon += f"<div><h2>Dark time</h2>{_table(dark_rows(dark_windows))}</div>"
    made = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    model_note = _MODEL_FOOTER[curve.model]
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="{_e(GENERATOR)}">
<title>Tonight at {_e(name)}, {curve.date:%Y-%m-%d} (Evkat)</title>
<style>{_CSS}</style>
</head>
<body>
<header><h1>Tonight at {_e(name)}</h1>
<p>Night of {curve.date:%A %d %B %Y} · {_e(where)}</p></header>
<main>
<section class="cols">
<div><h2>Twilight</h2>{_table(event_rows)}</div>
{moon}
<div><h2>Atmosphere</h2>{_table(air_rows)}</div>
</section>
<section>
<h2>Zenith sky brightness</h2>
<a href="zenith.png"><img src="zenith.png"
 alt="Zenith luminance and the Sun's elevation over the night"></a>
<p>The sky model's zenith luminance through the night (left axis cd/m², right axis
mag/arcsec², L = 108000·10<sup>−0.4·m</sup> cd/m²): the whole sky, and dashed its parts
(sunlight, moonlight, the natural night glow, the site's artificial light); below, the Sun's and
the Moon's elevations; hatched, dark time (the Sun below −18° and the Moon down). The paper's
measured twilight zenith brightness (Table 1) is marked at the times the Sun reaches those
depressions.
Data: <a href="zenith.csv">zenith.csv</a> ({len(curve)} samples, one a minute).</p>
{table1_html(curve)}
</section>
<section>
<h2>The sky at each event</h2>
<p>Panoramas face the Sun (360° wide, zenith at the top, horizon at the bottom); fisheyes look
up (zenith at the centre, north up, east on the left). All use the paper's fixed display
exposure (Section 3.15, Reinhard tone map), so they darken through the evening as the sky
does; the absolute brightness is the plot's.</p>
<div class="shots">
{chr(10).join(shots)}
</div>
</section>
<footer>Made by {_e(GENERATOR)} at {made}. Times are local ({_e(site.tz)}).
Sun positions are geometric; the sky is the semi-analytical model of the paper{model_note}.</footer>
</main>
</body>
</html>
"""
