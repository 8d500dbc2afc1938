"""The side-by-side table of a dataset: every detector as a row, the baseline marked,
accuracy, detection, false alarms and the recall of every true class, with the intervals
the report uses everywhere (:func:`detect.metrics.clustered_rate`: flights, not
overlapping windows, as the unit), the failed rotor named after a known onset, and one
sentence that says which detector is best and whether it is one of ours or the plain
baseline.

The same rows go into the report's summary section (HTML and PDF), the text summary
(:func:`comparison_lines`) and the JSON (``comparison``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from detect import registry
from detect.metrics import clustered_rate
from flightdata import FAULT, HEALTHY

from .caveats import ALPHA
from .summary import baseline_verdict, pct

__all__ = [
    "NAMING_WITHIN_S",
    "best_sentence",
    "comparison_frame",
    "comparison_lines",
    "comparison_note",
    "display_comparison",
    "named_flights",
    "naming_verdict",
    "rotor_naming",
    "true_classes",
]

#: The failed rotor is counted as named when the decision standing this many seconds
#: after the onset (the last window ending by then) names it.
NAMING_WITHIN_S = 1.0


def true_classes(ds: Any) -> list[str]:
    """The true classes of a dataset's test windows, healthy first, the rest sorted (the
    windows before a known onset are healthy even when no flight is labelled healthy)."""
    seen: set[str] = set()
    for r in ds.runs:
        if r.ok and len(r.timeline):
            seen |= {str(t) for t in r.timeline["truth"].dropna()}
    seen |= {str(f.label) for f in ds.flights if f.label is not None}
    return ([HEALTHY] if HEALTHY in seen else []) + sorted(seen - {HEALTHY})


def _known(tl: pd.DataFrame) -> pd.DataFrame:
    return tl.loc[tl["truth"].notna().to_numpy()]


def _detection_only(dec: np.ndarray, classes: Sequence[str]) -> bool:
    """A detector that decides only healthy / fault where the truth has fault classes."""
    return FAULT not in classes and set(dec) <= {HEALTHY, FAULT}


def class_recall(tl: pd.DataFrame, cls: str, classes: Sequence[str]) -> dict[str, Any]:
    """Recall of one true class over a timeline, with its clustered interval.

    Healthy: the share of healthy windows decided healthy. A fault class: the share of its
    windows given exactly its label; for a detector that only detects (decides ``"fault"``,
    never a class), the share decided faulty, flagged ``detection_only`` when there are
    several fault classes (with one, ``"fault"`` is that class).

    Returns
    -------
    dict
        ``rate``, ``lo``, ``hi`` (%), ``n`` windows, ``flights``, ``detection_only``.
    """
    tl = _known(tl)
    truth = tl["truth"].astype(str).to_numpy()
    dec = tl["decision"].astype(str).to_numpy()
    flight = tl["flight"].astype(str).to_numpy()
    sel = truth == cls
    generic = cls != HEALTHY and _detection_only(dec, classes)
    # with one fault class, "fault" is that class: the recall is exact, not flagged
    det_only = generic and len([c for c in classes if c != HEALTHY]) > 1
    if cls == HEALTHY:
        ok = dec == HEALTHY
    elif generic:
        ok = dec != HEALTHY
    else:
        ok = dec == cls
    if not sel.any():
        return {"rate": math.nan, "lo": math.nan, "hi": math.nan, "n": 0, "flights": 0,
                "detection_only": det_only}  # fmt: skip
    r = clustered_rate(ok[sel], flight[sel])
    return {"rate": r.rate, "lo": r.lo, "hi": r.hi, "n": r.n, "flights": r.n_flights,
            "detection_only": det_only}  # fmt: skip


def rotor_naming(ds: Any, run: Any, within_s: float = NAMING_WITHIN_S) -> tuple[int, int] | None:
    """Faulty test flights whose failed rotor the detector names within ``within_s`` after
    the onset: ``(k, n)``; None when no flight has a rotor label and a known onset, or the
    detector never names a rotor.

    Named means: the last window ending in ``(onset, onset + within_s]`` is decided
    ``rotor<k>`` with ``k`` the flight's (first) failed rotor.
    """
    named = named_flights(ds, run, within_s)
    return None if named is None else (sum(named.values()), len(named))


def named_flights(ds: Any, run: Any, within_s: float = NAMING_WITHIN_S) -> dict[str, bool] | None:
    """Per faulty test flight with a rotor label and a known onset, whether the detector
    names its rotor within ``within_s`` (see :func:`rotor_naming`)."""
    if not run.ok or not len(run.timeline):
        return None
    tl = run.timeline
    if not tl["decision"].astype(str).str.startswith("rotor").any():
        return None
    out: dict[str, bool] = {}
    for f in ds.flights:
        onset = f.meta.get("fault_onset_s")
        if onset is None or not str(f.label).startswith("rotor"):
            continue
        g = tl[tl["flight"] == f.name]
        if not len(g):
            continue
        post = g[(g["t_end"] > float(onset)) & (g["t_end"] <= float(onset) + within_s + 1e-9)]
        out[f.name] = bool(len(post)) and str(post["decision"].iloc[-1]) == str(f.label)
    return out or None


def naming_verdict(ds: Any, best: Any, base: Any) -> str:
    """The exact sign test (McNemar) over the logs that one of the two names and the other
    does not: whether ``best`` names the failed rotor in more logs than the baseline by
    more than chance."""
    a = named_flights(ds, best) or {}
    b = named_flights(ds, base) or {}
    wins = sum(v and not b.get(k, False) for k, v in a.items())
    losses = sum(v and not a.get(k, False) for k, v in b.items())
    if wins + losses == 0:
        return "the same logs named"
    p = stats.binomtest(wins, wins + losses, 0.5).pvalue
    how = f"exact sign test over logs: named by it only {wins}, by the baseline only {losses}"
    if p <= ALPHA and wins > losses:
        return f"clearly beaten ({how}, p = {p:.2g} <= {ALPHA:g})"
    return f"not distinguishable from the baseline on these logs ({how}, p = {p:.2g})"


def _kind(r: Any) -> str:
    return "baseline" if r.type == registry.BASELINE else registry.DETECTORS[r.type].kind


def comparison_frame(ds: Any) -> pd.DataFrame:
    """One row per detector run of a dataset: the numbers of the side-by-side table.

    Columns: ``detector, type, kind, baseline, status, windows``, ``accuracy``,
    ``detection``, ``false_alarm`` (each with ``_lo``/``_hi``), per true class ``c``
    ``recall[c]`` with ``recall[c]_lo``/``_hi`` and ``recall[c]_detection`` (True when
    the detector only detects, so the recall is its detection rate of the class), and
    ``rotor_named_k``/``rotor_named_n`` (see :func:`rotor_naming`; NaN when not counted).
    """
    classes = true_classes(ds)
    rows = []
    for r in ds.runs:
        m = r.metrics
        row: dict[str, Any] = {
            "detector": r.name,
            "type": r.type,
            "kind": _kind(r),
            "baseline": r.type == registry.BASELINE,
            "status": r.status,
            "windows": int(m.get("windows", 0)),
        }
        for key in ("accuracy", "detection", "false_alarm"):
            for end in ("", "_lo", "_hi"):
                row[f"{key}{end}"] = float(m.get(f"{key}{end}", math.nan))
        for c in classes:
            rec = class_recall(r.timeline, c, classes) if r.ok and len(r.timeline) else {}
            row[f"recall[{c}]"] = rec.get("rate", math.nan)
            row[f"recall[{c}]_lo"] = rec.get("lo", math.nan)
            row[f"recall[{c}]_hi"] = rec.get("hi", math.nan)
            row[f"recall[{c}]_detection"] = bool(rec.get("detection_only", False))
        named = rotor_naming(ds, r)
        row["rotor_named_k"] = math.nan if named is None else named[0]
        row["rotor_named_n"] = math.nan if named is None else named[1]
        rows.append(row)
    return pd.DataFrame(rows)


def _rate(row: Mapping[str, Any], key: str) -> str:
    return pct({key: row[key], f"{key}_lo": row[f"{key}_lo"], f"{key}_hi": row[f"{key}_hi"]}, key)


def display_comparison(ds: Any, frame: pd.DataFrame | None = None) -> pd.DataFrame:
    """The side-by-side table as the report shows it (formatted rates with intervals)."""
    frame = comparison_frame(ds) if frame is None else frame
    classes = true_classes(ds)
    naming = frame["rotor_named_n"].notna().any() if len(frame) else False
    rows = []
    for _, row in frame.iterrows():
        out: dict[str, Any] = {
            "detector": row["detector"] + (" (baseline)" if row["baseline"] else ""),
            "kind": row["kind"],
        }
        if row["status"] != "ok":
            out["accuracy %"] = row["status"]
            rows.append(out)
            continue
        out["windows"] = int(row["windows"])
        for key, shown in (("accuracy", "accuracy %"), ("detection", "detection %"),
                           ("false_alarm", "false alarms %")):  # fmt: skip
            out[shown] = _rate(row, key)
        for c in classes:
            cell = _rate(row, f"recall[{c}]")
            if row[f"recall[{c}]_detection"] and cell != "–":
                cell += " (det.)"
            out[f"recall {c} %"] = cell
        if naming:
            k, n = row["rotor_named_k"], row["rotor_named_n"]
            within = f"rotor named within {NAMING_WITHIN_S:g} s of the onset"
            out[within] = "–" if pd.isna(n) else f"{int(k)} of {int(n)}"
        rows.append(out)
    return pd.DataFrame(rows).astype(object).fillna("–")


def _score(row: Mapping[str, Any], key: str) -> float:
    v = row.get(key, math.nan)
    return -1.0 if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def best_sentence(ds: Any, frame: pd.DataFrame | None = None) -> str:
    """Which detector of a dataset is best, said plainly, and whether it is the baseline.

    The ranking is on the failed rotor named after the onset (share of flights) when the
    dataset counts it, then on accuracy (exact class; detection when no detector has an
    accuracy). A detector counts as best only when it scores strictly higher than the
    baseline: a tie goes to the baseline. A paired test then says whether the difference
    is more than chance: over flights on the accuracy (:func:`.summary.baseline_verdict`),
    or over logs on the rotor named (:func:`naming_verdict`).

    Returns
    -------
    str
        ``"Best: X (ours, ...); baseline ...: <verdict>."`` or ``"The best detector here
        is the plain baseline window_stats (...); none of ours scores higher."``
    """
    frame = comparison_frame(ds) if frame is None else frame
    ok = frame[frame["status"] == "ok"]
    if not len(ok):
        return f"No detector ran on {ds.name}."
    key = "accuracy" if ok["accuracy"].notna().any() else "detection"
    naming = ok["rotor_named_n"].notna().any()

    def rank(row: Mapping[str, Any]) -> tuple[float, float, bool]:
        share = row["rotor_named_k"] / row["rotor_named_n"] if naming else 0.0
        return (-1.0 if pd.isna(share) else float(share), _score(row, key), row["baseline"])

    rows = [row for _, row in ok.iterrows()]
    best = max(rows, key=rank)
    what = f"{key} {_score(best, key):.1f} %"
    if naming and pd.notna(best["rotor_named_n"]):
        what = (
            f"failed rotor named within {NAMING_WITHIN_S:g} s in {int(best['rotor_named_k'])} "
            f"of {int(best['rotor_named_n'])} logs, {what}"
        )
    if best["baseline"]:
        return (
            f"The best detector here is the plain baseline {best['detector']} ({what}); "
            "none of ours scores higher."
        )
    base = [row for row in rows if row["baseline"]]
    text = f"Best: {best['detector']} (ours, {what})"
    if base:
        b = base[0]
        runs = {r.name: r for r in ds.runs}
        pair = runs[best["detector"]], runs[b["detector"]]
        verdict = naming_verdict(ds, *pair) if naming else baseline_verdict(*pair)[0]
        if naming and pd.notna(b["rotor_named_n"]):
            b_what = f"{int(b['rotor_named_k'])} of {int(b['rotor_named_n'])} logs named, "
        elif naming:
            b_what = "names no rotor, "
        else:
            b_what = ""
        text += f"; baseline {b['detector']} {b_what}{key} {_score(b, key):.1f} %: {verdict}"
    return text + "."


def comparison_note(ds: Any, frame: pd.DataFrame | None = None) -> str:
    """The note under the side-by-side table: how to read it, then :func:`best_sentence`.

    The "rotor named" column is explained only when the table has it (a detector named
    a rotor on this dataset).
    """
    frame = comparison_frame(ds) if frame is None else frame
    naming = bool(len(frame)) and bool(frame["rotor_named_n"].notna().any())
    note = (
        "Rates in % of test windows with 95 % intervals that count flights as the unit. "
        "Recall of a class: the share of its windows given exactly its label (healthy: "
        "decided healthy); '(det.)' marks a detector that only detects, whose recall is "
        "the share of the class's windows decided faulty. "
    )
    if naming:
        note += (
            f"Rotor named: faulty logs whose failed rotor the decision standing "
            f"{NAMING_WITHIN_S:g} s after the onset names. "
        )
    return note + best_sentence(ds, frame)


def comparison_lines(ds: Any, frame: pd.DataFrame | None = None) -> list[str]:
    """The side-by-side table as plain text (intervals for the three headline rates;
    per-class recall as values, their intervals are in the HTML, PDF and JSON)."""
    frame = comparison_frame(ds) if frame is None else frame
    classes = true_classes(ds)
    naming = frame["rotor_named_n"].notna().any() if len(frame) else False
    width = max([len(str(d)) for d in frame["detector"]] + [8]) + 2
    head = f"    {'detector':<{width}s}{'accuracy %':<20s}{'detection %':<20s}"
    head += f"{'false alarms %':<20s}" + "".join(f"{c[:12]:>13s}" for c in classes)
    head += "  rotor named" if naming else ""
    lines = [
        f"  Side by side on {ds.name} (window rates in % with 95 % intervals over flights; "
        "recall of each true class; * = the baseline; (d) = a detector that only detects: "
        "its detection rate of the class):",
        head,
    ]
    for _, row in frame.iterrows():
        mark = "* " if row["baseline"] else "  "
        if row["status"] != "ok":
            lines.append(f"  {mark}{row['detector']:<{width}s}{row['status']}")
            continue
        line = f"  {mark}{row['detector']:<{width}s}"
        for key in ("accuracy", "detection", "false_alarm"):
            line += f"{_rate(row, key):<20s}"
        for c in classes:
            v = row[f"recall[{c}]"]
            tag = "(d)" if row[f"recall[{c}]_detection"] else ""
            cell = "–" if pd.isna(v) else f"{v:.1f}{tag}"
            line += f"{cell:>13s}"
        if naming:
            n = row["rotor_named_n"]
            line += "  " + ("–" if pd.isna(n) else f"{int(row['rotor_named_k'])} of {int(n)}")
        lines.append(line.rstrip())
    lines.append("  " + best_sentence(ds, frame))
    return lines
