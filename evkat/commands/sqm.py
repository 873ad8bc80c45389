"""``evkat sqm``: live readings from a Sky Quality Meter, logged in the IDA format, with the
predicted zenith brightness for that moment and place beside each.

The meter is an SQM-LU on a serial port or an SQM-LE at ``socket://HOST:10001``. Every
``--every`` the meter is asked for a reading (``rx``); the reading, the time and the
prediction are printed (text, or one JSON object per line with ``--json``) and, with
``--log``, appended to an IDA "Community Standard Skyglow Data Format 1.0" log (created with a
full header from the meter's ``ix``/``cx`` replies and the place; an existing log is continued
after its last row). Ctrl-C stops after the reading in progress is written: no row is lost.

The prediction (:func:`predicted_zenith_mag`) is the whole night sky's
(:func:`evkat.night.prediction.zenith_prediction`: Sun, Moon, natural glow, and the site's
artificial light from ``--sqm-dark``/``--bortle``) averaged over the meter's 20° beam.

Sub-commands on logs (:mod:`evkat.commands.sqm_compare`): ``evkat sqm compare LOG`` (each
reading beside its prediction, a summary by class) and ``evkat sqm annotate FILES... --out``
(the same columns for an archive, in parallel on Dask).
"""

from __future__ import annotations

import datetime as _dt
import json
import signal
import sys
import time

from ..errors import EvkatError
from ..limits import PREDICTION_MODEL
from .common import (add_darkness_arguments, add_location_arguments, add_model_argument,
                     darkness_from_args, location_from_args, now_from_args)
from .gps import duration

#: What :func:`predicted_zenith_mag` includes, said beside every prediction.
PREDICTION = "Sun, Moon, natural glow and the site's artificial light, over a 20° beam"
PREDICTION_KEY = "night-sky"
#: A Unihedron SQM-L/LU/LE's field of view (FWHM of its angular response, degrees; the Cork
#: logger's header says 20): the live prediction's beam.
FOV_DEG = 20.0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sqm", help="live readings from a Sky Quality Meter (SQM-LU/LE), logged, beside the "
                    "prediction",
        description="Read a Unihedron Sky Quality Meter every --every and print each reading "
                    "with the predicted zenith brightness for that moment and place; with "
                    "--log, append the readings to an IDA-format .dat log. PORT is a serial "
                    "device (SQM-LU, 115200 baud) or socket://HOST:10001 (SQM-LE). Stop with "
                    "Ctrl-C.")
    p.add_argument("--port", metavar="PORT",
                   help="serial device or pyserial URL of the meter (live readings; needed "
                        "unless a sub-command is given)")
    p.add_argument("--every", default="60s", metavar="DURATION",
                   help="time between readings, e.g. 30s, 5m (default 60s)")
    p.add_argument("--log", metavar="FILE.dat",
                   help="append readings to this IDA-format log (created if missing)")
    p.add_argument("--count", type=int, metavar="N",
                   help="stop after N readings (default: until Ctrl-C)")
    p.add_argument("--timeout", default="5s", metavar="DURATION",
                   help="how long to wait for each reply (default 5s)")
    p.add_argument("--cover-offset", type=float, default=0.0, metavar="MAG",
                   help="the housing cover's offset in mag/arcsec² for the log header "
                        "(default 0)")
    p.add_argument("--supplier", default="", metavar="TEXT",
                   help="data supplier for the log header")
    p.add_argument("--json", action="store_true", help="print one JSON object per reading")
    add_location_arguments(p)
    add_darkness_arguments(p, "--sqm-dark")
    add_model_argument(p)
    p.set_defaults(func=run)
    from . import sqm_compare

    sqm_compare.register(p.add_subparsers(dest="sqm_action", metavar="{compare,annotate}",
                                          title="sub-commands on logs"))


def predicted_zenith_mag(time_utc, latitude, longitude, height_m=0.0, *, sqm=None, bortle=None,
                         fov_deg=FOV_DEG, turbidity=3.0, ozone_du=None,
                         model=PREDICTION_MODEL):
    """Predicted zenith sky brightness, mag/arcsec², for numpy datetime64 UTC times at a place,
    as a zenith meter of field of view ``fov_deg`` (FWHM, degrees) reads it.

    The whole night sky: :func:`evkat.night.prediction.zenith_prediction` (Sun, Moon, natural
    glow, and artificial light from the site's ``sqm``/``bortle``; neither: none), averaged
    over the meter's beam (:func:`evkat.night.prediction.beam_directions`), in the sky
    ``model`` ("paper" or "measured").

    Returns (mag, sun_elevation_deg) as float arrays of the times' shape.
    """
    import numpy as np

    from ..night.prediction import zenith_prediction

    p = zenith_prediction(np.asarray(time_utc, dtype="datetime64[ns]"), latitude, longitude,
                          height_m, sqm=sqm, bortle=bortle, fov_deg=fov_deg,
                          turbidity=turbidity, ozone_du=ozone_du, model=model)
    return np.asarray(p.mag, dtype=float), p.sun_elevation


class _Outage:
    """Says once on stderr that the meter has gone (a reopen failed), and when it is back."""

    def __init__(self, port):
        self.port = port
        self.since = None

    def __call__(self, meter) -> None:
        if self.since is None:
            self.since = time.monotonic()
            print(f"evkat sqm: the meter on {self.port} is gone: reconnecting (Ctrl-C to stop)",
                  file=sys.stderr, flush=True)

    def over(self) -> None:
        if self.since is not None:
            print(f"evkat sqm: the meter is back after {time.monotonic() - self.since:.0f} s",
                  file=sys.stderr, flush=True)
            self.since = None


