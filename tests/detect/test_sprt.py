"""SPRTDetector: LLR increments against scipy densities, Wald error rates, restarts,
decision times, overlapping windows, empirical threshold, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _detect_helpers import SIGMA_TRUE, one_blas_thread, simulate_flight, true_model  # noqa: F401
from scipy import stats

from detect._sprt import SPRTDetector, llr_increments, scan_crossings
from flightdata import DetectionError


def upper_bound(n: int, p: float, level: float = 0.99) -> float:
    """Upper end of the two-sided binomial interval of a rate p over n trials."""
    return stats.binom.interval(level, n, p)[1] / n


@pytest.fixture(scope="module")
def model():
    return true_model()


@pytest.fixture(scope="module")
def h0_flight():
    return simulate_flight(300.0, 200.0, seed=21)


@pytest.fixture(scope="module")
def h1_flight():
    return simulate_flight(300.0, 200.0, seed=22, noise_scale=math.sqrt(2.0), label="fault")


def all_decisions(det, flight):
    det.reset()
    decs = det.decide_batch(flight.window_array(1.0))
    return [lab for d in decs for lab in d.extras["decisions"]], decs


def test_increments_are_gaussian_log_density_ratios(model):
    rng = np.random.default_rng(0)
    e = rng.standard_normal((50, 3)) @ np.linalg.cholesky(SIGMA_TRUE).T
    Linv = np.linalg.inv(np.linalg.cholesky(SIGMA_TRUE))
    Z = e @ Linv.T
    k = 2.5
    ref = stats.multivariate_normal(np.zeros(3), k * SIGMA_TRUE).logpdf(
        e
    ) - stats.multivariate_normal(np.zeros(3), SIGMA_TRUE).logpdf(e)
    assert np.allclose(llr_increments(Z, "variance", k, None), ref)
    mu = np.array([0.3, -0.2, 0.1])
    ref = stats.multivariate_normal(mu, SIGMA_TRUE).logpdf(e) - stats.multivariate_normal(
        np.zeros(3), SIGMA_TRUE
    ).logpdf(e)
    assert np.allclose(llr_increments(Z, "mean", k, Linv @ mu), ref)


def test_scan_matches_a_plain_loop():
    rng = np.random.default_rng(1)
    s = rng.normal(0.05, 1.0, 2000)
    events, final, _ = scan_crossings(s, 0.5, 3.0, -2.0, chunk=37)
    S, ref = 0.5, []
    for i, v in enumerate(s):
        S += v
        if S >= 3.0 or S <= -2.0:
            ref.append((i, S))
            S = 0.0
    assert [(i, pytest.approx(v)) for i, v, _ in events] == ref
    assert final == pytest.approx(S)


def test_wald_error_rates_within_binomial_bound(model, h0_flight, h1_flight):
    alpha, beta = 0.05, 0.05
    det = SPRTDetector(model, alpha, beta, k=2.0, alpha_scope="run").fit()
    assert det.threshold_ == pytest.approx(math.log(0.95 / 0.05))
    assert det.lower_threshold_ == pytest.approx(math.log(0.05 / 0.95))
    labels0, _ = all_decisions(det, h0_flight)
    labels1, _ = all_decisions(det, h1_flight)
    n0, n1 = len(labels0), len(labels1)
    assert n0 > 1000 and n1 > 1000
    alpha_hat = labels0.count("fault") / n0
    beta_hat = labels1.count("healthy") / n1
    assert alpha_hat <= upper_bound(n0, alpha)
    assert beta_hat <= upper_bound(n1, beta)
    # and they are errors, not nothing: the other decisions dominate
    assert labels1.count("fault") / n1 > 0.9


def test_decision_samples_count_from_restart(model, h1_flight):
    det = SPRTDetector(model, k=2.0, alpha_scope="run").fit()
    _, decs = all_decisions(det, h1_flight)
    total_decided = sum(sum(d.extras["decision_samples"]) for d in decs)
    pending = det._count
    # every tested residual sample belongs to exactly one run
    n_tested = len(decs) * (200 - model.max_lag_)
    assert total_decided + pending == n_tested
    assert all(t >= 1 for d in decs for t in d.extras["decision_samples"])
    # window label says fault exactly when a fault decision fell inside it
    for d in decs:
        assert d.is_fault == ("fault" in d.extras["decisions"])
        assert d.is_fault == (d.statistic >= d.threshold)


def test_overlapping_windows_count_each_sample_once(model):
    f = simulate_flight(10.0, 200.0, seed=5, noise_scale=1.2)
    det = SPRTDetector(model, alpha_scope="run").fit()
    det.reset()
    one = det.decide_batch(f.window_array(1.0, 1.0))
    det.reset()
    half = det.decide_batch(f.window_array(1.0, 0.5))
    n_one = sum(sum(d.extras["decision_samples"]) for d in one) + 0
    n_half = sum(sum(d.extras["decision_samples"]) for d in half)
    # overlapping windows test more samples (no start-up loss inside the overlap) but
    # never more than the flight holds
    assert n_one <= n_half <= f.n_samples - model.max_lag_
    # a window starting earlier than the previous one restarts the test (new flight)
    det.reset()
    det.decide_batch(f.window_array(1.0))
    again = det.decide(f.slice_time(0.0, 0.999))
    det.reset()
    fresh = det.decide(f.slice_time(0.0, 0.999))
    assert again == fresh


def test_mean_mode_with_shift_estimated_from_faulty_flights(model):
    mu = np.array([0.4, 0.0, 0.0])
    faulty = simulate_flight(20.0, 200.0, seed=8, mean_shift=mu, label="fault")
    det = SPRTDetector(model, mode="mean", alpha_scope="run").fit(None, [faulty])
    assert np.allclose(det.shift_, mu, atol=4 * 1.0 / math.sqrt(faulty.n_samples))
    labels, _ = all_decisions(det, simulate_flight(20.0, 200.0, seed=9, mean_shift=mu))
    assert labels.count("fault") / len(labels) > 0.9
    with pytest.raises(DetectionError, match="shift"):
        SPRTDetector(model, mode="mean").fit()


def test_empirical_upper_threshold_controls_run_false_decisions(model, h0_flight):
    calib = simulate_flight(300.0, 200.0, seed=30)
    det = SPRTDetector(model, alpha=0.05, threshold="empirical", alpha_scope="run").fit([calib])
    labels, _ = all_decisions(det, h0_flight)
    n = len(labels)
    assert labels.count("fault") / n <= upper_bound(n, 0.05) + 2.58 * math.sqrt(0.05 * 0.95 / n)


def test_window_scope_controls_window_false_alarms(model, h0_flight):
    """alpha_scope='window': the share of healthy windows decided faulty stays inside the
    99 % binomial interval of alpha on an unseen flight; per-run calibration does not."""
    calib = simulate_flight(300.0, 200.0, seed=30)
    per_window = SPRTDetector(model, threshold="empirical", alpha_scope="window").fit([calib])
    # DESIGN.md's call, SPRTDetector(model, alpha=0.05, beta=0.05, threshold="empirical"),
    # now calibrates per window by default (issue 14: it alarmed on 78 % of windows)
    design = SPRTDetector(model, alpha=0.05, beta=0.05, threshold="empirical").fit([calib])
    assert design.threshold_ == per_window.threshold_
    _, decs = all_decisions(per_window, h0_flight)
    n = len(decs)
    rate = sum(d.label == "fault" for d in decs) / n
    assert rate <= upper_bound(n, 0.05)
    per_run = SPRTDetector(model, threshold="empirical", alpha_scope="run").fit([calib])
    _, decs_run = all_decisions(per_run, h0_flight)
    assert per_run.threshold_ < per_window.threshold_
    assert sum(d.label == "fault" for d in decs_run) / n > upper_bound(n, 0.05)
    # the default: per-window scope with the theoretical threshold, computed from the
    # Gaussian increments (this model is the true one) for 1 s windows at 200 Hz
    theory = SPRTDetector(model).fit([calib])
    assert theory.window_samples_ == 200 - model.max_lag_
    assert theory.threshold_ == pytest.approx(per_window.threshold_, rel=0.1)
    _, decs_th = all_decisions(theory, h0_flight)
    assert sum(d.label == "fault" for d in decs_th) / n <= upper_bound(n, 0.05)
    # a model without a sample rate and no flights: the window's samples are unknown
    with pytest.raises(DetectionError, match="sample rate"):
        SPRTDetector(model).fit()


def test_bad_input(model):
    with pytest.raises(DetectionError, match="beta"):
        SPRTDetector(model, beta=1.0).fit()
    with pytest.raises(DetectionError, match="alpha"):
        SPRTDetector(model, alpha=-0.1).fit()
    with pytest.raises(DetectionError, match="'k'"):
        SPRTDetector(model, k=0.5).fit()
    with pytest.raises(DetectionError, match="shift"):
        SPRTDetector(model, mode="mean", shift=[1.0, 2.0]).fit()
    with pytest.raises(DetectionError, match="mode"):
        SPRTDetector(model, mode="both").fit()
