"""Tests of classify._bayes_mlp: trainbr and the TSNN classifier."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize
from sklearn.model_selection import cross_val_score
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import check_estimator

from classify import TSNN, trainbr
from classify._bayes_mlp import _MLPProblem
from flightdata import ClassificationError, NotFittedError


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


def test_network_jacobian_products_match_finite_differences():
    rng = np.random.default_rng(1)
    X, T = rng.normal(size=(15, 4)), np.sign(rng.normal(size=(15, 3)))
    P = _MLPProblem(X, T, 3)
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
    Pw = _MLPProblem(X, T, 3, wts)
    stw = Pw.prepare(w)
    Jw = Pw.jacobian(stw)
    np.testing.assert_allclose(Jw, J * np.repeat(np.sqrt(wts), 3)[:, None], atol=1e-12)
    np.testing.assert_allclose(Pw.normal_matrix(stw), Jw.T @ Jw, atol=1e-12)
    np.testing.assert_allclose(Pw.gram(stw), Jw @ Jw.T, atol=1e-12)


def test_sample_and_weight_space_give_the_same_fit():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(30, 6))
    y = (X[:, 0] - X[:, 1] > 0).astype(int)
    a = TSNN(hidden=3, n_restarts=1, max_iter=15, space="sample").fit(X, y)
    b = TSNN(hidden=3, n_restarts=1, max_iter=15, space="weight").fit(X, y)
    assert a.space_ == "sample" and b.space_ == "weight"
    np.testing.assert_allclose(a.coefs_[0], b.coefs_[0], atol=1e-8)
    np.testing.assert_allclose([a.gamma_, a.alpha_], [b.gamma_, b.alpha_], rtol=1e-8)


def _noisy(n: int, seed: int):
    g = np.random.default_rng(seed)
    X = g.uniform(-2, 2, size=(n, 2))
    y = (X[:, 0] + X[:, 1] > 0).astype(int)
    flip = g.random(n) < 0.2  # 20 % label noise: the Bayes rate is 0.8
    y[flip] = 1 - y[flip]
    return X, y


@pytest.mark.slow
def test_beats_an_unregularised_fit_on_held_out_noisy_data():
    gaps = []
    for rep in range(3):
        X, y = _noisy(80, rep)
        Xt, yt = _noisy(5000, 100 + rep)
        bayes = TSNN(hidden=16, n_restarts=2, seed=rep).fit(X, y).score(Xt, yt)
        plain = MLPClassifier(
            (16,),
            activation="tanh",
            alpha=0.0,
            solver="lbfgs",
            max_iter=20000,
            tol=1e-10,
            random_state=rep,
        ).fit(X, y)
        assert plain.score(X, y) > 0.9  # the unregularised net memorises the label noise
        gaps.append(bayes - plain.score(Xt, yt))
    # std. error of a paired accuracy difference on 5000 points is < 0.01; mean over 3 reps
    assert np.mean(gaps) > 0.03, gaps


def test_effective_parameters_and_history():
    X, y = _noisy(80, 7)
    clf = TSNN(hidden=16, n_restarts=2, seed=1).fit(X, y)
    assert clf.n_weights_ == 2 * 16 + 16 + 16 * 2 + 2
    assert 0 < clf.gamma_ < clf.n_weights_
    assert clf.alpha_ > 0 and clf.beta_ > 0
    assert len(clf.history_) == clf.n_iter_ and len(clf.evidences_) == 2
    assert clf.log_evidence_ == max(clf.evidences_)


def test_deterministic_with_a_seed():
    X, y = _noisy(50, 3)
    a = TSNN(hidden=4, seed=5).fit(X, y)
    b = TSNN(hidden=4, seed=5).fit(X, y)
    np.testing.assert_array_equal(a.coefs_[0], b.coefs_[0])
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))


def test_string_labels_proba_and_state_round_trip():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(60, 3))
    y = np.array(["healthy", "front", "back"])[np.argmax(X, axis=1)]
    clf = TSNN(hidden=4, n_restarts=1).fit(X, y)
    P = clf.predict_proba(X)
    np.testing.assert_allclose(P.sum(axis=1), 1.0)
    np.testing.assert_array_equal(clf.predict(X), clf.classes_[P.argmax(axis=1)])
    assert clf.score(X, y) > 0.8
    state = clf.get_state()
    back = TSNN.from_state(state["meta"], state["arrays"])
    np.testing.assert_array_equal(back.predict_proba(X), P)


def test_sklearn_cross_val_score_and_pipeline():
    X, y = _noisy(60, 9)
    pipe = make_pipeline(StandardScaler(), TSNN(hidden=2, n_restarts=1, max_iter=30))
    scores = cross_val_score(pipe, X, y, cv=3)
    assert scores.shape == (3,) and np.all((scores >= 0) & (scores <= 1))


def test_check_estimator():
    # every scikit-learn common check, none skipped (array-API check self-skips)
    check_estimator(TSNN(hidden=4, n_restarts=1, max_iter=30))


def test_bad_input():
    X, y = _noisy(20, 0)
    with pytest.raises(ClassificationError, match="single sample"):
        TSNN().fit(X[:5], np.array([0, 0, 0, 0, 1]))
    with pytest.raises(ClassificationError, match="one class"):
        TSNN().fit(X, np.zeros(20))
    with pytest.raises(ClassificationError, match="Unknown label type"):
        TSNN().fit(X, np.linspace(0, 1, 20))
    with pytest.raises(ClassificationError, match="hidden"):
        TSNN(hidden=0).fit(X, y)
    with pytest.raises(NotFittedError):
        TSNN().predict(X)
    clf = TSNN(hidden=2, n_restarts=1, max_iter=5).fit(X, y)
    with pytest.raises(ClassificationError, match="expecting 2 features"):
        clf.predict(np.ones((3, 5)))
    Xn = X.copy()
    Xn[3, 1] = np.nan
    with pytest.raises(ClassificationError, match="NaN"):
        TSNN().fit(Xn, y)


def test_balanced_class_weight_raises_minority_recall():
    def make(n, seed):
        g = np.random.default_rng(seed)
        y = (g.random(n) < 0.1).astype(int)  # 10 % minority class
        X = g.normal(size=(n, 2))
        X[y == 1] += 1.5
        return X, y

    X, y = make(200, 0)
    Xt, yt = make(4000, 1)
    recall = {}
    for cw in (None, "balanced"):
        pred = TSNN(hidden=3, n_restarts=1, class_weight=cw).fit(X, y).predict(Xt)
        recall[cw] = np.mean(pred[yt == 1] == 1)
    # ~400 minority test windows: a recall difference of 0.1 is > 3 standard errors
    assert recall["balanced"] > recall[None] + 0.1, recall
