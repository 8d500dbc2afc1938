"""Fault onset and labels from a rule, the way a flight-test report states them.

A rule is either a number of seconds on the flight's clock (``76.15``, ``"76.15"``) or
``"KIND:PATTERN"``: the first row of :attr:`Flight.events` of that kind whose name (the
text, for messages) matches the shell-style ``PATTERN`` (case-insensitive):

=========================================  =============================================
rule                                       onset
=========================================  =============================================
``"parm:SERVO*_FUNCTION"``                 first parameter change of any SERVOn_FUNCTION
                                           (how ArduPilot SITL test scripts fail motor n)
``"msg:Potential Thrust Loss*"``           first text message starting so
``"event:LAND_COMPLETE"``, ``"mode:LAND"``  first such EV / mode change
``76.15``                                  76.15 s on the clock of ``Flight.t``
=========================================  =============================================

Kinds: ``param`` (or ``parm``), ``message`` (``msg``), ``event`` (``ev``), ``error``
(``err``), ``mode``, ``arming``, ``nav_state``, ``landed``. The events are truth, for labels
and reports; detectors never read them.
"""

from __future__ import annotations

import copy
import fnmatch
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._errors import FlightDataError

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = ["Onset", "find_onset", "label_from_filename", "rotors_from_filename", "with_onset"]

_KINDS = {
    "param": "param", "parm": "param", "message": "message", "msg": "message",
    "event": "event", "ev": "event", "error": "error", "err": "error", "mode": "mode",
    "arming": "arming", "nav_state": "nav_state", "landed": "landed",
}  # fmt: skip
# ArduPilot SERVOn_FUNCTION values of motors 1..12 (33..40 motors 1-8, 82..85 motors 9-12)
_MOTOR_FUNCTIONS = {**{33 + k: k + 1 for k in range(8)}, **{82 + k: k + 9 for k in range(4)}}
_SERVO = re.compile(r"^SERVO(\d+)_FUNCTION$", re.IGNORECASE)
_MOTORS_IN_NAME = re.compile(r"^(?:m\d+)+$", re.IGNORECASE)


@dataclass(frozen=True)
class Onset:
    """A fault onset found by a rule.

    Attributes
    ----------
    time_s : float
        Onset, seconds on the flight's clock.
    rule : str
        The rule, as given.
    rotors : tuple of int
        Motors the rule names, in the order they failed (1-based, the autopilot's motor
        numbers); empty when the rule names none (seconds, messages, modes...).
    rotor_times_s : tuple of float
        When each of ``rotors`` failed.
    text : str
        The event that gave the onset (``""`` for an explicit time).
    """

    time_s: float
    rule: str
    rotors: tuple[int, ...] = ()
    rotor_times_s: tuple[float, ...] = ()
    text: str = ""
    _kind: str = field(default="", repr=False)


def _seconds(rule: Any) -> float | None:
    if isinstance(rule, (int, float, np.floating, np.integer)) and not isinstance(rule, bool):
        return float(rule)
    if isinstance(rule, str):
        try:
            return float(rule)
        except ValueError:
            return None
    return None


