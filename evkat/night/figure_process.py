"""The report's zenith figure drawn in a second Python process (:class:`FigureProcess`).

A later ``evkat tonight`` is Python-bound throughout: matplotlib's import (0.25 s) and the
figure's drawing (0.26 s) on one side, numba's set-up, the night's sky and the 16 previews on
the other. In a second process the figure's half runs on another core while this one works.
The second process imports no numba and no sky model (the curve's class is in
:mod:`evkat.night.curve`, the conversion in :mod:`evkat.sky.photometry`), so it costs only a
second interpreter and numpy, 0.14 s of CPU: wall time 1.32 -> 0.90 s on an idle two-core
machine, and still less with one or both cores busy with other work (1.39 -> 1.23 s, 3.03 ->
2.55 s; docs/performance.md, "Later runs, fifth pass"). So it is started wherever this process
may run on two cores (:func:`spare_core`). This module imports nothing heavy itself, so the
process can be started first.
"""

from __future__ import annotations

from pathlib import Path


class FigureProcess:
    """A second Python process that draws the report's zenith figure while this one renders
    the previews: ``with FigureProcess() as figure: ... write_report(..., figure=figure)``.

    Started early (before the night's sky is computed), it imports matplotlib meanwhile
    (0.25 s), then draws the curve :meth:`submit` sends it (0.26 s) and returns the PNG's
    bytes, the same bytes :func:`evkat.night.plots.figure_png` makes here. The process never
    touches the report's folder: this one writes the file. Where no process can be started
    (no ``sys.executable``, a frozen application), where this one may use a single core
    (:func:`spare_core`), or where it fails, :meth:`result` is None and the figure is drawn
    here, as without it. Leaving the block ends the process (killed if still running).
    """

    #: Seconds :meth:`result` waits for the figure before drawing it here instead.
    TIMEOUT_S = 120.0

    def __init__(self):
        import subprocess
        import sys

        self._proc = self._sender = None
        self._started = False
        if not sys.executable or getattr(sys, "frozen", False) or not spare_core():
            return  # on one core a second process only adds its start-up
        # The same evkat as this process's, whatever the child's sys.path would find first.
        root = str(Path(__file__).resolve().parent.parent.parent)
        code = ("import sys; r = sys.argv[1]; r in sys.path or sys.path.insert(0, r); "
                "from evkat.night.figure_process import serve; sys.exit(serve())")
        try:
            self._proc = subprocess.Popen([sys.executable, "-c", code, root],
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL)
        except OSError:
            self._proc = None
        self._started = self._proc is not None

    @property
    def started(self) -> bool:
        """Whether a second process was started (it may have ended since)."""
        return self._started

    def submit(self, curve, **kw) -> bool:
        """Send the process ``curve`` and :func:`~evkat.night.plots.zenith_figure`'s keywords
        (written by a thread while this one goes on); False if there is no process to draw it
        or a job was sent already."""
        import pickle
        import threading

        if self._proc is None or self._sender is not None:
            return False
        try:
            job = pickle.dumps((curve, kw), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):
            self.close()
            return False
        # The job (about 130 kB) is more than a pipe holds, and the process reads it only once
        # its imports are done: a thread writes it, so that this one goes on meanwhile.
        stdin, self._proc.stdin = self._proc.stdin, None  # communicate() only reads
        self._sender = threading.Thread(target=_send, args=(stdin, job), daemon=True)
        self._sender.start()
        return True

    def result(self) -> bytes | None:
        """The PNG's bytes once drawn; None if the process failed or took over
        :attr:`TIMEOUT_S` (then it is ended)."""
        import subprocess

        if self._proc is None:
            return None
        try:
            if self._sender is not None:
                self._sender.join(self.TIMEOUT_S)
            png, _ = self._proc.communicate(timeout=self.TIMEOUT_S)
        except (subprocess.TimeoutExpired, OSError, ValueError):
            self.close()
            return None
        ok = self._proc.returncode == 0 and png.startswith(b"\x89PNG\r\n\x1a\n")
        self._proc = None
        return png if ok else None

    def close(self) -> None:
        """End the process (killed if it is still running) and reap it."""
        proc, self._proc = self._proc, None
        if proc is not None:
            if proc.poll() is None:
                proc.kill()  # the sender, if still writing, then fails and ends
            try:
                proc.communicate()
            except (OSError, ValueError):
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def spare_core() -> bool:
    """Whether a second process has a core besides this one's: this process may run on two or
    more (:func:`_cores`). Not the load average: the second process costs 0.14 s of CPU, and
    a later ``evkat tonight`` was faster with it at every load measured, both cores busy with
    other work included (docs/performance.md, "Later runs, fifth pass")."""
    return _cores() >= 2


