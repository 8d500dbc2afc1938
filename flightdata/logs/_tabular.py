"""CSV and Parquet flights: readers with a column mapping, and exact writers.

:func:`write_parquet` stores the channel names, units, label, ``fs`` and ``meta`` as JSON in
the Parquet schema metadata (key ``fdi.flight``); :func:`write_csv` writes the same JSON on
a first comment line ``# fdi.flight {...}``. Reading such a file back gives an identical
:class:`Flight` (float64 values are written at full precision). Files written by other
tools are read with a column mapping: ``y``/``u`` name the columns (a list, or a dict
``{column: channel name}`` to rename them) and ``time`` the time column.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._atomic import atomic_path
from .._errors import FDIWarning, FlightDataError
from .._flight import Flight
from ._files import read_bytes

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


# ----------------------------------------------------------------------------- reading
_REMEDY = (
    "restore the file from its source, or read its columns by name with "
    "read_log(path, y=[...], u=[...])"
)
_MISSING = object()


def _parse_description(raw: bytes, fmt: str, source: Path) -> dict[str, Any]:
    """The ``fdi.flight`` description, decoded and checked key by key.

    Raises
    ------
    FlightDataError
        Not UTF-8, not JSON, not an object, another schema, or a key of the wrong type or
        length (the message names the key and what it holds).
    """
    where = f"{fmt} file {str(source)!r}: its {METADATA_KEY} metadata"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FlightDataError(
            f"{where} is not UTF-8 text (byte {exc.start} of it is 0x{raw[exc.start]:02x}); "
            f"it was edited or damaged: {_REMEDY}"
        ) from None
    try:
        desc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FlightDataError(
            f"{where} is not valid JSON ({exc.msg} at character {exc.pos}); it was edited or "
            f"damaged: {_REMEDY}"
        ) from None
    if not isinstance(desc, dict):
        raise FlightDataError(
            f"{where} must be a JSON object, got {type(desc).__name__} {_short(desc)}; {_REMEDY}"
        )
    _check_description(desc, where)
    return desc


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_description(desc: dict[str, Any], where: str) -> None:
    def bad(key: str, expected: str) -> FlightDataError:
        got = desc.get(key, _MISSING)
        shown = "nothing (the key is missing)" if got is _MISSING else _short(got)
        return FlightDataError(
            f"{where}: key {key!r} must be {expected}, got {shown}; the metadata was edited "
            f"or damaged: {_REMEDY}"
        )

    schema = desc.get("schema", _MISSING)
    if isinstance(schema, bool) or schema != _SCHEMA:
        raise bad("schema", f"{_SCHEMA} (the schema this version of multirotor-fdi reads)")

    def str_list(key: str, required: bool) -> list[str] | None:
        v = desc.get(key, _MISSING)
        if v is _MISSING and not required:
            return None
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise bad(key, "a list of channel names (strings)")
        return v

    y_names = str_list("y_names", True) or []
    u_names = str_list("u_names", False) or []
    if not y_names:
        raise bad("y_names", "a non-empty list of channel names")
    names = [*y_names, *u_names]
    if len(set(names)) != len(names) or "t" in names:
        raise bad("y_names", "channel names distinct from each other, from u_names and from 't'")
    for key, count in (("y_units", len(y_names)), ("u_units", len(u_names))):
        v = desc.get(key)
        if v is not None and (
            not isinstance(v, list) or len(v) != count or not all(isinstance(x, str) for x in v)
        ):
            raise bad(key, f"a list of {count} unit strings (one per channel)")
    if desc.get("label") is not None and not isinstance(desc["label"], str):
        raise bad("label", "a string or null")
    fs = desc.get("fs")
    number = isinstance(fs, (int, float)) and not isinstance(fs, bool)
    if fs is not None and (not number or not math.isfinite(fs) or fs <= 0):
        raise bad("fs", "a positive sample rate in Hz, or null")
    if desc.get("meta") is not None and not isinstance(desc["meta"], dict):
        raise bad("meta", "a JSON object")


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


def _numeric(
    df: pd.DataFrame,
    cols: list[str],
    fmt: str,
    source: Path,
    *,
    types: Mapping[str, str] | None,
    first_line: int,
    time: str,
) -> np.ndarray:
    """The columns as one float64 array; a column or cell that is not a number is an error.

    ``types`` (Parquet) gives each column's stored type: any type but an integer or float
    is refused. CSV cells arrive as text: the first one that is not a number is named with
    its data row and file line (``first_line`` is the line of data row 1).
    """
    src = str(source)
    out = np.empty((len(df), len(cols)))
    for j, c in enumerate(cols):
        s = df[c]
        if isinstance(s, pd.DataFrame):
            raise FlightDataError(
                f"{fmt} file {src!r} has {s.shape[1]} columns named {c!r}; give each column "
                "its own name"
            )
        kind = s.dtype.kind
        if kind in "fiu":
            out[:, j] = s.to_numpy(np.float64)
            continue
        hint = (
            " (the time column holds seconds as a number, e.g. 12.5, not a clock time; "
            "see time_unit)"
            if c == time
            else ""
        )
        if types is not None or kind == "b":
            stored = types.get(c, str(s.dtype)) if types is not None else "true/false"
            raise FlightDataError(
                f"{fmt} file {src!r}: column {c!r} holds {stored} values, not numbers{hint}; "
                "store it as float64 (as write_parquet does) or leave it out of y/u"
            )
        try:
            conv = pd.to_numeric(s, errors="coerce")
            bad = conv.isna().to_numpy() & s.notna().to_numpy()
        except (TypeError, ValueError):
            bad = np.array([not isinstance(v, (int, float)) for v in s.to_numpy(object)])
            conv = None
        if conv is None or bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise FlightDataError(
                f"{fmt} file {src!r}: column {c!r} holds {_short(s.iloc[i])} in data row "
                f"{i + 1} (line {first_line + i}), which is not a number{hint}; correct or "
                "delete that row"
            )
        out[:, j] = conv.to_numpy(np.float64)
    return out


def _build(make: Callable[[], Flight], fmt: str, source: Path) -> Flight:
    """``make()``, with the file named in any FlightDataError it raises."""
    try:
        return make()
    except FlightDataError as exc:
        msg = str(exc)
        if str(source) in msg:
            raise
        raise FlightDataError(f"{fmt} file {str(source)!r}: {msg}") from None


def _from_frame(
    df: pd.DataFrame,
    desc: dict[str, Any] | None,
    problem: FlightDataError | None,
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
    types: Mapping[str, str] | None = None,
    first_line: int = 2,
) -> Flight:
    ycols = _columns(y, "y")
    ucols = _columns(u, "u")
    restore = ycols is None and ucols is None
    if problem is not None:
        if restore:
            raise problem
        warnings.warn(f"{problem}; its meta is not used", FDIWarning, stacklevel=3)
        desc = None
    kw = dict(types=types, first_line=first_line, time=time)
    if desc is not None and restore:
        # A file this module wrote: restore the flight exactly.
        names = ["t", *desc["y_names"], *desc.get("u_names", [])]
        missing = [c for c in names if c not in df.columns]
        if missing:
            raise FlightDataError(
                f"{fmt} file {str(source)!r} has no column(s) {missing}, which its "
                f"{METADATA_KEY} metadata names; its columns are {sorted(map(str, df.columns))}; "
                f"{_REMEDY}"
            )
        frame = pd.DataFrame(_numeric(df, names, fmt, source, **kw), columns=names)
        frame.attrs = {k: v for k, v in desc.items() if k != "schema"}
        f = _build(lambda: Flight.from_pandas(frame), fmt, source)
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
    arr = _numeric(df, wanted, fmt, source, **kw)
    meta = {"source": str(source), "name": source.stem, "format": fmt}
    if desc is not None:
        meta = {**(desc.get("meta") or {}), **meta}
    nu = len(ucols[0])
    return _build(
        lambda: Flight(
            arr[:, 0] * _TIME_SCALE[time_unit],
            arr[:, 1 : 1 + len(ycols[0])],
            arr[:, 1 + len(ycols[0]) :] if nu else None,
            y_names=ycols[1],
            u_names=ucols[1],
            y_units=y_units,
            u_units=u_units,
            label=label,
            meta=meta,
        ),
        fmt,
        source,
    )


def _description_or_problem(
    raw: bytes | None, fmt: str, source: Path
) -> tuple[dict[str, Any] | None, FlightDataError | None]:
    if raw is None:
        return None, None
    try:
        return _parse_description(raw, fmt, source), None
    except FlightDataError as exc:
        return None, exc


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
        When pyarrow cannot read the file; when its ``fdi.flight`` metadata is not UTF-8,
        not JSON or has a key of the wrong type (the message names the key); when a column
        is missing (the message lists the file's columns) or stored as anything but
        numbers (strings, lists, timestamps, booleans: the message names the column and
        its type).

    Warns
    -----
    FDIWarning
        When ``y``/``u`` name the columns and the ``fdi.flight`` metadata is damaged: the
        columns are read, the stored meta is not used.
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
    desc, problem = _description_or_problem(raw, "Parquet", path)
    try:
        # the "pandas" metadata pyarrow stores is not needed (no index is written)
        df = table.replace_schema_metadata(None).to_pandas()
    except Exception as exc:  # pyarrow raises ArrowInvalid/NotImplementedError on odd types
        raise FlightDataError(
            f"Parquet file {str(path)!r}: its columns cannot be converted "
            f"({type(exc).__name__}: {exc}); store y and u as float64 columns"
        ) from None
    types = {f.name: str(f.type) for f in table.schema}
    return _from_frame(
        df, desc, problem, path, "Parquet", y=y, u=u, label=label, time=time,
        time_unit=time_unit, y_units=y_units, u_units=u_units, types=types,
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
        When the file cannot be read, is not UTF-8 (the message gives the line) or cannot
        be parsed as CSV; when the ``fdi.flight`` line is not JSON or has a key of the
        wrong type (the message names the key); when a column is missing, or a cell is not
        a number (the message names the column, the data row, the line and the cell).

    Warns
    -----
    FDIWarning
        When ``y``/``u`` name the columns and the ``fdi.flight`` line is damaged.
    """
    path = Path(path)
    data = read_bytes(path, "CSV file")
    data = data.removeprefix(b"\xef\xbb\xbf")  # byte-order mark written by spreadsheets
    first, _, rest = data.partition(b"\n")
    prefix = f"# {METADATA_KEY} ".encode()
    desc = problem = None
    skip = 0
    if first.startswith(prefix):
        desc, problem = _description_or_problem(first[len(prefix) :].rstrip(b"\r"), "CSV", path)
        skip, data = 1, rest
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1 + skip
        raise FlightDataError(
            f"CSV file {str(path)!r} is not UTF-8 text: byte 0x{data[exc.start]:02x} on line "
            f"{line} cannot be decoded; save the file as UTF-8"
        ) from None
    try:
        # pandas >= 3 parses floats round-trip exactly by default (and deprecates the option)
        exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        df = pd.read_csv(io.StringIO(text), sep=sep, **exact)
    except (ValueError, csv.Error, OverflowError) as exc:  # ParserError, EmptyDataError
        raise FlightDataError(
            f"CSV file {str(path)!r} cannot be parsed ({type(exc).__name__}: {exc})"
        ) from None
    return _from_frame(
        df, desc, problem, path, "CSV", y=y, u=u, label=label, time=time,
        time_unit=time_unit, y_units=y_units, u_units=u_units, first_line=skip + 2,
    )  # fmt: skip
