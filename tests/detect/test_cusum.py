"""CUSUMDetector: Page's recursion against a plain loop, in-control run length against
the target (Siegmund for the mean LLR, Lorden's bound for the variance LLR), delay."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _detect_helpers import SIGMA_TRUE, one_blas_thread, simulate_flight, true_model  # noqa: F401
from scipy import stats

from detect._cusum import (
    CUSUMDetector,
    cusum_scan,
    cusum_threshold,
    increment_cdf,
    markov_chain_arl,
    siegmund_arl,
)
from flightdata import DetectionError

SHIFT = np.linalg.cholesky(SIGMA_TRUE) @ np.array([0.5, 0.0, 0.0])  # whitened size 0.5


@pytest.fixture(scope="module")
def model():
    return true_model()


@pytest.fixture(scope="module")
def h0_flight():
    return simulate_flight(300.0, 200.0, seed=41)


def run_lengths(det, flight):
    det.reset()
    decs = det.decide_batch(flight.window_array(1.0))
    return [t for d in decs for t in d.extras["decision_samples"]], decs


def test_scan_matches_page_recursion():
    rng = np.random.default_rng(3)
    s = rng.normal(-0.1, 1.0, 3000)
    alarms, final, peak = cusum_scan(s, 0.7, 4.0, chunk=41)
    g, ref, top = 0.7, [], -math.inf
    for i, v in enumerate(s):
        g = max(0.0, g + v)
        top = max(top, g)
        if g >= 4.0:
            ref.append(i)
            g = 0.0
    assert alarms == ref
    assert final == pytest.approx(g)
    assert peak == pytest.approx(top)


def test_siegmund_threshold_inverts_the_approximation():
    h = cusum_threshold(500.0, "mean", 0.25)
    assert siegmund_arl(h, -0.125, 0.5) == pytest.approx(500.0, rel=1e-8)
    assert cusum_threshold(500.0, "variance", method="lorden") == pytest.approx(math.log(500.0))
    h = cusum_threshold(500.0, "variance", m=3, k=2.0)
    assert markov_chain_arl(h, increment_cdf("variance", 3, 2.0, 0.0)) == pytest.approx(500.0)


def dense_markov_arl(h, cdf, M=200):
    """Brook-Evans ARL from the full transition matrix and an LU solve (numpy)."""
    w = 2.0 * h / (2 * M - 1)
    i, j = np.arange(M)[:, None], np.arange(M)[None, :]
    R = cdf((j - i + 0.5) * w) - cdf((j - i - 0.5) * w)
    R[:, 0] = cdf(0.5 * w - np.arange(M) * w)
    A = np.eye(M) - R
    return float(np.linalg.solve(A, np.ones(M))[0]), np.linalg.cond(A)


def scipy_stats_cdf(mode, m, k, delta2):
    """The increment cdf through scipy.stats (what increment_cdf evaluated before)."""
    if mode == "variance":
        off, c = -0.5 * m * math.log(k), 0.5 * (1.0 - 1.0 / k)
        return lambda z: stats.chi2.cdf(np.maximum((z - off) / c, 0.0), m)
    return lambda z: stats.norm.cdf(z, -0.5 * delta2, math.sqrt(delta2))


@pytest.mark.parametrize(
    "mode, m, k, delta2",
    [("variance", 3, 2.0, 0.0), ("variance", 6, 1.2, 0.0), ("mean", 3, 2.0, 4.0)],
)
def test_toeplitz_solve_equals_the_dense_lu_solve(mode, m, k, delta2):
    """Both solves are backward stable to about eps, so they agree to kappa(I - R) eps:
    kappa <= 1e8 on these chains (ARL up to 1e5) gives the 1e-8 relative tolerance."""
    fast, ref = increment_cdf(mode, m, k, delta2), scipy_stats_cdf(mode, m, k, delta2)
    z = np.linspace(-5.0, 30.0, 101)
    assert np.array_equal(fast(z), ref(z))  # the same special functions underneath
    for h in (0.05, 1.0, 4.6, 8.0):
        dense, kappa = dense_markov_arl(h, ref)
        assert kappa < 1e8
        assert markov_chain_arl(h, fast) == pytest.approx(dense, rel=1e-8)


def test_markov_chain_agrees_with_siegmund_on_gaussian_increments():
    cdf = increment_cdf("mean", 3, 2.0, 0.25)
    for h in (2.0, 3.0, 4.5):
        assert markov_chain_arl(h, cdf) == pytest.approx(siegmund_arl(h, -0.125, 0.5), rel=0.01)


def test_markov_chain_arl_matches_simulated_run_lengths():
    # chi-square increments of the variance LLR (k = 2, m = 3), drawn directly
    rng = np.random.default_rng(5)
    s = -1.5 * math.log(2.0) + 0.25 * rng.chisquare(3, 200_000)
    h = 3.0
    alarms, _, _ = cusum_scan(s, 0.0, h)
    rl = np.diff(np.concatenate([[-1], alarms]))
    half = 2.58 * rl.std() / math.sqrt(rl.size)
    # the midpoint discretisation of a skewed increment is a few per cent long
    arl = markov_chain_arl(h, increment_cdf("variance", 3, 2.0, 0.0))
    assert rl.mean() - half <= arl <= 1.08 * (rl.mean() + half)


def test_mean_mode_in_control_run_length_matches_target(model, h0_flight):
    arl0 = 200.0
    det = CUSUMDetector(model, arl0, mode="mean", shift=SHIFT).fit()
    rl, _ = run_lengths(det, h0_flight)
    n = len(rl)
    assert n > 150
    # run lengths are near-geometric (sd ~ mean); 99 % interval of their mean, plus 5 %
    # for Siegmund's approximation and the samples lost at window starts
    half = 2.58 * np.std(rl) / math.sqrt(n)
    assert arl0 * 0.95 - half <= np.mean(rl) <= arl0 * 1.05 + half


def test_variance_mode_run_length_matches_target(model, h0_flight):
    arl0 = 200.0
    det = CUSUMDetector(model, arl0, k=2.0).fit()
    assert det.arl_method_ == "markov"
    rl, _ = run_lengths(det, h0_flight)
    half = 2.58 * np.std(rl) / math.sqrt(len(rl))
    # 8 % for the discretisation and the samples lost at window starts
    assert arl0 * 0.92 - half <= np.mean(rl) <= arl0 * 1.08 + half


def test_lorden_threshold_run_length_is_at_least_target(model, h0_flight):
    arl0 = 200.0
    det = CUSUMDetector(model, arl0, k=2.0, arl_method="lorden").fit()
    assert det.threshold_ == pytest.approx(math.log(arl0))
    rl, _ = run_lengths(det, h0_flight)
    assert len(rl) >= 10
    # Lorden: ARL0 >= exp(h) = arl0; one-sided 99 % lower bound of the mean
    assert np.mean(rl) - 2.33 * np.std(rl) / math.sqrt(len(rl)) >= arl0


def test_detection_delay_after_onset(model):
    det = CUSUMDetector(model, 1000.0, k=2.0).fit()
    delays = []
    for seed in range(8):
        f = simulate_flight(
            12.0, 200.0, seed=60 + seed, noise_scale=math.sqrt(2.0), onset_s=6.0, label="fault"
        )
        det.reset()
        decs = det.decide_batch(f.window_array(1.0))
        w = f.window_array(1.0)
        first = next(i for i, d in enumerate(decs) if d.is_fault and w.t_end[i] >= 6.0)
        t_alarm = w.t_start[first] + (model.max_lag_ + decs[first].extras["alarms"][0]) / f.fs
        delays.append((t_alarm - 6.0) * f.fs)
    # Lorden's asymptotic delay h / KL(H1 || H0), KL = m/2 (k - 1 - ln k)
    kl = 1.5 * (2.0 - 1.0 - math.log(2.0))
    expected = det.threshold_ / kl
    assert 0 < np.median(delays) < 3 * expected


def test_empirical_threshold_false_alarms(model, h0_flight):
    calib = simulate_flight(300.0, 200.0, seed=42)
    det = CUSUMDetector(model, alpha=0.05, threshold="empirical").fit([calib])
    _, decs = run_lengths(det, h0_flight)
    rate = np.mean([d.is_fault for d in decs])
    hi = stats.binom.interval(0.99, len(decs), 0.05)[1] / len(decs)
    # calibration adds the order statistic's sampling error over 300 windows
    assert rate <= hi + 2.58 * math.sqrt(0.05 * 0.95 / 300)


def test_bad_input(model):
    with pytest.raises(DetectionError, match="arl0"):
        CUSUMDetector(model, arl0=0.5).fit()
    with pytest.raises(DetectionError, match="alpha"):
        CUSUMDetector(model, alpha=2).fit()
    with pytest.raises(DetectionError, match="threshold"):
        CUSUMDetector(model, threshold="siegmund").fit()
    with pytest.raises(DetectionError, match="Gaussian"):
        CUSUMDetector(model, arl_method="siegmund").fit()
    with pytest.raises(DetectionError, match="arl_method"):
        CUSUMDetector(model, arl_method="exact").fit()
    with pytest.raises(DetectionError, match="healthy calibration"):
        CUSUMDetector(model, threshold="empirical").fit()
