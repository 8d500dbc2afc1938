"""Argument checks shared by the sysid package.

Each ``check_*`` helper takes the argument's name (and its owner) so that the message
names the culprit, says what is allowed and what arrived. They raise
:class:`~flightdata.IdentificationError` unless told otherwise.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from flightdata import FDIError, IdentificationError

__all__ = [
    "check_order",
    "check_orders",
    "check_option",
    "check_alpha",
    "check_lag",
    "check_finite",
]


def _where(owner: str) -> str:
    return f" of {owner}" if owner else ""


def check_order(value: Any, name: str, *, owner: str = "", minimum: int = 0) -> int:
    """Return ``value`` as an int ``>= minimum`` (a model order such as ``na``)."""
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool)
    if not ok or int(value) < minimum:
        raise IdentificationError(
            f"parameter {name!r}{_where(owner)} must be an integer >= {minimum}, got {value!r}"
        )
    return int(value)


def check_orders(value: Any, name: str, *, owner: str = "", minimum: int = 0) -> list[int]:
    """Return a sorted list of distinct orders from an int, a range or an iterable of ints."""
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        values: Iterable[Any] = [value]
    elif isinstance(value, Iterable) and not isinstance(value, str):
        values = list(value)
    else:
        raise IdentificationError(
            f"parameter {name!r}{_where(owner)} must be an int or a range/list of ints, "
            f"got {value!r}"
        )
    out = sorted({check_order(v, name, owner=owner, minimum=minimum) for v in values})
    if not out:
        raise IdentificationError(
            f"parameter {name!r}{_where(owner)} is empty; pass at least one order, "
            "e.g. range(1, 21)"
        )
    return out


def check_option(
    value: Any,
    name: str,
    options: Sequence[str],
    *,
    owner: str = "",
    error: type[FDIError] = IdentificationError,
) -> str:
    """Return ``value`` if it is one of ``options``; the message lists them sorted."""
    if not isinstance(value, str) or value not in options:
        listed = ", ".join(repr(o) for o in sorted(options))
        raise error(f"parameter {name!r}{_where(owner)} must be one of [{listed}], got {value!r}")
    return value


def check_alpha(value: Any, name: str = "alpha", *, owner: str = "") -> float:
    """Return ``value`` as a float significance level in (0, 1)."""
    try:
        a = float(value)
    except (TypeError, ValueError):
        a = float("nan")
    if not 0.0 < a < 1.0:
        raise IdentificationError(
            f"parameter {name!r}{_where(owner)} must be a significance level in (0, 1), "
            f"got {value!r}"
        )
    return a


def check_lag(value: Any, name: str = "max_lag", *, owner: str = "", minimum: int = 1) -> int:
    """Return ``value`` as an int number of lags ``>= minimum``."""
    return check_order(value, name, owner=owner, minimum=minimum)


def check_finite(a: np.ndarray, what: str, names: Sequence[str] | None = None) -> None:
    """Raise ``IdentificationError`` naming the channel and sample of the first non-finite
    value of the 2-D array ``a`` (samples x channels)."""
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        chan = names[j] if names is not None and j < len(names) else f"column {j}"
        raise IdentificationError(
            f"{what} channel {chan!r} has a non-finite value ({a[i, j]}) at sample {i}; "
            "drop or interpolate such samples before identification"
        )
