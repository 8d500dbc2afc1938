"""The result of :func:`~sysid.validate`: every criterion, and the one wording of a verdict.

:class:`ValidationResult` holds the correlations, the tests and the outcome of every check;
:meth:`~ValidationResult.criteria` gives each :class:`Criterion` with its value and limit,
and :meth:`~ValidationResult.verdict_lines` the wording the command line, the figures and
the reports share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from flightdata import Summary

from ._whiteness import WhitenessTest

__all__ = ["CHECKS", "Criterion", "STRICT", "VERDICTS", "WHITENESS", "ValidationResult"]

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
