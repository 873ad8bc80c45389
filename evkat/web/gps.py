"""The server's serial GPS receiver, read in the background so no request ever waits on it.

``evkat serve --gps PORT`` starts a :class:`GpsWatcher`: a daemon thread that asks
:func:`evkat.devices.gps.read_fix` for a fix, keeps the latest one (or the latest error, as one line),
and asks again every ``interval`` seconds. ``/api/gps`` reports :meth:`GpsWatcher.state`.
"""

from __future__ import annotations

from datetime import datetime, timezone

from .watcher import Watcher


class GpsWatcher(Watcher):
    """Latest fix from a serial GPS receiver on ``port``, refreshed in a background thread."""

    def __init__(self, port: str, *, baud: int | None = None, interval: float = 10.0,
                 timeout: float = 60.0, reader=None):
        if reader is None:
            from ..devices.gps import read_fix as reader
        super().__init__("gps", port, interval)
        self.baud, self.timeout = baud, timeout
        self._read = reader
        self._fix = None
        self._updated = None

    def _poll(self):
        fix = self._read(self.port, baud=self.baud, timeout=self.timeout)
        with self._lock:
            self._fix, self._error = fix, None
            self._updated = datetime.now(timezone.utc)

    def _failed(self):
        self._updated = datetime.now(timezone.utc)

    def state(self) -> dict:
        """``{"port", "fix": Fix.as_dict() or None, "error": text or None, "checked": ISO time}``."""
        with self._lock:
            fix, error, updated = self._fix, self._error, self._updated
        out = {"port": self.port, "fix": None, "error": error,
               "checked": updated.isoformat(timespec="seconds") if updated else None}
        if fix is not None:
            out["fix"] = fix.as_dict()  # the one JSON form of a fix, as `evkat gps --json`
        elif error is None:
            out["error"] = f"waiting for a fix from {self.port}"
        return out