class _Stop:
    """Ctrl-C sets a flag instead of interrupting: the reading in progress is finished and
    written, then the loop ends."""

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self):
        try:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        except ValueError:            # not the main thread: leave Ctrl-C as it is
            self._previous = None
        return self

    def _handle(self, signum, frame):
        if self.requested:            # a second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)

    def sleep_until(self, when: float) -> None:
        while not self.requested and time.monotonic() < when:
            time.sleep(min(0.1, max(0.0, when - time.monotonic())))


def _metadata(meter, unit, calibration, first, site, args):
    from .. import SOFTWARE
    from ..devices.sqm import Metadata

    return Metadata(
        device_type=meter.device_type, instrument_id=f"{meter.device_type}-{unit.serial}",
        data_supplier=args.supplier, location_name=site.name, latitude=site.latitude,
        longitude=site.longitude, elevation_m=site.height_m, timezone=site.tz,
        time_synchronization="GPS" if getattr(args, "gps_fix", None) else "computer clock",
        serial_number=str(unit.serial), firmware=unit.firmware,
        cover_offset=args.cover_offset, ix=unit.raw, rx=first.raw, cx=calibration.raw,
        comments=(f"Logged by {SOFTWARE} (evkat sqm)",))


def run(args) -> int:
    import numpy as np

    from ..devices.sqm import LogAppender, Meter

    if args.port is None:
        raise EvkatError("evkat sqm needs --port PORT (live readings from a meter) or a "
                         "sub-command: compare LOG, annotate FILES... --out OUT")
    darkness = darkness_from_args(args)

    every = duration(args.every, "--every")
    timeout = duration(args.timeout, "--timeout")
    if args.count is not None and args.count < 1:
        raise EvkatError(f"--count must be a positive number of readings, not {args.count}")
    site = location_from_args(args)
    now, source = now_from_args(args)
    # With --gps the receiver's clock is the truth; keep its offset from the computer's.
    clock_offset = now - _dt.datetime.now(_dt.timezone.utc) if source == "GPS" \
        else _dt.timedelta(0)
    outage = _Outage(args.port)
    meter = Meter(args.port, timeout=timeout, reconnect_timeout=max(every, 10.0),
                  status=outage)
    log = None
    taken = 0
    out = sys.stdout
    try:
        unit = meter.unit_info()
        calibration = meter.calibration()
        if not args.json:
            print(f"{meter.device_type} serial {unit.serial} (firmware {unit.firmware}) on "
                  f"{args.port}; {site.name} {site.latitude:.4f}, {site.longitude:.4f}, "
                  f"{site.height_m:.0f} m; every {every:g} s", file=out)
            print(f"predicted: {PREDICTION}, {args.model} model", file=out)
        # The first prediction loads the ephemeris and compiles the model's kernels (seconds):
        # do it before the first reading, so the readings keep their schedule.
        predicted_zenith_mag(np.datetime64(now.replace(tzinfo=None), "ms"), site.latitude,
                             site.longitude, site.height_m, model=args.model, **darkness)
        with _Stop() as stop:
            next_at = time.monotonic()
            while not stop.requested and (args.count is None or taken < args.count):
                try:
                    reading = meter.reading()
                except EvkatError as exc:
                    print(f"evkat sqm: no reading: {exc}", file=sys.stderr)
                    next_at = _next_slot(next_at, every)
                    stop.sleep_until(next_at)
                    continue
                utc = _dt.datetime.now(_dt.timezone.utc) + clock_offset
                t = np.datetime64(utc.replace(tzinfo=None), "ms")
                if args.log and log is None:
                    log = LogAppender(args.log, _metadata(meter, unit, calibration, reading,
                                                          site, args))
                if log is not None:
                    log.append(t, reading.mag, temperature=reading.temperature_c,
                               counts=reading.period_counts, frequency=reading.frequency_hz)
                outage.over()
                taken += 1
                predicted, sun = predicted_zenith_mag(t, site.latitude, site.longitude,
                                                      site.height_m, model=args.model,
                                                      **darkness)
                _show(out, args.json, utc, reading, float(predicted), float(sun), args.model)
                next_at = _next_slot(next_at, every)
                if args.count is not None and taken >= args.count:
                    break
                stop.sleep_until(next_at)
    finally:
        meter.close()
        if log is not None:
            log.close()
    where = f", log {args.log} ({log.rows_written} rows written)" if log is not None else ""
    print(f"evkat sqm: {taken} readings{where}", file=sys.stderr)
    return 0


def _next_slot(previous: float, every: float) -> float:
    """The next reading time on the ``every`` grid, skipping slots already past (a slow
    reply or a reconnect must not cause a burst of catch-up readings)."""
    slot = previous + every
    now = time.monotonic()
    if slot < now:
        slot += every * ((now - slot) // every + 1)
    return slot


def _show(out, as_json, utc, reading, predicted, sun_elevation, model):
    stamp = utc.strftime("%Y-%m-%dT%H:%M:%S.") + f"{utc.microsecond // 1000:03d}Z"
    if as_json:
        print(json.dumps({
            "utc": stamp, "mag_arcsec2": reading.mag, "frequency_hz": reading.frequency_hz,
            "period_counts": reading.period_counts, "period_s": reading.period_s,
            "temperature_c": reading.temperature_c, "saturated": reading.saturated,
            "predicted_mag_arcsec2": round(predicted, 3), "prediction": PREDICTION_KEY,
            "model": model,
            "sun_elevation_deg": round(sun_elevation, 3)}), file=out, flush=True)
        return
    flag = "  saturated" if reading.saturated else ""
    print(f"{stamp}  {reading.mag:6.2f} mag/arcsec²  predicted {predicted:6.2f} "
          f"(Sun {sun_elevation:+6.1f}°)  {reading.temperature_c:5.1f} °C{flag}",
          file=out, flush=True)
