"""Figures of the night's sky brightness (matplotlib, Agg only: no window ever opens).

:func:`zenith_figure` draws one night: the zenith luminance (cd/m², log axis, with a
mag/arcsec² axis beside it), the total and its components (sunlight, moonlight, natural glow,
artificial light), the Sun's and the Moon's elevations, the day / twilight / night bands, dark
time (Sun 18° down and Moon down) hatched, the paper's Table 1 measurements at the times the Sun
reaches their depressions, and "now".
:func:`nights_figure` overlays several nights on one clock to compare them.
:func:`save_figure` writes PNG, SVG or PDF by the file's extension.
"""

from __future__ import annotations

import datetime as _dt
import io
from pathlib import Path

# No backend is chosen here (that is the application's switch): figures are made with
# matplotlib.figure.Figure, never pyplot, and savefig picks the file type's own canvas (Agg
# for PNG), so no window can open whatever backend is configured.
import matplotlib
import matplotlib.dates as mdates  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import (FixedLocator, FormatStrFormatter, FuncFormatter,  # noqa: E402
                               MultipleLocator, NullFormatter, NullLocator)

from .. import files  # noqa: E402
from ..errors import EvkatError  # noqa: E402
from ..astro.events import DUSKS, SKY_STATES  # noqa: E402
from ..sky.measurements import TABLE1  # noqa: E402
from ..sky.photometry import luminance_to_mag, mag_to_luminance  # noqa: E402

#: Figure file types :func:`save_figure` writes, by extension.
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}

#: Fill colours of the sky states, day to night (pale to deep blue so the order reads at once).
STATE_COLORS = {
    "day": "#fdf3c8",
    "civil twilight": "#cfe3f3",
    "nautical twilight": "#93bde0",
    "astronomical twilight": "#5a8fc4",
    "night": "#2e5a8a",
}
CURVE_COLOR = "#c0392b"
SUN_COLOR = "#e67e22"
MOON_COLOR = "#9aa4b5"
#: The components' lines (thin, dashed) under the total.
COMPONENT_STYLES = {
    "sun": dict(color="#f1c40f", label="sunlight"),
    "moon": dict(color="#dfe6f0", label="moonlight"),
    "natural": dict(color="#2ecc71", label="natural glow"),
    "artificial": dict(color="#e056fd", label="artificial light"),
}
DARK_COLOR = "#0b1d3a"
MARKER_COLOR = "#111111"


def _mag_axis(ax, side="right"):
    """A mag/arcsec² axis beside a luminance (cd/m²) axis: L = 108000·10^(−0.4·m).

    Call after the luminance limits are set: the ticks are placed within them only (matplotlib
    makes a tick object for every location a locator returns, visible or not).
    """
    def to_mag(L):
        with np.errstate(divide="ignore", invalid="ignore"):
            return luminance_to_mag(np.clip(L, 1e-300, None))

    def to_lum(m):
        return mag_to_luminance(m)

    sec = ax.secondary_yaxis(side, functions=(to_mag, to_lum))
    sec.set_ylabel("Zenith surface brightness (mag/arcsec²)")
    # Whole magnitudes, written plainly (the log axis would otherwise write 2×10¹).
    lo, hi = sorted(to_mag(np.array(ax.get_ylim())))
    whole = np.arange(np.floor(lo), np.ceil(hi) + 1)
    sec.yaxis.set_major_locator(FixedLocator(whole[whole % 2 == 0]))
    sec.yaxis.set_minor_locator(FixedLocator(whole[whole % 2 != 0]))
    sec.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    sec.yaxis.set_minor_formatter(NullFormatter())
    return sec


def _zone_label(curve) -> str:
    names = []
    for t in (curve.local[0], curve.local[-1]):
        name = t.strftime("%Z")
        off = t.strftime("%z")
        label = f"{name}, UTC{off[:3]}:{off[3:]}" if name and not name.startswith(("+", "-")) \
            else f"UTC{off[:3]}:{off[3:]}"
        if label not in names:
            names.append(label)
    return " → ".join(names)


