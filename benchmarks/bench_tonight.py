"""How long tonight takes: the night's zenith curve, the report's parts, and `evkat tonight`.

    PYTHONPATH=. python benchmarks/bench_tonight.py [--runs N] [--cli-runs M] [--first-runs K]
    PYTHONPATH=. python benchmarks/bench_tonight.py --phases-only [--first-runs K]

Prints medians (and minima) of repeated runs. The curve is timed warm (after one call has
loaded astropy's tables and compiled nothing else); the command is timed as a user meets it:
a fresh `python -m evkat tonight` process, start-up and imports included, writing its report
into a temporary folder; then as a user meets it the first time, with an empty numba cache;
each also as a plain `pip install .` runs it (scipy and cffi, which numba imports when they are
installed, hidden), and with the report's figure drawn in a second process (whatever the cores) and
in the command's own (evkat.night.figure_process); then the imports that make up its start-up,
each alone; then where one later and one first run of the command go: CPU time by phase in a fresh process (the imports,
the night's events, the sky and the curve, the figure, the previews, ...) and, for the first
run, numba's compilation time for each kernel (``--phases-only``: this part alone).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

def timed(func, runs):
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        func()
        out.append(time.perf_counter() - t)
    return statistics.median(out), min(out)

def line(label, med_min, unit="ms", scale=1e3):
    med, lo = med_min
    print(f"{label:<52} median {med * scale:8.1f} {unit}   min {lo * scale:8.1f} {unit}")

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--cli-runs", type=int, default=5)
    ap.add_argument("--first-runs", type=int, default=2,
                    help="runs of `evkat tonight` with an empty numba cache")
    ap.add_argument("--site", default="greenwich")
    ap.add_argument("--date", default="2026-12-14")
    ap.add_argument("--phases-only", action="store_true",
                    help="only the phase breakdowns of a later and a first run")
    a = ap.parse_args()
    if a.phases_only:
        phases(a, dict(os.environ, PYTHONPATH=str(REPO)))
        return

    from evkat.night import plots, twilight
    from evkat import sky
    from evkat.astro.ephemeris import night as night_of
    from evkat.night.report import previews, render_previews
    from evkat.astro.sites import get_site

    site = get_site(a.site)
    date = dt.date.fromisoformat(a.date)
    night = night_of(site, date=date)
    curve = twilight.zenith_curve(site, night=night)  # warm-up: astropy tables, zone data
    print(f"site {site}, night of {date}: {len(curve)} samples of 1 min; "
          f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")

    line("night's events (evkat.astro.ephemeris.night)", timed(lambda: night_of(site, date=date), a.runs))
    line("zenith curve: Sun positions + model (warm)",
         timed(lambda: twilight.zenith_curve(site, night=night, ozone_du=300.0), a.runs))
    times = twilight.sample_times(*twilight.night_window(night))
    line("  of which Sun positions", timed(lambda: twilight.sun_at(site, times), a.runs))
    el = curve.sun_elevation
    line("  of which sky.zenith_luminance", timed(lambda: sky.zenith_luminance(90 - el), a.runs))
    line("zenith figure drawn and saved as PNG", timed(
        lambda: plots.save_figure(plots.zenith_figure(curve), tmp / "z.png"), max(3, a.runs // 3)))
    events = previews(site, night)
    line(f"sky previews ({len(events)} events x panorama + fisheye, PNG)", timed(
        lambda: render_previews(tmp, events, turbidity=3.0, ozone_du=300.0, altitude_km=0.0),
        max(3, a.runs // 3)))

    env = dict(os.environ, PYTHONPATH=str(REPO))
    # CPU time (user + system) depends much less on what else the machine is running.
    command_rows(a, env, ["-m", "evkat"], f"`evkat tonight` with report, wall ({a.cli_runs} runs)",
                 "`evkat tonight` with report, CPU user+system")
    # The same without scipy and cffi, as `pip install .` leaves it (neither is a dependency of
    # evkat; pvlib and cryptography bring them into the test environment): numba imports
    # scipy.linalg (0.16 s) and cffi's C parser (0.11 s) whenever they are installed.
    command_rows(a, env, ["-c", _PLAIN], "the same without scipy and cffi, wall",
                 "the same without scipy and cffi, CPU")
    # The report's figure drawn in a second process, and in the command's own
    # (evkat.night.figure_process: the command starts the second one wherever it may use two
    # cores, so on such a machine the rows above are the first kind).
    for label, code in (("in a second process", _TWO_PROCESSES),
                        ("in the same process", _ONE_PROCESS)):
        command_rows(a, env, ["-c", code], f"the same, the figure {label}, wall",
                     f"the same, the figure {label}, CPU")
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import evkat.cli"], check=True, env=env)
    print(f"{'(python start-up + import evkat.cli alone)':<52} {time.perf_counter() - t:8.2f} s")

    # The first run after installing: numba compiles the kernels into an empty cache folder
    # (EVKAT_CACHE_DIR; NUMBA_CACHE_DIR too, for a tree whose cache does not read it).
    for label, start in (("", ["-m", "evkat"]), (" without scipy, cffi", ["-c", _PLAIN])):
        command_rows(a, env, start, f"first `evkat tonight`{label}, empty cache, wall "
                     f"({a.first_runs})", f"first `evkat tonight`{label}, empty cache, CPU",
                     first=True)

    # Where a later run's start-up goes: each import alone in a fresh process, CPU time.
    for label, code in (("python start-up alone", "pass"), ("import numpy", "import numpy"),
                        ("import astropy.time", "import astropy.time"),
                        ("import numba", "import numba"),
                        ("import the model, evkat.sky.paper (kernels built on first use)",
                         "import evkat.sky.paper"),
                        ("evkat.sky + first zenith_luminance (cache)",
                         "import evkat.sky; evkat.sky.zenith_luminance(96.0)"),
                        ("the same without scipy and cffi", _PLAIN_CODE
                         + "import evkat.sky; evkat.sky.zenith_luminance(96.0)"),
                        ("import evkat.pictures.render", "import evkat.pictures.render"),
                        ("import matplotlib.figure", "import matplotlib.figure")):
        cpu = sorted(run_cpu([sys.executable, "-c", code], env)[1] for _ in range(3))[1]
        print(f"{'  ' + label + ', CPU (median of 3)':<52} {cpu * 1e3:8.0f} ms")
    phases(a, env)


def phases(a, env):
    """Where one later run (after one that fills the cache) and ``a.first_runs`` first runs
    (empty numba cache) of `evkat tonight` go, each in a fresh process (:func:`_phases_child`)."""
    argv = ["tonight", "--site", a.site, "--date", a.date]
    subprocess.run([sys.executable, "-m", "evkat", *argv, "-o", str(tmp / "warm")], check=True,
                   env=env, stdout=subprocess.DEVNULL)
    runs = [("later run", env)]
    caches = [tempfile.mkdtemp(dir=tmp) for _ in range(a.first_runs)]
    runs += [(f"first run {i + 1}, empty cache", dict(env, EVKAT_CACHE_DIR=c, NUMBA_CACHE_DIR=c))
             for i, c in enumerate(caches)]
    for i, (label, run_env) in enumerate(runs):
        print(f"{label}: CPU by phase, one fresh process (load {os.getloadavg()[0]:.2f})")
        subprocess.run([sys.executable, __file__, "--child-phases", *argv, "-o",
                        str(tmp / f"phases-{i}")], check=True, env=run_env)


def _phases_child(argv):
    """Run `evkat *argv` in this process, timing in CPU (user + system) the imports it needs and
    the command's phases (functions wrapped by name), and numba's compilation of each kernel;
    print them. Phases nest: the report's figure and previews are inside write_report."""
    import functools
    import importlib

    start = time.process_time()
    rows = []

    def timed_import(label, *names):
        t = time.process_time()
        for name in names:
            importlib.import_module(name)
        rows.append((f"import {label}", time.process_time() - t))

    timed_import("numpy", "numpy")
    timed_import("evkat.cli (argparse, the commands' parsers)", "evkat.cli")
    # evkat.sky loads its modules at first use (PEP 562): the model is evkat.sky.paper.
    timed_import("numba + the model (evkat.sky.paper)", "numba", "evkat.sky.paper")
    timed_import("the night service (ephemeris, ERFA)", "evkat.night.service")
    import importlib.util

    # matplotlib is the figure's process's where there is one: this process never imports it.
    one_process = importlib.util.find_spec("evkat.night.figure_process") is None  # older trees
    if one_process:
        timed_import("matplotlib (evkat.night.plots)", "evkat.night.plots")
    timed_import("the report, renderer, objects, Pillow", "evkat.night.report",
                 "evkat.pictures.render", "evkat.pictures.objects", "PIL.Image")
    for module, name in (("evkat.commands.common", "night_from_args"),
                         ("evkat.commands.common", "sky_from_args"),
                         ("evkat.jit", "target_ready"),  # numba's CPU target, at the first kernel
                         ("evkat.night.report", "write_report"),
                         ("evkat.night.plots", "zenith_figure"), ("evkat.night.plots", "save_figure"),
                         ("evkat.night.report", "render_previews"),
                         ("evkat.night.timelapse", "night_objects"),
                         ("evkat.pictures.render", "panorama"), ("evkat.pictures.render", "fisheye"),
                         ("evkat.night.timelapse", "label_image"),
                         ("evkat.pictures.output", "save")):
        if module == "evkat.night.plots" and not one_process:
            continue
        mod = importlib.import_module(module)
        func = getattr(mod, name, None)
        if func is None:  # an older tree (an A/B run against a base commit)
            continue

        def wrapper(*args, _func=func, _label=f"{module.rsplit('.', 1)[-1]}.{name}", **kw):
            t = time.process_time()
            try:
                return _func(*args, **kw)
            finally:
                rows.append((_label, time.process_time() - t))

        setattr(mod, name, functools.wraps(func)(wrapper))
        # Modules that imported the name before it was wrapped (``from .x import name``).
        for other in ("evkat.night.report", "evkat.commands.tonight"):
            if other in sys.modules and getattr(sys.modules[other], name, None) is func:
                setattr(sys.modules[other], name, getattr(mod, name))

    from numba.core import event

    compiles, stack = [], []

    class Compiles(event.Listener):
        def on_start(self, ev):
            stack.append(time.process_time())

        def on_end(self, ev):
            t = time.process_time() - stack.pop()
            if not stack:  # only the outermost: a kernel's callees are in its time
                d = ev.data.get("dispatcher")
                compiles.append((getattr(getattr(d, "py_func", None), "__qualname__", str(d)), t))

    event.register("numba:compile", Compiles())
    # The report's figure is drawn by a second process (evkat.night.figure_process, started
    # here whatever the cores): how long this one waits for it at the end (wall time),
    # and the CPU time it took.
    waits = []
    try:
        from evkat.night import figure_process
    except ImportError:  # an older tree: the figure is drawn in this process
        figure_process = None
    if figure_process is not None:
        figure_process.spare_core = lambda: True  # the second process whatever the cores
        FigureProcess = figure_process.FigureProcess
        result = FigureProcess.result

        def waited(self, _result=result):
            t = time.perf_counter()
            try:
                return _result(self)
            finally:
                waits.append(time.perf_counter() - t)

        FigureProcess.result = waited
    from evkat.cli import main

    with contextlib.redirect_stdout(io.StringIO()):
        status = main(argv)
    assert status == 0, status
    if waits:
        kids = resource.getrusage(resource.RUSAGE_CHILDREN)
        rows.append(("the figure's process, CPU (beside this one)", kids.ru_utime + kids.ru_stime))
        rows.append(("  waiting for it at the end, wall time", waits[0]))
    totals = {}
    for label, t in rows:
        n, s = totals.get(label, (0, 0.0))
        totals[label] = (n + 1, s + t)
    for label, (n, s) in totals.items():
        print(f"  {label + (f' ({n} calls)' if n > 1 else ''):<58} {s * 1e3:7.0f} ms")
    if compiles:
        print(f"  {'numba compiling, all kernels':<58} {sum(t for _, t in compiles) * 1e3:7.0f} ms")
        for name, t in sorted(compiles, key=lambda c: -c[1]):
            print(f"    {name:<56} {t * 1e3:7.0f} ms")
    print(f"  {'total CPU (after the interpreter started)':<58} "
          f"{(time.process_time() - start) * 1e3:7.0f} ms")


