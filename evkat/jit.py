"""Where numba keeps Evkat's compiled kernels, and why that cache cannot serve stale code.

numba's own cache (``cache=True``) writes next to the source, into the installed package's
``__pycache__``, and checks each cached function against its own file only. Both are wrong for
Evkat:

- Files written into ``site-packages/evkat/`` outlive ``pip uninstall`` (pip removes only the
  files it installed), and the leftover folder then shadows a later editable install as an
  empty namespace package (``cannot import name '__version__' from 'evkat'``).
- The renderer's loops inline the model's kernels (:func:`evkat.sky.row_F`,
  :func:`evkat.sky.pixel_F`), which live in another file: after an edit to the model alone,
  numba would load the renderer's old machine code with the old equations.

So every compiled function of the package is cached in a user cache folder whose name carries
a hash of the contents of :data:`KERNEL_SOURCES` (the model's kernels and the renderer that
inlines them): any edit to either selects a new, empty folder. Each function's entry is also
stamped with a hash of its own file, so that a kernel in any other file of the package is
recompiled when that file changes, and nothing is ever written into the package. The folder is
``platformdirs.user_cache_dir("evkat")/numba-<hash>`` (``~/.cache/evkat`` on Linux), or under
``$EVKAT_CACHE_DIR`` when that is set. Folders of older sources can be deleted at any time.

Importing this module adds one locator in front of numba's list; it answers only for the files
of this package and leaves every other numba user's caching as it was. It sits at the bottom of
the layers (beside :mod:`evkat.errors`) so that any module with compiled kernels imports it
first (``from .. import jit``), as :mod:`evkat.sky.paper` does.

:func:`lazy` defers a ufunc's building (numba compiles or loads ``vectorize`` and
``guvectorize`` kernels with explicit signatures when the decorator runs) to its first call, so
that importing a module compiles and loads nothing a command does not use.

:func:`target_ready` sets numba's CPU target up before Evkat's first kernel is built, without
the scipy import numba makes there only to probe for BLAS (see its text).

**Kernels compiled at install time.** Compiling every kernel `evkat tonight` uses costs 7–10 s of
CPU, which a user's first run would pay. A wheel built by ``pip install .`` therefore runs the
main commands once at build time (``_build/evkat_build.py``) and carries the cache folder they
filled, read-only, in ``evkat/_kernels/numba-<hash>/`` with a manifest of the numba and numpy it
was compiled with (:func:`ship`). These are files of the wheel, listed in its RECORD, so ``pip
uninstall`` removes them, and nothing is ever written there at run time. When a process first
opens the user cache folder, the shipped entries it lacks are copied into it (:func:`seed`; a few
milliseconds, once), and numba loads them from there as if it had compiled them. Each entry is
still checked by numba as its own are: the numba version, the CPU (its name and features: a
wheel built on another kind of machine is recompiled on the first run) and the function's
bytecode; the source stamps are the files' hashes, so they match wherever the package is
installed. A manifest of another numba or numpy is not copied at all.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import sys
import tempfile
import threading
from pathlib import Path

from numba.core import caching
from numba.core.caching import _CacheLocator

# numba's locator list lives on CacheImpl (numba ≥ 0.58), earlier on _CacheImpl.
_IMPL = getattr(caching, "CacheImpl", None) or caching._CacheImpl

_PACKAGE = Path(__file__).resolve().parent
#: The files whose contents name the cache folder: the models' kernels and the renderer's loops
#: that inline them. A new file whose kernels are inlined into another file's must be added.
KERNEL_SOURCES = ("sky/paper.py", "sky/measured.py", "pictures/render.py")
#: Environment variable that moves the cache (for a read-only home, or to keep it elsewhere).
CACHE_ENV = "EVKAT_CACHE_DIR"


def sources_hash(package: Path = _PACKAGE) -> str:
    """The SHA-256 (hex, first 16 digits) of the contents of :data:`KERNEL_SOURCES`."""
    h = hashlib.sha256()
    for name in KERNEL_SOURCES:
        h.update(name.encode())
        try:
            h.update((package / name).read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """The folder the compiled kernels of the current sources are kept in."""
    base = os.environ.get(CACHE_ENV)
    if not base:
        from platformdirs import user_cache_dir

        base = user_cache_dir("evkat")
    return Path(base) / f"numba-{sources_hash()}"


class KernelCacheLocator(_CacheLocator):
    """numba cache locator for the functions of this package (see the module's text)."""

    def __init__(self, py_func, py_file, path: Path):
        self._lineno = py_func.__code__.co_firstlineno
        self._path = str(path)
        self._stamp = (path.name, _file_hash(os.path.realpath(py_file)))

    def get_cache_path(self):
        return self._path

    def get_source_stamp(self):
        return self._stamp

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not os.path.realpath(py_file).startswith(_PACKAGE_PREFIX):
            return None  # not ours: numba's own locators decide
        folder = _folder()
        # An unwritable cache folder (read-only home) falls back to the temporary folder, never
        # to the package's own folder.
        user = os.getuid() if hasattr(os, "getuid") else os.getlogin()
        for path in (folder, Path(tempfile.gettempdir()) / f"evkat-{user}" / folder.name):
            self = cls(py_func, py_file, path)
            try:
                self.ensure_cache_path()
            except OSError:
                continue
            if path not in _SEEDED:
                _SEEDED.add(path)
                seed(path)
            return self
        return None


#: The folder of the package that carries the kernels compiled when its wheel was built.
SHIPPED = "_kernels"
_MANIFEST = "manifest.json"


def _toolchain() -> dict:
    """What a shipped kernel must have been compiled with, besides what numba checks itself."""
    import numba
    import numpy

    return {"numba": numba.__version__, "numpy": numpy.__version__,
            "python": f"{sys.version_info[0]}.{sys.version_info[1]}"}


def ship(cache: Path, package: Path = _PACKAGE) -> Path:
    """Put the compiled kernels of the cache folder ``cache`` (a ``numba-<hash>`` folder filled
    by running this package's commands) into ``package/_kernels/``, replacing what was there,
    with a manifest of the toolchain (:func:`_toolchain`); for the wheel build only. Returns
    the folder written. A cache folder of other sources than ``package``'s is an error."""
    cache = Path(cache)
    if cache.name != f"numba-{sources_hash(package)}":
        raise ValueError(f"{cache} holds the kernels of other sources than {package}")
    root = package / SHIPPED
    shutil.rmtree(root, ignore_errors=True)
    target = root / cache.name
    target.mkdir(parents=True)
    for f in sorted(cache.iterdir()):
        if f.suffix in (".nbi", ".nbc"):
            shutil.copyfile(f, target / f.name)
    (target / _MANIFEST).write_text(json.dumps(_toolchain(), sort_keys=True))
    return target


def seed(folder: Path, package: Path = _PACKAGE) -> int:
    """Copy into the cache folder ``folder`` the functions' entries that the package's shipped
    kernels have and it lacks (:data:`SHIPPED`; see the module's text), each data file before
    its index, each through a temporary name and a rename, so that another process never reads
    half a file. A function that already has an index in ``folder`` (compiled or seeded
    before) is left as it is. Nothing is copied when no kernels were shipped for these sources
    or they were compiled with another numba or numpy. Returns the number of functions
    seeded; a folder that cannot be written is left to numba (it compiles, as without them)."""
    folder = Path(folder)
    shipped = package / SHIPPED / folder.name
    try:
        manifest = json.loads((shipped / _MANIFEST).read_text())
    except (OSError, ValueError):
        return 0
    if manifest != _toolchain():
        return 0
    try:
        names = os.listdir(shipped)
        have = set(os.listdir(folder))
    except OSError:
        return 0
    seeded = 0
    for index in sorted(n for n in names if n.endswith(".nbi") and n not in have):
        base = index[:-len(".nbi")]
        try:
            for name in sorted(n for n in names if n.startswith(base + ".") and n.endswith(".nbc")):
                _copy_atomically(shipped / name, folder / name)
            _copy_atomically(shipped / index, folder / index)
        except OSError:
            return seeded
        seeded += 1
    return seeded


def _copy_atomically(source: Path, target: Path) -> None:
    # Not evkat.files.atomic_path: that one fsyncs the file and its folder for the user's
    # output; a cache entry needs no durability (numba's own writes have none), and a lost
    # entry is only compiled again.
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".seed-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as out, open(source, "rb") as src:
            shutil.copyfileobj(src, out)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def lazy(decorator):
    """``@lazy(vectorize([...], cache=True))``: the ufunc is built on its first call, not at import.

    numba compiles (or loads from the cache) a ``vectorize``/``guvectorize`` with explicit
    signatures as soon as the decorator is applied: 25 ms each from the cache, 0.1–0.5 s each
    on a first run, paid by every importer whether it uses the kernel or not. The returned
    callable applies ``decorator`` to the function once, on its first call (under a lock, for a
    server's threads), and is that ufunc from then on; ``.ufunc`` builds and returns it. Only
    for ufuncs called from Python: compiled code cannot call it (call the scalar kernel there).
    """
    return functools.partial(_Lazy, decorator)


class _Lazy:
    """See :func:`lazy`."""

    def __init__(self, decorator, func):
        functools.update_wrapper(self, func)
        self._decorator, self._ufunc, self._lock = decorator, None, threading.Lock()

    @property
    def ufunc(self):
        if self._ufunc is None:
            with self._lock:
                if self._ufunc is None:
                    target_ready()
                    self._ufunc = self._decorator(self.__wrapped__)
        return self._ufunc

    def __call__(self, *args, **kwargs):
        ufunc = self._ufunc
        return (self.ufunc if ufunc is None else ufunc)(*args, **kwargs)


def target_ready() -> None:
    """Set numba's CPU target up (once a process), as its first compilation or cache load would,
    but without importing scipy.linalg.

    Setting the target up imports ``numba.np.arraymath``, whose ``_check_blas`` imports
    ``scipy.linalg.cython_blas`` (when scipy is installed) to fix ``_HAVE_BLAS``: 0.2–0.3 s of
    CPU (scipy.linalg, its array-API layer, ``numpy.f2py``), a sixth of a later ``evkat
    tonight``. That flag only chooses how compiled ``np.correlate``/``np.convolve`` multiply
    (BLAS or a loop, as without scipy); Evkat's kernels use neither, and ``np.dot`` or
    ``np.linalg`` in anyone's kernel still import scipy's BLAS when they are compiled. So the
    check is answered "no BLAS" for the set-up only: ``numba.np.linalg.ensure_blas`` is
    replaced while ``numba.np.arraymath`` is imported, under numba's compiler lock (no kernel is
    compiled meanwhile), then put back. ``sys.modules`` is not touched, so another thread's
    ``import scipy`` is never affected. Nothing is done when the target is already set up.
    """
    if "numba.np.arraymath" in sys.modules:
        return
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target
    from numba.np import linalg

    with global_compiler_lock:
        if "numba.np.arraymath" in sys.modules:
            return
        probe = getattr(linalg, "ensure_blas", None)
        if probe is None:  # another numba: let it set its target up its own way
            return
        linalg.ensure_blas = _no_blas
        try:
            cpu_target.target_context.refresh()
        finally:
            linalg.ensure_blas = probe
            arraymath = sys.modules.get("numba.np.arraymath")
            if getattr(arraymath, "ensure_blas", None) is _no_blas:
                arraymath.ensure_blas = probe  # its own name for it, bound at its import


def _no_blas():
    raise ImportError("scipy's BLAS is not probed while Evkat sets numba's CPU target up")


_PACKAGE_PREFIX = os.path.realpath(_PACKAGE) + os.sep
_FOLDER: list[Path] = []
_SEEDED: set[Path] = set()


@functools.lru_cache(maxsize=None)
def _file_hash(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return "<unreadable>"


def _folder() -> Path:
    """:func:`cache_dir`, computed once a process (the sources do not change under it)."""
    if not _FOLDER:
        _FOLDER.append(cache_dir())
    return _FOLDER[0]


if KernelCacheLocator not in _IMPL._locator_classes:
    _IMPL._locator_classes.insert(0, KernelCacheLocator)
