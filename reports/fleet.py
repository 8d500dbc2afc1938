"""Fleet scan (``fdi scan``): every log of a folder assessed by one saved detector, on Dask.

One task per log (:func:`assess_log`), run by the workers of a ``dask.distributed``
cluster: a local one by default (one single-threaded worker process per core), or the
scheduler given. A task reads its log, decides every window with :func:`detect.monitor`
(the code of ``fdi monitor``), writes the log's per-window table and returns one row of
the health table; nothing of the log is kept after that. A log that fails gives a row
with its error, and the scan goes on.

Results (Parquet, hive-partitioned, read by pandas / pyarrow / DuckDB / Dask as they are):

``OUT/logs/model=<m>/part-<run>-<k>.parquet``
    the health table, :data:`LOG_COLUMNS`, one row per log (parts of up to
    :data:`FLUSH_EVERY` rows, each written atomically as the scan goes);
``OUT/windows/model=<m>/log=<l>/part.parquet``
    the per-window table, :data:`WINDOW_COLUMNS`, one file per log (atomic).

``<m>`` is ``m`` + the first 12 hex digits of the SHA-256 of the detector file, ``<l>``
``l`` + the first 15 of the log's (the letters keep readers from taking them for
numbers). A log already in ``OUT`` with the same SHA-256 and model is skipped (resume),
errors included unless ``retry_errors``.
"""

from __future__ import annotations

import glob
import hashlib
import io
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "FLUSH_EVERY",
    "LOG_COLUMNS",
    "LOG_SUFFIXES",
    "WINDOW_COLUMNS",
    "ScanResult",
    "assess_log",
    "find_logs",
    "log_id",
    "model_id",
    "read_results",
    "scan",
    "sha256_file",
]

#: Health-table columns, in order (the ``model`` column comes from the folder name).
LOG_COLUMNS = (
    "log",
    "path",
    "sha256",
    "size_bytes",
    "detector",
    "aircraft",
    "airborne_s",
    "fs_hz",
    "windows",
    "alarms",
    "first_alarm_s",
    "max_run",
    "worst_statistic",
    "worst_ratio",
    "decision",
    "error",
    "seconds",
    "worker",
)
#: Per-window columns (``model`` and ``log`` come from the folder names).
WINDOW_COLUMNS = ("t_start", "t_end", "decision", "statistic", "threshold", "p_value")
#: File name endings taken from a folder (a glob takes what it matches).
LOG_SUFFIXES = (".bin", ".ulg", ".csv", ".parquet")
#: Rows per part file of the health table.
FLUSH_EVERY = 50
#: Environment of local workers: numerical kernels single-threaded.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _schema() -> Any:
    import pyarrow as pa

    types = {
        "size_bytes": pa.int64(),
        "windows": pa.int64(),
        "alarms": pa.int64(),
        "max_run": pa.int64(),
        **{
            k: pa.float64()
            for k in (
                "airborne_s",
                "fs_hz",
                "first_alarm_s",
                "worst_statistic",
                "worst_ratio",
                "seconds",
            )
        },
    }
    return pa.schema([(c, types.get(c, pa.string())) for c in LOG_COLUMNS])


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def log_id(sha: str) -> str:
    """The partition value of a log: ``l`` + 15 hex digits of its SHA-256."""
    return "l" + sha[:15]


def model_id(sha: str) -> str:
    """The partition value of a detector: ``m`` + 12 hex digits of its file's SHA-256."""
    return "m" + sha[:12]


def find_logs(spec: str | Path) -> list[Path]:
    """The logs a folder (recursively, by :data:`LOG_SUFFIXES`) or a glob names, sorted.

    Raises
    ------
    FlightDataError
        If nothing matches.
    """
    from flightdata import FlightDataError

    p = Path(spec)
    if p.is_dir():
        found = [q for q in p.rglob("*") if q.is_file() and q.suffix.lower() in LOG_SUFFIXES]
    else:
        found = [Path(q) for q in glob.glob(str(spec), recursive=True) if Path(q).is_file()]
    if not found:
        raise FlightDataError(
            f"no flight log found at {str(spec)!r} (a folder is searched for "
            f"{', '.join(LOG_SUFFIXES)} files; or pass a glob such as 'logs/**/*.bin')"
        )
    return sorted(found)


