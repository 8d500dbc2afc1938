"""Benchmark: the full VARX order sweep against per-order refits, and scaling in N, in one run.

Part 1. Grid: na, nb in 1..20, nk in {0, 1} (800 orders) on N = 3000 samples, m = 3
outputs, n = 4 inputs. Timed, best of ``--repeat`` runs each:

* ours: ``sysid.select_order`` (one regressor, one QR, order-recursive scoring);
* (a) a loop calling ``numpy.linalg.lstsq`` per order on a regressor built per order
  (same common rows, same criteria);
* (b) statsmodels: ``VAR(y, exog=<hand-built lagged u>).fit(na, trend="n")`` per order;
* the single largest fit, ``VARX(20, 20, 1).fit``.

Printed as ratios measured in this run. Targets: (a) / ours >= 30, ours / largest fit
<= 3.

Part 2 (issue 18), scaling in N from 1e4 to 1e6 (``--sizes``): the 800-order sweep and
one ``VARX(12, 12, 0).fit``, best of ``--repeat`` runs interleaved over the sizes (so a
change of machine load hits every size alike). Printed: the time exponent (slope of the
least-squares line through log time against log N; also over the top decade of N, where
the sweep's N-independent scoring of the 800 orders no longer counts), the peak traced memory
(``tracemalloc``) at the largest N as a multiple of the input (y and u, float64), and,
as a named baseline up to ``--baseline-max`` rows, the previous method: one
``numpy.linalg.qr(mode="r")`` of the whole regressor ``[Phi | Y]`` of the sweep.
Targets: exponents <= 1.05, memory <= 5x the input.

Part 3 (issue 18), leave-one-flight-out: ``VARX(12, 12, 0).fit_folds`` over ``--folds``
flights of 20,000 samples (one fold per flight) against (d) a fresh ``VARX.fit`` per fold
on the other flights; the largest coefficient difference is printed too.

BLAS is limited to one thread (the machine is shared).

Usage: ``.venv/bin/python benchmarks/bench_sysid.py [--repeat 3] [--sm-every 1]
[--sizes 1e4,3e4,1e5,3e5,1e6] [--baseline-max 1e5] [--no-scaling] [--folds 10]``
(``--sm-every k`` times statsmodels on every k-th order and scales up, printed as such).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time
import tracemalloc
import warnings

import numpy as np

from sysid import VARX, information_criteria, select_order

NA = NB = range(1, 21)
NK = (0, 1)
P_MAX = 20


def make_data(N: int = 3000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A stable VARX(2, 2, 0) with m = 3, n = 4 driven by white inputs."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((N, 4))
    y = np.zeros((N, 3))
    A1 = 0.4 * np.eye(3)
    A2 = -0.2 * np.eye(3)
    B0 = rng.uniform(-1, 1, (3, 4))
    B1 = rng.uniform(-1, 1, (3, 4))
    e = 0.1 * rng.standard_normal((N, 3))
    for t in range(2, N):
        y[t] = A1 @ y[t - 1] + A2 @ y[t - 2] + B0 @ u[t] + B1 @ u[t - 1] + e[t]
    return y, u


def orders() -> list[tuple[int, int, int]]:
    return [(na, nb, nk) for nk in NK for nb in NB for na in NA]


def lstsq_loop(y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Baseline (a): build the regressor and solve with lstsq for every order."""
    N = y.shape[0]
    Y = y[P_MAX:]
    YtY = np.sum(Y**2, axis=0)
    out = []
    for na, nb, nk in orders():
        cols = [y[P_MAX - i : N - i] for i in range(1, na + 1)]
        cols += [u[P_MAX - i - nk : N - i - nk] for i in range(nb)]
        Phi = np.concatenate(cols, axis=1)
        theta, *_ = np.linalg.lstsq(Phi, Y, rcond=None)
        E = Y - Phi @ theta
        d = 3 * (3 * na + 4 * nb)
        out.append(information_criteria(E.T @ E, YtY, Y.shape[0], d)["bic"])
    return np.array(out)


