"""``fdi scan``: logs per second on Dask with 1 and 2 workers against a plain serial loop,
and the resident memory of each worker before and after.

N simulated flights (a known VARX(1, 1), m = 3, n = 4; 120 s at 50 Hz, every tenth with
rotor 1 lost from 60 s) are written as Parquet logs; one saved chi-square detector
(empirical threshold, 2 s windows every 1 s) assesses all of them three ways, in one run:

* **serial** (the named baseline): a plain loop calling ``reports.fleet.assess_log`` on
  each log in this process, the work of one task, no Dask;
* **dask, 1 worker** and **dask, 2 workers**: ``reports.fleet.scan`` on a
  ``LocalCluster`` of single-threaded worker processes, started before the clock (its
  start-up is printed apart), each into a fresh results folder.

Printed: wall seconds, logs per second and the ratio to the serial loop; each worker's
RSS before and after its logs (after a warm-up of two logs per worker, so imports
are not counted; flat: no log is held after its row is written). The
machine is shared with other sessions: the ratios carry their load (the 1-minute load
average is printed).

Run: ``.venv/bin/python benchmarks/bench_scan.py [--n 100]`` (``--n 1000`` for the
issue's figure).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import logging  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from detect import ChiSquareDetector  # noqa: E402
from flightdata import HEALTHY, Flight, write_parquet  # noqa: E402
from reports.fleet import THREAD_ENV, assess_log, scan, sha256_file  # noqa: E402
from sysid import VARX  # noqa: E402

_A = np.array([[0.5, 0.1, 0.0], [0.0, 0.4, 0.1], [0.1, 0.0, 0.3]])
_B = np.array([[0.8, -0.5, 0.3, -0.6], [0.4, 0.6, -0.7, -0.3], [0.2, -0.2, 0.2, -0.2]])


def flight(seed: int, faulty: bool, duration_s: float = 120.0, fs: float = 50.0) -> Flight:
    rng = np.random.default_rng(seed)
    n = int(duration_s * fs)
    t = np.arange(n) / fs
    u = 0.5 + 0.2 * rng.standard_normal((n, 4))
    e = 0.05 * rng.standard_normal((n, 3))
    du = u - 0.5
    if faulty:
        du[t >= duration_s / 2, 0] = 0.0
    y = np.zeros((n, 3))
    Bu = du @ _B.T + e
    for k in range(1, n):
        y[k] = _A @ y[k - 1] + Bu[k]
    return Flight(
        t,
        y,
        u,
        y_names=["p", "q", "r"],
        u_names=["m1", "m2", "m3", "m4"],
        label="rotor1" if faulty else HEALTHY,
        fs=fs,
        meta={"name": f"f{seed}", "aircraft": f"ac{seed % 5}"},
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="logs (100; 1000 for the full figure)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    tmp = Path(tempfile.mkdtemp(prefix="bench_scan_"))
    t0 = time.perf_counter()
    healthy = [flight(10_000 + s, False) for s in range(3)]
    det = ChiSquareDetector(VARX(1, 1, 0).fit(healthy), threshold="empirical", window_s=2.0)
    det_path = det.set_params(step_s=1.0).fit(healthy).save(tmp / "det.json")
    logs = tmp / "logs"
    logs.mkdir()
    paths = [
        write_parquet(flight(i, i % 10 == 0), logs / f"flight{i:04d}.parquet")
        for i in range(args.n)
    ]
    size = sum(p.stat().st_size for p in paths) / 2**20
    print(
        f"{args.n} logs ({size:.1f} MB of Parquet, 120 s at 50 Hz each) written in "
        f"{time.perf_counter() - t0:.1f} s; load {os.getloadavg()[0]:.1f} on "
        f"{os.cpu_count()} cores"
    )
    mhash = sha256_file(det_path)
    out = tmp / "serial"
    t0 = time.perf_counter()
    rows = [assess_log(str(p), str(det_path), str(out), mhash) for p in paths]
    serial = time.perf_counter() - t0
    assert not [r for r in rows if r["error"]], [r["error"] for r in rows if r["error"]][:3]
    head = f"{'run':<18s}{'wall s':>8s}{'logs/s':>9s}{'vs serial':>11s}"
    print(head + "  worker RSS MB before -> after")
    print(f"{'serial loop':<18s}{serial:>8.2f}{args.n / serial:>9.1f}{1.0:>11.2f}")
    for n_workers in (1, 2):
        t0 = time.perf_counter()
        cluster = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.CRITICAL,
            env=THREAD_ENV,
        )
        client = Client(cluster)
        start = time.perf_counter() - t0
        try:
            # warm-up: imports and the detector loaded on every worker before the clock
            warm = tmp / f"warm{n_workers}"
            scan(paths[: 2 * n_workers], det_path, warm, client=client)
            r = scan(logs, det_path, tmp / f"dask{n_workers}", client=client, measure_memory=True)
        finally:
            client.close()
            cluster.close()
        assert r.errors == 0 and len(r.logs) == args.n
        before, after = r.memory["before_mb"], r.memory["after_mb"]
        mem = ", ".join(f"{before[w]:.0f} -> {after[w]:.0f}" for w in sorted(before))
        name = f"dask, {n_workers} worker{'s' if n_workers > 1 else ''}"
        print(
            f"{name:<18s}{r.seconds:>8.2f}{args.n / r.seconds:>9.1f}{serial / r.seconds:>11.2f}"
            f"  {mem}   (cluster start {start:.1f} s, not counted)"
        )
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