# --------------------------------------------------------------------------- worker side
_DETECTORS: dict[tuple[str, str, int], Any] = {}


def _detector(path: str, mhash: str) -> Any:
    """The detector of ``path``, loaded once per worker (process, or thread: sequential
    detectors carry state, so threads never share one)."""
    import threading

    from detect import load_detector

    key = (path, mhash, threading.get_ident())
    if key not in _DETECTORS:
        for k in [k for k in _DETECTORS if k[2] == key[2]]:
            del _DETECTORS[k]
        _DETECTORS[key] = load_detector(path)
    return _DETECTORS[key]


def _write_parquet(table: Any, path: Path) -> None:
    import pyarrow.parquet as pq

    from flightdata._atomic import atomic_write

    buf = io.BytesIO()
    pq.write_table(table, buf)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, buf.getvalue())


def _longest_run(fault: Sequence[bool]) -> int:
    best = run = 0
    for f in fault:
        run = run + 1 if f else 0
        best = max(best, run)
    return best


def assess_log(
    path: str, det_path: str, out: str, mhash: str, *, min_run: int = 3
) -> dict[str, Any]:
    """Assess one log (one task): decide its windows, write them, return its health row.

    Parameters
    ----------
    path : str
        The log.
    det_path : str
        The saved detector (the same path on every worker: a shared file system).
    out : str
        The results folder.
    mhash : str
        SHA-256 of the detector file (:func:`model_id`).
    min_run : int, default=3
        Consecutive fault windows that make the log's decision a fault.

    Returns
    -------
    dict
        A row of :data:`LOG_COLUMNS`; on any error, ``error`` holds
        ``"ErrorType: message"`` and the counts are empty.

    Notes
    -----
    Choice: a log is a fault when ``min_run`` consecutive windows are (the m-of-m
    persistence rule of flight FDI): a single false alarm among hundreds of windows at
    ``alpha = 0.05`` is expected, a run of three is not (probability about
    ``W alpha^3``). Its label is the commonest fault label of those windows.
    """
    import socket

    t0 = time.perf_counter()
    row: dict[str, Any] = {c: None for c in LOG_COLUMNS}
    row.update(path=str(path), worker=f"{socket.gethostname()}:{os.getpid()}")
    try:
        row["size_bytes"] = os.path.getsize(path)
        sha = sha256_file(path)
        row.update(sha256=sha, log=log_id(sha))
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):
            _assess(row, path, det_path, out, mhash, min_run)
    except Exception as exc:  # a log that fails is recorded, never stops the scan
        msg = " ".join(str(exc).split())
        row["error"] = f"{type(exc).__name__}: {msg}"[:2000]
        row["decision"] = "error"
    row["seconds"] = time.perf_counter() - t0
    return row


def _assess(row: dict[str, Any], path: str, det_path: str, out: str, mhash: str, k: int) -> None:
    import numpy as np
    import pyarrow as pa

    from detect import monitor
    from detect._persist import detector_channels
    from flightdata import HEALTHY, read_log

    det = _detector(det_path, mhash)
    row["detector"] = repr(det)
    ch = detector_channels(det)
    flight = read_log(path)
    meta = flight.meta
    row["aircraft"] = str(meta.get("aircraft") or meta.get("airframe") or meta.get("frame") or "")
    have = set(flight.y_names) | set(flight.u_names)
    want = ch["y_names"] + ch["u_names"]
    if set(want) <= have and (flight.y_names != ch["y_names"] or flight.u_names != ch["u_names"]):
        flight = flight.select(y=ch["y_names"], u=ch["u_names"])
    fs = ch["fs"]
    if math.isfinite(fs) and (not flight.is_uniform or abs(flight.fs - fs) > 1e-3 * fs):
        flight = flight.resample(fs)
    segments = flight.airborne_segments(trim_s=(0.0, 0.0))
    row["airborne_s"] = float(sum(s.duration_s for s in segments))
    flight = flight.airborne()
    row["fs_hz"] = float(flight.fs)
    tl = monitor(det, flight, window_s=ch["window_s"], step_s=ch["step_s"], latency_windows=0)
    fault = (tl.decision != HEALTHY).to_numpy()
    ratio = tl.statistic.to_numpy() / tl.threshold.to_numpy()
    row.update(
        windows=len(tl),
        alarms=int(fault.sum()),
        first_alarm_s=float(tl.t_end[fault].iloc[0]) if fault.any() else math.nan,
        max_run=_longest_run(fault.tolist()),
        worst_statistic=float(np.nanmax(tl.statistic)) if len(tl) else math.nan,
        worst_ratio=float(np.nanmax(ratio)) if np.isfinite(ratio).any() else math.nan,
    )
    labels = tl.decision[fault]
    row["decision"] = labels.mode().iloc[0] if row["max_run"] >= k else HEALTHY
    table = pa.Table.from_pandas(tl[list(WINDOW_COLUMNS)], preserve_index=False)
    part = Path(out) / "windows" / f"model={model_id(mhash)}" / f"log={row['log']}"
    _write_parquet(table, part / "part.parquet")


