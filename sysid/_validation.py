"""Argument checks of the sysid package.

The shared rules (:mod:`flightdata._validation`) bound to
:class:`~flightdata.IdentificationError`, plus the checks only sysid needs (model orders,
order grids, non-finite samples).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from flightdata import IdentificationError
from flightdata import _validation as _v
from flightdata._validation import bind_error

__all__ = [
    "check_order",
    "check_orders",
    "check_option",
    "check_alpha",
    "check_lag",
    "check_finite",
]


check_option = bind_error(_v.check_option, IdentificationError)
check_alpha = bind_error(_v.check_alpha, IdentificationError)
check_order = bind_error(_v.check_int, IdentificationError)


def _where(owner: str) -> str:
    return f" of {owner}" if owner else ""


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
