"""Validation of a healthy VARX model on flights not used for estimation.

The paper's criterion (Dutta et al., Method A): the residual auto- and cross-correlation
matrix functions stay inside the 95 % band :math:`\\pm z_{1-\\alpha/2}/\\sqrt{N}` and the
residuals are uncorrelated with the inputs. :func:`validate` computes those, the
Ljung–Box test per residual, a multivariate portmanteau test and Ljung's residual–input
test, and returns a three-level verdict (PASS, PASS-WITH-WARNINGS, FAIL) that lists every
criterion with its value (:meth:`ValidationResult.verdict_lines`, the one wording used by
the command line, the figures and the reports). The result and its wording are in
:mod:`sysid._validation_result`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from flightdata import Flight, IdentificationError

from ._validation import check_alpha, check_lag
from ._validation_result import CHECKS, STRICT, VERDICTS, WHITENESS, Criterion, ValidationResult
from ._whiteness import (
    correlation_matrix_function,
    input_correlation_test,
    ljung_box,
    portmanteau,
)

__all__ = [
    "CHECKS",
    "Criterion",
    "STRICT",
    "VERDICTS",
    "WHITENESS",
    "ValidationResult",
    "validate",
]


def _outside_limit(K: int, alpha: float) -> float:
    # largest fraction of K values outside a (1 - alpha) band that white noise reaches
    # with probability >= 1 - alpha: binomial (1 - alpha) quantile of Binom(K, alpha)
    return float(stats.binom.ppf(1 - alpha, K, alpha)) / K if K else 1.0


def validate(
    model: Any,
    flight: Flight | Sequence[Flight] | np.ndarray,
    max_lag: int = 20,
    alpha: float = 0.05,
    *,
    u: np.ndarray | None = None,
    require: Sequence[str] | None = None,
    strict: bool = False,
    model_df: int = 0,
    max_variance_ratio: float = 3.0,
) -> ValidationResult:
    r"""Check that a model's residuals on new flights are white and input-independent.

    .. math::

        |\hat\rho_{ij}(k)| \le z_{1-\alpha/2} / \sqrt{N}, \qquad k = 1, \dots, L

    for the residual correlation matrix function (paper: 95 % band, 1.96/sqrt(N)), and
    the same band for the residual–input correlations at lags 0..L.

    Parameters
    ----------
    model : VARX
        A fitted model.
    flight : Flight, list of Flight, or array_like of shape (N, m)
        Validation data, ideally not used for estimation. Several flights are pooled
        (correlations summed within flights, never across).
    max_lag : int, default=20
        L, the largest lag in samples.
    alpha : float, default=0.05
        Significance level of the band and of every test.
    u : array_like of shape (N, n), optional
        Inputs when ``flight`` is an array.
    require : sequence of str, optional
        The checks among :data:`CHECKS` that decide the verdict; the others give
        warnings. Default ``("variance",)``, or :data:`STRICT` with ``strict=True``.
    strict : bool, default=False
        Decide by the paper's whiteness criterion, ``require=("band", "input_band")``.
    model_df : int, default=0
        Degrees of freedom the model takes from the portmanteau and Ljung–Box tests; 0 for
        fresh validation data, ``m**2 * na`` (and ``na`` for Ljung–Box) on estimation data.
    max_variance_ratio : float, default=3
        Limit of the ``variance`` check.

    Returns
    -------
    ValidationResult
        Its :attr:`~ValidationResult.verdict` is ``"FAIL"`` when a required check
        fails, ``"PASS-WITH-WARNINGS"`` when every required check passes but another
        criterion fails, and ``"PASS"`` only when every criterion passes; so a verdict
        decided by the variance ratio is never a bare PASS while a whiteness test
        rejects. :meth:`~ValidationResult.verdict_lines` lists each criterion with
        PASS/FAIL and its value.

    Raises
    ------
    IdentificationError
        Bad parameters (``strict`` together with ``require`` among them), or flights
        too short for ``max_lag``.
    FlightDataError
        A flight that does not match what the model was fitted on
        (:meth:`VARX.check_flight`: channels, rate, units, raw vs normalised inputs).

    Notes
    -----
    Choice: ``band`` counts the values :math:`\hat\rho_{ij}(k)`, all i, j and
    k = 1..L (:math:`K = m^2 L` values; lag 0 is left out since :math:`\Sigma` need not
    be diagonal); ``input_band`` counts :math:`K = m n (L + 1)` values. About a fraction
    ``alpha`` of them fall outside for white residuals, so a check passes when the
    fraction does not exceed the binomial limit
    :math:`F^{-1}_{\mathrm{Bin}(K, \alpha)}(1 - \alpha) / K` (7.8 % for K = 180). The
    tests ``input_test`` and ``ljung_box`` use a Bonferroni level ``alpha / count``.

    Choice: the default verdict requires only ``variance`` (the flight is predicted about
    as well as the estimation data: ``variance_ratio <= 3``) and reports the whiteness
    checks as notes. With thousands of samples the band is narrow (0.03 at N = 4000), and
    a linear VARX of a nonlinear closed-loop aircraft is rarely white to that precision.
    Measured on ``scenarios.mambo(seed, quick=True)``, seeds 0 and 1, with the
    BIC-selected VARX(4, 2, 0): unseen healthy segments leave 18-41 % of the
    correlations outside the band but have variance ratios 0.98-1.13; 10 % rotor speed
    loss gives 4.8-5.0 and 20 % gives 20-22. Two real ArduPilot hovers (``good_2``,
    ``cut20mm_1``, model from ``good_1``) give 1.4 and 2.4. Pass
    ``require=("band", "input_band")`` for the paper's strict criterion.
    """
    if not hasattr(model, "A_"):
        model._check_fitted()
    L = check_lag(max_lag, "max_lag", owner="validate")
    alpha = check_alpha(alpha, owner="validate")
    if strict and require is not None:
        raise IdentificationError(
            "validate takes either strict=True (the paper's criterion, require="
            f"{list(STRICT)}) or 'require', not both; got require={list(require)}"
        )
    require = STRICT if strict else ("variance",) if require is None else tuple(require)
    unknown = sorted(set(require) - set(CHECKS))
    if unknown or not require:
        raise IdentificationError(
            f"parameter 'require' of validate must be a non-empty subset of "
            f"{sorted(CHECKS)}, got {list(require)}"
        )
    flights = list(flight) if isinstance(flight, list | tuple) else [flight]
    # a flight the model was not fitted for (channels, rate, units, raw vs normalised
    # inputs) is refused, as for every detector, instead of failing on nonsense residuals
    flights = [model.check_flight(f) if isinstance(f, Flight) else f for f in flights]
    es, us = [], []
    for f in flights:
        e = model.residuals(f, u if not isinstance(f, Flight) else None)
        if e.shape[0] <= L + 1:
            raise IdentificationError(
                f"validate: a flight gives only {e.shape[0]} residuals, too few for "
                f"max_lag = {L}; it needs at least {L + 2 + model.max_lag_} samples"
            )
        es.append(e)
        uu = f.u if isinstance(f, Flight) else (np.zeros((len(f), 0)) if u is None else u)
        us.append(np.asarray(uu, dtype=np.float64)[model.max_lag_ :])
    m, n = model.n_outputs_, model.n_inputs_
    N = sum(e.shape[0] for e in es)
    z = float(stats.norm.ppf(1 - alpha / 2))
    band = z / math.sqrt(N)

    acf = correlation_matrix_function(es, max_lag=L)
    K = m * m * L
    frac = float(np.mean(np.abs(acf[1:]) > band))
    limit = _outside_limit(K, alpha)

    has_u = n > 0 and all(x.shape[1] == n for x in us)
    if has_u:
        ccf = correlation_matrix_function(es, us, L)
        frac_u = float(np.mean(np.abs(ccf) > band))
        limit_u = _outside_limit(m * n * (L + 1), alpha)
        it = input_correlation_test(es, us, L, e_names=model.y_names_, u_names=model.u_names_)
        it["passed"] = it["p_value"] >= alpha / len(it)
    else:
        ccf = np.zeros((L + 1, m, 0))
        frac_u, limit_u = 0.0, 1.0
        it = pd.DataFrame(columns=["residual", "input", "statistic", "df", "p_value", "passed"])

    lb_df = int(model_df) // max(m * m, 1) if model_df else 0
    lb = ljung_box(es, L, model_df=lb_df, names=model.y_names_)
    lb["passed"] = lb["p_value"] >= alpha / m
    pm = portmanteau(es, L, model_df=int(model_df), alpha=alpha)
    # variance ratio = mean_t e' Sigma^-1 e / m, with the model's dof-corrected Sigma
    Sinv = np.linalg.inv(model.sigma_)
    E = np.concatenate(es)
    vratio = float(np.einsum("ti,ij,tj->", E, Sinv, E) / (N * m))
    max_vr = float(max_variance_ratio)
    if not max_vr > 0:
        raise IdentificationError(
            f"parameter 'max_variance_ratio' of validate must be > 0, got {max_variance_ratio!r}"
        )

    checks = {
        "band": frac <= limit,
        "input_band": frac_u <= limit_u,
        "input_test": bool(it["passed"].all()) if len(it) else True,
        "ljung_box": bool(lb["passed"].all()),
        "portmanteau": not pm.rejected,
        "variance": vratio <= max_vr,
    }
    text = {
        "band": (
            f"{100 * frac:.2f} % of the {K} residual auto/cross-correlations at lags 1..{L} "
            f"are outside +/-{band:.4f} (limit {100 * limit:.2f} %)"
        ),
        "input_band": (
            f"{100 * frac_u:.2f} % of the {m * n * (L + 1)} residual-input correlations at "
            f"lags 0..{L} are outside +/-{band:.4f} (limit {100 * limit_u:.2f} %)"
        ),
        "input_test": (
            "residuals correlate with inputs: "
            + ", ".join(
                f"{r.residual}~{r.input} (p = {r.p_value:.2g})"
                for r in it[~it["passed"].astype(bool)].itertuples()
            )
            if len(it)
            else ""
        ),
        "ljung_box": (
            "Ljung-Box rejects whiteness of "
            + ", ".join(
                f"{r.channel} (p = {r.p_value:.2g})"
                for r in lb[~lb["passed"].astype(bool)].itertuples()
            )
        ),
        "portmanteau": f"{pm.name} rejects whiteness (p = {pm.p_value:.3g})",
        "variance": (
            f"the residual variance is {vratio:.3g} x the model's Sigma (limit {max_vr:g}): "
            "the model predicts this flight much worse than its estimation data"
        ),
    }
    reasons = tuple(text[c] for c in CHECKS if c in require and not checks[c])
    notes = tuple(text[c] for c in CHECKS if c not in require and not checks[c])
    return ValidationResult(
        acf=acf,
        ccf_input=ccf,
        band=band,
        n_obs=int(N),
        max_lag=L,
        alpha=alpha,
        frac_outside=frac,
        outside_limit=limit,
        frac_outside_input=frac_u,
        outside_limit_input=limit_u,
        ljung_box=lb,
        portmanteau=pm,
        input_test=it,
        variance_ratio=vratio,
        max_variance_ratio=max_vr,
        checks=checks,
        require=require,
        passed=all(checks[c] for c in require),
        reasons=reasons,
        notes=notes,
        y_names=list(model.y_names_),
        u_names=list(model.u_names_),
    )
