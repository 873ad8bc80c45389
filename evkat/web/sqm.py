"""The server's Sky Quality Meter, read in the background so no request ever waits on it.

``evkat serve --sqm PORT`` starts an :class:`SqmWatcher`: a daemon thread that asks the meter
(:class:`evkat.devices.sqm.Meter`, which reconnects a replugged meter itself) for a reading
every ``interval`` seconds and keeps the last :data:`KEEP` readings (a long night at one a
minute), or the latest error as one line. ``/api/sqm`` reports :meth:`SqmWatcher.state`; the
live page draws the readings on its night plot.
"""

from __future__ import annotations

import collections
from datetime import datetime, timezone

from .watcher import Watcher

#: Readings kept: 24 hours at one a minute.
KEEP = 1440


class SqmWatcher(Watcher):
    """Readings from a meter on ``port``, taken every ``interval`` seconds in a thread."""

    def __init__(self, port: str, *, interval: float = 60.0, timeout: float = 5.0,
                 meter=None):
        if meter is None:
            from ..devices.sqm import Meter

            meter = Meter(port, timeout=timeout, reconnect_timeout=max(interval, 10.0))
        super().__init__("sqm", port, interval)
        self._meter = meter
        self._readings = collections.deque(maxlen=KEEP)
        self._device = None

    def stop(self):
        """Stop the thread, wait for its last reading, and close the meter."""
        super().stop()
        if self._thread.is_alive():
            self._thread.join(timeout=self.interval + 10.0)
        self._meter.close()

    def _poll(self):
        if self._device is None:
            unit = self._meter.unit_info()
            self._device = f"{self._meter.device_type} serial {unit.serial}"
        r = self._meter.reading()
        utc = datetime.now(timezone.utc)
        with self._lock:
            self._readings.append({
                "utc": utc.isoformat(timespec="milliseconds").replace("+00:00", "Z"),
                "mag_arcsec2": r.mag, "temperature_c": r.temperature_c,
                "saturated": r.saturated})
            self._error = None

    def state(self) -> dict:
        """``{"port", "device", "readings": [{"utc", "mag_arcsec2", "temperature_c",
        "saturated"}, ...] oldest first, "error": text or None}``."""
        with self._lock:
            readings, error = list(self._readings), self._error
        if not readings and error is None:
            error = f"waiting for the first reading from {self.port}"
        return {"port": self.port, "device": self._device, "readings": readings, "error": error}
