"""KalmanInnovationDetector: with a perfectly known model the filter's innovations equal
the VARX one-step residuals; the chi-square test on them is calibrated."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight, true_model  # noqa: F401
from scipy import stats

from detect._chi2 import ChiSquareDetector
from detect._kalman import KalmanInnovationDetector, companion_form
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
    with pytest.raises(DetectionError, match="n = 4 inputs"):
        det.innovations(flight.select(u=["u0", "u1"]))
    with pytest.raises(DetectionError, match="alpha"):
        KalmanInnovationDetector(model, alpha=1).fit()
    with pytest.raises(DetectionError, match="resample"):
        det.decide(flight.resample(50.0).slice_time(0.0, 1.99))
