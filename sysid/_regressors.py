"""The lagged regressor of a VARX model, built once per data set.

Data (one :class:`~flightdata.Flight`, a list of flights, or arrays) is first turned into
:class:`Segments`: one ``(y, u)`` pair per flight, checked for channel counts, names,
sample rate and finite values. :func:`lag_regressor` then stacks, for every segment, the
rows ``t = p .. N_s - 1``

.. math::

    \\varphi[t] = [y[t-l]^T \\text{ for } l \\in \\text{y\\_lags},\\;
                  u[t-l]^T \\text{ for } l \\in \\text{u\\_lags},\\; 1]

so that a regressor row never straddles two flights and every segment loses its first
``p`` samples (the lag start-up).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightdata import Flight, IdentificationError

from ._validation import check_finite

__all__ = [
    "Segments",
    "as_segments",
    "check_inputs_vary",
    "column_labels",
    "input_bounds",
    "block_residuals",
    "lag_regressor",
    "max_lag",
    "regressor_blocks",
]


@dataclass(frozen=True, eq=False)
class Segments:
    """Outputs and inputs of one or more flights, ready for regression.

    Attributes
    ----------
    y : list of ndarray of shape (N_s, m)
        Outputs per segment (float64).
    u : list of ndarray of shape (N_s, n)
        Inputs per segment (``n`` may be 0).
    y_names, u_names : list of str
        Channel names (``y0..``/``u0..`` for arrays).
    fs : float
        Sample rate in Hz, NaN when the data were arrays.
    names : list of str
        A name per segment, used in messages.
    from_flights : bool
        True when the data were :class:`~flightdata.Flight` objects.
    """

    y: list[np.ndarray]
    u: list[np.ndarray]
    y_names: list[str]
    u_names: list[str]
    fs: float
    names: list[str]
    from_flights: bool

    @property
    def m(self) -> int:
        """Number of outputs."""
        return self.y[0].shape[1]

    @property
    def n(self) -> int:
        """Number of inputs."""
        return self.u[0].shape[1]

    @property
    def n_samples(self) -> int:
        """Total number of samples N over all segments, before lag start-up."""
        return int(sum(a.shape[0] for a in self.y))

    def __len__(self) -> int:
        return len(self.y)

    def take(self, indices: Sequence[int]) -> Segments:
        """The segments ``indices`` (in that order), with the same channels and rate."""
        idx = [int(i) for i in indices]
        return Segments(
            [self.y[i] for i in idx],
            [self.u[i] for i in idx],
            self.y_names,
            self.u_names,
            self.fs,
            [self.names[i] for i in idx],
            self.from_flights,
        )


def max_lag(na: int, nb: int, nk: int) -> int:
    """The start-up samples a segment loses: ``p = max(na, nk + nb - 1)`` (``na`` if nb = 0)."""
    return max(na, nk + nb - 1) if nb > 0 else na


def _as_2d(x: Any, what: str, owner: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise IdentificationError(
            f"{what} passed to {owner} must be numeric, got {type(x).__name__}: {exc}"
        ) from None
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise IdentificationError(
            f"{what} passed to {owner} must be 2-D (samples x channels), got shape {a.shape}; "
            "pass a Flight, a list of Flights or an (N, m) array"
        )
    return a


def as_segments(data: Any, u: Any = None, *, owner: str = "VARX.fit") -> Segments:
    """Normalise ``data`` (and ``u``) to :class:`Segments`.

    Parameters
    ----------
    data : Flight, sequence of Flight, array_like of shape (N, m) or sequence of arrays
        Outputs (and, for flights, inputs).
    u : array_like of shape (N, n), sequence of arrays, or None
        Inputs when ``data`` are arrays; must be None for flights.
    owner : str
        The calling function, named in messages.

    Raises
    ------
    IdentificationError
        On mixed types, mismatched channel counts/names/rates between flights, a
        length mismatch between ``y`` and ``u``, or a non-finite sample.
    """
    if isinstance(data, Flight):
        data = [data]
    if isinstance(data, Sequence) and not isinstance(data, str) and len(data) == 0:
        raise IdentificationError(f"{owner} got no data; pass at least one flight")
    if isinstance(data, Sequence) and all(isinstance(f, Flight) for f in data):
        if u is not None:
            raise IdentificationError(
                f"{owner} got flights and a separate u; the inputs come from Flight.u, "
                "so pass u=None"
            )
        return _from_flights(list(data), owner)
    if isinstance(data, Sequence) and any(isinstance(f, Flight) for f in data):
        kinds = sorted({type(f).__name__ for f in data})
        raise IdentificationError(
            f"{owner} got a list mixing {kinds}; pass only Flight objects or only arrays"
        )
    if isinstance(data, list | tuple):
        ys = [_as_2d(a, f"y[{i}]", owner) for i, a in enumerate(data)]
        if u is None:
            us = [np.zeros((a.shape[0], 0)) for a in ys]
        elif isinstance(u, list | tuple):
            us = [_as_2d(a, f"u[{i}]", owner) for i, a in enumerate(u)]
        else:
            raise IdentificationError(
                f"{owner} got a list of y arrays, so u must be a list of arrays of the same "
                f"length (or None), got {type(u).__name__}"
            )
    else:
        ys = [_as_2d(data, "y", owner)]
        us = [np.zeros((ys[0].shape[0], 0)) if u is None else _as_2d(u, "u", owner)]
    if len(us) != len(ys):
        raise IdentificationError(
            f"{owner} got {len(ys)} y arrays but {len(us)} u arrays; pass one u per y"
        )
    names = [f"segment {i}" if len(ys) > 1 else "y" for i in range(len(ys))]
    m, n = ys[0].shape[1], us[0].shape[1]
    y_names = [f"y{i}" for i in range(m)]
    u_names = [f"u{i}" for i in range(n)]
    for i, (yi, ui) in enumerate(zip(ys, us)):
        if yi.shape[0] != ui.shape[0]:
            raise IdentificationError(
                f"{names[i]} has {yi.shape[0]} output samples but {ui.shape[0]} input "
                f"samples in {owner}; y and u need one row per time step"
            )
        _check_counts(yi.shape[1], ui.shape[1], m, n, names[i], names[0], owner)
        check_finite(yi, f"{names[i]}: output", y_names)
        check_finite(ui, f"{names[i]}: input", u_names)
    return Segments(
        [np.ascontiguousarray(a) for a in ys],
        [np.ascontiguousarray(a) for a in us],
        y_names,
        u_names,
        math.nan,
        names,
        False,
    )


def _check_counts(m_i: int, n_i: int, m: int, n: int, name: str, ref: str, owner: str) -> None:
    if m_i != m or n_i != n:
        raise IdentificationError(
            f"{name} has {m_i} outputs and {n_i} inputs but {ref} has {m} outputs and {n} "
            f"inputs ({owner}); every flight needs the same channels, select them with "
            "Flight.select(y=[...], u=[...])"
        )
    if m_i < 1:
        raise IdentificationError(f"{name} has no output channels ({owner}); y needs m >= 1")


def _from_flights(flights: list[Flight], owner: str) -> Segments:
    ref = flights[0]
    names = [f"flight {i} ({f.name!r})" for i, f in enumerate(flights)]
    for i, f in enumerate(flights):
        _check_counts(f.m, f.n, ref.m, ref.n, names[i], names[0], owner)
        if f.y_names != ref.y_names or f.u_names != ref.u_names:
            raise IdentificationError(
                f"{names[i]} has channels y={f.y_names}, u={f.u_names} but {names[0]} has "
                f"y={ref.y_names}, u={ref.u_names} ({owner}); reorder them with Flight.select"
            )
        if abs(f.fs - ref.fs) > 1e-6 * ref.fs:
            raise IdentificationError(
                f"{names[i]} is sampled at {f.fs:.6g} Hz but {names[0]} at {ref.fs:.6g} Hz "
                f"({owner}); resample every flight to one rate with Flight.resample(fs)"
            )
    return Segments(
        [np.asarray(f.y, dtype=np.float64) for f in flights],
        [np.asarray(f.u, dtype=np.float64) for f in flights],
        list(ref.y_names),
        list(ref.u_names),
        float(ref.fs),
        names,
        True,
    )


def input_bounds(segs: Segments) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest value of every input channel per segment, (S, n) each."""
    lo = np.array([a.min(axis=0) if a.size else np.zeros(segs.n) for a in segs.u])
    hi = np.array([a.max(axis=0) if a.size else np.zeros(segs.n) for a in segs.u])
    return lo.reshape(len(segs), segs.n), hi.reshape(len(segs), segs.n)


