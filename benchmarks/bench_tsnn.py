"""Benchmark of the TSNN: feature extraction speed and training time.

Run: ``.venv/bin/python benchmarks/bench_tsnn.py [--quick]``

1. Windows/s of :func:`classify.residual_ccf_features` (FFT) against the direct
   ``numpy.correlate`` loop (:func:`classify._ccf.ccf_direct`), measured in one run on
   the 1029-feature case (m = 3, n = 4, L = 20, 200-sample windows) and the 486-feature
   case (m = 3, n = 6, L = 5, 100-sample windows). Target: >= 2,000 windows/s on one core.
2. Training time of :class:`detect.TSNNDetector` on the ``mambo`` protocol (healthy
   VARX(12,12,0) with cross-fitting, 1029 features, 8 hidden units). Target: < 30 s.
3. Issue 18: one TSNN fit on the real ArduPilot hover set (the 10 logs of
   ``ardupilot-quad-props/hover``, resampled to 10 Hz, airborne part; ``good_*`` healthy,
   the others ``"cut"``) with the registry's defaults (``max_lag=5, hidden=8, window_s=10,
   step_s=1``; 3 restarts, 100 iterations) on the healthy VARX chosen by ``select_order``,
   against one ``select_order`` default-grid sweep (800 orders) of the same 10 flights, and
   of the healthy flights only. Target: the fit within 20x the sweep. Also the kernels of
   one Levenberg-Marquardt iteration at the fit's size (Cholesky, triangular inverse, the
   Gram J J', and the eigendecomposition that could replace them). Times are CPU seconds of
   this process (``time.process_time``, best of ``--repeat``) with BLAS at one thread
   (``threadpoolctl``): on a shared machine wall time measures the neighbours; the load
   average is printed. Skipped, saying why, without the shared data folder
   (``$FDI_SHARED_DATA``, default ``../shared/data`` beside the repository).

Set ``FDI_CACHE=/some/dir`` to cache the simulated scenario between runs.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import scipy.linalg
from threadpoolctl import threadpool_limits

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _tsnn_data import mambo_protocol

from classify import residual_ccf_features
from classify._ccf import ccf_direct
from classify._mlp_jacobian import TanhMLPProblem
from detect import TSNNDetector
from flightdata import HEALTHY, read_log
from sysid import VARX, select_order

ROOT = Path(__file__).resolve().parents[1]


def _rate(fn, n_windows: int, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_windows / best


def bench_features(quick: bool) -> None:
    rng = np.random.default_rng(0)
    print("Feature extraction, windows/s (best of 3, one run; baseline: numpy.correlate loop)")
    print(f"{'case':<28s}{'FFT':>12s}{'direct':>12s}{'ratio':>9s}{'target':>10s}")
    for m, n, L, N in ((3, 4, 20, 200), (3, 6, 5, 100)):
        W = 500 if quick else 2000
        e, u = rng.normal(size=(W, N, m)), rng.normal(size=(W, N, n))
        Wd = 20 if quick else 100
        x = np.concatenate([e[:Wd], u[:Wd]], axis=2)
        fft = _rate(lambda e=e, u=u, L=L: residual_ccf_features(e, u, L), W)
        direct = _rate(lambda x=x, L=L: ccf_direct(x, L), Wd, repeat=1)
        F = (m + n) ** 2 * (L + 1)
        case = f"{F} feat (m={m},n={n},L={L})"
        print(f"{case:<28s}{fft:12.0f}{direct:12.0f}{fft / direct:8.1f}x{'>= 2000':>10s}")


def bench_training(quick: bool) -> None:
    model_flights, healthy, faulty, _ = mambo_protocol(seed=0, quick=quick)
    na = 4 if quick else 12
    det = TSNNDetector(VARX(na, na, 0), max_lag=20, hidden=8, model_flights=model_flights)
    model = VARX(na, na, 0).fit(model_flights)
    det.set_params(model=model)
    t0 = time.perf_counter()
    det.fit(healthy, faulty)
    dt = time.perf_counter() - t0
    clf = det.classifier_
    print()
    print(
        f"Training on the mambo protocol{' (quick)' if quick else ''}: {det.n_windows_} windows "
        f"({det.class_counts_}), {det.n_features_} features, {clf.n_weights_} weights, "
        f"space={clf.space_}"
    )
    print(
        f"  {dt:.2f} s for {det.n_restarts} restarts (target < 30 s); gamma = {clf.gamma_:.1f}, "
        f"iterations of the kept fit = {clf.n_iter_}; cross-fitted {len(det.cross_fitted_)} "
        "flights"
    )


def _cpu_best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def _hover_logs() -> list[str] | None:
    env = os.environ.get("FDI_SHARED_DATA")
    for d in ([Path(env)] if env else []) + [ROOT.parent / "shared" / "data"]:
        paths = sorted(glob.glob(str(d / "ardupilot-quad-props" / "hover" / "*.bin")))
        if paths:
            return paths
    return None


def bench_hover_ratio(repeat: int) -> None:
    print()
    print("Issue 18: one TSNN fit on the ArduPilot hover set against one select_order sweep")
    paths = _hover_logs()
    if paths is None:
        print(
            "  skipped: no ardupilot-quad-props/hover/*.bin under $FDI_SHARED_DATA or "
            f"{ROOT.parent / 'shared' / 'data'} (the real logs are not in the repository)"
        )
        return
    flights = []
    for p in paths:
        f = read_log(p).resample(10.0).airborne()
        flights.append(f.replace(label=HEALTHY if Path(p).name.startswith("good") else "cut"))
    healthy = [f for f in flights if f.label == HEALTHY]
    faulty = [f for f in flights if f.label != HEALTHY]
    with threadpool_limits(1):
        sweep_all = _cpu_best(lambda: select_order(flights), max(repeat, 3))
        sweep_h = _cpu_best(lambda: select_order(healthy), max(repeat, 3))
        model = VARX(*select_order(healthy).order).fit(healthy)
        det = TSNNDetector(model, max_lag=5, hidden=8, window_s=10.0, step_s=1.0, seed=0)
        fit = _cpu_best(lambda: det.fit(healthy, faulty), repeat)
        clf = det.classifier_
        # the kernels of one iteration, on the kept fit's curvature (no flight is
        # cross-fitted with a fitted model, so these are the training features)
        X = np.concatenate([det.features_of(f.window_array(10.0, 1.0)) for f in flights])
        T = -np.ones((X.shape[0], len(clf.classes_)))
        prob = TanhMLPProblem((X - clf.mean_) / clf.scale_, T, clf.hidden)
        W1, W2 = clf.coefs_
        b1, b2 = clf.intercepts_
        st = prob.prepare(np.concatenate([W1.ravel(), b1, W2.ravel(), b2]))
        t_gram = _cpu_best(lambda: prob.gram(st), 5)
        A = np.asfortranarray(clf.beta_ * prob.gram(st) + clf.alpha_ * np.eye(prob.n_errors))
        t_chol = _cpu_best(lambda: scipy.linalg.cho_factor(A, lower=True), 5)
        L = scipy.linalg.cho_factor(A, lower=True)[0]
        t_trtri = _cpu_best(lambda: scipy.linalg.lapack.dtrtri(L, lower=1), 5)
        t_eigh = _cpu_best(lambda: np.linalg.eigh(A), 2)
    n_e = prob.n_errors
    print(
        f"  {len(flights)} flights ({len(healthy)} healthy), healthy "
        f"VARX{(model.na, model.nb, model.nk)}; "
        f"{det.n_windows_} windows x {det.n_features_} features, {clf.n_weights_} weights, "
        f"space={clf.space_} ({n_e} x {n_e}), kept fit {clf.n_iter_} iterations, "
        f"{det.n_restarts} restarts"
    )
    print(f"  select_order, 10 flights:   {sweep_all:8.3f} s CPU")
    print(f"  select_order, healthy only: {sweep_h:8.3f} s CPU")
    print(f"  TSNN fit:                   {fit:8.3f} s CPU")
    for name, base in (("10 flights", sweep_all), ("healthy only", sweep_h)):
        ratio = fit / base
        verdict = "meets" if ratio <= 20 else "misses"
        print(f"  fit / sweep ({name}): {ratio:7.1f}x (target <= 20x: {verdict})")
    print(
        f"  kernels at N_e = {n_e}, ms CPU: Cholesky {1e3 * t_chol:.1f}, triangular inverse "
        f"{1e3 * t_trtri:.1f}, Gram J J' {1e3 * t_gram:.1f}, eigh {1e3 * t_eigh:.0f} "
        f"(= {t_eigh / t_chol:.0f} Choleskys)"
    )
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"  load average: {load} on {os.cpu_count()} cores")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, quick scenario")
    ap.add_argument("--repeat", type=int, default=1, help="TSNN fits timed (best is kept)")
    ap.add_argument("--only", choices=("features", "training", "hover"), help="one part")
    args = ap.parse_args()
    if args.only in (None, "features"):
        bench_features(args.quick)
    if args.only in (None, "training"):
        bench_training(args.quick)
    if args.only in (None, "hover"):
        bench_hover_ratio(args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
