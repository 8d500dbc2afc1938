"""Validation of a healthy VARX model on flights not used for estimation.

The paper's criterion (Dutta et al., Method A): the residual auto- and cross-correlation
matrix functions stay inside the 95 % band :math:`\\pm z_{1-\\alpha/2}/\\sqrt{N}` and the
residuals are uncorrelated with the inputs. :func:`validate` computes those, the
Ljung–Box test per residual, a multivariate portmanteau test and Ljung's residual–input
test, and returns a three-level verdict (PASS, PASS-WITH-WARNINGS, FAIL) that lists every
criterion with its value (:meth:`ValidationResult.verdict_lines`, the one wording used by
the command line, the figures and the reports).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from flightdata import Flight, IdentificationError, Summary

from ._validation import check_alpha, check_lag
from ._whiteness import (
    WhitenessTest,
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

#: The checks a verdict can require.
CHECKS = ("band", "input_band", "input_test", "ljung_box", "portmanteau", "variance")
#: The checks of residual whiteness and input independence (all but ``variance``).
WHITENESS = ("band", "input_band", "input_test", "ljung_box", "portmanteau")
#: The paper's criterion, ``validate(..., strict=True)``.
STRICT = ("band", "input_band")
#: The three verdicts, best first.
VERDICTS = ("PASS", "PASS-WITH-WARNINGS", "FAIL")

# display order and names of the criteria
_ORDER = ("variance", "band", "input_band", "portmanteau", "ljung_box", "input_test")
_LABELS = {
    "variance": "variance ratio",
    "band": "band",
    "input_band": "input band",
    "portmanteau": "portmanteau",
    "ljung_box": "Ljung-Box",
    "input_test": "residual-input",
}


@dataclass(frozen=True)
class Criterion:
    """One criterion of a validation verdict, as :meth:`ValidationResult.criteria` lists it.

    Attributes
    ----------
    name : str
        The check, one of :data:`CHECKS`.
    label : str
        Its name in verdicts (``"variance ratio"``, ``"band"``, ``"input band"``,
        ``"portmanteau"``, ``"Ljung-Box"``, ``"residual-input"``).
    value : float
        The variance ratio, the fraction of correlations outside the band, or the
        (smallest) p-value.
    limit : float
        The largest value that passes (variance, bands) or the smallest p-value that
        passes (tests, Bonferroni-adjusted where there are several).
    passed : bool
        The outcome (True when not applicable).
    required : bool
        Whether it decides the verdict.
    applicable : bool
        False for the input criteria of a model without inputs.
    short : str
        The criterion and its value in a few words, as in the verdict line.
    detail : str
        The value with its context, as in the criterion lines.
    """

    name: str
    label: str
    value: float
    limit: float
    passed: bool
    required: bool
    applicable: bool
    short: str
    detail: str


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """Whiteness and input-correlation checks of a model on validation flights.

    Attributes
    ----------
    acf : ndarray of shape (L + 1, m, m)
        Residual auto/cross-correlation matrix function, ``acf[k, i, j]`` correlates
        ``e_i[t]`` with ``e_j[t-k]``.
    ccf_input : ndarray of shape (L + 1, m, n)
        Residual–input cross-correlations, ``e_i[t]`` with ``u_j[t-k]``.
    band : float
        Half-width of the band, :math:`z_{1-\\alpha/2} / \\sqrt{N}`.
    n_obs : int
        N, the number of residuals (all flights).
    max_lag, alpha : int, float
        L and the significance level.
    frac_outside, frac_outside_input : float
        Fractions of correlation values outside the band (see :func:`validate`).
    outside_limit, outside_limit_input : float
        The largest fractions a white residual passes with.
    ljung_box : DataFrame
        Ljung–Box per residual channel.
    portmanteau : WhitenessTest
        Multivariate portmanteau test.
    input_test : DataFrame
        Ljung's residual–input test per pair, with Bonferroni-adjusted decision.
    variance_ratio : float
        :math:`\\frac{1}{N m} \\sum_t e[t]^T \\Sigma^{-1} e[t]` with the model's
        ``sigma_``: about 1 when the flight is as predictable as the estimation data.
    max_variance_ratio : float
        The largest ``variance_ratio`` the ``variance`` check passes.
    checks : dict of str to bool
        Outcome of every check in :data:`CHECKS` (True = passed).
    require : tuple of str
        The checks that decide the verdict.
    passed : bool
        Whether every required check passed (the verdict is not ``"FAIL"``); see
        :attr:`verdict` for the three-level verdict.
    reasons : tuple of str
        Why each required check failed (empty when ``passed``).
    notes : tuple of str
        Checks that failed but were not required (the verdict's warnings).
    y_names, u_names : list of str
        Channel names.
    """

    acf: np.ndarray
    ccf_input: np.ndarray
    band: float
    n_obs: int
    max_lag: int
    alpha: float
    frac_outside: float
    outside_limit: float
    frac_outside_input: float
    outside_limit_input: float
    ljung_box: pd.DataFrame
    portmanteau: WhitenessTest
    input_test: pd.DataFrame
    variance_ratio: float
    max_variance_ratio: float
    checks: dict[str, bool]
    require: tuple[str, ...]
    passed: bool
    reasons: tuple[str, ...]
    notes: tuple[str, ...] = ()
    y_names: list[str] = field(default_factory=list)
    u_names: list[str] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        """``"PASS"``, ``"PASS-WITH-WARNINGS"`` or ``"FAIL"`` (see :func:`validate`)."""
        if not self.passed:
            return "FAIL"
        if any(not c.passed for c in self.criteria()):
            return "PASS-WITH-WARNINGS"
        return "PASS"

    @property
    def decision(self) -> str:
        """The verdict in lower case: ``"pass"``, ``"pass-with-warnings"`` or ``"fail"``."""
        return self.verdict.lower()

    @property
    def warnings(self) -> tuple[str, ...]:
        """The checks that failed but do not decide the verdict."""
        return tuple(c.name for c in self.criteria() if not c.passed and not c.required)

    def criteria(self) -> list[Criterion]:
        """Every criterion with its value, limit and outcome, in verdict order."""
        L, m = self.max_lag, self.acf.shape[1]
        n = self.ccf_input.shape[2]
        out = []
        for name in _ORDER:
            ok, applicable = bool(self.checks[name]), True
            if name == "variance":
                value, limit = self.variance_ratio, self.max_variance_ratio
                rel = "<=" if ok else ">"
                short = f"variance ratio {value:.3g} {rel} {limit:g}"
                detail = f"{value:.3f} x the model's Sigma (limit {limit:g})"
            elif name in ("band", "input_band"):
                inp = name == "input_band"
                value = self.frac_outside_input if inp else self.frac_outside
                limit = self.outside_limit_input if inp else self.outside_limit
                applicable = n > 0 or not inp
                K = m * n * (L + 1) if inp else m * m * L
                what = "residual-input " if inp else "residual auto/cross-"
                lags = f"0..{L}" if inp else f"1..{L}"
                short = f"{_LABELS[name]} {100 * value:.1f} % of lags outside"
                short += f" (limit {100 * limit:.1f} %)"
                detail = (
                    f"{100 * value:.2f} % of the {K} {what}correlations at lags {lags} "
                    f"outside +/-{self.band:.4f} (limit {100 * limit:.2f} %)"
                )
            elif name == "portmanteau":
                pm = self.portmanteau
                value, limit = pm.p_value, self.alpha
                short = f"portmanteau p = {value:.2g}"
                detail = (
                    f"p = {value:.3g} ({pm.name}, Q = {pm.statistic:.2f}, df = {pm.df}; "
                    f"limit p >= {limit:g})"
                )
            elif name == "ljung_box":
                i = int(self.ljung_box["p_value"].to_numpy().argmin())
                row = self.ljung_box.iloc[i]
                value, limit = float(row["p_value"]), self._bonferroni(len(self.ljung_box))
                short = f"Ljung-Box p = {value:.2g} ({row['channel']})"
                detail = (
                    f"smallest p = {value:.3g} ({row['channel']}; limit p >= {limit:.3g}, "
                    f"Bonferroni over {len(self.ljung_box)} channels)"
                )
            else:
                it = self.input_test
                applicable = len(it) > 0
                limit = self._bonferroni(len(it))
                if applicable:
                    row = it.iloc[int(it["p_value"].to_numpy().argmin())]
                    value = float(row["p_value"])
                    pair = f"{row['residual']} vs {row['input']}"
                    short = f"residual-input p = {value:.2g} ({pair})"
                    detail = (
                        f"smallest p = {value:.3g} ({pair}; limit p >= {limit:.3g}, "
                        f"Bonferroni over {len(it)} pairs)"
                    )
                else:
                    value = math.nan
            if not applicable:
                ok, short, detail = True, "", "n/a: the model has no inputs"
            out.append(
                Criterion(
                    name=name,
                    label=_LABELS[name],
                    value=float(value) if applicable else math.nan,
                    limit=float(limit),
                    passed=ok,
                    required=name in self.require,
                    applicable=applicable,
                    short=short,
                    detail=detail,
                )
            )
        return out

    def verdict_line(self) -> str:
        """The verdict in one line, naming the deciding criteria and every failure.

        ``"Validation: PASS-WITH-WARNINGS: variance ratio 1.41 <= 3 passes; whiteness
        failures: band 17.8 % of lags outside (limit 7.8 %), ..."``.
        """
        crit = self.criteria()
        req = [c for c in crit if c.required]
        failed = [c for c in crit if not c.passed]
        v = self.verdict
        if v == "PASS":
            return (
                f"Validation: PASS: every criterion passes (decided by "
                f"{', '.join(c.short for c in req)})"
            )
        others = [c for c in failed if not c.required]
        kind = "whiteness failures" if all(c.name in WHITENESS for c in others) else "failures"
        tail = ", ".join(c.short for c in others)
        if v == "FAIL":
            head = f"Validation: FAIL: {', '.join(c.short for c in failed if c.required)}"
            return head + (f"; also {kind}: {tail}" if others else "")
        verb = "passes" if len(req) == 1 else "pass"
        passes = ", ".join(c.short for c in req)
        return f"Validation: PASS-WITH-WARNINGS: {passes} {verb}; {kind}: {tail}"

    def verdict_title(self) -> str:
        """A short verdict for figure titles: ``"PASS-WITH-WARNINGS (variance ratio 1.41
        <= 3; fails band, input band, portmanteau, Ljung-Box, residual-input)"``."""
        crit = self.criteria()
        req = "; ".join(c.short for c in crit if c.required and c.passed)
        bad_req = "; ".join(c.short for c in crit if c.required and not c.passed)
        others = [c.label for c in crit if not c.passed and not c.required]
        v = self.verdict
        if v == "PASS":
            return f"PASS (all {sum(c.applicable for c in crit)} criteria)"
        lead = bad_req if v == "FAIL" else req
        fails = f"; {'also ' if v == 'FAIL' else ''}fails {', '.join(others)}" if others else ""
        return f"{v} ({lead}{fails})"

    def verdict_lines(self) -> list[str]:
        """The verdict line, the setting, and one line per criterion (PASS/FAIL, value).

        The one wording of a validation verdict: ``fdi validate``, the correlation
        figure's title (:meth:`verdict_title`) and the assessment report use it.
        """
        lines = [
            self.verdict_line(),
            f"  N = {self.n_obs} residuals, lags 1..{self.max_lag}, alpha = {self.alpha:g}, "
            f"band = +/-{self.band:.4f}; verdict decided by: "
            + ", ".join(_LABELS[c] for c in _ORDER if c in self.require),
        ]
        for c in self.criteria():
            mark = "n/a " if not c.applicable else ("PASS" if c.passed else "FAIL")
            role = "  [decides the verdict]" if c.required else ""
            lines.append(f"  {mark}  {c.label:<15} {c.detail}{role}")
        return lines

    @property
    def lags(self) -> np.ndarray:
        """Lags 0..L in samples."""
        return np.arange(self.max_lag + 1)

    def to_frame(self) -> pd.DataFrame:
        """One row per check: statistic, threshold, p-value, passed, decides the verdict."""
        lb_p = float(self.ljung_box["p_value"].min())
        it_p = float(self.input_test["p_value"].min()) if len(self.input_test) else math.nan
        rows = [
            ("band", self.frac_outside, self.outside_limit, math.nan),
            ("input_band", self.frac_outside_input, self.outside_limit_input, math.nan),
            ("input_test", it_p, self._bonferroni(len(self.input_test)), it_p),
            ("ljung_box", lb_p, self._bonferroni(len(self.ljung_box)), lb_p),
            (
                "portmanteau",
                self.portmanteau.statistic,
                self.portmanteau.threshold,
                self.portmanteau.p_value,
            ),
            ("variance", self.variance_ratio, self.max_variance_ratio, math.nan),
        ]
        return pd.DataFrame(
            {
                "check": [r[0] for r in rows],
                "statistic": [r[1] for r in rows],
                "threshold": [r[2] for r in rows],
                "p_value": [r[3] for r in rows],
                "passed": [self.checks[r[0]] for r in rows],
                "required": [r[0] in self.require for r in rows],
            }
        )

    def _bonferroni(self, k: int) -> float:
        return self.alpha / max(k, 1)

    def summary(self) -> Summary:
        """The verdict lines, Ljung-Box per channel, reasons and notes. Deterministic text."""
        lines = self.verdict_lines()
        for r in self.ljung_box.itertuples(index=False):
            lines.append(
                f"  Ljung-Box {r.channel}: Q = {r.statistic:.3f} (df = {r.df}), "
                f"p = {r.p_value:.4g}"
            )
        lines += [f"  reason: {r}" for r in self.reasons]
        # the notes of the tests whose criterion line shows only the worst case
        failed = [c for c in CHECKS if c not in self.require and not self.checks[c]]
        lines += [
            f"  note: {r}" for c, r in zip(failed, self.notes) if c in ("input_test", "ljung_box")
        ]
        return Summary("\n".join(lines), "Model validation")

    def __str__(self) -> str:
        return str.__str__(self.summary())

    def __repr__(self) -> str:
        ch = ", ".join(f"{k}={'pass' if v else 'fail'}" for k, v in self.checks.items())
        return (
            f"<ValidationResult {self.verdict}: N={self.n_obs} residuals, lags "
            f"1..{self.max_lag}, alpha={self.alpha:g}; {ch}>"
        )

    def plot(self, which: str = "residual", ax: Any = None) -> Any:
        """The correlation matrix function with the band
        (:func:`reports.figures.plot_correlation_matrix`); returns the ``m x m`` (or
        ``m x n`` for ``which="input"``) array of matplotlib Axes."""
        from ._plots import plot_correlation_matrix

        fig = plot_correlation_matrix(self, ax, which=which)
        if ax is not None:
            return ax
        m = self.acf.shape[1]
        return np.asarray(fig.axes, dtype=object).reshape(m, -1)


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
