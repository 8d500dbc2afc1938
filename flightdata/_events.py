"""The event table of a flight: what the log says happened, one row per event.

Readers fill it from the log's own records (ArduPilot ``PARM`` changes, ``MSG``, ``EV``,
``ERR``, ``MODE``, ``ARM``; PX4 ``logging`` messages, parameter changes, ``vehicle_status``
and ``vehicle_land_detected`` changes); Crazyflie logs have none. It is ground truth for
people and for labelling (:mod:`flightdata._onset`), never an input of a detector: detectors
read ``t``, ``y`` and ``u`` only.

==========  =======  ============================================================
column      dtype    meaning
==========  =======  ============================================================
time        float64  seconds on the flight's clock (the same clock as ``Flight.t``)
kind        str      one of :data:`EVENT_KINDS` (below)
name        str      what changed or happened: parameter name, event or mode name...
text        str      a line a person reads (the message text for ``message``)
value       float64  the new value (parameter value, mode number, event id...), or NaN
previous    float64  the value before a change (``param``, ``mode``, ...), or NaN
==========  =======  ============================================================

==============  ==================================================================
kind            rows
==============  ==================================================================
``param``       a parameter set after the start-up dump: ``name`` the parameter,
                ``value`` the new and ``previous`` the old value
``message``     a text message (ArduPilot ``MSG``, PX4 ``logging``); ``name`` the
                severity where the log has one (PX4: ``"info"``, ``"warning"``...)
``event``       an ArduPilot ``EV``: ``name`` the LogEvent name (``"LAND_COMPLETE"``),
                ``value`` its id
``error``       an ArduPilot ``ERR``: ``name`` the subsystem (``"THRUST_LOSS_CHECK"``),
                ``value`` the error code
``mode``        a flight-mode change: ``name`` the mode, ``value`` its number
``arming``      ``name`` ``"armed"`` or ``"disarmed"``, ``value`` 1 or 0
``nav_state``   a PX4 navigation-state change: ``name`` the state, ``value`` its number
``landed``      a PX4 land-detector change: ``name`` ``"landed"`` or ``"in_air"``
==============  ==================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ._errors import FlightDataError

__all__ = [
    "EVENT_COLUMNS",
    "EVENT_KINDS",
    "NO_EVENTS",
    "EventTable",
    "as_events",
    "empty_events",
    "events_to_records",
]

#: Columns of ``Flight.events``, in order.
EVENT_COLUMNS = ("time", "kind", "name", "text", "value", "previous")

#: The kinds of event rows (column ``kind``).
EVENT_KINDS = ("arming", "error", "event", "landed", "message", "mode", "nav_state", "param")

_FLOAT = ("time", "value", "previous")
_STR = ("kind", "name", "text")


def empty_events() -> pd.DataFrame:
    """An event table with no rows and the columns of :data:`EVENT_COLUMNS`."""
    return as_events(None)


def as_events(table: Any, *, where: str = "") -> pd.DataFrame:
    """An event table from a DataFrame, a list of row mappings, or None (no events).

    Parameters
    ----------
    table : DataFrame, sequence of mapping, or None
        Rows with at least ``time`` and ``kind``; ``name`` and ``text`` default to ``""``,
        ``value`` and ``previous`` to NaN.
    where : str, optional
        Added to error messages (e.g. ``" in 'flight.bin'"``).

    Returns
    -------
    DataFrame
        Columns :data:`EVENT_COLUMNS` with their dtypes, rows sorted by time (stable:
        events at one time keep the log's order), index 0..k-1.

    Raises
    ------
    FlightDataError
        A missing ``time``/``kind`` column, an unknown kind (the message lists the kinds),
        or a time that is not a finite number.
    """
    if table is None:
        df = pd.DataFrame({c: pd.Series(dtype=object) for c in EVENT_COLUMNS})
    elif isinstance(table, pd.DataFrame):
        df = table.copy()
    elif isinstance(table, Sequence) and all(isinstance(r, Mapping) for r in table):
        df = pd.DataFrame(list(table), columns=None if table else list(EVENT_COLUMNS))
    else:
        raise FlightDataError(
            f"events{where} must be a DataFrame or a list of row dicts with columns "
            f"{list(EVENT_COLUMNS)}, got {type(table).__name__}"
        )
    missing = [c for c in ("time", "kind") if c not in df.columns]
    if missing:
        raise FlightDataError(
            f"events{where} have no column(s) {missing}; the columns are {list(EVENT_COLUMNS)}"
        )
    extra = sorted(set(map(str, df.columns)) - set(EVENT_COLUMNS))
    if extra:
        raise FlightDataError(
            f"events{where} have unknown column(s) {extra}; the columns are {list(EVENT_COLUMNS)}"
        )
    out = {}
    n = len(df)
    for c in _FLOAT:
        col = df[c] if c in df.columns else pd.Series(np.full(n, np.nan), index=df.index)
        try:
            out[c] = pd.to_numeric(col, errors="raise").astype(np.float64).to_numpy()
        except (TypeError, ValueError):
            raise FlightDataError(f"events{where}: column {c!r} must be numeric") from None
    for c in _STR:
        col = df[c] if c in df.columns else pd.Series([""] * n, index=df.index)
        out[c] = np.array(["" if v is None or v != v else str(v) for v in col], dtype=object)
    if not np.isfinite(out["time"]).all():
        i = int(np.flatnonzero(~np.isfinite(out["time"]))[0])
        raise FlightDataError(f"events{where}: row {i} has a non-finite time")
    bad = sorted(set(out["kind"]) - set(EVENT_KINDS))
    if bad:
        raise FlightDataError(
            f"events{where} have unknown kind(s) {bad}; kinds are {list(EVENT_KINDS)}"
        )
    order = np.argsort(out["time"], kind="stable")
    res = pd.DataFrame({c: out[c][order] for c in EVENT_COLUMNS})
    for c in _STR:
        res[c] = res[c].astype(object)
    return res


def events_to_records(events: pd.DataFrame) -> list[dict[str, Any]]:
    """JSON-ready rows (NaN becomes None), the form ``Flight.to_pandas().attrs`` stores."""
    rows = []
    for r in events.itertuples(index=False):
        row = {}
        for c, v in zip(EVENT_COLUMNS, r):
            if c in _FLOAT:
                v = float(v)
                row[c] = None if v != v else v
            else:
                row[c] = str(v)
        rows.append(row)
    return rows


class EventTable:
    """The event table, shared (not copied) by every flight cut from one log."""

    __slots__ = ("frame",)

    def __init__(self, frame: pd.DataFrame) -> None:
        self.frame = frame


#: The table of a flight without events.
NO_EVENTS = EventTable(empty_events())