def statsmodels_loop(y: np.ndarray, u: np.ndarray, every: int) -> tuple[np.ndarray, int]:
    """Baseline (b): statsmodels VAR with a hand-built lagged exog, per order."""
    from statsmodels.tsa.api import VAR

    N = y.shape[0]
    out = []
    todo = orders()[::every]
    for na, nb, nk in todo:
        # rows p_max..N-1 for every order: the VAR sees samples from p_max - na
        s = P_MAX - na
        # exog[t] = [u[t - nk], ..., u[t - nk - nb + 1]] (zeros before the start, never used)
        lagged = np.zeros((N, 4 * nb))
        for i in range(nb):
            lag = i + nk
            lagged[lag:, 4 * i : 4 * i + 4] = u[: N - lag]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = VAR(y[s:], exog=lagged[s:]).fit(na, trend="n")
        out.append(np.log(np.trace(res.sigma_u_mle)))
    return np.array(out), len(todo)


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, value = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
    return best, value


def scaling_data(N: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """m = 3 first-order autoregressive outputs and n = 4 white inputs (cost does not
    depend on the dynamics; a loop simulation of 1e6 samples would dominate the run)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(seed)
    u = rng.standard_normal((N, 4))
    y = lfilter([1.0], [1.0, -0.5], rng.standard_normal((N, 3)), axis=0) + 0.3 * u[:, :3]
    return y, u


def whole_qr(y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Baseline (c): the previous sweep factorisation, one QR of the whole [Phi | Y]."""
    N = y.shape[0]
    cols = [y[P_MAX - i : N - i] for i in range(1, 21)]
    cols += [u[P_MAX - i : N - i] for i in range(0, 21)]
    return np.linalg.qr(np.concatenate(cols + [y[P_MAX:]], axis=1), mode="r")


def peak_memory(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def scaling(sizes: list[int], repeat: int, baseline_max: int) -> None:
    data = {N: scaling_data(N) for N in sizes}
    jobs = {
        "sweep": lambda y, u: select_order(y, u, na=NA, nb=NB, nk=NK, progress=False),
        "fit": lambda y, u: VARX(12, 12, 0).fit(y, u),
        "whole QR (c)": whole_qr,
    }
    best = {(name, N): np.inf for name in jobs for N in sizes}
    for _ in range(repeat):
        for N in sizes:
            for name, fn in jobs.items():
                if name == "whole QR (c)" and N > baseline_max:
                    continue
                t0 = time.perf_counter()
                fn(*data[N])
                best[name, N] = min(best[name, N], time.perf_counter() - t0)
    print(f"\nscaling in N (best of {repeat}, interleaved), m = 3, n = 4, BLAS threads = 1")
    print("N            " + "".join(f"{N:>11.0e}" for N in sizes))
    for name in jobs:
        row = [best[name, N] for N in sizes]
        cells = [f"{t:10.3f}s" if np.isfinite(t) else f"{'-':>11}" for t in row]
        print(f"{name:<13}" + "".join(cells))
    logN = np.log(sizes)
    for name in ("sweep", "fit"):
        slope = np.polyfit(logN, np.log([best[name, N] for N in sizes]), 1)[0]
        span = f"N {sizes[0]:.0e}..{sizes[-1]:.0e}"
        # the sweep's scoring of 800 orders costs the same at every N: the upper sizes
        # show the factorisation's own exponent
        upper = [N for N in sizes if N >= sizes[-1] / 10] if len(sizes) > 2 else sizes
        hi = np.polyfit(np.log(upper), np.log([best[name, N] for N in upper]), 1)[0]
        print(f"time exponent {name:<5} = {slope:.3f}   (target <= 1.05; {span}); "
              f"{hi:.3f} over N {upper[0]:.0e}..{upper[-1]:.0e}")  # fmt: skip
    Nb = max((N for N in sizes if N <= baseline_max), default=None)
    if Nb is not None:
        r = best["whole QR (c)", Nb] / best["sweep", Nb]
        print(f"ratio (c) whole QR / ours sweep at N = {Nb:.0e}: {r:.2f} (its QR alone)")
    N = sizes[-1]
    y, u = data[N]
    inp = y.nbytes + u.nbytes
    for name in ("sweep", "fit"):
        peak = peak_memory(lambda fn=jobs[name]: fn(y, u))
        print(f"peak memory {name:<5} at N = {N:.0e}: {peak / 2**20:7.1f} MiB = "
              f"{peak / inp:.2f} x the input ({inp / 2**20:.1f} MiB)   (target <= 5)")  # fmt: skip


def folds(n_flights: int, repeat: int) -> None:
    fl = [scaling_data(20_000, seed=s) for s in range(n_flights)]
    ys, us = [y for y, _ in fl], [u for _, u in fl]

    def fresh():
        return [
            VARX(12, 12, 0).fit(ys[:i] + ys[i + 1 :], us[:i] + us[i + 1 :])
            for i in range(n_flights)
        ]

    t_folds, got = best_of(lambda: VARX(12, 12, 0).fit_folds(ys, u=us), repeat)
    t_fresh, ref = best_of(fresh, 1)
    diff = max(float(np.max(np.abs(a._theta() - b._theta()))) for a, b in zip(got, ref))
    print(f"\nleave-one-flight-out, {n_flights} flights x 20,000 samples, VARX(12, 12, 0)")
    print(f"ours  fit_folds             {t_folds * 1e3:9.1f} ms")
    print(f"(d)   fresh fit per fold    {t_fresh * 1e3:9.1f} ms")
    print(f"ratio (d) / ours     = {t_fresh / t_folds:7.2f}; max |coef. difference| {diff:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sm-every", type=int, default=1)
    ap.add_argument("--sizes", default="1e4,3e4,1e5,3e5,1e6")
    ap.add_argument("--baseline-max", type=float, default=1e5)
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--folds", type=int, default=10)
    args = ap.parse_args()
    y, u = make_data()
    t_ours, sel = best_of(
        lambda: select_order(y, u, na=NA, nb=NB, nk=NK, progress=False), args.repeat
    )
    t_big, _ = best_of(lambda: VARX(20, 20, 1).fit(y, u), args.repeat)
    t_lstsq, bic_loop = best_of(lambda: lstsq_loop(y, u), 1)
    t_sm, (sm_vals, n_sm) = best_of(lambda: statsmodels_loop(y, u, args.sm_every), 1)
    t_sm_full = t_sm * len(orders()) / n_sm
    ours_sub = sel.table.set_index(["na", "nb", "nk"]).loc[orders()[:: args.sm_every]]
    ln_tr = (
        ours_sub["bic"].to_numpy()
        - ours_sub["n_params"].to_numpy() * np.log(sel.n_obs) / sel.n_obs
    )
    rel_sm = np.max(np.abs(ln_tr - sm_vals))
    table = sel.table.set_index(["na", "nb", "nk"]).loc[orders()]
    rel = np.max(np.abs(table["bic"].to_numpy() / bic_loop - 1))
    print(f"grid: {len(orders())} orders, N = 3000, m = 3, n = 4, BLAS threads = 1")
    print(f"ours  select_order            {t_ours * 1e3:9.1f} ms")
    print(f"      single VARX(20,20,1).fit {t_big * 1e3:9.1f} ms")
    print(f"(a)   lstsq loop              {t_lstsq * 1e3:9.1f} ms")
    sm_note = "" if n_sm == len(orders()) else f" (timed {n_sm} orders, scaled)"
    print(f"(b)   statsmodels VAR loop    {t_sm_full * 1e3:9.1f} ms{sm_note}")
    print(f"ratio (a) / ours     = {t_lstsq / t_ours:7.1f}   (target >= 30)")
    print(f"ratio (b) / ours     = {t_sm_full / t_ours:7.1f}")
    print(f"ratio ours / largest = {t_ours / t_big:7.2f}   (target <= 3)")
    print(f"max relative BIC difference vs (a): {rel:.2e}; max |ln tr Sigma| difference vs "
          f"(b): {rel_sm:.2e}; chosen VARX{sel.order}")  # fmt: skip
    if not args.no_scaling:
        sizes = [int(float(x)) for x in args.sizes.split(",")]
        scaling(sizes, args.repeat, int(args.baseline_max))
    if args.folds > 1:
        folds(args.folds, args.repeat)


if __name__ == "__main__":
    main()
