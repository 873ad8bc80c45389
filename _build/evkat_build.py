"""Evkat's build backend: setuptools', plus the compiled kernels in the wheel.

A first ``evkat tonight`` would otherwise spend 7–10 s of CPU compiling numba kernels. So a
wheel build (``pip install .``, ``pip wheel .``, ``python -m build``) runs Evkat's main commands
once, from the files being packed, into an empty numba cache folder, and packs that folder with
them (``evkat/_kernels/``, see :mod:`evkat.jit`). The commands need Evkat's own dependencies,
so this backend asks the build front end for them too (read from ``pyproject.toml``: one list).

An editable install (``pip install -e .``) ships nothing: its code is the working tree, whose
kernels are compiled on first use as before. ``EVKAT_SHIP_KERNELS=0`` turns the step off. If a
command fails, the wheel is built without kernels (they are only a cache) and the build says
why on its log.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from setuptools import build_meta as _setuptools
from setuptools.command.build_py import build_py as _build_py

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

# The PEP 517 hooks are setuptools', but for the wheel's requirements.
build_sdist = _setuptools.build_sdist
get_requires_for_build_sdist = _setuptools.get_requires_for_build_sdist
prepare_metadata_for_build_wheel = _setuptools.prepare_metadata_for_build_wheel
build_wheel = _setuptools.build_wheel
build_editable = _setuptools.build_editable
get_requires_for_build_editable = _setuptools.get_requires_for_build_editable
prepare_metadata_for_build_editable = _setuptools.prepare_metadata_for_build_editable

#: The commands whose kernels a wheel carries: the main job with its report, and the two
#: pictures `evkat render` draws by default (the report's previews are float pictures toned
#: afterwards; render's 8-bit pictures fuse the tone map into the loops: other kernels).
WARM_COMMANDS = (
    ("tonight",),
    ("render", "--sun-elevation", "-4", "-o", "panorama.png"),
    ("render", "--sun-elevation", "-4", "--projection", "fisheye", "-o", "fisheye.png"),
)


def get_requires_for_build_wheel(config_settings=None):
    """setuptools' requirements and Evkat's own dependencies (the kernels are compiled by
    running Evkat)."""
    with open("pyproject.toml", "rb") as f:
        dependencies = tomllib.load(f)["project"]["dependencies"]
    return list(_setuptools.get_requires_for_build_wheel(config_settings)) + list(dependencies)


def compile_kernels(build_lib: Path, commands=WARM_COMMANDS, log=print) -> Path | None:
    """Run ``commands`` (``python -m evkat ...``) on the package in ``build_lib`` with an empty
    numba cache and ship the cache they filled into it (:func:`evkat.jit.ship`). Returns the
    folder shipped, or None (and logs why) when a command failed."""
    build_lib = Path(build_lib).resolve()
    with tempfile.TemporaryDirectory(prefix="evkat-kernels-") as scratch:
        env = dict(os.environ, EVKAT_CACHE_DIR=str(Path(scratch) / "cache"), MPLBACKEND="Agg",
                   # in front of what the build front end set (its isolated environment)
                   PYTHONPATH=os.pathsep.join(filter(None, (str(build_lib),
                                                            os.environ.get("PYTHONPATH")))))
        start = time.perf_counter()
        for command in commands:
            run = subprocess.run([sys.executable, "-m", "evkat", *command], cwd=scratch, env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if run.returncode:
                last = (run.stderr.strip().splitlines() or ["(no message)"])[-1]
                log(f"evkat: kernels not shipped: `evkat {' '.join(command)}` failed: {last}")
                return None
        ship = subprocess.run(
            [sys.executable, "-c", "from evkat import jit; print(jit.ship(jit.cache_dir()))"], cwd=scratch, env=env,
            capture_output=True, text=True)
        if ship.returncode:
            log(f"evkat: kernels not shipped: {ship.stderr.strip().splitlines()[-1:]}")
            return None
        folder = Path(ship.stdout.strip())
        log(f"evkat: {len(list(folder.glob('*.nbi')))} compiled kernels shipped in "
            f"{folder.relative_to(build_lib)} ({time.perf_counter() - start:.0f} s)")
        return folder


class BuildPy(_build_py):
    """build_py, then (for a wheel) the compiled kernels into the built package."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        # An earlier build's kernels (setuptools reuses build/lib) are never packed again.
        shutil.rmtree(Path(self.build_lib) / "evkat" / "_kernels", ignore_errors=True)
        if os.environ.get("EVKAT_SHIP_KERNELS") == "0":
            return
        compile_kernels(Path(self.build_lib), log=lambda line: self.announce(line, level=2))
