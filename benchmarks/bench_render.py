"""How fast does evkat draw the sky? Prints figures; run from the repository root:

    PYTHONPATH=$PWD python benchmarks/bench_render.py [--runs N]

Everything runs pinned to one core. The two speed anchors of ../shared/bench (a C and a
JavaScript port of the paper's scene/row/pixel scheme, 800×200 Reinhard to 8-bit) run in the
same process tree, side by side, so that their figures and ours share the machine's load: the C
one is built into a temporary folder with gcc, the JavaScript one runs with node; an anchor
whose tool is missing is skipped with a message. Evkat never imports or copies them.

Measured: the 800×200 Reinhard panorama and the 400×400 fisheye to 8-bit (median and minimum
of many renders over a sweep of Sun zenith angles 30°…79°, as the anchors do), the 4096×2048
float HDR panorama and full-sphere environment map (time and peak resident memory, each in a
fresh process), the array path (sky.indicatrix on the same pixels: numpy row terms, the per-pixel kernel as a gufunc) for comparison, float32
against float64 output, and numba's costs: import time, first call with an empty cache
(compilation) and first call with the cache filled; the whole night sky against the Sun-only
picture (``--moonlight-only``: that alone). Last, the measured-sky mode against the paper's,
with where the 800×200 difference goes (the compiled loop alone, the per-picture setup alone)
(``--modes-only``: that alone).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BENCH = REPO.parent / "shared" / "bench"


def pin_one_core():
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return True
    except (AttributeError, OSError):
        return False


def timings(fn, runs):
    out = []
    for i in range(runs):
        t = time.perf_counter()
        fn(i)
        out.append((time.perf_counter() - t) * 1e3)
    return statistics.median(out), min(out)


def c_anchor(width, height, runs):
    src = BENCH / "rendo.c"
    if not src.exists():
        return "skipped: ../shared/bench/rendo.c not found"
    if not shutil.which("gcc"):
        return "skipped: gcc not found"
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "rendo"
        subprocess.run(["gcc", "-O3", "-march=native", "-ffast-math", "-o", str(exe), str(src), "-lm"],
                       check=True, capture_output=True)
        r = subprocess.run([str(exe), str(width), str(height), str(runs)], capture_output=True, text=True)
    return r.stdout.strip()


def js_anchor(width, height, runs):
    src = BENCH / "rendo.js"
    if not src.exists():
        return "skipped: ../shared/bench/rendo.js not found"
    if not shutil.which("node"):
        return "skipped: node not found"
    r = subprocess.run(["node", str(src), str(width), str(height), str(runs)], capture_output=True, text=True)
    return r.stdout.strip()


def anchor_median(line):
    parts = line.split()
    return float(parts[parts.index("median_ms") + 1]) if "median_ms" in parts else None


_CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import numpy as np
from evkat.pictures import render
t_import = time.perf_counter() - t0
what = sys.argv[1]
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
if what == "first":
    render.panorama(60.0, 180.0)
    render.fisheye(60.0, 180.0)
elif what == "hdr":
    img = render.panorama(60.0, 180.0, width=4096, height=2048, tone=None)
elif what == "env":
    img = render.environment_map(60.0, 180.0, width=4096)
elapsed = time.perf_counter() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps(dict(import_s=t_import, elapsed_ms=elapsed * 1e3, peak_mib=peak / 1024,
                      base_mib=base / 1024)))
"""


def child(what, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(REPO), **(env_extra or {}))
    r = subprocess.run([sys.executable, "-c", _CHILD, what], capture_output=True, text=True, env=env)
    if r.returncode:
        raise SystemExit(r.stderr)
    return json.loads(r.stdout)


