"""Inputs on a common scale: motor commands from their actuator range to 0..1.

:meth:`Flight.normalised` maps every input channel with the affine map

.. math:: u' = (u - \\mathrm{offset}) / \\mathrm{scale}

with ``offset = min`` and ``scale = max - min`` for thrust-like channels (PWM, thrust:
0..1) and ``offset = (min + max) / 2``, ``scale = (max - min) / 2`` for signed commands
(Crazyflie roll/pitch/yaw: -1..1). The ranges come from ``meta["input_range"]`` (written by
the readers, :mod:`flightdata.logs._ranges`) or from the caller.

The map is recorded in ``meta["input_normalisation"]`` so a model fitted on normalised
inputs can check a flight before use (and refuse raw PWM). Its structure is stable
(``schema`` 1)::

    {"schema": 1,
     "formula": "(u - offset) / scale",
     "channels": {"RCOU.C1": {"offset": 1000.0, "scale": 1000.0,
                              "min": 1000.0, "max": 2000.0, "signed": false,
                              "unit": "us", "source": "MOT_PWM_MIN/MOT_PWM_MAX",
                              "assumed": false},
                  ...},
     "assumed": false}

Values are not clipped: a disarmed output below ``min`` (PX4's 900 us) maps below 0.
``channels`` has one entry per input channel of the flight, keyed by its name; ``unit`` is
the unit before normalisation (after it, ``u_units`` are ``"1"``); the top-level
``assumed`` is True when any channel's range was assumed rather than read from the log.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ._errors import FlightDataError

if TYPE_CHECKING:
    from ._flight import Flight

__all__ = ["NORMALISATION_SCHEMA", "normalise_inputs"]

#: Version of the ``meta["input_normalisation"]`` structure.
NORMALISATION_SCHEMA = 1


def _range(name: str, spec: Any, where: str) -> dict[str, Any]:
    if isinstance(spec, Mapping):
        r = dict(spec)
    else:
        try:
            lo, hi = spec
        except (TypeError, ValueError):
            raise FlightDataError(
                f"range of input {name!r}{where} must be (min, max) or a dict with 'min' and "
                f"'max', got {spec!r}"
            ) from None
        r = {"min": lo, "max": hi, "source": "given", "assumed": False}
    try:
        lo, hi = float(r["min"]), float(r["max"])
    except (KeyError, TypeError, ValueError):
        raise FlightDataError(
            f"range of input {name!r}{where} needs numeric 'min' and 'max', got {spec!r}"
        ) from None
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise FlightDataError(
            f"range of input {name!r}{where} must have finite min < max, got {lo}..{hi}"
        )
    return {
        "min": lo,
        "max": hi,
        "signed": bool(r.get("signed", False)),
        "source": str(r.get("source", "given")),
        "assumed": bool(r.get("assumed", False)),
    }


def normalise_inputs(flight: Flight, ranges: Mapping[str, Any] | None = None) -> Flight:
    """The flight with its inputs mapped to 0..1 (signed ones to -1..1); see the module.

    Parameters
    ----------
    flight : Flight
        Its ``meta["input_range"]`` gives each channel's range.
    ranges : mapping, optional
        ``{channel: (min, max)}`` or ``{channel: {"min", "max", "signed"}}``, overriding
        or completing ``meta["input_range"]``.

    Returns
    -------
    Flight
        ``u`` normalised, ``u_units`` ``"1"``, ``meta["input_normalisation"]`` set, and
        ``meta["airborne_threshold"]`` mapped the same way (with the mean offset and
        scale of the motor channels, exact when they share one range). A flight already
        normalised is returned as it is (a copy).

    Raises
    ------
    FlightDataError
        An input channel without a range (the message lists them and says how to give
        one), or a range that is not finite with min < max.
    """
    if "input_normalisation" in flight.meta:
        return flight.replace()
    where = f" of flight {flight.name!r}"
    known = dict(flight.meta.get("input_range") or {})
    known.update(dict(ranges or {}))
    missing = [c for c in flight.u_names if c not in known]
    if missing:
        raise FlightDataError(
            f"flight {flight.name!r} has no actuator range for input(s) {missing} (its reader "
            "records ranges of motor and controller channels only); pass "
            "ranges={'<channel>': (min, max)} or select() the channels that have one"
        )
    chans: dict[str, dict[str, Any]] = {}
    for name, unit in zip(flight.u_names, flight.u_units):
        r = _range(name, known[name], where)
        if r["signed"]:
            offset, scale = 0.5 * (r["min"] + r["max"]), 0.5 * (r["max"] - r["min"])
        else:
            offset, scale = r["min"], r["max"] - r["min"]
        chans[name] = {"offset": offset, "scale": scale, **r, "unit": unit}
    offset = np.array([chans[c]["offset"] for c in flight.u_names])
    scale = np.array([chans[c]["scale"] for c in flight.u_names])
    meta = copy.deepcopy(flight.meta)
    meta["input_normalisation"] = {
        "schema": NORMALISATION_SCHEMA,
        "formula": "(u - offset) / scale",
        "channels": chans,
        "assumed": any(c["assumed"] for c in chans.values()),
    }
    motors = [c for c in meta.get("motor_channels") or [] if c in chans]
    if "airborne_threshold" in meta and motors:
        o = float(np.mean([chans[c]["offset"] for c in motors]))
        s = float(np.mean([chans[c]["scale"] for c in motors]))
        meta["airborne_threshold"] = (float(meta["airborne_threshold"]) - o) / s
    return flight.replace(
        u=(flight.u - offset) / scale if flight.n else flight.u,
        u_units=["1"] * flight.n,
        meta=meta,
    )
