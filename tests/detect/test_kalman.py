"""KalmanInnovationDetector: with a perfectly known model the filter's innovations equal
the VARX one-step residuals; the batched filter equals filterpy's KalmanFilter window by
window, also with measurement noise and an uncertain initial state; the chi-square test
on the innovations is calibrated."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight, true_model  # noqa: F401
from scipy import stats

from detect._chi2 import ChiSquareDetector
from detect._kalman import (
    KalmanInnovationDetector,
    companion_form,
    kalman_gains,
    kalman_innovations,
)
from flightdata import DetectionError
from sysid import VARX


@pytest.fixture(scope="module")
def flight():
    return simulate_flight(30.0, 100.0, seed=71)


@pytest.mark.parametrize(
    "orders", [dict(na=2, nb=2, nk=0), dict(na=1, nb=3, nk=1, trend="c"), dict(na=3, nb=0)]
)
def test_innovations_equal_varx_residuals(flight, orders):
    model = VARX(**orders).fit(flight)
    det = KalmanInnovationDetector(model).fit()
    window = flight.slice_time(5.0, 6.99)
    nu, S = det.innovations(window)
    e = model.residuals(window)
    assert nu.shape == e.shape == (200 - model.max_lag_, 3)
    assert np.allclose(nu, e, atol=1e-10)
    # with the state known, every innovation covariance is Sigma
    assert np.allclose(S, model.sigma_[None], atol=1e-12)


def filterpy_innovations(sysm, y, u, p, R, P0):
    """One window through filterpy's KalmanFilter (the reference)."""
    from filterpy.kalman import KalmanFilter

    m = y.shape[1]
    na, nb, nk, trend = sysm["na"], sysm["nb"], sysm["nk"], sysm["trend"]
    dx, dv = sysm["F"].shape[0], sysm["G"].shape[1]
    kf = KalmanFilter(dim_x=dx, dim_z=m, dim_u=dv)
    kf.F, kf.H, kf.Q, kf.R, kf.P = sysm["F"], sysm["H"], sysm["Q"], R, P0
    kf.B = sysm["G"] if dv else None
    kf.x = y[p - na : p][::-1].reshape(dx, 1)
    nu, S = [], []
    for t in range(p, y.shape[0]):
        parts = [u[t - nk - i] for i in range(nb)] + ([np.ones(1)] if trend else [])
        kf.predict(u=np.concatenate(parts).reshape(dv, 1) if dv else None)
        kf.update(y[t].reshape(m, 1))
        nu.append(kf.y[:, 0].copy())
        S.append(kf.S.copy())
    return np.array(nu), np.array(S)


@pytest.mark.parametrize(
    "orders", [dict(na=2, nb=2, nk=0), dict(na=1, nb=3, nk=1, trend="c"), dict(na=3, nb=0)]
)
@pytest.mark.parametrize("noisy", [False, True])
def test_batched_filter_equals_filterpy(flight, orders, noisy):
    """The batched recursion against filterpy, window by window: R = 0 and P0 = 0 (the
    detector's filter), and a measurement noise R with an uncertain start P0 (gains
    that change over the window before they settle)."""
    model = VARX(**orders).fit(flight)
    sysm = companion_form(model)
    m, dx, p = 3, sysm["F"].shape[0], model.max_lag_
    rng = np.random.default_rng(len(orders) + noisy)
    R, P0 = np.zeros((m, m)), np.zeros((dx, dx))
    if noisy:
        a, b = rng.standard_normal((m, m)), rng.standard_normal((dx, dx))
        R, P0 = 0.5 * model.sigma_ + 0.01 * a @ a.T, 0.1 * b @ b.T
    w = flight.window_array(0.8, 0.6)
    gains = kalman_gains(sysm, w.length - p, R, P0)
    nu = kalman_innovations(sysm, np.asarray(w.y), np.asarray(w.u), p, gains)
    assert noisy == (not np.allclose(gains[0][0], gains[0][-1]))
    for i in (0, 7, len(w) - 1):
        ref_nu, ref_S = filterpy_innovations(sysm, w.y[i], w.u[i], p, R, P0)
        assert np.allclose(nu[i], ref_nu, rtol=0, atol=1e-8 * np.abs(ref_nu).max())
        assert np.allclose(gains[1], ref_S, rtol=1e-8, atol=0)