def moonlight(runs):
    """The whole night sky (Issue 11): the Moon as a second source through the same kernels,
    plus the natural and artificial floor, against the Sun-only render of the same scenes, in
    both models. Two cases: twilight with the Moon up (both sources evaluated; the picture
    faces the Sun, so the Sun's half row is mirrored and the Moon's computed across), and a
    moonlit night (the Sun ≥ 28° down, its weight exactly 0: the Moon alone, mirrored when the
    picture faces it). The two renders of a pair are interleaved, so that they share the
    machine's load."""
    from evkat.pictures import render

    moon = (50.0, 120.0, -11.0)  # a gibbous Moon 40° up, south-east
    print("Whole sky (Moon + night floor) against the Sun-only picture (median / min ms; the "
          "goal ≤ 1.5 is for the panorama):")
    for model in ("paper", "measured"):
        cases = (("800×200, twilight, Sun 6°–16° down, facing the Sun",
                  lambda i, **kw: render.panorama(96.0 + i % 10, 250.0, model=model, **kw)),
                 ("800×200, night, Sun 30°–40° down, facing the Moon",
                  lambda i, **kw: render.panorama(120.0 + i % 10, 250.0, center_azimuth=120.0,
                                                  model=model, **kw)),
                 ("400×400 fisheye, twilight",
                  lambda i, **kw: render.fisheye(96.0 + i % 10, 250.0, model=model, **kw)))
        for label, f in cases:
            f(0), f(0, moon=moon, sqm=20.5)  # warm
            sun, both = [], []
            for i in range(runs):
                t = time.perf_counter()
                f(i)
                sun.append((time.perf_counter() - t) * 1e3)
                t = time.perf_counter()
                f(i, moon=moon, sqm=20.5)
                both.append((time.perf_counter() - t) * 1e3)
            s, b = (statistics.median(sun), min(sun)), (statistics.median(both), min(both))
            print(f"  {model:8s} {label:52s} Sun only {s[0]:6.3f} / {s[1]:6.3f}, with the Moon "
                  f"{b[0]:6.3f} / {b[1]:6.3f}; ratio {b[0] / s[0]:4.2f} (of minima {b[1] / s[1]:4.2f})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="renders per small-picture figure")
    ap.add_argument("--modes-only", action="store_true",
                    help="only the model='measured' against model='paper' figures")
    ap.add_argument("--moonlight-only", action="store_true",
                    help="only the whole-sky (Moon, night floor) against Sun-only figures")
    args = ap.parse_args()
    if args.modes_only or args.moonlight_only:
        pin_one_core()
        sys.path.insert(0, str(REPO))
        print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        return modes(args.runs) if args.modes_only else moonlight(args.runs)
    pinned = pin_one_core()
    sys.path.insert(0, str(REPO))

    print(f"pinned to one core: {pinned}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")

    # numba's own costs, in fresh processes.
    with tempfile.TemporaryDirectory() as cache:
        cold = child("first", {"EVKAT_CACHE_DIR": cache, "NUMBA_CACHE_DIR": cache})
        warm_cache = child("first", {"EVKAT_CACHE_DIR": cache, "NUMBA_CACHE_DIR": cache})
    print(f"import evkat.pictures.render (numpy, numba):            {cold['import_s'] * 1e3:8.0f} ms")
    print(f"first panorama+fisheye, empty numba cache:     {cold['elapsed_ms']:8.0f} ms (compilation)")
    print(f"first panorama+fisheye, numba cache filled:    {warm_cache['elapsed_ms']:8.0f} ms")

    import numpy as np

    from evkat.pictures import render
    from evkat import sky

    render.panorama(60.0, 180.0)
    render.fisheye(60.0, 180.0)
    render.panorama(60.0, 180.0, tone=None)

    runs = args.runs
    c_line = c_anchor(800, 200, runs)
    js_line = js_anchor(800, 200, runs)
    pano = timings(lambda i: render.panorama(30.0 + i % 50, 180.0), runs)
    fish = timings(lambda i: render.fisheye(30.0 + i % 50, 180.0), runs)
    c_line2 = c_anchor(800, 200, runs)  # again after ours: the load may have changed
    js_line2 = js_anchor(800, 200, runs)
    print()
    print("800×200 Reinhard panorama to 8-bit (median / min ms):")
    print(f"  evkat                 {pano[0]:7.3f} / {pano[1]:7.3f}")
    for label, line in (("C -O3 -ffast-math", c_line), ("C (again)", c_line2),
                        ("JavaScript (node)", js_line), ("JavaScript (again)", js_line2)):
        print(f"  {label:22s}{line}")
    cm = [m for m in (anchor_median(c_line), anchor_median(c_line2)) if m]
    jm = [m for m in (anchor_median(js_line), anchor_median(js_line2)) if m]
    if cm:
        print(f"  evkat / C   = {pano[0] / statistics.mean(cm):5.2f}  (goal ≤ 3)")
    if jm:
        print(f"  JS / evkat  = {statistics.mean(jm) / pano[0]:5.1f}  (goal ≥ 5)")
    print(f"400×400 fisheye to 8-bit (median / min ms): {fish[0]:7.3f} / {fish[1]:7.3f}  (goal ≤ 3)")
    moonlight(runs)

    # Stars, planets and the Moon (issue #14): what drawing them adds to a frame, the objects'
    # places for the frame computed beforehand (NightObjects.at, per frame; its night-constant
    # part once), and the display modes.
    from evkat.pictures import objects as ob

    night = ob.NightObjects("2026-03-20T17:00:00Z", "2026-03-21T05:00:00Z", 48.2082, 16.3738, 171.0)
    frame_objs = night.at("2026-03-20T19:30:00Z")  # Moon, Jupiter, Venus… and ~4 000 stars up
    render.panorama(113.6, 299.4, objects=frame_objs)
    render.fisheye(113.6, 299.4, objects=frame_objs)
    t_at = timings(lambda i: night.at("2026-03-20T19:30:00Z"), max(runs // 4, 10))
    pano_bare = timings(lambda i: render.panorama(113.6 + i % 5, 299.4), runs)
    pano_obj = timings(lambda i: render.panorama(113.6 + i % 5, 299.4, objects=frame_objs), runs)
    fish_bare = timings(lambda i: render.fisheye(113.6 + i % 5, 299.4), runs)
    fish_obj = timings(lambda i: render.fisheye(113.6 + i % 5, 299.4, objects=frame_objs), runs)
    print(f"objects: {frame_objs.elevation.size} stars and planets up, Moon "
          f"{'up' if frame_objs.moon else 'down'}; NightObjects.at per frame (median / min ms): "
          f"{t_at[0]:.3f} / {t_at[1]:.3f}")
    print(f"  800×200 panorama with objects: {pano_obj[0]:.3f} / {pano_obj[1]:.3f} ms; bare "
          f"{pano_bare[0]:.3f} / {pano_bare[1]:.3f}; added (medians) {pano_obj[0] - pano_bare[0]:+.3f} ms "
          "(goal ≤ 1)")
    print(f"  400×400 fisheye with objects:  {fish_obj[0]:.3f} / {fish_obj[1]:.3f} ms; bare "
          f"{fish_bare[0]:.3f} / {fish_bare[1]:.3f}; added (medians) {fish_obj[0] - fish_bare[0]:+.3f} ms "
          "(goal ≤ 2)")
    for d in ("camera", "eye"):
        t_d = timings(lambda i: render.panorama(113.6 + i % 5, 299.4, objects=frame_objs, display=d), runs)
        print(f"  800×200 panorama with objects, display={d}: {t_d[0]:.3f} / {t_d[1]:.3f} ms")

    # Where the panorama's time goes.
    scene = sky.scene_terms(60.0)
    vz = np.linspace(0.0, 90.0, 200)
    t_scene = timings(lambda i: sky.scene_terms(60.0), runs)[0]
    t_rows = timings(lambda i: sky.row_terms(scene, vz), runs)[0]
    geo = render._fisheye_geometry(400)
    t_frows = timings(lambda i: sky.row_terms(scene, geo["l"] * 90.0), runs)[0]
    t_loop_rows = timings(lambda i: render._row_arrays(scene, geo["l"] * 90.0), runs)[0]
    print(f"  of which sky.scene_terms {t_scene:.3f} ms; the row terms (sky.row_F) ×{geo['l'].size} "
          f"fisheye radii: in the renderer's row loop {t_loop_rows:.3f} ms")
    print(f"  sky.row_terms (the array API: checks, gufunc, Rows) ×200 rows {t_rows:.3f} ms, "
          f"×{geo['l'].size} radii {t_frows:.3f} ms")

    # The array path for the same 800×200 F (sky.indicatrix on every pixel).
    d = render.panorama_directions(800, 200, center_azimuth=180.0)
    t_np = timings(lambda i: sky.indicatrix(60.0, 90.0 - d.elevation, d.azimuth - 180.0), 10)[0]
    t_f64 = timings(lambda i: render.panorama(60.0, 180.0, tone=None, dtype=np.float64), runs)[0]
    print(f"800×200 float F: sky.indicatrix on every pixel {t_np:.1f} ms; evkat fused loop {t_f64:.3f} ms")

    # Encoding the 800×200 picture: PNG is slower than rendering it.
    from evkat.pictures import output

    img = render.panorama(60.0, 180.0)
    t_png1 = timings(lambda i: output.png_bytes(img), 30)[0]
    t_png6 = timings(lambda i: output.png_bytes(img, compress_level=6), 30)[0]
    print(f"800×200 PNG encoding: png_bytes (zlib level 1) {t_png1:.1f} ms, level 6 (save) {t_png6:.1f} ms")

    # Big float pictures, in fresh processes for their peak memory.
    hdr, env = child("hdr"), child("env")
    t32 = timings(lambda i: render.panorama(60.0, 180.0, width=4096, height=2048, tone=None), 9)[0]
    t64 = timings(lambda i: render.panorama(60.0, 180.0, width=4096, height=2048, tone=None,
                                            dtype=np.float64), 9)[0]
    print()
    print("4096×2048 float HDR (goal ≤ 200 ms, ≤ 1 GiB):")
    print(f"  sky panorama (every row sky), float32: {t32:6.1f} ms median of 9 "
          f"(fresh process {hdr['elapsed_ms']:.1f} ms, peak RSS {hdr['peak_mib']:.0f} MiB, "
          f"{hdr['base_mib']:.0f} MiB before the render)")
    print(f"  sky panorama, float64:                 {t64:6.1f} ms median of 9")
    print(f"  full-sphere environment map, float32:  fresh process {env['elapsed_ms']:.1f} ms, "
          f"peak RSS {env['peak_mib']:.0f} MiB")
    print(f"  C anchor at 4096×2048: {c_anchor(4096, 2048, 9)}")
    modes(runs)


def modes(runs):
    """model="measured" against model="paper" (evkat.sky.measured; goal ≤ 1.2×), the two
    interleaved render by render so that they share the machine's load."""
    from evkat.pictures import render

    cases = {
        "800×200 panorama to 8-bit, θs 30°…79°": lambda i, m: render.panorama(30.0 + i % 50, 180.0, model=m),
        "800×200 panorama to 8-bit, θs 92°…104°, 2 km": lambda i, m: render.panorama(
            92.0 + i % 13, 180.0, altitude_km=2.0, model=m),
        "400×400 fisheye to 8-bit, θs 30°…79°": lambda i, m: render.fisheye(30.0 + i % 50, 180.0, model=m),
        "4096×2048 float32 panorama, θs 60°": lambda i, m: render.panorama(
            60.0, 180.0, width=4096, height=2048, tone=None, model=m),
    }
    print()
    print("model='measured' / model='paper' (median / min ms; goal ≤ 1.2×):")
    for name, f in cases.items():
        n = runs if "4096" not in name else 31  # 9 left its median at the mercy of one busy moment
        for m in ("paper", "measured"):
            f(0, m)  # warm
        t = {"paper": [], "measured": []}
        for i in range(n):
            for m in ("paper", "measured"):
                t0 = time.perf_counter()
                f(i, m)
                t[m].append((time.perf_counter() - t0) * 1e3)
        p, q = statistics.median(t["paper"]), statistics.median(t["measured"])
        print(f"  {name:48s} paper {p:7.3f} / {min(t['paper']):7.3f}   measured {q:7.3f} / "
              f"{min(t['measured']):7.3f}   ratio {q / p:4.2f} (of minima {min(t['measured']) / min(t['paper']):4.2f})")
    mode_parts(runs)


def mode_parts(runs):
    """Where the 800×200 panoramas' difference goes: the compiled loop alone (the pictures'
    lights made beforehand) and the per-picture setup alone (render._lights: the row terms,
    the mode's picture terms), each mode interleaved with the other."""
    import numpy as np

    from evkat import sky
    from evkat.pictures import render

    print("  where it goes, 800×200 (median / min ms):")
    for label, zeniths, H in (("θs 30°…79°", range(30, 80), 0.0),
                              ("θs 92°…104°, 2 km", range(92, 105), 2.0)):
        scenes = [render._scene(float(z), H, 3.0, 300.0, sky.EARTH) for z in zeniths]
        rel_az, vz = render._panorama_axes(800, 200, 1.0, 180.0, float(scenes[0].dip))
        cos_dphi = np.cos(np.radians(rel_az))
        out = np.empty((200, 800, 3), np.uint8)

        def lights(s, m):  # as panorama() calls it for a toned picture without objects
            try:
                return render._lights(s, vz, m, None, None, None, 3.0, 300.0, sky.EARTH, True,
                                      scene_used=False)
            except TypeError:  # an older tree, whose _lights always returned the scene
                return render._lights(s, vz, m, None, None, None, 3.0, 300.0, sky.EARTH, True)

        made = {m: [lights(s, m) for s in scenes] for m in ("paper", "measured")}

        def loop(i, m):
            sun, moon, floor, lobe, _ = made[m][i % len(scenes)]
            render._panorama_loop(out, True, 2, 300.0, 0.0, True, sun, cos_dphi, True, moon,
                                  cos_dphi, floor, lobe)

        for part, f in (("loop", loop), ("setup", lambda i, m: lights(scenes[i % len(scenes)], m))):
            t = {"paper": [], "measured": []}
            for i in range(runs):
                for m in t:
                    t0 = time.perf_counter()
                    f(i, m)
                    t[m].append((time.perf_counter() - t0) * 1e3)
            p, q = (statistics.median(t[m]) for m in ("paper", "measured"))
            print(f"    {label:20s} {part:6s} paper {p:6.3f} / {min(t['paper']):6.3f}   measured "
                  f"{q:6.3f} / {min(t['measured']):6.3f}   difference of minima "
                  f"{min(t['measured']) - min(t['paper']):6.3f}")


if __name__ == "__main__":
    main()
