"""A device the server reads in the background (:class:`Watcher`), so no request ever waits on
it: the GPS receiver (:mod:`evkat.web.gps`) and the Sky Quality Meter (:mod:`evkat.web.sqm`)."""

from __future__ import annotations

import threading

from ..errors import EvkatError


class Watcher:
    """A daemon thread that calls :meth:`_poll` every ``interval`` seconds until :meth:`stop`.

    A poll that raises :class:`EvkatError` or ``OSError`` (a device unplugged, a garbled
    reply) keeps the thread going: its message's first line becomes ``_error`` (under
    ``_lock``, with :meth:`_failed` called there too) until a poll succeeds and clears it.
    """

    def __init__(self, kind: str, port: str, interval: float):
        self.port, self.interval = port, float(interval)
        self._lock = threading.Lock()
        self._error = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"{kind} {port}", daemon=True)

    def start(self):
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()

    def _poll(self) -> None:
        """One reading of the device; stores it (and sets ``_error`` to None) under ``_lock``."""
        raise NotImplementedError

    def _failed(self) -> None:
        """What a failed poll records besides ``_error`` (called under ``_lock``)."""

    def _run(self):
        while not self._stop.is_set():
            try:
                self._poll()
            except (EvkatError, OSError) as exc:
                with self._lock:
                    self._error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                    self._failed()
            self._stop.wait(self.interval)
