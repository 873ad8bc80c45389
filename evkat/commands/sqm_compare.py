"""``evkat sqm compare LOG`` and ``evkat sqm annotate FILES... --out OUT``: a meter's logged
readings beside the whole-night-sky prediction (:mod:`evkat.night.comparison`).

    evkat sqm compare 20190428_193528_AK06E436.dat --sqm-dark 21.2 --csv cork.csv --plot cork.png
    evkat sqm annotate ../shared/data/sqm/cork-2019 --out cork.parquet
"""

from __future__ import annotations

import json
import sys

from ..errors import EvkatError


def _darkness(p) -> None:
    """The site's darkness and the sky model of the predictions."""
    from .common import add_darkness_arguments, add_model_argument

    add_darkness_arguments(p, "--sqm-dark")
    add_model_argument(p)


def _place(p) -> None:
    g = p.add_argument_group("place (default: the log header's position)")
    g.add_argument("--site", metavar="NAME", help="a built-in site: key, name or part of it")
    g.add_argument("--lat", type=float, metavar="DEG", help="latitude, degrees north")
    g.add_argument("--lon", type=float, metavar="DEG", help="longitude, degrees east")
    g.add_argument("--alt", type=float, metavar="M", help="height above sea level, metres")


def register(subparsers) -> None:
    c = subparsers.add_parser(
        "compare", help="a log's readings beside the prediction, and a summary by class",
        description="Each reading of an SQM log beside the predicted zenith brightness (Sun, "
                    "Moon, natural glow, the site's artificial light, over the meter's field "
                    "of view), the Sun's and Moon's elevations, the Moon's illuminated "
                    "fraction and whether the sky was clear (from the readings alone); then "
                    "the median and spread of measured − predicted for twilight, moonless and "
                    "moonlit night.")
    c.add_argument("log", nargs="+", metavar="LOG",
                   help="an SQM log (.dat, IDA or Unihedron; or CSV); several logs (e.g. a "
                        "logger's nights, one file each) are compared together")
    _place(c)
    _darkness(c)
    c.add_argument("--csv", metavar="OUT", help="write the readings' columns to this CSV")
    c.add_argument("--json", action="store_true",
                   help="print the summary (and the log's facts) as JSON")
    c.add_argument("--plot", metavar="OUT.png",
                   help="plot measured and predicted over each night (PNG, SVG or PDF)")
    c.set_defaults(func=run_compare)

    a = subparsers.add_parser(
        "annotate", help="the compare columns for every reading of an archive (Parquet/CSV)",
        description="The compare columns, with the file's name, for every reading of every "
                    "log in FILES_OR_FOLDERS (folders searched for .dat, .csv, gzipped or "
                    "not), in parallel on Dask: its local scheduler on every core, or a Dask "
                    "cluster with --scheduler. Needs the 'scale' extra (pip install "
                    "'evkat[scale]').")
    a.add_argument("paths", nargs="+", metavar="FILES_OR_FOLDERS")
    a.add_argument("--out", required=True, metavar="OUT",
                   help="output file: .parquet (Parquet), anything else CSV")
    _place(a)
    _darkness(a)
    a.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler's address, e.g. tcp://10.0.0.5:8786 (default: Dask's "
                        "local scheduler, every core of this machine)")
    a.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: one per core)")
    a.add_argument("--quiet", action="store_true", help="no progress bar")
    a.set_defaults(func=run_annotate)


def _given_place(args):
    """(lat, lon, h) the options give, or (None, None, None) for the log header's."""
    from .common import location_from_args

    given = args.site is not None or args.lat is not None or args.lon is not None
    if not given:
        if args.alt is not None:
            raise EvkatError("--alt goes with --lat/--lon or --site")
        return None, None, None
    args.gps = args.tz = None
    site = location_from_args(args)
    return site.latitude, site.longitude, site.height_m


def _read(path):
    from ..devices.sqm import read_log

    log = read_log(path, errors="report")
    for bad in log.bad_rows[:5]:
        print(f"evkat sqm: {path}: set aside {bad}", file=sys.stderr)
    if len(log.bad_rows) > 5:
        print(f"evkat sqm: {path}: {len(log.bad_rows) - 5} more bad rows set aside",
              file=sys.stderr)
    if not len(log):
        raise EvkatError(f"SQM log {path}: no readings")
    return log