def _luminance_limits(values):
    lo = max(float(np.nanmin(values)), 1e-6)
    hi = float(np.nanmax(values))
    return 10 ** np.floor(np.log10(lo) - 0.3), 10 ** np.ceil(np.log10(hi) + 0.3)


def zenith_figure(curve, *, now: _dt.datetime | None = None, title: str | None = None,
                  size=(11.0, 7.0), dpi=110, dark_windows=None, limit=None) -> Figure:
    """The zenith brightness of one night (:class:`evkat.night.curve.ZenithCurve`).

    ``now`` (an aware datetime) draws a "now" line when it falls inside the curve's span.
    ``dark_windows`` (default the curve's own, :meth:`~ZenithCurve.dark_windows`) are hatched.
    ``limit``: (times, V) of the naked-eye limiting magnitude at the zenith
    (:class:`evkat.night.visibility.Visibility`), drawn as a third panel.
    """
    # Fixed margins rather than constrained layout: the layout pass measured every tick label
    # twice and cost more than the drawing itself.
    fig = Figure(figsize=(size[0], size[1] * (1.25 if limit is not None else 1.0)), dpi=dpi)
    ratios = [3, 1.15] + ([1.15] if limit is not None else [])
    axes = fig.subplots(len(ratios), 1, gridspec_kw={
        "height_ratios": ratios, "hspace": 0.06, "left": 0.075, "right": 0.915,
        "top": 0.885, "bottom": 0.085})
    ax, ax_sun = axes[0], axes[-1]
    if limit is not None:
        _limit_panel(axes[1], *limit)
    tz = curve.tz
    x = mdates.date2num(curve.local)

    # The sky-state bands, in both panels.
    seen = []
    for name, start, end in curve.states():
        for a in (ax, ax_sun):
            a.axvspan(mdates.date2num(start), mdates.date2num(end), color=STATE_COLORS[name],
                      lw=0, zorder=0)
        if name not in seen:
            seen.append(name)
    order = [name for name, _ in SKY_STATES if name in seen]

    if dark_windows is None and curve.moon_elevation is not None:
        dark_windows = curve.dark_windows()
    dark_patch = None
    for start, end in dark_windows or ():
        for a in (ax, ax_sun):
            dark_patch = a.axvspan(mdates.date2num(start), mdates.date2num(end), facecolor="none",
                                   edgecolor=DARK_COLOR, hatch="//", lw=0, alpha=0.55, zorder=0.5,
                                   label="Dark time (Sun below −18°, Moon down)")

    (line,) = ax.plot(x, curve.luminance, color=CURVE_COLOR, lw=2.2, zorder=3,
                      label="Zenith luminance, whole sky (sky model)")
    ax.set_yscale("log")
    lo_hi = _luminance_limits(curve.luminance)
    ax.set_ylim(*lo_hi)
    parts = []
    for name, value in (curve.components or {}).items():
        if np.any(value > lo_hi[0]):  # a component that never shows is not drawn
            (ln,) = ax.plot(x, np.where(value > 0, value, np.nan), lw=1.1, ls="--", zorder=2.5,
                            **COMPONENT_STYLES[name])
            parts.append(ln)
    # Decades only: the log axis's eight minor ticks a decade cost more to draw than the curve.
    ax.yaxis.set_minor_locator(NullLocator())
    # 10⁻² in Unicode superscripts: matplotlib's own log labels are mathtext, whose parser costs
    # more than the rest of the figure's text.
    ax.yaxis.set_major_formatter(FuncFormatter(_decade))
    ax.set_ylabel("Zenith luminance (cd/m²)")
    ax.grid(True, which="major", color="white", alpha=0.55, lw=0.7, zorder=1)
    _mag_axis(ax)

    handles = [line] + parts
    markers = curve.table1_markers()
    if markers:
        mx = [mdates.date2num(c.time) for c, _ in markers]
        my = [lum for _, lum in markers]
        pts = ax.scatter(mx, my, s=46, marker="D", facecolor="white", edgecolor=MARKER_COLOR,
                         lw=1.4, zorder=4,
                         label="Measured zenith brightness (paper, Table 1) at the Sun "
                               "elevation marked")
        handles.append(pts)
        for (c, lum), xm in zip(markers, mx):
            ax.annotate(f"{c.elevation:.0f}°".replace("-", "−"), (xm, lum),
                        textcoords="offset points",
                        xytext=(0, 9), ha="center", fontsize=7.5, color=MARKER_COLOR, zorder=5)

    # The Sun's elevation, with the twilight thresholds, and the Moon's.
    bodies = ax_sun.plot(x, curve.sun_elevation, color=SUN_COLOR, lw=2.0, zorder=3, label="Sun")
    if curve.moon_elevation is not None:
        bodies += ax_sun.plot(x, curve.moon_elevation, color=MOON_COLOR, lw=1.8, zorder=3,
                              label="Moon")
        ax_sun.legend(handles=bodies, loc="lower right", fontsize=7.5, framealpha=0.85, ncol=2)
    # The horizon and the twilight levels (the sunset level is 50′ from the horizon line).
    for level in (0.0,) + tuple(e.level for e in DUSKS if e.kind):
        ax_sun.axhline(level, color="white", lw=0.8, alpha=0.8, zorder=1)
    shown = curve.sun_elevation if curve.moon_elevation is None else np.concatenate(
        [curve.sun_elevation, curve.moon_elevation])
    lo = min(float(np.min(shown)), -6.0)
    hi = max(float(np.max(shown)), 6.0)
    ax_sun.set_ylim(np.floor(lo / 6) * 6 - 2, np.ceil(hi / 6) * 6 + 2)
    ax_sun.yaxis.set_major_locator(MultipleLocator(12 if hi - lo > 40 else 6))
    ax_sun.set_ylabel("Elevation (°)")

    # One clock axis for the panels, set on each rather than shared (sharex): the upper panels
    # keep the hours for their grid but make no half-hour ticks, which sharing would give each
    # of them (matplotlib makes a Tick, two marks and two texts, for every location of every
    # axis: 56 of the figure's 164 ticks, a sixth of its drawing time).
    major, minor = _clock_ticks(curve.local[0], curve.local[-1], _hour_step(x))
    for a in axes:
        a.set_xlim(x[0], x[-1])
        a.xaxis.set_major_locator(FixedLocator(major))
    for a in axes[:-1]:
        a.xaxis.set_minor_locator(NullLocator())
        a.tick_params(axis="x", labelbottom=False)
    ax_sun.xaxis.set_minor_locator(FixedLocator(minor))
    ax_sun.xaxis.set_major_formatter(mdates.DateFormatter("%H:%M", tz=tz))
    ax_sun.set_xlabel(f"Local time ({_zone_label(curve)})")

    if now is not None and curve.local[0] <= now <= curve.local[-1]:
        xn = mdates.date2num(now)
        ax_sun.axvline(xn, color="#111111", lw=1.3, ls="--", zorder=6)
        handles.append(ax.axvline(xn, color="#111111", lw=1.3, ls="--", zorder=6,
                                  label=f"Now ({now.astimezone(tz):%H:%M})"))

    handles += [Patch(color=STATE_COLORS[n], label=n[0].upper() + n[1:]) for n in order]
    if dark_patch is not None:
        handles.append(dark_patch)
    ax.legend(handles=handles, loc="upper center", ncol=3, fontsize=8, framealpha=0.92)

    site = getattr(curve.site, "name", "") or curve.site.coordinates()
    a, b, dark = curve.darkest()
    fig.suptitle(title or f"Zenith sky brightness, {site}, night of {curve.date:%A %d %B %Y}",
                 fontsize=13, fontweight="bold", y=0.965)
    ax.set_title(
        f"{curve.site.coordinates()} · {curve.model} model · turbidity {curve.turbidity:g} · "
        f"ozone {curve.ozone_du:.0f} DU · "
        f"darkest {dark:.1f} mag/arcsec², {a:%H:%M} to {b:%H:%M}", fontsize=9.5, color="#333333",
        y=1.01)  # a fixed y: placing it automatically measures every tick label again
    return fig


