"""CSV and Parquet flights: readers with a column mapping, and exact writers.

:func:`write_parquet` stores the channel names, units, label, ``fs`` and ``meta`` as JSON in
the Parquet schema metadata (key ``fdi.flight``); :func:`write_csv` writes the same JSON on
a first comment line ``# fdi.flight {...}``. Reading such a file back gives an identical
:class:`Flight` (float64 values are written at full precision). Files written by other
tools are read with a column mapping: ``y``/``u`` name the columns (a list, or a dict
``{column: channel name}`` to rename them) and ``time`` the time column.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._atomic import atomic_path
from .._errors import FlightDataError
from .._flight import Flight

__all__ = ["write_parquet", "write_csv", "read_parquet", "read_csv", "METADATA_KEY"]

#: Key of the Flight description in Parquet schema metadata and the CSV comment line.
METADATA_KEY = "fdi.flight"
_SCHEMA = 1
_TIME_SCALE = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


def _description(flight: Flight) -> dict[str, Any]:
    attrs = flight.to_pandas().attrs
    return {"schema": _SCHEMA, **attrs}


def _frame(flight: Flight) -> pd.DataFrame:
    if "t" in flight.y_names or "t" in flight.u_names:
        raise FlightDataError(
            f"flight {flight.name!r} has a channel named 't', which clashes with the time "
            "column; rename the channel before writing"
        )
    df = flight.to_pandas()
    df.attrs = {}
    return df


def _atomic(path: Path, write: Any) -> Path:
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


def write_parquet(flight: Flight, path: str | Path) -> Path:
    """Write a flight to Parquet, atomically (temp file + rename).

    Parameters
    ----------
    flight : Flight
        The flight to store.
    path : str or Path
        Destination file; its folder is created when missing.

    Returns
    -------
    Path
        The written file. ``read_log(path)`` returns an identical flight.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(_frame(flight), preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[METADATA_KEY.encode()] = json.dumps(_description(flight)).encode()
    table = table.replace_schema_metadata(meta)
    return _atomic(Path(path), lambda tmp: pq.write_table(table, tmp))


def write_csv(flight: Flight, path: str | Path) -> Path:
    """Write a flight to CSV, atomically, with its description on a first comment line.

    Parameters
    ----------
    flight : Flight
        The flight to store.
    path : str or Path
        Destination file.

    Returns
    -------
    Path
        The written file. Values are written with Python's shortest round-trip repr, so
        ``read_log(path)`` returns an identical flight.
    """
    df = _frame(flight)
    head = f"# {METADATA_KEY} {json.dumps(_description(flight))}\n"

    def write(tmp: str) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            fh.write(head)
            df.to_csv(fh, index=False, float_format=None)

    return _atomic(Path(path), write)


def _columns(
    spec: Sequence[str] | Mapping[str, str] | str | None, what: str
) -> tuple[list[str], list[str]] | None:
    if spec is None:
        return None
    if isinstance(spec, str):
        spec = [spec]
    if isinstance(spec, Mapping):
        return [str(k) for k in spec], [str(v) for v in spec.values()]
    cols = [str(c) for c in spec]
    return cols, list(cols)


def _from_frame(
    df: pd.DataFrame,
    desc: dict[str, Any] | None,
    source: Path,
    fmt: str,
    *,
    y: Any,
    u: Any,
    label: str | None,
    time: str,
    time_unit: str,
    y_units: Sequence[str] | None,
    u_units: Sequence[str] | None,
) -> Flight:
    ycols = _columns(y, "y")
    ucols = _columns(u, "u")
    if desc is not None and ycols is None and ucols is None:
        # A file this module wrote: restore the flight exactly.
        df.attrs = {k: v for k, v in desc.items() if k != "schema"}
        f = Flight.from_pandas(df)
        return f if label is None else f.replace(label=label)
    if ycols is None:
        raise FlightDataError(
            f"{fmt} file {str(source)!r} carries no {METADATA_KEY} description, so the "
            f"output columns must be named: pass y=[...] (and u=[...]); its columns are "
            f"{sorted(map(str, df.columns))}"
        )
    if time_unit not in _TIME_SCALE:
        raise FlightDataError(
            f"parameter 'time_unit' of read_log must be one of {sorted(_TIME_SCALE)}, got "
            f"{time_unit!r}"
        )
    ucols = ucols or ([], [])
    wanted = [time, *ycols[0], *ucols[0]]
    missing = [c for c in wanted if c not in df.columns]
    if missing:
        raise FlightDataError(
            f"{fmt} file {str(source)!r} has no column(s) {missing}; its columns are "
            f"{sorted(map(str, df.columns))}"
        )
    try:
        arr = df[wanted].to_numpy(np.float64)
    except (TypeError, ValueError) as exc:
        raise FlightDataError(
            f"{fmt} file {str(source)!r}: columns {wanted} must be numeric ({exc})"
        ) from None
    meta = {"source": str(source), "name": source.stem, "format": fmt}
    if desc is not None:
        meta = {**desc.get("meta", {}), **meta}
    nu = len(ucols[0])
    return Flight(
        arr[:, 0] * _TIME_SCALE[time_unit],
        arr[:, 1 : 1 + len(ycols[0])],
        arr[:, 1 + len(ycols[0]) :] if nu else None,
        y_names=ycols[1],
        u_names=ucols[1],
        y_units=y_units,
        u_units=u_units,
        label=label,
        meta=meta,
    )


def read_parquet(
    path: str | Path,
    *,
    y: Sequence[str] | Mapping[str, str] | None = None,
    u: Sequence[str] | Mapping[str, str] | None = None,
    label: str | None = None,
    time: str = "t",
    time_unit: str = "s",
    y_units: Sequence[str] | None = None,
    u_units: Sequence[str] | None = None,
) -> Flight:
    """Read a flight from Parquet.

    Parameters
    ----------
    path : str or Path
        The file.
    y, u : list of str or dict of str to str, optional
        Output and input columns; a dict maps column names to channel names. Default:
        the channels stored by :func:`write_parquet` (required for other files).
    label : str, optional
        Overrides the stored label.
    time : str, default="t"
        Name of the time column.
    time_unit : {"s", "ms", "us", "ns"}, default="s"
        Unit of the time column; ``t`` is converted to seconds.
    y_units, u_units : sequence of str, optional
        Channel units for files without a stored description.

    Raises
    ------
    FlightDataError
        When pyarrow cannot read the file, or a column is missing (the message lists the
        file's columns).
    """
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid/OSError on corrupt files
        raise FlightDataError(
            f"Parquet file {str(path)!r} cannot be read ({type(exc).__name__}: {exc}); the "
            "file is corrupt or truncated"
        ) from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY.encode())
    desc = json.loads(raw) if raw else None
    df = table.to_pandas()
    return _from_frame(
        df, desc, path, "Parquet", y=y, u=u, label=label, time=time, time_unit=time_unit,
        y_units=y_units, u_units=u_units,
    )  # fmt: skip


