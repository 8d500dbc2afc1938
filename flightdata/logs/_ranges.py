"""Actuator ranges of a log's input channels, for ``Flight.normalised()``.

Each reader stores ``meta["input_range"]``: one entry per input channel whose range it
knows, ``{"min": float, "max": float, "signed": bool, "source": str, "assumed": bool}``.
``source`` names the parameters (or the convention) the range comes from; ``assumed`` is
True when the log did not say and the conventional 1000..2000 us was taken.

==============  ===========================================================================
format          range of the motor channels
==============  ===========================================================================
ArduPilot       ``MOT_PWM_MIN..MOT_PWM_MAX`` when both are set (> 0), else
                ``RC3_MIN..RC3_MAX`` (ArduCopter's fallback for motors), else 1000..2000 us
                assumed
PX4 PWM         each side from ``PWM_MAIN_MINn`` / ``PWM_MAIN_MAXn`` of output n when
                set (> 0), else ``PWM_MAIN_MIN/MAX``, else ``PWM_MIN/MAX``, else 1000 /
                2000 us assumed (instance 0 outputs; ``PWM_AUX_*`` for instance 1)
PX4 motors      ``actuator_motors.control``: already 0..1 (PX4 normalises them)
Crazyflie       ``cmd_thrust``/``actuatorThrust`` 0..65535; ``cmd_roll/pitch/yaw`` and
                ``ctr_yaw`` int16, -32767..32767 (signed)
==============  ===========================================================================
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["crazyflie_input_range", "dataflash_input_range", "ulog_input_range"]

_ASSUMED = (1000.0, 2000.0)


def _entry(lo: float, hi: float, source: str, *, signed: bool = False, assumed: bool = False):
    return {
        "min": float(lo),
        "max": float(hi),
        "signed": bool(signed),
        "source": source,
        "assumed": bool(assumed),
    }


def _pair(params: Mapping[str, Any], lo: str, hi: str) -> tuple[float, float] | None:
    """``(params[lo], params[hi])`` when both are set (> 0) and ordered, else None."""
    try:
        a, b = float(params[lo]), float(params[hi])
    except (KeyError, TypeError, ValueError):
        return None
    return (a, b) if a > 0 and b > a else None


def dataflash_input_range(
    params: Mapping[str, Any], u_names: Sequence[str], motors: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """Ranges of the ArduPilot motor channels among ``u_names`` (module table)."""
    for lo, hi in (("MOT_PWM_MIN", "MOT_PWM_MAX"), ("RC3_MIN", "RC3_MAX")):
        pair = _pair(params, lo, hi)
        if pair is not None:
            entry = _entry(*pair, f"{lo}/{hi}")
            break
    else:
        entry = _entry(*_ASSUMED, "assumed 1000..2000 us", assumed=True)
    return {c: dict(entry) for c in u_names if c in motors}


_PX4_OUT = re.compile(r"^actuator_outputs(?:\[(\d+)\])?\.output\[(\d+)\]$")
_PX4_MOTOR = re.compile(r"^actuator_motors(?:\[\d+\])?\.control\[\d+\]$")


def _first_set(params: Mapping[str, Any], names: Sequence[str]) -> tuple[str, float] | None:
    for k in names:
        try:
            v = float(params[k])
        except (KeyError, TypeError, ValueError):
            continue
        if v > 0:
            return k, v
    return None


def ulog_input_range(params: Mapping[str, Any], u_names: Sequence[str]) -> dict[str, dict]:
    """Ranges of the PX4 actuator channels among ``u_names`` (module table).

    Each side is taken from the first of ``PWM_<bank>_MIN<n>``, ``PWM_<bank>_MIN``,
    ``PWM_MIN`` that is set (> 0; PX4 writes -1 for "use the default"), and likewise for
    the maximum; a side no parameter gives is assumed (1000 or 2000 us).
    """
    out: dict[str, dict[str, Any]] = {}
    for c in u_names:
        if _PX4_MOTOR.match(c):
            out[c] = _entry(0.0, 1.0, "actuator_motors (normalised by PX4)")
            continue
        m = _PX4_OUT.match(c)
        if m is None:
            continue
        bank = "AUX" if int(m.group(1) or 0) == 1 else "MAIN"
        n = int(m.group(2)) + 1
        lo = _first_set(params, (f"PWM_{bank}_MIN{n}", f"PWM_{bank}_MIN", "PWM_MIN"))
        hi = _first_set(params, (f"PWM_{bank}_MAX{n}", f"PWM_{bank}_MAX", "PWM_MAX"))
        if lo is None or hi is None or hi[1] <= lo[1]:
            a = lo[1] if lo is not None and (hi is None or hi[1] > lo[1]) else _ASSUMED[0]
            b = hi[1] if hi is not None and hi[1] > a else _ASSUMED[1]
            src = f"{lo[0] if lo else 'assumed 1000'}/{hi[0] if hi else 'assumed 2000'}"
            out[c] = _entry(a, b, src, assumed=True)
        else:
            out[c] = _entry(lo[1], hi[1], f"{lo[0]}/{hi[0]}")
    return out


_CF_RANGES = {
    "controller.cmd_thrust": (0.0, 65535.0, False),
    "controller.actuatorThrust": (0.0, 65535.0, False),
    "controller.cmd_roll": (-32767.0, 32767.0, True),
    "controller.cmd_pitch": (-32767.0, 32767.0, True),
    "controller.cmd_yaw": (-32767.0, 32767.0, True),
    "controller.ctr_yaw": (-32767.0, 32767.0, True),
}


def crazyflie_input_range(u_names: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Command scales of the Crazyflie controller channels among ``u_names``."""
    return {
        c: _entry(lo, hi, "Crazyflie command scale", signed=signed)
        for c in u_names
        if c in _CF_RANGES
        for lo, hi, signed in [_CF_RANGES[c]]
    }
