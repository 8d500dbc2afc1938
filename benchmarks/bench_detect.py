"""Decisions per second of every statistical detector, batched and one window at a time.

Two geometries (DESIGN.md): the quad, 1 s windows at 200 Hz, m = 3, n = 4, VARX(12, 12, 0);
the hexa, 10 s windows at 10 Hz, m = 3, n = 6, VARX(3, 3, 0). Each detector decides the
same windows twice in one run: through ``decide_batch`` on a ``Windows`` batch, and one
``decide`` call per window. The named baseline for the chi-square test is a plain loop
(``VARX.residuals`` and ``numpy.linalg.solve`` per window); ratios are printed against it.
Target: at least 20,000 chi-square decisions/s batched on one core.

Rates are per CPU second of this process (``time.process_time``, best of 3), one BLAS
thread: on a shared machine wall time measures the neighbours, not the code.

With ``--gap`` it also prints how far the theoretical chi-square threshold is off on
healthy flights (model mismatch), against the empirical one, on simulated Mambo hovers
(calm and gusty) and on the real ArduPilot hover logs in ``../shared/data``.

Run: ``.venv/bin/python benchmarks/bench_detect.py [--windows 2000] [--gap]``.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from detect import (  # noqa: E402
    ChiSquareDetector,
    CUSUMDetector,
    KalmanInnovationDetector,
    MultipleModelDetector,
    SPRTDetector,
    WindowStatsDetector,
)
from flightdata import Flight, Windows  # noqa: E402
from sysid import VARX  # noqa: E402

GEOMETRIES = {
    "quad 1 s @ 200 Hz, m=3 n=4, VARX(12,12,0)": dict(fs=200.0, L=200, n=4, order=(12, 12, 0)),
    "hexa 10 s @ 10 Hz, m=3 n=6, VARX(3,3,0)": dict(fs=10.0, L=100, n=6, order=(3, 3, 0)),
}


def _flight(N: int, fs: float, n: int, seed: int, label: str = "healthy") -> Flight:
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((N, n))
    y = np.zeros((N, 3))
    e = rng.standard_normal((N, 3))
    for t in range(1, N):
        y[t] = 0.5 * y[t - 1] + 0.1 * u[t, :3] + e[t]
    return Flight(np.arange(N) / fs, y, u, label=label, fs=fs)


def _rate(fn, n_items: int, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return n_items / best


def bench_geometry(title: str, g: dict, W: int, n_single: int) -> None:
    """Print decisions per second of every detector for one window geometry."""
    fs, L, n = g["fs"], g["L"], g["n"]
    train = _flight(20 * L, fs, n, 0)
    model = VARX(*g["order"]).fit(train)
    test = _flight(W * L, fs, n, 1)
    batch = test.window_array(L / fs)
    singles = [batch[i] for i in range(min(n_single, W))]
    one_batches = [Windows.stack([w]) for w in singles]
    faulty = [_flight(10 * L, fs, n, 2, "rotor1"), _flight(10 * L, fs, n, 3, "rotor2")]
    dets = {
        "chi2 nis": ChiSquareDetector(model).fit(),
        "chi2 mean": ChiSquareDetector(model, mode="mean").fit(),
        "sprt variance": SPRTDetector(model).fit(),
        "cusum variance": CUSUMDetector(model).fit(),
        "kalman (filterpy)": KalmanInnovationDetector(model).fit(),
        "multiple-model": MultipleModelDetector(model).fit(None, faulty),
        "window-stats": WindowStatsDetector(L / fs).fit([train], faulty),
    }

    def baseline() -> None:
        for i in range(len(singles)):
            e = model.residuals(batch.y[i], batch.u[i])
            float(np.einsum("ti,ti->", e, np.linalg.solve(model.sigma_, e.T).T))

    base = _rate(baseline, len(singles))
    print(f"\n== {title}: {W} windows batched, {len(singles)} one at a time")
    print(f"   baseline (loop: VARX.residuals + linalg.solve per window): {base:12,.0f} /s")
    print(f"   {'detector':<20s}{'batched /s':>14s}{'single /s':>14s}{'batch/base':>12s}")
    for name, det in dets.items():
        # the filterpy loop is slow: time it on the first windows only
        wb = Windows.stack(singles) if name.startswith("kalman") else batch

        def run_batch(det: Any = det, wb: Windows = wb) -> None:
            det.reset()
            det.decide_batch(wb)

        def run_single(det: Any = det) -> None:
            det.reset()
            for w in one_batches:
                det.decide_batch(w)

        rb = _rate(run_batch, len(wb))
        rs = _rate(run_single, len(one_batches))
        print(f"   {name:<20s}{rb:14,.0f}{rs:14,.0f}{rb / base:12.1f}")


def _fa(det: Any, flights: list[Flight], window_s: float) -> tuple[float, int]:
    from detect import monitor

    tls = [monitor(det, f, window_s, window_s) for f in flights]
    n = sum(len(t) for t in tls)
    return 100.0 * sum(int((t.decision != "healthy").sum()) for t in tls) / n, n


def calibration_gap() -> None:
    """Print false alarms of theoretical vs empirical chi-square thresholds on healthy data."""
    from pathlib import Path

    from flightdata import RotorFault, Wind, read_log, simulate_batch

    alpha = 0.05
    calm = Wind(mean_speed=0.5, turbulence=0.3)
    gusty = Wind(
        mean_speed=0.5,
        turbulence=0.3,
        gust_rate_per_min=30,
        gust_amplitude=3.0,
        gust_duration_s=1.0,
    )
    sev = (0.005, 0.01, 0.1, 0.2)
    faults = [None] * 10 + [RotorFault(rotor=1, onset_s=6.0, thrust_loss=s) for s in sev]
    winds = [calm] * 8 + [gusty] * 2 + [calm] * len(sev)
    fl = simulate_batch("mambo", 14.0, 200.0, "hover", winds, faults, list(range(700, 714)))
    fl = [f.slice_time(1.0, None) for f in fl]
    model = VARX(2, 2).fit(fl[:1])
    print(f"\n== false alarms at alpha = {alpha}, chi2 nis, 1 s windows (%, windows)")
    print("   simulated Mambo hover, VARX(2,2) fitted on 1 flight, calibration on 4, test on 3")
    for kind in ("theoretical", "empirical"):
        det = ChiSquareDetector(model, alpha, threshold=kind, step_s=0.25).fit(fl[1:5])
        fa_t, n_t = _fa(det, fl[5:8], 1.0)
        fa_g, n_g = _fa(det, fl[8:10], 1.0)
        print(
            f"   {kind:<12s} calibration {100 * det.healthy_false_alarm_:6.1f}  "
            f"unseen calm {fa_t:6.1f} (n={n_t})  unseen gusty {fa_g:6.1f} (n={n_g})"
        )
        from detect import monitor

        power = []
        for s, f in zip(sev, fl[10:]):
            tl = monitor(det, f, 1.0, 1.0)
            sel = tl.truth != "healthy"
            power.append(f"{s:.1%}: {100 * (tl.decision[sel] != 'healthy').mean():.0f}")
        print(f"   {'':<12s} detection after onset by thrust loss: {', '.join(power)}")
    root = Path(__file__).resolve().parents[2] / "shared" / "data" / "ardupilot-quad-props"
    if not root.is_dir():
        print("   (real logs not found: skipped)")
        return
    print("   real ArduPilot hover, VARX(2,2) fitted on good_1, 2 s windows at 10 Hz")
    for regime in ("hover", "straight"):
        a, b = (
            read_log(root / regime / f"good_{i}.bin").airborne().resample(10.0) for i in (1, 2)
        )
        m = VARX(2, 2).fit(a)
        for kind in ("theoretical", "empirical"):
            det = ChiSquareDetector(m, alpha, threshold=kind, window_s=2.0, step_s=0.5).fit([a])
            fa, n = _fa(det, [b], 2.0)
            print(
                f"   {regime:<9s}{kind:<12s} good_1 {100 * det.healthy_false_alarm_:6.1f}  "
                f"good_2 {fa:6.1f} (n={n})"
            )
            if kind == "empirical":
                rates = []
                for cut in ("cut05mm", "cut10mm", "cut20mm", "cut25mm"):
                    cf = [
                        read_log(root / regime / f"{cut}_{i}.bin").airborne().resample(10.0)
                        for i in (1, 2)
                    ]
                    r, _ = _fa(det, cf, 2.0)
                    rates.append(f"{cut} {r:.0f}")
                print(f"   {'':<21s}windows flagged on cut-propeller flights: {', '.join(rates)}")


def main() -> None:
    """Run the benchmark for both geometries."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=2000, help="windows per batch (2000)")
    ap.add_argument("--single", type=int, default=100, help="windows decided one at a time")
    ap.add_argument("--gap", action="store_true", help="also the calibration-gap table")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    for title, g in GEOMETRIES.items():
        bench_geometry(title, g, args.windows, args.single)
    if args.gap:
        calibration_gap()


if __name__ == "__main__":
    main()
