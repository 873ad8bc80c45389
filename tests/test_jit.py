"""evkat.jit: numba's CPU target set up without scipy's BLAS probe, and nothing broken by it."""

import os
import subprocess
import sys

import pytest

_PROBE = """
import sys
from evkat import sky
sky.zenith_luminance(96.0)  # the first kernel: numba's CPU target is set up here
print("scipy.linalg" in sys.modules, "scipy.linalg.cython_blas" in sys.modules)
import numba
import numpy as np
import scipy.linalg


@numba.njit
def dot(a, b):
    return np.dot(a, b)


a = np.arange(6.0).reshape(2, 3)
b = np.array([1.0, -2.0, 0.5])
print(np.array_equal(dot(a, b), a @ b), np.allclose(scipy.linalg.inv(np.eye(2) * 2), 0.5 * np.eye(2)))
"""


def test_the_first_kernel_imports_no_scipy_and_scipy_still_works(tmp_path):
    """A kernel built by Evkat does not import scipy.linalg (numba's BLAS probe, 0.2–0.3 s of a
    later `evkat tonight`), and afterwards scipy.linalg imports and np.dot compiles and agrees
    with numpy in the same process."""
    pytest.importorskip("scipy.linalg")
    env = dict(os.environ, EVKAT_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, check=True,
                         capture_output=True, text=True, timeout=300).stdout.split()
    assert out == ["False", "False", "True", "True"]


# --------------------------------------------------------------------------------------------
# Kernels compiled when the wheel is built (evkat.jit.ship / seed, _build/evkat_build.py)


def _fake_shipped(package, folder_name, toolchain):
    import json

    shipped = package / "_kernels" / folder_name
    shipped.mkdir(parents=True)
    for name, data in (("mod.f-10.py311.nbi", b"index f"), ("mod.f-10.py311.1.nbc", b"data f1"),
                       ("mod.f-10.py311.2.nbc", b"data f2"), ("mod.g-20.py311.nbi", b"index g"),
                       ("mod.g-20.py311.1.nbc", b"data g1")):
        (shipped / name).write_bytes(data)
    (shipped / "manifest.json").write_text(json.dumps(toolchain))
    return shipped


def test_seed_copies_what_the_cache_lacks_and_keeps_what_it_has(tmp_path):
    """The first process copies the shipped entries into the user cache folder; a function the
    folder already has an index for (compiled there) is not touched; no temporary file stays."""
    from evkat import jit

    package, folder = tmp_path / "pkg", tmp_path / "cache" / "numba-0123456789abcdef"
    _fake_shipped(package, folder.name, jit._toolchain())
    folder.mkdir(parents=True)
    (folder / "mod.g-20.py311.nbi").write_bytes(b"compiled here")
    assert jit.seed(folder, package) == 1
    assert sorted(p.name for p in folder.iterdir()) == [
        "mod.f-10.py311.1.nbc", "mod.f-10.py311.2.nbc", "mod.f-10.py311.nbi", "mod.g-20.py311.nbi"]
    assert (folder / "mod.f-10.py311.2.nbc").read_bytes() == b"data f2"
    assert (folder / "mod.g-20.py311.nbi").read_bytes() == b"compiled here"
    assert jit.seed(folder, package) == 0  # nothing left to copy


def test_seed_copies_nothing_from_another_toolchain_or_other_sources(tmp_path):
    """Kernels compiled with another numpy (numba does not check it) are not copied; nor are
    those of other sources (another folder name); an unreadable manifest neither."""
    from evkat import jit

    package, folder = tmp_path / "pkg", tmp_path / "cache" / "numba-0123456789abcdef"
    shipped = _fake_shipped(package, folder.name, dict(jit._toolchain(), numpy="1.0.0"))
    folder.mkdir(parents=True)
    assert jit.seed(folder, package) == 0
    other = tmp_path / "cache" / "numba-fedcba9876543210"
    other.mkdir()
    assert jit.seed(other, package) == 0
    (shipped / "manifest.json").write_text("{not json")
    assert jit.seed(folder, package) == 0
    assert list(folder.iterdir()) == [] and list(other.iterdir()) == []


def test_ship_refuses_a_cache_of_other_sources(tmp_path):
    from evkat import jit

    with pytest.raises(ValueError, match="other sources"):
        jit.ship(tmp_path / "numba-0000000000000000", tmp_path)


def test_a_built_package_runs_its_first_command_without_compiling(tmp_path):
    """The wheel build's step, on a copy of the package: a command run once at build time; then
    in a fresh process with an empty user cache the same command compiles nothing (numba's
    cache log: entries loaded, none saved), draws the same picture, and writes nothing into the
    package."""
    import importlib.util
    import shutil
    from pathlib import Path

    import evkat

    repo = Path(evkat.__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("evkat_build", repo / "_build" / "evkat_build.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)

    lib = tmp_path / "lib"
    shutil.copytree(repo / "evkat", lib / "evkat", ignore=shutil.ignore_patterns("__pycache__"))
    command = ("render", "--sun-elevation", "-4", "--size", "64x16", "-o", str(tmp_path / "a.png"))
    lines = []
    shipped = build.compile_kernels(lib, commands=(command,), log=lines.append)
    assert shipped is not None, lines
    assert shipped.parent == lib / "evkat" / "_kernels" and list(shipped.glob("*.nbi"))
    before = sorted(p.relative_to(lib) for p in lib.rglob("*") if "__pycache__" not in p.parts)

    env = dict(os.environ, PYTHONPATH=str(lib), EVKAT_CACHE_DIR=str(tmp_path / "user"),
               NUMBA_DEBUG_CACHE="1")
    run = subprocess.run([sys.executable, "-m", "evkat", *command[:-1], str(tmp_path / "b.png")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    log = run.stdout + run.stderr
    assert "[cache] data loaded" in log and "[cache] data saved" not in log
    from PIL import Image
    import numpy as np

    assert np.array_equal(np.asarray(Image.open(tmp_path / "a.png")),
                          np.asarray(Image.open(tmp_path / "b.png")))
    after = sorted(p.relative_to(lib) for p in lib.rglob("*") if "__pycache__" not in p.parts)
    assert after == before
