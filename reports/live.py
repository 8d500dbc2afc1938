"""Live monitoring (``fdi watch``): MAVLink messages in, one decision per window out.

The loop: receive a message (pymavlink), map it to the detector's channels
(:class:`flightdata.logs._mavlink.ChannelMap`), push it into a
:class:`detect._stream.WindowStream`, and decide each window the moment it is complete
with ``detector.decide_batch`` (the code :func:`detect.monitor` runs over a log, window
by window as it would fly), printing one line per decision and an alarm line when the
decision turns to a fault. A detector that names a rotor (``extras["rotor"]``) has it on
each faulty line, and a ``rotor at ...`` line when the name changes during an alarm: the
first faulty window after a motor fails may hold one sample of the fault, too few for
the stuck-actuator rule of :class:`detect.MotorBalanceDetector` (``stuck_s``), so the
name it gives is provisional. Whatever happens to the stream (gaps, reordering, a restart,
a rate change, silence) is one line, never an exception.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["WATCH_COLUMNS", "WatchSummary", "AirborneGate", "watch"]

#: Columns of the ``--out`` CSV, one row per decided window.
WATCH_COLUMNS = (
    "time_s",
    "t_start",
    "decision",
    "statistic",
    "threshold",
    "p_value",
    "rotor",
    "latency_ms",
)


@dataclass
class WatchSummary:
    """What a watch did.

    Attributes
    ----------
    windows : int
        Windows decided.
    alarms : list of float
        Stream time of each alarm (a decision turning from healthy to a fault), s.
    latency_ms : list of float
        Per decision: from the arrival of the window's last sample to its printed line.
    cpu_ms : list of float
        The same span in CPU time of this thread (what the code costs, without the
        waits a loaded machine adds).
    events : dict of str to int
        Count of each stream event kind (``gap``, ``reorder``, ``restart`` ...).
    stopped : str
        Why the watch ended.
    rows : list of dict
        The decided rows (the CSV's columns).
    """

    windows: int = 0
    alarms: list[float] = field(default_factory=list)
    latency_ms: list[float] = field(default_factory=list)
    cpu_ms: list[float] = field(default_factory=list)
    events: dict[str, int] = field(default_factory=dict)
    stopped: str = ""
    rows: list[dict[str, Any]] = field(default_factory=list)


class AirborneGate:
    """Decide only airborne windows: the reader's lift-off / touch-down rule, applied live.

    Lift-off is the first grid sample whose mean motor command exceeds ``threshold``;
    touch-down the first after it whose every motor command is at or below it (the motors
    idle: the rule of :func:`flightdata._airborne.airborne_runs` for logs without a land
    detector, since a live stream carries none). Windows are decided from ``lead_s`` after
    lift-off (the part :meth:`flightdata.Flight.airborne` trims) until the touch-down, so
    the detector sees what it was fitted on (take-off transients are not a fault).

    Choice: a mean command below ``threshold`` while some motor still lifts does not end
    the flight, as in the reader. A failed motor drops the mean: a quadcopter whose motor
    fails at hover holds the failed one at its new value and the opposite one near idle
    (ArduPilot SITL ``quad-plus/m3.bin``: 1000 and 1150 us, mean 1311 us, while the
    other two lift at 1530-1700 us), exactly the windows the detector is there for. Live
    there is no look-ahead to the flare, so the windows of a landing are decided until the
    motors idle (the reader trims a landing back to where the flare starts).

    Parameters
    ----------
    motors : list of int
        Columns of the window's ``u`` that are motor commands.
    threshold : float
        Lifting mean command, in the commands' units (1400 us for ArduPilot RCOU).
    lead_s : float
        Seconds after lift-off before the first decision.
    """

    def __init__(self, motors: list[int], threshold: float, lead_s: float) -> None:
        self.motors, self.threshold, self.lead_s = motors, float(threshold), float(lead_s)
        self.reset()

    def reset(self) -> None:
        """Forget lift-off (a new flight)."""
        self.liftoff: float | None = None
        self._last_t = -math.inf

    def update(self, t: np.ndarray, u: np.ndarray) -> list[str]:
        """Feed a window's samples (only those not seen before count); return lines."""
        lines = []
        new = t > self._last_t
        if not new.any():
            return lines
        motors = u[new][:, self.motors]
        above = motors.mean(axis=1) > self.threshold
        idle = motors.max(axis=1) <= self.threshold
        for ti, a, i in zip(t[new].tolist(), above.tolist(), idle.tolist()):
            if a and self.liftoff is None:
                self.liftoff = ti
                lines.append(
                    f"airborne at {ti:.3f} s (mean motor command > {self.threshold:g}); "
                    f"deciding from {ti + self.lead_s:.3f} s"
                )
            elif i and self.liftoff is not None:
                self.liftoff = None
                lines.append(
                    f"on the ground at {ti:.3f} s (every motor command <= {self.threshold:g}): "
                    "not deciding until lift-off"
                )
        self._last_t = float(t[-1])
        return lines

    def open(self, t_start: float) -> bool:
        """Whether a window starting at ``t_start`` is decided."""
        return self.liftoff is not None and t_start >= self.liftoff + self.lead_s - 1e-9


def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.4g}"


