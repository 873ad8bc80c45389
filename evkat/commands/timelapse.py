"""``evkat timelapse``: the sky from one moment to another as an animated GIF or an MP4.

    evkat timelapse --from sunset --to "astronomical dusk" --step 1min -o dusk.gif
    evkat timelapse --site NAME --date 2026-06-21 --from 21:00 --to 23:30 --view fisheye -o sol.mp4
"""

from __future__ import annotations



def register(subparsers) -> None:
    from .common import (add_atmosphere_arguments, add_darkness_arguments, add_display_arguments,
                         add_location_arguments, add_model_argument, limited)

    p = subparsers.add_parser(
        "timelapse", help="render the sky over a span of the night as a GIF or MP4",
        description="Render the sky from --from to --to every --step, with a clock on each "
                    "frame. --from/--to take an event (sunset, civil dusk, nautical dusk, "
                    "astronomical dusk, solar midnight, astronomical dawn, nautical dawn, civil "
                    "dawn, sunrise), an ISO 8601 time (site time unless it has an offset) or "
                    "HH:MM.")
    add_location_arguments(p)
    p.add_argument("--date", metavar="YYYY-MM-DD",
                   help="the night that starts that evening (default tonight: the night whose "
                        "darkness has not ended)")
    p.add_argument("--from", dest="start", default="sunset", metavar="WHEN",
                   help="first frame: an event, a time or HH:MM (default sunset)")
    p.add_argument("--to", dest="end", default="astronomical dusk", metavar="WHEN",
                   help="last frame (default astronomical dusk)")
    p.add_argument("--step", default="1min", help="time between frames, e.g. 30s, 1min, 5min "
                                                  "(default 1min)")
    p.add_argument("--view", choices=("panorama", "fisheye"), default="panorama",
                   help="panorama facing the Sun (default) or fisheye looking up")
    p.add_argument("--azimuth", type=limited("center_azimuth"), metavar="DEG",
                   help="panorama centre azimuth (default: the Sun's at the first frame)")
    p.add_argument("--width", type=int, default=800, help="panorama width, px (default 800)")
    p.add_argument("--height", type=int, default=200, help="panorama height, px (default 200)")
    p.add_argument("--size", type=int, default=400, help="fisheye size, px (default 400)")
    p.add_argument("--fps", type=limited("fps"), default=12.0,
                   help="frames per second, 0.1…100 (default 12)")
    p.add_argument("--no-clock", dest="clock", action="store_false",
                   help="leave the clock off the frames")
    add_model_argument(p)
    add_atmosphere_arguments(p)
    add_darkness_arguments(p)
    add_display_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="the video: .gif (Pillow) or .mp4 (needs ffmpeg on the PATH)")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from ..night import timelapse as tl
    from ..night.service import darkness
    from .common import air_from_args, night_from_args

    # Everything that can be wrong is checked before the first frame is rendered.
    out = tl.check_video_path(args.output)
    if args.view == "panorama":
        tl.check_frame_size(out, args.width, args.height)
    else:
        tl.check_frame_size(out, args.size, args.size)
    step = tl.parse_step(args.step)
    site, night = night_from_args(args)  # tonight by the GPS receiver's clock with --gps
    start = tl.parse_when(args.start, night, name="start")
    end = tl.parse_when(args.end, night, name="end")
    times = tl.frame_times(start, end, step)
    air = air_from_args(args, site, night.solar_midnight)
    dark = darkness(site, sqm=args.sqm, bortle=args.bortle)
    frames = tl.render_frames(
        site, times, view=args.view, width=args.width, height=args.height, size=args.size,
        center_azimuth=args.azimuth, turbidity=air.turbidity, ozone_du=air.ozone_du,
        altitude_km=air.altitude_km, clock=args.clock, sqm=dark.sqm, display=args.display,
        labels=args.labels, model=args.model)
    from .. import SOFTWARE

    recorded = {"software": SOFTWARE, "model": args.model, "site": site.name,
                "latitude": site.latitude, "longitude": site.longitude,
                "start": times[0].isoformat(timespec="seconds"),
                "end": times[-1].isoformat(timespec="seconds"), "step": args.step,
                "view": args.view, "turbidity": float(air.turbidity),
                "ozone_du": float(air.ozone_du), "altitude_km": float(air.altitude_km)}
    if dark.sqm is not None:
        recorded["sqm"] = float(dark.sqm)
    tl.write_video(out, tl.with_progress(frames, len(times)), fps=args.fps, metadata=recorded)
    print(f"{out}: {len(times)} frames, {times[0]:%H:%M} to {times[-1]:%H:%M %Z} every "
          f"{args.step}", file=sys.stdout)
    return 0
