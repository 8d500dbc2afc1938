"""``fdi watch``: per-decision latency over loopback and the sustained decision rate.

Detectors (saved and loaded as ``fdi watch`` loads them): chi2 and SPRT on a VARX(2, 2, 0)
identified on the pre-onset parts of the five other ArduPilot SITL hexa-plus logs,
motor balance fitted on the same parts, and a TSNN (max_lag 3, hidden 2) trained on
them and on their post-onset windows; 1 s windows every 0.1 s at 10 Hz (a decision per
new sample).

1. **Latency.** ``hexa-plus/m3.bin`` is replayed by ``fdi replay --speed 10`` (a
   subprocess) over UDP loopback into :func:`reports.live.watch` running here with every
   window decided (``gate=None``); per decision, the time from the arrival of the
   window's last sample (``recv_match`` returned it) to its printed line (written to
   /dev/null, flushed), in wall time and in CPU time of the watching thread (the part
   the code costs; the rest is the wait for a core on a loaded machine). Median and 99th
   percentile. Target (issue 17): p99 < 10 ms for
   the statistical tests, < 50 ms for the TSNN, on these 2 cores.
2. **Sustained rate.** The same log's samples, repeated to 20,000 windows, pushed into a
   :class:`detect._stream.WindowStream` and decided one window per call as they complete,
   in this process (no network): windows per wall second. The named baseline is
   ``detect.monitor`` on the same samples as one flight (all windows in one batch).

BLAS/torch at one thread. The machine is shared (other sessions run): wall times carry
their load; the figures are the median of what one run saw.

Run: ``FDI_SHARED_DATA=../shared/data .venv/bin/python benchmarks/bench_watch.py``.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import io  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from detect import (  # noqa: E402
    ChiSquareDetector,
    MotorBalanceDetector,
    SPRTDetector,
    TSNNDetector,
    load_detector,
    monitor,
)
from detect._stream import StreamWindow, WindowStream  # noqa: E402
from flightdata import HEALTHY, Flight, find_onset, read_log  # noqa: E402
from flightdata.logs._mavlink import open_connection  # noqa: E402
from reports.live import watch  # noqa: E402
from sysid import VARX  # noqa: E402

SHARED = Path(os.environ.get("FDI_SHARED_DATA", ROOT.parent / "shared" / "data"))
HEXA = SHARED / "ardupilot-sitl-motor" / "hexa-plus"
W = {"window_s": 1.0, "step_s": 0.1}


def detectors(folder: Path) -> dict[str, object]:
    healthy, faulty = [], []
    for p in sorted(folder.glob("m[1245-9].bin")):
        f = read_log(p)
        on = find_onset(f, "parm:SERVO*_FUNCTION")
        lift = f.airborne_segments()[0].t[0]
        healthy.append(f.slice_time(lift + 2.0, on.time_s).replace(label=HEALTHY))
        g = f.slice_time(lift + 2.0, on.time_s + 1.5)
        faulty.append(
            g.replace(label=f"rotor{on.rotors[0]}", meta={**g.meta, "fault_onset_s": on.time_s})
        )
    varx = VARX(2, 2, 0).fit(healthy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {
            "chi2": ChiSquareDetector(varx, threshold="empirical", **W).fit(healthy),
            "sprt": SPRTDetector(varx, alpha=0.01, **W).fit(healthy),
            "motor_balance": MotorBalanceDetector(alpha=0.01, **W).fit(healthy),
            "tsnn": TSNNDetector(varx, max_lag=3, hidden=2, n_restarts=1, **W).fit(
                healthy, faulty
            ),
        }


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def latency(det, log: Path, speed: str) -> tuple[list[float], int]:
    port = free_port()
    conn = open_connection(f"udpin:127.0.0.1:{port}")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "reports.cli.main", "replay", str(log)]
    cmd += ["--to", f"udpout:127.0.0.1:{port}", "--speed", speed]
    sender = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, env=env, cwd=ROOT)
    sink = open(os.devnull, "w")

    def emit(line: str) -> None:
        sink.write(line + "\n")
        sink.flush()

    try:
        # m3 gives 338 windows; the timeout covers the sender's start-up
        s = watch(conn, det, emit=emit, timeout_s=30.0, max_windows=330, gate=None)
    finally:
        sender.wait()
        conn.close()
        sink.close()
    return s.latency_ms, s.cpu_ms, s.windows


def sustained(det, flight: Flight, n_windows: int) -> tuple[float, float]:
    reps = int(np.ceil(n_windows / max(1, flight.n_samples - 10))) + 1
    dt = 1.0 / flight.fs
    t = np.concatenate([flight.t - flight.t[0] + k * flight.n_samples * dt for k in range(reps)])
    y, u = np.tile(flight.y, (reps, 1)), np.tile(flight.u, (reps, 1))
    yn, un = flight.y_names, flight.u_names
    stream = WindowStream(yn, un, flight.fs, **W)
    det.reset()
    out = io.StringIO()
    n = 0
    t0 = time.perf_counter()
    for i in range(t.size):
        for item in stream.push(t[i], {**dict(zip(yn, y[i])), **dict(zip(un, u[i]))}):
            if isinstance(item, StreamWindow):
                d = det.decide_batch(item.windows)[0]
                out.write(f"{d.label} {d.statistic}\n")
                n += 1
        if n >= n_windows:
            break
    live = n / (time.perf_counter() - t0)
    long = Flight(t[: i + 1], y[: i + 1], u[: i + 1], y_names=yn, u_names=un, fs=flight.fs)
    t0 = time.perf_counter()
    tl = monitor(det, long, latency_windows=0, **W)
    batch = len(tl) / (time.perf_counter() - t0)
    return live, batch


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", default="10", help="fdi replay --speed (10)")
    ap.add_argument("--windows", type=int, default=20000, help="windows for the rate (20000)")
    args = ap.parse_args()
    if not (HEXA / "m3.bin").is_file():
        print(f"SITL hexa logs not found at {HEXA}; set FDI_SHARED_DATA")
        return 0
    with threadpool_limits(1):
        import torch

        torch.set_num_threads(1)
        dets = detectors(HEXA)
        tmp = Path(tempfile.mkdtemp())
        m3 = read_log(HEXA / "m3.bin")
        print(f"load: {os.getloadavg()[0]:.1f} (1-min average, {os.cpu_count()} cores)")
        print(
            f"{'detector':<15s}{'decisions':>10s}{'median ms':>11s}{'p99 ms':>9s}"
            f"{'cpu med':>9s}{'cpu p99':>9s}{'live win/s':>12s}{'batch win/s':>13s}"
        )
        for name, det in dets.items():
            det = load_detector(det.save(tmp / f"{name}.json"))
            lat, cpu, n = latency(det, HEXA / "m3.bin", args.speed)
            live, batch = sustained(det, m3, args.windows)
            a, c = np.asarray(lat), np.asarray(cpu)
            print(
                f"{name:<15s}{n:>10d}{np.median(a):>11.2f}{np.percentile(a, 99):>9.2f}"
                f"{np.median(c):>9.2f}{np.percentile(c, 99):>9.2f}{live:>12.0f}{batch:>13.0f}"
            )
    print("latency: last sample of a window received -> its line printed (loopback UDP),")
    print("wall time and CPU time of the watching thread (cpu: without the machine's waits);")
    print("live win/s: WindowStream + decide_batch per window; batch: monitor() on one flight")
    return 0


if __name__ == "__main__":
    sys.exit(main())
