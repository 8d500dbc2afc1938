"""What the numbers of an assessment do not show, each caveat computed from the data.

:func:`caveats` checks every dataset for:

* ``sessions``: classes flown in different sessions (the ``session`` key of a log group,
  or ``Flight.meta["session"]``, else the UTC date of ``Flight.meta["session_utc"]``,
  the first GPS fix of a DataFlash log), or sessions unknown for user logs;
* ``chance``: a detector whose score is not above chance (the majority class);
* ``ablation``: the signal-CCF network (``tsnn_signal``) not distinguishable from the
  residual TSNN by the paired test over the same flights;
* ``order_edge``: a selected model order on an edge of the searched grid
  (``OrderSelection.on_edge``);
* ``few_flights``: false-alarm rates resting on fewer than ``report.min_healthy_flights``
  healthy test flights.

The caveats appear in the report's Caveats section, in ``Assessment.summary()`` and so in
the CLI's printed summary.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import pandas as pd

from detect.metrics import paired_comparison
from flightdata import HEALTHY, DetectionError

from .document import Section

__all__ = ["ALPHA", "Caveat", "caveats", "caveats_section", "chance_rate", "score_key"]

#: Level of the paired tests behind "clearly beaten" and the ablation caveat.
ALPHA = 0.05

#: Healthy test flights below which a false-alarm rate gets a caveat (default of
#: ``report.min_healthy_flights``).
MIN_HEALTHY_FLIGHTS = 3


@dataclass(frozen=True)
class Caveat:
    """One caveat: its kind, the dataset (and detector) it concerns, and the sentence."""

    kind: str
    dataset: str
    text: str
    detector: str = ""

    def __str__(self) -> str:
        return f"{self.dataset}: {self.text}"


def score_key(m: Mapping[str, Any]) -> str:
    """``"accuracy"``, or ``"detection"`` for a detector whose accuracy is undefined."""
    return "accuracy" if not math.isnan(m.get("accuracy", math.nan)) else "detection"


def chance_rate(timeline: pd.DataFrame, score: str = "accuracy") -> tuple[float, str]:
    """The score of always deciding the majority class of the test windows, in %.

    Parameters
    ----------
    timeline : DataFrame
        Test windows (``truth`` column).
    score : {"accuracy", "detection"}
        ``"detection"`` counts healthy against any fault.

    Returns
    -------
    rate : float
        The majority share of the windows of known truth, in % (at least 100 / k for k
        classes); NaN without such windows.
    label : str
        The majority class (``"fault"`` for detection).

    Notes
    -----
    Choice: chance is the majority-class rate (the score of a constant decision), not
    1/k, because the test windows are rarely balanced and a constant decision already
    scores the majority share.
    """
    truth = timeline["truth"].dropna().astype(str)
    if score == "detection":
        truth = truth.where(truth == HEALTHY, "fault")
    if truth.empty:
        return math.nan, ""
    counts = truth.value_counts().sort_index()
    label = str(counts.idxmax())
    return 100.0 * float(counts.max()) / float(counts.sum()), label


def _session_of(meta: dict) -> Any:
    """The config's ``session``, else the UTC date of the log's first GPS fix."""
    if meta.get("session") is not None:
        return meta["session"]
    utc = meta.get("session_utc")
    return str(utc)[:10] if utc else None


def _sessions(ds: Any) -> list[Caveat]:
    known = [(_session_of(f.meta), f.label) for f in ds.flights]
    if all(s is None for s, _ in known):
        if ds.spec.source != "logs":
            return []
        return [
            Caveat(
                "sessions",
                ds.name,
                "the sessions of the flights are not known (no 'session' key per log group "
                "and no GPS time in the logs); "
                "if the classes were flown on different days, a detector can learn the day "
                "(battery, wind, vibration) instead of the fault",
            )
        ]
    by_session: dict[str, set[str]] = {}
    for s, label in known:
        by_session.setdefault(str(s), set()).add(str(label))
    seen = {str(label) for _, label in known}
    classes = [c for c in ds.classes if c in seen] + sorted(seen - set(ds.classes))
    if len(classes) < 2:
        return []
    alone = [(s, label) for s, label in known if by_session[str(s)] == {str(label)}]
    if not alone:
        return []
    parts = []
    for c in classes:
        sess = pd.Series([str(s) for s, label in known if str(label) == c]).value_counts()
        parts.append(f"{c} from " + ", ".join(f"{k} ({v})" for k, v in sorted(sess.items())))
    n_alone = len(alone)
    return [
        Caveat(
            "sessions",
            ds.name,
            f"classes come from different sessions: {'; '.join(parts)}; {n_alone} of "
            f"{len(known)} flights were flown in a session with no flight of another "
            "class, so a detector can learn the session (day, battery, wind, vibration) "
            "instead of the fault",
        )
    ]


def _chance(ds: Any) -> list[Caveat]:
    """At or below chance: the upper bound of the score is at most the chance rate; not
    distinguishable from chance: the lower bound is (one caveat for all such runs)."""
    out, unclear, level = [], [], ""
    for r in ds.runs:
        if not r.ok or not len(r.timeline):
            continue
        key = score_key(r.metrics)
        m = r.metrics
        v, lo, hi = (m.get(k, math.nan) for k in (key, f"{key}_lo", f"{key}_hi"))
        chance, label = chance_rate(r.timeline, key)
        if any(math.isnan(x) for x in (v, lo, hi, chance)):
            continue
        shown = f"{key} {v:.1f} [{lo:.1f}, {hi:.1f}] %"
        against = f"{chance:.1f} % for always deciding '{label}'"
        if hi <= chance:
            text = f"{r.name} scores at or below chance: {shown} against {against}"
            out.append(Caveat("chance", ds.name, text, r.name))
        elif lo <= chance:
            unclear.append(f"{r.name} {shown}")
            level = against
    if unclear:
        text = (
            "not distinguishable from chance (the interval reaches down to "
            f"{level}): {'; '.join(unclear)}"
        )
        out.append(Caveat("chance", ds.name, text))
    return out


def _ablation(ds: Any, alpha: float) -> list[Caveat]:
    full = [r for r in ds.runs if r.type == "tsnn" and r.ok]
    abl = [r for r in ds.runs if r.type == "tsnn_signal" and r.ok]
    if not full or not abl:
        return []
    a, b = full[0], abl[0]
    key = score_key(a.metrics)
    try:
        t = paired_comparison(a.timeline, b.timeline, score=key, alpha=alpha)
    except DetectionError:  # decided on other windows: nothing to pair
        return []
    if t.significant and t.statistic > 0:
        return []
    va, vb = a.metrics.get(key, math.nan), b.metrics.get(key, math.nan)
    facts = (
        f"{a.name} {va:.1f} % against {b.name} {vb:.1f} % on the same {t.n_flights} "
        f"flights (paired sign-flip test, p = {t.p_value:.2g})"
    )
    if t.significant:
        text = f"the signal-CCF network beats the residual TSNN: {facts}"
    else:
        text = f"the residuals add nothing measurable here: {facts}"
    return [Caveat("ablation", ds.name, text, a.name)]


def _order_edge(ds: Any) -> list[Caveat]:
    """The selection's own edge notes (``OrderSelection.edge_notes``, sysid's wording);
    for a selection without them, the upper end of the grid of each searched order."""
    mdl = ds.model
    sel = getattr(mdl, "order_selection", None) if mdl.ok else None
    if sel is None or not len(sel):
        return []
    if hasattr(sel, "edge_notes"):
        notes = list(sel.edge_notes())
    else:
        table = sel.table.reset_index()
        notes = []
        for name, chosen in zip(("na", "nb", "nk"), mdl.order):
            grid = sorted({int(x) for x in table[name]}) if name in table.columns else []
            if len(grid) > 1 and chosen == grid[-1]:
                notes.append(
                    f"the chosen {name} = {chosen} is on the upper edge of the order grid "
                    f"({grid[0]}..{grid[-1]}); the best order may lie outside, widen the grid"
                )
    return [Caveat("order_edge", ds.name, note) for note in notes]


def _few_flights(ds: Any, minimum: int) -> list[Caveat]:
    counts = sorted({int(r.metrics.get("healthy_flights", 0)) for r in ds.runs if r.ok})
    if not counts or counts[0] >= minimum:
        return []
    n = counts[0]
    windows = max(int(r.metrics.get("false_alarm_n", 0)) for r in ds.runs if r.ok)
    return [
        Caveat(
            "few_flights",
            ds.name,
            f"the false-alarm rates rest on {n} healthy test flight(s) ({windows} windows), "
            f"fewer than {minimum}: one flight's conditions dominate them and their "
            "intervals are wide",
        )
    ]


def caveats(
    assessment: Any, *, min_healthy_flights: int | None = None, alpha: float = ALPHA
) -> list[Caveat]:
    """Every caveat of an assessment, dataset by dataset, in a fixed order.

    Parameters
    ----------
    assessment : Assessment
        The results.
    min_healthy_flights : int, optional
        Healthy test flights below which false-alarm rates get a caveat; default the
        configuration's ``report.min_healthy_flights`` (3).
    alpha : float, default=ALPHA
        Level of the ablation's paired test.

    Returns
    -------
    list of Caveat
        Kinds in the order sessions, chance, ablation, order_edge, few_flights.
    """
    if min_healthy_flights is None:
        min_healthy_flights = getattr(
            assessment.config, "min_healthy_flights", MIN_HEALTHY_FLIGHTS
        )
    out: list[Caveat] = []
    for ds in assessment.datasets:
        out += _sessions(ds)
        out += _chance(ds)
        out += _ablation(ds, alpha)
        out += _order_edge(ds)
        out += _few_flights(ds, min_healthy_flights)
    return out


def caveats_section(assessment: Any, tables: dict[str, pd.DataFrame]) -> Section:
    """The caveats, one sentence each, and their table (``tables["caveats"]``)."""
    s = Section("caveats", "Caveats")
    found = caveats(assessment)
    tables["caveats"] = pd.DataFrame(
        [{"dataset": c.dataset, "kind": c.kind, "caveat": c.text} for c in found],
        columns=["dataset", "kind", "caveat"],
    )
    if not found:
        s.text(
            "None found: sessions, chance level, ablation, model-order grid and the "
            "number of healthy test flights were checked."
        )
        return s
    s.text(
        "Computed from the data: what the numbers above do not show. Intervals count "
        "flights, not windows, as the unit; comparisons are paired sign-flip tests over "
        f"the same flights at level {ALPHA:g}."
    )
    for c in found:
        s.text(str(c) + ".")
    return s
