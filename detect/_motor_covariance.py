"""Healthy reference of the motor-balance test: group means, the pooled covariance about
them, its whitening on the numerical range, and the effective number of independent
windows when windows overlap."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats

from ._motor_evidence import flight_t2

__all__ = [
    "RANK_TOL",
    "Whitener",
    "effective_sample_size",
    "f_pvalue",
    "f_threshold",
    "fit_reference",
    "held_out_t2",
]

#: Relative eigenvalue below which a direction of the healthy covariance is dropped.
RANK_TOL = 1e-10


def effective_sample_size(Z: np.ndarray, overlap: int) -> float:
    r"""Effective number of independent windows in one flight's run of window features.

    Overlapping windows share samples, and trims drift within a flight, so consecutive
    window features are correlated. With :math:`\bar\rho_k` the lag-``k`` autocorrelation
    of the centred features (averaged over features),

    .. math::

        N_{\mathrm{eff}} = \frac{W}{1 + 2 \sum_{k=1}^{K + B} w_k \bar\rho_k}, \qquad
        w_k = \begin{cases} 1 & k \le K \\ 1 - \frac{k - K}{B + 1} & k > K \end{cases}

    with ``K = overlap`` (the windows that share samples with a given one,
    ``ceil(window_s / step_s) - 1``) and the Newey & West (1987) bandwidth
    :math:`B = \lfloor 4 (W/100)^{2/9} \rfloor` for the drift beyond them.

    Parameters
    ----------
    Z : ndarray of shape (W, p)
        Features of consecutive windows of one flight, centred on the healthy mean.
    overlap : int
        Number of following windows that overlap a window.

    Returns
    -------
    float
        In ``[1, W]``.

    Notes
    -----
    Choice: the overlapping lags get weight 1 (a truncated kernel), because their
    correlation is structural (shared samples: for white samples it is ``1 - k / (K+1)``,
    which a Bartlett kernel over ``K`` lags would under-count by a third); the lags beyond
    get the Bartlett taper.
    """
    W = Z.shape[0]
    if W < 3:
        return float(W)
    K = int(overlap)
    B = int(4 * (W / 100.0) ** (2.0 / 9.0))
    lags = np.arange(1, min(W - 1, K + B) + 1)
    sd = Z.std(axis=0)
    ok = sd > 0
    if not ok.any() or lags.size == 0:
        return float(W)
    X = Z[:, ok] / sd[ok]
    # rho_k = mean over features of (1/W) sum_t x_t x_{t+k} (x centred on the healthy mean)
    rho = np.array([np.mean(np.sum(X[:-k] * X[k:], axis=0) / W) for k in lags])
    w = np.where(lags <= K, 1.0, 1.0 - (lags - K) / (B + 1.0))
    tau = 1.0 + 2.0 * np.sum(w * rho)
    return float(np.clip(W / max(tau, 1e-12), 1.0, W))


class Whitener:
    """Inverse square root of a covariance on its numerical range (no rank-deficient solve).

    Directions with eigenvalues below :data:`RANK_TOL` times the largest are dropped;
    ``rank`` counts the others, and :meth:`quad` gives :math:`d^\top S^{+} d` per row.
    """

    def __init__(self, S: np.ndarray) -> None:
        S = 0.5 * (S + S.T)
        lam, V = np.linalg.eigh(S)
        keep = lam > RANK_TOL * max(float(lam.max()), 1e-300)
        self.rank = int(keep.sum())
        self.W = (V[:, keep] / np.sqrt(lam[keep])).T

    def quad(self, D: np.ndarray) -> np.ndarray:
        Z = D @ self.W.T
        return np.einsum("wp,wp->w", Z, Z)


def f_threshold(alpha: float, df: tuple[int, float], nu: float, n: float) -> float:
    r"""Threshold on T² from :math:`T^2 / (1 + 1/N) \sim \frac{\nu p}{\nu - p + 1}
    F(p, \nu - p + 1)` (Hotelling 1931), ``df = (p, nu - p + 1)``, ``n`` = N."""
    p, d2 = df
    return float((1.0 + 1.0 / n) * nu * p / d2 * stats.f.isf(alpha, p, d2))


def f_pvalue(q: np.ndarray, df: tuple[int, float], nu: float, n: float) -> np.ndarray:
    """P-values of T² statistics ``q`` under the law of :func:`f_threshold`."""
    p, d2 = df
    return stats.f.sf(q / ((1.0 + 1.0 / n) * nu * p / d2), p, d2)


def fit_reference(Xs: list[np.ndarray], groups: list[str], overlap: int) -> dict[str, Any]:
    r"""Group means, the pooled covariance about them and effective sample sizes.

    .. math::

        \mu_g = \frac{1}{N_g} \sum_{w \in g} x_w, \qquad
        S = \frac{1}{N - G} \sum_g \sum_{w \in g} (x_w - \mu_g)(x_w - \mu_g)^\top

    Parameters
    ----------
    Xs : list of ndarray of shape (W_f, p)
        Window features, one array per healthy flight.
    groups : list of str
        Reference group (aircraft) of each flight.
    overlap : int
        Following windows that overlap a window (:func:`effective_sample_size`).

    Returns
    -------
    dict
        ``mean`` (pooled mean), ``refs`` (group means), ``S``, ``n_eff`` (sum over
        flights of :func:`effective_sample_size`) and ``n_eff_group`` (per group).
    """
    refs: dict[str, np.ndarray] = {}
    for g in sorted(set(groups)):
        refs[g] = np.vstack([X for X, gg in zip(Xs, groups) if gg == g]).mean(axis=0)
    Z = [X - refs[g] for X, g in zip(Xs, groups)]
    allz = np.vstack(Z)
    N, G = allz.shape[0], len(refs)
    S = allz.T @ allz / max(N - G, 1)
    n_eff_f = [effective_sample_size(z, overlap) for z in Z]
    n_eff_group: dict[str, float] = {}
    for g, ne in zip(groups, n_eff_f):
        n_eff_group[g] = n_eff_group.get(g, 0.0) + ne
    return {
        "mean": np.vstack(Xs).mean(axis=0),
        "refs": refs,
        "S": S,
        "n_eff": float(sum(n_eff_f)),
        "n_eff_group": n_eff_group,
    }


def held_out_t2(
    Xs: list[np.ndarray],
    groups: list[str],
    i: int,
    overlap: int,
    *,
    run: tuple[float, float] | None = None,
) -> np.ndarray:
    """T² of flight ``i``'s windows against a reference fitted without it (the
    ``calibration="cross"`` statistics; arguments as :func:`fit_reference`); with
    ``run = (window_s, step_s)`` the flight-so-far statistic of
    :func:`detect._motor_evidence.flight_t2`."""
    rest = [X for j, X in enumerate(Xs) if j != i]
    rest_g = [g for j, g in enumerate(groups) if j != i]
    fit = fit_reference(rest, rest_g, overlap)
    if groups[i] in fit["refs"]:
        mu = fit["refs"][groups[i]]
    else:  # the flight is its aircraft's only reference: its own mean, as at decision time
        mu = Xs[i].mean(axis=0)
    white = Whitener(fit["S"])
    if run is None:
        return white.quad(Xs[i] - mu)
    N = fit["n_eff_group"].get(groups[i], fit["n_eff"])
    return flight_t2(Xs[i], mu, white, N, *run)[0]
