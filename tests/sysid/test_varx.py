"""VARX estimation against independent references (statsmodels, numpy.linalg.lstsq)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from statsmodels.tsa.api import VAR
from threadpoolctl import threadpool_limits

from flightdata import Flight
from sysid import VARX, IdentificationError, NotFittedError, samples_per_parameter


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


def simulate_varx(A, B, nk, sigma, N, seed, u=None):
    """Plain loop simulation of y[t] = sum A_i y[t-i] + sum B_i u[t-i-nk] + e[t]."""
    rng = np.random.default_rng(seed)
    m = sigma.shape[0]
    n = B.shape[2] if len(B) else 0
    if u is None:
        u = rng.standard_normal((N, n))
    e = rng.multivariate_normal(np.zeros(m), sigma, size=N)
    y = np.zeros((N, m))
    for t in range(N):
        acc = e[t].copy()
        for i in range(len(A)):
            if t - i - 1 >= 0:
                acc += A[i] @ y[t - i - 1]
        for i in range(len(B)):
            if t - i - nk >= 0:
                acc += B[i] @ u[t - i - nk]
        y[t] = acc
    return y, u


def stable_system(m, n, na, nb, seed):
    rng = np.random.default_rng(seed)
    A = rng.uniform(-1, 1, size=(na, m, m)) * (0.5 / (m * max(na, 1)))
    B = rng.uniform(-1, 1, size=(nb, m, n))
    G = rng.standard_normal((m, m))
    sigma = 0.05 * (G @ G.T + m * np.eye(m))
    return A, B, sigma


def hand_regressor(y, u, na, nb, nk):
    """An explicit, loop-built regressor: rows t = p..N-1 of one segment."""
    p = max(na, nk + nb - 1) if nb else na
    rows = []
    for t in range(p, y.shape[0]):
        r = [y[t - i] for i in range(1, na + 1)] + [u[t - i - nk] for i in range(nb)]
        rows.append(np.concatenate(r))
    return np.array(rows), y[p:]


@pytest.fixture(scope="module")
def sys3x4():
    A, B, sigma = stable_system(3, 4, 2, 3, seed=1)
    y, u = simulate_varx(A, B, 1, sigma, 1200, seed=2)
    return A, B, sigma, y, u


# ---------------------------------------------------------------- references
@pytest.mark.parametrize("p", [1, 3])
def test_var_equals_statsmodels(p):
    A, _, sigma = stable_system(3, 0, p, 0, seed=5)
    y, _ = simulate_varx(A, np.zeros((0, 3, 0)), 0, sigma, 800, seed=6)
    res = VAR(y).fit(p, trend="n")
    model = VARX(p).fit(y)
    np.testing.assert_allclose(model.A_, res.coefs, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(model.sigma_, res.sigma_u, rtol=1e-8)
    np.testing.assert_allclose(model.sigma_ml_, res.sigma_u_mle, rtol=1e-8)
    np.testing.assert_allclose(model.residuals_, res.resid, rtol=1e-8, atol=1e-10)
    se = res.stderr.reshape(p, 3, 3).transpose(0, 2, 1)
    np.testing.assert_allclose(model.stderr_A_, se, rtol=1e-8)
    assert model.bic_det_ == pytest.approx(res.bic, rel=1e-9)
    assert model.aic_ == pytest.approx(res.aic, rel=1e-9)
    assert model.n_params_ == 9 * p


def test_var_with_intercept_equals_statsmodels():
    A, _, sigma = stable_system(2, 0, 2, 0, seed=7)
    y, _ = simulate_varx(A, np.zeros((0, 2, 0)), 0, sigma, 600, seed=8)
    y = y + np.array([1.0, -2.0])
    res = VAR(y).fit(2, trend="c")
    model = VARX(2, trend="c").fit(y)
    np.testing.assert_allclose(model.A_, res.coefs, rtol=1e-8)
    np.testing.assert_allclose(model.c_, res.intercept, rtol=1e-8)
    np.testing.assert_allclose(model.sigma_, res.sigma_u, rtol=1e-8)
    assert model.n_params_ == 2 * (2 * 2 + 1)


@pytest.mark.parametrize("na,nb,nk", [(1, 1, 0), (2, 3, 1), (3, 2, 2), (0, 2, 1), (2, 0, 0)])
def test_varx_equals_lstsq_on_hand_built_regressor(sys3x4, na, nb, nk):
    _, _, _, y, u = sys3x4
    Phi, Y = hand_regressor(y, u, na, nb, nk)
    theta, *_ = np.linalg.lstsq(Phi, Y, rcond=None)
    model = VARX(na, nb, nk).fit(y, u)
    A = theta[: 3 * na].reshape(na, 3, 3).transpose(0, 2, 1)
    B = theta[3 * na :].reshape(nb, 4, 3).transpose(0, 2, 1)
    np.testing.assert_allclose(model.A_, A, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(model.B_, B, rtol=1e-8, atol=1e-10)
    E = Y - Phi @ theta
    k = Phi.shape[1]
    np.testing.assert_allclose(model.sigma_, E.T @ E / (len(Y) - k), rtol=1e-8)
    assert model.max_lag_ == (max(na, nk + nb - 1) if nb else na)


def test_multi_flight_equals_lstsq_on_stacked_segments(sys3x4):
    _, _, _, y, u = sys3x4
    cuts = [(0, 500), (500, 900), (900, 1200)]
    t = np.arange(1200) / 100.0
    flights = [Flight(t[a:b], y[a:b], u[a:b]) for a, b in cuts]
    parts = [hand_regressor(y[a:b], u[a:b], 2, 2, 1) for a, b in cuts]
    Phi = np.concatenate([p[0] for p in parts])
    Y = np.concatenate([p[1] for p in parts])
    theta, *_ = np.linalg.lstsq(Phi, Y, rcond=None)
    model = VARX(2, 2, 1).fit(flights)
    np.testing.assert_allclose(model.B_[1], theta[6 + 4 : 6 + 8].T, rtol=1e-8)
    np.testing.assert_allclose(model.residuals_, Y - Phi @ theta, rtol=1e-8, atol=1e-10)
    assert model.n_obs_ == 1200 - 3 * 2
    assert model.n_samples_ == 1200
    assert model.fs_ == pytest.approx(100.0)


def test_wls_equals_lstsq_on_scaled_rows(sys3x4):
    _, _, _, y, u = sys3x4
    w = np.random.default_rng(3).uniform(0.2, 3.0, size=y.shape[0])
    Phi, Y = hand_regressor(y, u, 2, 2, 0)
    sw = np.sqrt(w[2:])[:, None]
    theta, *_ = np.linalg.lstsq(sw * Phi, sw * Y, rcond=None)
    model = VARX(2, 2, 0).fit(y, u, method="wls", weights=w)
    np.testing.assert_allclose(model.A_[0], theta[:3].T, rtol=1e-8)
    np.testing.assert_allclose(model.weights_.mean(), 1.0)


def test_robust_wls_resists_outlying_innovations():
    A, B, sigma = stable_system(2, 1, 1, 1, seed=11)
    truth = np.concatenate([A[0].ravel(), B[0].ravel()])

    def err(mod):
        return np.linalg.norm(np.concatenate([mod.A_[0].ravel(), mod.B_[0].ravel()]) - truth)

    e_ols, e_rob = [], []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        N = 1000
        u = rng.standard_normal((N, 1))
        e = rng.multivariate_normal(np.zeros(2), sigma, size=N)
        e[rng.random(N) < 0.03] *= 25.0  # 3 % gusts: contaminated-normal innovations
        y = np.zeros((N, 2))
        for t in range(N):
            y[t] = e[t] + B[0] @ u[t] + (A[0] @ y[t - 1] if t else 0.0)
        e_ols.append(err(VARX(1, 1).fit(y, u)))
        e_rob.append(err(VARX(1, 1).fit(y, u, method="wls")))
    # OLS stays consistent but its error is driven by the outliers; Huber weights cut it
    assert np.mean(e_rob) < 0.6 * np.mean(e_ols)


# ---------------------------------------------------------------- statistics
def test_recovers_coefficients_within_standard_error_bounds(sys3x4):
    A, B, sigma, y, u = sys3x4
    model = VARX(2, 3, 1).fit(y, u)
    z = np.concatenate(
        [((model.A_ - A) / model.stderr_A_).ravel(), ((model.B_ - B) / model.stderr_B_).ravel()]
    )
    # Bonferroni over all coefficients: P(max |z| > bound) <= 0.001 under a correct SE
    bound = stats.norm.ppf(1 - 0.001 / (2 * z.size))
    assert np.max(np.abs(z)) < bound
    # the z-scores themselves look standard normal (chi-square on their sum of squares)
    assert stats.chi2.sf(np.sum(z**2), z.size) > 0.001


def test_standard_errors_match_empirical_spread_over_seeds():
    A, B, sigma = stable_system(2, 1, 1, 1, seed=21)
    R, N = 150, 300
    est, se = [], []
    for seed in range(R):
        y, u = simulate_varx(A, B, 0, sigma, N, seed=100 + seed)
        mod = VARX(1, 1).fit(y, u)
        est.append(np.concatenate([mod.A_.ravel(), mod.B_.ravel()]))
        se.append(np.concatenate([mod.stderr_A_.ravel(), mod.stderr_B_.ravel()]))
    ratio = np.std(est, axis=0, ddof=1) / np.mean(se, axis=0)
    # the sample std of R normal draws has relative standard error ~ 1/sqrt(2(R-1)) = 5.8 %
    tol = 4.0 / np.sqrt(2 * (R - 1))
    assert np.all(np.abs(ratio - 1) < tol), ratio


# ---------------------------------------------------------------- paper numbers
@pytest.mark.parametrize(
    "na,nb,m,n,N,d,spp",
    [(12, 12, 3, 4, 3000, 252, 83.33), (3, 3, 3, 6, 600, 81, 66.66)],
)
def test_parameter_count_and_spp_reproduce_paper(na, nb, m, n, N, d, spp):
    rng = np.random.default_rng(0)
    model = VARX(na, nb, 0).fit(rng.standard_normal((N, m)), rng.standard_normal((N, n)))
    assert model.n_params_ == d
    assert model.spp_ == pytest.approx(spp, abs=0.01)
    assert samples_per_parameter(N, m, n, d) == pytest.approx(N * (m + n) / d)


def test_criteria_follow_their_formulas(sys3x4):
    _, _, _, y, u = sys3x4
    mod = VARX(2, 2, 0).fit(y, u)
    E, Y, N = mod.residuals_, y[2:], mod.n_obs_
    S = E.T @ E / N
    assert mod.bic_ == pytest.approx(np.log(np.trace(S)) + mod.n_params_ * np.log(N) / N)
    assert mod.bic_det_ == pytest.approx(np.log(np.linalg.det(S)) + mod.n_params_ * np.log(N) / N)
    assert mod.rss_sss_ == pytest.approx(100 * np.sum((E**2).sum(0) / (Y**2).sum(0)))


# ---------------------------------------------------------------- filtering
def test_residuals_batch_equals_residuals_per_window(sys3x4):
    _, _, _, y, u = sys3x4
    model = VARX(3, 2, 1).fit(y, u)
    Y, U = y[:1000].reshape(10, 100, 3), u[:1000].reshape(10, 100, 4)
    E = model.residuals_batch(Y, U)
    assert E.shape == (10, 100 - model.max_lag_, 3)
    for w in range(10):
        np.testing.assert_allclose(E[w], model.residuals(Y[w], U[w]), rtol=1e-10, atol=1e-12)


def test_residuals_of_estimation_flight_equal_residuals_(sys3x4):
    _, _, _, y, u = sys3x4
    f = Flight(np.arange(len(y)) / 200.0, y, u)
    model = VARX(2, 2, 1).fit(f)
    np.testing.assert_allclose(model.residuals(f), model.residuals_, atol=1e-12)


def test_predict_horizons(sys3x4):
    _, _, _, y, u = sys3x4
    model = VARX(2, 2, 0).fit(y, u)
    p = model.max_lag_
    np.testing.assert_allclose(model.predict(y, u), y[p:] - model.residuals(y, u), atol=1e-12)
    # two steps ahead by hand: substitute the one-step prediction of y[t-1]
    A, B = model.A_, model.B_
    t = 50
    y1 = A[0] @ y[t - 2] + A[1] @ y[t - 3] + B[0] @ u[t - 1] + B[1] @ u[t - 2]
    y2 = A[0] @ y1 + A[1] @ y[t - 2] + B[0] @ u[t] + B[1] @ u[t - 1]
    pred = model.predict(y, u, horizon=2)
    assert pred.shape == (len(y) - p - 1, 3)
    np.testing.assert_allclose(pred[t - (p + 1)], y2, rtol=1e-10)


def test_simulate_matches_loop_and_seed(sys3x4):
    _, _, _, y, u = sys3x4
    model = VARX(2, 2, 1).fit(y, u)
    e = np.random.default_rng(4).standard_normal((300, 3))
    ref, _ = simulate_varx(model.A_, model.B_, 1, np.eye(3), 300, seed=0, u=u[:300])
    # same inputs, own innovations: rebuild the reference with e
    ref = np.zeros((300, 3))
    for t in range(300):
        acc = e[t].copy()
        for i in range(2):
            if t - i - 1 >= 0:
                acc += model.A_[i] @ ref[t - i - 1]
            if t - i - 1 >= 0:
                acc += model.B_[i] @ u[t - i - 1]
        ref[t] = acc
    np.testing.assert_allclose(model.simulate(u[:300], e=e), ref, rtol=1e-10, atol=1e-12)
    a, b = model.simulate(u[:300], seed=9), model.simulate(u[:300], seed=9)
    np.testing.assert_array_equal(a, b)


def test_params_and_repr():
    model = VARX(12, 12)
    assert repr(model) == "VARX(na=12, nb=12)"
    assert model.get_params()["nk"] == 0
    assert model.set_params(nk=1).nk == 1


# ---------------------------------------------------------------- bad input
def test_not_fitted():
    with pytest.raises(NotFittedError, match="fit"):
        VARX(1).residuals(np.zeros((10, 2)))


def test_constant_input_channel_is_refused(sys3x4):
    _, _, _, y, u = sys3x4
    u = u.copy()
    u[:, 2] = 1500.0
    with pytest.raises(IdentificationError, match="'u2' is constant"):
        VARX(2, 2).fit(y, u)


def test_collinear_columns_are_rank_deficient(sys3x4):
    _, _, _, y, u = sys3x4
    u = np.column_stack([u, 2.0 * u[:, 0]])
    with pytest.raises(IdentificationError, match="rank deficient.*u4\\[t-0\\]"):
        VARX(1, 1).fit(y, u)


def test_too_few_samples_says_how_many(sys3x4):
    _, _, _, y, u = sys3x4
    # VARX(12,12,0), m=3, n=4: k = 84 per equation, p = 12 -> needs 12 + 84 + 1 = 97
    with pytest.raises(IdentificationError, match="at least 97 samples"):
        VARX(12, 12).fit(y[:90], u[:90])


def test_nan_is_refused(sys3x4):
    _, _, _, y, u = sys3x4
    y = y.copy()
    y[17, 1] = np.nan
    with pytest.raises(IdentificationError, match="'y1'.*sample 17"):
        VARX(1, 1).fit(y, u)


def test_mismatched_channel_counts_between_flights(sys3x4):
    _, _, _, y, u = sys3x4
    t = np.arange(600) / 100.0
    f1 = Flight(t, y[:600], u[:600])
    f2 = Flight(t, y[600:1200], u[600:1200, :3])
    with pytest.raises(IdentificationError, match="flight 1.*3 inputs.*4"):
        VARX(1, 1).fit([f1, f2])


def test_inputs_required_for_nb(sys3x4):
    _, _, _, y, _ = sys3x4
    with pytest.raises(IdentificationError, match="needs inputs"):
        VARX(1, 2).fit(y)
    with pytest.raises(IdentificationError, match="no regressor"):
        VARX(0, 0).fit(y)
    with pytest.raises(IdentificationError, match="'na'"):
        VARX(-1).fit(y)
    with pytest.raises(IdentificationError, match="'method'"):
        VARX(1).fit(y, method="gls")


def test_var_model_on_flights_with_inputs_filters_windows(sys3x4):
    _, _, _, y, u = sys3x4
    f = Flight(np.arange(len(y)) / 200.0, y, u)
    model = VARX(2).fit(f)  # plain VAR: the inputs are carried but unused
    assert model.B_.shape == (0, 3, 4) and model.n_inputs_ == 4
    Y = y[:600].reshape(6, 100, 3)
    np.testing.assert_allclose(
        model.residuals_batch(Y), model.residuals_batch(Y, u[:600].reshape(6, 100, 4))
    )
    np.testing.assert_allclose(model.residuals_batch(Y)[2], model.residuals(Y[2]), atol=1e-12)
    with pytest.raises(IdentificationError, match="too short"):
        model.residuals_batch(Y[:, :2])
