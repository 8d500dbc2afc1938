"""A :class:`~flightdata.Flight` as a pandas DataFrame and back, names, units and meta kept.

:func:`to_pandas` writes column ``t`` then the channels, and everything else (names, units,
label, rate, meta, events) in ``DataFrame.attrs``, which :func:`from_pandas` reads back;
the CSV and Parquet writers (:mod:`flightdata.logs._tabular`) store those attrs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from ._errors import FlightDataError
from ._events import events_to_records
from ._flight_checks import fmt_list

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = ["flight_attrs", "from_pandas", "to_pandas"]


def to_pandas(flight: Flight) -> pd.DataFrame:
    """``flight`` as a DataFrame (see :meth:`Flight.to_pandas`)."""
    if "t" in flight.y_names or "t" in flight.u_names:
        raise FlightDataError(
            f"flight {flight.name!r} has a channel named 't', which clashes with the time "
            "column of to_pandas(); rename it with replace(y_names=...) first"
        )
    data = {"t": flight.t}
    data.update({k: flight.y[:, i] for i, k in enumerate(flight.y_names)})
    data.update({k: flight.u[:, i] for i, k in enumerate(flight.u_names)})
    df = pd.DataFrame(data)
    df.attrs.update(flight_attrs(flight))
    return df


def flight_attrs(flight: Flight) -> dict[str, Any]:
    """Everything of ``flight`` but its samples, JSON-serialisable (``DataFrame.attrs``)."""
    attrs = {
        "y_names": flight.y_names,
        "u_names": flight.u_names,
        "y_units": flight.y_units,
        "u_units": flight.u_units,
        "label": flight.label,
        "fs": flight.fs,
        "meta": json.loads(json.dumps(flight.meta, default=_json_default)),
    }
    if len(flight._events.frame):
        attrs["events"] = events_to_records(flight._events.frame)
    return attrs


def from_pandas(
    cls: type[Flight],
    df: pd.DataFrame,
    *,
    y: Sequence[str] | None = None,
    u: Sequence[str] | None = None,
    t: str = "t",
    label: str | None = None,
    meta: Mapping[str, Any] | None = None,
) -> Flight:
    """A ``cls`` built from ``df`` (see :meth:`Flight.from_pandas`)."""
    attrs = df.attrs or {}
    y = list(y) if y is not None else attrs.get("y_names")
    u = list(u) if u is not None else attrs.get("u_names", [])
    if y is None:
        raise FlightDataError(
            "from_pandas needs the output columns: pass y=[...] (columns are "
            f"{fmt_list(map(str, df.columns))})"
        )
    cols = [t, *y, *u]
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise FlightDataError(
            f"DataFrame has no column(s) {missing}; its columns are "
            f"{fmt_list(map(str, df.columns))}"
        )
    same = attrs.get("y_names") == list(y) and attrs.get("u_names", []) == list(u)
    kw: dict[str, Any] = {}
    if same:
        kw.update(y_units=attrs.get("y_units"), u_units=attrs.get("u_units"))
        kw["fs"] = attrs.get("fs")
    return cls(
        df[t].to_numpy(np.float64),
        df[list(y)].to_numpy(np.float64),
        df[list(u)].to_numpy(np.float64) if u else None,
        y_names=y,
        u_names=u,
        label=label if label is not None else attrs.get("label"),
        meta=dict(meta) if meta is not None else dict(attrs.get("meta") or {}),
        events=attrs.get("events") or None,
        **kw,
    )


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)
