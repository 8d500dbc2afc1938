"""Benchmark of the TSNN: feature extraction speed and training time.

Run: ``.venv/bin/python benchmarks/bench_tsnn.py [--quick]``

1. Windows/s of :func:`classify.residual_ccf_features` (FFT) against the direct
   ``numpy.correlate`` loop (:func:`classify._ccf.ccf_direct`), measured in one run on
   the 1029-feature case (m = 3, n = 4, L = 20, 200-sample windows) and the 486-feature
   case (m = 3, n = 6, L = 5, 100-sample windows). Target: >= 2,000 windows/s on one core.
2. Training time of :class:`detect.TSNNDetector` on the ``mambo`` protocol (healthy
   VARX(12,12,0) with cross-fitting, 1029 features, 8 hidden units). Target: < 30 s.

Set ``FDI_CACHE=/some/dir`` to cache the simulated scenario between runs.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _tsnn_data import mambo_protocol

from classify import residual_ccf_features
from classify._ccf import ccf_direct
from detect import TSNNDetector
from sysid import VARX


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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, quick scenario")
    args = ap.parse_args()
    bench_features(args.quick)
    bench_training(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
