"""Annotate an archive of SQM logs at scale: the compare columns for every reading of every
file, in parallel on Dask (``pip install 'evkat[scale]'``).

The files are cut into batches of about :data:`BATCH_BYTES` of log text; a batch is one Dask
task: its logs are read (:func:`evkat.devices.sqm.read_log`), the readings of the logs at one
place and field of view are concatenated and predicted in one vectorized call
(:func:`evkat.night.comparison.compare`), and each log's clear spells are found on its own
series. Nothing loops over readings. Dask's local scheduler is the default (one worker process
per core: the model's numpy, ERFA and numba work is CPU-bound and holds the GIL in places);
``scheduler="tcp://HOST:8786"`` sends the same tasks to a Dask cluster (``distributed``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from ..errors import EvkatError
from ..limits import PREDICTION_MODEL
from .comparison import COLUMNS

#: Log text per Dask task (bytes): ~250 000 readings of a .dat log, enough to make the
#: per-call overheads (ephemeris nodes, kernel launches) small, small enough to spread.
BATCH_BYTES = 16 * 2 ** 20
#: What a folder is searched for (recursively).
PATTERNS = ("*.dat", "*.dat.gz", "*.csv", "*.csv.gz")
#: The extra that carries Dask and pyarrow.
INSTALL = "pip install 'evkat[scale]'"
#: The annotate output's columns: the log's file name, then the compare columns.
ANNOTATE_COLUMNS = ("file",) + COLUMNS


def require_scale() -> None:
    """EvkatError in one line saying how to install the extra when Dask or pyarrow is absent."""
    missing = []
    for name in ("dask", "pyarrow"):
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise EvkatError(f"annotating an archive needs {' and '.join(missing)}: {INSTALL}")


def find_logs(paths) -> list[Path]:
    """The log files among ``paths`` (files as given; folders searched recursively for
    :data:`PATTERNS`), sorted within each folder, without repeats."""
    out, seen = [], set()
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted({f for pat in PATTERNS for f in p.rglob(pat) if f.is_file()})
        elif p.is_file():
            found = [p]
        else:
            raise EvkatError(f"{p}: no such file or folder")
        for f in found:
            key = f.resolve()
            if key not in seen:
                seen.add(key)
                out.append(f)
    if not out:
        raise EvkatError(f"no SQM logs ({', '.join(PATTERNS)}) in {', '.join(map(str, paths))}")
    return out


def batches(files, batch_bytes=BATCH_BYTES) -> list[list[Path]]:
    """``files`` cut, in order, into runs of about ``batch_bytes`` of file size each."""
    out, current, size = [], [], 0
    for f in files:
        current.append(f)
        size += os.path.getsize(f)
        if size >= batch_bytes:
            out.append(current)
            current, size = [], 0
    if current:
        out.append(current)
    return out


def annotate_batch(files, *, place=(None, None, None), sqm=None, bortle=None,
                   model=PREDICTION_MODEL) -> dict:
    """The :data:`ANNOTATE_COLUMNS` for every reading of ``files`` (one Dask task), predicted
    with the sky ``model`` ("paper" or "measured").

    Logs at one place and field of view share one prediction call; clear spells are found
    log by log. ``place`` (latitude, longitude, height_m), when given, is every log's;
    otherwise each log's header's, and a log without one is an error naming it.
    """
    from ..devices.sqm import read_log
    from ..devices.sqm.clear import clear_mask
    from .comparison import compare, log_place

    # A few bad rows do not stop an archive: they are set aside and reported (``bad``).
    logs = [read_log(f, errors="report") for f in files]
    groups: dict = {}
    for i, log in enumerate(logs):
        groups.setdefault((log_place(log, *place), log.meta.field_of_view), []).append(i)
    parts = [None] * len(logs)
    for ((lat, lon, h), fov), members in groups.items():
        utc = np.concatenate([logs[i].utc for i in members])
        mag = np.concatenate([logs[i].msas for i in members])
        # Clear spells log by log (a log's series, not the group's), handed to compare so
        # that it does not look for them again on the concatenation.
        clear = np.concatenate([clear_mask(np.asarray(logs[i].utc, "datetime64[ns]"),
                                           logs[i].msas) for i in members])
        cols = compare(utc, mag, lat, lon, h, sqm=sqm, bortle=bortle, fov_deg=fov, clear=clear,
                       model=model)
        edges = np.cumsum([0] + [len(logs[i]) for i in members])
        for i, a, b in zip(members, edges[:-1], edges[1:]):
            parts[i] = {k: v[a:b] for k, v in cols.items()}
    # The file column as (names, rows of each): a string per reading would outweigh the rest.
    out = {"file": ([str(f) for f in files], np.array([len(log) for log in logs])),
           "bad": [(str(f), len(log.bad_rows), str(log.bad_rows[0]))
                   for f, log in zip(files, logs) if log.bad_rows]}
    for k in COLUMNS:
        out[k] = np.concatenate([p[k] for p in parts])
    return out


def _table(columns):
    import pyarrow as pa

    arrays = {k: pa.array(columns[k]) for k in COLUMNS if k != "utc"}
    arrays["utc"] = pa.array(columns["utc"], type=pa.timestamp("ns", tz="UTC"))
    names, counts = columns["file"]
    arrays["file"] = pa.DictionaryArray.from_arrays(
        np.repeat(np.arange(len(names), dtype=np.int32), counts), pa.array(names))
    return pa.table({k: arrays[k] for k in ANNOTATE_COLUMNS})


class _Writer:
    """Parquet (``.parquet``) or CSV (anything else) written table by table; ``metadata``
    (str → str) goes into the Parquet schema's key-value metadata (CSV has no place for it)."""

    def __init__(self, path, parquet: bool, metadata=None):
        self.path = Path(path)
        self.parquet = parquet
        self.metadata = dict(metadata or {})
        self._w = None

    def write(self, columns) -> None:
        t = _table(columns)
        if self._w is None:
            if self.parquet:
                import pyarrow.parquet as pq

                # Dictionary encoding for the file names only: pyarrow tries it on every
                # column by default, and on the measured floats it costs 4/5 of the writing
                # (0.15 against 0.03 CPU s a 280 000-reading batch) for a larger file.
                self._w = pq.ParquetWriter(self.path, t.schema.with_metadata(self.metadata),
                                           use_dictionary=["file"])
            else:
                import pyarrow.csv as pc

                self._w = pc.CSVWriter(self.path, t.schema)
        self._w.write_table(t)

    def close(self) -> None:
        if self._w is not None:
            self._w.close()


