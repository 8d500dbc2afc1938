"""Residual whiteness: correlation matrix functions (FFT), Ljung–Box, Hosking portmanteau.

All functions accept one series ``(N, a)`` or a list of segments (one per flight); lagged
products are then summed within each segment only, never across two flights, and
normalised by the pooled sample size and variances.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from flightdata import IdentificationError, Summary

from ._validation import check_alpha, check_lag, check_option

__all__ = [
    "WhitenessTest",
    "correlation_matrix_function",
    "ljung_box",
    "portmanteau",
    "input_correlation_test",
]

_PORTMANTEAU = ("hosking", "li-mcleod")


def _segments(x: np.ndarray | Sequence[np.ndarray], name: str) -> list[np.ndarray]:
    segs = [x] if isinstance(x, np.ndarray) else list(x)
    out = []
    for s in segs:
        a = np.asarray(s, dtype=np.float64)
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2:
            raise IdentificationError(f"{name} must be (N, channels), got shape {a.shape}")
        out.append(a)
    if not out or any(a.shape[1] != out[0].shape[1] for a in out):
        raise IdentificationError(f"{name} segments must exist and share one channel count")
    return out


def _lagged_products(x: np.ndarray, z: np.ndarray, max_lag: int) -> np.ndarray:
    """``C[k, i, j] = sum_s x_i[s] z_j[s - k]`` for k = 0..max_lag, by FFT (zero padded)."""
    N = x.shape[0]
    nfft = 1 << int(math.ceil(math.log2(max(N + max_lag, 2))))
    X = np.fft.rfft(x, n=nfft, axis=0)
    Z = np.fft.rfft(z, n=nfft, axis=0)
    # irfft(X conj(Z))[k] = sum_s x[s + k] z[s] = sum_s x[s] z[s - k]
    C = np.fft.irfft(X[:, :, None] * np.conj(Z[:, None, :]), n=nfft, axis=0)
    out = np.zeros((max_lag + 1, x.shape[1], z.shape[1]))
    k = min(max_lag + 1, N)
    out[:k] = C[:k]
    return out


def correlation_matrix_function(
    x: np.ndarray | Sequence[np.ndarray],
    z: np.ndarray | Sequence[np.ndarray] | None = None,
    max_lag: int = 20,
    *,
    demean: bool = True,
) -> np.ndarray:
    r"""Sample auto- or cross-correlation matrix function, by FFT.

    .. math::

        \hat\rho_{ij}(k) = \frac{\sum_t x_i[t]\, z_j[t-k]}
                                {N\, \hat s_{x_i} \hat s_{z_j}}, \qquad
        \hat s_{x_i}^2 = \frac{1}{N} \sum_t x_i[t]^2, \qquad k = 0, \dots, L

    (after subtracting the means when ``demean``), the biased estimator of Box–Jenkins
    and statsmodels' ``acf``.

    Parameters
    ----------
    x : array_like of shape (N, a), or list of such arrays (one per flight)
        First series (e.g. residuals).
    z : array_like of shape (N, b), or list, optional
        Second series (e.g. inputs); default ``x`` (auto-correlations).
    max_lag : int, default=20
        L, the largest lag in samples.
    demean : bool, default=True
        Subtract the (pooled) mean of each channel first.

    Returns
    -------
    ndarray of shape (L + 1, a, b)
        ``R[k, i, j]`` correlates ``x_i[t]`` with ``z_j[t - k]``; ``R[k].T`` is lag ``-k``.
    """
    L = check_lag(max_lag, "max_lag", owner="correlation_matrix_function", minimum=0)
    xs = _segments(x, "x")
    zs = xs if z is None else _segments(z, "z")
    if len(zs) != len(xs) or any(a.shape[0] != b.shape[0] for a, b in zip(xs, zs)):
        raise IdentificationError("x and z must have the same segments and sample counts")
    N = sum(a.shape[0] for a in xs)
    if demean:
        mx = np.concatenate(xs).mean(axis=0)
        mz = np.concatenate(zs).mean(axis=0)
        xs = [a - mx for a in xs]
        zs = [a - mz for a in zs]
    C = sum(_lagged_products(a, b, L) for a, b in zip(xs, zs))
    sx = np.sqrt(sum(np.sum(a**2, axis=0) for a in xs) / N)
    sz = np.sqrt(sum(np.sum(b**2, axis=0) for b in zs) / N)
    denom = N * np.outer(sx, sz)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denom > 0, C / np.where(denom > 0, denom, 1.0), 0.0)


@dataclass(frozen=True)
class WhitenessTest:
    """A chi-square residual test, statsmodels-style.

    Attributes
    ----------
    name : str
        The test.
    statistic : float
        The test statistic.
    df : int
        Degrees of freedom of the chi-square reference.
    p_value : float
        Upper-tail probability of ``statistic``.
    alpha : float
        Significance level.
    threshold : float
        Critical value ``chi2.ppf(1 - alpha, df)``.
    h0 : str
        The null hypothesis.
    decision : str
        ``"reject"`` or ``"do not reject"``.
    """

    name: str
    statistic: float
    df: int
    p_value: float
    alpha: float
    threshold: float
    h0: str
    decision: str

    @property
    def rejected(self) -> bool:
        """True when H0 is rejected at ``alpha``."""
        return self.decision == "reject"

    def summary(self) -> Summary:
        """One line: H0, statistic, critical value, df, p-value, conclusion."""
        return Summary(
            f"{self.name}: H0: {self.h0}. statistic = {self.statistic:.4f}, critical value "
            f"= {self.threshold:.4f} (df = {self.df}, alpha = {self.alpha:g}), "
            f"p-value = {self.p_value:.4g}: {self.decision} H0",
            self.name,
        )

    def __str__(self) -> str:
        return str.__str__(self.summary())

    def to_frame(self) -> pd.DataFrame:
        """One row with the fields."""
        return pd.DataFrame([self.__dict__])


def _chi2_test(name: str, stat: float, df: int, alpha: float, h0: str) -> WhitenessTest:
    df = max(int(df), 1)
    p = float(stats.chi2.sf(stat, df))
    return WhitenessTest(
        name=name,
        statistic=float(stat),
        df=df,
        p_value=p,
        alpha=alpha,
        threshold=float(stats.chi2.ppf(1 - alpha, df)),
        h0=h0,
        decision="reject" if p < alpha else "do not reject",
    )


def ljung_box(
    e: np.ndarray | Sequence[np.ndarray],
    max_lag: int = 20,
    *,
    model_df: int = 0,
    names: Sequence[str] | None = None,
) -> pd.DataFrame:
    r"""Ljung–Box test of each residual channel.

    .. math:: Q_i = N (N + 2) \sum_{k=1}^{h} \frac{\hat\rho_{ii}(k)^2}{N - k}
              \sim \chi^2(h - \text{model\_df})

    Parameters
    ----------
    e : array_like of shape (N, m), or list of arrays (one per flight)
        Residuals.
    max_lag : int, default=20
        h, the number of lags.
    model_df : int, default=0
        Degrees of freedom taken by the model (h - model_df is the chi-square df).
    names : sequence of str, optional
        Channel names for the table.

    Returns
    -------
    DataFrame
        One row per channel: ``channel, statistic, df, p_value``.

    Notes
    -----
    One segment: statsmodels' ``acorr_ljungbox`` on each channel. Several segments (no
    series may straddle two flights): the same formula on the pooled autocorrelations.
    """
    from statsmodels.stats.diagnostic import acorr_ljungbox

    h = check_lag(max_lag, "max_lag", owner="ljung_box")
    es = _segments(e, "e")
    m = es[0].shape[1]
    names = list(names) if names is not None else [f"e{i}" for i in range(m)]
    df = max(h - int(model_df), 1)
    if len(es) == 1:
        rows = []
        for i in range(m):
            r = acorr_ljungbox(es[0][:, i], lags=[h], model_df=int(model_df))
            rows.append((float(r["lb_stat"].iloc[0]), float(r["lb_pvalue"].iloc[0])))
    else:
        N = sum(a.shape[0] for a in es)
        rho = correlation_matrix_function(es, max_lag=h)
        k = np.arange(1, h + 1)
        rows = []
        for i in range(m):
            q = N * (N + 2) * np.sum(rho[1:, i, i] ** 2 / (N - k))
            rows.append((float(q), float(stats.chi2.sf(q, df))))
    return pd.DataFrame(
        {
            "channel": names,
            "statistic": [r[0] for r in rows],
            "df": df,
            "p_value": [r[1] for r in rows],
        }
    )


def portmanteau(
    e: np.ndarray | Sequence[np.ndarray],
    max_lag: int = 20,
    *,
    model_df: int = 0,
    alpha: float = 0.05,
    method: str = "hosking",
) -> WhitenessTest:
    r"""Multivariate portmanteau test of residual whiteness.

    Hosking (1980), the adjusted test of Lütkepohl (2005, sec. 4.4.3):

    .. math::

        Q_h = N^2 \sum_{k=1}^{h} \frac{1}{N - k}
              \operatorname{tr}(C_k^T C_0^{-1} C_k C_0^{-1})
        \sim \chi^2(m^2 h - \text{model\_df}),
        \qquad C_k = \frac{1}{N} \sum_t e[t] e[t-k]^T

    Li–McLeod (1981): :math:`N \sum_k \operatorname{tr}(\cdot) + m^2 h (h + 1) / (2N)`.

    Parameters
    ----------
    e : array_like of shape (N, m), or list of arrays (one per flight)
        Residuals.
    max_lag : int, default=20
        h, the number of lags.
    model_df : int, default=0
        Degrees of freedom taken by the model: ``m**2 * na`` for residuals of the
        estimation data, as statsmodels' ``test_whiteness`` uses (df = m^2 (h - na)).
    alpha : float, default=0.05
        Significance level.
    method : {"hosking", "li-mcleod"}, default="hosking"
        The statistic's small-sample form.

    Returns
    -------
    WhitenessTest
    """
    h = check_lag(max_lag, "max_lag", owner="portmanteau")
    alpha = check_alpha(alpha, owner="portmanteau")
    method = check_option(method, "method", _PORTMANTEAU, owner="portmanteau")
    es = _segments(e, "e")
    m = es[0].shape[1]
    N = sum(a.shape[0] for a in es)
    mean = np.concatenate(es).mean(axis=0)
    C = sum(_lagged_products(a - mean, a - mean, h) for a in es) / N
    C0inv = np.linalg.inv(C[0])
    # tr(C_k' C_0^-1 C_k C_0^-1) for k = 1..h
    tr = np.array([np.trace(C[k].T @ C0inv @ C[k] @ C0inv) for k in range(1, h + 1)])
    k = np.arange(1, h + 1)
    if method == "hosking":
        q = N**2 * np.sum(tr / (N - k))
    else:
        q = N * np.sum(tr) + m**2 * h * (h + 1) / (2 * N)
    df = m**2 * h - int(model_df)
    name = "Hosking portmanteau" if method == "hosking" else "Li-McLeod portmanteau"
    return _chi2_test(name, q, df, alpha, f"residual autocorrelations up to lag {h} are zero")


def input_correlation_test(
    e: np.ndarray | Sequence[np.ndarray],
    u: np.ndarray | Sequence[np.ndarray],
    max_lag: int = 20,
    *,
    e_names: Sequence[str] | None = None,
    u_names: Sequence[str] | None = None,
) -> pd.DataFrame:
    r"""Test that each residual is uncorrelated with each input at lags 0..L.

    For white residuals the cross-correlations :math:`r = (\hat\rho_{e_i u_j}(k))_{k=0..L}`
    are asymptotically normal with covariance :math:`T_j / N`, where :math:`T_j` is the
    Toeplitz matrix of the input's autocorrelations (Ljung, *System Identification*,
    2nd ed., sec. 16.6), so

    .. math:: \zeta_{ij} = N\, r^T T_j^{-1} r \sim \chi^2(L + 1).

    Parameters
    ----------
    e : array_like of shape (N, m), or list of arrays
        Residuals.
    u : array_like of shape (N, n), or list of arrays
        Inputs of the same samples.
    max_lag : int, default=20
        L.
    e_names, u_names : sequence of str, optional
        Names for the table.

    Returns
    -------
    DataFrame
        One row per pair: ``residual, input, statistic, df, p_value``.

    Notes
    -----
    Choice: only lags k >= 0 (input before or with the residual). With a flight
    controller in the loop the inputs react to past residuals, so correlations at
    negative lags are expected and not tested.
    """
    L = check_lag(max_lag, "max_lag", owner="input_correlation_test", minimum=0)
    es, us = _segments(e, "e"), _segments(u, "u")
    N = sum(a.shape[0] for a in es)
    m, n = es[0].shape[1], us[0].shape[1]
    e_names = list(e_names) if e_names is not None else [f"e{i}" for i in range(m)]
    u_names = list(u_names) if u_names is not None else [f"u{j}" for j in range(n)]
    R = correlation_matrix_function(es, us, L)
    Ru = correlation_matrix_function(us, max_lag=L)
    rows = []
    for j in range(n):
        idx = np.abs(np.subtract.outer(np.arange(L + 1), np.arange(L + 1)))
        T = Ru[idx, j, j]
        for i in range(m):
            r = R[:, i, j]
            zeta = float(N * r @ np.linalg.solve(T, r))
            rows.append((e_names[i], u_names[j], zeta, L + 1, float(stats.chi2.sf(zeta, L + 1))))
    return pd.DataFrame(rows, columns=["residual", "input", "statistic", "df", "p_value"])
