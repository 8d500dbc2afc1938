"""Tests of classify._ccf: the cross-correlation features of method A."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from classify import (
    ccf_batch,
    ccf_feature_names,
    residual_ccf_features,
    signal_ccf_features,
)
from flightdata import ClassificationError


def _reference(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Independent loop: biased, mean-removed, normalised CCF with numpy.correlate."""
    W, N, c = x.shape
    out = np.zeros((W, c, c, max_lag + 1))
    for w in range(W):
        for i in range(c):
            for j in range(c):
                a = x[w, :, i] - x[w, :, i].mean()
                b = x[w, :, j] - x[w, :, j].mean()
                full = np.correlate(a, b, mode="full")  # full[N-1+k] = sum_t a[t+k] b[t]
                den = np.sqrt(np.sum(a * a) * np.sum(b * b))
                out[w, i, j] = full[N - 1 : N + max_lag] / den
    return out


@pytest.fixture(scope="module")
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


def test_paper_sizes(rng):
    e, u = rng.normal(size=(4, 200, 3)), rng.normal(size=(4, 200, 4))
    assert residual_ccf_features(e, u, 20).shape == (4, 1029)
    y, u6 = rng.normal(size=(3, 100, 3)), rng.normal(size=(3, 100, 6))
    assert signal_ccf_features(y, u6, 5).shape == (3, 486)
    assert residual_ccf_features(e, u, 20, extra="moments").shape == (4, 1029 + 6)
    assert residual_ccf_features(e, u, 20, extra="moments_all").shape == (4, 1029 + 14)
    assert len(ccf_feature_names(["e0", "e1", "e2"], list("abcd"), 20)) == 1029


def test_values_match_numpy_correlate(rng):
    # colour the channels so the correlations are not all near zero
    x = rng.normal(size=(6, 150, 5)).cumsum(axis=1) + rng.normal(size=(6, 150, 5))
    got = ccf_batch(x, 12)
    np.testing.assert_allclose(got, _reference(x, 12), rtol=0, atol=1e-12)
    feats = residual_ccf_features(x[:, :, :2], x[:, :, 2:], 12)
    np.testing.assert_allclose(feats, _reference(x, 12).reshape(6, -1), atol=1e-12)


def test_no_circular_wrap_at_the_largest_lag(rng):
    # L = N - 1 is the worst case for wrap-around; padding must keep it linear
    x = rng.normal(size=(2, 33, 3))
    np.testing.assert_allclose(ccf_batch(x, 32), _reference(x, 32), atol=1e-12)


def test_two_sided_symmetry(rng):
    x = rng.normal(size=(3, 80, 4)).cumsum(axis=1)
    L = 7
    full = ccf_batch(x, L, two_sided=True)
    assert full.shape == (3, 4, 4, 2 * L + 1)
    k = np.arange(L + 1)
    # gamma_ij[-k] = gamma_ji[k]
    np.testing.assert_allclose(full[..., L - k], np.swapaxes(full[..., L + k], 1, 2), atol=1e-12)
    np.testing.assert_allclose(full[..., L:], ccf_batch(x, L), atol=1e-12)
    # zero-lag autocorrelation is one
    np.testing.assert_allclose(np.einsum("wiik->wik", full)[:, :, L], 1.0, atol=1e-12)


def test_white_noise_inside_the_95_percent_band(rng):
    # for iid data the biased CCF at lag k != 0 has variance ~ 1/N: count band exits
    W, N, L = 200, 400, 10
    x = rng.normal(size=(W, N, 2))
    g = ccf_batch(x, L)[:, 0, 1, :]  # cross-correlations at lags 0..L, independent channels
    outside = np.abs(g) > 1.96 / np.sqrt(N)
    n, k = outside.size, int(outside.sum())
    # two-sided binomial test of P(outside) = 0.05 at the 0.1 % level
    assert stats.binomtest(k, n, 0.05).pvalue > 1e-3, (k, n)


def test_residuals_are_aligned_to_the_end_of_the_input_window(rng):
    u = rng.normal(size=(2, 60, 2))
    e = rng.normal(size=(2, 55, 3))
    got = residual_ccf_features(e, u, 4)
    want = residual_ccf_features(e, u[:, 5:], 4)
    np.testing.assert_array_equal(got, want)


def test_constant_channel_gives_zero_correlations(rng):
    x = rng.normal(size=(2, 50, 3))
    x[:, :, 1] = 7.0
    g = ccf_batch(x, 3)
    assert np.all(g[:, 1] == 0) and np.all(g[:, :, 1] == 0)
    assert np.all(np.isfinite(g))


def test_moment_extras(rng):
    e, u = rng.normal(2.0, 3.0, size=(3, 90, 3)), rng.normal(size=(3, 90, 2))
    f = residual_ccf_features(e, u, 2, extra="moments")
    base = 25 * 3
    np.testing.assert_allclose(f[:, base : base + 3], e.mean(axis=1))
    np.testing.assert_allclose(f[:, base + 3 :], np.log(e.var(axis=1) + 1e-12))
    names = ccf_feature_names(["a", "b", "c"], ["p", "q"], 2, extra="moments")
    assert names[base] == "mean(a)" and names[-1] == "logvar(c)"


def test_one_window_2d_input(rng):
    e, u = rng.normal(size=(40, 3)), rng.normal(size=(40, 1))
    assert residual_ccf_features(e, u, 3).shape == (1, 16 * 4)


def test_bad_inputs(rng):
    with pytest.raises(ClassificationError, match="mixed lengths"):
        ccf_batch([rng.normal(size=(50, 2)), rng.normal(size=(40, 2))], 3)
    with pytest.raises(ClassificationError, match="max_lag"):
        ccf_batch(rng.normal(size=(2, 10, 2)), 10)
    with pytest.raises(ClassificationError, match="windows"):
        residual_ccf_features(rng.normal(size=(3, 50, 3)), rng.normal(size=(2, 50, 4)), 3)
    with pytest.raises(ClassificationError, match="fewer"):
        residual_ccf_features(rng.normal(size=(3, 50, 3)), rng.normal(size=(3, 40, 4)), 3)
    with pytest.raises(ClassificationError, match="extra"):
        signal_ccf_features(rng.normal(size=(3, 50, 3)), None, 3, extra="mean")
    bad = rng.normal(size=(2, 30, 2))
    bad[1, 4, 0] = np.nan
    with pytest.raises(ClassificationError, match="non-finite"):
        ccf_batch(bad, 2)
