"""Tests of classify._mlp_jacobian: the tanh network's Jacobian products and curvature."""

from __future__ import annotations

import numpy as np

from classify._mlp_jacobian import TanhMLPProblem


def test_network_jacobian_products_match_finite_differences():
    rng = np.random.default_rng(1)
    X, T = rng.normal(size=(15, 4)), np.sign(rng.normal(size=(15, 3)))
    P = TanhMLPProblem(X, T, 3)
    w = 0.5 * rng.normal(size=P.n_weights)
    st = P.prepare(w)
    J = P.jacobian(st)
    eps = 1e-6
    fd = np.column_stack(
        [
            (P.residuals(P.prepare(w + eps * e)) - P.residuals(P.prepare(w - eps * e))) / (2 * eps)
            for e in np.eye(P.n_weights)
        ]
    )
    np.testing.assert_allclose(J, fd, atol=1e-8)
    v, r = rng.normal(size=P.n_weights), rng.normal(size=P.n_errors)
    np.testing.assert_allclose(P.jvp(st, v), J @ v, atol=1e-12)
    np.testing.assert_allclose(P.vjp(st, r), J.T @ r, atol=1e-12)
    np.testing.assert_allclose(P.gram(st), J @ J.T, atol=1e-12)
    np.testing.assert_allclose(P.normal_matrix(st), J.T @ J, atol=1e-12)
    # per-sample weights scale each sample's rows by sqrt(w_n)
    wts = rng.uniform(0.5, 2.0, size=15)
    Pw = TanhMLPProblem(X, T, 3, wts)
    stw = Pw.prepare(w)
    Jw = Pw.jacobian(stw)
    np.testing.assert_allclose(Jw, J * np.repeat(np.sqrt(wts), 3)[:, None], atol=1e-12)
    np.testing.assert_allclose(Pw.normal_matrix(stw), Jw.T @ Jw, atol=1e-12)
    np.testing.assert_allclose(Pw.gram(stw), Jw @ Jw.T, atol=1e-12)
