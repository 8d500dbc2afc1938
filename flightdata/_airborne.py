"""Lift-off and touch-down: the airborne runs of a flight, from its motors and events.

Used by :meth:`Flight.airborne_segments`. A flight starts on the ground.

- **Lift-off**: the mean of the motor commands rises above the airborne threshold (the
  reader's ``meta["airborne_threshold"]``: lifting thrust; ArduPilot 1400 us, Crazyflie
  ``cmd_thrust > 0``).
- **Touch-down**: the first, after the lift-off, of

  - a *ground contact* in the log: a text message ``SIM Hit ground`` (ArduPilot SITL) or an
    ``ERR`` ``CRASH_CHECK`` code 1 (ArduPilot's crash detector);
  - a *landing* in the log: ``EV`` ``LAND_COMPLETE_MAYBE`` / ``LAND_COMPLETE`` /
    ``DISARMED``, an ``ARM`` or PX4 disarm, PX4's land detector saying ``landed``;
  - a *landing* by the motors, only in logs without a land detector (no ArduPilot ``EV``
    and no PX4 ``landed`` rows: CSV files, simulated flights, Crazyflie logs): every motor
    command at or below the threshold (the motors idle; one failed motor does not make
    the others idle). Where the autopilot logs its land detector, idle motors are not a
    touch-down: with two motors failed, a quadcopter falls with all four at idle.

A mean command that drops below the threshold while some motor still lifts (a motor
failed and the others compensate, or a descent) does **not** end the run.

Choice: a run that ends in a landing ends where the flare starts: at the end of the last
stretch of at least 1 s with the mean above the threshold before the touch-down (shorter
returns above it during the flare belong to the landing). That is the end the plain
threshold test gives on a normal landing, so the manifest's ``airborne_*`` columns hold;
a run that ends in a ground contact ends at the contact (what comes before it is the
fault being studied, not a landing); a run with no touch-down ends at the last sample.
After a touch-down, the next lift-off needs the mean to fall to or below the threshold
and rise again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ._errors import FlightDataError

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = [
    "AirborneRun",
    "airborne_runs",
    "airborne_segments",
    "threshold_runs",
    "touchdown_times",
]

_LANDING_EVENTS = ("LAND_COMPLETE_MAYBE", "LAND_COMPLETE", "DISARMED")
# Returns above the threshold shorter than this during a landing flare belong to the flare.
_FLARE_BUMP_S = 1.0


@dataclass(frozen=True)
class AirborneRun:
    """One airborne run: sample indices ``start..end`` (inclusive) and how it ended.

    ``end_by`` is ``"landing"``, ``"ground_contact"``, ``"log_end"`` or, for
    :func:`threshold_runs`, ``"threshold"``; ``touchdown_s`` the time of the touch-down
    evidence (None at the end of the log).
    """

    start: int
    end: int
    end_by: str
    touchdown_s: float | None = None


def touchdown_times(events: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Times of ground contacts and of landings in an event table (see module notes)."""
    kind, name = events["kind"].to_numpy(), events["name"].to_numpy()
    text = events["text"].str.lower().to_numpy() if len(events) else np.zeros(0, object)
    t = events["time"].to_numpy()
    value = events["value"].to_numpy()
    contact = ((kind == "message") & np.array([s.startswith("sim hit ground") for s in text],
                                                dtype=bool)) | (
        (kind == "error") & (name == "CRASH_CHECK") & (value == 1)
    )  # fmt: skip
    landing = (
        ((kind == "event") & np.isin(name, _LANDING_EVENTS))
        | ((kind == "arming") & (name == "disarmed"))
        | ((kind == "landed") & (name == "landed"))
    )
    return np.sort(t[contact]), np.sort(t[landing])


