"""``evkat tonight``: the night's events at a site — sunset, twilights, solar midnight,
sunrise, the Moon — as a table or one JSON object."""

from __future__ import annotations

import contextlib
import gc
from pathlib import Path

from .common import (add_atmosphere_arguments, add_darkness_arguments, add_display_arguments,
                     add_json_argument, add_location_arguments, add_model_argument,
                     night_from_args, now_from_args, print_json, sky_from_args)


def register(subparsers):
    p = subparsers.add_parser(
        "tonight", help="tonight's sunset, twilights, sunrise and Moon at a site",
        description="The events of the night that begins on the evening of --date (default: "
                    "tonight, the night whose darkness has not ended yet): sunset, "
                    "civil/nautical/astronomical dusk and dawn, solar midnight, sunrise, "
                    "moonrise/moonset and the Moon's phase, dark time (the Sun 18° down and "
                    "the Moon down) and the darkest zenith (Sun, Moon, natural glow and the "
                    "site's artificial light).")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--date", metavar="YYYY-MM-DD",
                      help="the evening the night begins on (default: tonight, the night whose "
                           "darkness has not ended yet)")
    when.add_argument("--time", metavar="ISO",
                      help="the night that is tonight at this moment (ISO 8601; without an "
                           "offset in the site's zone; default now)")
    add_location_arguments(p)
    add_json_argument(p)
    add_tonight_arguments(p)
    p.set_defaults(func=run)


def run(args):
    result, report = tonight(args)
    if args.json:
        print_json({**result.as_dict(), "report": str(report / "index.html") if report else None})
    else:
        print(result)
        if report:
            print(f"  {'report':<18} {report / 'index.html'}")
    return 0


def add_tonight_arguments(parser) -> None:
    """The sky model, atmosphere and site-darkness options and -o/--no-report, for ``evkat
    tonight``."""
    add_model_argument(parser)
    add_atmosphere_arguments(parser)
    add_darkness_arguments(parser)
    g = parser.add_argument_group("report")
    g.add_argument("-o", "--output", metavar="FOLDER",
                   help="the report folder (default evkat-tonight-<site>-<date>)")
    g.add_argument("--no-report", dest="report", action="store_false",
                   help="print the table only, write no report")
    add_display_arguments(parser, labels=False)


def tonight(args):
    """For ``evkat tonight``: the night (:class:`evkat.night.service.NightSky`) the arguments
    ask for and, unless --no-report, its report; returns (night, report folder or None).
    Every check runs before anything is written."""
    from ..night.figure_process import FigureProcess

    # With a second core, the report's figure is drawn in a second process, started first:
    # it imports matplotlib while this one imports numba and computes the night's sky. It
    # writes nothing; leaving the block ends it, also after a refused argument.
    try:
        return _tonight(args, FigureProcess() if args.report else contextlib.nullcontext())
    finally:
        gc.unfreeze()  # what _long_lived froze: collected as before from here on


def _tonight(args, figure_process):
    with figure_process as figure:
        with _long_lived():
            from ..night.report import check_target, default_folder, moon_rows, write_report

        site, events = night_from_args(args)
        target = None
        if args.report:
            folder = Path(args.output) if args.output else default_folder(site, events.date)
            target = check_target(folder)
        with _long_lived():  # numba's CPU target and the loaded kernels
            result = sky_from_args(args, events)
            if target is not None and not getattr(figure, "started", False):
                from ..night import plots  # noqa: F401 - matplotlib, for the figure drawn here
        if target is not None:
            # "Now" as tonight's date was chosen: the GPS receiver's time with --gps.
            write_report(target, site=site, night=result.events, curve=result.curve,
                         air=result.air, now=now_from_args(args)[0],
                         moon_rows=moon_rows(result.events), dark_windows=result.dark_windows,
                         darkness=result.darkness, display=getattr(args, "display", "paper"),
                         seen=result.seen, figure=figure)
    return result, target


@contextlib.contextmanager
def _long_lived():
    """A block that makes objects living as long as the process (the modules numba and the model
    import, numba's CPU target, the loaded kernels: some 300,000): no garbage collection while
    it runs, and what it made is frozen out of the collector's later passes (``gc.freeze``).

    CPython's collector walks every object it tracks on each full pass, three of them while a
    later ``evkat tonight`` runs: 88-94 ms of its 131-142 ms of collecting; 4-8 ms with the
    imports, numba's set-up and (where the figure is drawn here) matplotlib's import in it.
    :func:`tonight` unfreezes at its end, so a caller in the same process (a test) collects as
    before afterwards.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if was:
            gc.enable()