def watch(
    conn: Any,
    detector: Any,
    *,
    emit: Callable[[str], None] = print,
    out: str | Path | None = None,
    timeout_s: float | None = None,
    max_windows: int | None = None,
    stall_s: float = 2.0,
    max_gap_s: float | None = None,
    gate: AirborneGate | None | str = "auto",
    keep_rows: bool = True,
) -> WatchSummary:
    """Watch a MAVLink connection with a fitted detector until told to stop.

    Parameters
    ----------
    conn : pymavlink connection
        From :func:`flightdata.logs._mavlink.open_connection` (anything with
        ``recv_match(blocking=True, timeout=...)``).
    detector : Detector
        Fitted (e.g. :func:`detect.load_detector`).
    emit : callable, default=print
        Called with every line (decisions, alarms, stream events).
    out : str or Path, optional
        CSV of the decided rows (:data:`WATCH_COLUMNS`), each row flushed as it comes.
    timeout_s : float, optional
        Stop after this long without a message (default: never).
    max_windows : int, optional
        Stop after this many decisions.
    stall_s : float, default=2.0
        Say so after this long without a message (and again when data resumes).
    max_gap_s : float, optional
        See :class:`detect._stream.WindowStream`.
    gate : AirborneGate, None or "auto"
        ``"auto"``: the reader's airborne rule for RCOU motor channels (1400 us, 5 s
        lead), none for other channels; None decides every window.

    Returns
    -------
    WatchSummary
    """
    from detect._persist import detector_channels
    from detect._stream import StreamEvent, WindowStream
    from flightdata.logs._mavlink import AIRBORNE, ChannelMap

    ch = detector_channels(detector)
    names = ch["y_names"] + ch["u_names"]
    cmap = ChannelMap(names)
    stream = WindowStream(
        ch["y_names"], ch["u_names"], ch["fs"], ch["window_s"], ch["step_s"], max_gap_s=max_gap_s
    )
    if gate == "auto":
        motors = [i for i, n in enumerate(ch["u_names"]) if n.startswith("RCOU.")]
        gate = AirborneGate(motors, *AIRBORNE["RCOU"]) if motors else None
    summary = WatchSummary()
    detector.reset()
    fh = None
    writer = None
    if out is not None:
        fh = open(out, "w", newline="", encoding="utf-8")
        writer = csv.DictWriter(fh, fieldnames=list(WATCH_COLUMNS))
        writer.writeheader()
        fh.flush()
    emit(
        f"watching {len(names)} channels at {ch['fs']:.4g} Hz, windows of {ch['window_s']:g} s "
        f"every {ch['step_s']:g} s, {detector!r}"
        + ("" if gate is None else f"; deciding airborne windows only ({gate.lead_s:g} s lead)")
    )
    last_msg = time.monotonic()
    stalled = False
    faulty = False
    named = None  # the rotor named by the last faulty window of the current alarm
    types = cmap.types
    try:
        while True:
            if max_windows is not None and summary.windows >= max_windows:
                summary.stopped = f"{summary.windows} windows decided (--max-windows)"
                break
            msg = conn.recv_match(type=types, blocking=True, timeout=0.2)
            now = time.monotonic()
            if msg is None:
                idle = now - last_msg
                if timeout_s is not None and idle >= timeout_s:
                    summary.stopped = f"no data for {timeout_s:g} s (--timeout)"
                    break
                if not stalled and idle >= stall_s:
                    stalled = True
                    emit(f"no data for {idle:.1f} s (sender stopped?); waiting")
                continue
            received = time.perf_counter()
            received_cpu = time.thread_time()
            if stalled:
                emit(f"data again after {now - last_msg:.1f} s")
                stalled = False
            last_msg = now
            sample, lines = cmap.sample(msg)
            for line in lines:
                emit(line)
            if sample is None:
                continue
            for item in stream.push(
                sample.t, sample.values, source=sample.source, received=received
            ):
                if isinstance(item, StreamEvent):
                    summary.events[item.kind] = summary.events.get(item.kind, 0) + 1
                    emit(f"stream: {item.message}")
                    if item.kind == "restart":
                        detector.reset()
                        faulty, named = False, None
                        if gate is not None:
                            gate.reset()
                    continue
                w = item.windows
                if gate is not None:
                    tt = w.t_start[0] + np.arange(w.length) / w.fs
                    for line in gate.update(tt, w.u[0]):
                        emit(line)
                    if not gate.open(float(w.t_start[0])):
                        continue
                d = detector.decide_batch(w)[0]
                t_end = float(w.t_end[0])
                rotor = d.extras.get("rotor") if d.is_fault else None
                line = (
                    f"{t_end:10.3f} s  {d.label:<8s} statistic {_fmt(d.statistic):>10s}  "
                    f"threshold {_fmt(d.threshold):>10s}"
                ) + ("" if rotor is None else f"  rotor {rotor}")
                emit(line)
                if d.is_fault and not faulty:
                    what = d.label + (f", rotor {rotor}" if rotor is not None else "")
                    emit(
                        f"ALARM at {t_end:.3f} s: {what}: statistic {_fmt(d.statistic)} > "
                        f"threshold {_fmt(d.threshold)}"
                    )
                    summary.alarms.append(t_end)
                elif rotor is not None and named is not None and rotor != named:
                    how = " (stuck actuator)" if d.extras.get("mode") == "stuck" else ""
                    emit(f"rotor at {t_end:.3f} s: {rotor}{how}, was {named}")
                faulty = d.is_fault
                named = rotor
                lat = 1e3 * (time.perf_counter() - item.received)
                summary.cpu_ms.append(1e3 * (time.thread_time() - received_cpu))
                row = {
                    "time_s": t_end,
                    "t_start": float(w.t_start[0]),
                    "decision": d.label,
                    "statistic": d.statistic,
                    "threshold": d.threshold,
                    "p_value": d.p_value,
                    "rotor": "" if rotor is None else rotor,
                    "latency_ms": round(lat, 4),
                }
                if writer is not None:
                    writer.writerow(row)
                    fh.flush()
                summary.windows += 1
                summary.latency_ms.append(lat)
                if keep_rows:
                    summary.rows.append(row)
    finally:
        if fh is not None:
            fh.close()
    return summary
