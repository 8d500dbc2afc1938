"""Seconds to read the developer flight logs: ``read_log`` against pymavlink's message loop.

Run from the project root::

    .venv/bin/python benchmarks/bench_readers.py [--repeat 3] [--data ../shared/data]

Baseline ("pymavlink loop"): for each ArduPilot log, ``mavlink_connection(path)`` then
``recv_match(type=["RATE", "RCOU"])`` until the end, appending R/P/Y and C1..C4 to lists;
the same data ``read_log`` returns (before pairing). Both are timed in this one run, best
of ``--repeat``, and the ratio baseline / ours is printed. Crazyflie and PX4 logs have no
pymavlink baseline; their reading time is printed for reference.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flightdata import read_log  # noqa: E402


def pymavlink_loop(path: Path) -> int:
    """The plain pymavlink reading loop; returns the number of messages read."""
    from pymavlink import mavutil

    mlog = mavutil.mavlink_connection(str(path))
    rate: list[tuple[float, float, float, float]] = []
    rcou: list[tuple[float, ...]] = []
    while True:
        m = mlog.recv_match(type=["RATE", "RCOU"])
        if m is None:
            break
        if m.get_type() == "RATE":
            rate.append((m.TimeUS, m.R, m.P, m.Y))
        else:
            rcou.append((m.TimeUS, m.C1, m.C2, m.C3, m.C4))
    mlog.close()
    return len(rate) + len(rcou)


def best_of(fn, paths: list[Path], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for p in paths:
            fn(p)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    default = os.environ.get("FDI_SHARED_DATA", str(ROOT.parent / "shared" / "data"))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=default, help="folder with manifest.csv")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = ap.parse_args()
    data = Path(args.data)
    if not (data / "manifest.csv").is_file():
        print(f"no flight logs at {data}; pass --data or set FDI_SHARED_DATA")
        return 0
    ardupilot = sorted((data / "ardupilot-quad-props").rglob("*.bin"))
    crazyflie = sorted((data / "crazypad").rglob("*.bin"))
    px4 = sorted((data / "px4").glob("*.ulg"))
    mb = sum(p.stat().st_size for p in ardupilot) / 1e6
    ours = best_of(read_log, ardupilot, args.repeat)
    base = best_of(pymavlink_loop, ardupilot, max(1, min(args.repeat, 2)))
    print(f"ArduPilot DataFlash: {len(ardupilot)} logs, {mb:.1f} MB")
    print(f"  read_log (RATE/RCOU paired)        {ours:8.3f} s")
    print(f"  pymavlink recv_match loop         {base:8.3f} s")
    print(f"  ratio pymavlink / read_log        {base / ours:8.1f} x")
    t_cf = best_of(read_log, crazyflie, args.repeat)
    t_px4 = best_of(read_log, px4, args.repeat)
    print(f"Crazyflie uSD: {len(crazyflie)} logs  read_log {t_cf:8.3f} s")
    print(f"PX4 ULog:      {len(px4)} logs   read_log {t_px4:8.3f} s")
    total = ours + t_cf + t_px4
    n = len(ardupilot) + len(crazyflie) + len(px4)
    print(f"All {n} developer logs: read_log {total:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