def threshold_runs(t: np.ndarray, above: np.ndarray) -> list[AirborneRun]:
    """Runs of consecutive samples with ``above`` True (the plain threshold test)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], above.astype(np.int8), [0]])))
    return [AirborneRun(int(a), int(b) - 1, "threshold") for a, b in zip(edges[0::2], edges[1::2])]


def _first_after(times: np.ndarray, t0: float) -> float:
    i = int(np.searchsorted(times, t0, side="right"))
    return float(times[i]) if i < times.size else np.inf


def _flare_start(t: np.ndarray, above: np.ndarray, a: int, stop: int) -> int:
    """Last sample of the last stretch above the threshold lasting >= _FLARE_BUMP_S in
    ``a..stop-1`` (the first stretch, which starts at the lift-off ``a``, always counts)."""
    runs = threshold_runs(t[a:stop], above[a:stop])
    long = [r for r in runs if r.start == 0 or t[a + r.end] - t[a + r.start] >= _FLARE_BUMP_S]
    return a + long[-1].end


def airborne_runs(
    t: np.ndarray, motors: np.ndarray, threshold: float, events: pd.DataFrame
) -> list[AirborneRun]:
    """Airborne runs by the lift-off / touch-down test of the module notes.

    Parameters
    ----------
    t : ndarray of shape (N,)
        Sample times, s.
    motors : ndarray of shape (N, k)
        Motor commands, in the threshold's units.
    threshold : float
        Lift-off when the mean command exceeds it; the motors idle when every command is
        at or below it (a touch-down only in logs without a land detector).
    events : DataFrame
        The flight's event table (:attr:`Flight.events`).

    Returns
    -------
    list of AirborneRun
        In time order.
    """
    above = motors.mean(axis=1) > threshold
    detector = bool(np.isin(events["kind"].to_numpy(), ("event", "landed")).any())
    idle_t = np.zeros(0) if detector else t[motors.max(axis=1) <= threshold]
    contacts, landings = touchdown_times(events)
    N = t.size
    runs: list[AirborneRun] = []
    i = 0
    while i < N:
        nxt = np.flatnonzero(above[i:])
        if nxt.size == 0:
            break
        a = i + int(nxt[0])
        t_contact = _first_after(contacts, t[a])
        t_land = min(_first_after(landings, t[a]), _first_after(idle_t, t[a]))
        if np.isfinite(t_contact) and t_contact <= t_land:
            end = max(a, int(np.searchsorted(t, t_contact, side="right")) - 1)
            runs.append(AirborneRun(a, end, "ground_contact", t_contact))
            td = t_contact
        elif np.isfinite(t_land):
            stop = int(np.searchsorted(t, t_land, side="left"))
            end = _flare_start(t, above, a, stop)
            runs.append(AirborneRun(a, end, "landing", t_land))
            td = t_land
        else:
            runs.append(AirborneRun(a, N - 1, "log_end"))
            break
        # re-arm: the mean must fall to or below the threshold after the touch-down
        j = int(np.searchsorted(t, td, side="right"))
        low = np.flatnonzero(~above[j:])
        if low.size == 0:
            break
        i = j + int(low[0])
    return runs


def _fmt_list(names: Sequence[str]) -> str:
    return "[" + ", ".join(repr(n) for n in sorted(names)) + "]"


def _longest_run(mask: np.ndarray) -> int:
    if not mask.any():
        return 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return int(np.max(edges[1::2] - edges[0::2]))


def airborne_segments(
    flight: Flight,
    *,
    threshold: float | None,
    channels: Sequence[str] | None,
    trim_s: tuple[float, float] | None,
    min_duration_s: float,
    method: str,
) -> list[Flight]:
    """:meth:`Flight.airborne_segments` (see there)."""
    if flight.n == 0:
        raise FlightDataError(
            f"flight {flight.name!r} has no inputs, so its airborne part cannot be found "
            "from motor outputs; slice it with slice_time() instead"
        )
    if channels is None:
        channels = flight.meta.get("motor_channels") or flight.u_names
    missing = [c for c in channels if c not in flight.u_names]
    if missing:
        raise FlightDataError(
            f"flight {flight.name!r}: the motor channels {missing} used to find the airborne "
            f"part are not among its inputs {_fmt_list(flight.u_names)} (dropped by "
            "select()?); call airborne() before select(), or pass channels=[...]"
        )
    idx = [flight.u_names.index(c) for c in channels]
    if threshold is None:
        threshold = float(flight.meta.get("airborne_threshold", 0.0))
    lead, tail = trim_s if trim_s is not None else flight.meta.get("airborne_trim_s", (0, 0))
    motors = flight.u[:, idx]
    on = motors.mean(axis=1) > threshold
    if method == "touchdown":
        runs = airborne_runs(flight.t, motors, threshold, flight._events.frame)
    elif method == "threshold":
        runs = threshold_runs(flight.t, on)
    else:
        raise FlightDataError(
            "parameter 'method' of Flight.airborne_segments must be one of "
            f"['threshold', 'touchdown'], got {method!r}"
        )
    segments = []
    for r in runs:
        cut = 0.0 if r.end_by == "ground_contact" else tail
        t0, t1 = flight.t[r.start] + lead, flight.t[r.end] - cut
        if t1 - t0 >= min_duration_s:
            seg = flight.slice_time(t0, t1)
            seg.meta["airborne"] = [float(flight.t[r.start]), float(flight.t[r.end])]
            seg.meta["airborne_end_by"] = r.end_by
            seg.meta["airborne_touchdown_s"] = r.touchdown_s
            segments.append(seg)
    if not segments:
        chan = ", ".join(channels)
        raise FlightDataError(
            f"flight {flight.name!r} never stays airborne for {min_duration_s} s: the mean of "
            f"[{chan}] exceeds {threshold} for at most "
            f"{_longest_run(on) / flight.fs:.3g} s (after trimming {lead} s + {tail} s); "
            "pass a lower threshold or check that this log contains a flight"
        )
    return segments