def check_inputs_vary(
    segs: Segments,
    owner: str = "VARX.fit",
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> None:
    """Raise when an input channel is constant over all the data (its lags are collinear).

    ``bounds`` are the segments' :func:`input_bounds`, when already known.
    """
    if segs.n == 0:
        return
    lo, hi = input_bounds(segs) if bounds is None else bounds
    lo, hi = lo.min(axis=0), hi.max(axis=0)
    scale = np.maximum(np.abs(lo), np.abs(hi))
    const = np.flatnonzero(hi - lo <= 1e-12 * np.maximum(scale, 1e-300))
    if const.size:
        j = int(const[0])
        raise IdentificationError(
            f"input channel {segs.u_names[j]!r} is constant ({lo[j]:.6g}) over all the data "
            f"given to {owner}, so the regressor is rank deficient (its lags are collinear); "
            "drop the channel with Flight.select(u=[...]) or use flights where it varies"
        )


def lag_regressor(
    segs: Segments,
    y_lags: Sequence[int],
    u_lags: Sequence[int],
    p: int,
    trend: bool,
    *,
    owner: str = "VARX.fit",
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Stack the lagged regressor of every segment.

    Parameters
    ----------
    segs : Segments
        The data.
    y_lags, u_lags : sequence of int
        Output lags (>= 1) and input lags (>= 0) that make the columns, in that order.
    p : int
        Start-up samples dropped from every segment; must be ``>=`` every lag.
    trend : bool
        Append a column of ones (intercept).
    owner : str
        The caller, named in messages.

    Returns
    -------
    Phi : ndarray of shape (N_eff, m len(y_lags) + n len(u_lags) [+ 1])
        Regressor rows ``t = p .. N_s - 1`` of each segment, stacked.
    Y : ndarray of shape (N_eff, m)
        The targets ``y[t]`` of the same rows.
    rows : list of int
        Rows contributed by each segment (``N_s - p``).

    Raises
    ------
    IdentificationError
        If a segment has no sample left after the start-up.
    """
    phis, ys, rows = [], [], []
    for name, y, u in zip(segs.names, segs.y, segs.u):
        N = y.shape[0]
        _check_startup(name, N, p, owner)
        cols = [y[p - lag : N - lag] for lag in y_lags]
        cols += [u[p - lag : N - lag] for lag in u_lags]
        if trend:
            cols.append(np.ones((N - p, 1)))
        phis.append(np.concatenate(cols, axis=1) if cols else np.zeros((N - p, 0)))
        ys.append(y[p:])
        rows.append(N - p)
    return np.concatenate(phis), np.concatenate(ys), rows


def _check_startup(name: str, N: int, p: int, owner: str) -> None:
    if N <= p:
        raise IdentificationError(
            f"{name} has {N} samples, but the lag start-up needs p = {p} of them before "
            f"the first regression row ({owner}); it needs at least {p + 1} samples, pass "
            "longer flights or lower the orders"
        )


def regressor_blocks(
    segs: Segments,
    y_lags: Sequence[int],
    u_lags: Sequence[int],
    p: int,
    trend: bool,
    *,
    rows: int,
    weights: Sequence[np.ndarray] | None = None,
    owner: str = "VARX.fit",
) -> Iterator[tuple[int, np.ndarray]]:
    r"""The augmented regressor :math:`[\Phi \; Y]` in row blocks, segment by segment.

    The rows are those of :func:`lag_regressor` (``t = p .. N_s - 1`` of each segment), in
    the same order, but at most ``rows`` at a time and never all at once, so memory is
    bounded by one block.

    Parameters
    ----------
    segs : Segments
        The data.
    y_lags, u_lags : sequence of int
        Output lags (>= 1) and input lags (>= 0) that make the columns, in that order.
    p : int
        Start-up samples dropped from every segment; must be ``>=`` every lag.
    trend : bool
        A column of ones (intercept) after the lags.
    rows : int
        Largest number of rows of a block.
    weights : list of ndarray of shape (N_s - p,), optional
        Row weights per segment; a block's rows are multiplied by :math:`\sqrt{w[t]}`.
    owner : str
        The caller, named in messages.

    Yields
    ------
    segment : int
        Index of the segment the block comes from.
    Z : ndarray of shape (r, k + m), Fortran order
        ``[Phi_block | Y_block]``, a fresh array the consumer may overwrite.

    Raises
    ------
    IdentificationError
        If a segment has no sample left after the start-up.
    """
    m, n = segs.m, segs.n
    k = m * len(y_lags) + n * len(u_lags) + int(trend)
    for s, (name, y, u) in enumerate(zip(segs.names, segs.y, segs.u)):
        N = y.shape[0]
        _check_startup(name, N, p, owner)
        sw = None if weights is None else np.sqrt(weights[s])
        for a in range(p, N, rows):
            b = min(a + rows, N)
            Z = np.empty((b - a, k + m), order="F")
            j = 0
            for lag in y_lags:
                Z[:, j : j + m] = y[a - lag : b - lag]
                j += m
            for lag in u_lags:
                Z[:, j : j + n] = u[a - lag : b - lag]
                j += n
            if trend:
                Z[:, j] = 1.0
            Z[:, k:] = y[a:b]
            if sw is not None:
                Z *= sw[a - p : b - p, None]
            yield s, Z


def block_residuals(
    segs: Segments,
    y_lags: Sequence[int],
    u_lags: Sequence[int],
    p: int,
    trend: bool,
    Theta: np.ndarray,
    *,
    rows: int,
    owner: str = "VARX.fit",
) -> np.ndarray:
    r"""Residuals ``Y - Phi @ Theta`` of every segment, stacked, one row block at a time.

    .. math::

        e[t] = y[t] - \Theta^T \varphi[t], \qquad t = p, \dots, N_s - 1

    Parameters
    ----------
    segs, y_lags, u_lags, p, trend
        As for :func:`lag_regressor`.
    Theta : ndarray of shape (k, m)
        Coefficients in regressor column order.
    rows : int
        Rows per block (memory beyond the result: one block).
    owner : str
        The caller, named in messages.

    Returns
    -------
    ndarray of shape (N_eff, m)
    """
    k = Theta.shape[0]
    E = np.empty((sum(y.shape[0] - p for y in segs.y), segs.m))
    start = [0]
    for y in segs.y:
        start.append(start[-1] + max(y.shape[0] - p, 0))
    pos = list(start[:-1])
    for s, Z in regressor_blocks(segs, y_lags, u_lags, p, trend, rows=rows, owner=owner):
        r = Z.shape[0]
        E[pos[s] : pos[s] + r] = Z[:, k:] - Z[:, :k] @ Theta
        pos[s] += r
    return E


def column_labels(
    y_names: Sequence[str],
    u_names: Sequence[str],
    y_lags: Sequence[int],
    u_lags: Sequence[int],
    trend: bool,
) -> list[str]:
    """Names of the regressor columns, e.g. ``["p[t-1]", ..., "m1[t-0]", ..., "const"]``."""
    out = [f"{c}[t-{lag}]" for lag in y_lags for c in y_names]
    out += [f"{c}[t-{lag}]" for lag in u_lags for c in u_names]
    if trend:
        out.append("const")
    return out
