"""ArduPilot DataFlash ``.bin`` logs to a :class:`~flightdata.Flight`.

:func:`read_dataflash` puts the pieces together: the message parser
(:mod:`._dataflash_log`, pymavlink's indexer and one vectorised decode per message type),
the channel names (:mod:`._dataflash_channels`), the pairing of input messages onto the
output times (:mod:`._dataflash_pairing`), the flight's ``meta`` (:mod:`._dataflash_meta`)
and its events (:mod:`._ardupilot_events`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._errors import FDIWarning, FlightDataError
from .._flight import Flight
from ._ardupilot_events import dataflash_events
from ._dataflash_channels import ARDUPILOT_IMU_Y, ARDUPILOT_Y, motor_channels, parse_channel
from ._dataflash_log import DATAFLASH_MAGIC, DataFlashLog
from ._dataflash_meta import dataflash_meta
from ._dataflash_pairing import pair_inputs

__all__ = ["DATAFLASH_MAGIC", "DataFlashLog", "read_dataflash", "ARDUPILOT_Y", "ARDUPILOT_IMU_Y"]


def read_dataflash(
    path: str | Path,
    *,
    y: Sequence[str] | str | None = None,
    u: Sequence[str] | None = None,
    label: str | None = None,
    pairing: str = "auto",
    data: bytes | None = None,
) -> Flight:
    """Read an ArduPilot DataFlash ``.bin`` log into a :class:`Flight`.

    Parameters
    ----------
    path : str or Path
        The log file.
    y : sequence of str or "imu", optional
        Output channels as ``"MSG.Field"`` (or ``"MSG[k].Field"`` for instance k), all from
        one message type, whose time stamps become ``t``. Default ``RATE.R, RATE.P, RATE.Y``
        (deg/s, ~9.8 Hz). ``"imu"`` means ``IMU.GyrX/GyrY/GyrZ`` of instance 0 (rad/s,
        ~25 Hz).
    u : sequence of str, optional
        Input channels, default the RCOU channels that drive motors (from
        ``SERVOx_FUNCTION`` = 33.. in PARM, else the channels that are ever non-zero).
    label : str, optional
        The flight's health class.
    pairing : {"auto", "nearest", "linear"}, default="auto"
        How input messages are put on the output time stamps. ``"nearest"`` takes the
        nearest input message (RCOU is written < 1 ms after RATE in the same 9.8 Hz tick);
        ``"linear"`` interpolates (used for RCOU onto the 25 Hz IMU times). ``"auto"``
        picks nearest when the two rates agree within 20 %, else linear.
    data : bytes, optional
        The file's content, when already read.

    Returns
    -------
    Flight
        ``t`` = ``TimeUS / 1e6`` of the output message (s since boot). Output samples
        without an input message within half a sample period (nearest pairing), or
        outside the input span (linear), are dropped. ``meta`` holds
        ``airborne_threshold = 1400`` (us, mean of the motor channels) and
        ``airborne_trim_s = [5, 3]`` when the inputs are RCOU motor channels,
        ``motor_channels``, ``rc_range = [RC3_MIN, RC3_MAX]``, ``input_range`` (the motor
        channels' PWM range: ``MOT_PWM_MIN/MAX``, else ``RC3_MIN/MAX``, else 1000..2000
        assumed; see :mod:`flightdata.logs._ranges` and :meth:`Flight.normalised`),
        ``params`` (frame, motor and RC parameters), ``firmware``, ``frame``, ``board``,
        ``rates_hz`` per channel, ``dropped_unpaired``, ``pair_max_offset_s`` (largest
        RATE-to-RCOU time, nearest pairing), ``session_utc`` (UTC of the first GPS 3D fix,
        ``"2022-03-14T09:19:12Z"``, when the log has one; see :mod:`._gpstime`) and
        ``truncated_at_byte`` (offset of a message
        cut by the end of the file; ArduPilot logs often end so when power is removed, so
        this is not an error).
        ``events``: parameter changes after the start-up dump, ``MSG``, ``EV``, ``ERR``,
        ``MODE`` and ``ARM`` records (:func:`~flightdata.logs._ardupilot_events.dataflash_events`).

    Raises
    ------
    FlightDataError
        Unknown channel (the message lists the log's messages or the message's fields),
        outputs from several message types, no output or no paired samples, or a file
        pymavlink cannot index.
    """
    log = DataFlashLog(path, data=data)
    source = log.source
    params = log.params()
    if y is None:
        y_specs = list(ARDUPILOT_Y)
    elif isinstance(y, str) and y.lower() == "imu":
        y_specs = list(ARDUPILOT_IMU_Y)
    else:
        y_specs = [y] if isinstance(y, str) else list(y)
    motors = motor_channels(params, log)
    u_specs = list(motors) if u is None else ([u] if isinstance(u, str) else list(u))
    if pairing not in ("auto", "nearest", "linear"):
        raise FlightDataError(
            f"parameter 'pairing' of read_dataflash must be one of ['auto', 'linear', "
            f"'nearest'], got {pairing!r}"
        )
    ys = [parse_channel(s, log, "y") for s in y_specs]
    us = [parse_channel(s, log, "u") for s in u_specs]
    y_msgs = {(m, i) for m, i, _ in ys}
    if len(y_msgs) != 1:
        raise FlightDataError(
            f"DataFlash log {source!r}: y channels {y_specs} come from several messages "
            f"{sorted(str(m) for m in y_msgs)}; take all outputs from one message type"
        )
    ymsg, yinst = y_msgs.pop()
    cols = [log.field(ymsg, c, yinst) for _, _, c in ys]
    t = cols[0][0]
    if t.size == 0:
        raise FlightDataError(
            f"DataFlash log {source!r} has no complete {ymsg} message; the file is truncated "
            "before the flight or the message is not logged (check LOG_BITMASK)"
        )
    Y = np.column_stack([c[1] for c in cols])
    paired = pair_inputs(log, t, (ymsg, yinst), y_specs, u_specs, us, pairing)
    keep = paired.keep
    meta = dataflash_meta(log, params, u_specs, motors, paired)
    if log.skipped:
        n_bad = sum(n for _, n in log.skipped)
        warnings.warn(
            f"DataFlash log {source!r}: {n_bad} corrupt byte(s) in {len(log.skipped)} "
            f"stretch(es) were skipped, the first at byte {log.skipped[0][0]}; the messages "
            "there are missing, the rest of the log is read",
            FDIWarning,
            stacklevel=2,
        )
        meta["corrupt_bytes"] = n_bad
        meta["corrupt_at_byte"] = log.skipped[0][0]
    vehicle = "copter" if meta.get("firmware", "ArduCopter").startswith("ArduCopter") else ""
    return Flight(
        t[keep],
        Y[keep],
        paired.U,
        y_names=y_specs,
        u_names=u_specs,
        y_units=[log.unit(m, c) for m, _, c in ys],
        u_units=[log.unit(m, c) for m, _, c in us],
        label=label,
        meta=meta,
        events=dataflash_events(log, vehicle),
    )
