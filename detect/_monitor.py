"""Online monitoring: run a fitted detector window by window over one flight."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from flightdata import DetectionError, Flight, Windows

from ._base import Detector, check_is_fitted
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
)


def _window(w: Windows, i: int) -> Windows:
    """Window ``i`` of a batch as a batch of one (no Flight object, no copy)."""
    return Windows(
        y=w.y[i : i + 1],
        u=w.u[i : i + 1],
        t_start=w.t_start[i : i + 1],
        t_end=w.t_end[i : i + 1],
        fs=w.fs,
        y_names=w.y_names,
        u_names=w.u_names,
        labels=w.labels[i : i + 1],
        flight=w.flight,
    )


def monitor(
    detector: Detector, flight: Flight, window_s: float = 1.0, step_s: float = 1.0
) -> pd.DataFrame:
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

    Returns
    -------
    pandas.DataFrame
        One row per window, columns :data:`TIMELINE_COLUMNS`: ``t_start``, ``t_end``
        (seconds, the flight's clock), ``decision`` (``"healthy"`` or a fault label),
        ``statistic``, ``threshold``, ``p_value``, ``truth`` (per-window ground truth
        from the flight's label and ``meta["fault_onset_s"]``, None when unknown) and
        ``seconds`` (wall time per decision). ``attrs`` holds ``detector``, ``flight``,
        ``window_s``, ``step_s`` and ``fault_onset_s`` (or None).

    Raises
    ------
    DetectionError
        If the detector is not a :class:`Detector`, the flight is shorter than one
        window, or the windows do not fit the detector.
    NotFittedError
        If the detector is not fitted.

    Notes
    -----
    Sequential detectors (``detector.sequential``, e.g. SPRT and CUSUM) are reset at
    the flight's start and fed one window at a time, in order; ``seconds`` is each
    window's own decision time. Memoryless detectors decide all windows in one
    ``decide_batch`` call (vectorised) and ``seconds`` is the batch time divided by the
    number of windows.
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
    check_is_fitted(detector)
    windows = flight.window_array(window_s, step_s)
    W = len(windows)
    if W == 0:
        raise DetectionError(
            f"flight {flight.name!r} lasts {flight.duration_s:.3g} s, shorter than one window "
            f"of {window_s} s; pass a shorter window_s"
        )
    if detector.sequential:
        detector.reset()
        decisions, seconds = [], np.empty(W)
        for i in range(W):
            t0 = time.perf_counter()
            decisions.extend(detector.decide_batch(_window(windows, i)))
            seconds[i] = time.perf_counter() - t0
    else:
        t0 = time.perf_counter()
        decisions = detector.decide_batch(windows)
        seconds = np.full(W, (time.perf_counter() - t0) / W)
    df = pd.DataFrame(
        {
            "t_start": np.asarray(windows.t_start, dtype=np.float64),
            "t_end": np.asarray(windows.t_end, dtype=np.float64),
            "decision": [d.label for d in decisions],
            "statistic": [d.statistic for d in decisions],
            "threshold": [d.threshold for d in decisions],
            "p_value": [d.p_value for d in decisions],
            "truth": list(windows.labels),
            "seconds": seconds,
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
    )
    return df
