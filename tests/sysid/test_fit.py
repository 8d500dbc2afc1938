"""Blocked estimation and leave-one-out folds against numpy.linalg.lstsq, statsmodels and
fresh fits, with blocks small enough that every flight spans many of them."""

from __future__ import annotations

import numpy as np
import pytest
from statsmodels.tsa.api import VAR
from threadpoolctl import threadpool_limits

import sysid._lsq as lsq
from flightdata import Flight
from sysid import VARX, IdentificationError, select_order

ATTRS = ["A_", "B_", "c_", "sigma_", "sigma_ml_", "stderr_A_", "stderr_B_", "residuals_"]
ATTRS += ["weights_", "bic_", "bic_det_", "aic_", "rss_sss_", "spp_", "n_obs_", "n_samples_"]


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of a few dozen rows (and stacks of R factors reduced often)."""
    monkeypatch.setattr(lsq, "BLOCK_BYTES", 8 * 8 * 40)


def simulate(N, seed):
    """y[t] = A1 y[t-1] + A2 y[t-2] + B0 u[t-1] + e[t], m = 3, n = 2."""
    rng = np.random.default_rng(seed)
    A1 = np.array([[0.5, 0.1, 0.0], [-0.2, 0.4, 0.1], [0.0, 0.2, 0.3]])
    A2 = -0.2 * np.eye(3)
    B0 = rng.uniform(-1, 1, (3, 2))
    u = rng.standard_normal((N, 2))
    y = np.zeros((N, 3))
    e = 0.1 * rng.standard_normal((N, 3))
    for t in range(2, N):
        y[t] = A1 @ y[t - 1] + A2 @ y[t - 2] + B0 @ u[t - 1] + e[t]
    return y + np.array([0.3, -0.1, 0.2]), u


def regressor(y, u, na, nb, nk, trend=False):
    """Loop-built rows t = p..N-1 of one segment: [y[t-1..t-na], u[t-nk..t-nk-nb+1], 1]."""
    p = max(na, nk + nb - 1) if nb else na
    rows = []
    for t in range(p, y.shape[0]):
        r = [y[t - i] for i in range(1, na + 1)] + [u[t - i - nk] for i in range(nb)]
        rows.append(np.concatenate(r + ([np.ones(1)] if trend else [])))
    return np.array(rows), y[p:]


@pytest.fixture(scope="module")
def flights():
    out = []
    for i, N in enumerate([400, 130, 620, 250]):
        y, u = simulate(N, seed=10 + i)
        out.append(Flight(np.arange(N) / 100.0, y, u, meta={"name": f"f{i}"}))
    return out


def assert_same_model(a, b, rtol=1e-10):
    for attr in ATTRS:
        x, z = np.asarray(getattr(a, attr)), np.asarray(getattr(b, attr))
        np.testing.assert_allclose(x, z, rtol=rtol, atol=rtol * max(1.0, np.abs(z).max()))


# ---------------------------------------------------------------- blocked fit
@pytest.mark.parametrize("na,nb,nk,trend", [(2, 2, 1, "n"), (3, 1, 0, "c"), (1, 3, 2, "n")])
def test_blocked_fit_equals_lstsq_on_the_stacked_regressor(
    small_blocks, flights, na, nb, nk, trend
):
    parts = [regressor(f.y, f.u, na, nb, nk, trend == "c") for f in flights]
    Phi, Y = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    theta, *_ = np.linalg.lstsq(Phi, Y, rcond=None)
    model = VARX(na, nb, nk, trend=trend).fit(flights)
    m = 3
    np.testing.assert_allclose(model._theta(), theta, rtol=1e-10, atol=1e-12)
    E = Y - Phi @ theta
    np.testing.assert_allclose(model.residuals_, E, rtol=1e-10, atol=1e-12)
    k = Phi.shape[1]
    np.testing.assert_allclose(model.sigma_, E.T @ E / (len(Y) - k), rtol=1e-10)
    se = np.sqrt(np.outer(np.diag(np.linalg.inv(Phi.T @ Phi)), np.diag(model.sigma_)))
    np.testing.assert_allclose(
        model.stderr_A_, se[: m * na].reshape(na, m, m).transpose(0, 2, 1), rtol=1e-9
    )


def test_blocked_wls_equals_lstsq_on_scaled_rows(small_blocks, flights):
    rng = np.random.default_rng(3)
    w = [rng.uniform(0.2, 3.0, f.y.shape[0]) for f in flights]
    parts = [regressor(f.y, f.u, 2, 2, 1) for f in flights]
    sw = np.sqrt(np.concatenate([wi[2:] for wi in w]))[:, None]
    Phi, Y = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    theta, *_ = np.linalg.lstsq(sw * Phi, sw * Y, rcond=None)
    model = VARX(2, 2, 1).fit(flights, method="wls", weights=w)
    np.testing.assert_allclose(model._theta(), theta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(model.weights_, sw[:, 0] ** 2 / np.mean(sw**2), rtol=1e-12)


def test_blocked_var_equals_statsmodels(small_blocks):
    y, _ = simulate(900, seed=7)
    res = VAR(y).fit(3, trend="c")
    model = VARX(3, trend="c").fit(y)
    np.testing.assert_allclose(model.A_, res.coefs, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(model.c_, res.intercept, rtol=1e-10)
    np.testing.assert_allclose(model.sigma_, res.sigma_u, rtol=1e-10)
    np.testing.assert_allclose(model.residuals_, res.resid, rtol=1e-10, atol=1e-12)
    assert model.bic_det_ == pytest.approx(res.bic, rel=1e-10)


def test_blocked_sweep_equals_statsmodels_select_order(small_blocks):
    y, _ = simulate(700, seed=8)
    ref = VAR(y).select_order(maxlags=6, trend="n")
    sel = select_order(y, na=range(1, 7), nb=0, progress=False)
    np.testing.assert_allclose(sel["bic_det"], ref.ics["bic"], rtol=1e-10)
    np.testing.assert_allclose(sel["aic"], ref.ics["aic"], rtol=1e-10)


def test_block_size_does_not_change_the_estimates(flights, monkeypatch):
    big = VARX(2, 2, 1).fit(flights, method="wls")
    sel_big = select_order(flights, na=range(1, 5), nb=range(0, 4), nk=[0, 1], progress=False)
    monkeypatch.setattr(lsq, "BLOCK_BYTES", 8 * 8 * 40)
    assert_same_model(VARX(2, 2, 1).fit(flights, method="wls"), big)
    sel = select_order(flights, na=range(1, 5), nb=range(0, 4), nk=[0, 1], progress=False)
    for col in ["bic", "bic_det", "aic", "rss_sss"]:
        np.testing.assert_allclose(sel[col], sel_big[col], rtol=1e-10)


# ---------------------------------------------------------------- folds
@pytest.mark.parametrize("method", ["ols", "wls"])
def test_leave_one_flight_out_equals_fresh_fits(small_blocks, flights, method):
    models = VARX(2, 2, 1).fit_folds(flights, method=method)
    assert len(models) == len(flights)
    for i, mod in enumerate(models):
        rest = [f for j, f in enumerate(flights) if j != i]
        assert_same_model(mod, VARX(2, 2, 1).fit(rest, method=method))


def test_folds_with_weights_renormalise_per_fold(flights):
    rng = np.random.default_rng(4)
    w = [rng.uniform(0.1, 5.0, f.y.shape[0]) for f in flights]
    models = VARX(1, 2, 0, trend="c").fit_folds(flights, method="wls", weights=w)
    for i, mod in enumerate(models):
        keep = [j for j in range(len(flights)) if j != i]
        ref = VARX(1, 2, 0, trend="c").fit(
            [flights[j] for j in keep], method="wls", weights=[w[j] for j in keep]
        )
        assert_same_model(mod, ref)


def test_groups_and_explicit_training_sets(flights):
    models = VARX(2, 1).fit_folds(flights, groups=["a", "b", "a", "c"])
    assert len(models) == 3  # groups in order of first appearance: a, b, c
    assert_same_model(models[0], VARX(2, 1).fit([flights[1], flights[3]]))
    assert_same_model(models[2], VARX(2, 1).fit(flights[:3]))
    tr = VARX(2, 1).fit_folds(flights, train=[[2, 0], [1, 2, 3], [2, 0]])
    assert_same_model(tr[0], VARX(2, 1).fit([flights[2], flights[0]]))
    assert_same_model(tr[1], VARX(2, 1).fit(flights[1:]))
    assert tr[2] is not tr[0]
    assert_same_model(tr[2], tr[0])
    # flights in no fold are never needed
    (only,) = VARX(2, 1).fit_folds(flights, train=[[3, 1]])
    assert_same_model(only, VARX(2, 1).fit([flights[3], flights[1]]))


def test_folds_on_arrays():
    ys, us = zip(*(simulate(N, s) for N, s in [(300, 1), (200, 2), (260, 3)]))
    models = VARX(2, 1, 1).fit_folds(list(ys), u=list(us))
    assert_same_model(models[1], VARX(2, 1, 1).fit([ys[0], ys[2]], [us[0], us[2]]))


def test_fold_errors(flights):
    with pytest.raises(IdentificationError, match="single group"):
        VARX(1).fit_folds(flights, groups=["x"] * 4)
    with pytest.raises(IdentificationError, match="2 labels for 4 flights"):
        VARX(1).fit_folds(flights, groups=["x", "y"])
    with pytest.raises(IdentificationError, match="not both"):
        VARX(1).fit_folds(flights, groups=[0, 1, 2, 3], train=[[0]])
    with pytest.raises(IdentificationError, match="fold 1 must list"):
        VARX(1).fit_folds(flights, train=[[0], [7]])
    # a fold whose data cannot support the order fails as a fresh fit would
    with pytest.raises(IdentificationError, match="at least"):
        VARX(30, 30).fit_folds(flights, train=[[1]])
