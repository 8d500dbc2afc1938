"""A batch of equal-length windows of one or several flights, as arrays.

:meth:`Flight.window_array` cuts them; :meth:`Windows.stack` concatenates batches for
vectorised feature extraction.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ._errors import FlightDataError

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = ["Windows"]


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
        labels=f._window_truth(f.t[-1:]),
        flight=f,
    )
