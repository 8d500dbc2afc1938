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


def _network_problem(N, p, H, K, seed, weighted):
    """A fixed-seed classification problem for the tanh network (separable-ish classes)."""
    from classify._mlp_jacobian import TanhMLPProblem

    rng = np.random.default_rng(seed)
    X = rng.normal(size=(N, p))
    y = rng.integers(0, K, N)
    X[:, 0] += 1.5 * y
    T = -np.ones((N, K))
    T[np.arange(N), y] = 1.0
    wts = rng.uniform(0.5, 2.0, N) if weighted else None
    P = TanhMLPProblem(X, T, H, wts)
    w = np.concatenate(
        [0.3 * rng.normal(size=p * H), rng.uniform(-1, 1, H), rng.uniform(-0.5, 0.5, H * K + K)]
    )
    return P, w


# (N, p, H, K, seed, weighted): N K < N_w (the sample space is the cheaper one) and N K > N_w
_NETWORKS = {
    "NK<P": (40, 30, 4, 2, 0, False),
    "NK<P,weighted": (120, 60, 5, 2, 4, True),
    "NK>P,weighted": (200, 5, 3, 2, 3, True),
}


@pytest.mark.parametrize("case", sorted(_NETWORKS))
def test_curvature_in_either_space_matches_dense_linear_algebra(case):
    # references from the explicit Jacobian: numpy.linalg.eigvalsh, slogdet and solve of
    # the N_w x N_w matrices
    from classify._evidence import _Curvature

    P, w = _network_problem(*_NETWORKS[case])
    st = P.prepare(w)
    J = P.jacobian(st)
    JtJ = J.T @ J
    s = np.linalg.eigvalsh(JtJ)
    rng = np.random.default_rng(7)
    v = rng.normal(size=P.n_weights)
    for alpha, beta in [(0.7, 3.0), (3.5, 1000.0), (40.0, 0.2)]:
        gamma_ref = float(np.sum(beta * s / (beta * s + alpha)))
        logdet_ref = np.linalg.slogdet(2 * beta * JtJ + 2 * alpha * np.eye(P.n_weights))[1]
        for space in ("sample", "weight"):
            curv = _Curvature(P, st, space)
            assert curv.size == (P.n_errors if space == "sample" else P.n_weights)
            gamma, logdet = curv.gamma_logdet(alpha, beta, P.n_weights)
            np.testing.assert_allclose(gamma, gamma_ref, rtol=1e-9, err_msg=space)
            np.testing.assert_allclose(logdet, logdet_ref, rtol=1e-11, err_msg=space)
            for c in (alpha, alpha + 0.05, alpha + 50.0):
                ref = np.linalg.solve(beta * JtJ + c * np.eye(P.n_weights), v)
                np.testing.assert_allclose(curv.solve(v, beta, c), ref, rtol=1e-9, atol=1e-12)
            # back to the first shift after others: the kept factor is the right one
            gamma2, _ = curv.gamma_logdet(alpha, beta, P.n_weights)
            assert gamma2 == gamma


@pytest.mark.parametrize("case", sorted(_NETWORKS))
def test_sample_and_weight_space_give_the_same_trainbr_iterates(case):
    # the Woodbury (J J') path against the J' J path: same weights, hyper-parameters,
    # gamma, evidence and iteration count, to 1e-8 relative
    P, w0 = _network_problem(*_NETWORKS[case])
    a = trainbr(P, w0, max_iter=40, space="sample")
    b = trainbr(P, w0, max_iter=40, space="weight")
    assert (a.space, b.space) == ("sample", "weight")
    assert a.n_iter == b.n_iter and a.converged == b.converged
    assert np.max(np.abs(a.w - b.w)) <= 1e-8 * np.max(np.abs(b.w))
    np.testing.assert_allclose(
        [a.alpha, a.beta, a.gamma, a.log_evidence],
        [b.alpha, b.beta, b.gamma, b.log_evidence],
        rtol=1e-8,
    )
    keys = ("E_D", "E_W", "F", "gamma", "alpha", "beta")
    ha, hb = ([[h[k] for k in keys] for h in r.history] for r in (a, b))
    np.testing.assert_allclose(ha, hb, rtol=1e-8)
    auto = trainbr(P, w0, max_iter=40)
    assert auto.space == ("sample" if P.n_errors < P.n_weights else "weight")
