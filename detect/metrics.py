"""Decision metrics as the TSNN paper defines them, with confidence intervals.

* false alarms: % of decisions on healthy windows that say fault;
* missed faults: % of decisions on faulty windows that say healthy;
* identification confusion matrix over the faulty windows (rows decisions, columns
  truth, in % of each true class);
* overall accuracy; detection delay after a known fault onset; decision time per window.

The rates of an assessment (:func:`timeline_metrics`) carry intervals that treat the
flight as the unit of replication (:func:`clustered_rate`), per-flight rates beside the
window rates, and two detectors are compared by a paired test over the same flights
(:func:`paired_comparison`). :func:`detection_metrics` keeps Wilson intervals on windows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from statsmodels.stats.proportion import proportion_confint

from flightdata import FAULT, HEALTHY, DetectionError, Flight, Summary

from ._clustered import ClusteredRate, PairedTest, clustered_rate, paired_flight_test
from ._validation import check_alpha

__all__ = [
    "ClusteredRate",
    "DetectionMetrics",
    "PairedTest",
    "clustered_rate",
    "confusion_matrix",
    "detection_delay",
    "detection_metrics",
    "evaluate",
    "paired_comparison",
    "paired_flight_test",
    "timeline_metrics",
    "window_correct",
    "wilson_interval",
]


def wilson_interval(count: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    r"""Wilson score interval of a proportion, in %.

    .. math::

        \frac{\hat p + \frac{z^2}{2n} \pm z \sqrt{\frac{\hat p (1 - \hat p)}{n}
        + \frac{z^2}{4 n^2}}}{1 + \frac{z^2}{n}}

    Parameters
    ----------
    count : int
        Successes (e.g. false alarms).
    n : int
        Trials (e.g. healthy windows); 0 gives ``(nan, nan)``.
    confidence : float, default=0.95
        Coverage of the interval, in (0, 1).

    Returns
    -------
    (float, float)
        Lower and upper bound in percent.

    Notes
    -----
    Computed by ``statsmodels.stats.proportion.proportion_confint(method="wilson")``;
    unlike the normal approximation it stays inside [0, 100] % and is informative at
    0 or n successes (E. B. Wilson, *J. Am. Stat. Assoc.* 22, 209-212, 1927).
    """
    if n == 0:
        return (math.nan, math.nan)
    lo, hi = proportion_confint(int(count), int(n), alpha=1.0 - confidence, method="wilson")
    return (100.0 * float(lo), 100.0 * float(hi))


def _is_fault(labels: np.ndarray) -> np.ndarray:
    return labels != HEALTHY


def _correct(decided: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """A decision is correct when it equals the truth, or is the generic ``"fault"`` of
    a detection-only test on a faulty window."""
    return (decided == truth) | ((decided == FAULT) & _is_fault(truth))


def confusion_matrix(
    decisions: Sequence[str], truth: Sequence[str], *, classes: Sequence[str] | None = None
) -> pd.DataFrame:
    """Identification confusion matrix over the faulty windows, in %.

    Parameters
    ----------
    decisions, truth : sequence of str
        Decided and true labels, one per window.
    classes : sequence of str, optional
        Fault classes for the rows and columns; default all fault labels seen, sorted.

    Returns
    -------
    pandas.DataFrame
        Rows: decided fault labels; columns: true fault labels; entry (r, c) is the
        percentage of windows of true class c that were decided as r. Windows decided
        ``"healthy"`` (missed faults) have no row, so a column sums to 100 minus that
        class's missed-fault rate.
    """
    d, t = np.asarray(decisions, dtype=object), np.asarray(truth, dtype=object)
    faulty = _is_fault(t)
    cols = sorted(set(t[faulty])) if classes is None else list(classes)
    rows = sorted(set(cols) | (set(d[faulty]) - {HEALTHY})) if classes is None else cols
    out = pd.DataFrame(
        0.0, index=pd.Index(rows, name="decision"), columns=pd.Index(cols, name="truth")
    )
    for c in cols:
        sel = t == c
        total = int(sel.sum())
        if total == 0:
            out[c] = math.nan
            continue
        for r in rows:
            out.loc[r, c] = 100.0 * int(np.sum(d[sel] == r)) / total
    return out


def detection_delay(timeline: pd.DataFrame, onset_s: float | None = None) -> float:
    """Seconds from the fault onset to the end of the first window decided faulty.

    Parameters
    ----------
    timeline : pandas.DataFrame
        Output of :func:`monitor` (columns ``t_end`` and ``decision``).
    onset_s : float, optional
        Fault onset on the flight's clock, in seconds; default
        ``timeline.attrs["fault_onset_s"]``.

    Returns
    -------
    float
        The delay in seconds (a decision needs its whole window, so the delay is at least
        the part of the first faulty window after the onset); NaN when no window ending
        at or after the onset is decided faulty.

    Raises
    ------
    DetectionError
        If no onset is known.
    """
    if onset_s is None:
        onset_s = timeline.attrs.get("fault_onset_s")
    if onset_s is None:
        raise DetectionError(
            "detection_delay needs the fault onset: pass onset_s (seconds) or a timeline "
            "from monitor() on a flight with meta['fault_onset_s']"
        )
    after = timeline[(timeline["t_end"] >= onset_s) & (timeline["decision"] != HEALTHY)]
    return math.nan if after.empty else float(after["t_end"].iloc[0] - onset_s)


@dataclass(frozen=True, eq=False)
class DetectionMetrics:
    """Decision metrics of one detector over a set of windows.

    Attributes
    ----------
    n_windows, n_healthy, n_faulty : int
        Windows counted (windows of unknown truth are left out).
    false_alarms, missed_faults, accuracy : float
        Rates in %.
    false_alarms_ci, missed_faults_ci, accuracy_ci : (float, float)
        Wilson intervals in %.
    missed_by_class : dict of str to float
        Missed-fault rate per true fault class, in %.
    confusion : pandas.DataFrame
        Identification confusion matrix (see :func:`confusion_matrix`).
    detection_delays_s : tuple of float
        Delay per faulty flight with a known onset (NaN when never detected).
    decision_time_s : float
        Mean wall time per decision, in seconds (NaN when not measured).
    confidence : float
        Coverage of the intervals.
    """

    n_windows: int
    n_healthy: int
    n_faulty: int
    false_alarms: float
    false_alarms_ci: tuple[float, float]
    missed_faults: float
    missed_faults_ci: tuple[float, float]
    accuracy: float
    accuracy_ci: tuple[float, float]
    missed_by_class: dict[str, float] = field(default_factory=dict)
    confusion: pd.DataFrame = field(default_factory=pd.DataFrame)
    detection_delays_s: tuple[float, ...] = ()
    decision_time_s: float = math.nan
    confidence: float = 0.95

    @property
    def detection_delay_s(self) -> float:
        """Mean delay over the detected faulty flights, in seconds (NaN if none)."""
        d = [x for x in self.detection_delays_s if not math.isnan(x)]
        return float(np.mean(d)) if d else math.nan

    def to_frame(self) -> pd.DataFrame:
        """One row per metric: ``metric``, ``value`` (% or s), ``ci_low``, ``ci_high``, ``n``."""
        rows = [
            ("false_alarms_%", self.false_alarms, *self.false_alarms_ci, self.n_healthy),
            ("missed_faults_%", self.missed_faults, *self.missed_faults_ci, self.n_faulty),
            ("accuracy_%", self.accuracy, *self.accuracy_ci, self.n_windows),
        ]
        rows += [
            (f"missed_{c}_%", v, math.nan, math.nan, math.nan)
            for c, v in sorted(self.missed_by_class.items())
        ]
        n_delay = sum(not math.isnan(x) for x in self.detection_delays_s)
        rows.append(("detection_delay_s", self.detection_delay_s, math.nan, math.nan, n_delay))
        rows.append(("decision_time_s", self.decision_time_s, math.nan, math.nan, self.n_windows))
        return pd.DataFrame(rows, columns=["metric", "value", "ci_low", "ci_high", "n"])

    def summary(self) -> Summary:
        """A plain-text table of the metrics (byte-identical for identical inputs)."""
        pct = f"{self.confidence:.0%}"

        def rate(value: float, ci: tuple[float, float], n: int, what: str) -> str:
            if n == 0:
                return f"n/a (no {what} windows)"
            return f"{value:7.2f} %  [{ci[0]:6.2f}, {ci[1]:6.2f}]"

        lines = [
            f"Detection metrics over {self.n_windows} windows "
            f"({self.n_healthy} healthy, {self.n_faulty} faulty); Wilson {pct} intervals",
            "  false alarms   "
            + rate(self.false_alarms, self.false_alarms_ci, self.n_healthy, "healthy"),
            "  missed faults  "
            + rate(self.missed_faults, self.missed_faults_ci, self.n_faulty, "faulty"),
            "  accuracy       " + rate(self.accuracy, self.accuracy_ci, self.n_windows, "known"),
        ]
        for c, v in sorted(self.missed_by_class.items()):
            lines.append(f"  missed {c:<12s}{v:7.2f} %")
        if self.detection_delays_s:
            lines.append(
                f"  detection delay {self.detection_delay_s:.3f} s (mean over "
                f"{sum(not math.isnan(x) for x in self.detection_delays_s)} of "
                f"{len(self.detection_delays_s)} faulty flights)"
            )
        if not math.isnan(self.decision_time_s):
            lines.append(f"  decision time  {1e3 * self.decision_time_s:.4f} ms per window")
        if not self.confusion.empty:
            lines.append("  identification (% of each true class; rows decisions):")
            lines.extend("    " + ln for ln in self.confusion.round(2).to_string().splitlines())
        return Summary("\n".join(lines), "Detection metrics")


def detection_metrics(
    decisions: Sequence[str],
    truth: Sequence[Any],
    *,
    seconds: Sequence[float] | None = None,
    delays_s: Sequence[float] = (),
    confidence: float = 0.95,
) -> DetectionMetrics:
    """Metrics of decided against true labels.

    Parameters
    ----------
    decisions : sequence of str
        Decided labels, one per window.
    truth : sequence of str or None
        True labels; windows whose truth is None are left out.
    seconds : sequence of float, optional
        Wall time per decision, in seconds.
    delays_s : sequence of float, default=()
        Detection delays of faulty flights (from :func:`detection_delay`).
    confidence : float, default=0.95
        Coverage of the Wilson intervals, in (0, 1).

    Returns
    -------
    DetectionMetrics

    Raises
    ------
    DetectionError
        If the two sequences differ in length, or no window has a known truth.

    Notes
    -----
    Choice: a generic ``"fault"`` decision (detection-only tests) counts as correct on
    any faulty window for the accuracy; a specific fault label must equal the truth.
    """
    confidence = check_alpha(confidence, "confidence", owner="detection_metrics")
    d = np.asarray(list(decisions), dtype=object)
    t = np.asarray(list(truth), dtype=object)
    if d.shape != t.shape:
        raise DetectionError(
            f"detection_metrics got {d.size} decisions but {t.size} truth labels; pass one "
            "truth label per decision"
        )
    known = np.array([x is not None for x in t], dtype=bool)
    if not known.any():
        raise DetectionError(
            "detection_metrics: no window has a known truth (every truth label is None); "
            "label the flights (Flight.label)"
        )
    sec = None if seconds is None else np.asarray(seconds, dtype=np.float64)[known]
    d, t = d[known], t[known]
    healthy = ~_is_fault(t)
    n_h, n_f = int(healthy.sum()), int((~healthy).sum())
    fa = int(np.sum(_is_fault(d[healthy])))
    miss = int(np.sum(~_is_fault(d[~healthy])))
    ok = int(np.sum(_correct(d, t)))
    pct = lambda k, n: 100.0 * k / n if n else math.nan  # noqa: E731
    missed_by = {
        c: pct(int(np.sum(d[t == c] == HEALTHY)), int(np.sum(t == c)))
        for c in sorted(set(t[~healthy]))
    }
    return DetectionMetrics(
        n_windows=int(t.size),
        n_healthy=n_h,
        n_faulty=n_f,
        false_alarms=pct(fa, n_h),
        false_alarms_ci=wilson_interval(fa, n_h, confidence),
        missed_faults=pct(miss, n_f),
        missed_faults_ci=wilson_interval(miss, n_f, confidence),
        accuracy=pct(ok, t.size),
        accuracy_ci=wilson_interval(ok, t.size, confidence),
        missed_by_class=missed_by,
        confusion=confusion_matrix(d, t) if n_f else pd.DataFrame(),
        detection_delays_s=tuple(float(x) for x in delays_s),
        decision_time_s=float(np.mean(sec)) if sec is not None and sec.size else math.nan,
        confidence=confidence,
    )


def evaluate(
    timelines: pd.DataFrame | Sequence[pd.DataFrame], *, confidence: float = 0.95
) -> DetectionMetrics:
    """Metrics over one or more :func:`monitor` timelines (e.g. one per test flight).

    Parameters
    ----------
    timelines : DataFrame or sequence of DataFrame
        Outputs of :func:`monitor`. Timelines whose ``attrs["fault_onset_s"]`` is set
        also give a detection delay.
    confidence : float, default=0.95
        Coverage of the Wilson intervals.

    Returns
    -------
    DetectionMetrics
    """
    if isinstance(timelines, pd.DataFrame):
        timelines = [timelines]
    timelines = list(timelines)
    if not timelines:
        raise DetectionError("evaluate got no timelines; pass monitor() outputs")
    delays = [detection_delay(tl) for tl in timelines if tl.attrs.get("fault_onset_s") is not None]
    allt = pd.concat(timelines, ignore_index=True)
    truth = [None if (isinstance(x, float) and math.isnan(x)) else x for x in allt["truth"]]
    return detection_metrics(
        allt["decision"].tolist(),
        truth,
        seconds=allt["seconds"].to_numpy(),
        delays_s=delays,
        confidence=confidence,
    )


def _known(timeline: pd.DataFrame) -> pd.DataFrame:
    """The windows of known truth."""
    truth = timeline["truth"].astype(object).where(timeline["truth"].notna(), None)
    return timeline.loc[truth.notna().to_numpy()]


def _mapped(truth: np.ndarray, dec: np.ndarray) -> tuple[np.ndarray, bool, list[str]]:
    """Decisions with a detection-only ``"fault"`` read as the fault class when there is
    only one; also whether the detector is detection-only, and the fault classes."""
    faults = sorted(set(truth) - {HEALTHY})
    # a detection-only detector decides "healthy" or "fault", never a fault class
    detection_only = bool(faults) and FAULT not in faults and set(dec) <= {HEALTHY, FAULT}
    mapped = dec.copy()
    if detection_only and len(faults) == 1:
        mapped = np.where(dec == FAULT, faults[0], dec)
    return mapped, detection_only, faults


def window_correct(timeline: pd.DataFrame, score: str = "accuracy") -> pd.DataFrame:
    """Per window of known truth, whether the decision was right, as the rates count it.

    Parameters
    ----------
    timeline : DataFrame
        Test windows with ``flight``, ``t_end``, ``decision`` and ``truth`` columns.
    score : {"accuracy", "detection"}, default="accuracy"
        ``"accuracy"``: the exact class (a detection-only ``"fault"`` is the fault class
        when there is only one); ``"detection"``: healthy vs any fault.

    Returns
    -------
    DataFrame
        Columns ``flight``, ``t_end`` and ``correct`` (bool), one row per known window.
    """
    tl = _known(timeline)
    truth = tl["truth"].astype(str).to_numpy()
    dec = tl["decision"].astype(str).to_numpy()
    if score == "detection":
        ok = (truth == HEALTHY) == (dec == HEALTHY)
    else:
        mapped, _, _ = _mapped(truth, dec)
        ok = mapped == truth
    return pd.DataFrame(
        {"flight": tl["flight"].to_numpy(), "t_end": tl["t_end"].to_numpy(), "correct": ok}
    )


def paired_comparison(
    timeline_a: pd.DataFrame,
    timeline_b: pd.DataFrame,
    *,
    score: str = "accuracy",
    alpha: float = 0.05,
) -> PairedTest:
    """Two detectors' assessment timelines compared over their common windows.

    Windows are matched by flight and window end; the rate difference (``a`` minus ``b``)
    is tested by :func:`paired_flight_test`, the flights as the unit.

    Parameters
    ----------
    timeline_a, timeline_b : DataFrame
        Test windows of the two detectors (``flight``, ``t_end``, ``decision``, ``truth``).
    score : {"accuracy", "detection"}, default="accuracy"
        Which correctness is compared (see :func:`window_correct`).
    alpha : float, default=0.05
        Level of the test.

    Returns
    -------
    PairedTest

    Raises
    ------
    DetectionError
        If the two timelines share no window.
    """
    a = window_correct(timeline_a, score)
    b = window_correct(timeline_b, score)
    both = a.merge(b, on=["flight", "t_end"], suffixes=("_a", "_b"))
    if both.empty:
        raise DetectionError(
            "paired_comparison: the two timelines share no window (flight, t_end); compare "
            "detectors run on the same flights and windows"
        )
    return paired_flight_test(
        both["correct_a"].to_numpy(), both["correct_b"].to_numpy(), both["flight"], alpha=alpha
    )


def timeline_metrics(
    timeline: pd.DataFrame, flights: Sequence[Flight], *, confidence: float = 0.95
) -> tuple[dict[str, Any], pd.DataFrame]:
    """Rates with flight-aware intervals from the test windows of an assessment, per class.

    Unlike :func:`detection_metrics` it also reports healthy-vs-fault detection,
    identification among detected windows, per-class recall, per-flight rates and
    per-flight delays, and its intervals treat the flight, not the window, as the unit
    (:func:`clustered_rate`: overlapping windows of one flight are not independent).

    Parameters
    ----------
    timeline : DataFrame
        Test windows with ``flight``, ``t_end``, ``decision`` and ``truth`` columns.
    flights : sequence of Flight
        The flights (for fault onsets and labels, by name).
    confidence : float, default=0.95
        Coverage of the intervals.

    Returns
    -------
    metrics : dict
        ``windows``; ``accuracy`` (exact class; a detection-only detector's ``"fault"``
        counts as the fault class when there is only one, else NaN); ``detection``
        (healthy vs any fault); ``false_alarm`` (share of healthy windows decided
        faulty); ``missed`` (share of faulty windows decided healthy);
        ``identification`` (share of detected faulty windows given the right fault
        label; NaN for detection-only detectors); each with ``*_lo``/``*_hi`` bounds of
        :func:`clustered_rate`, in percent, ``*_n`` windows, ``*_flights`` flights and
        ``*_n_eff`` effective windows. Per flight: ``flight_false_alarm`` (share of
        healthy flights with at least one false alarm) and ``flight_detected`` (share of
        faulty flights with a window after the onset decided faulty), with Wilson
        bounds over flights, ``*_k`` and ``*_n`` flights. ``delay_s`` (mean time from
        fault onset to the end of the first faulty-decided window, over detected faulty
        flights), ``flights_missed`` (faulty flights never detected), ``faulty_flights``
        and ``healthy_flights``.
    confusion : DataFrame
        Window counts, truth (rows) by decision (columns).
    """
    out: dict[str, Any] = {"windows": int(len(timeline))}
    if not len(timeline):
        return out, pd.DataFrame()
    tl = _known(timeline)
    truth = tl["truth"].astype(str).to_numpy()
    dec = tl["decision"].astype(str).to_numpy()
    flight = tl["flight"].astype(str).to_numpy()
    mapped, detection_only, faults = _mapped(truth, dec)

    def rate(ok: np.ndarray, sel: np.ndarray, key: str) -> None:
        r = clustered_rate(ok[sel], flight[sel], confidence=confidence)
        out[key], out[f"{key}_lo"], out[f"{key}_hi"] = r.rate, r.lo, r.hi
        out[f"{key}_n"], out[f"{key}_flights"], out[f"{key}_n_eff"] = r.n, r.n_flights, r.n_eff

    def blank(key: str, n: int) -> None:
        out[key] = out[f"{key}_lo"] = out[f"{key}_hi"] = math.nan
        out[f"{key}_n"] = n

    every = np.ones(len(truth), dtype=bool)
    if detection_only and len(faults) > 1:
        blank("accuracy", len(truth))
    else:
        rate(mapped == truth, every, "accuracy")
    is_h, dec_h = truth == HEALTHY, dec == HEALTHY
    rate(is_h == dec_h, every, "detection")
    rate(~dec_h, is_h, "false_alarm")
    rate(dec_h, ~is_h, "missed")
    detected = ~is_h & ~dec_h
    if detection_only or len(faults) < 2:
        blank("identification", int(detected.sum()))
    else:
        rate(dec == truth, detected, "identification")
    for c in faults:  # per-class identification: recall of the exact label
        sel = truth == c
        known = bool(sel.sum()) and not (detection_only and len(faults) > 1)
        out[f"recall[{c}]"] = 100.0 * np.sum(mapped[sel] == c) / sel.sum() if known else math.nan
    # per flight: detection delay of the faulty flights, any false alarm of the healthy ones
    by_name = {f.name: f for f in flights}
    delays, missed_flights, alarmed, healthy_flights = [], 0, 0, 0
    for name, g in tl.groupby("flight", sort=True):
        f = by_name.get(name)
        if f is None or f.label is None:
            continue
        if f.label == HEALTHY:
            healthy_flights += 1
            alarmed += int(np.any(g["decision"].astype(str) != HEALTHY))
            continue
        onset = float(f.meta.get("fault_onset_s", f.t[0]))
        hit = g[(g["t_end"] >= onset) & (g["decision"].astype(str) != HEALTHY)]
        if len(hit):
            delays.append(float(hit["t_end"].iloc[0]) - onset)
        else:
            missed_flights += 1
    n_faulty = len(delays) + missed_flights
    for key, k, n in (
        ("flight_false_alarm", alarmed, healthy_flights),
        ("flight_detected", len(delays), n_faulty),
    ):
        out[key] = 100.0 * k / n if n else math.nan
        out[f"{key}_lo"], out[f"{key}_hi"] = wilson_interval(k, n, confidence)
        out[f"{key}_k"], out[f"{key}_n"] = int(k), int(n)
    out["delay_s"] = float(np.mean(delays)) if delays else math.nan
    out["flights_missed"] = int(missed_flights)
    out["faulty_flights"] = int(n_faulty)
    out["healthy_flights"] = int(healthy_flights)
    labels = [HEALTHY, *faults]
    cols = labels + sorted(set(dec) - set(labels))
    conf = pd.crosstab(pd.Series(truth, name="truth"), pd.Series(dec, name="decision"))
    conf = conf.reindex(index=labels, columns=cols, fill_value=0).fillna(0).astype(int)
    return out, conf
