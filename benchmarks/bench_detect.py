"""Decisions per second of every statistical detector, batched, through monitor() and one
window at a time.

Two geometries (DESIGN.md): the quad, 1 s windows at 200 Hz, m = 3, n = 4, VARX(12, 12, 0);
the hexa, 10 s windows at 10 Hz, m = 3, n = 6, VARX(3, 3, 0). Each detector decides the
same windows three times in one run: through ``decide_batch`` on a ``Windows`` batch,
through ``monitor()`` on the flight (``latency_windows=0``: the batch alone), and one
window per call (what a live monitor pays, ``monitor``'s ``latency_s``). The named
baseline is a plain loop (``VARX.residuals`` and ``numpy.linalg.solve`` per window);
ratios are printed against it. Targets: at least 20,000 chi-square decisions/s batched on
one core; SPRT and CUSUM through ``monitor()`` at least as fast as the baseline, Kalman
within 3x of chi-square (issue 18). The CUSUM threshold's Markov-chain ARL is timed
against the dense LU solve it replaced.

Rates are per CPU second of this process (``time.process_time``, best of 3), BLAS pools
at one thread (``threadpoolctl``): on a shared machine wall time measures the
neighbours, not the code.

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
from threadpoolctl import threadpool_limits  # noqa: E402

from detect import (  # noqa: E402
    ChiSquareDetector,
    CUSUMDetector,
    KalmanInnovationDetector,
    MultipleModelDetector,
    SPRTDetector,
    WindowStatsDetector,
    monitor,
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


def bench_geometry(title: str, g: dict, W: int, n_single: int) -> dict[str, float]:
    """Print decisions per second of every detector for one window geometry; return the
    rates the targets of issue 18 compare."""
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
        "kalman": KalmanInnovationDetector(model).fit(),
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
    head = ("batched /s", "monitor /s", "single /s", "batch/base", "mon/base")
    print(f"   {'detector':<18s}" + "".join(f"{h:>12s}" for h in head))
    rates = {"baseline": base}
    for name, det in dets.items():

        def run_batch(det: Any = det) -> None:
            det.reset()
            det.decide_batch(batch)

        def run_monitor(det: Any = det) -> None:
            monitor(det, test, L / fs, L / fs, latency_windows=0)

        def run_single(det: Any = det) -> None:
            det.reset()
            for w in one_batches:
                det.decide_batch(w)

        rb = _rate(run_batch, len(batch))
        rm = _rate(run_monitor, len(batch))
        rs = _rate(run_single, len(one_batches))
        rates[name], rates[name + " monitor"] = rb, rm
        cells = (f"{rb:12,.0f}", f"{rm:12,.0f}", f"{rs:12,.0f}", f"{rb / base:12.2f}")
        print(f"   {name:<18s}" + "".join(cells) + f"{rm / base:12.2f}")
    return rates


def _dense_markov_arl(h: float, cdf: Any, M: int = 200) -> float:
    """The Brook-Evans ARL as computed before issue 18: the full chain, a dense LU."""
    w = 2.0 * h / (2 * M - 1)
    x = np.arange(M) * w
    offsets = np.arange(-(M - 1), M)
    edges = cdf(np.concatenate([(offsets - 0.5) * w, [(M - 0.5) * w]]))
    band = edges[1:] - edges[:-1]
    R = band[np.arange(M)[None, :] - np.arange(M)[:, None] + (M - 1)]
    R[:, 0] = cdf(0.5 * w - x)
    return float(np.linalg.solve(np.eye(M) - R, np.ones(M))[0])


def bench_cusum_threshold() -> float:
    """Print the time of one Markov-chain ARL and return dense / Toeplitz."""
    from scipy import stats

    from detect._cusum import increment_cdf, markov_chain_arl

    cdf = increment_cdf("variance", 3, 2.0, 0.0)
    off, c = -1.5 * np.log(2.0), 0.25

    def stats_cdf(z: np.ndarray) -> np.ndarray:  # the increment cdf before issue 18
        return stats.chi2.cdf(np.maximum((z - off) / c, 0.0), 3)

    h = 4.608  # arl0 = 1000 samples
    dense = 1.0 / _rate(lambda: [_dense_markov_arl(h, stats_cdf) for _ in range(50)], 50)
    fast = 1.0 / _rate(lambda: [markov_chain_arl(h, cdf) for _ in range(50)], 50)
    print("\n== CUSUM threshold: one Brook-Evans ARL, 200 states (variance LLR, m=3, k=2)")
    print(f"   baseline (dense LU of I - R, scipy.stats cdf): {1e3 * dense:.3f} ms")
    print(f"   Toeplitz + Sherman-Morrison, scipy.special cdf: {1e3 * fast:.3f} ms")
    return dense / fast


def _fa(det: Any, flights: list[Flight], window_s: float) -> tuple[float, int]:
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
    """Run the benchmark for both geometries and print the ratios of issue 18."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=2000, help="windows per batch (2000)")
    ap.add_argument("--single", type=int, default=100, help="windows decided one at a time")
    ap.add_argument("--gap", action="store_true", help="also the calibration-gap table")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    with threadpool_limits(1):
        rates = {t: bench_geometry(t, g, args.windows, args.single) for t, g in GEOMETRIES.items()}
        arl_speedup = bench_cusum_threshold()
        print("\n== ratios (one run, one BLAS thread; targets of issue 18)")
        for title, r in rates.items():
            print(f"   {title.split(',')[0]}:")
            for name in ("sprt variance", "cusum variance"):
                print(
                    f"     {name:<15s} through monitor() / baseline loop "
                    f"{r[name + ' monitor'] / r['baseline']:6.2f}  (target >= 1)"
                )
            print(
                f"     kalman          batched / chi2 nis batched        "
                f"{r['kalman'] / r['chi2 nis']:6.2f}  (target >= 0.33)"
            )
            print(
                f"     kalman          through monitor() / chi2 monitor  "
                f"{r['kalman monitor'] / r['chi2 nis monitor']:6.2f}  (target >= 0.33)"
            )
        print(f"   CUSUM ARL (fit): dense LU / Toeplitz {arl_speedup:.1f}")
        if args.gap:
            calibration_gap()


if __name__ == "__main__":
    main()
