r"""Uncertainty of window rates when flights, not windows, are the unit of replication.

Windows of one flight overlap (a 10 s window every 1 s shares 9 s with the next) and share
the flight's aircraft, battery, wind and session, so its decisions are correlated; the
flights are the independent units. Two tools follow from that design:

* :func:`clustered_rate`: a rate over windows with a Wilson interval on the *effective*
  sample size ``n / deff``, the design effect estimated from the flights (Kish);
* :func:`paired_flight_test`: two detectors decided on the same windows, compared by an
  exact paired randomisation (sign-flip) test over flights.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.stats import norm

from flightdata import DetectionError

from ._validation import check_alpha

__all__ = [
    "ClusteredRate",
    "PairedTest",
    "clustered_rate",
    "paired_flight_test",
    "wilson_bounds",
]


def wilson_bounds(p: float, n: float, confidence: float = 0.95) -> tuple[float, float]:
    r"""Wilson score bounds of a proportion ``p`` observed on ``n`` (possibly fractional,
    effective) trials, in %.

    .. math::

        \frac{\hat p + \frac{z^2}{2n} \pm z \sqrt{\frac{\hat p (1 - \hat p)}{n}
        + \frac{z^2}{4 n^2}}}{1 + \frac{z^2}{n}}

    ``n = 0`` gives ``(nan, nan)``.
    """
    if not n > 0 or math.isnan(p):
        return (math.nan, math.nan)
    z = float(norm.ppf(0.5 + confidence / 2.0))
    z2n = z * z / n
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z * math.sqrt(max(p * (1.0 - p), 0.0) / n + z2n / (4.0 * n)) / (1.0 + z2n)
    return (100.0 * max(centre - half, 0.0), 100.0 * min(centre + half, 1.0))


@dataclass(frozen=True)
class ClusteredRate:
    """A rate over windows with its flight-aware interval.

    Attributes
    ----------
    rate, lo, hi : float
        The window rate and its interval bounds, in % (NaN when ``n == 0``).
    count, n : int
        Windows counted as successes, windows in all.
    n_flights : int
        Flights (clusters) the windows come from.
    deff : float
        Design effect: variance of the rate over flights relative to independent windows
        (at least 1).
    n_eff : float
        Effective sample size ``n / deff``, the ``n`` of the Wilson interval.
    confidence : float
        Coverage of the interval.
    """

    rate: float
    lo: float
    hi: float
    count: int
    n: int
    n_flights: int
    deff: float
    n_eff: float
    confidence: float = 0.95


def clustered_rate(
    successes: Sequence[bool] | np.ndarray,
    flights: Sequence[object] | np.ndarray,
    *,
    confidence: float = 0.95,
) -> ClusteredRate:
    r"""A window rate with a Wilson interval on the effective number of windows.

    The rate is the ratio :math:`\hat p = \sum_i y_i / \sum_i m_i` over flights
    :math:`i = 1..F` with :math:`y_i` successes among :math:`m_i` windows. Its variance over
    flights (the linearised ratio-estimator variance, Kish 1965, sec. 6.4) and the design
    effect against :math:`n = \sum m_i` independent windows are

    .. math::

        v = \frac{1}{n^2} \sum_{i=1}^{F} (y_i - \hat p\, m_i)^2, \qquad
        \mathrm{deff} = \max\!\left(1, \frac{v}{\hat p (1 - \hat p) / n}\right), \qquad
        n_\mathrm{eff} = n / \mathrm{deff},

    and the interval is Wilson's with :math:`n_\mathrm{eff}` trials (Korn & Graubard
    1998; Dean & Pagano 2015, who find it among the best for clustered proportions).

    Parameters
    ----------
    successes : sequence of bool
        One entry per window (e.g. "decided faulty" for the healthy windows).
    flights : sequence
        The flight of each window (any hashable label).
    confidence : float, default=0.95
        Coverage of the interval, in (0, 1).

    Returns
    -------
    ClusteredRate

    Notes
    -----
    With independent windows :math:`v \approx \hat p(1-\hat p)/n`, deff is about 1 and the
    interval is Wilson's on the windows; when every window of a flight gets the same
    decision (equal flight lengths) :math:`n_\mathrm{eff} = F` and the interval is
    Wilson's on the flights. So the interval is never narrower than the windows allow and
    never pretends that overlapping windows of one flight are separate experiments.

    Choice: a design effect rather than a flight (cluster) bootstrap (Field & Welsh 2007):
    with two or three flights per class, as in the real-log datasets, a bootstrap over
    flights has only a handful of distinct resamples and its percentile interval
    undercovers, while Wilson's interval stays inside [0, 100] % and is usable at 0 or n
    successes.

    Choice: when the design effect cannot be estimated (fewer than two flights, or a rate
    of 0 or 100 %, where every flight agrees), the worst case is taken: every window of a
    flight is assumed to agree, :math:`n_\mathrm{eff} = F`.

    Choice: the variance has no small-sample factor :math:`F/(F-1)`, so that perfectly
    correlated windows give exactly Wilson's interval on the flights.

    References
    ----------
    L. Kish, *Survey Sampling*, Wiley, 1965 (design effect; ratio means, ch. 6).
    E. L. Korn, B. I. Graubard, "Confidence intervals for proportions with small expected
    number of positive counts estimated from survey data", *Survey Methodology* 24(2),
    193-201, 1998.
    N. Dean, M. Pagano, "Evaluating confidence interval methods for binomial proportions
    in clustered surveys", *J. Survey Statistics and Methodology* 3(4), 484-503, 2015.
    C. A. Field, A. H. Welsh, "Bootstrapping clustered data", *J. R. Statist. Soc. B*
    69(3), 369-390, 2007.

    Examples
    --------
    >>> r = clustered_rate([1, 1, 1, 0, 0, 0], ["a", "a", "a", "b", "b", "b"])
    >>> r.n_eff, round(r.lo, 1), round(r.hi, 1)
    (2.0, 9.5, 90.5)
    """
    confidence = check_alpha(confidence, "confidence", owner="clustered_rate")
    s = np.asarray(successes, dtype=bool).ravel()
    g = np.asarray(flights, dtype=object).ravel()
    if s.shape != g.shape:
        raise DetectionError(
            f"clustered_rate got {s.size} window outcomes but {g.size} flight labels; "
            "pass one flight label per window"
        )
    n = int(s.size)
    if n == 0:
        return ClusteredRate(math.nan, math.nan, math.nan, 0, 0, 0, math.nan, 0.0, confidence)
    codes = pd.factorize(pd.Series(g, dtype=object), sort=True)[0]
    m = np.bincount(codes).astype(np.float64)
    y = np.bincount(codes, weights=s.astype(np.float64))
    F = int(m.size)
    k = int(s.sum())
    p = k / n
    if F < 2 or k in (0, n):
        deff = n / F
    else:
        # v = sum_i (y_i - p m_i)^2 / n^2 ; deff = v / (p (1 - p) / n)
        v = float(np.sum((y - p * m) ** 2)) / (n * n)
        deff = max(1.0, v / (p * (1.0 - p) / n))
    n_eff = n / deff
    lo, hi = wilson_bounds(p, n_eff, confidence)
    return ClusteredRate(100.0 * p, lo, hi, k, n, F, float(deff), float(n_eff), confidence)


@dataclass(frozen=True)
class PairedTest:
    """Two detectors on the same windows, compared over flights.

    Attributes
    ----------
    statistic : float
        Rate of ``a`` minus rate of ``b`` over the common windows, in percentage points.
    p_value : float
        Two-sided p-value of the sign-flip test (1.0 when no flight differs).
    alpha : float
        Level of the decision.
    n_flights : int
        Flights compared (every common flight, ties included).
    n_windows : int
        Common windows.
    a_better, b_better : int
        Flights where ``a`` (``b``) got more windows right.
    h0 : str
        The null hypothesis.
    decision : {"reject", "do not reject"}
        ``"reject"`` when ``p_value <= alpha``.
    """

    statistic: float
    p_value: float
    alpha: float
    n_flights: int
    n_windows: int
    a_better: int
    b_better: int
    h0: str = "both detectors are equally accurate on every flight (exchangeable outcomes)"
    decision: str = "do not reject"

    @property
    def significant(self) -> bool:
        """True when H0 is rejected at ``alpha``."""
        return self.decision == "reject"

    def summary(self) -> str:
        """One line: H0, difference, p-value, decision (deterministic)."""
        return (
            f"Exact paired sign-flip test over {self.n_flights} flights: difference "
            f"{self.statistic:+.1f} points on {self.n_windows} windows, a better on "
            f"{self.a_better}, b better on {self.b_better}; p = {self.p_value:.3g}, "
            f"alpha = {self.alpha:g}: {self.decision} H0 ({self.h0})"
        )


def paired_flight_test(
    a: Sequence[bool] | np.ndarray,
    b: Sequence[bool] | np.ndarray,
    flights: Sequence[object] | np.ndarray,
    *,
    alpha: float = 0.05,
) -> PairedTest:
    r"""Exact paired randomisation test of two detectors' rates over the same flights.

    Per flight :math:`i` with :math:`d_i = \sum_{w \in i} (a_w - b_w)` (windows ``a`` got
    right minus windows ``b`` got right), the statistic is the difference of the window
    rates :math:`T = \sum_i d_i / n`. Under H0 the two detectors' outcomes are
    exchangeable within each flight, so every sign pattern :math:`\pm d_i` is equally
    likely (Fisher 1935, sec. 21; Good 2005, ch. 3):

    .. math:: p = \Pr_{\epsilon \in \{-1, 1\}^F}\left(\Big|\sum_i \epsilon_i d_i\Big|
              \ge \Big|\sum_i d_i\Big|\right).

    Parameters
    ----------
    a, b : sequence of bool
        Per window, whether detector ``a`` (``b``) was right; the same windows in the same
        order.
    flights : sequence
        The flight of each window.
    alpha : float, default=0.05
        Level of the decision.

    Returns
    -------
    PairedTest

    Notes
    -----
    The flight is the unit: a flight counts once however many windows it has, which is
    what overlapping, correlated windows allow. With F flights the smallest two-sided
    p-value is :math:`2 / 2^F` (0.5 for two flights, 0.002 for ten), so few flights
    cannot show a difference however many windows they hold.

    Choice: a sign-flip test on the window-count differences rather than a sign test or
    McNemar's test on per-flight outcomes: it tests the very difference the headline
    reports and keeps the size of each flight's difference. The null distribution is
    exact for any number of flights: the distribution of :math:`\sum_i \epsilon_i d_i`
    is built by convolving the flights' two-point distributions (no sampling, no seed).

    References
    ----------
    R. A. Fisher, *The Design of Experiments*, Oliver & Boyd, 1935, sec. 21.
    P. Good, *Permutation, Parametric and Bootstrap Tests of Hypotheses*, 3rd ed.,
    Springer, 2005, ch. 3.

    Examples
    --------
    >>> t = paired_flight_test([1, 1, 1, 1], [0, 0, 1, 1], ["f1", "f1", "f2", "f2"])
    >>> t.n_flights, t.a_better, t.p_value
    (2, 1, 1.0)
    """
    alpha = check_alpha(alpha, "alpha", owner="paired_flight_test")
    a_ = np.asarray(a, dtype=bool).ravel()
    b_ = np.asarray(b, dtype=bool).ravel()
    g = np.asarray(flights, dtype=object).ravel()
    if not (a_.shape == b_.shape == g.shape):
        raise DetectionError(
            f"paired_flight_test got {a_.size} and {b_.size} window outcomes and {g.size} "
            "flight labels; pass both detectors' outcomes on the same windows"
        )
    n = int(a_.size)
    if n == 0:
        raise DetectionError("paired_flight_test got no windows; pass decided windows")
    codes = pd.factorize(pd.Series(g, dtype=object), sort=True)[0]
    d = np.bincount(codes, weights=a_.astype(np.float64) - b_.astype(np.float64))
    d = np.rint(d).astype(np.int64)
    p = _sign_flip_p(np.abs(d[d != 0]), abs(int(d.sum())))
    return PairedTest(
        statistic=100.0 * float(d.sum()) / n,
        p_value=p,
        alpha=alpha,
        n_flights=int(d.size),
        n_windows=n,
        a_better=int(np.sum(d > 0)),
        b_better=int(np.sum(d < 0)),
        decision="reject" if p <= alpha else "do not reject",
    )


def _sign_flip_p(d: np.ndarray, observed: int) -> float:
    """Two-sided p-value of ``observed`` under random signs of the integers ``d > 0``.

    The distribution of sum_i eps_i d_i on the grid -S..S (S = sum d), flight by flight:
    P_new[s] = (P[s - d_i] + P[s + d_i]) / 2.
    """
    if d.size == 0:
        return 1.0
    S = int(d.sum())
    P = np.zeros(2 * S + 1)
    P[S] = 1.0
    for di in d.tolist():
        new = np.zeros_like(P)
        new[di:] += 0.5 * P[: P.size - di]
        new[: P.size - di] += 0.5 * P[di:]
        P = new
    s = np.abs(np.arange(-S, S + 1))
    return float(min(1.0, P[s >= observed].sum()))
