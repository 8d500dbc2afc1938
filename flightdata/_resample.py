"""One uniform time base: :meth:`Flight.resample`, the uniformity test and gap splitting.

Readers pair log messages onto the output message's time stamps, which jitter; models and
windows need one uniform grid. :func:`resample` interpolates outputs and inputs onto
``t_start + k / fs``; :func:`split_at_gaps` cuts a log at its dropouts first.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from ._errors import FlightDataError
from ._flight_checks import fmt_list
from ._validation import check_positive

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = ["UNIFORM_RTOL", "is_uniform", "resample", "split_at_gaps"]

#: Relative jitter of the sample interval above which a flight counts as non-uniform.
UNIFORM_RTOL = 0.25

_INTERP = ("linear", "nearest", "previous")


def is_uniform(t: np.ndarray, fs: float) -> bool:
    """True when every interval of ``t`` is within :data:`UNIFORM_RTOL` of ``1 / fs``."""
    if t.shape[0] < 2:
        return True
    dt = np.diff(t)
    return bool(np.max(np.abs(dt * fs - 1.0)) <= UNIFORM_RTOL)


def resample(
    flight: Flight,
    fs: float,
    *,
    y_method: str = "linear",
    u_method: str = "linear",
    t_start: float | None = None,
) -> Flight:
    """``flight`` on the grid ``t_start + k / fs`` inside its span (:meth:`Flight.resample`)."""
    fs = check_positive(fs, "fs", owner="Flight.resample")
    t0 = flight.t[0] if t_start is None else float(t_start)
    k = int(np.floor((flight.t[-1] - t0) * fs + 1e-9)) + 1
    if k < 2:
        raise FlightDataError(
            f"flight {flight.name!r} spans {flight.duration_s:.6g} s, too short for one "
            f"step at fs = {fs} Hz"
        )
    grid = t0 + np.arange(k) / fs
    grid = grid[(grid >= flight.t[0] - 1e-12) & (grid <= flight.t[-1] + 1e-12)]
    y = _interp(flight.t, flight.y, grid, y_method, "y_method")
    u = _interp(flight.t, flight.u, grid, u_method, "u_method")
    meta = copy.deepcopy(flight.meta)
    meta["resampled_from_hz"] = float(flight.fs)
    return flight.replace(t=grid, y=y, u=u, fs=fs, meta=meta)


def split_at_gaps(flight: Flight, max_gap_s: float) -> list[Flight]:
    """The pieces of ``flight`` between sample intervals longer than ``max_gap_s`` seconds."""
    max_gap_s = check_positive(max_gap_s, "max_gap_s", owner="Flight.split_at_gaps")
    cuts = np.flatnonzero(np.diff(flight.t) > max_gap_s) + 1
    bounds = np.concatenate([[0], cuts, [flight.n_samples]])
    return [flight._take(slice(a, b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _interp(t: np.ndarray, x: np.ndarray, grid: np.ndarray, method: str, name: str) -> np.ndarray:
    if method not in _INTERP:
        raise FlightDataError(
            f"parameter {name!r} of Flight.resample must be one of {fmt_list(_INTERP)}, "
            f"got {method!r}"
        )
    if x.shape[1] == 0:
        return np.zeros((grid.shape[0], 0))
    if method == "linear":
        return np.column_stack([np.interp(grid, t, x[:, j]) for j in range(x.shape[1])])
    if method == "previous":
        idx = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)
    else:
        right = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
        left = right - 1
        idx = np.where(np.abs(grid - t[left]) <= np.abs(t[right] - grid), left, right)
    return x[idx]
