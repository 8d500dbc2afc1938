"""ArduPilot DataFlash log events: ``PARM`` changes, ``MSG``, ``EV``, ``ERR``, ``MODE``, ``ARM``.

The names come from ArduPilot's ``AP_Logger/LogStructure.h`` (``LogEvent``,
``LogErrorSubsystem``) and ArduCopter's ``mode.h`` (mode numbers); ids the tables do not
know are written as ``EV<id>``, ``SUBSYS<n>`` and ``MODE<n>``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .._events import as_events, empty_events

__all__ = ["EV_NAMES", "ERR_SUBSYSTEMS", "COPTER_MODES", "dataflash_events"]

#: ArduPilot ``LogEvent`` ids (``EV.Id``).
EV_NAMES = {
    7: "AP_STATE", 9: "INIT_SIMPLE_BEARING", 10: "ARMED", 11: "DISARMED", 15: "AUTO_ARMED",
    17: "LAND_COMPLETE_MAYBE", 18: "LAND_COMPLETE", 19: "LOST_GPS", 21: "FLIP_START",
    22: "FLIP_END", 25: "SET_HOME", 26: "SET_SIMPLE_ON", 27: "SET_SIMPLE_OFF",
    28: "NOT_LANDED", 29: "SET_SUPERSIMPLE_ON", 30: "AUTOTUNE_INITIALISED",
    31: "AUTOTUNE_OFF", 32: "AUTOTUNE_RESTART", 33: "AUTOTUNE_SUCCESS",
    34: "AUTOTUNE_FAILED", 35: "AUTOTUNE_REACHED_LIMIT", 36: "AUTOTUNE_PILOT_TESTING",
    37: "AUTOTUNE_SAVEDGAINS", 38: "SAVE_TRIM", 39: "SAVEWP_ADD_WP", 41: "FENCE_ENABLE",
    42: "FENCE_DISABLE", 43: "ACRO_TRAINER_OFF", 44: "ACRO_TRAINER_LEVELING",
    45: "ACRO_TRAINER_LIMITED", 46: "GRIPPER_GRAB", 47: "GRIPPER_RELEASE",
    49: "PARACHUTE_DISABLED", 50: "PARACHUTE_ENABLED", 51: "PARACHUTE_RELEASED",
    52: "LANDING_GEAR_DEPLOYED", 53: "LANDING_GEAR_RETRACTED",
    54: "MOTORS_EMERGENCY_STOPPED", 55: "MOTORS_EMERGENCY_STOP_CLEARED",
    56: "MOTORS_INTERLOCK_DISABLED", 57: "MOTORS_INTERLOCK_ENABLED",
    58: "ROTOR_RUNUP_COMPLETE", 59: "ROTOR_SPEED_BELOW_CRITICAL", 60: "EKF_ALT_RESET",
    61: "LAND_CANCELLED_BY_PILOT", 62: "EKF_YAW_RESET", 63: "AVOIDANCE_ADSB_ENABLE",
    64: "AVOIDANCE_ADSB_DISABLE", 65: "AVOIDANCE_PROXIMITY_ENABLE",
    66: "AVOIDANCE_PROXIMITY_DISABLE", 67: "GPS_PRIMARY_CHANGED", 71: "ZIGZAG_STORE_A",
    72: "ZIGZAG_STORE_B", 73: "LAND_REPO_ACTIVE", 74: "STANDBY_ENABLE",
    75: "STANDBY_DISABLE", 80: "FENCE_FLOOR_ENABLE", 81: "FENCE_FLOOR_DISABLE",
    82: "EKF_POS_SOURCE_SET_PRIMARY", 83: "EKF_POS_SOURCE_SET_SECONDARY",
    84: "EKF_POS_SOURCE_SET_TERTIARY", 163: "SURFACED", 164: "NOT_SURFACED",
    165: "BOTTOMED", 166: "NOT_BOTTOMED",
}  # fmt: skip

#: ArduPilot ``LogErrorSubsystem`` numbers (``ERR.Subsys``).
ERR_SUBSYSTEMS = {
    1: "MAIN", 2: "RADIO", 3: "COMPASS", 4: "OPTFLOW", 5: "FAILSAFE_RADIO",
    6: "FAILSAFE_BATT", 7: "FAILSAFE_GPS", 8: "FAILSAFE_GCS", 9: "FAILSAFE_FENCE",
    10: "FLIGHT_MODE", 11: "GPS", 12: "CRASH_CHECK", 13: "FLIP", 14: "AUTOTUNE",
    15: "PARACHUTES", 16: "EKFCHECK", 17: "FAILSAFE_EKFINAV", 18: "BARO", 19: "CPU",
    20: "FAILSAFE_ADSB", 21: "TERRAIN", 22: "NAVIGATION", 23: "FAILSAFE_TERRAIN",
    24: "EKF_PRIMARY", 25: "THRUST_LOSS_CHECK", 26: "FAILSAFE_SENSORS",
    27: "FAILSAFE_LEAK", 28: "PILOT_INPUT", 29: "FAILSAFE_VIBE", 30: "INTERNAL_ERROR",
    31: "FAILSAFE_DEADRECKON",
}  # fmt: skip

#: ArduCopter flight modes (``MODE.ModeNum``).
COPTER_MODES = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER",
    6: "RTL", 7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE",
    16: "POSHOLD", 17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS",
    21: "SMART_RTL", 22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID",
    26: "AUTOROTATE", 27: "AUTO_RTL", 28: "TURTLE",
}  # fmt: skip


def _text(raw: Any) -> str:
    return bytes(raw).split(b"\x00", 1)[0].decode("ascii", "replace")


def _secs(rec: np.ndarray) -> np.ndarray:
    return rec["TimeUS"].astype(np.float64) * 1e-6


def _has(log: Any, name: str, cols: tuple[str, ...]) -> bool:
    return name in log.offsets and name in log.formats and set(cols) <= set(log.columns(name))


def _positions(log: Any, name: str) -> np.ndarray:
    """Byte offsets of the complete messages of ``name`` (the rows of ``log.records``)."""
    offs = log.offsets[name]
    return offs[offs + log.formats[name].len <= log.buf.size]


def _param_changes(log: Any) -> list[dict[str, Any]]:
    """PARM rows after the start-up dump: a later record of a name with a new value."""
    if not _has(log, "PARM", ("TimeUS", "Name", "Value")):
        return []
    rec = log.records("PARM")
    t = rec["TimeUS"].astype(np.float64) * 1e-6
    last: dict[str, float] = {}
    rows = []
    for ti, raw, v, pos in zip(t, rec["Name"], rec["Value"].astype(np.float64),
                               _positions(log, "PARM")):  # fmt: skip
        name, v = _text(raw), float(v)
        if name in last and v != last[name]:
            rows.append(
                {
                    "time": ti,
                    "kind": "param",
                    "name": name,
                    "text": f"{name} {last[name]:g} -> {v:g}",
                    "value": v,
                    "previous": last[name],
                    "_pos": pos,
                }
            )
        last[name] = v
    return rows


def dataflash_events(log: Any, vehicle: str = "copter") -> pd.DataFrame:
    """The event table of a DataFlash log (see :mod:`flightdata._events` for the columns).

    Parameters
    ----------
    log : DataFlashLog
        The indexed log.
    vehicle : str, default="copter"
        Which mode table names ``MODE.ModeNum``; only ArduCopter's is built in, other
        vehicles get ``MODE<n>``.

    Returns
    -------
    DataFrame
        ``param`` rows for parameters set after the start-up dump (the first record of a
        name is its start value, a later record with another value is a change: that is
        how a test script's ``SERVOn_FUNCTION`` change that fails motor n appears),
        ``message`` for every ``MSG``, ``event`` for ``EV`` (name from :data:`EV_NAMES`),
        ``error`` for ``ERR`` (subsystem from :data:`ERR_SUBSYSTEMS`, value the code),
        ``mode`` for ``MODE`` and ``arming`` for ``ARM`` records. Message types the log
        lacks, or whose fields differ, give no rows.
    """
    rows = _param_changes(log)
    if _has(log, "MSG", ("TimeUS", "Message")):
        rec = log.records("MSG")
        for ti, m, pos in zip(_secs(rec), rec["Message"], _positions(log, "MSG")):
            rows.append({"time": ti, "kind": "message", "text": _text(m), "_pos": pos})
    if _has(log, "EV", ("TimeUS", "Id")):
        rec = log.records("EV")
        for ti, i, pos in zip(_secs(rec), rec["Id"].astype(int), _positions(log, "EV")):
            name = EV_NAMES.get(int(i), f"EV{int(i)}")
            rows.append({"time": ti, "kind": "event", "name": name, "text": name, "value": i,
                         "_pos": pos})  # fmt: skip
    if _has(log, "ERR", ("TimeUS", "Subsys", "ECode")):
        rec = log.records("ERR")
        for ti, sub, code, pos in zip(
            _secs(rec), rec["Subsys"].astype(int), rec["ECode"], _positions(log, "ERR")
        ):
            name = ERR_SUBSYSTEMS.get(int(sub), f"SUBSYS{int(sub)}")
            rows.append(
                {
                    "time": ti,
                    "kind": "error",
                    "name": name,
                    "text": f"{name} code {int(code)}",
                    "value": int(code),
                    "_pos": pos,
                }
            )
    if _has(log, "MODE", ("TimeUS", "ModeNum")):
        rec = log.records("MODE")
        table = COPTER_MODES if vehicle == "copter" else {}
        prev = np.nan
        rsn = rec["Rsn"] if "Rsn" in rec.dtype.names else [None] * rec.size
        for ti, num, r, pos in zip(_secs(rec), rec["ModeNum"], rsn, _positions(log, "MODE")):
            name = table.get(int(num), f"MODE{int(num)}")
            text = name if r is None else f"{name} (reason {int(r)})"
            rows.append(
                {"time": ti, "kind": "mode", "name": name, "text": text, "value": int(num),
                 "previous": prev, "_pos": pos}
            )  # fmt: skip
            prev = float(num)
    if _has(log, "ARM", ("TimeUS", "ArmState")):
        rec = log.records("ARM")
        for ti, st, pos in zip(_secs(rec), rec["ArmState"], _positions(log, "ARM")):
            name = "armed" if int(st) else "disarmed"
            rows.append({"time": ti, "kind": "arming", "name": name, "text": name,
                         "value": float(bool(st)), "_pos": pos})  # fmt: skip
    if not rows:
        return empty_events()
    rows.sort(key=lambda r: (r["time"], r.pop("_pos")))  # messages at one time: log order
    return as_events(rows)