# A Python that cannot import scipy or cffi (None in sys.modules makes the import fail), to
# measure `evkat tonight` as a plain install runs it.
_PLAIN_CODE = "import sys; sys.modules['scipy'] = sys.modules['cffi'] = None; "
_PLAIN = (_PLAIN_CODE + "import runpy; sys.argv[0] = 'evkat'; "
          "runpy.run_module('evkat', run_name='__main__', alter_sys=True)")
# A Python whose sys.executable is empty: evkat.night.figure_process.FigureProcess then starts
# no second process and the report's figure is drawn in the command's own; and one in which
# the second process is started whatever the cores.
_RUN = "sys.argv[0] = 'evkat'; runpy.run_module('evkat', run_name='__main__', alter_sys=True)"
_ONE_PROCESS = "import sys, runpy; sys.executable = ''; " + _RUN
_TWO_PROCESSES = ("import sys, runpy, evkat.night.figure_process as f; "
                  "f.spare_core = lambda: True; " + _RUN)


def command_rows(a, env, start, wall_label, cpu_label, first=False):
    """``python START tonight --site ... -o FOLDER`` run ``a.cli_runs`` times (``first``:
    ``a.first_runs`` times, each with an empty numba cache folder), each in a fresh process
    writing its report to a new folder: a row of its wall and one of its CPU seconds (median
    and minimum)."""
    walls, cpus = [], []
    for _ in range(a.first_runs if first else a.cli_runs):
        out = Path(tempfile.mkdtemp(dir=tmp)) / "report"
        cmd = [sys.executable, *start, "tonight", "--site", a.site, "--date", a.date, "-o", str(out)]
        if first:
            with tempfile.TemporaryDirectory() as cache:
                wall, cpu = run_cpu(cmd, dict(env, EVKAT_CACHE_DIR=cache, NUMBA_CACHE_DIR=cache))
        else:
            wall, cpu = run_cpu(cmd, env)
        walls.append(wall)
        cpus.append(cpu)
    line(wall_label, (statistics.median(walls), min(walls)), "s", 1.0)
    line(cpu_label, (statistics.median(cpus), min(cpus)), "s", 1.0)


def run_cpu(cmd, env, cwd=None):
    """(wall, CPU user+system) seconds of one child process (``cwd``: its folder)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=cwd, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child-phases"]:
        _phases_child(sys.argv[2:])
        sys.exit()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        main()
