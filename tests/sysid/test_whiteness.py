"""Correlation matrix functions and residual tests vs direct sums and statsmodels."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from statsmodels.stats.diagnostic import acorr_ljungbox
from statsmodels.tsa.api import VAR
from statsmodels.tsa.stattools import acf as sm_acf
from threadpoolctl import threadpool_limits

from sysid import (
    IdentificationError,
    correlation_matrix_function,
    input_correlation_test,
    ljung_box,
    portmanteau,
)


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


def direct_ccf(xs, zs, L):
    """Loop reference: sum_t x_i[t] z_j[t-k] within segments, pooled means and variances."""
    mx = np.concatenate(xs).mean(0)
    mz = np.concatenate(zs).mean(0)
    N = sum(len(x) for x in xs)
    C = np.zeros((L + 1, xs[0].shape[1], zs[0].shape[1]))
    for x, z in zip(xs, zs):
        x, z = x - mx, z - mz
        for k in range(L + 1):
            for t in range(k, len(x)):
                C[k] += np.outer(x[t], z[t - k])
    sx = np.sqrt(sum(((x - mx) ** 2).sum(0) for x in xs) / N)
    sz = np.sqrt(sum(((z - mz) ** 2).sum(0) for z in zs) / N)
    return C / (N * np.outer(sx, sz))


def test_ccf_equals_direct_sum_one_and_several_segments():
    rng = np.random.default_rng(0)
    x, z = rng.standard_normal((150, 2)), rng.standard_normal((150, 3))
    np.testing.assert_allclose(
        correlation_matrix_function(x, z, 7), direct_ccf([x], [z], 7), atol=1e-12
    )
    xs, zs = [x[:60], x[60:]], [z[:60], z[60:]]
    np.testing.assert_allclose(
        correlation_matrix_function(xs, zs, 7), direct_ccf(xs, zs, 7), atol=1e-12
    )


def test_acf_diagonal_equals_statsmodels_acf():
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal((400, 3)), axis=0) * 0.1 + rng.standard_normal((400, 3))
    R = correlation_matrix_function(x, max_lag=15)
    for i in range(3):
        np.testing.assert_allclose(R[:, i, i], sm_acf(x[:, i], nlags=15, fft=False), atol=1e-12)
    # lag -k is the transpose of lag k
    Rxz = correlation_matrix_function(x[:, :1], x[:, 1:2], 5)
    Rzx = correlation_matrix_function(x[:, 1:2], x[:, :1], 5)
    assert Rxz[0, 0, 0] == pytest.approx(Rzx[0, 0, 0])


def test_hosking_equals_statsmodels_test_whiteness():
    rng = np.random.default_rng(2)
    y = rng.standard_normal((500, 3))
    y[1:] += 0.4 * y[:-1]
    res = VAR(y).fit(2, trend="n")
    ref = res.test_whiteness(nlags=10, adjusted=True)
    got = portmanteau(res.resid, 10, model_df=9 * 2)
    assert got.statistic == pytest.approx(ref.test_statistic, rel=1e-10)
    assert got.df == ref.df
    assert got.p_value == pytest.approx(ref.pvalue, rel=1e-8)
    assert got.threshold == pytest.approx(ref.crit_value, rel=1e-10)


def test_li_mcleod_formula():
    rng = np.random.default_rng(3)
    e = rng.standard_normal((300, 2))
    N, h = 300, 6
    C = [(e - e.mean(0))[k:].T @ (e - e.mean(0))[: N - k] / N for k in range(h + 1)]
    C0i = np.linalg.inv(C[0])
    tr = sum(np.trace(C[k].T @ C0i @ C[k] @ C0i) for k in range(1, h + 1))
    q = N * tr + 4 * h * (h + 1) / (2 * N)
    assert portmanteau(e, h, method="li-mcleod").statistic == pytest.approx(q, rel=1e-10)


def test_ljung_box_equals_statsmodels():
    rng = np.random.default_rng(4)
    e = rng.standard_normal((400, 2))
    e[1:, 0] += 0.3 * e[:-1, 0]
    got = ljung_box(e, 12, model_df=2)
    for i in range(2):
        ref = acorr_ljungbox(e[:, i], lags=[12], model_df=2)
        assert got.statistic[i] == pytest.approx(ref["lb_stat"].iloc[0], rel=1e-10)
        assert got.p_value[i] == pytest.approx(ref["lb_pvalue"].iloc[0], rel=1e-8)
    # the pooled formula used for several flights gives the same on one piece
    pooled = ljung_box([e[:200], e[200:]], 12, model_df=2)
    direct = direct_ccf([e[:200], e[200:]], [e[:200], e[200:]], 12)
    k = np.arange(1, 13)
    q0 = 400 * 402 * np.sum(direct[1:, 0, 0] ** 2 / (400 - k))
    assert pooled.statistic[0] == pytest.approx(q0, rel=1e-10)


def test_portmanteau_size_on_white_noise():
    R, alpha = 200, 0.05
    rejections = sum(
        portmanteau(np.random.default_rng(s).standard_normal((300, 2)), 8).rejected
        for s in range(R)
    )
    lo, hi = stats.binom.ppf([0.0005, 0.9995], R, alpha)
    assert lo <= rejections <= hi


def test_input_test_size_with_autocorrelated_input_and_power():
    R, alpha, N = 150, 0.05, 400
    rej = 0
    for s in range(R):
        rng = np.random.default_rng(100 + s)
        u = np.zeros((N, 1))
        w = rng.standard_normal((N, 1))
        for t in range(1, N):
            u[t] = 0.8 * u[t - 1] + w[t]  # strongly autocorrelated input
        e = rng.standard_normal((N, 1))
        rej += input_correlation_test(e, u, 5)["p_value"].iloc[0] < alpha
    lo, hi = stats.binom.ppf([0.0005, 0.9995], R, alpha)
    assert lo <= rej <= hi
    rng = np.random.default_rng(7)
    u = rng.standard_normal((N, 2))
    e = rng.standard_normal((N, 1))
    e[2:, 0] += 0.3 * u[:-2, 1]  # residual still depends on u1[t-2]
    t = input_correlation_test(e, u, 5)
    assert t.loc[t["input"] == "u1", "p_value"].iloc[0] < 1e-6
    assert t.loc[t["input"] == "u0", "p_value"].iloc[0] > 1e-3


def test_bad_arguments():
    with pytest.raises(IdentificationError, match="'method'"):
        portmanteau(np.zeros((50, 2)) + np.arange(50)[:, None], 5, method="box")
    with pytest.raises(IdentificationError, match="'max_lag'"):
        correlation_matrix_function(np.zeros((10, 1)), max_lag=-1)
    with pytest.raises(IdentificationError, match="same segments"):
        correlation_matrix_function(np.zeros((10, 1)), np.zeros((9, 1)), 2)