def _cores() -> int:
    """The cores this process may run on: its affinity where the system says (else all),
    fewer where its control group caps its CPU time (a container run with ``--cpus 1`` sees
    every core of the host but may use one: a second process would share that one)."""
    import math
    import os

    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    quota = cpu_quota()
    return cores if quota is None else max(1, min(cores, math.ceil(quota)))


def cpu_quota(root: Path = Path("/sys/fs/cgroup"), table: Path = Path("/proc/self/cgroup")):
    """The CPUs' worth of time this process's control group and its parents allow (cgroup v2
    ``cpu.max``, v1 ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us``), the smallest along the
    way; None where there is no cap or no such files (not Linux)."""
    try:
        lines = table.read_text().splitlines()
    except OSError:
        return None
    caps = []
    for line in lines:
        try:
            _, controllers, path = line.split(":", 2)
        except ValueError:
            continue
        if controllers == "":  # v2: one hierarchy
            folders, read = [root], _v2_quota
        elif "cpu" in controllers.split(","):  # v1: the cpu controller's own hierarchy
            folders, read = [root / controllers, root / "cpu"], _v1_quota
        else:
            continue
        for base in folders:
            parts = [p for p in path.strip("/").split("/") if p]
            for depth in range(len(parts), -1, -1):  # the group itself, then its parents
                cap = read(base.joinpath(*parts[:depth]))
                if cap is not None:
                    caps.append(cap)
    return min(caps) if caps else None


def _v2_quota(folder: Path):
    try:
        quota, period = (folder / "cpu.max").read_text().split()
        if quota == "max":
            return None
        quota, period = int(quota), int(period)
    except (OSError, ValueError):
        return None
    return quota / period if quota > 0 and period > 0 else None


def _v1_quota(folder: Path):
    try:
        quota = int((folder / "cpu.cfs_quota_us").read_text())
        period = int((folder / "cpu.cfs_period_us").read_text())
    except (OSError, ValueError):
        return None
    return None if quota <= 0 or period <= 0 else quota / period


def _send(stdin, data: bytes) -> None:
    try:
        with stdin:
            stdin.write(data)
    except (OSError, ValueError):  # the process ended: result() says so
        pass


def serve() -> int:
    """The second process of :class:`FigureProcess` (its ``main``): read one pickled
    ``(curve, keywords)`` from stdin, write :func:`evkat.night.plots.zenith_figure`'s PNG to
    stdout.

    matplotlib (0.25 s) is imported before the job arrives, while the first process is still
    computing the curve. Stdout carries the PNG only: anything else printed goes to stderr.
    End of input before a job (the first process needed no figure) exits 0.
    """
    import os
    import pickle
    import sys

    from .plots import figure_png, zenith_figure, zenith_metadata

    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    try:
        curve, kw = pickle.load(sys.stdin.buffer)
    except EOFError:
        return 0
    out.write(figure_png(zenith_figure(curve, **kw), zenith_metadata(curve)))
    out.close()
    # Done: nothing is left to flush, and the interpreter's teardown (matplotlib's modules)
    # would keep the first process waiting in communicate() for longer.
    os._exit(0)
