"""``evkat plot zenith``: the zenith-brightness plot of a night, or of a range of nights.

    evkat plot zenith --site NAME --date 2026-06-01 -o june1.png
    evkat plot zenith --lat 60.2 --lon 24.9 --date 2026-06-01 --until 2026-06-30 --every 7 \
        -o june.pdf

The atmosphere options (--turbidity/--visibility/--ozone/--altitude) live in
:mod:`evkat.commands.common`, shared with ``tonight`` and ``timelapse``.
"""

from __future__ import annotations

import datetime as _dt

from ..errors import EvkatError
from .common import add_atmosphere_arguments, add_darkness_arguments, darkness_from_args, parse_date

#: Most nights one ``--until`` plot may overlay (legible, and a few seconds to compute).
MAX_NIGHTS = 60


def register(subparsers) -> None:
    from .common import add_location_arguments, add_model_argument

    p = subparsers.add_parser(
        "plot", help="plot the zenith sky brightness over a night (PNG, SVG or PDF)",
        description="Plot the zenith sky brightness over a night, or one curve a night for a "
                    "range of dates.")
    p.add_argument("what", choices=("zenith",), help="the plot to make: zenith")
    add_location_arguments(p)
    p.add_argument("--date", metavar="YYYY-MM-DD",
                   help="the night that starts that evening (default tonight: the night whose "
                        "darkness has not ended)")
    add_model_argument(p)
    p.add_argument("--until", metavar="YYYY-MM-DD",
                   help="plot every night from --date to this date, one curve each")
    p.add_argument("--every", type=int, default=1, metavar="DAYS",
                   help="with --until: one night every DAYS days (default 1)")
    add_atmosphere_arguments(p)
    p.add_argument("--measured", metavar="LOG",
                   help="overlay an SQM log's readings on the predicted curve: one panel per "
                        "night, or the night of --date (place: the log header's unless given)")
    add_darkness_arguments(p)
    p.add_argument("-o", "--output", metavar="FILE",
                   help="the figure file, .png, .svg or .pdf (default "
                        "zenith-<site>-<date>.png)")
    p.set_defaults(func=run)


def nights(first: _dt.date, until: _dt.date | None, every: int) -> list[_dt.date]:
    """The dates from ``first`` to ``until`` (included) every ``every`` days."""
    if until is None:
        return [first]
    if every < 1:
        raise EvkatError(f"--every {every} is not a number of days; allowed: 1 or more")
    if until < first:
        raise EvkatError(f"--until {until} is before --date {first}; allowed: a later date")
    dates = [first + _dt.timedelta(days=i) for i in range(0, (until - first).days + 1, every)]
    if len(dates) > MAX_NIGHTS:
        raise EvkatError(f"{len(dates)} nights from {first} to {until}: too many; allowed: at "
                         f"most {MAX_NIGHTS} (use a larger --every)")
    return dates


def run(args) -> int:
    from pathlib import Path

    from .. import files
    from ..night import plots, report
    from ..night.service import events
    from .common import night_from_args, now_from_args, sky_from_args

    if getattr(args, "measured", None):
        return _run_measured(args)
    first = parse_date(args.date)
    until = parse_date(args.until, "--until")
    if until is not None and first is None:
        raise EvkatError("--until needs --date (the first night)")
    out = Path(args.output) if args.output else None
    if out is not None:
        if out.suffix.lower() not in plots.FORMATS:
            raise EvkatError(f"-o {args.output!r}: allowed extensions: "
                             + ", ".join(plots.FORMATS))
        files.check_writable(out)  # before any curve is computed
    site, first_night = night_from_args(args)  # tonight by the GPS receiver's clock with --gps
    dates = nights(first_night.date, until, args.every)
    if out is None:
        name = report.slug(site.name or f"{site.latitude:.3f}_{site.longitude:.3f}")
        span = f"{dates[0]:%Y-%m-%d}" + (f"-to-{dates[-1]:%Y-%m-%d}" if len(dates) > 1 else "")
        out = files.check_writable(f"zenith-{name}-{span}.png")
    curves = []
    for d in dates:
        n = first_night if d == first_night.date else events(site, date=d)
        # Ozone follows the season night by night unless it was given (the service's default).
        curves.append(sky_from_args(args, n).curve)
    if len(curves) == 1:
        fig = plots.zenith_figure(curves[0], now=now_from_args(args)[0])
    else:
        fig = plots.nights_figure(curves)
    plots.save_figure(fig, out, plots.zenith_metadata(*curves))
    print(out)
    return 0


def _run_measured(args) -> int:
    """``--measured LOG``: the log's readings over the predicted curve, night by night."""
    from pathlib import Path

    from .. import files
    from ..night import comparison
    from ..night.comparison_plots import measured_figure
    from ..night.plots import FORMATS, figure_metadata, save_figure
    from .common import location_from_args
    from .sqm_compare import _read

    if args.until is not None:
        raise EvkatError("--measured draws the log's own nights: --until does not apply "
                         "(use --date for one night)")
    date = parse_date(args.date)
    log = _read(args.measured)
    given = args.site is not None or args.lat is not None or args.gps is not None
    site = location_from_args(args) if given else None
    place = comparison.log_place(log, *((site.latitude, site.longitude, site.height_m)
                                      if site else (None, None, None)))
    tz = (site.tz if site and site.tz else None) or log.meta.timezone or "UTC"
    if args.visibility is not None or args.altitude is not None:
        raise EvkatError("--measured takes --turbidity and --ozone for the air; not "
                         "--visibility or --altitude (the log's place sets the height)")
    air = dict(turbidity=args.turbidity or 3.0, model=args.model)
    if args.ozone is not None:
        air["ozone_du"] = args.ozone
    darkness = darkness_from_args(args)
    cols = comparison.compare_log(log, *place, **darkness, **air)
    out = Path(args.output or f"zenith-measured-{Path(args.measured).name.split('.')[0]}.png")
    if out.suffix.lower() not in FORMATS:
        raise EvkatError(f"-o {out}: allowed extensions: " + ", ".join(FORMATS))
    files.check_writable(out)
    fig = measured_figure(cols, *place, tz=tz, fov_deg=log.meta.field_of_view,
                          dates=None if date is None else [date], **darkness, **air,
                          title=log.meta.location_name or str(args.measured))
    save_figure(fig, out, figure_metadata(f"SQM readings of {args.measured} over the predicted "
                                          f"zenith", args.model))
    print(out)
    return 0
