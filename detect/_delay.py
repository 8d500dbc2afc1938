"""Per-flight monitoring outcome: first alarm, alarms before the onset, delay, missed.

One row per flight of a :func:`~detect.monitor` timeline (or of several, concatenated with
a ``flight`` column, as the assessment keeps them). Times are seconds on the flight's clock
(the clock of ``Flight.t`` and of the log's events), and an *alarm* is a window decided
faulty, dated by the end of its window (``t_end``: a decision needs its whole window).

=======================  =====================================================================
column                   meaning
=======================  =====================================================================
``flight``               the flight's name
``onset_s``              fault onset (NaN when unknown: a healthy flight, no onset rule)
``windows``              windows decided
``alarms``               windows decided faulty
``first_alarm_s``        ``t_end`` of the first window decided faulty (NaN: none)
``alarms_before_onset``  windows decided faulty that end before the onset (false alarms of a
                         faulty flight; <NA> when the onset is unknown)
``delay_s``              first alarm at or after the onset minus the onset (NaN: none, or
                         onset unknown); the same as :func:`detect.metrics.detection_delay`
``missed``               True when no window ending at or after the onset is decided faulty
                         (<NA> when the onset is unknown)
=======================  =====================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from flightdata import HEALTHY, DetectionError

__all__ = ["FLIGHT_SUMMARY_COLUMNS", "flight_outcome", "flight_summary"]

#: Columns of :func:`flight_summary`, in order.
FLIGHT_SUMMARY_COLUMNS = (
    "flight",
    "onset_s",
    "windows",
    "alarms",
    "first_alarm_s",
    "alarms_before_onset",
    "delay_s",
    "missed",
)


def flight_outcome(
    t_end: Any, decision: Any, onset_s: float | None, *, healthy: str = HEALTHY
) -> dict[str, Any]:
    """The outcome of one flight's windows (the columns of the module table but ``flight``).

    Parameters
    ----------
    t_end : array-like of float
        End of each window, s (flight clock), in time order.
    decision : array-like of str
        Decided label of each window.
    onset_s : float or None
        Fault onset, s; None or NaN when unknown.
    healthy : str, default="healthy"
        The label that is not an alarm.

    Returns
    -------
    dict
        JSON-ready: floats (NaN where undefined), ints, and None for the onset-dependent
        counts when the onset is unknown.
    """
    t = np.asarray(t_end, dtype=np.float64)
    alarm = np.asarray(decision, dtype=object).astype(str) != healthy
    if t.shape != alarm.shape:
        raise DetectionError(
            f"flight_outcome got {t.size} window ends but {alarm.size} decisions; pass one "
            "decision per window"
        )
    first = float(t[alarm][0]) if alarm.any() else math.nan
    known = onset_s is not None and math.isfinite(float(onset_s))
    out: dict[str, Any] = {
        "onset_s": float(onset_s) if known else math.nan,
        "windows": int(t.size),
        "alarms": int(alarm.sum()),
        "first_alarm_s": first,
        "alarms_before_onset": None,
        "delay_s": math.nan,
        "missed": None,
    }
    if known:
        onset = float(onset_s)
        after = alarm & (t >= onset)
        out["alarms_before_onset"] = int(np.sum(alarm & (t < onset)))
        out["delay_s"] = float(t[after][0] - onset) if after.any() else math.nan
        out["missed"] = not bool(after.any())
    return out


def flight_summary(
    timeline: pd.DataFrame,
    onset_s: float | Mapping[str, float | None] | None = None,
    *,
    healthy: str = HEALTHY,
) -> pd.DataFrame:
    """One row per flight: first alarm, alarms before the onset, delay, missed.

    Parameters
    ----------
    timeline : DataFrame
        A :func:`~detect.monitor` timeline (its ``attrs["flight"]`` names the flight), or
        several concatenated with a ``flight`` column; columns ``t_end`` and ``decision``.
    onset_s : float or mapping of str to float, optional
        The fault onset, s on the flight's clock; for several flights ``{name: onset}``
        (a flight missing from it, or None, has no onset). Default:
        ``timeline.attrs["fault_onset_s"]`` for a single timeline.
    healthy : str, default="healthy"
        The label that is not an alarm.

    Returns
    -------
    DataFrame
        Columns :data:`FLIGHT_SUMMARY_COLUMNS` (the module table), flights in order of
        first appearance; ``alarms_before_onset`` is ``Int64`` and ``missed`` ``boolean``
        (<NA> when the onset is unknown).

    Raises
    ------
    DetectionError
        If the timeline has no ``t_end`` / ``decision`` column.

    Examples
    --------
    >>> import pandas as pd
    >>> tl = pd.DataFrame({"t_end": [1.0, 2.0, 3.0, 4.0],
    ...                    "decision": ["fault", "healthy", "healthy", "fault"]})
    >>> row = flight_summary(tl, onset_s=2.5).iloc[0]
    >>> int(row.alarms_before_onset), float(row.delay_s), bool(row.missed)
    (1, 1.5, False)
    """
    missing = [c for c in ("t_end", "decision") if c not in timeline.columns]
    if missing:
        raise DetectionError(
            f"flight_summary needs a monitor() timeline; its columns {list(timeline.columns)} "
            f"lack {missing}"
        )
    if "flight" in timeline.columns:
        groups = [(str(k), g) for k, g in timeline.groupby("flight", sort=False)]
    else:
        groups = [(str(timeline.attrs.get("flight", "flight")), timeline)]
    if onset_s is None and "flight" not in timeline.columns:
        onset_s = timeline.attrs.get("fault_onset_s")
    rows = []
    for name, g in groups:
        onset = onset_s.get(name) if isinstance(onset_s, Mapping) else onset_s
        g = g.sort_values("t_end", kind="stable")
        rows.append({"flight": name, **flight_outcome(g["t_end"], g["decision"], onset)})
    df = pd.DataFrame(rows, columns=list(FLIGHT_SUMMARY_COLUMNS))
    df["alarms_before_onset"] = df["alarms_before_onset"].astype("Int64")
    df["missed"] = df["missed"].astype("boolean")
    return df