def read_csv(
    path: str | Path,
    *,
    y: Sequence[str] | Mapping[str, str] | None = None,
    u: Sequence[str] | Mapping[str, str] | None = None,
    label: str | None = None,
    time: str = "t",
    time_unit: str = "s",
    y_units: Sequence[str] | None = None,
    u_units: Sequence[str] | None = None,
    sep: str = ",",
) -> Flight:
    """Read a flight from CSV (one header row, one row per sample).

    Parameters are those of :func:`read_parquet`, plus ``sep`` (the column separator).
    A first line ``# fdi.flight {json}`` (as written by :func:`write_csv`) restores names,
    units, label, fs and meta exactly.

    Raises
    ------
    FlightDataError
        When the text cannot be parsed as CSV, or a column is missing or not numeric.
    """
    path = Path(path)
    desc = None
    skip = 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        first = fh.readline()
    prefix = f"# {METADATA_KEY} "
    if first.startswith(prefix):
        try:
            desc = json.loads(first[len(prefix) :])
        except json.JSONDecodeError as exc:
            raise FlightDataError(
                f"CSV file {str(path)!r}: the {METADATA_KEY} line is not valid JSON ({exc})"
            ) from None
        skip = 1
    try:
        # pandas >= 3 parses floats round-trip exactly by default (and deprecates the option)
        exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        df = pd.read_csv(path, skiprows=skip, sep=sep, **exact)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise FlightDataError(
            f"CSV file {str(path)!r} cannot be parsed ({type(exc).__name__}: {exc})"
        ) from None
    return _from_frame(
        df, desc, path, "CSV", y=y, u=u, label=label, time=time, time_unit=time_unit,
        y_units=y_units, u_units=u_units,
    )  # fmt: skip
