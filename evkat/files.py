"""Writing output files: checked before the work, never left half-written, failures in one line.

Every writer of the program (pictures, figures, CSV, the report folder, time-lapse videos, and
later logs) goes through this module:

- :func:`check_writable` runs before the work starts: the folder exists and takes a new file
  (a real probe, since root passes every permission check but not a read-only mount), the path
  is not a folder, not under ``/proc`` or ``/sys``, and the disk is not full.
- :func:`atomic_path` gives a temporary name in the target's folder; the caller writes it by
  name (any library can), and on success the file is flushed to disk (``fsync``) and renamed
  over the target. On any error the temporary file is removed and an :class:`OSError` becomes
  an :class:`~evkat.errors.EvkatError` with errno's meaning ("no space left on device").
- :func:`atomic_folder` does the same for a folder of files (tonight's report).

Temporary files are created with mode 0666 and folders 0777, less the umask, as ``open`` and
``mkdir`` would: the output's permissions are the user's usual ones. A target that is a
symbolic link is followed: the file or folder it points to is replaced and the link is kept.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import threading
from pathlib import Path

from .errors import EvkatError

#: Kernel interfaces that look like folders but never hold output files.
KERNEL_TREES = (Path("/proc"), Path("/sys"))

#: The signals that end a command like Ctrl-C does: the CLI turns them into an exception
#: (:class:`evkat.cli.Terminated`). Those a system lacks (Windows has no SIGHUP) are left out.
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))
#: What the last step of writing a file holds off (:func:`_stops_held`): those and Ctrl-C.
_STOPS = (signal.SIGINT,) + STOP_SIGNALS


def reason(exc: OSError) -> str:
    """errno's meaning, in lower case ("no space left on device"), or the error's own text."""
    if exc.errno:
        text = os.strerror(exc.errno)
        return text[:1].lower() + text[1:]
    return str(exc) or type(exc).__name__


def _target(path) -> Path:
    # Follow a symbolic link, so that the file it points to is replaced and the link stays.
    p = Path(path)
    return Path(os.path.realpath(p)) if p.is_symlink() else p


def _temp_name(target: Path, suffix: str) -> Path:
    # Hidden, unique, in the same folder (so the rename is atomic); short enough for NAME_MAX.
    return target.with_name(f".{target.name[:200]}.{secrets.token_hex(4)}{suffix}")


def _fsync(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(path: Path) -> None:
    # Makes a rename durable; some file systems cannot fsync a folder, which is no error.
    try:
        _fsync(path, directory=True)
    except OSError:
        pass


@contextlib.contextmanager
def _stops_held():
    """A stop signal's Python handler waits until the block ends (then runs, raising there).

    Python runs a signal's handler in the main thread at the next bytecode after the system call
    it arrived during: one that raises (Ctrl-C, the CLI's SIGTERM/SIGHUP) just after ``os.open``
    created a file, before the code that removes it, would leave that file behind. Blocking
    the signal (``pthread_sigmask``) is not enough: with another thread running (tqdm's monitor,
    a server's workers) the kernel hands the signal to that thread, and Python still runs the
    handler in the main thread. So the handlers themselves are swapped for one that notes the
    signal. Other threads are never interrupted by a handler: nothing to hold there.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    handlers = {s: signal.getsignal(s) for s in _STOPS}
    handlers = {s: h for s, h in handlers.items() if callable(h)}  # not SIG_DFL, SIG_IGN
    for s in handlers:
        signal.signal(s, lambda signum, frame: caught.append((signum, frame)))
    try:
        yield
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        if caught:
            signum, frame = caught[0]
            handlers[signum](signum, frame)


def check_writable(path, *, folder: bool = False, need_bytes: int = 1) -> Path:
    """``path`` as a Path if a file (``folder=False``) or a folder (``folder=True``) can be
    written there, else :class:`EvkatError` saying why in one line.

    Checked: not under ``/proc`` or ``/sys``; a file path is not an existing folder (nor a
    device or pipe), a folder path is not an existing file; the parent folder exists and a new
    file can be created in it (tried for real, then removed); at least ``need_bytes`` bytes are
    free on its disk (root may use the blocks reserved for it).
    """
    shown = repr(str(path))
    p = Path(path)
    real = Path(os.path.realpath(p))
    for tree in KERNEL_TREES:
        if real == tree or tree in real.parents:
            raise EvkatError(f"cannot write {shown}: {tree} holds the kernel's interfaces, not "
                             "files; allowed: a path in an ordinary folder")
    if real.is_dir():
        if not folder:
            raise EvkatError(f"cannot write {shown}: it is a folder; allowed: a file name")
    elif real.exists():
        if folder:
            raise EvkatError(f"cannot write {shown}: it is a file; allowed: a folder")
        if not real.is_file():
            raise EvkatError(f"cannot write {shown}: it is not a regular file (a device, pipe "
                             "or socket); allowed: a file name")
    parent = real.parent
    if not parent.exists():
        raise EvkatError(f"cannot write {shown}: folder {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise EvkatError(f"cannot write {shown}: {str(parent)!r} is not a folder")
    probe = _temp_name(real, ".probe")
    try:
        with _stops_held():  # a stop between creating and removing the probe would leave it
            os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
            os.unlink(probe)
    except OSError as exc:
        raise EvkatError(f"cannot write {shown}: folder {str(parent)!r}: {reason(exc)}") from None
    st = os.statvfs(parent)
    root = getattr(os, "geteuid", lambda: -1)() == 0
    free = (st.f_bfree if root else st.f_bavail) * st.f_frsize
    if free < need_bytes:
        raise EvkatError(f"cannot write {shown}: no space left on device ({free} bytes free "
                         f"in {str(parent)!r})")
    return p


#: The real paths of the temporary folders atomic_folder is filling (their files are fsynced
#: together before the folder is put in place).
_FILLING: set[str] = set()


def _as_evkat(path, exc: OSError) -> EvkatError:
    return EvkatError(f"cannot write {str(path)!r}: {reason(exc)}")


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path beside ``path`` to write; renamed onto ``path`` when the block ends.

    >>> with atomic_path("sky.fits") as tmp:          # doctest: +SKIP
    ...     hdul.writeto(tmp, overwrite=True)

    The file exists (empty, mode 0666 less the umask) when the block starts. On success it is
    fsynced and renamed over ``path``, then the folder is fsynced; on any exception (an
    interrupt too) it is removed. An :class:`OSError` is raised as :class:`EvkatError`.
    Inside a folder that :func:`atomic_folder` is filling the two fsyncs are left to it (it
    fsyncs every file before the folder is put in place): 16 previews' 32 fsyncs cost
    ``evkat tonight`` 0.3 s.
    """
    target = _target(path)
    durable = os.path.realpath(target.parent) not in _FILLING
    tmp = _temp_name(target, ".tmp")
    made = False
    try:
        with _stops_held():  # made and known to be, or neither: a stop then leaves nothing
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            made = True
        yield tmp
        if durable:
            _fsync(tmp)
        os.replace(tmp, target)
        if durable:
            _fsync_folder(target.parent)
    except OSError as exc:
        raise _as_evkat(path, exc) from None
    finally:
        if made:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through :func:`atomic_path`; returns ``Path(path)``."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
    return Path(path)


@contextlib.contextmanager
def atomic_folder(path):
    """A temporary folder beside ``path`` to fill; put in place of ``path`` when the block ends.

    An existing ``path`` (which the caller has checked may be replaced) is moved aside, the new
    folder renamed in and the old one deleted; if that fails the old one is put back. On any
    exception the temporary folder is removed and ``path`` is left as it was. The folder's
    files are fsynced before the swap. An :class:`OSError` is raised as :class:`EvkatError`.
    """
    target = _target(path)
    tmp = _temp_name(target, ".tmp")
    old = None
    filling = os.path.realpath(tmp)
    _FILLING.add(filling)
    try:
        os.mkdir(tmp, 0o777)  # in the try: a stop signal just after it still removes the folder
        yield tmp
        for entry in os.scandir(tmp):
            if entry.is_file(follow_symlinks=False):
                _fsync(Path(entry.path))
        _fsync_folder(tmp)
        if target.exists():
            old = _temp_name(target, ".old")
            os.replace(target, old)
        os.replace(tmp, target)
        _fsync_folder(target.parent)
    except BaseException as exc:
        if old is not None and not target.exists():
            os.replace(old, target)  # put the earlier folder back
            old = None
        if isinstance(exc, OSError):
            raise _as_evkat(path, exc) from None
        raise
    finally:
        _FILLING.discard(filling)
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