def run_compare(args) -> int:
    import numpy as np

    from .. import files
    from ..night import comparison

    for opt in ("csv", "plot"):
        if getattr(args, opt):
            files.check_writable(getattr(args, opt))
    logs = [_read(p) for p in args.log]
    given = _given_place(args)
    parts = [comparison.compare_log(g, *given, sqm=args.sqm, bortle=args.bortle, model=args.model)
             for g in logs]            # clear spells log by log, as annotate finds them
    cols = {k: np.concatenate([c[k] for c in parts]) for k in comparison.COLUMNS}
    order = np.argsort(cols["utc"], kind="stable")
    cols = {k: v[order] for k, v in cols.items()}
    log = logs[0]
    place = comparison.log_place(log, *given)
    rows = comparison.summary(cols)
    if args.csv:
        files.write_bytes(args.csv, csv_bytes(cols))
    if args.plot:
        from ..night.comparison_plots import scatter_figure
        from ..night.plots import figure_metadata, save_figure

        save_figure(scatter_figure(cols, title=log.meta.location_name or args.log[0]),
                    args.plot, figure_metadata(f"SQM readings of {', '.join(args.log)} against "
                                               f"the prediction", args.model))
    n = int(len(cols["utc"]))
    facts = {"logs": list(args.log), "readings": n,
             "bad_rows": sum(len(g.bad_rows) for g in logs),
             "clear": int(np.count_nonzero(cols["clear"])),
             "latitude": place[0], "longitude": place[1], "height_m": place[2],
             "fov_deg": log.meta.field_of_view, "model": args.model, "sqm_dark": args.sqm,
             "bortle": args.bortle, "classes": rows}
    if args.json:
        print(json.dumps(facts))
        return 0
    what = args.log[0] if len(logs) == 1 else f"{len(logs)} logs"
    print(f"{what}: {n} readings, {facts['clear']} in clear spells; "
          f"{place[0]:.4f}, {place[1]:.4f}, {place[2]:.0f} m; field of view "
          f"{log.meta.field_of_view}°; {args.model} model")
    print("measured − predicted over the clear readings (mag/arcsec²):")
    print(f"  {'class':<16}{'count':>7}{'median':>9}{'spread':>9}")
    for r in rows:
        if r["count"]:
            print(f"  {r['class']:<16}{r['count']:>7}{r['median']:>+9.2f}{r['spread']:>9.2f}")
        else:
            print(f"  {r['class']:<16}{0:>7}{'—':>9}{'—':>9}")
    for out in (args.csv, args.plot):
        if out:
            print(out)
    return 0


def csv_bytes(cols) -> bytes:
    """The compare columns as CSV (:data:`evkat.night.comparison.COLUMNS`): UTC to the
    millisecond with a Z, magnitudes to 0.001, elevations to 0.001°, the fraction to 0.0001,
    clear as 0/1."""
    import numpy as np

    from ..night.comparison import COLUMNS

    utc = np.char.add(np.datetime_as_string(cols["utc"], unit="ms"), "Z")
    fields = [utc] + [np.char.mod(fmt, cols[k]) for k, fmt in (
        ("measured_mag", "%.2f"), ("predicted_mag", "%.3f"), ("sun_elevation", "%.3f"),
        ("moon_elevation", "%.3f"), ("moon_illuminated", "%.4f"))]
    fields.append(cols["clear"].astype(int).astype(str))
    lines = [",".join(COLUMNS)] + [",".join(r) for r in zip(*fields)]
    return ("\n".join(lines) + "\n").encode()


def run_annotate(args) -> int:
    from ..night.archive import annotate

    if args.workers is not None and args.workers < 1:
        raise EvkatError(f"--workers {args.workers}: allowed 1 or more")
    n = annotate(args.paths, args.out, place=_given_place(args), sqm=args.sqm,
                 bortle=args.bortle, scheduler=args.scheduler, workers=args.workers,
                 progress=not args.quiet, model=args.model)
    print(f"{args.out}: {n} readings", file=sys.stderr)
    return 0
