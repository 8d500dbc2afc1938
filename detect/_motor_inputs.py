"""Per-motor commands on a common scale, and the airframes' mixers.

The motor-balance detector and the window-feature learner read the motor commands of a
window as fractions of the actuator range (0 = bottom of the range, 1 = top), one column
per motor in the firmware's numbering, and need the mixer of the airframe to know which
trim pattern a weak rotor leaves (:func:`weak_rotor_patterns`).

Sources of each, in the order they are tried (:func:`frame_of`, :func:`input_range`):

* ArduPilot DataFlash (``meta["format"] == "dataflash"``): frame from ``FRAME_CLASS`` /
  ``FRAME_TYPE`` in ``meta["params"]``; PWM range ``MOT_PWM_MIN/MAX`` when both are set,
  else ``RC3_MIN/MAX`` (with ``MOT_PWM_MIN/MAX = 0`` ArduPilot maps motors over the
  throttle channel's range; data README section 1).
* Crazyflie uSD logs: the Bitcraze quad-X mixer of the data README, applied to
  ``controller.cmd_roll/pitch/yaw/thrust`` (:func:`crazyflie_motors`), scale 0..65535.
* Simulated flights: ``meta["frame"]`` (``"quad-x"``/``"hexa-x"``, ArduPilot numbering) and
  the airframe preset's PWM range or rotor-speed limit.

The readers' ``meta["input_range"]`` (flightdata/logs/_ranges.py) is read first; a flight
already normalised by ``Flight.normalised()`` is mapped back to raw commands, so the
Crazyflie mixer sees its native command scale. The detectors call :func:`input_map`,
:func:`motor_commands`, :func:`frame_of` and :func:`mixer`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightdata import DetectionError

__all__ = [
    "CRAZYFLIE_COMMANDS",
    "FRAMES",
    "crazyflie_motors",
    "frame_of",
    "helmert",
    "InputMap",
    "input_map",
    "input_range",
    "mixer",
    "motor_commands",
    "weak_rotor_patterns",
]

#: Crazyflie controller outputs that the mixer turns into four motor commands.
CRAZYFLIE_COMMANDS = (
    "controller.cmd_roll",
    "controller.cmd_pitch",
    "controller.cmd_yaw",
    "controller.cmd_thrust",
)

# ArduPilot AP_MotorsMatrix::setup_motors: (angle from the nose in degrees, yaw factor)
# per motor in ArduPilot's numbering; roll factor cos(angle + 90 deg), pitch cos(angle).
_CW, _CCW = -1.0, 1.0
_ARDUPILOT = {
    "quad-plus": ((90, _CCW), (-90, _CCW), (0, _CW), (180, _CW)),
    "quad-x": ((45, _CCW), (-135, _CCW), (-45, _CW), (135, _CW)),
    "hexa-plus": ((0, _CW), (180, _CCW), (-120, _CW), (60, _CCW), (-60, _CCW), (120, _CW)),
    "hexa-x": ((90, _CW), (-90, _CCW), (-30, _CW), (150, _CCW), (30, _CCW), (-150, _CW)),
}
# Bitcraze (data README section 2): M1 front-right, M2 rear-right, M3 rear-left, M4 front-left;
# columns roll, pitch, yaw, thrust of m_i = T + r R + p P + y Y.
_CRAZYFLIE = np.array(
    [[-0.5, 0.5, 1.0, 1.0], [-0.5, -0.5, -1.0, 1.0], [0.5, -0.5, 1.0, 1.0], [0.5, 0.5, -1.0, 1.0]]
)
#: Frames :func:`mixer` knows.
FRAMES = (*sorted(_ARDUPILOT), "crazyflie")

# ArduPilot FRAME_CLASS (1 quad, 2 hexa) and FRAME_TYPE (0 plus, 1 X).
_AP_CLASS = {1: "quad", 2: "hexa"}
_AP_TYPE = {0: "plus", 1: "x"}


def mixer(frame: str) -> np.ndarray:
    r"""The mixer of a frame: motor command per unit roll, pitch, yaw and thrust command.

    .. math:: u_i = r_i R + p_i P + y_i Y + t_i T, \qquad M = [r\ p\ y\ t]

    Parameters
    ----------
    frame : str
        One of :data:`FRAMES`: ArduPilot ``"quad-x"``, ``"quad-plus"``, ``"hexa-x"``,
        ``"hexa-plus"`` (ArduPilot motor numbering, ``AP_MotorsMatrix``), or
        ``"crazyflie"`` (Bitcraze numbering M1..M4, the mixer of the data README).

    Returns
    -------
    ndarray of shape (n, 4)
        Rows are motors in the firmware's numbering; columns roll, pitch, yaw, thrust.

    Raises
    ------
    DetectionError
        For an unknown frame (the message lists :data:`FRAMES`).
    """
    if frame == "crazyflie":
        return _CRAZYFLIE.copy()
    if frame not in _ARDUPILOT:
        raise DetectionError(f"unknown frame {frame!r}; the frames are {sorted(FRAMES)}")
    a = np.deg2rad([m[0] for m in _ARDUPILOT[frame]])
    yaw = np.array([m[1] for m in _ARDUPILOT[frame]])
    return np.column_stack([np.cos(a + np.pi / 2), np.cos(a), yaw, np.ones(a.size)])


def helmert(n: int) -> np.ndarray:
    r"""Orthonormal basis of the zero-sum subspace of :math:`\mathbb{R}^n` (Helmert contrasts).

    Rows :math:`h_k` satisfy :math:`h_k^\top 1 = 0` and :math:`H H^\top = I_{n-1}`, so
    ``H @ x`` are coordinates of ``x - mean(x)`` without the one redundant direction.

    Parameters
    ----------
    n : int
        Dimension, at least 2.

    Returns
    -------
    ndarray of shape (n - 1, n)
    """
    H = np.zeros((n - 1, n))
    for k in range(1, n):
        H[k - 1, :k] = 1.0
        H[k - 1, k] = -float(k)
        H[k - 1] /= np.sqrt(k * (k + 1.0))
    return H


def weak_rotor_patterns(M: np.ndarray) -> np.ndarray:
    r"""Centred trim pattern a weak rotor leaves in the motor commands, one per rotor.

    A rotor ``k`` that delivers a fraction :math:`1 - \eta` of its nominal thrust is
    compensated, to first order, by motor-command changes :math:`\Delta u \propto P e_k`,
    where :math:`P = M (M^\top M)^{+} M^\top` projects onto the mixer's columns: the
    controller can only move the motors along those columns, and restores the lost
    force and moments at rotor ``k``'s place (for a quad, :math:`P = I` and only the weak
    motor rises; for a hexa, the rise is shared). Centring removes the common-mode part:

    .. math:: g_k = C P e_k, \qquad C = I - \tfrac{1}{n} 1 1^\top

    Parameters
    ----------
    M : ndarray of shape (n, 4)
        The mixer (:func:`mixer`).

    Returns
    -------
    ndarray of shape (n, n)
        Column ``k`` is :math:`g_k`.
    """
    M = np.asarray(M, dtype=np.float64)
    n = M.shape[0]
    P = M @ np.linalg.pinv(M.T @ M) @ M.T
    C = np.eye(n) - 1.0 / n
    return C @ P


def _is_crazyflie(u_names: Sequence[str]) -> bool:
    return tuple(u_names) == CRAZYFLIE_COMMANDS


def crazyflie_motors(u: np.ndarray) -> np.ndarray:
    """Four Crazyflie motor commands (0..65535) from ``cmd_roll, cmd_pitch, cmd_yaw, cmd_thrust``.

    ``m1 = T - R/2 + P/2 + Y``, ``m2 = T - R/2 - P/2 - Y``, ``m3 = T + R/2 - P/2 + Y``,
    ``m4 = T + R/2 + P/2 - Y``, clipped to 0..65535 (data README section 2).

    Parameters
    ----------
    u : ndarray of shape (..., 4)
        The four commands, last axis in the order of :data:`CRAZYFLIE_COMMANDS`.

    Returns
    -------
    ndarray of shape (..., 4)
        M1..M4 in Bitcraze numbering.
    """
    u = np.asarray(u, dtype=np.float64)
    return np.clip(u @ _CRAZYFLIE.T, 0.0, 65535.0)


def frame_of(meta: Mapping[str, Any], u_names: Sequence[str]) -> str | None:
    """The frame a flight's metadata states, or None when it says nothing.

    Parameters
    ----------
    meta : mapping
        ``Flight.meta``.
    u_names : sequence of str
        The flight's input channels.

    Returns
    -------
    str or None
        One of :data:`FRAMES`.
    """
    if _is_crazyflie(u_names):
        return "crazyflie"
    params = meta.get("params") or {}
    if "FRAME_CLASS" in params and "FRAME_TYPE" in params:
        cls = _AP_CLASS.get(int(params["FRAME_CLASS"]))
        typ = _AP_TYPE.get(int(params["FRAME_TYPE"]))
        if cls and typ:
            return f"{cls}-{typ}"
    frame = meta.get("frame")
    if isinstance(frame, str):
        key = frame.lower().replace("frame:", "").strip().replace("/", "-")
        if key in _ARDUPILOT:
            return key
    return None


@dataclass(frozen=True)
class InputMap:
    """How a flight's inputs become motor commands on 0..1.

    Attributes
    ----------
    low, high : float or None
        Raw command values of 0 and 1 (None: the commands stay in their units).
    crazyflie : bool
        The inputs are the four Crazyflie controller commands, mixed into motors.
    offset, scale : tuple of float or None
        Undo of ``Flight.normalised()`` (``u_raw = u * scale + offset`` per channel),
        for flights whose inputs were normalised already.
    """

    low: float | None
    high: float | None
    crazyflie: bool = False
    offset: tuple[float, ...] | None = None
    scale: tuple[float, ...] | None = None


def _reader_range(meta: Mapping[str, Any], u_names: Sequence[str]) -> tuple[float, float] | None:
    ranges = meta.get("input_range") or {}
    got = {(float(r["min"]), float(r["max"])) for c, r in ranges.items() if c in u_names}
    if len(got) == 1 and all(c in ranges for c in u_names):
        lo, hi = got.pop()
        return (lo, hi) if hi > lo else None
    return None


def input_range(meta: Mapping[str, Any], u_names: Sequence[str]) -> tuple[float, float] | None:
    """The actuator range ``(low, high)`` of a flight's motor commands, when known.

    Parameters
    ----------
    meta : mapping
        ``Flight.meta``.
    u_names : sequence of str
        The flight's input channels.

    Returns
    -------
    (float, float) or None
        Raw command values that map to 0 and 1: the Crazyflie motor scale 0..65535; the
        readers' ``meta["input_range"]`` when every input has the same; else ArduPilot
        ``MOT_PWM_MIN/MAX`` or ``RC3_MIN/MAX`` from ``meta["params"]``/``rc_range``; the
        simulator's PWM of zero rotor speed and of ``w_max`` (or ``0..w_max`` rad/s).
    """
    if _is_crazyflie(u_names):
        return (0.0, 65535.0)
    got = _reader_range(meta, u_names)
    if got is not None:
        return got
    params = meta.get("params") or {}
    lo, hi = params.get("MOT_PWM_MIN", 0.0), params.get("MOT_PWM_MAX", 0.0)
    if lo > 0 and hi > lo:
        return (float(lo), float(hi))
    rc = meta.get("rc_range")
    if rc is not None and rc[1] > rc[0]:
        return (float(rc[0]), float(rc[1]))
    if meta.get("format") == "simulated" and meta.get("airframe"):
        from flightdata.sim._airframes import AIRFRAMES

        af = AIRFRAMES.get(str(meta["airframe"]))
        if af is not None:
            if af.u_kind != "pwm":
                return (0.0, float(af.w_max))
            # the PWM of zero rotor speed and of w_max (PWM is linear in speed)
            lo, hi = map(float, af.pwm_range)
            per = (hi - lo) / (af.w_max - af.w_min)
            return (lo - per * af.w_min, hi)
    return None


def input_map(meta: Mapping[str, Any], u_names: Sequence[str]) -> InputMap | None:
    """The :class:`InputMap` of a flight (None when neither range nor mixing is known).

    A flight normalised by ``Flight.normalised()`` (``meta["input_normalisation"]``) is
    mapped back to its raw commands first, so raw and normalised flights give the same
    motor commands.
    """
    norm = meta.get("input_normalisation")
    offset = scale = None
    if norm:
        ch = norm["channels"]
        offset = tuple(float(ch[c]["offset"]) for c in u_names)
        scale = tuple(float(ch[c]["scale"]) for c in u_names)
        meta = {k: v for k, v in meta.items() if k != "input_normalisation"}
    cf = _is_crazyflie(u_names)
    rng = input_range(meta, u_names)
    if rng is None and not cf and offset is None:
        return None
    lo, hi = rng if rng is not None else (None, None)
    return InputMap(lo, hi, cf, offset, scale)


def motor_commands(u: np.ndarray, u_names: Sequence[str], imap: InputMap | None) -> np.ndarray:
    """Motor commands of windows as fractions of the actuator range.

    Parameters
    ----------
    u : ndarray of shape (W, L, n)
        Inputs of W windows (per-motor commands, or the four Crazyflie controller
        commands, which are mixed into motors first).
    u_names : sequence of str
        Input channel names.
    imap : InputMap or None
        From :func:`input_map`; None leaves per-motor commands in their units (Crazyflie
        commands are still mixed).

    Returns
    -------
    ndarray of shape (W, L, n_motors)
    """
    u = np.asarray(u, dtype=np.float64)
    if imap is not None and imap.offset is not None:
        u = u * np.asarray(imap.scale) + np.asarray(imap.offset)
    if _is_crazyflie(u_names):
        u = crazyflie_motors(u)
    if imap is None or imap.low is None:
        return u
    return (u - imap.low) / (imap.high - imap.low)
