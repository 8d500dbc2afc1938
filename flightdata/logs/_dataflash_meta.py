"""What a DataFlash log says about its flight: parameters, firmware, board, GPS time.

:func:`dataflash_meta` builds the ``meta`` of the :class:`~flightdata.Flight` that
:func:`~._dataflash.read_dataflash` returns; the log's events (parameter changes, ``MSG``,
``EV``, ``ERR``, ``MODE``, ``ARM``) are in :mod:`._ardupilot_events`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ._dataflash_channels import ARDUPILOT_Y
from ._dataflash_log import DataFlashLog
from ._dataflash_pairing import Paired
from ._gpstime import first_fix_utc
from ._ranges import dataflash_input_range

__all__ = ["PARAMS_OF_INTEREST", "dataflash_meta"]

#: Parameters copied into ``Flight.meta["params"]`` when the log has them.
PARAMS_OF_INTEREST = (
    "FRAME_CLASS",
    "FRAME_TYPE",
    "MOT_PWM_MIN",
    "MOT_PWM_MAX",
    "MOT_SPIN_ARM",
    "MOT_SPIN_MIN",
    "MOT_THST_HOVER",
    "MOT_THST_EXPO",
    "RC3_MIN",
    "RC3_MAX",
    "SCHED_LOOP_RATE",
    "INS_GYRO_FILTER",
    "LOG_BITMASK",
)


def dataflash_meta(
    log: DataFlashLog,
    params: dict[str, float],
    u_specs: Sequence[str],
    motors: Sequence[str],
    paired: Paired,
) -> dict[str, Any]:
    """The flight's ``meta`` (keys listed in :func:`~._dataflash.read_dataflash`).

    Parameters
    ----------
    log : DataFlashLog
        The log.
    params : dict
        Its parameters at start (:meth:`DataFlashLog.params`).
    u_specs : sequence of str
        The input channels read.
    motors : sequence of str
        The RCOU channels that drive motors (:func:`~._dataflash_channels.motor_channels`).
    paired : Paired
        The inputs put on the output times (rates, dropped samples, pairing offset).

    Returns
    -------
    dict
        Everything but the corrupt-byte entries, which the reader adds with its warning.
    """
    keep = paired.keep
    meta: dict[str, Any] = {
        "source": log.source,
        "name": log.path.stem,
        "format": "dataflash",
        "y_default": list(ARDUPILOT_Y),
        "u_default": list(motors),
        "rates_hz": paired.rates_hz,
        "params": {k: params[k] for k in PARAMS_OF_INTEREST if k in params},
        "dropped_unpaired": int((~keep).sum()),
    }
    if paired.max_offset_s is not None:
        meta["pair_max_offset_s"] = paired.max_offset_s
    motor_u = [s for s in u_specs if s in motors]
    if motor_u:
        meta["motor_channels"] = motor_u
        meta["airborne_threshold"] = 1400.0
        meta["airborne_trim_s"] = [5.0, 3.0]
    if "RC3_MIN" in params and "RC3_MAX" in params:
        meta["rc_range"] = [params["RC3_MIN"], params["RC3_MAX"]]
    meta["input_range"] = dataflash_input_range(params, u_specs, motors)
    texts = log.text_messages()
    fw = [s for s in texts if s.startswith(("ArduCopter", "ArduPlane", "Rover", "ArduSub"))]
    frame = [s for s in texts if s.startswith("Frame")]
    if fw:
        meta["firmware"] = fw[0]
    if frame:
        meta["frame"] = frame[0]
    # ArduPilot writes the board id (e.g. "CUAVv5Nano 001A...") right after the OS line
    for a, b in zip(texts, texts[1:]):
        if a.startswith(("ChibiOS:", "NuttX:")):
            meta["board"] = b.split(" ")[0]
            break
    if "GPS" in log.offsets and "GPS" in log.formats:
        utc = first_fix_utc(log.records("GPS"))
        if utc is not None:
            meta["session_utc"] = utc
    if log.truncated_at_byte is not None:
        meta["truncated_at_byte"] = log.truncated_at_byte
    return meta
