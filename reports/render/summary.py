"""What a report says in numbers and words, also printed on the terminal: the headline
table of every (dataset, detector) and the plain-text verdict.

Rates carry flight-aware intervals (:func:`detect.metrics.clustered_rate`); the best
detector is said to beat the baseline only when the paired test over the same flights
(:func:`detect.metrics.paired_comparison`) rejects equal accuracy at :data:`ALPHA`; the
caveats computed from the data (:mod:`.caveats`) close the verdict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from detect.metrics import PairedTest, paired_comparison
from flightdata import DetectionError

from .caveats import ALPHA, caveats, score_key
from .paper import paper_figure

__all__ = [
    "ALPHA",
    "baseline_verdict",
    "display_headline",
    "flights_rate",
    "headline_table",
    "pct",
    "score_key",
    "summary_lines",
]

#: What a rate counts, for "n/a (no ... windows)" when there were none.
_OF = {
    "false_alarm": "healthy",
    "missed": "faulty",
    "identification": "detected faulty",
    "accuracy": "labelled",
    "detection": "labelled",
}


def pct(m: Mapping[str, Any], key: str, ci: bool = True) -> str:
    """A rate in % with its 95 % interval, e.g. ``"91.7 [83.0, 96.1]"``; a rate over no
    windows as ``"n/a (no healthy windows)"``, any other NaN as an en dash.

    Examples
    --------
    >>> pct({"accuracy": 91.66, "accuracy_lo": 83.0, "accuracy_hi": 96.1}, "accuracy")
    '91.7 [83.0, 96.1]'
    >>> pct({"false_alarm": float("nan"), "false_alarm_n": 0}, "false_alarm")
    'n/a (no healthy windows)'
    """
    v = m.get(key, math.nan)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        if m.get(f"{key}_n") == 0 and key in _OF:
            return f"n/a (no {_OF[key]} windows)"
        return "–"
    if not ci:
        return f"{v:.1f}"
    lo, hi = m.get(f"{key}_lo", math.nan), m.get(f"{key}_hi", math.nan)
    return f"{v:.1f} [{lo:.1f}, {hi:.1f}]"


def flights_rate(m: Mapping[str, Any], key: str) -> str:
    """A per-flight rate as "k of n", e.g. ``"1 of 2"``; no flights as an en dash.

    Examples
    --------
    >>> flights_rate({"flight_detected_k": 7, "flight_detected_n": 8}, "flight_detected")
    '7 of 8'
    """
    n = m.get(f"{key}_n", 0)
    return f"{m.get(f'{key}_k', 0)} of {n}" if n else "–"


def baseline_verdict(
    best: Any, base: Any, *, alpha: float = ALPHA
) -> tuple[str, PairedTest | None]:
    """Whether ``best`` beats the baseline run, by the paired test over the same flights.

    Parameters
    ----------
    best, base : DetectorRun
        The best detector and the baseline, decided on the same test windows.
    alpha : float, default=ALPHA
        Level of the test.

    Returns
    -------
    text : str
        ``"clearly beaten (...)"`` when the test rejects equal scores at ``alpha`` and
        ``best`` scores higher; otherwise ``"not distinguishable from the baseline on
        these N flights (...)"``; ``"not compared (...)"`` when the two share no window.
    test : PairedTest or None
    """
    key = score_key(best.metrics)
    try:
        t = paired_comparison(best.timeline, base.timeline, score=key, alpha=alpha)
    except DetectionError as exc:  # decided on other windows: no paired comparison
        return f"not compared ({exc})", None
    how = (
        f"paired sign-flip test over flights: better on {t.a_better}, worse on "
        f"{t.b_better}, p = {t.p_value:.2g}"
    )
    if t.significant and t.statistic > 0:
        return f"clearly beaten ({how} <= {alpha:g})", t
    return f"not distinguishable from the baseline on these {t.n_flights} flights ({how})", t


def headline_table(results: Sequence[Any], *, reproducible: bool = True) -> pd.DataFrame:
    """One row per (dataset, detector): the numbers of the summary table.

    Parameters
    ----------
    results : sequence of DatasetResult
        The per-dataset results of an assessment.
    reproducible : bool, default=True
        Leave out wall-time columns (decision time), which differ between runs.

    Returns
    -------
    DataFrame
        Columns ``dataset, detector, type, status, windows, accuracy, accuracy_lo,
        accuracy_hi, detection, false_alarm(_lo/_hi), missed(_lo/_hi), identification,
        flight_false_alarm(_lo/_hi), flight_detected(_lo/_hi), healthy_flights,
        faulty_flights, delay_s, flights_missed, paper`` (rates in %; window-rate
        intervals count flights as the unit, see :func:`detect.metrics.clustered_rate`),
        plus ``ms_per_window`` when not ``reproducible``.
    """
    rows = []
    for ds in results:
        for r in ds.runs:
            m = r.metrics
            row: dict[str, Any] = {
                "dataset": ds.name,
                "detector": r.name,
                "type": r.type,
                "status": r.status,
                "windows": int(m.get("windows", 0)),
            }
            for key in ("accuracy", "detection", "false_alarm", "missed", "identification"):
                row[key] = float(m.get(key, math.nan))
                row[f"{key}_lo"] = float(m.get(f"{key}_lo", math.nan))
                row[f"{key}_hi"] = float(m.get(f"{key}_hi", math.nan))
            for key in ("flight_false_alarm", "flight_detected"):
                for end in ("", "_lo", "_hi"):
                    row[f"{key}{end}"] = float(m.get(f"{key}{end}", math.nan))
            row["healthy_flights"] = int(m.get("healthy_flights", 0))
            row["faulty_flights"] = int(m.get("faulty_flights", 0))
            row["delay_s"] = float(m.get("delay_s", math.nan))
            row["flights_missed"] = int(m.get("flights_missed", 0))
            if not reproducible:
                row["ms_per_window"] = 1000.0 * r.seconds_per_window
            row["paper"] = paper_figure(ds.spec.scenario, r.type, r.name).get("text", "")
            rows.append(row)
    return pd.DataFrame(rows)


def display_headline(results: Sequence[Any]) -> pd.DataFrame:
    """The headline table as the report shows it: formatted rates, a status for runs that
    did not finish."""
    rows = []
    for ds in results:
        for r in ds.runs:
            m = r.metrics
            if r.status != "ok":
                rows.append(
                    {
                        "dataset": ds.name,
                        "detector": r.name,
                        "windows": "–",
                        "accuracy %": r.status,
                        "false alarms %": "–",
                        "missed %": "–",
                        "healthy flights with a false alarm": "–",
                        "faulty flights detected": "–",
                        "identification %": "–",
                        "delay s": "–",
                        "ms/window": "–",
                        "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                    }
                )
                continue
            acc = "accuracy" if not math.isnan(m.get("accuracy", math.nan)) else "detection"
            delay = m.get("delay_s", math.nan)
            rows.append(
                {
                    "dataset": ds.name,
                    "detector": r.name,
                    "windows": int(m.get("windows", 0)),
                    "accuracy %": pct(m, acc) + (" (det.)" if acc == "detection" else ""),
                    "false alarms %": pct(m, "false_alarm"),
                    "missed %": pct(m, "missed"),
                    "healthy flights with a false alarm": flights_rate(m, "flight_false_alarm"),
                    "faulty flights detected": flights_rate(m, "flight_detected"),
                    "identification %": pct(m, "identification"),
                    "delay s": "–" if math.isnan(delay) else f"{delay:.2f}",
                    "ms/window": f"{1000.0 * r.seconds_per_window:.3g}",
                    "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                }
            )
    return pd.DataFrame(rows)


def summary_lines(
    assessment: Any, *, with_caveats: bool = True, with_tables: bool = True
) -> list[str]:
    """The verdict, one statement per line; reproducible (no times, no paths).

    Parameters
    ----------
    assessment : Assessment
        The results.
    with_caveats : bool, default=True
        End with the caveats computed from the data (:func:`.caveats.caveats`); the
        report's summary section leaves them to its own Caveats section.
    with_tables : bool, default=True
        Include each dataset's side-by-side table as text
        (:func:`.comparison.comparison_lines`); without it only its closing sentence
        (the report's summary section shows the table itself).
    """
    lines = [f"{assessment.config.title} (seed {assessment.config.seed})"]
    for ds in assessment.datasets:
        n_f = len(ds.flights)
        lines.append(
            f"Dataset {ds.name}: {n_f} flight(s), classes {', '.join(ds.classes)}, "
            f"{len(ds.folds)} fold(s)."
        )
        mdl = ds.model
        if mdl.ok:
            na, nb, nk = mdl.order
            lines.append(f"  Healthy model VARX({na}, {nb}, {nk}), RSS/SSS {mdl.rss_sss:.3g} %.")
            if mdl.validation is not None:  # the wording of fdi validate and the figure
                lines.append(f"  {mdl.validation.verdict_line()} (on {mdl.validation_flight}).")
        elif mdl.status == "skipped":
            lines.append(f"  No healthy model: {mdl.reason}.")
        else:
            lines.append(f"  Healthy model not available: {mdl.reason}.")
        ok = [r for r in ds.runs if r.ok]
        for r in ok:
            m = r.metrics
            key = score_key(m)
            lines.append(
                f"  {r.name}: {key} {pct(m, key)} %, false alarms {pct(m, 'false_alarm')} %, "
                f"missed {pct(m, 'missed')} % over {m.get('windows', 0)} windows of "
                f"{m.get(f'{key}_flights', 0)} flights; healthy flights with a false alarm "
                f"{flights_rate(m, 'flight_false_alarm')}, faulty flights detected "
                f"{flights_rate(m, 'flight_detected')}."
            )
        if ok:  # the side-by-side table (text) ends with the best-detector sentence
            from .comparison import best_sentence, comparison_lines

            lines.extend(comparison_lines(ds) if with_tables else ["  " + best_sentence(ds)])
        bad = [r for r in ds.runs if not r.ok]
        for r in bad:
            lines.append(f"  {r.name}: {r.status}: {r.reason}")
    if with_caveats:
        found = caveats(assessment)
        if found:
            lines.append("Caveats:")
            lines.extend(f"  - {c}" for c in found)
    return lines