def _limit_panel(ax, times, vmag):
    """The naked-eye limiting magnitude at the zenith (Crumey 2014), brighter up."""
    ax.plot(mdates.date2num(list(times)), vmag, color="#2c4f8c", lw=2.0, zorder=3)
    ax.set_ylabel("Naked-eye limit\nat zenith (V)")
    ax.set_ylim(max(float(np.nanmax(vmag)) + 0.5, 0.0), min(float(np.nanmin(vmag)) - 0.5, -1.0))
    ax.grid(True, color="white", alpha=0.55, lw=0.7, zorder=1)


def _clock_ticks(start: _dt.datetime, end: _dt.datetime, hours: int):
    """Tick positions (matplotlib date numbers) where the site's clock shows a whole hour
    divisible by ``hours`` (major) or a half hour (minor).

    Walks real time in quarter hours so that a daylight-saving change (a clock hour skipped or
    repeated) and zones offset by 30 or 45 minutes get their ticks right.
    """
    tz = start.tzinfo
    utc = start.astimezone(_dt.timezone.utc).replace(second=0, microsecond=0)
    t = utc - _dt.timedelta(minutes=utc.minute % 15)
    major, minor = [], []
    while t <= end:
        if t >= start:
            local = t.astimezone(tz)
            if local.minute == 0 and local.hour % hours == 0:
                major.append(mdates.date2num(t))
            elif local.minute in (0, 30):
                minor.append(mdates.date2num(t))
        t += _dt.timedelta(minutes=15)
    return major, minor


