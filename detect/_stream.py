"""Windows from a live stream: samples in, complete windows out, on the detector's grid.

A live source (``fdi watch``: MAVLink messages) delivers samples of a few channels at a
time, each group of channels (one message type) on its own clock and rate, with the
faults of a network: gaps, packets out of order, a sender that stops and restarts, a rate
that changes. :class:`WindowStream` turns them into the windows a fitted detector decides:
the channels it was fitted on, on a uniform grid at its rate, ``L = round(window_s fs)``
samples long, one every ``S = round(step_s fs)`` grid samples (the geometry of
:meth:`flightdata.Flight.window_array`), each handed out the moment its last grid sample
can be computed. Whatever happens to the stream gives a :class:`StreamEvent` (one line in
``fdi watch``), never an exception.

Resampling: each channel is interpolated linearly onto the grid ``t_k = t_a + k / fs``
from its two bracketing samples (as :meth:`flightdata.Flight.resample` does); a sample on
a grid time is taken as it is, so a source already on the grid gives the offline windows
exactly (tested against ``Flight.window_array`` and ``monitor``).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from flightdata import DetectionError, Windows

from ._validation import check_positive

__all__ = ["EVENT_KINDS", "StreamEvent", "StreamWindow", "WindowStream"]

#: Kinds of :class:`StreamEvent`, sorted.
EVENT_KINDS = ("bad", "gap", "late", "rate", "reorder", "restart", "start")

#: Relative change of a source's sample rate that is reported.
_RATE_CHANGE = 0.25
#: Intervals a source's rate is measured over (their median).
_RATE_SPAN = 8


@dataclass(frozen=True)
class StreamEvent:
    """Something that happened to the stream (one line for the user).

    Attributes
    ----------
    kind : str
        One of :data:`EVENT_KINDS`: ``"start"`` (the grid starts: all channels seen),
        ``"gap"`` (a source was silent longer than ``max_gap_s``: the windows across it
        are dropped and the grid restarts after it), ``"reorder"`` (a sample arrived
        after a later one and was put in its place), ``"late"`` (it arrived after its
        grid time was used: dropped), ``"restart"`` (the clock went back: a new flight,
        the detector is to be reset), ``"rate"`` (a source's rate was measured, or
        changed), ``"bad"`` (a non-finite value: the sample is dropped).
    time_s : float
        Stream time of the event, s.
    message : str
        What happened and what was done, one line.
    """

    kind: str
    time_s: float
    message: str


@dataclass(frozen=True)
class StreamWindow:
    """A complete window, as a batch of one.

    Attributes
    ----------
    windows : Windows
        One window (shape (1, L, m) and (1, L, n)) on the grid.
    received : float
        ``perf_counter`` time when the sample that completed it was pushed (the latency
        of a live decision runs from here).
    """

    windows: Windows
    received: float


@dataclass
class _Source:
    """The recent samples of one group of channels (one message type)."""

    channels: tuple[str, ...]
    t: list[float] = field(default_factory=list)
    v: list[np.ndarray] = field(default_factory=list)
    latest: float = -math.inf
    intervals: deque = field(default_factory=lambda: deque(maxlen=_RATE_SPAN))
    rate: float = math.nan


class WindowStream:
    """Build a detector's windows from samples as they arrive.

    Parameters
    ----------
    y_names, u_names : sequence of str
        The detector's output and input channels, in its order.
    fs : float
        The grid rate, Hz (the rate the detector was fitted at).
    window_s : float
        Window length, s; ``L = round(window_s fs)`` samples.
    step_s : float, optional
        Step between window starts, s; default ``window_s``.
    max_gap_s : float, optional
        A source silent longer than this is a gap; default ``max(0.25, 3 / fs)`` s.
    restart_s : float, default=1.0
        A sample this much older than its source's latest means the sender restarted
        (its clock went back); a smaller step back is reordering.

    Notes
    -----
    Choice: a window never spans a gap. Interpolating across a silent stretch would give
    the detector samples nobody measured; the grid restarts after it (so a gap costs
    the windows that overlap it, about ``window_s`` of decisions).

    Choice: reordering is repaired while the grid has not passed the sample (it is put
    in its place, so later grid samples use it); once its grid time was used, it is
    dropped. No sample is waited for: a window is decided the moment its last grid
    sample is bracketed by samples of every source, which keeps the latency at the
    arrival of the last sample.

    Examples
    --------
    >>> s = WindowStream(["y"], ["u"], fs=10.0, window_s=0.5)
    >>> out = []
    >>> for k in range(12):
    ...     out += s.push(k / 10.0, {"y": float(k), "u": 0.0})
    >>> [getattr(o, "kind", "window") for o in out]
    ['start', 'window', 'rate', 'window']
    >>> out[3].windows.y[0, :, 0].tolist()
    [5.0, 6.0, 7.0, 8.0, 9.0]
    """

    def __init__(
        self,
        y_names: Sequence[str],
        u_names: Sequence[str],
        fs: float,
        window_s: float,
        step_s: float | None = None,
        *,
        max_gap_s: float | None = None,
        restart_s: float = 1.0,
    ) -> None:
        owner = type(self).__name__
        self.fs = check_positive(fs, "fs", owner=owner)
        check_positive(window_s, "window_s", owner=owner)
        self.y_names, self.u_names = list(y_names), list(u_names)
        self.names = self.y_names + self.u_names
        if len(set(self.names)) != len(self.names) or not self.y_names:
            raise DetectionError(
                f"{owner} needs distinct channel names and at least one output, got "
                f"y={self.y_names}, u={self.u_names}"
            )
        self.L = int(round(window_s * fs))
        self.S = int(round((window_s if step_s is None else step_s) * fs))
        if self.L < 2 or self.S < 1:
            raise DetectionError(
                f"{owner}: window_s={window_s} s and step_s={step_s} s at {fs} Hz give "
                f"windows of {self.L} samples every {self.S}; pass a longer window"
            )
        self.max_gap_s = max(0.25, 3.0 / fs) if max_gap_s is None else float(max_gap_s)
        self.restart_s = float(restart_s)
        self._col = {n: i for i, n in enumerate(self.names)}
        self.windows_out = 0
        self.restarts = 0
        self._clear()

    # ------------------------------------------------------------------ state
    def _clear(self) -> None:
        self._sources: dict[tuple[str, ...], _Source] = {}
        self._regrid()

    def _regrid(self) -> None:
        """Forget the grid (start, rows): it restarts when every channel has a sample."""
        self._anchor: float | None = None
        self._k = 0
        self._rows: deque = deque(maxlen=self.L)
        self._times: deque = deque(maxlen=self.L)
        self._used_until = -math.inf

    @property
    def rates(self) -> dict[tuple[str, ...], float]:
        """The measured rate of each source, Hz (NaN until measured)."""
        return {k: s.rate for k, s in self._sources.items()}

    # ------------------------------------------------------------------ input
    def push(
        self,
        t: float,
        values: Mapping[str, float],
        *,
        source: str = "",
        received: float | None = None,
    ) -> list[StreamEvent | StreamWindow]:
        """Add one sample of some channels; return the events and complete windows.

        Parameters
        ----------
        t : float
            Sample time, s (the sender's clock).
        values : mapping of str to float
            Channel name -> value; names the detector does not use are ignored.
        source : str, optional
            Name of the source (e.g. the message type), for the event lines.
        received : float, optional
            ``time.perf_counter()`` at arrival; default now.

        Returns
        -------
        list of StreamEvent and StreamWindow, in order.
        """
        import time

        received = time.perf_counter() if received is None else received
        chans = tuple(sorted(n for n in values if n in self._col))
        if not chans:
            return []
        label = source or "+".join(chans)
        t = float(t)
        v = np.array([float(values[n]) for n in chans])
        if not (math.isfinite(t) and np.isfinite(v).all()):
            return [StreamEvent("bad", t, f"{label}: non-finite sample at t={t}; dropped")]
        out: list[StreamEvent | StreamWindow] = []
        src = self._sources.get(chans)
        if src is None:
            src = self._sources[chans] = _Source(chans)
        if t < src.latest - self.restart_s:
            old = src.latest
            self.restarts += 1
            self._clear()
            src = self._sources[chans] = _Source(chans)
            out.append(
                StreamEvent(
                    "restart",
                    t,
                    f"{label}: clock went back from {old:.3f} s to {t:.3f} s: the sender "
                    "restarted; new flight, windows start again",
                )
            )
        elif t <= src.latest:
            if t <= self._used_until or t in src.t:
                return [
                    StreamEvent(
                        "late",
                        t,
                        f"{label}: sample at {t:.3f} s arrived after {src.latest:.3f} s, "
                        "when its window was already built; dropped",
                    )
                ]
            i = bisect.bisect(src.t, t)
            src.t.insert(i, t)
            src.v.insert(i, v)
            out.append(
                StreamEvent(
                    "reorder",
                    t,
                    f"{label}: sample at {t:.3f} s arrived after {src.latest:.3f} s; "
                    "put back in order",
                )
            )
            out += self._advance(received)
            return out
        if src.t and t - src.latest > self.max_gap_s:
            out.append(
                StreamEvent(
                    "gap",
                    t,
                    f"{label}: no sample from {src.latest:.3f} s to {t:.3f} s "
                    f"({t - src.latest:.2f} s > {self.max_gap_s:.2f} s); the windows "
                    "across it are dropped, the grid restarts",
                )
            )
            for s in self._sources.values():
                s.t, s.v = [], []
            self._regrid()
        out += self._rate(src, t, label)
        src.t.append(t)
        src.v.append(v)
        src.latest = t
        out += self._advance(received)
        return out

    def _rate(self, src: _Source, t: float, label: str) -> list[StreamEvent]:
        if not src.t or t - src.latest > self.max_gap_s:
            return []
        src.intervals.append(t - src.latest)
        if len(src.intervals) < _RATE_SPAN:
            return []
        dt = float(np.median(src.intervals))
        if dt <= 0:
            return []
        rate = 1.0 / dt
        if math.isfinite(src.rate) and abs(rate - src.rate) <= _RATE_CHANGE * src.rate:
            return []
        was = "" if math.isnan(src.rate) else f" (was {src.rate:.3g} Hz)"
        how = "interpolated onto" if rate < self.fs * 0.99 else "resampled to"
        src.rate = rate
        return [
            StreamEvent(
                "rate",
                t,
                f"{label}: {rate:.3g} Hz{was}; {how} the detector's {self.fs:.4g} Hz grid",
            )
        ]

    # ------------------------------------------------------------------ grid
    def _covered(self) -> bool:
        have = {c for k, s in self._sources.items() if s.t for c in k}
        return have >= set(self.names)

    def _advance(self, received: float) -> list[StreamEvent | StreamWindow]:
        out: list[StreamEvent | StreamWindow] = []
        if self._anchor is None:
            if not self._covered():
                return out
            live = [s for s in self._sources.values() if s.t]
            self._anchor = max(s.t[0] for s in live)
            self._k = 0
            out.append(
                StreamEvent(
                    "start",
                    self._anchor,
                    f"grid starts at {self._anchor:.3f} s: {self.fs:.4g} Hz, windows of "
                    f"{self.L} samples every {self.S}",
                )
            )
        live = [s for s in self._sources.values() if s.t]
        tol = 1e-6 / self.fs
        while True:
            tk = self._anchor + self._k / self.fs
            if any(s.t[-1] < tk - tol for s in live):
                return out
            row = np.empty(len(self.names))
            for s in live:
                row[[self._col[c] for c in s.channels]] = self._interp(s, tk, tol)
            self._rows.append(row)
            self._times.append(tk)
            self._used_until = tk
            self._k += 1
            n = self._k
            if n >= self.L and (n - self.L) % self.S == 0:
                out.append(self._window(received))

    @staticmethod
    def _interp(s: _Source, tk: float, tol: float) -> np.ndarray:
        """Linear interpolation of a source at ``tk`` (a sample within ``tol`` exactly);
        drops the samples no later grid time needs."""
        j = bisect.bisect_left(s.t, tk - tol)
        if j < len(s.t) and abs(s.t[j] - tk) <= tol:
            val = s.v[j]
        elif j == 0:
            val = s.v[0]  # the grid starts at this source's first sample
        else:
            ta, tb = s.t[j - 1], s.t[j]
            w = (tk - ta) / (tb - ta)
            val = s.v[j - 1] + w * (s.v[j] - s.v[j - 1])
        keep = max(0, j - 1)
        if keep:
            del s.t[:keep], s.v[:keep]
        return val

    def _window(self, received: float) -> StreamWindow:
        a = np.stack(self._rows)
        m = len(self.y_names)
        t0, t1 = self._times[0], self._times[-1]
        self.windows_out += 1
        w = Windows(
            y=a[None, :, :m],
            u=a[None, :, m:],
            t_start=np.array([t0]),
            t_end=np.array([t1]),
            fs=self.fs,
            y_names=self.y_names,
            u_names=self.u_names,
            labels=[None],
            flight=None,
        )
        return StreamWindow(w, received)
