"""Argument checks shared by the flightdata package.

Each ``check_*`` helper takes the argument's name so that its message names the
culprit, what was expected and what arrived.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._errors import FDIError, FlightDataError

__all__ = ["check_positive", "check_fraction", "check_names", "check_2d"]


def check_positive(
    value: float, name: str, *, owner: str = "", error: type[FDIError] = FlightDataError
) -> float:
    """Return ``float(value)`` if it is finite and > 0, else raise ``error``."""
    where = f" of {owner}" if owner else ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(
            f"parameter {name!r}{where} must be a positive number, got {value!r}"
        ) from None
    if not np.isfinite(v) or v <= 0:
        raise error(f"parameter {name!r}{where} must be a positive number, got {value!r}")
    return v


def check_fraction(
    value: float,
    name: str,
    *,
    owner: str = "",
    error: type[FDIError] = FlightDataError,
    closed: bool = False,
) -> float:
    """Return ``float(value)`` if it lies in (0, 1) (or [0, 1] when ``closed``)."""
    where = f" of {owner}" if owner else ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(
            f"parameter {name!r}{where} must be a number in (0, 1), got {value!r}"
        ) from None
    ok = (0.0 <= v <= 1.0) if closed else (0.0 < v < 1.0)
    if not ok:
        interval = "[0, 1]" if closed else "(0, 1)"
        raise error(f"parameter {name!r}{where} must lie in {interval}, got {value!r}")
    return v


def check_names(
    names: Sequence[str] | None, count: int, name: str, default_prefix: str
) -> list[str]:
    """Return ``count`` channel names, generating ``prefix0..`` when ``names`` is None."""
    if names is None:
        return [f"{default_prefix}{i}" for i in range(count)]
    names = [str(n) for n in names]
    if len(names) != count:
        raise FlightDataError(
            f"{name} has {len(names)} names {names} but the data has {count} channels; "
            f"pass one name per column"
        )
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise FlightDataError(f"{name} repeats channel names {dup}; names must be unique")
    return names


def check_2d(x: object, name: str, n_rows: int | None = None) -> np.ndarray:
    """Return ``x`` as a C-contiguous float64 2-D array (a 1-D input becomes one column)."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FlightDataError(f"{name} must be numeric, got {type(x).__name__}: {exc}") from None
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise FlightDataError(f"{name} must be 2-D (samples x channels), got shape {a.shape}")
    if n_rows is not None and a.shape[0] != n_rows:
        raise FlightDataError(
            f"{name} has {a.shape[0]} samples but t has {n_rows}; every channel needs one "
            "sample per time stamp"
        )
    return np.ascontiguousarray(a)
