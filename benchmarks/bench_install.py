"""A first `evkat tonight` after `pip install .`: the wheel's shipped kernels at work.

    python benchmarks/bench_install.py [--runs N]

Installs this checkout into a scratch virtual environment exactly as a user's ``pip install
.`` does (the wheel's build compiles the kernels: ``_build/evkat_build.py``; the packages come
from the registry or pip's cache), then runs ``evkat tonight`` from another folder, each time
as a first run (an empty ``EVKAT_CACHE_DIR``) followed by a later run (the same folder). Prints the build time and
the wall and CPU seconds of each run (the CPU of the child process, user + system), and how
many compiled entries each added to the user cache beyond the wheel's (0: nothing compiled). ``EVKAT_SHIP_KERNELS=0``
set for this script builds the wheel without kernels, for comparison.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_tonight import run_cpu  # the same timing of a child process

REPO = Path(__file__).resolve().parent.parent


def child_run(cmd, env, cwd, cache: Path, shipped: set):
    """(wall s, CPU s, entries compiled) of one run (:func:`bench_tonight.run_cpu`): compiled
    are the machine-code files (``*.nbc``) the run added to the user cache beyond those copied
    from the wheel. Counted from the files rather than numba's NUMBA_DEBUG_CACHE log, whose
    printing slows the run."""
    before = _entries(cache)
    wall, cpu = run_cpu(cmd, env, cwd)
    return wall, cpu, len(_entries(cache) - before - shipped)


def _entries(folder: Path) -> set:
    return {p.name for p in folder.glob("*/*.nbc")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3, help="first + later run pairs")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="evkat-bench-install-") as scratch:
        scratch = Path(scratch)
        venv = scratch / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        py = venv / "bin" / "python"
        t = time.perf_counter()
        subprocess.run([str(py), "-m", "pip", "install", "-q", str(REPO)], check=True, cwd=scratch)
        print(f"pip install . (dependencies from pip's cache, the wheel built with its kernels): "
              f"{time.perf_counter() - t:.1f} s wall")
        shipped = list((venv / "lib").glob("python*/site-packages/evkat/_kernels/*/*.nbi"))
        print(f"shipped compiled functions: {len(shipped)}")
        shipped_code = {p.name for p in (venv / "lib").glob(
            "python*/site-packages/evkat/_kernels/*/*.nbc")}
        work = scratch / "work"
        work.mkdir()
        cmd = [str(venv / "bin" / "evkat"), "tonight"]
        rows = {"first": [], "later": []}
        for i in range(args.runs):
            cache = scratch / f"cache-{i}"
            env = dict(os.environ, EVKAT_CACHE_DIR=str(cache))
            env.pop("PYTHONPATH", None)
            env.pop("NUMBA_DEBUG_CACHE", None)
            for kind in ("first", "later"):
                rows[kind].append(child_run(cmd, env, work, cache, shipped_code))
        for kind, runs in rows.items():
            walls, cpus, saved = zip(*runs)
            print(f"{kind:5s} run of `evkat tonight`: wall {' / '.join(f'{w:.2f}' for w in walls)} s "
                  f"(median {statistics.median(walls):.2f}), CPU {' / '.join(f'{c:.2f}' for c in cpus)} s "
                  f"(median {statistics.median(cpus):.2f}); entries compiled {list(saved)}")


if __name__ == "__main__":
    main()
