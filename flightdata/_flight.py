"""The :class:`Flight` record: one flight's outputs ``y`` and inputs ``u`` on one time base.

A flight holds the model outputs ``y`` (body angular rates, ``N x m``) and the model
inputs ``u`` (motor or rotor commands, ``N x n``) sampled at the same time stamps ``t``.
Readers pair the log messages onto one time base; :meth:`Flight.resample` puts them on a
uniform grid; :meth:`Flight.airborne` trims the ground and transition phases (lift-off
to touch-down, :mod:`flightdata._airborne`); :meth:`Flight.between` cuts a time range;
:meth:`Flight.windows` and :meth:`Flight.window_array` cut fixed-length windows.
:attr:`Flight.events` holds what the log says happened (:mod:`flightdata._events`),
:meth:`Flight.with_onset` sets the fault onset and label from a rule
(:mod:`flightdata._onset`), :meth:`Flight.normalised` puts the inputs on 0..1
(:mod:`flightdata._normalise`).

This module holds the record and its channel selection; the methods' work is done in one
module each: the constructor's checks in :mod:`flightdata._flight_checks`, the time base
in :mod:`flightdata._resample`, windows in :mod:`flightdata._windows`, the DataFrame form in
:mod:`flightdata._dataframe`, the labels in :mod:`flightdata._labels`.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from . import _dataframe, _resample, _windows
from ._airborne import airborne_segments
from ._errors import FlightDataError
from ._events import NO_EVENTS, EventTable, as_events
from ._flight_checks import check_record, check_units, fmt_list
from ._labels import FAULT, HEALTHY
from ._normalise import normalise_inputs
from ._onset import with_onset
from ._windows import Windows

__all__ = ["FAULT", "Flight", "Windows", "HEALTHY"]


class Flight:
    """One flight: outputs ``y`` and inputs ``u`` sampled at times ``t``.

    Parameters
    ----------
    t : array_like of shape (N,)
        Sample times in seconds, strictly increasing (the log's own clock).
    y : array_like of shape (N, m)
        Model outputs, usually body angular rates (roll, pitch, yaw).
    u : array_like of shape (N, n), optional
        Model inputs, usually motor or rotor commands. ``None`` means no inputs (n = 0).
    y_names, u_names : sequence of str, optional
        Channel names; default ``y0..``, ``u0..``.
    y_units, u_units : sequence of str, optional
        Units per channel (e.g. ``"rad/s"``, ``"us"``); default ``""``.
    label : str, optional
        Health class of the whole flight: ``"healthy"`` or a fault label; ``None`` if unknown.
    meta : mapping, optional
        Free-form, JSON-serialisable description: ``source`` (file), ``format``,
        ``airframe``, ``fault``, ``split``, ``fault_onset_s``, ``motor_channels``,
        ``airborne_threshold``, ``airborne_trim_s``, ...
    fs : float, optional
        Nominal sample rate in Hz. Default: ``1 / median(diff(t))``.
    events : DataFrame or list of dict, optional
        What the log says happened (see :attr:`events`); default none.

    Attributes
    ----------
    t, y, u : ndarray
        Float64 arrays, read-only.
    fs : float
        Sample rate in Hz (nominal; exact after :meth:`resample`).
    m, n : int
        Number of outputs and inputs.

    Raises
    ------
    FlightDataError
        If shapes disagree, a sample is not finite (the message names channel and sample
        index) or time is not strictly increasing (the message names the index).

    Examples
    --------
    >>> import numpy as np
    >>> from flightdata import Flight
    >>> t = np.arange(0, 2, 0.01)
    >>> f = Flight(t, np.zeros((200, 3)), np.ones((200, 4)), label="healthy")
    >>> f.m, f.n, round(f.fs, 6), f.duration_s
    (3, 4, 100.0, 1.99)
    """

    def __init__(
        self,
        t: Any,
        y: Any,
        u: Any = None,
        *,
        y_names: Sequence[str] | None = None,
        u_names: Sequence[str] | None = None,
        y_units: Sequence[str] | None = None,
        u_units: Sequence[str] | None = None,
        label: str | None = None,
        meta: Mapping[str, Any] | None = None,
        fs: float | None = None,
        events: Any = None,
    ) -> None:
        meta = dict(meta or {})
        where = f" in {meta['source']!r}" if "source" in meta else ""
        t, y, u, y_names, u_names, fs = check_record(t, y, u, y_names, u_names, fs, where)
        self._units = {
            "y": check_units(y_units, len(y_names), "y_units"),
            "u": check_units(u_units, len(u_names), "u_units"),
        }
        for a in (t, y, u):
            a.flags.writeable = False
        self.t, self.y, self.u = t, y, u
        self.y_names, self.u_names = list(y_names), list(u_names)
        self.fs = fs
        self.label = None if label is None else str(label)
        self.meta = meta
        if events is None:
            events = NO_EVENTS
        elif not isinstance(events, EventTable):
            events = EventTable(as_events(events, where=where))
        self._events = events

    # ------------------------------------------------------------------ basics
    @property
    def events(self) -> pd.DataFrame:
        """What the log says happened: a table with columns ``time`` (s, the clock of
        :attr:`t`), ``kind``, ``name``, ``text``, ``value``, ``previous`` (a copy).

        The kinds and their columns are listed in :mod:`flightdata._events`. Readers fill
        it (ArduPilot parameter changes after start, ``MSG``, ``EV``, ``ERR``, ``MODE``,
        ``ARM``; PX4 ``logging`` messages, parameter, arming, navigation-state and
        land-detector changes); Crazyflie logs and simulated flights have no rows.

        Notes
        -----
        Choice: every flight cut from this one (:meth:`slice_time`, :meth:`between`,
        :meth:`airborne`, :meth:`windows`, :meth:`resample`, :meth:`select`) keeps the
        *whole* table of the log, with its times unchanged, so an onset rule or a person
        can still see the events before or after the slice (e.g. the parameter change
        that failed a motor just before a window). :meth:`events_between` gives the rows
        inside a time range, by default the flight's own span. Events are truth for
        labels and reports; detectors never read them.
        """
        return self._events.frame.copy()

    def events_between(
        self, start_s: float | None = None, end_s: float | None = None
    ) -> pd.DataFrame:
        """Rows of :attr:`events` with ``start_s <= time <= end_s``; default the flight's
        span ``t[0]..t[-1]`` (seconds on the flight's clock)."""
        lo = self.t[0] if start_s is None else float(start_s)
        hi = self.t[-1] if end_s is None else float(end_s)
        ev = self._events.frame
        return ev[(ev["time"] >= lo) & (ev["time"] <= hi)].reset_index(drop=True)

    @property
    def y_units(self) -> list[str]:
        """Units of the outputs, one string per channel."""
        return list(self._units["y"])

    @property
    def u_units(self) -> list[str]:
        """Units of the inputs, one string per channel."""
        return list(self._units["u"])

    @property
    def m(self) -> int:
        """Number of outputs."""
        return self.y.shape[1]

    @property
    def n(self) -> int:
        """Number of inputs."""
        return self.u.shape[1]

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return self.t.shape[0]

    def __len__(self) -> int:
        return self.n_samples

    @property
    def duration_s(self) -> float:
        """Last minus first time stamp, in seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def name(self) -> str:
        """A short name: ``meta['name']``, else the source file, else ``"flight"``."""
        return str(self.meta.get("name") or self.meta.get("source") or "flight")

    @property
    def log(self) -> str:
        """The log file the flight comes from, shared by the airborne segments of one log:
        the unit a leave-one-log-out fold holds out. ``meta['log']`` when set, else the
        source file (``meta['source']``), else (simulated or built flights) :attr:`name`."""
        if self.meta.get("log"):
            return str(self.meta["log"])
        src = self.meta.get("source")
        return str(src) if src and self.meta.get("format") != "simulated" else self.name

    @property
    def is_uniform(self) -> bool:
        """True when every sample interval is within 25 % of ``1 / fs``."""
        return _resample.is_uniform(self.t, self.fs)

    def __repr__(self) -> str:
        return (
            f"Flight({self.name!r}, N={self.n_samples}, fs={self.fs:.4g} Hz, "
            f"duration={self.duration_s:.3g} s, y={self.y_names}, u={self.u_names}, "
            f"label={self.label!r})"
        )

    def replace(self, **changes: Any) -> Flight:
        """Return a copy with some fields replaced (``t, y, u, label, meta, fs, ...``)."""
        kw: dict[str, Any] = dict(
            t=self.t,
            y=self.y,
            u=self.u,
            y_names=self.y_names,
            u_names=self.u_names,
            y_units=self.y_units,
            u_units=self.u_units,
            label=self.label,
            meta=copy.deepcopy(self.meta),
            fs=self.fs,
            events=self._events,
        )
        kw.update(changes)
        return Flight(kw.pop("t"), kw.pop("y"), kw.pop("u"), **kw)

    # ------------------------------------------------------------------ slicing
    def slice_time(self, t_start: float | None = None, t_end: float | None = None) -> Flight:
        """Samples with ``t_start <= t <= t_end`` (seconds on the flight's clock)."""
        lo = -np.inf if t_start is None else t_start
        hi = np.inf if t_end is None else t_end
        i0 = int(np.searchsorted(self.t, lo, side="left"))
        i1 = int(np.searchsorted(self.t, hi, side="right"))
        if i1 - i0 < 1:
            raise FlightDataError(
                f"flight {self.name!r} has no samples between {lo} s and {hi} s "
                f"(it spans {self.t[0]:.6g}..{self.t[-1]:.6g} s)"
            )
        return self._take(slice(i0, i1))

    def between(
        self, start_s: float | None = None, end_s: float | None = None, *, relative: bool = False
    ) -> Flight:
        """The samples with ``start_s <= t <= end_s`` (the CLI's ``--start/--end``).

        Parameters
        ----------
        start_s, end_s : float, optional
            Seconds on the flight's clock (the clock of :attr:`t` and :attr:`events`); None
            leaves that side open.
        relative : bool, default=False
            When True, both are seconds after the flight's first sample ``t[0]``.

        Returns
        -------
        Flight
            ``meta["time_range_s"] = [start, end]`` on the flight's clock (open sides
            are the first/last sample times). The event table is kept whole.

        Raises
        ------
        FlightDataError
            ``start_s > end_s``, or no sample in the range (the message gives the span).
        """
        t0 = float(self.t[0]) if relative else 0.0
        lo = None if start_s is None else float(start_s) + t0
        hi = None if end_s is None else float(end_s) + t0
        if lo is not None and hi is not None and lo > hi:
            raise FlightDataError(
                f"flight {self.name!r}: the start {start_s} s is after the end {end_s} s"
            )
        out = self.slice_time(lo, hi)
        out.meta["time_range_s"] = [float(out.t[0]), float(out.t[-1])]
        return out

    def with_onset(self, rule: Any, *, label: str | None = "auto") -> Flight:
        """A copy with the fault onset and label set from a rule (truth, never a feature).

        Parameters
        ----------
        rule : float or str
            Seconds on the flight's clock, or ``"KIND:PATTERN"`` matched against
            :attr:`events`, e.g. ``"parm:SERVO*_FUNCTION"`` (the first parameter change
            that failed a motor); see :func:`flightdata.find_onset`.
        label : str or None, default="auto"
            ``"auto"``: ``rotor<k>`` for the first motor the rule names, else the motor the
            file name names (:func:`flightdata.label_from_filename`), else the flight's
            own label. A string sets that label; None keeps the flight's label.

        Returns
        -------
        Flight
            ``meta["fault_onset_s"]`` (read by :meth:`windows` for per-window truth),
            ``meta["fault_onset_rule"]``, ``meta["fault_onset_event"]`` (the event text),
            and when motors are known ``meta["fault_rotors"]`` (in failure order) and,
            from events, ``meta["fault_rotor_onsets_s"]``.

        Raises
        ------
        FlightDataError
            See :func:`flightdata.find_onset`.
        """
        return with_onset(self, rule, label)

    def normalised(self, ranges: Mapping[str, Any] | None = None) -> Flight:
        """The flight with inputs on 0..1 (signed commands on -1..1), from their actuator
        ranges: ``u' = (u - offset) / scale``.

        Parameters
        ----------
        ranges : mapping, optional
            ``{channel: (min, max)}`` (or dicts with ``min``, ``max``, ``signed``) that
            override or complete the reader's ``meta["input_range"]`` (ArduPilot
            ``MOT_PWM_MIN/MAX``, else ``RC3_MIN/MAX``, else 1000..2000 us assumed; PX4
            ``PWM_MAIN_MINn/MAXn`` or ``PWM_MIN/MAX``; Crazyflie thrust 0..65535 and
            int16 commands +-32767).

        Returns
        -------
        Flight
            ``meta["input_normalisation"]`` records the map per channel (structure in
            :mod:`flightdata._normalise`, ``schema`` 1), so a model fitted on it can refuse
            raw inputs; ``u_units`` become ``"1"``; ``meta["airborne_threshold"]`` is mapped
            too. Already normalised: returned unchanged.

        Raises
        ------
        FlightDataError
            An input without a known range (the message lists them).
        """
        return normalise_inputs(self, ranges)

    def _take(self, idx: slice) -> Flight:
        return self.replace(t=self.t[idx], y=self.y[idx], u=self.u[idx])

    def select(self, y: Sequence[str] | None = None, u: Sequence[str] | None = None) -> Flight:
        """Keep only the named output and input channels, in the order given.

        Raises
        ------
        FlightDataError
            If a name does not exist; the message lists the channels that do.
        """
        yi = self._indices(y, self.y_names, "y") if y is not None else list(range(self.m))
        ui = self._indices(u, self.u_names, "u") if u is not None else list(range(self.n))
        return self.replace(
            y=self.y[:, yi],
            u=self.u[:, ui],
            y_names=[self.y_names[i] for i in yi],
            u_names=[self.u_names[i] for i in ui],
            y_units=[self.y_units[i] for i in yi],
            u_units=[self.u_units[i] for i in ui],
        )

    def _indices(self, wanted: Sequence[str], names: list[str], what: str) -> list[int]:
        if isinstance(wanted, str):
            wanted = [wanted]
        missing = [w for w in wanted if w not in names]
        if missing:
            raise FlightDataError(
                f"flight {self.name!r} has no {what} channel(s) {missing}; "
                f"its {what} channels are {fmt_list(names)}"
            )
        return [names.index(w) for w in wanted]

    # ------------------------------------------------------------------ resampling
    def resample(
        self,
        fs: float,
        *,
        y_method: str = "linear",
        u_method: str = "linear",
        t_start: float | None = None,
    ) -> Flight:
        """Put outputs and inputs on one uniform time base at ``fs`` Hz.

        Parameters
        ----------
        fs : float
            New sample rate in Hz.
        y_method : {"linear", "nearest", "previous"}, default="linear"
            Interpolation for the outputs. Body rates are continuous signals sampled
            with jitter, so linear interpolation between neighbours is the default.
        u_method : {"linear", "nearest", "previous"}, default="linear"
            Interpolation for the inputs. Motor commands are held between controller
            ticks; ``"previous"`` (zero-order hold) reproduces that exactly when the log
            rate is the controller rate; ``"linear"`` is the default because the logs here
            are decimated snapshots of a faster loop.
        t_start : float, optional
            First grid time; default the flight's first time stamp.

        Returns
        -------
        Flight
            A new flight with ``t = t_start + k / fs`` for every grid point inside the
            original span, ``meta["resampled_from_hz"]`` set.

        Notes
        -----
        Choice: no anti-alias filter is applied when down-sampling; pass a rate at or
        below the log rate, or filter first. Gaps in the log are interpolated across;
        use :meth:`split_at_gaps` first when a log has long dropouts.
        """
        return _resample.resample(self, fs, y_method=y_method, u_method=u_method, t_start=t_start)

    def split_at_gaps(self, max_gap_s: float) -> list[Flight]:
        """Split the flight wherever consecutive samples are more than ``max_gap_s`` apart."""
        return _resample.split_at_gaps(self, max_gap_s)

    # ------------------------------------------------------------------ airborne
    def airborne_segments(
        self,
        *,
        threshold: float | None = None,
        channels: Sequence[str] | None = None,
        trim_s: tuple[float, float] | None = None,
        min_duration_s: float = 1.0,
        method: str = "touchdown",
    ) -> list[Flight]:
        """All airborne segments, in time order, each trimmed at both ends.

        A segment runs from a lift-off (the mean motor command rises above ``threshold``)
        to a touch-down: a ground contact or a landing the log reports in
        :attr:`events`, or every motor at or below ``threshold``. A mean that drops while
        a motor still lifts (a failed motor, a descent) does not end it. The rules, and
        where a segment ends, are in :mod:`flightdata._airborne`.

        Parameters
        ----------
        threshold : float, optional
            Airborne threshold on the mean motor command, in the channels' units.
            Default ``meta["airborne_threshold"]`` (set by each reader: ArduPilot
            1400 us on mean RCOU C1..C4; Crazyflie ``cmd_thrust > 0``; PX4 on the
            normalised motor output), else 0.
        channels : sequence of str, optional
            Motor channels among ``u_names``; default ``meta["motor_channels"]``, else all
            inputs.
        trim_s : (float, float), optional
            Seconds dropped after each take-off and before each touchdown to keep the
            steady part. Default ``meta["airborne_trim_s"]``, else ``(0, 0)``.
        min_duration_s : float, default=1.0
            Segments shorter than this after trimming are dropped.
        method : {"touchdown", "threshold"}, default="touchdown"
            ``"threshold"``: the earlier test, every run of samples with the mean above
            ``threshold`` (ends whenever the mean drops, e.g. when a motor fails).

        Returns
        -------
        list of Flight
            Each with ``meta["airborne"] = [lift-off, end]`` (s, before trimming),
            ``meta["airborne_end_by"]`` (``"landing"``, ``"ground_contact"``, ``"log_end"``
            or ``"threshold"``) and ``meta["airborne_touchdown_s"]`` (the touch-down
            evidence, or None).

        Notes
        -----
        Choice: the tail trim is not applied to a segment that ends in a ground contact:
        there is no landing approach to remove, and the seconds before the contact are
        the fault under study (on ArduPilot SITL logs the quadcopter hits the ground
        2-3 s after a motor fails, within the 3 s tail trim).

        Raises
        ------
        FlightDataError
            If no segment remains (the flight never leaves the ground).
        """
        return airborne_segments(
            self,
            threshold=threshold,
            channels=channels,
            trim_s=trim_s,
            min_duration_s=min_duration_s,
            method=method,
        )

    def airborne(self, **kwargs: Any) -> Flight:
        """The longest airborne segment, trimmed to its steady part.

        Takes the same keyword arguments as :meth:`airborne_segments`.
        """
        segments = self.airborne_segments(**kwargs)
        return max(segments, key=lambda s: s.duration_s)

    # ------------------------------------------------------------------ windows
    def window_array(self, length_s: float, step_s: float | None = None) -> Windows:
        """All full windows at once, as arrays (no copy of the samples).

        Parameters
        ----------
        length_s : float
            Window length in seconds; ``L = round(length_s * fs)`` samples.
        step_s : float, optional
            Step between window starts in seconds; default ``length_s`` (no overlap).

        Returns
        -------
        Windows
            ``y`` of shape (W, L, m), ``u`` of shape (W, L, n), ``t_start``, ``t_end``,
            ``labels`` (per-window truth). W is 0 when the flight is shorter than one window.

        Notes
        -----
        Choice: when ``meta["fault_onset_s"]`` is set, a window's truth is the flight's
        fault label if the window ends at or after the onset (it holds faulty samples),
        else ``"healthy"``.
        """
        return _windows.window_array(self, length_s, step_s)

    def windows(self, length_s: float = 1.0, step_s: float | None = None) -> Iterator[Flight]:
        """Iterate over full windows as :class:`Flight` objects (see :meth:`window_array`).

        Each window's ``label`` is its truth, as in :meth:`window_array`: with
        ``meta["fault_onset_s"]`` set, windows ending before the onset are ``"healthy"``.
        """
        return _windows.iter_windows(self, length_s, step_s)

    # ------------------------------------------------------------------ pandas
    def to_pandas(self) -> pd.DataFrame:
        """A DataFrame with column ``t`` then the y and u channels; names, units, label and
        meta are kept in ``DataFrame.attrs`` so :meth:`from_pandas` restores them.

        Raises
        ------
        FlightDataError
            If a channel is named ``"t"`` (it would overwrite the time column).
        """
        return _dataframe.to_pandas(self)

    @classmethod
    def from_pandas(
        cls,
        df: pd.DataFrame,
        *,
        y: Sequence[str] | None = None,
        u: Sequence[str] | None = None,
        t: str = "t",
        label: str | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> Flight:
        """Build a flight from a DataFrame.

        Parameters
        ----------
        df : DataFrame
            One row per sample. Column ``t`` (seconds) and the channels.
        y, u : sequence of str, optional
            Output and input columns. Default: ``df.attrs["y_names"]`` / ``["u_names"]``
            (as written by :meth:`to_pandas`).
        t : str, default="t"
            Name of the time column.
        label, meta : optional
            Override the label and meta stored in ``df.attrs``.

        Notes
        -----
        ``df.attrs["events"]`` (rows as written by :meth:`to_pandas`) restores
        :attr:`events`, so CSV and Parquet files written by this toolkit keep them.
        """
        return _dataframe.from_pandas(cls, df, y=y, u=u, t=t, label=label, meta=meta)