def _hour_step(x) -> int:
    hours = (x[-1] - x[0]) * 24.0
    return 1 if hours <= 14 else 2 if hours <= 26 else 4


def nights_figure(curves, *, title: str | None = None, size=(11.0, 6.5), dpi=110) -> Figure:
    """Several nights' zenith brightness on one local clock (hours from the evening's midnight),
    one curve a night, to see e.g. how twilight lengthens toward midsummer."""
    if not curves:
        raise EvkatError("no nights to plot")
    fig = Figure(figsize=size, dpi=dpi)
    ax = fig.subplots(gridspec_kw={"left": 0.075, "right": 0.915, "top": 0.875, "bottom": 0.09})
    cmap = matplotlib.colormaps["viridis"]
    lum_all = []
    for i, curve in enumerate(curves):
        base = _dt.datetime.combine(curve.date, _dt.time(0))
        # Wall-clock hours after the evening's midnight, as the site's clocks show them.
        hours = np.array([(t.replace(tzinfo=None) - base).total_seconds() / 3600.0
                          for t in curve.local])
        color = cmap(i / max(len(curves) - 1, 1) * 0.9)
        ax.plot(hours, curve.luminance, color=color, lw=1.8, label=f"{curve.date:%Y-%m-%d}")
        lum_all.append(curve.luminance)
    for zenith, mag in TABLE1:
        ax.axhline(mag_to_luminance(mag), color="#777777", lw=0.7, ls=":", zorder=0)
    ax.set_yscale("log")
    ax.set_ylim(*_luminance_limits(np.concatenate(lum_all)))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_ylabel("Zenith luminance (cd/m²)")
    _mag_axis(ax)
    ax.xaxis.set_major_locator(MultipleLocator(2))
    ax.xaxis.set_minor_locator(MultipleLocator(0.5))
    ax.xaxis.set_major_formatter(FuncFormatter(_clock))
    zones = []
    for curve in curves:
        for t in (curve.local[0], curve.local[-1]):
            if t.strftime("%Z") not in zones:
                zones.append(t.strftime("%Z"))
    ax.set_xlabel(f"Local time on the site's clock ({'/'.join(zones)}), from the evening to "
                  "the morning")
    ax.grid(True, alpha=0.3)
    c0 = curves[0]
    site = getattr(c0.site, "name", "") or c0.site.coordinates()
    ax.legend(title="Night of", fontsize=8.5, ncol=1 if len(curves) <= 8 else 2,
              loc="upper center", framealpha=0.92)
    fig.suptitle(title or f"Zenith sky brightness, {site}, {len(curves)} nights "
                 f"{curves[0].date:%Y-%m-%d} to {curves[-1].date:%Y-%m-%d}",
                 fontsize=13, fontweight="bold", y=0.965)
    ax.set_title(f"{c0.site.coordinates()} · {c0.model} model · turbidity {c0.turbidity:g} · "
                 "dotted: the paper's "
                 f"Table 1 levels, 7 to 22 mag/arcsec²", fontsize=9.5, color="#333333", y=1.01)
    return fig


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade(value, _pos=None) -> str:
    """A log axis's tick label: 10⁻², 10⁰, 10³ (empty between decades)."""
    exponent = np.log10(value) if value > 0 else np.nan
    if not np.isfinite(exponent) or abs(exponent - round(exponent)) > 1e-9:
        return ""
    return "10" + str(int(round(exponent))).translate(_SUPERSCRIPT)


