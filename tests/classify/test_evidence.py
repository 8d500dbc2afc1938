"""Tests of classify._evidence: trainbr against the closed-form evidence of a linear model."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from classify import trainbr
from classify._evidence import TrainBRResult


class _Linear:
    """r = Phi w - t: a linear-in-parameters problem with a closed-form evidence."""

    def __init__(self, Phi: np.ndarray, t: np.ndarray) -> None:
        self.Phi, self.t = Phi, t
        self.n_errors, self.n_weights = Phi.shape

    def prepare(self, w):
        return w

    def residuals(self, w):
        return self.Phi @ w - self.t

    def jvp(self, w, v):
        return self.Phi @ v

    def vjp(self, w, r):
        return self.Phi.T @ r

    def gram(self, w):
        return self.Phi @ self.Phi.T

    def jacobian(self, w):
        return self.Phi


def _closed_form_log_evidence(log_ab, Phi, t):
    """ln p(t | alpha, beta) for prior exp(-alpha |w|^2), likelihood exp(-beta |r|^2)."""
    a, b = np.exp(log_ab)
    N, k = Phi.shape
    A = 2 * (b * Phi.T @ Phi + a * np.eye(k))
    w = np.linalg.solve(A / 2, b * Phi.T @ t)
    r = Phi @ w - t
    F = b * r @ r + a * w @ w
    return (
        -F
        - 0.5 * np.linalg.slogdet(A)[1]
        + 0.5 * k * np.log(2 * np.pi)
        - 0.5 * k * np.log(np.pi / a)
        - 0.5 * N * np.log(np.pi / b)
    )


@pytest.fixture(scope="module")
def linear_problem():
    rng = np.random.default_rng(0)
    N, k = 200, 8
    Q, _ = np.linalg.qr(rng.normal(size=(N, k)))
    V, _ = np.linalg.qr(rng.normal(size=(k, k)))
    # four well-determined directions, four nearly unidentifiable ones
    sv = np.array([30, 25, 20, 15, 0.03, 0.02, 0.01, 0.005])
    Phi = Q @ np.diag(sv) @ V.T
    t = Phi @ (V @ np.array([1, -1, 0.5, 2, 1, 1, 1, 1.0])) + 0.3 * rng.normal(size=N)
    opt = optimize.minimize(
        lambda th: -_closed_form_log_evidence(th, Phi, t),
        [0.0, 0.0],
        method="Nelder-Mead",
        options=dict(xatol=1e-10, fatol=1e-12, maxiter=5000),
    )
    return Phi, t, np.exp(opt.x), -opt.fun, sv


@pytest.mark.parametrize("space", ["weight", "sample"])
def test_trainbr_reaches_the_closed_form_evidence_maximum(linear_problem, space):
    Phi, t, (alpha, beta), logev, sv = linear_problem
    w0 = np.random.default_rng(3).normal(size=Phi.shape[1])
    res = trainbr(_Linear(Phi, t), w0, max_iter=300, tol=1e-12, space=space)
    assert res.converged
    np.testing.assert_allclose([res.alpha, res.beta], [alpha, beta], rtol=1e-5)
    np.testing.assert_allclose(res.log_evidence, logev, rtol=1e-8)
    # gamma = sum lambda / (lambda + alpha), lambda = beta s^2: close to 4 well-determined
    lam = beta * sv**2
    np.testing.assert_allclose(res.gamma, np.sum(lam / (lam + alpha)), rtol=1e-5)
    assert abs(res.gamma - 4) < 0.05


def test_space_option_is_checked():
    from flightdata import ClassificationError

    P = _Linear(np.eye(3), np.ones(3))
    with pytest.raises(ClassificationError, match="'space' of trainbr must be one of"):
        trainbr(P, np.zeros(3), space="both")
    assert isinstance(trainbr(P, np.zeros(3), max_iter=3), TrainBRResult)
