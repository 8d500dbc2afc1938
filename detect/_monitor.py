"""Online monitoring: run a fitted detector window by window over one flight."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from flightdata import DetectionError, Flight, Windows

from ._base import Detector, check_is_fitted
from ._delay import flight_outcome
from ._plots import Timeline
from ._validation import check_positive

__all__ = ["monitor", "TIMELINE_COLUMNS"]

#: Columns of the DataFrame :func:`monitor` returns, in order.
TIMELINE_COLUMNS = (
    "t_start",
    "t_end",
    "decision",
    "statistic",
    "threshold",
    "p_value",
    "truth",
    "seconds",
    "latency_s",
)

#: Windows :func:`monitor` decides alone, by default, to measure the live latency.
LATENCY_WINDOWS = 5


def monitor(
    detector: Detector,
    flight: Flight,
    window_s: float = 1.0,
    step_s: float = 1.0,
    *,
    latency_windows: int | None = LATENCY_WINDOWS,
    channel_map: Mapping[str, str] | None = None,
) -> Timeline:
    """Run a fitted detector over a flight, one decision per window, as it would fly.

    Parameters
    ----------
    detector : Detector
        A fitted detector (statistical or learned).
    flight : Flight
        The flight to monitor, uniformly sampled, with the detector's channels.
    window_s : float, default=1.0
        Window length in seconds.
    step_s : float, default=1.0
        Step between window starts in seconds (``< window_s`` overlaps windows).
    latency_windows : int or None, default=5
        How many windows, spread evenly over the flight, are also decided alone to
        measure ``latency_s``; ``None`` measures every window, 0 none.
    channel_map : mapping of str to str, optional
        ``{flight channel name: model channel name}`` for a log that names the model's
        signals differently. Channels are matched to the detector's healthy model **by
        name** (:meth:`Detector.check_flight`): a permutation is reordered, a flight with
        other channels, another motor count or another sample rate is refused.

    Returns
    -------
    pandas.DataFrame
        One row per window, columns :data:`TIMELINE_COLUMNS`: ``t_start``, ``t_end``
        (seconds, the flight's clock), ``decision`` (``"healthy"`` or a fault label),
        ``statistic``, ``threshold``, ``p_value``, ``truth`` (per-window ground truth
        from the flight's label and ``meta["fault_onset_s"]``, None when unknown),
        ``seconds`` (the window's share of the batch: wall time of deciding the whole
        flight in one call, divided by the number of windows) and ``latency_s`` (wall
        time of deciding this window alone, as a live monitor waits for it; NaN for the
        windows not measured). ``attrs`` holds ``detector``, ``flight``, ``window_s``,
        ``step_s``, ``fault_onset_s`` (or None), ``batch_s`` (the whole batch),
        ``latency_s`` (median of the measured latencies, NaN when none) and
        ``flight_summary``: the flight's first alarm, alarms before the onset, delay after
        it and whether it was missed, a dict with the columns of
        :func:`detect.flight_summary` (which gives the same as a table).

    Raises
    ------
    DetectionError
        If the detector is not a :class:`Detector`, the flight is shorter than one
        window, the windows do not fit the detector, or the flight does not match the
        healthy model (one line naming the difference).
    NotFittedError
        If the detector is not fitted.

    Notes
    -----
    Every detector decides all windows in one ``decide_batch`` call (vectorised across
    windows); sequential detectors (``detector.sequential``, e.g. SPRT and CUSUM) are
    reset at the flight's start and carry their state from window to window inside
    that call, exactly as when fed one window at a time.

    Choice: two times per window. ``seconds`` is the throughput of an offline run (a
    whole log at once); it understates what a live user waits for each window, which
    pays the per-call overheads alone (5 to 40 times more for the detectors here).
    ``latency_s`` measures that: ``latency_windows`` windows are decided one per call
    (``decide_batch`` of a batch of one, sequential detectors in flight order from a
    reset state) before the batch run, each timed on its own.
    """
    if not isinstance(detector, Detector):
        raise DetectionError(
            f"monitor needs a fitted Detector (e.g. ChiSquareDetector), got "
            f"{type(detector).__name__}"
        )
    if not isinstance(flight, Flight):
        raise DetectionError(f"monitor needs a Flight to monitor, got {type(flight).__name__}")
    check_positive(window_s, "window_s", owner="monitor")
    check_positive(step_s, "step_s", owner="monitor")
    if latency_windows is not None and (
        isinstance(latency_windows, bool)
        or not isinstance(latency_windows, int | np.integer)
        or latency_windows < 0
    ):
        raise DetectionError(
            "parameter 'latency_windows' of monitor must be a whole number >= 0 or None, "
            f"got {latency_windows!r}; pass e.g. 5"
        )
    check_is_fitted(detector)
    flight = detector.check_flight(flight, channel_map)
    windows = flight.window_array(window_s, step_s)
    W = len(windows)
    if W == 0:
        raise DetectionError(
            f"flight {flight.name!r} lasts {flight.duration_s:.3g} s, shorter than one window "
            f"of {window_s} s; pass a shorter window_s"
        )
    latency = _live_latency(detector, windows, latency_windows)
    detector.reset()
    t0 = time.perf_counter()
    decisions = detector.decide_batch(windows)
    batch_s = time.perf_counter() - t0
    df = pd.DataFrame(
        {
            "t_start": np.asarray(windows.t_start, dtype=np.float64),
            "t_end": np.asarray(windows.t_end, dtype=np.float64),
            "decision": [d.label for d in decisions],
            "statistic": [d.statistic for d in decisions],
            "threshold": [d.threshold for d in decisions],
            "p_value": [d.p_value for d in decisions],
            "truth": list(windows.labels),
            "seconds": np.full(W, batch_s / W),
            "latency_s": latency,
        },
        columns=list(TIMELINE_COLUMNS),
    )
    onset = flight.meta.get("fault_onset_s")
    df.attrs.update(
        detector=repr(detector),
        flight=flight.name,
        window_s=float(window_s),
        step_s=float(step_s),
        fault_onset_s=None if onset is None else float(onset),
        batch_s=batch_s,
        latency_s=float(np.nanmedian(latency)) if np.isfinite(latency).any() else math.nan,
    )
    outcome = flight_outcome(df["t_end"], df["decision"], df.attrs["fault_onset_s"])
    df.attrs["flight_summary"] = {"flight": flight.name, **outcome}
    out = Timeline(df)
    out.attrs.update(df.attrs)
    return out


def _live_latency(detector: Detector, windows: Windows, n: int | None) -> np.ndarray:
    """Wall time of deciding windows one per call (``n`` of them, evenly spread; all
    when None), NaN for the others; sequential detectors start from a reset state."""
    W = len(windows)
    out = np.full(W, math.nan)
    pick = np.arange(W) if n is None else np.unique(np.linspace(0, W - 1, min(n, W)).round())
    detector.reset()
    for i in pick.astype(int).tolist():
        one = windows.batch_of(i)
        t0 = time.perf_counter()
        detector.decide_batch(one)
        out[i] = time.perf_counter() - t0
    return out
