"""The checks a :class:`~flightdata.Flight` makes of its arrays when it is built.

Shapes and names (:func:`~flightdata._validation.check_2d`, ``check_names``), no channel
name in both ``y`` and ``u``, finite samples, strictly increasing time, a positive rate.
Each message names the channel, the sample index and the file (``meta["source"]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._errors import FlightDataError
from ._validation import check_2d, check_names, check_positive

__all__ = ["check_record", "check_units", "fmt_list"]


def fmt_list(names: Sequence[str]) -> str:
    """``names`` sorted, as ``['a', 'b']`` (the order of option lists in messages)."""
    return "[" + ", ".join(repr(n) for n in sorted(names)) + "]"


def check_record(
    t: Any,
    y: Any,
    u: Any,
    y_names: Sequence[str] | None,
    u_names: Sequence[str] | None,
    fs: float | None,
    where: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], list[str], float]:
    """The arrays, names and rate of a flight, checked.

    Parameters
    ----------
    t, y, u, y_names, u_names, fs
        As :class:`~flightdata.Flight` takes them (``u=None``: no inputs).
    where : str
        ``" in 'file'"`` or ``""``, put into the messages.

    Returns
    -------
    t, y, u : ndarray
        Float64; ``y`` and ``u`` of shape (N, m) and (N, n), C-contiguous.
    y_names, u_names : list of str
    fs : float
        The given rate, else ``1 / median(diff(t))``, in Hz.

    Raises
    ------
    FlightDataError
        Shapes that disagree, a name used twice, a non-finite sample (channel and index
        named), time not strictly increasing (the index named), or one sample and no
        ``fs``.
    """
    t = np.asarray(t, dtype=np.float64).ravel()
    N = t.shape[0]
    if N < 1:
        raise FlightDataError(f"flight{where} has no samples; t is empty")
    y = check_2d(y, "y", N)
    u = np.zeros((N, 0)) if u is None else check_2d(u, "u", N)
    y_names = check_names(y_names, y.shape[1], "y_names", "y")
    u_names = check_names(u_names, u.shape[1], "u_names", "u")
    clash = set(y_names) & set(u_names)
    if clash:
        raise FlightDataError(f"channel names {fmt_list(clash)} are used for both y and u")
    for arr, names, what in ((y, y_names, "y"), (u, u_names, "u")):
        bad = ~np.isfinite(arr)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise FlightDataError(
                f"{what} channel {names[j]!r}{where} has a non-finite value ({arr[i, j]}) "
                f"at sample {i} (t = {t[i]:.6g} s); drop or interpolate such samples first"
            )
    if not np.isfinite(t).all():
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise FlightDataError(f"t{where} has a non-finite value at sample {i}")
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise FlightDataError(
            f"t{where} must be strictly increasing, but t[{i}] = {t[i]:.9g} s follows "
            f"t[{i - 1}] = {t[i - 1]:.9g} s; sort the samples or drop duplicates"
        )
    if fs is None:
        if N < 2:
            raise FlightDataError(f"flight{where} has one sample; pass fs explicitly")
        fs = 1.0 / float(np.median(dt))
    fs = check_positive(fs, "fs", owner="Flight")
    return t, y, u, y_names, u_names, fs


def check_units(units: Sequence[str] | None, count: int, name: str) -> list[str]:
    """``count`` unit strings (default ``""`` each); ``name`` is the argument's name."""
    if units is None:
        return [""] * count
    units = [str(v) for v in units]
    if len(units) != count:
        raise FlightDataError(f"{name} has {len(units)} entries for {count} channels")
    return units
