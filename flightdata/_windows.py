"""Windows of a flight: cutting them, and a batch of equal-length windows as arrays.

:func:`window_array` (:meth:`Flight.window_array`) cuts all full windows at once, as views
of the flight's arrays; :func:`iter_windows` (:meth:`Flight.windows`) gives them one at a
time as flights. Each window's truth comes from :func:`window_truth`.
:meth:`Windows.stack` concatenates batches for vectorised feature extraction.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ._errors import FlightDataError
from ._labels import HEALTHY
from ._resample import UNIFORM_RTOL
from ._validation import check_positive

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = ["Windows", "iter_windows", "window_array", "window_geometry", "window_truth"]


@dataclass(frozen=True, eq=False)
class Windows:
    """A batch of equal-length windows, as arrays, for vectorised feature extraction.

    Attributes
    ----------
    y : ndarray of shape (W, L, m)
        Outputs per window.
    u : ndarray of shape (W, L, n)
        Inputs per window.
    t_start, t_end : ndarray of shape (W,)
        First and last time stamp of each window, in seconds.
    fs : float
        Sample rate in Hz.
    y_names, u_names : list of str
        Channel names.
    labels : list of (str or None)
        The label of the flight each window comes from.
    flight : Flight or None
        The source flight, when all windows come from one.
    """

    y: np.ndarray
    u: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray
    fs: float
    y_names: list[str]
    u_names: list[str]
    labels: list[str | None] = field(default_factory=list)
    flight: Flight | None = None

    def __len__(self) -> int:
        return self.y.shape[0]

    @property
    def length(self) -> int:
        """Samples per window, L."""
        return self.y.shape[1]

    def __iter__(self) -> Iterator[Flight]:
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, i: int) -> Flight:
        from ._flight import Flight

        L = self.length
        t = self.t_start[i] + np.arange(L) / self.fs
        return Flight(
            t,
            self.y[i],
            self.u[i],
            y_names=self.y_names,
            u_names=self.u_names,
            label=self.labels[i] if self.labels else None,
            meta={} if self.flight is None else copy.deepcopy(self.flight.meta),
            fs=self.fs,
            events=None if self.flight is None else self.flight._events,
        )

    def batch_of(self, i: int) -> Windows:
        """Window ``i`` as a batch of one (views of the arrays, no copy, no Flight)."""
        return Windows(
            y=self.y[i : i + 1],
            u=self.u[i : i + 1],
            t_start=self.t_start[i : i + 1],
            t_end=self.t_end[i : i + 1],
            fs=self.fs,
            y_names=self.y_names,
            u_names=self.u_names,
            labels=self.labels[i : i + 1],
            flight=self.flight,
        )

    @classmethod
    def stack(cls, items: Sequence[Flight | Windows]) -> Windows:
        """Concatenate windows given as :class:`Flight` objects or :class:`Windows` batches.

        Raises
        ------
        FlightDataError
            If the windows differ in length, channel names or sample rate.
        """
        items = list(items)
        if not items:
            raise FlightDataError("no windows to stack; pass at least one window")
        batches = [it if isinstance(it, Windows) else _one_window(it) for it in items]
        ref = batches[0]
        for k, b in enumerate(batches[1:], start=1):
            if b.length != ref.length:
                raise FlightDataError(
                    f"windows differ in length: window 0 has {ref.length} samples, "
                    f"window {k} has {b.length}; cut all windows with the same length_s"
                )
            if b.y_names != ref.y_names or b.u_names != ref.u_names:
                raise FlightDataError(
                    f"window {k} has channels y={b.y_names}, u={b.u_names} but window 0 has "
                    f"y={ref.y_names}, u={ref.u_names}"
                )
            if abs(b.fs - ref.fs) > 1e-6 * ref.fs:
                raise FlightDataError(
                    f"window {k} is sampled at {b.fs:.6g} Hz but window 0 at {ref.fs:.6g} Hz; "
                    "resample the flights to one rate"
                )
        if len(batches) == 1:
            return ref
        flights = {id(b.flight) for b in batches}
        return cls(
            y=np.concatenate([b.y for b in batches]),
            u=np.concatenate([b.u for b in batches]),
            t_start=np.concatenate([b.t_start for b in batches]),
            t_end=np.concatenate([b.t_end for b in batches]),
            fs=ref.fs,
            y_names=ref.y_names,
            u_names=ref.u_names,
            labels=[lab for b in batches for lab in b.labels],
            flight=ref.flight if len(flights) == 1 else None,
        )


def _one_window(f: Flight) -> Windows:
    return Windows(
        y=f.y[None],
        u=f.u[None],
        t_start=f.t[:1],
        t_end=f.t[-1:],
        fs=f.fs,
        y_names=f.y_names,
        u_names=f.u_names,
        labels=window_truth(f, f.t[-1:]),
        flight=f,
    )


def window_geometry(flight: Flight, length_s: float, step_s: float | None) -> tuple[int, int]:
    """Samples per window ``L = round(length_s fs)`` and per step ``S = round(step_s fs)``.

    Raises
    ------
    FlightDataError
        A window or step shorter than one sample, or a flight that is not uniformly
        sampled (call ``resample`` or ``split_at_gaps`` first).
    """
    length_s = check_positive(length_s, "length_s", owner="Flight.windows")
    step_s = length_s if step_s is None else check_positive(step_s, "step_s")
    L = int(round(length_s * flight.fs))
    S = int(round(step_s * flight.fs))
    if L < 1 or S < 1:
        raise FlightDataError(
            f"a window of {length_s} s stepped {step_s} s has fewer than one sample at "
            f"{flight.fs:.4g} Hz; use longer windows"
        )
    if not flight.is_uniform:
        raise FlightDataError(
            f"flight {flight.name!r} is not uniformly sampled (sample intervals vary by more "
            f"than {UNIFORM_RTOL:.0%} around 1/fs); call resample(fs) or "
            "split_at_gaps() before cutting windows"
        )
    return L, S


def window_truth(flight: Flight, t_end: np.ndarray) -> list[str | None]:
    """Per-window ground truth: the flight's label, except that windows ending before
    ``meta["fault_onset_s"]`` are healthy (a window with any faulty sample is faulty)."""
    onset = flight.meta.get("fault_onset_s")
    if onset is None or flight.label in (None, HEALTHY):
        return [flight.label] * len(t_end)
    return [flight.label if te >= onset else HEALTHY for te in t_end]


def window_array(flight: Flight, length_s: float, step_s: float | None = None) -> Windows:
    """All full windows of ``flight`` as views of its arrays (see :meth:`Flight.window_array`)."""
    L, S = window_geometry(flight, length_s, step_s)
    W = 0 if flight.n_samples < L else (flight.n_samples - L) // S + 1
    starts = np.arange(W) * S
    if W:
        y = sliding_window_view(flight.y, L, axis=0)[::S].transpose(0, 2, 1)
        u = sliding_window_view(flight.u, L, axis=0)[::S].transpose(0, 2, 1)
    else:
        y, u = np.zeros((0, L, flight.m)), np.zeros((0, L, flight.n))
    return Windows(
        y=y,
        u=u,
        t_start=flight.t[starts] if W else np.zeros(0),
        t_end=flight.t[starts + L - 1] if W else np.zeros(0),
        fs=flight.fs,
        y_names=flight.y_names,
        u_names=flight.u_names,
        labels=window_truth(flight, flight.t[starts + L - 1] if W else np.zeros(0)),
        flight=flight,
    )


def iter_windows(flight: Flight, length_s: float, step_s: float | None) -> Iterator[Flight]:
    """Full windows of ``flight`` one at a time, each labelled with its truth."""
    L, S = window_geometry(flight, length_s, step_s)
    for i0 in range(0, flight.n_samples - L + 1, S):
        w = flight._take(slice(i0, i0 + L))
        (truth,) = window_truth(flight, w.t[-1:])
        yield w if truth == w.label else w.replace(label=truth)
