"""Blocked TSQR and regressor blocks against numpy.linalg.qr and the whole regressor."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import sysid._lsq as lsq
from sysid._regressors import as_segments, block_residuals, lag_regressor, regressor_blocks


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


def segments(seed=0, lengths=(300, 41, 520)):
    rng = np.random.default_rng(seed)
    ys = [rng.standard_normal((N, 3)) for N in lengths]
    us = [rng.standard_normal((N, 2)) for N in lengths]
    return as_segments(ys, us)


@pytest.mark.parametrize("rows", [7, 50, 10_000])
def test_tsqr_equals_one_qr_of_the_whole_matrix(rows):
    # R is unique up to the signs of its rows: compare R'R = Z'Z and |R| with numpy's R
    rng = np.random.default_rng(1)
    Z = rng.standard_normal((997, 9)) @ rng.standard_normal((9, 9))
    acc = lsq.TSQR(9, rows)
    for a in range(0, 997, 13):
        acc.add_block(np.asfortranarray(Z[a : a + 13]))
    R = acc.factor()
    ref = np.linalg.qr(Z, mode="r")
    np.testing.assert_allclose(np.abs(R), np.abs(ref), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(R.T @ R, Z.T @ Z, rtol=1e-10, atol=1e-9)
    assert np.allclose(R, np.triu(R))


def test_combined_factors_equal_the_factor_of_the_stacked_rows():
    rng = np.random.default_rng(2)
    parts = [rng.standard_normal((n, 6)) for n in (40, 3, 200)]
    Rs = [np.linalg.qr(p, mode="r") for p in parts]
    Rs = [np.vstack([R, np.zeros((6 - R.shape[0], 6))]) for R in Rs]
    R = lsq.combine_factors(Rs)
    Z = np.concatenate(parts)
    np.testing.assert_allclose(R.T @ R, Z.T @ Z, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("trend", [False, True])
def test_blocks_are_the_rows_of_the_whole_regressor(trend):
    segs = segments()
    y_lags, u_lags, p = [1, 2, 3], [0, 1], 3
    Phi, Y, _ = lag_regressor(segs, y_lags, u_lags, p, trend)
    w = [np.random.default_rng(3).uniform(0.1, 2.0, y.shape[0] - p) for y in segs.y]
    got = list(regressor_blocks(segs, y_lags, u_lags, p, trend, rows=37, weights=w))
    assert max(Z.shape[0] for _, Z in got) == 37
    assert [s for s, _ in got] == sorted(s for s, _ in got)
    Z = np.concatenate([Z for _, Z in got])
    np.testing.assert_array_equal(Z, np.sqrt(np.concatenate(w))[:, None] * np.hstack([Phi, Y]))


def test_block_residuals_equal_y_minus_phi_theta():
    segs = segments(4)
    y_lags, u_lags, p = [1, 2], [1, 2, 3], 3
    Phi, Y, _ = lag_regressor(segs, y_lags, u_lags, p, True)
    Theta = np.random.default_rng(5).standard_normal((Phi.shape[1], 3))
    E = block_residuals(segs, y_lags, u_lags, p, True, Theta, rows=29)
    np.testing.assert_allclose(E, Y - Phi @ Theta, rtol=1e-12, atol=1e-12)


def test_block_rows_bound_the_block_size():
    assert lsq.block_rows(147) * 147 * 8 <= lsq.BLOCK_BYTES
    assert lsq.block_rows(10_000) == 40_000  # at least 4 rows per column