# --------------------------------------------------------------------------- client side
@dataclass
class ScanResult:
    """What a scan did.

    Attributes
    ----------
    logs : pandas.DataFrame
        This run's health rows (:data:`LOG_COLUMNS`).
    found, skipped : int
        Logs found, and skipped as already in the results (same SHA-256 and model).
    out : Path
        The results folder.
    model : str
        The model partition value.
    seconds : float
        Wall time.
    """

    logs: Any
    found: int
    skipped: int
    out: Path
    model: str
    seconds: float
    workers: int = 0
    memory: dict[str, Any] = field(default_factory=dict)

    @property
    def errors(self) -> int:
        """Logs that failed in this run."""
        return int(self.logs["error"].notna().sum()) if len(self.logs) else 0


def read_results(out: str | Path, table: str = "logs") -> Any:
    """The ``logs`` or ``windows`` table of a results folder as one DataFrame.

    Returns
    -------
    pandas.DataFrame
        With the partition columns (``model``, and ``log`` for windows) as strings;
        empty when there is none.
    """
    import pandas as pd
    import pyarrow.dataset as ds

    root = Path(out) / table
    if not root.is_dir():
        return pd.DataFrame()
    dset = ds.dataset(root, format="parquet", partitioning="hive")
    df = dset.to_table().to_pandas()
    for c in ("model", "log"):
        if c in df:
            df[c] = df[c].astype(str)
    return df


def _done(out: Path, mid: str, retry_errors: bool) -> set[str]:
    import pyarrow.parquet as pq

    done: set[str] = set()
    for part in sorted((out / "logs" / f"model={mid}").glob("part-*.parquet")):
        t = pq.read_table(part, columns=["sha256", "error"]).to_pydict()
        for sha, err in zip(t["sha256"], t["error"]):
            if sha and (err is None or not retry_errors):
                done.add(sha)
    return done


def _client(scheduler: str | None, n_workers: int | None, processes: bool) -> tuple[Any, Any]:
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    n = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=processes,
        dashboard_address=":0",
        silence_logs=logging.CRITICAL,
        **({"env": THREAD_ENV} if processes else {}),
    )
    return Client(cluster), cluster


def worker_memory(client: Any) -> dict[str, float]:
    """Resident memory of each worker process, MB (psutil)."""

    def rss() -> float:
        import psutil

        return psutil.Process().memory_info().rss / 2**20

    return {str(k): float(v) for k, v in client.run(rss).items()}


