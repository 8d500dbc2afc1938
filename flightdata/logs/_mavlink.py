"""MAVLink streams: live messages as DataFlash channels, and DataFlash logs as a stream.

``fdi watch`` receives MAVLink (pymavlink) and feeds a detector fitted on DataFlash logs,
whose channels are named as the log names them (``RATE.R``, ``IMU.GyrX``, ``RCOU.C3``).
:class:`ChannelMap` gives each such channel from the messages a vehicle streams, in the
log's units; :func:`replay` sends a log's messages as that stream (``fdi replay``).

============  ==========================================  =================  ========
channel       MAVLink message.field (first that arrives)  conversion         unit
============  ==========================================  =================  ========
RATE.R/P/Y    ATTITUDE.rollspeed/pitchspeed/yawspeed      x 180/pi           deg/s
              RAW_IMU, SCALED_IMU .xgyro/ygyro/zgyro      x 0.001 x 180/pi
IMU.GyrX/Y/Z  RAW_IMU, SCALED_IMU .xgyro/ygyro/zgyro      x 0.001            rad/s
              ATTITUDE.rollspeed/pitchspeed/yawspeed      x 1
RCOU.Cn       SERVO_OUTPUT_RAW.servoN_raw (port p: 8p+N)  x 1                us
============  ==========================================  =================  ========

Times: ``ATTITUDE``/``SCALED_IMU`` ``time_boot_ms`` / 1e3, ``RAW_IMU`` and
``SERVO_OUTPUT_RAW`` ``time_usec`` / 1e6 (s since boot, the log's ``TimeUS`` clock).
ArduPilot sends ``RAW_IMU`` gyro already scaled to mrad/s, as ``SCALED_IMU``.

Choice: the first listed source is preferred. A channel takes its source from the first
message that supplies it; a lower-listed source is taken only when the preferred one has
not arrived within :data:`PREFER_S` of stream time (so a replay that sends both ATTITUDE
and RAW_IMU gives RATE.* from ATTITUDE, as the log's RATE message).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import FlightDataError

__all__ = [
    "AIRBORNE",
    "MESSAGES",
    "PREFER_S",
    "ChannelMap",
    "mavlink_module",
    "open_connection",
    "replay",
    "replay_messages",
]

#: Seconds of stream time a preferred source is waited for before a fallback is taken.
PREFER_S = 1.0
#: Airborne rule of the DataFlash reader for RCOU motor channels: mean command above
#: this many us is lifting thrust; decisions start this many s after lift-off
#: (``meta["airborne_threshold"]`` and ``meta["airborne_trim_s"][0]`` of ``read_log``).
AIRBORNE = {"RCOU": (1400.0, 5.0)}

_DEG = 180.0 / math.pi
_AXES = {"R": 0, "P": 1, "Y": 2, "GyrX": 0, "GyrY": 1, "GyrZ": 2}
_ATT = ("rollspeed", "pitchspeed", "yawspeed")
_GYRO = ("xgyro", "ygyro", "zgyro")

#: Message types :class:`ChannelMap` reads, and the time field of each.
MESSAGES = {
    "ATTITUDE": ("time_boot_ms", 1e-3),
    "RAW_IMU": ("time_usec", 1e-6),
    "SCALED_IMU": ("time_boot_ms", 1e-3),
    "SERVO_OUTPUT_RAW": ("time_usec", 1e-6),
}


def _candidates(name: str) -> list[tuple[str, str, float]]:
    """``(message, field, factor)`` sources of one DataFlash channel, preferred first."""
    head, _, col = name.partition(".")
    if head == "RATE" and col in ("R", "P", "Y"):
        i = _AXES[col]
        return [
            ("ATTITUDE", _ATT[i], _DEG),
            ("RAW_IMU", _GYRO[i], 1e-3 * _DEG),
            ("SCALED_IMU", _GYRO[i], 1e-3 * _DEG),
        ]
    if head == "IMU" and col in ("GyrX", "GyrY", "GyrZ"):
        i = _AXES[col]
        return [
            ("RAW_IMU", _GYRO[i], 1e-3),
            ("SCALED_IMU", _GYRO[i], 1e-3),
            ("ATTITUDE", _ATT[i], 1.0),
        ]
    if head == "RCOU" and col.startswith("C") and col[1:].isdigit() and 1 <= int(col[1:]) <= 32:
        return [("SERVO_OUTPUT_RAW", f"servo{int(col[1:])}_raw", 1.0)]
    return []


@dataclass(frozen=True)
class Sample:
    """Values of some channels at one time, from one message."""

    t: float
    values: dict[str, float]
    source: str


class ChannelMap:
    """DataFlash channels from MAVLink messages (see the module's table).

    Parameters
    ----------
    names : sequence of str
        The channels wanted (a detector's ``y_names + u_names``).

    Attributes
    ----------
    chosen : dict of str to str
        Channel -> ``"MESSAGE.field"`` once its source is fixed.

    Raises
    ------
    FlightDataError
        If a channel has no MAVLink source; the message lists the supported names.
    """

    def __init__(self, names: Sequence[str]) -> None:
        self.names = list(names)
        self._cands = {n: _candidates(n) for n in self.names}
        bad = sorted(n for n, c in self._cands.items() if not c)
        if bad:
            raise FlightDataError(
                f"no MAVLink message gives the channel(s) {bad}; fdi watch maps RATE.R/P/Y, "
                "IMU.GyrX/Y/Z and RCOU.C1..C32 (see docs/commands/watch.md); fit the "
                "detector on those channels"
            )
        self.chosen: dict[str, str] = {}
        self._source: dict[str, tuple[str, str, float]] = {}
        self._first_seen: dict[str, float] = {}
        self._wrap = {"last": None, "offset": 0}

    @property
    def types(self) -> list[str]:
        """Message types that can supply a wanted channel, sorted."""
        return sorted({m for c in self._cands.values() for m, _, _ in c})

    @property
    def missing(self) -> list[str]:
        """Channels without a source yet."""
        return [n for n in self.names if n not in self._source]

    def _fields(self, msg: Any, mtype: str) -> dict[str, Any] | None:
        """``SERVO_OUTPUT_RAW`` fields by output number (port p holds outputs 8p+1..8p+8;
        port 0 also 9..16 in MAVLink 2)."""
        if mtype != "SERVO_OUTPUT_RAW":
            return None
        port = int(getattr(msg, "port", 0) or 0)
        n = 16 if port == 0 else 8
        got = ((i, getattr(msg, f"servo{i}_raw", None)) for i in range(1, n + 1))
        return {f"servo{8 * port + i}_raw": v for i, v in got if v is not None}

    def sample(self, msg: Any) -> tuple[Sample | None, list[str]]:
        """The channel values a message carries, and lines for newly fixed sources.

        Parameters
        ----------
        msg : pymavlink message
            Any message (types not in :data:`MESSAGES` give None).

        Returns
        -------
        sample : Sample or None
        lines : list of str
            One ``"RATE.R <- ATTITUDE.rollspeed x 57.3 (rad/s -> deg/s)"`` line per
            channel whose source was fixed by this message.
        """
        mtype = msg.get_type()
        if mtype not in MESSAGES:
            return None, []
        tfield, scale = MESSAGES[mtype]
        raw = int(getattr(msg, tfield))
        if mtype == "SERVO_OUTPUT_RAW":
            raw = self._unwrap(raw)
        t = raw * scale
        lines = self._choose(mtype, t)
        fields = self._fields(msg, mtype)
        values = {}
        for name, (m, f, k) in self._source.items():
            if m != mtype:
                continue
            v = fields.get(f) if fields is not None else getattr(msg, f, None)
            if v is not None:
                values[name] = float(v) * k
        return (Sample(t, values, mtype) if values else None), lines

    def _unwrap(self, raw: int) -> int:
        """``SERVO_OUTPUT_RAW.time_usec`` is a uint32 (it wraps after 71.6 min): a step
        back of more than half its range is a wrap, a smaller one a restart."""
        w = self._wrap
        if w["last"] is not None and raw < w["last"] - 2**31:
            w["offset"] += 2**32
        elif w["last"] is not None and raw > w["last"] + 2**31 and w["offset"]:
            w["offset"] -= 2**32  # a late sample from before the wrap
        w["last"] = raw
        return raw + w["offset"]

    def _choose(self, mtype: str, t: float) -> list[str]:
        lines = []
        for name in self.missing:
            cands = self._cands[name]
            rank = next((i for i, c in enumerate(cands) if c[0] == mtype), None)
            if rank is None:
                continue
            self._first_seen.setdefault(f"{name}/{mtype}", t)
            waited = t - self._first_seen[f"{name}/{mtype}"]
            if rank == 0 or waited >= PREFER_S:
                self._source[name] = cands[rank]
                m, f, k = cands[rank]
                self.chosen[name] = f"{m}.{f}"
                lines.append(f"{name} <- {m}.{f}{_describe(k)}")
        return lines


def _describe(k: float) -> str:
    if k == 1.0:
        return ""
    known = {
        _DEG: "rad/s -> deg/s",
        1e-3 * _DEG: "mrad/s -> deg/s",
        1e-3: "mrad/s -> rad/s",
    }
    return f" x {k:.6g} ({known.get(k, 'scaled')})"


# --------------------------------------------------------------------------- connection
def mavlink_module() -> Any:
    """pymavlink's ``mavutil`` with the MAVLink 2 ``ardupilotmega`` dialect (MAVLink 2
    carries ``SERVO_OUTPUT_RAW.servo9_raw`` .. ``servo16_raw``; it also reads MAVLink 1)."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    if getattr(mavutil, "_fdi_dialect", None) is None:
        mavutil.set_dialect("ardupilotmega")
        mavutil._fdi_dialect = "ardupilotmega"
    return mavutil


def open_connection(address: str, *, baud: int = 57600, write: bool = False) -> Any:
    """A pymavlink connection: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
    ``tcpin:HOST:PORT`` or a serial device (``/dev/ttyUSB0``, with ``baud``).

    Raises
    ------
    FlightDataError
        If the address cannot be opened (the message names it and the reason).
    """
    mavutil = mavlink_module()
    try:
        conn = mavutil.mavlink_connection(
            address, baud=baud, source_system=255 if not write else 1
        )
    except Exception as exc:  # pymavlink raises OSError, SerialException, bare Exception
        raise FlightDataError(
            f"cannot open MAVLink connection {address!r} ({type(exc).__name__}: {exc}); "
            "pass e.g. udpin:127.0.0.1:14550, tcp:127.0.0.1:5760 or /dev/ttyUSB0"
        ) from None
    port = getattr(conn, "port", None)
    if port is not None and hasattr(port, "setsockopt") and not write:
        import socket

        try:  # room for a fast replay: ~4 MB of datagrams
            port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        except OSError:
            pass
    return conn


# --------------------------------------------------------------------------- replay
def replay_messages(path: str | Path, messages: Sequence[str] | None = None) -> list[tuple]:
    """The MAVLink messages that stand for a DataFlash log, in time order.

    Parameters
    ----------
    path : str or Path
        A DataFlash ``.bin`` log.
    messages : sequence of str, optional
        Which of ``ATTITUDE`` (from ``RATE``, angles from ``ATT``), ``RAW_IMU`` (from
        ``IMU`` instance 0), ``SERVO_OUTPUT_RAW`` (from ``RCOU``) to make; default all
        the log can give. A ``HEARTBEAT`` is added every second of log time.

    Returns
    -------
    list of (time_s, type, fields)
        Sorted by time (stable: the log's order at equal times).

    Raises
    ------
    FlightDataError
        If the file is not a DataFlash log or gives none of the messages.
    """
    from ._dataflash import DataFlashLog

    log = DataFlashLog(path)
    have = set(log.names())
    want = set(messages or ("ATTITUDE", "RAW_IMU", "SERVO_OUTPUT_RAW"))
    out: list[tuple[float, int, str, dict[str, Any]]] = []
    order = 0

    def add(t: np.ndarray, kind: str, cols: dict[str, np.ndarray]) -> None:
        nonlocal order
        for i in range(t.size):
            out.append((float(t[i]), order, kind, {k: v[i] for k, v in cols.items()}))
            order += 1

    if "ATTITUDE" in want and "RATE" in have:
        t, r = log.field("RATE", "R")
        _, p = log.field("RATE", "P")
        _, y = log.field("RATE", "Y")
        ang = {}
        for col in ("Roll", "Pitch", "Yaw"):
            if "ATT" in have:
                ta, a = log.field("ATT", col)
                j = np.clip(np.searchsorted(ta, t, side="right") - 1, 0, max(ta.size - 1, 0))
                ang[col.lower()] = np.radians(a[j]) if ta.size else np.zeros(t.size)
            else:
                ang[col.lower()] = np.zeros(t.size)
        add(
            t,
            "ATTITUDE",
            {
                "time_boot_ms": np.round(t * 1e3).astype(np.int64),
                **ang,
                "rollspeed": np.radians(r),
                "pitchspeed": np.radians(p),
                "yawspeed": np.radians(y),
            },
        )
    if "RAW_IMU" in want and "IMU" in have:
        inst = 0 if log.instance_field("IMU") else None
        cols = {}
        t = None
        for axis in ("X", "Y", "Z"):
            t, g = log.field("IMU", f"Gyr{axis}", inst)
            cols[f"{axis.lower()}gyro"] = np.round(g * 1e3).astype(np.int64)
        add(t, "RAW_IMU", {"time_usec": np.round(t * 1e6).astype(np.int64), **cols})
    if "SERVO_OUTPUT_RAW" in want and "RCOU" in have:
        cols = {}
        t = None
        for i in range(1, 17):
            if f"C{i}" in log.columns("RCOU"):
                t, c = log.field("RCOU", f"C{i}")
                cols[f"servo{i}_raw"] = np.round(c).astype(np.int64)
        add(t, "SERVO_OUTPUT_RAW", {"time_usec": np.round(t * 1e6).astype(np.int64), **cols})
    if not out:
        raise FlightDataError(
            f"DataFlash log {str(path)!r} has none of RATE, IMU, RCOU; nothing to replay "
            f"(it holds {sorted(have)[:12]}...)"
        )
    out.sort(key=lambda r: (r[0], r[1]))
    t0, t1 = out[0][0], out[-1][0]
    beats = [(t0 + k, -1, "HEARTBEAT", {}) for k in range(int(t1 - t0) + 1)]
    merged = sorted(out + beats, key=lambda r: (r[0], r[1]))
    return [(t, kind, fields) for t, _, kind, fields in merged]


def _send(conn: Any, kind: str, f: dict[str, Any]) -> None:
    mav = conn.mav
    if kind == "HEARTBEAT":
        from pymavlink.dialects.v20 import ardupilotmega as m

        mav.heartbeat_send(m.MAV_TYPE_HEXAROTOR, m.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0)
    elif kind == "ATTITUDE":
        mav.attitude_send(
            int(f["time_boot_ms"]) & 0xFFFFFFFF,
            float(f["roll"]),
            float(f["pitch"]),
            float(f["yaw"]),
            float(f["rollspeed"]),
            float(f["pitchspeed"]),
            float(f["yawspeed"]),
        )
    elif kind == "RAW_IMU":
        g = [int(np.clip(f[k], -32768, 32767)) for k in _GYRO]
        mav.raw_imu_send(int(f["time_usec"]), 0, 0, 0, *g, 0, 0, 0)
    elif kind == "SERVO_OUTPUT_RAW":
        s = [int(f.get(f"servo{i}_raw", 0)) & 0xFFFF for i in range(1, 17)]
        mav.servo_output_raw_send(
            int(f["time_usec"]) & 0xFFFFFFFF,
            0,
            *s[:8],
            servo9_raw=s[8],
            servo10_raw=s[9],
            servo11_raw=s[10],
            servo12_raw=s[11],
            servo13_raw=s[12],
            servo14_raw=s[13],
            servo15_raw=s[14],
            servo16_raw=s[15],
        )


def replay(
    path: str | Path,
    to: str,
    *,
    speed: float = 1.0,
    messages: Sequence[str] | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> dict[str, Any]:
    """Send a DataFlash log as a MAVLink stream (:func:`replay_messages`) to ``to``.

    Parameters
    ----------
    path : str or Path
        The log.
    to : str
        A pymavlink address, e.g. ``udpout:127.0.0.1:14550``.
    speed : float, default=1.0
        Log seconds per wall second (1 = real time); ``math.inf`` sends as fast as the
        socket takes them.
    messages : sequence of str, optional
        See :func:`replay_messages`.
    progress : callable, optional
        Called as ``progress(n_sent, log_time_s)`` every 100 messages.

    Returns
    -------
    dict
        ``messages`` (sent), ``counts`` (per type), ``log_s`` (log time covered),
        ``wall_s``.
    """
    if not (isinstance(speed, int | float) and speed > 0):
        raise FlightDataError(f"replay speed must be a positive number or 'max', got {speed!r}")
    msgs = replay_messages(path, messages)
    conn = open_connection(to, write=True)
    counts: dict[str, int] = {}
    t0_log, t0 = msgs[0][0], time.perf_counter()
    try:
        for n, (t, kind, fields) in enumerate(msgs):
            if math.isfinite(speed):
                wait = (t - t0_log) / speed - (time.perf_counter() - t0)
                if wait > 0:
                    time.sleep(wait)
            _send(conn, kind, fields)
            counts[kind] = counts.get(kind, 0) + 1
            if progress is not None and n % 100 == 0:
                progress(n, t)
    finally:
        conn.close()
    return {
        "messages": len(msgs),
        "counts": counts,
        "log_s": msgs[-1][0] - t0_log,
        "wall_s": time.perf_counter() - t0,
    }
