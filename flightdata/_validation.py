"""Parameter checks shared by every package (one copy of each rule).

Each ``check_*`` helper takes the argument's name and its owner (the class or function
it belongs to), so that its message has the four parts scikit-learn's
``utils/_param_validation.py`` gives: the parameter, its owner, what is allowed (options
sorted, so the message is always the same) and the value received. The error class is
the caller's package error (``error=``); each package's ``_validation.py`` binds its own
with :func:`bind_error`, so ``sysid`` raises :class:`~flightdata.IdentificationError`,
``detect`` :class:`~flightdata.DetectionError`, and so on.

:func:`check_is_fitted` is the one test of whether an estimator is fitted, for every
package; it raises :class:`~flightdata.NotFittedError`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np

from ._errors import FDIError, FlightDataError, NotFittedError

__all__ = [
    "bind_error",
    "check_option",
    "check_positive",
    "check_alpha",
    "check_int",
    "check_is_fitted",
    "check_names",
    "check_2d",
]

F = TypeVar("F", bound=Callable[..., Any])


def _where(owner: str) -> str:
    return f" of {owner}" if owner else ""


def bind_error(func: F, error: type[FDIError]) -> F:
    """Return ``func`` with its ``error=`` keyword fixed to ``error`` (a package's error).

    Examples
    --------
    >>> from flightdata import DetectionError
    >>> check = bind_error(check_option, DetectionError)
    >>> check("max", "mode", ("sum", "max"), owner="SPRTDetector")
    'max'
    >>> try:
    ...     check("mean", "mode", ("sum", "max"), owner="SPRTDetector")
    ... except DetectionError as exc:
    ...     print(exc)
    parameter 'mode' of SPRTDetector must be one of ['max', 'sum'], got 'mean'
    """

    @functools.wraps(func)
    def bound(*args: Any, **kwargs: Any) -> Any:
        return func(*args, error=error, **kwargs)

    return bound  # type: ignore[return-value]


def check_option(
    value: Any,
    name: str,
    options: Sequence[str],
    *,
    owner: str = "",
    error: type[FDIError] = FlightDataError,
) -> str:
    """Return ``value`` if it is one of the strings ``options``; the message lists them sorted.

    Raises
    ------
    FDIError
        ``error``, when ``value`` is not a string among ``options``.
    """
    if not isinstance(value, str) or value not in options:
        listed = ", ".join(repr(o) for o in sorted(options))
        raise error(f"parameter {name!r}{_where(owner)} must be one of [{listed}], got {value!r}")
    return value


def check_positive(
    value: Any,
    name: str,
    *,
    owner: str = "",
    minimum: float = 0.0,
    error: type[FDIError] = FlightDataError,
) -> float:
    """Return ``float(value)`` if it is a finite number greater than ``minimum`` (default 0).

    Raises
    ------
    FDIError
        ``error``, when ``value`` is not a number, not finite, or not above ``minimum``.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, bool) or not np.isfinite(v) or v <= minimum:
        allowed = "a positive number" if minimum == 0 else f"a number greater than {minimum}"
        raise error(f"parameter {name!r}{_where(owner)} must be {allowed}, got {value!r}")
    return v


def check_alpha(
    value: Any, name: str = "alpha", *, owner: str = "", error: type[FDIError] = FlightDataError
) -> float:
    """Return ``float(value)`` if it lies strictly between 0 and 1 (a significance level).

    Raises
    ------
    FDIError
        ``error``, when ``value`` is not a number in (0, 1).
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, bool) or not 0.0 < v < 1.0:
        raise error(
            f"parameter {name!r}{_where(owner)} must lie strictly between 0 and 1, got "
            f"{value!r}; pass e.g. 0.05"
        )
    return v


def check_int(
    value: Any,
    name: str,
    *,
    owner: str = "",
    minimum: int = 0,
    error: type[FDIError] = FlightDataError,
) -> int:
    """Return ``int(value)`` if it is an integer (not a bool) ``>= minimum``.

    Raises
    ------
    FDIError
        ``error``, when ``value`` is not an integer or is below ``minimum``.
    """
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if not ok or int(value) < minimum:
        raise error(
            f"parameter {name!r}{_where(owner)} must be an integer >= {minimum}, got {value!r}"
        )
    return int(value)


def check_is_fitted(est: Any, attributes: str | Sequence[str] | None = None) -> None:
    """Raise :class:`~flightdata.NotFittedError` unless ``est`` is fitted.

    Parameters
    ----------
    est : object
        An estimator or detector.
    attributes : str or sequence of str, optional
        Fitted attributes that must all exist. Default: ``est`` is fitted when it has any
        attribute ending in ``_`` (scikit-learn's rule; learned state ends in ``_``).

    Raises
    ------
    NotFittedError
        Naming the class and saying to call ``fit`` (or ``load``, when the class has one).
    """
    if attributes is None:
        fitted = any(k.endswith("_") and not k.startswith("__") for k in vars(est))
    else:
        names = [attributes] if isinstance(attributes, str) else list(attributes)
        fitted = all(hasattr(est, a) for a in names)
    if not fitted:
        cls = type(est).__name__
        load = f" or {cls}.load(path)" if callable(getattr(type(est), "load", None)) else ""
        raise NotFittedError(f"this {cls} is not fitted yet; call fit(){load} before using it")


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