def scan(
    spec: str | Path | Sequence[str | Path],
    detector: str | Path,
    out: str | Path,
    *,
    client: Any = None,
    scheduler: str | None = None,
    n_workers: int | None = None,
    processes: bool = True,
    min_run: int = 3,
    retry_errors: bool = False,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    measure_memory: bool = False,
) -> ScanResult:
    """Assess every log of ``spec`` with a saved detector on a Dask cluster.

    Parameters
    ----------
    spec : str, Path or list of them
        A folder (searched recursively), a glob, or the log paths.
    detector : str or Path
        A saved detector (:func:`detect.load_detector`).
    out : str or Path
        The results folder (created).
    client : dask.distributed.Client, optional
        Use this client (its cluster stays up).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler; default a local cluster.
    n_workers : int, optional
        Local workers; default one per core.
    processes : bool, default=True
        Local workers as processes (False: threads of this process, for tests).
    min_run : int, default=3
        See :func:`assess_log`.
    retry_errors : bool, default=False
        Assess again the logs whose earlier row holds an error.
    progress : callable, optional
        Called as ``progress(done, total, row)`` after each log.
    measure_memory : bool, default=False
        Record each worker's resident memory before and after (``ScanResult.memory``).

    Returns
    -------
    ScanResult
    """
    import pyarrow as pa

    from detect import load_detector
    from flightdata import FDIError

    t0 = time.perf_counter()
    det_path = str(Path(detector).resolve())
    load_detector(det_path)  # a bad detector file is one error line, before any cluster
    mhash = sha256_file(det_path)
    mid = model_id(mhash)
    out = Path(out)
    if isinstance(spec, str | Path):
        paths = find_logs(spec)
    else:
        paths = [Path(p) for p in spec]
    done = _done(out, mid, retry_errors)
    todo: list[str] = []
    seen: set[str] = set()
    for p in paths:
        try:
            sha = sha256_file(p)
        except OSError:
            todo.append(str(p.resolve()))  # the task records the error
            continue
        if sha in done or sha in seen:
            continue
        seen.add(sha)
        todo.append(str(p.resolve()))
    skipped = len(paths) - len(todo)
    (out / "logs" / f"model={mid}").mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    pending: list[dict[str, Any]] = []
    run = f"{int(time.time() * 1e3):x}-{os.getpid()}"
    seq = 0
    schema = _schema()

    def flush() -> None:
        nonlocal seq, pending
        if not pending:
            return
        table = pa.Table.from_pylist(pending, schema=schema)
        _write_parquet(table, out / "logs" / f"model={mid}" / f"part-{run}-{seq:05d}.parquet")
        seq += 1
        pending = []

    memory: dict[str, Any] = {}
    n_workers_used = 0
    if todo:
        from dask.distributed import as_completed

        own = client is None
        cluster = None
        if own:
            try:
                client, cluster = _client(scheduler, n_workers, processes)
            except OSError as exc:
                raise FDIError(
                    f"cannot reach the Dask scheduler {scheduler!r} ({exc}); start it with "
                    "`dask scheduler` or leave out --scheduler for a local cluster"
                ) from None
        try:
            n_workers_used = len(client.scheduler_info()["workers"])
            if measure_memory:
                memory["before_mb"] = worker_memory(client)
            futures = {
                client.submit(
                    assess_log, p, det_path, str(out), mhash, min_run=min_run, pure=False
                ): p
                for p in todo
            }
            # results come with the completions (no round trip per log)
            done_iter = as_completed(futures, with_results=True, raise_errors=False)
            for k, (fut, row) in enumerate(done_iter, 1):
                if fut.status != "finished":  # the worker died: recorded, the scan goes on
                    exc = row if isinstance(row, BaseException) else fut.exception()
                    row = {c: None for c in LOG_COLUMNS}
                    row.update(
                        path=futures[fut],
                        decision="error",
                        error=f"{type(exc).__name__}: {exc}"[:2000],
                    )
                rows.append(row)
                pending.append(row)
                if len(pending) >= FLUSH_EVERY:
                    flush()
                if progress is not None:
                    progress(k, len(todo), row)
                fut.release()
            if measure_memory:
                memory["after_mb"] = worker_memory(client)
        finally:
            flush()
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    logs = pa.Table.from_pylist(rows, schema=schema).to_pandas()
    return ScanResult(
        logs=logs,
        found=len(paths),
        skipped=skipped,
        out=out,
        model=mid,
        seconds=time.perf_counter() - t0,
        workers=n_workers_used,
        memory=memory,
    )


def plain_progress(stream: Any = None) -> Callable[[int, int, dict[str, Any]], None]:
    """A progress callback: a tqdm bar on a terminal, else one plain line per log."""
    stream = sys.stderr if stream is None else stream
    if getattr(stream, "isatty", lambda: False)():
        from tqdm import tqdm

        bar = None

        def tick(k: int, n: int, row: dict[str, Any]) -> None:
            nonlocal bar
            if bar is None:
                bar = tqdm(total=n, unit="log", file=stream)
            bar.update(1)
            if k == n:
                bar.close()

        return tick

    def line(k: int, n: int, row: dict[str, Any]) -> None:
        what = row.get("decision") or "?"
        if row.get("error"):
            what = f"error: {row['error'][:120]}"
        print(f"[{k}/{n}] {row.get('path')}: {what}", file=stream, flush=True)

    return line
