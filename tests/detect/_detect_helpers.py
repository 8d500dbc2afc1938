"""Test helpers for the detect tests: a known VARX, data simulated from it, and a
small stand-in with the sysid.VARX contract (fit / residuals / residuals_batch).

The stand-in lets the detector tests set a *perfectly known* model (the true A, B, Sigma)
so that the theoretical null distributions hold exactly; it is checked against
numpy.linalg.lstsq below and is never used by package code.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from flightdata import Flight


@pytest.fixture(autouse=True, scope="module")
def one_blas_thread():
    """One BLAS thread (import this fixture into a test module): the CI machine is shared,
    and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


class KnownVARX:
    """Minimal VARX with the sysid contract: y[t] = sum A_i y[t-i] + sum B_j u[t-j-nk] + c + e."""

    def __init__(self, na: int = 1, nb: int = 0, nk: int = 0, *, trend: str = "n") -> None:
        self.na, self.nb, self.nk, self.trend = na, nb, nk, trend

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        return {"na": self.na, "nb": self.nb, "nk": self.nk, "trend": self.trend}

    def set_params(self, **params: Any) -> KnownVARX:
        for k, v in params.items():
            setattr(self, k, v)
        return self

    # ------------------------------------------------------------------ known model
    @classmethod
    def known(cls, A, B, sigma, *, nk: int = 0, c=None) -> KnownVARX:
        A, B = np.asarray(A, float), np.asarray(B, float)
        self = cls(A.shape[0], B.shape[0], nk, trend="n" if c is None else "c")
        m = A.shape[1]
        self.A_, self.B_ = A, B
        self.c_ = np.zeros(m) if c is None else np.asarray(c, float)
        self._finish(np.asarray(sigma, float), B.shape[2] if B.ndim == 3 else 0)
        return self

    def _finish(self, sigma: np.ndarray, n: int) -> None:
        m = self.A_.shape[1]
        self.sigma_ = sigma
        self.n_outputs_, self.n_inputs_ = m, n
        self.max_lag_ = max(self.na, self.nk + self.nb - 1) if self.nb > 0 else self.na
        self.y_names_ = [f"y{i}" for i in range(m)]
        self.u_names_ = [f"u{i}" for i in range(n)]

    # ------------------------------------------------------------------ fit (OLS)
    def fit(self, data, u=None) -> KnownVARX:
        flights = [data] if isinstance(data, Flight) else list(data)
        X, T = [], []
        for f in flights:
            Xi, Ti = self._regressors(f.y, f.u)
            X.append(Xi)
            T.append(Ti)
        X, T = np.vstack(X), np.vstack(T)
        theta = np.linalg.lstsq(X, T, rcond=None)[0]
        m, n = T.shape[1], flights[0].n
        k = 0
        self.A_ = np.stack([theta[k + i * m : k + (i + 1) * m].T for i in range(self.na)])
        k += self.na * m
        self.B_ = np.stack([theta[k + j * n : k + (j + 1) * n].T for j in range(self.nb)])
        if self.nb == 0:
            self.B_ = np.zeros((0, m, n))
        k += self.nb * n
        self.c_ = theta[k] if self.trend == "c" else np.zeros(m)
        E = T - X @ theta
        self._finish(E.T @ E / (E.shape[0] - X.shape[1]), n)
        return self

    def _regressors(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = max(self.na, self.nk + self.nb - 1) if self.nb > 0 else self.na
        L = y.shape[0]
        cols = [y[p - i : L - i] for i in range(1, self.na + 1)]
        cols += [u[p - j - self.nk : L - j - self.nk] for j in range(self.nb)]
        if self.trend == "c":
            cols.append(np.ones((L - p, 1)))
        return np.hstack(cols), y[p:]

    # ------------------------------------------------------------------ residuals
    def residuals_batch(self, Y: np.ndarray, U: np.ndarray) -> np.ndarray:
        p, L = self.max_lag_, Y.shape[1]
        E = Y[:, p:].copy()
        for i in range(1, self.na + 1):
            E -= Y[:, p - i : L - i] @ self.A_[i - 1].T
        for j in range(self.nb):
            E -= U[:, p - j - self.nk : L - j - self.nk] @ self.B_[j].T
        return E - self.c_

    def residuals(self, data, u=None) -> np.ndarray:
        if isinstance(data, Flight):
            return self.residuals_batch(data.y[None], data.u[None])[0]
        y = np.asarray(data, float)
        uu = np.zeros((y.shape[0], 0)) if u is None else np.asarray(u, float)
        return self.residuals_batch(y[None], uu[None])[0]


# ---------------------------------------------------------------------- true systems
#: A stable 3-output, 4-input VARX(2, 2, 0), similar in size to the quad model.
A_TRUE = np.array(
    [
        [[0.5, 0.1, 0.0], [0.0, 0.4, 0.1], [0.05, 0.0, 0.3]],
        [[-0.2, 0.0, 0.0], [0.0, -0.1, 0.0], [0.0, 0.05, -0.1]],
    ]
)
B_TRUE = np.array(
    [
        [[0.3, -0.3, 0.3, -0.3], [0.3, 0.3, -0.3, -0.3], [0.2, -0.2, -0.2, 0.2]],
        [[0.1, -0.1, 0.1, -0.1], [0.1, 0.1, -0.1, -0.1], [0.0, 0.0, 0.0, 0.0]],
    ]
)
SIGMA_TRUE = np.array([[1.0, 0.3, 0.1], [0.3, 0.8, 0.0], [0.1, 0.0, 0.5]])


def true_model() -> KnownVARX:
    """The perfectly known model that generated :func:`simulate_flight` data."""
    return KnownVARX.known(A_TRUE, B_TRUE, SIGMA_TRUE)


def simulate_flight(
    duration_s: float = 20.0,
    fs: float = 200.0,
    *,
    seed: int = 0,
    label: str = "healthy",
    noise_scale: float = 1.0,
    mean_shift: Any = None,
    input_gain: Any = None,
    onset_s: float | None = None,
    A=None,
    B=None,
    sigma=None,
) -> Flight:
    """Simulate the true VARX driven by coloured random inputs.

    ``noise_scale`` multiplies the innovation standard deviation (variance inflation
    ``k = noise_scale**2``), ``mean_shift`` adds a constant to the innovations,
    ``input_gain`` scales the input matrix columns (a rotor losing thrust); each
    applies from ``onset_s`` (default: the whole flight).
    """
    rng = np.random.default_rng(seed)
    A = A_TRUE if A is None else np.asarray(A)
    B = B_TRUE if B is None else np.asarray(B)
    sigma = SIGMA_TRUE if sigma is None else np.asarray(sigma)
    N = int(round(duration_s * fs))
    m, n = A.shape[1], B.shape[2]
    # inputs: AR(1) coloured noise, as motor commands around a trim
    w = rng.standard_normal((N, n))
    u = np.zeros((N, n))
    for t in range(1, N):
        u[t] = 0.8 * u[t - 1] + 0.6 * w[t]
    e = rng.standard_normal((N, m)) @ np.linalg.cholesky(sigma).T
    start = 0 if onset_s is None else int(round(onset_s * fs))
    Bf = np.repeat(B[None], N, axis=0)
    if input_gain is not None:
        Bf[start:] = B * np.asarray(input_gain, float)[None, None, :]
    e[start:] *= noise_scale
    if mean_shift is not None:
        e[start:] += np.asarray(mean_shift, float)
    # exogenous part and innovations first (vectorised), then the AR recursion
    x = e.copy()
    for j in range(B.shape[0]):
        x[j:] += np.einsum("tmn,tn->tm", Bf[j:, j], u[: N - j])
    y = np.zeros((N, m))
    na = A.shape[0]
    for t in range(N):
        acc = x[t]
        for i in range(1, min(na, t) + 1):
            acc = acc + A[i - 1] @ y[t - i]
        y[t] = acc
    meta = {"name": f"sim-{label}-{seed}"}
    if onset_s is not None:
        meta["fault_onset_s"] = float(onset_s)
    return Flight(np.arange(N) / fs, y, u, label=label, meta=meta, fs=fs)
