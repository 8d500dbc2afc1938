"""Detection delay per faulty test flight: the data of the report's delay table.

For every detector that ran and every faulty test flight with a known fault onset
(``meta["fault_onset_s"]``: the simulator's, or a dataset's ``onset`` rule), the outcome of
:func:`detect.flight_summary`: first alarm, alarms before the onset, delay after it, missed.
"""

from __future__ import annotations

import pandas as pd

from detect import FLIGHT_SUMMARY_COLUMNS, flight_summary
from flightdata import HEALTHY

from .results import DatasetResult

__all__ = ["DELAY_COLUMNS", "delay_table"]

#: Columns of :func:`delay_table`, in order.
DELAY_COLUMNS = ("detector", *FLIGHT_SUMMARY_COLUMNS)


def delay_table(ds: DatasetResult) -> pd.DataFrame:
    """One row per (detector, faulty test flight with a known onset).

    Parameters
    ----------
    ds : DatasetResult
        A dataset's flights and detector runs (runs that did not finish are left out).

    Returns
    -------
    DataFrame
        Columns :data:`DELAY_COLUMNS`: ``detector`` and those of :func:`detect.flight_summary`
        (seconds on each flight's clock); empty when no faulty flight has an onset.
    """
    onsets = {
        f.name: float(f.meta["fault_onset_s"])
        for f in ds.flights
        if f.label not in (None, HEALTHY) and f.meta.get("fault_onset_s") is not None
    }
    parts = []
    for r in ds.runs:
        if not r.ok or not len(r.timeline) or "flight" not in r.timeline.columns:
            continue
        tl = r.timeline[r.timeline["flight"].isin(list(onsets))]
        if len(tl):
            parts.append(flight_summary(tl, onsets).assign(detector=r.name))
    if not parts:
        return pd.DataFrame(columns=list(DELAY_COLUMNS))
    return pd.concat(parts, ignore_index=True)[list(DELAY_COLUMNS)]
