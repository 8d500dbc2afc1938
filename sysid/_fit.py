"""VARX estimation from the blocked regressor factor: OLS, WLS and leave-one-out folds.

:meth:`VARX.fit` and :meth:`VARX.fit_folds` delegate here. The coefficients come from
the triangular factor of :math:`[\\Phi \\; Y]` (:mod:`sysid._lsq`), computed block by
block; the residuals from the lags directly (:func:`sysid._regressors.lag_residuals`), so
no regressor of a whole flight is ever built.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np
from scipy import stats
from scipy.linalg import solve_triangular
from sklearn.base import clone

from flightdata import Flight, IdentificationError

from ._lsq import (
    block_rows,
    combine_factors,
    first_dependent_column,
    gram_inverse_diagonal,
    regressor_factor,
)
from ._regressors import (
    Segments,
    as_segments,
    block_residuals,
    check_inputs_vary,
    column_labels,
    input_bounds,
    max_lag,
    regressor_blocks,
)

__all__ = [
    "fit_data",
    "residuals",
    "fit_folds",
    "information_criteria",
    "samples_per_parameter",
    "set_fitted",
]


def samples_per_parameter(n_samples: int, m: int, n: int, d: int) -> float:
    r"""Samples per parameter of a VARX fit.

    .. math:: \mathrm{SPP} = N (m + n) / d, \qquad d = m (m n_a + n n_b)

    Parameters
    ----------
    n_samples : int
        N, the number of samples before lag start-up (all flights together).
    m, n : int
        Numbers of outputs and inputs (n = 0 for a plain VAR).
    d : int
        Number of estimated parameters.

    Returns
    -------
    float
        SPP.

    Notes
    -----
    Choice: N counts samples before lag start-up, which reproduces the paper:
    VARX(12,12,0) with m=3, n=4, N=3000 gives d=252, SPP=83.33; VARX(3,3,0) with m=3,
    n=6, N=600 gives d=81, SPP=66.66.
    """
    return float(n_samples) * (m + n) / d


def information_criteria(
    S: np.ndarray, YtY_diag: np.ndarray, n_obs: int, d: int
) -> dict[str, np.ndarray]:
    r"""BIC (trace and det forms), AIC and RSS/SSS from residual cross-products.

    .. math::

        \mathrm{BIC} = \ln \operatorname{tr} \hat\Sigma + d \ln(N) / N, \quad
        \mathrm{BIC}_{\det} = \ln \det \hat\Sigma + d \ln(N) / N, \quad
        \mathrm{AIC} = \ln \det \hat\Sigma + 2 d / N, \quad
        \mathrm{RSS/SSS} = 100 \sum_i \frac{\sum_t e_i[t]^2}{\sum_t y_i[t]^2}

    with :math:`\hat\Sigma = S / N` the maximum-likelihood residual covariance.

    Parameters
    ----------
    S : ndarray of shape (..., m, m)
        Residual cross-product matrices :math:`\sum_t e[t] e[t]^T`.
    YtY_diag : ndarray of shape (m,)
        :math:`\sum_t y_i[t]^2` over the same rows.
    n_obs : int
        N, the number of regression rows (residuals).
    d : int or ndarray
        Number of parameters.

    Returns
    -------
    dict
        ``bic``, ``bic_det``, ``aic``, ``rss_sss`` (in %), each of shape ``S.shape[:-2]``.

    Notes
    -----
    Choice: the paper's BIC, :math:`\ln \operatorname{tr}\Sigma + d \ln N / N`, uses the
    maximum-likelihood :math:`\hat\Sigma` (divided by N, not N - k) and N = the number of
    residuals, as statsmodels does for its det form.
    """
    S = np.asarray(S, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    sig = S / n_obs
    penalty = d * math.log(n_obs) / n_obs
    tr = np.trace(sig, axis1=-2, axis2=-1)
    _, logdet = np.linalg.slogdet(sig)
    rss = np.diagonal(S, axis1=-2, axis2=-1)
    return {
        "bic": np.log(tr) + penalty,
        "bic_det": logdet + penalty,
        "aic": logdet + 2.0 * d / n_obs,
        "rss_sss": 100.0 * np.sum(rss / YtY_diag, axis=-1),
    }


# ---------------------------------------------------------------------- checks
def _orders(model: Any) -> tuple[int, int, int]:
    return int(model.na), int(model.nb), int(model.nk)


def check_data(
    model: Any, segs: Segments, bounds: tuple[np.ndarray, np.ndarray] | None = None
) -> None:
    """Inputs present and varying when nb > 0, and enough samples for the order.

    ``bounds``: the segments' input bounds (:func:`~sysid._regressors.input_bounds`).
    """
    na, nb, nk = _orders(model)
    if nb > 0 and segs.n == 0:
        raise IdentificationError(
            f"VARX(nb={nb}) needs inputs, but the data have none; pass u (arrays) or "
            "flights with inputs, or set nb=0 for a plain VAR"
        )
    if nb > 0:
        check_inputs_vary(segs, bounds=bounds)
    _, _, p = model._lags
    k = segs.m * na + segs.n * nb + int(model.trend == "c")
    short = [(nm, y.shape[0]) for nm, y in zip(segs.names, segs.y) if y.shape[0] <= p]
    n_rows = sum(y.shape[0] - p for y in segs.y)
    if short or n_rows < k + 1:
        d = segs.m * k
        need = p + k + 1
        got = ", ".join(f"{nm}: {N}" for nm, N in short) if short else f"{n_rows} rows"
        raise IdentificationError(
            f"VARX(na={na}, nb={nb}, nk={nk}) has d = {d} parameters (k = {k} per "
            f"equation) and loses p = {p} start-up samples per flight, so it needs at "
            f"least {need} samples in one flight (k + 1 = {k + 1} regression rows in "
            f"all); got {got}; lower na/nb or pass longer flights"
        )


def row_weights(weights: Any, segs: Segments, p: int) -> list[np.ndarray]:
    """Per-segment weights of the regression rows (start-up dropped), checked, unscaled."""
    if isinstance(weights, list | tuple):
        ws = [np.asarray(a, dtype=np.float64).ravel() for a in weights]
    else:
        flat = np.asarray(weights, dtype=np.float64).ravel()
        if flat.shape[0] != segs.n_samples:
            raise IdentificationError(
                f"parameter 'weights' of VARX.fit has {flat.shape[0]} entries but the "
                f"data have {segs.n_samples} samples; pass one weight per sample"
            )
        ws = np.split(flat, np.cumsum([y.shape[0] for y in segs.y])[:-1])
    if len(ws) != len(segs):
        raise IdentificationError(
            f"parameter 'weights' of VARX.fit has {len(ws)} arrays for {len(segs)} flights"
        )
    out = []
    for nm, wi, y in zip(segs.names, ws, segs.y):
        if wi.shape[0] != y.shape[0]:
            raise IdentificationError(
                f"weights for {nm} have {wi.shape[0]} entries, the flight has "
                f"{y.shape[0]} samples; pass one weight per sample"
            )
        wi = wi[p:]
        if not np.all(np.isfinite(wi)) or (wi < 0).any():
            raise IdentificationError(_BAD_WEIGHTS)
        out.append(wi)
    return out


_BAD_WEIGHTS = "parameter 'weights' of VARX.fit must be finite, >= 0 and not all zero"


def _mean_weight(ws: Sequence[np.ndarray]) -> float:
    total = float(sum(np.sum(w) for w in ws))
    if not total > 0:
        raise IdentificationError(_BAD_WEIGHTS)
    return total / sum(w.shape[0] for w in ws)


def huber_weights(E: np.ndarray, dof: int, m: int, huber_c: float | None) -> np.ndarray:
    r"""Huber weights :math:`w[t] = \min(1, c / \delta[t])`, normalised to mean 1."""
    c = math.sqrt(float(stats.chi2.ppf(0.95, m))) if huber_c is None else float(huber_c)
    if not c > 0:
        raise IdentificationError(f"parameter 'huber_c' of VARX must be > 0, got {c!r}")
    sigma = E.T @ E / max(dof, 1)
    # delta[t] = sqrt(e' Sigma^-1 e), the Mahalanobis distance of each residual
    L = np.linalg.cholesky(sigma)
    z = solve_triangular(L, E.T, lower=True)
    delta = np.sqrt(np.sum(z**2, axis=0))
    w = np.minimum(1.0, c / np.maximum(delta, 1e-300))
    return w / w.mean()


# ---------------------------------------------------------------------- estimation
def _split(w: np.ndarray, segs: Segments, p: int) -> list[np.ndarray]:
    return np.split(w, np.cumsum([y.shape[0] - p for y in segs.y])[:-1])


def _factor(model: Any, segs: Segments, ws: Sequence[np.ndarray] | None, per_segment=False):
    y_lags, u_lags, p = model._lags
    return regressor_factor(
        segs, y_lags, u_lags, p, model.trend == "c", weights=ws, per_segment=per_segment
    )


def _solve(model: Any, segs: Segments, R: np.ndarray) -> np.ndarray:
    """``Theta = R11^{-1} R12``, refusing a rank-deficient regressor (names the column)."""
    na, nb, nk = _orders(model)
    y_lags, u_lags, _ = model._lags
    trend = model.trend == "c"
    k = segs.m * na + segs.n * nb + int(trend)
    bad = first_dependent_column(R[:k, :k], model.rank_tol)
    if bad is not None:
        labels = column_labels(segs.y_names, segs.u_names, y_lags, u_lags, trend)
        j, ratio = bad
        raise IdentificationError(
            f"the regressor of VARX(na={na}, nb={nb}, nk={nk}) is rank deficient: column "
            f"{labels[j]!r} is a linear combination of the columns before it (relative "
            f"pivot {ratio:.2e} <= rank_tol = {model.rank_tol:g}); a constant or duplicated "
            "channel, or a constant input with trend='c', causes this; drop the channel or "
            "lower the orders"
        )
    return solve_triangular(R[:k, :k], R[:k, k:], lower=False)


def residuals(
    model: Any, segs: Segments, Theta: np.ndarray, owner: str = "VARX.fit"
) -> np.ndarray:
    """Residuals of ``segs`` under coefficients ``Theta``, stacked, built block by block."""
    y_lags, u_lags, p = model._lags
    rows = block_rows(Theta.shape[0] + segs.m)
    return block_residuals(
        segs, y_lags, u_lags, p, model.trend == "c", Theta, rows=rows, owner=owner
    )


def _finish(
    model: Any,
    segs: Segments,
    R: np.ndarray,
    Theta: np.ndarray,
    E: np.ndarray,
    w: np.ndarray | None,
    method: str,
    YtY: np.ndarray | None = None,
) -> None:
    _, _, p = model._lags
    N_eff, k = E.shape[0], Theta.shape[0]
    if w is None:
        w = np.ones(N_eff)
        S = E.T @ E
    else:
        Ew = np.sqrt(w)[:, None] * E
        S = Ew.T @ Ew
    if YtY is None:
        YtY = np.sum(_sum_squares(segs, p), axis=0)
    # (Phi' W Phi)^{-1} = R^{-1} R^{-T}; its diagonal gives the standard errors
    gram_inv_diag = gram_inverse_diagonal(R[:k, :k])
    set_fitted(model, Theta, S, E, w, gram_inv_diag, segs, YtY, N_eff, k, method)


def set_fitted(
    model: Any,
    Theta: np.ndarray,
    S: np.ndarray,
    E: np.ndarray,
    w: np.ndarray,
    gram_inv_diag: np.ndarray,
    segs: Segments,
    YtY: np.ndarray,
    N_eff: int,
    k: int,
    method: str,
) -> None:
    """Store a fit's results on ``model``: coefficients, ``sigma_``, standard errors,
    sizes (``n_params_``, ``spp_``), criteria (``bic_``, ``rss_sss_``) and channels."""
    na, nb = int(model.na), int(model.nb)
    m, n = segs.m, segs.n
    model.A_ = Theta[: m * na].reshape(na, m, m).transpose(0, 2, 1).copy()
    model.B_ = Theta[m * na : m * na + n * nb].reshape(nb, n, m).transpose(0, 2, 1).copy()
    model.c_ = Theta[-1].copy() if model.trend == "c" else np.zeros(m)
    model.sigma_ = S / (N_eff - k)
    model.sigma_ml_ = S / N_eff
    # SE(theta_ji) = sqrt(sigma_ii [(Phi' W Phi)^{-1}]_jj)
    se = np.sqrt(np.outer(gram_inv_diag, np.diag(model.sigma_)))
    model.stderr_A_ = se[: m * na].reshape(na, m, m).transpose(0, 2, 1).copy()
    model.stderr_B_ = se[m * na : m * na + n * nb].reshape(nb, n, m).transpose(0, 2, 1).copy()
    model.stderr_c_ = se[-1].copy() if model.trend == "c" else np.zeros(m)
    model.residuals_ = E
    model.weights_ = w
    # d = m (m na + n nb) (+ m for an intercept)
    d = m * k
    model.n_params_ = int(d)
    model.n_obs_ = int(N_eff)
    model.n_samples_ = int(segs.n_samples)
    model.n_outputs_ = int(m)
    model.n_inputs_ = int(n)
    model.spp_ = samples_per_parameter(segs.n_samples, m, n if nb > 0 else 0, d)
    crit = information_criteria(E.T @ E, YtY, N_eff, d)
    model.bic_ = float(crit["bic"])
    model.bic_det_ = float(crit["bic_det"])
    model.aic_ = float(crit["aic"])
    model.rss_sss_ = float(crit["rss_sss"])
    model.y_names_ = list(segs.y_names)
    model.u_names_ = list(segs.u_names)
    model.max_lag_ = int(max_lag(na, nb, int(model.nk)))
    model.fs_ = float(segs.fs)
    model.method_ = method


def fit_factor(
    model: Any,
    segs: Segments,
    R: np.ndarray,
    method: str,
    w: np.ndarray | None,
    huber: bool,
) -> None:
    r"""Set ``model``'s fitted state from the factor ``R`` of its (weighted) regressor.

    ``w`` are the normalised row weights behind ``R`` (None: OLS). With ``huber``, ``R``
    is the OLS factor and the two-stage robust fit follows: Huber weights from the OLS
    residuals, then the factor of the weighted rows (one more pass over the data).
    """
    _, _, p = model._lags
    Theta = _solve(model, segs, R)
    if huber:
        N_eff = segs.n_samples - p * len(segs)
        E = residuals(model, segs, Theta)
        w = huber_weights(E, N_eff - Theta.shape[0], segs.m, model.huber_c)
        R = _factor(model, segs, _split(w, segs, p))
        Theta = _solve(model, segs, R)
    _finish(model, segs, R, Theta, residuals(model, segs, Theta), w, method)


def fit_data(model: Any, segs: Segments, method: str, weights: Any) -> None:
    """The body of :meth:`VARX.fit` once the data are :class:`Segments`."""
    check_data(model, segs)
    _, _, p = model._lags
    if method == "wls" and weights is not None:
        ws = row_weights(weights, segs, p)
        mu = _mean_weight(ws)
        ws = [wi / mu for wi in ws]
        fit_factor(model, segs, _factor(model, segs, ws), method, np.concatenate(ws), False)
    else:
        fit_factor(model, segs, _factor(model, segs, None), method, None, method == "wls")


# ---------------------------------------------------------------------- folds
def _fold_sets(
    n_flights: int, groups: Sequence[Hashable] | None, train: Any
) -> list[tuple[int, ...]]:
    if groups is not None and train is not None:
        raise IdentificationError(
            "VARX.fit_folds takes either 'groups' or 'train', not both; pass groups for "
            "leave-one-group-out folds or train for explicit training sets"
        )
    if train is not None:
        sets = []
        for j, tr in enumerate(train):
            idx = tuple(dict.fromkeys(int(i) for i in tr))
            if not idx or min(idx) < 0 or max(idx) >= n_flights:
                raise IdentificationError(
                    f"parameter 'train' of VARX.fit_folds: fold {j} must list flight "
                    f"indices in 0..{n_flights - 1}, got {list(tr)!r}"
                )
            sets.append(idx)
        return sets
    labels = list(range(n_flights)) if groups is None else list(groups)
    if len(labels) != n_flights:
        raise IdentificationError(
            f"parameter 'groups' of VARX.fit_folds has {len(labels)} labels for "
            f"{n_flights} flights; pass one label per flight"
        )
    order = list(dict.fromkeys(labels))
    if len(order) < 2:
        raise IdentificationError(
            "parameter 'groups' of VARX.fit_folds has a single group, so a fold would have "
            "no training flight; pass at least two groups"
        )
    return [tuple(i for i, g in enumerate(labels) if g != held) for held in order]


def _sum_squares(segs: Segments, p: int) -> np.ndarray:
    """``sum_t y_i[t]^2`` over the regression rows, per segment: (S, m)."""
    return np.array([np.einsum("ti,ti->i", y[p:], y[p:]) for y in segs.y])


def _fold_residuals(
    template: Any, segs: Segments, sets: list[tuple[int, ...]], thetas: list[np.ndarray]
) -> list[np.ndarray]:
    """Residuals of every fold, in one pass over the flights' regressor blocks.

    Each block is multiplied by the coefficients of every fold holding its flight at
    once (one matrix product), so each flight's regressor is built once for all folds.
    """
    y_lags, u_lags, p = template._lags
    m, k = segs.m, thetas[0].shape[0]
    rows = [y.shape[0] - p for y in segs.y]
    E = [np.empty((sum(rows[i] for i in idx), m)) for idx in sets]
    start = [dict(zip(idx, np.cumsum([0] + [rows[i] for i in idx])[:-1])) for idx in sets]
    holders = [[j for j, idx in enumerate(sets) if f in idx] for f in range(len(segs))]
    Tcat = [np.hstack([thetas[j] for j in h]) if h else None for h in holders]
    pos = [0] * len(segs)
    blocks = regressor_blocks(
        segs, y_lags, u_lags, p, template.trend == "c", rows=block_rows(k + m)
    )
    for f, Z in blocks:
        r, a = Z.shape[0], pos[f]
        pos[f] += r
        if Tcat[f] is None:
            continue
        P = Z[:, :k] @ Tcat[f]
        for q, j in enumerate(holders[f]):
            b = start[j][f] + a
            E[j][b : b + r] = Z[:, k:] - P[:, q * m : (q + 1) * m]
    return E


def fit_folds(
    template: Any,
    flights: Sequence[Flight] | Sequence[np.ndarray],
    groups: Sequence[Hashable] | None,
    train: Any,
    method: str,
    weights: Any,
    u: Any = None,
) -> list[Any]:
    """The body of :meth:`VARX.fit_folds`: per-flight factors once, one small QR per fold,
    the residuals of all folds in one pass over the data."""
    segs = as_segments(list(flights), u, owner="VARX.fit_folds")
    sets = _fold_sets(len(segs), groups, train)
    unique = list(dict.fromkeys(sets))
    _, _, p = template._lags
    huber = method == "wls" and weights is None
    ws = row_weights(weights, segs, p) if method == "wls" and weights is not None else None
    factors = None
    bounds = input_bounds(segs)
    yty = _sum_squares(segs, p)
    plans = []
    for idx in unique:
        sub = segs.take(idx)
        model = clone(template)
        check_data(model, sub, (bounds[0][list(idx)], bounds[1][list(idx)]))
        if factors is None:  # every flight's factor once, after the first fold's checks
            factors = _factor(template, segs, ws, per_segment=True)
        R = combine_factors([factors[i] for i in idx])
        w = None
        if ws is not None:
            # rows scaled by sqrt(w / mu): the factor of the raw rows over sqrt(mu)
            mu = _mean_weight([ws[i] for i in idx])
            R = R / math.sqrt(mu)
            w = np.concatenate([ws[i] for i in idx]) / mu
        plans.append((sub, model, R, w))
    if huber:  # the second stage depends on each fold's weights
        for sub, model, R, w in plans:
            fit_factor(model, sub, R, method, w, True)
    else:
        thetas = [_solve(model, sub, R) for sub, model, R, _ in plans]
        E = _fold_residuals(template, segs, unique, thetas)
        for (sub, model, R, w), Theta, Ej, idx in zip(plans, thetas, E, unique):
            _finish(model, sub, R, Theta, Ej, w, method, yty[list(idx)].sum(axis=0))
    fitted = dict(zip(unique, (plan[1] for plan in plans)))
    seen: set[tuple[int, ...]] = set()
    out = []
    for idx in sets:
        out.append(copy.deepcopy(fitted[idx]) if idx in seen else fitted[idx])
        seen.add(idx)
    return out