def _clock(hours, _pos=None) -> str:
    """Hours after the evening's midnight as the clock shows them: 26.5 → 02:30."""
    minutes = int(round(hours * 60.0)) % (24 * 60)
    return f"{minutes // 60:02d}:{minutes % 60:02d}"


def figure_metadata(what: str, model: str) -> dict:
    """What a figure file records of itself: {"Software": "evkat X.Y", "Description": what it
    shows and with which sky model}; :func:`save_figure` writes it as the format has room for
    it (PNG text chunks; SVG's Dublin Core creator and description; PDF's Creator and
    Subject)."""
    from .. import SOFTWARE

    return {"Software": SOFTWARE, "Description": f"{what}; sky model: {model}"}


def zenith_metadata(*curves) -> dict:
    """:func:`figure_metadata` of a night's zenith figure (:func:`zenith_figure`), or of several
    nights' (:func:`nights_figure`), from their curves (one site and model)."""
    site, first, last = curves[0].site, curves[0].date, curves[-1].date
    name = getattr(site, "name", None) or f"{site.latitude:.4f}, {site.longitude:.4f}"
    when = (f"night of {first:%Y-%m-%d}" if len(curves) == 1
            else f"nights of {first:%Y-%m-%d} to {last:%Y-%m-%d}")
    return figure_metadata(f"zenith sky brightness, {name}, {when}", curves[0].model)


#: figure_metadata's keys as each format names them (matplotlib's savefig ``metadata``).
_METADATA_KEYS = {"png": {"Software": "Software", "Description": "Description"},
                  "svg": {"Software": "Creator", "Description": "Description"},
                  "pdf": {"Software": "Creator", "Description": "Subject"}}


def save_figure(fig: Figure, path, metadata=None) -> Path:
    """Write ``fig`` to ``path`` as PNG, SVG or PDF according to its extension, with
    ``metadata`` (:func:`figure_metadata`) in the file."""
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise EvkatError(f"cannot write a figure as {path.name!r}; allowed extensions: "
                         + ", ".join(FORMATS))
    # Through a temporary name (evkat.files): an error or interrupt leaves no half-written figure.
    if fmt == "png":
        return files.write_bytes(path, figure_png(fig, metadata))
    with files.atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, metadata=_keys(fmt, metadata))
    return path


def figure_png(fig: Figure, metadata=None) -> bytes:
    """``fig`` as the bytes of a PNG file (what :func:`save_figure` writes for ``.png``)."""
    # zlib level 1: a third less time than matplotlib's 6 for a file about 10 % larger.
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1},
                metadata=_keys("png", metadata))
    return buf.getvalue()


def _keys(fmt, metadata):
    return {_METADATA_KEYS[fmt][k]: v for k, v in (metadata or {}).items()} or None