def annotate(paths, out, *, place=(None, None, None), sqm=None, bortle=None, scheduler=None,
             workers=None,
             progress=True, batch_bytes=BATCH_BYTES, model=PREDICTION_MODEL) -> int:
    """Annotate every reading of the logs in ``paths`` (files or folders) into ``out``
    (Parquet for ``.parquet``, else CSV): :data:`ANNOTATE_COLUMNS`, one row per reading.

    ``place``: (latitude, longitude, height_m) for every log, or each log's header's (None).
    ``model``: the sky model of the predictions, "paper" or "measured" (default the
    predictions', :data:`evkat.limits.PREDICTION_MODEL`).

    ``scheduler``: None for Dask's local process scheduler with ``workers`` processes
    (default: every core), or a Dask cluster's address (``tcp://HOST:PORT``, ``distributed``).
    ``progress``: a tqdm bar of readings done. Returns the number of readings written.
    """
    require_scale()
    import dask
    from tqdm import tqdm

    from .. import files as _files

    from ..sky.measured import check_model

    check_model(model)
    logs = find_logs(paths)
    _files.check_writable(out)
    tasks = [dask.delayed(annotate_batch)(b, place=place, sqm=sqm, bortle=bortle, model=model)
             for b in batches(logs, batch_bytes)]
    done = 0
    bar = tqdm(total=len(logs), unit="file", disable=not progress, desc="annotate")
    # Written beside ``out`` and renamed at the end: an interrupted job leaves no half file.
    with _files.atomic_path(out) as tmp:
        writer = _Writer(tmp, parquet=Path(out).suffix.lower() in (".parquet", ".pq"),
                         metadata=recorded(model, place, sqm, bortle))
        try:
            for result in _results(tasks, scheduler, workers):
                for name, n, first in result["bad"]:
                    bar.write(f"evkat sqm annotate: {name}: {n} bad rows set aside, the first "
                              f"{first}", file=sys.stderr)
                writer.write(result)
                done += len(result["utc"])
                bar.update(len(result["file"][0]))
                bar.set_postfix(readings=done, refresh=False)
        finally:
            writer.close()
            bar.close()
    return done


def recorded(model, place, sqm, bortle) -> dict:
    """What a Parquet file of :func:`annotate` records of how its predictions were made
    (schema metadata, keys ``evkat.*``): the software, the sky model, the place and darkness
    given for every log (absent: each log's header's, no artificial light)."""
    from .. import SOFTWARE
    from ..pictures.output import metadata_text

    out = {"evkat.software": SOFTWARE, "evkat.model": model}
    for key, value in zip(("latitude", "longitude", "height_m", "sqm", "bortle"),
                          (*place, sqm, bortle)):
        if value is not None:
            out[f"evkat.{key}"] = float(value)
    return metadata_text(out)


def _results(tasks, scheduler, workers):
    """The tasks' results as they are computed: on a cluster, as each finishes; locally, in
    waves of twice the workers (Dask's local schedulers have no futures)."""
    import dask

    if scheduler is not None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise EvkatError(f"scheduler {scheduler} needs Dask's distributed: {INSTALL}",
                             parameter="scheduler") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise EvkatError(f"no Dask scheduler at {scheduler}: {exc}") from None
        with client:
            for fut in as_completed(client.compute(tasks)):
                yield fut.result()
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    n = workers or os.cpu_count() or 1
    wave = 2 * n
    # One set of worker processes for every wave (Dask's process scheduler takes an executor
    # as its pool): each imports the model and compiles its kernels once, not once a wave.
    # "spawn", not fork: the parent may hold threads (tqdm's monitor, numba's).
    with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn")) as pool:
        for i in range(0, len(tasks), wave):
            yield from dask.compute(*tasks[i:i + wave], scheduler="processes", pool=pool)