def test_companion_form_reproduces_one_step_prediction(flight):
    model = VARX(2, 2, 1, trend="c").fit(flight)
    sysm = companion_form(model)
    t = 50
    x = np.concatenate([flight.y[t - 1], flight.y[t - 2]])
    v = np.concatenate([flight.u[t - 1], flight.u[t - 2], [1.0]])
    pred = (sysm["F"] @ x + sysm["G"] @ v)[:3]
    direct = (
        model.A_[0] @ flight.y[t - 1]
        + model.A_[1] @ flight.y[t - 2]
        + model.B_[0] @ flight.u[t - 1]
        + model.B_[1] @ flight.u[t - 2]
        + model.c_
    )
    assert np.allclose(pred, direct)


def test_decisions_equal_chi_square_nis():
    model = true_model()
    f = simulate_flight(20.0, 200.0, seed=72, noise_scale=1.1)
    w = f.window_array(0.5)
    kal = KalmanInnovationDetector(model).fit().decide_batch(w)
    chi = ChiSquareDetector(model).fit().decide_batch(w)
    for a, b in zip(kal, chi):
        assert a.label == b.label
        assert a.statistic == pytest.approx(b.statistic, rel=1e-9)
        assert a.p_value == pytest.approx(b.p_value, rel=1e-7, abs=1e-300)


def test_theoretical_false_alarms_inside_binomial_interval():
    model = true_model()
    flights = [simulate_flight(100.0, 100.0, seed=s) for s in (73, 74)]
    det = KalmanInnovationDetector(model, 0.05).fit()
    dec = [d for f in flights for d in det.decide_batch(f.window_array(0.25))]
    n = len(dec)
    lo, hi = stats.binom.interval(0.99, n, 0.05)
    assert lo / n <= np.mean([d.is_fault for d in dec]) <= hi / n


def test_bad_input(flight):
    model = VARX(2, 2).fit(flight)
    det = KalmanInnovationDetector(model).fit()
    with pytest.raises(DetectionError, match="max_lag_"):
        det.decide(flight.slice_time(0.0, 0.015))
    with pytest.raises(DetectionError, match="another motor count"):
        det.innovations(flight.select(u=["u0", "u1"]))
    with pytest.raises(DetectionError, match="alpha"):
        KalmanInnovationDetector(model, alpha=1).fit()
    with pytest.raises(DetectionError, match="resample"):
        det.decide(flight.resample(50.0).slice_time(0.0, 1.99))


def test_default_path_is_the_residual_computation():
    """R = 0, P0 = 0: filtered_ is False and the statistic is chi-square's, computed from
    the residuals (no recursion); the recursion gives the same numbers to rounding."""
    model = true_model()
    w = simulate_flight(10.0, 200.0, seed=75).window_array(1.0)
    det = KalmanInnovationDetector(model).fit()
    assert det.filtered_ is False
    q = det.statistic(w)
    np.testing.assert_array_equal(q, ChiSquareDetector(model).fit().statistic(w))
    nu, S = det._filter(np.asarray(w.y), np.asarray(w.u))
    q_rec = np.einsum("wtm,tmk,wtk->w", nu, np.linalg.inv(S), nu)
    np.testing.assert_allclose(q, q_rec, rtol=1e-10)
    assert KalmanInnovationDetector(model, R=np.zeros((3, 3))).fit().filtered_ is False


def test_measurement_noise_is_where_it_differs_from_chi_square():
    """Outputs measured with white noise of covariance R: the filter with that R (and the
    initial state's error P0 = I_na x R) keeps its false alarms at alpha; the residual
    chi-square test of the same model, which ignores R, alarms far more often."""
    model = true_model()
    R = 0.3 * np.eye(3)
    rng = np.random.default_rng(76)
    flights = []
    for seed in (77, 78):
        f = simulate_flight(60.0, 100.0, seed=seed)
        flights.append(f.replace(y=f.y + rng.standard_normal(f.y.shape) @ np.sqrt(R)))
    P0 = np.kron(np.eye(model.na), R)
    kal = KalmanInnovationDetector(model, R=R, P0=P0).fit()
    assert kal.filtered_ is True
    chi = ChiSquareDetector(model).fit()
    n = 0
    fa = {"kalman": 0, "chi2": 0}
    for f in flights:
        w = f.window_array(0.5)
        n += len(w)
        fa["kalman"] += sum(d.is_fault for d in kal.decide_batch(w))
        fa["chi2"] += sum(d.is_fault for d in chi.decide_batch(w))
    lo, hi = stats.binom.interval(0.999, n, 0.05)
    assert lo <= fa["kalman"] <= hi
    assert fa["chi2"] > 2 * hi
    with pytest.raises(DetectionError, match="'R'"):
        KalmanInnovationDetector(model, R=np.eye(2)).fit()
    with pytest.raises(DetectionError, match="positive semi-definite"):
        KalmanInnovationDetector(model, P0=-np.eye(6)).fit()