def find_onset(flight: Flight, rule: Any) -> Onset:
    """The fault onset of ``flight`` by ``rule`` (see the module table).

    Parameters
    ----------
    flight : Flight
        Its :attr:`~Flight.events` are searched (the whole log's, also after slicing).
    rule : float or str
        Seconds on the flight's clock, or ``"KIND:PATTERN"``.

    Returns
    -------
    Onset
        For a ``param`` rule on ``SERVOn_FUNCTION``, ``rotors`` names the motors taken
        off their outputs, in time order: motor k for each change from ArduPilot's motor
        function 32 + k (82..85 for motors 9..12) to a function that drives no motor;
        when no change is of that form, n of the first matching parameter name.

    Raises
    ------
    FlightDataError
        A rule of unknown form or kind (the message lists the kinds), a non-finite time,
        or no event that matches (the message lists the names of that kind in the log).
    """
    secs = _seconds(rule)
    if secs is not None:
        if not np.isfinite(secs):
            raise FlightDataError(f"onset rule {rule!r} for flight {flight.name!r} is not finite")
        return Onset(time_s=secs, rule=str(rule))
    if not isinstance(rule, str) or ":" not in rule:
        raise FlightDataError(
            f"onset rule {rule!r} for flight {flight.name!r} must be seconds on the flight's "
            f"clock or 'KIND:PATTERN' with KIND one of {sorted(_KINDS)}, "
            "e.g. 'parm:SERVO*_FUNCTION'"
        )
    head, pattern = rule.split(":", 1)
    kind = _KINDS.get(head.strip().lower())
    if kind is None:
        raise FlightDataError(
            f"onset rule {rule!r}: unknown event kind {head!r}; kinds are {sorted(_KINDS)}"
        )
    pattern = pattern.strip()
    ev = flight._events.frame
    ev = ev[ev["kind"] == kind]
    col = "text" if kind == "message" else "name"
    pat = pattern.lower()
    hit = np.array([fnmatch.fnmatchcase(str(v).lower(), pat) for v in ev[col]], dtype=bool)
    rows = ev[hit] if len(ev) else ev
    if rows.empty:
        seen = sorted(set(map(str, ev[col])))
        shown = seen if len(seen) <= 30 else seen[:30] + ["..."]
        raise FlightDataError(
            f"onset rule {rule!r}: flight {flight.name!r} has no {kind} event whose {col} "
            f"matches {pattern!r}; its {kind} {col}s are {shown or 'none'}"
        )
    first = rows.iloc[0]
    rotors: list[int] = []
    times: list[float] = []
    if kind == "param":
        for r in rows.itertuples(index=False):
            prev = _MOTOR_FUNCTIONS.get(int(r.previous)) if r.previous == r.previous else None
            failed = r.value != r.value or int(r.value) not in _MOTOR_FUNCTIONS
            if _SERVO.match(str(r.name)) and prev is not None and failed and prev not in rotors:
                rotors.append(prev)
                times.append(float(r.time))
        m = _SERVO.match(str(first["name"]))
        if not rotors and m is not None:
            rotors, times = [int(m.group(1))], [float(first["time"])]
    return Onset(
        time_s=float(first["time"]),
        rule=rule,
        rotors=tuple(rotors),
        rotor_times_s=tuple(times),
        text=str(first["text"]),
        _kind=kind,
    )


def rotors_from_filename(path: str | Path) -> list[int]:
    """Motors named by a file name of the form ``m3.bin`` or ``m1m2.bin`` (in that order).

    Returns ``[]`` when the stem is not ``m<k>`` repeated (e.g. ``good_1.bin``).
    """
    stem = Path(str(path)).stem
    if not _MOTORS_IN_NAME.match(stem):
        return []
    return [int(k) for k in re.findall(r"\d+", stem)]


def label_from_filename(path: str | Path) -> str | None:
    """The fault label a file name states: ``m3.bin`` -> ``"rotor3"``.

    Choice: a name with several motors (``m1m2.bin``, motor 1 failed first, then motor 2)
    gives the label of the *first* failed motor, ``"rotor1"``: the onset marks that
    failure, and :func:`flightdata.simulate` labels multi-rotor faults the same way
    (``rotor<first>``). All motors are in :func:`rotors_from_filename`. None when the
    name states no motor.
    """
    rotors = rotors_from_filename(path)
    return f"rotor{rotors[0]}" if rotors else None


def with_onset(flight: Flight, rule: Any, label: str | None = "auto") -> Flight:
    """:meth:`Flight.with_onset` (see there)."""
    onset = find_onset(flight, rule)
    meta = copy.deepcopy(flight.meta)
    meta["fault_onset_s"] = onset.time_s
    meta["fault_onset_rule"] = str(rule)
    meta["fault_onset_event"] = onset.text
    rotors = list(onset.rotors)
    if rotors:
        meta["fault_rotors"] = rotors
        meta["fault_rotor_onsets_s"] = list(onset.rotor_times_s)
    elif flight.meta.get("source"):
        rotors = rotors_from_filename(flight.meta["source"])
        if rotors:
            meta["fault_rotors"] = rotors
    new_label = flight.label
    if label == "auto":
        if onset.rotors:
            new_label = f"rotor{onset.rotors[0]}"
        elif flight.meta.get("source") and label_from_filename(flight.meta["source"]):
            new_label = label_from_filename(flight.meta["source"])
    elif label is not None:
        new_label = str(label)
    return flight.replace(meta=meta, label=new_label)
