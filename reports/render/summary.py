"""What a report says in numbers and words, also printed on the terminal: the headline
table of every (dataset, detector) and the plain-text verdict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from .paper import paper_figure

__all__ = ["display_headline", "headline_table", "pct", "summary_lines"]


def pct(m: Mapping[str, Any], key: str, ci: bool = True) -> str:
    """A rate in % with its 95 % interval, e.g. ``"91.7 [83.0, 96.1]"``; NaN as an en dash.

    Examples
    --------
    >>> pct({"accuracy": 91.66, "accuracy_lo": 83.0, "accuracy_hi": 96.1}, "accuracy")
    '91.7 [83.0, 96.1]'
    """
    v = m.get(key, math.nan)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if not ci:
        return f"{v:.1f}"
    lo, hi = m.get(f"{key}_lo", math.nan), m.get(f"{key}_hi", math.nan)
    return f"{v:.1f} [{lo:.1f}, {hi:.1f}]"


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
        delay_s, flights_missed, paper`` (rates in %), plus ``ms_per_window`` when not
        ``reproducible``.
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
                    "identification %": pct(m, "identification"),
                    "delay s": "–" if math.isnan(delay) else f"{delay:.2f}",
                    "ms/window": f"{1000.0 * r.seconds_per_window:.3g}",
                    "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                }
            )
    return pd.DataFrame(rows)


def summary_lines(assessment: Any) -> list[str]:
    """The verdict, one statement per line; reproducible (no times, no paths)."""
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
        elif mdl.status == "skipped":
            lines.append(f"  No healthy model: {mdl.reason}.")
        else:
            lines.append(f"  Healthy model not available: {mdl.reason}.")
        ok = [r for r in ds.runs if r.ok]
        for r in ok:
            m = r.metrics
            key = "accuracy" if not math.isnan(m.get("accuracy", math.nan)) else "detection"
            lines.append(
                f"  {r.name}: {key} {pct(m, key)} %, false alarms {pct(m, 'false_alarm')} %, "
                f"missed {pct(m, 'missed')} % over {m.get('windows', 0)} windows."
            )
        if ok:

            def score(r: Any) -> float:
                v = r.metrics.get("accuracy", math.nan)
                return r.metrics.get("detection", math.nan) if math.isnan(v) else v

            best = max(ok, key=lambda r: (np.nan_to_num(score(r), nan=-1.0), r.name))
            base = [r for r in ok if r.type == "window_stats"]
            verdict = f"  Best: {best.name} ({score(best):.1f} %)"
            if base and base[0] is not best:
                b = base[0]
                lo = best.metrics.get("accuracy_lo", best.metrics.get("detection_lo"))
                beats = lo is not None and not math.isnan(lo) and lo > score(b)
                verdict += (
                    f"; baseline {b.name} {score(b):.1f} %: "
                    + ("clearly beaten" if beats else "not clearly beaten")
                    + " (lower 95 % bound vs baseline)"
                )
            lines.append(verdict + ".")
        bad = [r for r in ds.runs if not r.ok]
        for r in bad:
            lines.append(f"  {r.name}: {r.status}: {r.reason}")
    return lines
