"""Simulated flight-seconds per wall-second, and the time to generate all three scenarios.

Run from the project root::

    .venv/bin/python benchmarks/bench_simulator.py [--flights 16] [--duration 10]

Baseline ("per-flight loop"): ``simulate(airframe, ...)`` called once per flight in a
Python loop, for the same flights (same seeds, winds and log rates). Ours: one
``simulate_batch`` call over all flights, vectorised across flights. Both are timed in
this one run; the ratio baseline / ours is printed with the flight-seconds per
wall-second of each. Then each scenario (``scenarios.mambo``, ``hexacopter``,
``ardrone``) is generated once at its full size and timed, wall clock and process CPU
time (the machine is shared, so wall time depends on the load, printed at the end); the
issue's target is under 30 s for the three together on the 2-core development machine.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flightdata import Wind, scenarios, simulate, simulate_batch  # noqa: E402

RATES = {"mambo": 200.0, "ardrone": 200.0, "hexa680": 10.0}


def main(argv: list[str] | None = None) -> int:
    """Print the throughput table and the scenario times."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=16, help="flights per airframe (16)")
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per flight (10)")
    ap.add_argument("--skip-scenarios", action="store_true", help="throughput table only")
    args = ap.parse_args(argv)
    B, D = args.flights, args.duration
    wind = Wind(mean_speed=1.0, turbulence=0.5)
    print(f"{B} flights x {D:g} s per airframe; flight-seconds per wall-second")
    print(f"{'airframe':10s} {'per-flight loop':>16s} {'batch':>10s} {'ratio':>7s}")
    for name, fs in RATES.items():
        t0 = time.perf_counter()
        for s in range(B):
            simulate(name, duration_s=D, fs=fs, wind=wind, seed=s)
        loop = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate_batch(name, D, fs, wind=wind, seeds=list(range(B)))
        batch = time.perf_counter() - t0
        print(f"{name:10s} {B * D / loop:16.1f} {B * D / batch:10.1f} {loop / batch:7.2f}")
    if args.skip_scenarios:
        return 0
    print("\nscenario      flights  flight-s   wall-s    cpu-s")
    total = cpu_total = 0.0
    for name in ("mambo", "hexacopter", "ardrone"):
        t0, c0 = time.perf_counter(), time.process_time()
        flights = getattr(scenarios, name)(seed=0, cache=False)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        total += dt
        cpu_total += cpu
        fsec = sum(f.n_samples / f.fs for f in flights)
        print(f"{name:12s} {len(flights):8d} {fsec:9.0f} {dt:8.1f} {cpu:8.1f}")
    print(f"{'all three':12s} {'':8s} {'':9s} {total:8.1f} {cpu_total:8.1f}   (target < 30 s)")
    print(f"load average at the end: {os.getloadavg()[0]:.1f} (wall time grows with it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
