"""Which DataFlash fields become a flight's channels: ``MSG[k].Field`` names, motor outputs.

:func:`parse_channel` reads a channel name; :func:`motor_channels` finds the ``RCOU``
outputs that drive motors from the ``SERVOx_FUNCTION`` parameters.
"""

from __future__ import annotations

import re

from .._errors import FlightDataError
from ._dataflash_log import DataFlashLog

__all__ = ["ARDUPILOT_IMU_Y", "ARDUPILOT_Y", "motor_channels", "parse_channel"]

#: Default outputs: measured body rates, deg/s (~9.8 Hz).
ARDUPILOT_Y = ("RATE.R", "RATE.P", "RATE.Y")
#: ``y="imu"``: gyro of IMU instance 0, rad/s (~25 Hz).
ARDUPILOT_IMU_Y = ("IMU.GyrX", "IMU.GyrY", "IMU.GyrZ")

# SERVOx_FUNCTION values of motors 1..12 (ArduPilot: 33..40 motors 1-8, 82..85 motors 9-12)
_MOTOR_FUNCTIONS = {**{33 + k: k + 1 for k in range(8)}, **{82 + k: k + 9 for k in range(4)}}
_FIELD = re.compile(r"^([A-Za-z0-9_]+)(?:\[(\d+)\])?\.([A-Za-z0-9_]+)$")


def parse_channel(spec: str, log: DataFlashLog, what: str) -> tuple[str, int | None, str]:
    """``(message, instance, field)`` of a channel named ``"MSG.Field"`` or ``"MSG[k].Field"``.

    Parameters
    ----------
    spec : str
        The channel name, e.g. ``"RATE.R"`` or ``"IMU[1].GyrX"``.
    log : DataFlashLog
        The log it must exist in.
    what : str
        ``"y"`` or ``"u"``, for the error message.

    Raises
    ------
    FlightDataError
        If the log has no such message or field (the message lists what it has).
    """
    m = _FIELD.match(spec)
    if m is None or m.group(1) not in log.offsets or m.group(3) not in log.columns(m.group(1)):
        if m is not None and m.group(1) in log.offsets:
            hint = f"message {m.group(1)} has fields {sorted(log.columns(m.group(1)))}"
        else:
            hint = f"the log's messages are {log.names()}"
        raise FlightDataError(
            f"DataFlash log {log.source!r} has no channel {spec!r} for {what}; name channels "
            f"as 'MSG.Field' or 'MSG[instance].Field'; {hint}"
        )
    return m.group(1), None if m.group(2) is None else int(m.group(2)), m.group(3)


def motor_channels(params: dict[str, float], log: DataFlashLog) -> list[str]:
    """RCOU channels that drive motors, in motor order."""
    motors = {}
    for key, val in params.items():
        mm = re.fullmatch(r"SERVO(\d+)_FUNCTION", key)
        if mm and int(val) in _MOTOR_FUNCTIONS:
            motors[_MOTOR_FUNCTIONS[int(val)]] = f"RCOU.C{int(mm.group(1))}"
    cols = log.columns("RCOU") if "RCOU" in log.offsets else []
    chans = [motors[k] for k in sorted(motors) if motors[k].split(".")[1] in cols]
    if chans:
        return chans
    # No SERVOx_FUNCTION parameters: the RCOU channels that are ever non-zero.
    rec = log.records("RCOU") if cols else None
    return [f"RCOU.{c}" for c in cols if c.startswith("C") and rec is not None and rec[c].any()]
