"""Crazyflie uSD-card binary logs: a vectorised decoder and the :class:`Flight` reader.

The layout (``../shared/data/README.md`` section 2), all little-endian, nothing padded:

====================  ==========================================================
bytes                 content
====================  ==========================================================
0                     magic ``0xBC``
1-2                   format version (uint16): 1 (ms timestamps) or 2 (us)
3-4                   number of event types K (uint16)
table                 K entries: id (uint16), NUL-terminated name, variable count
                      V (uint16), V NUL-terminated descriptors ``<name>(<c>)``
records               id (uint16), timestamp (uint32 ms in v1, uint64 us in v2),
                      payload (the event's variables in table order)
last 4                CRC-32 (zlib/IEEE) of every byte before it
====================  ==========================================================

Records carry no length and no sync marker. The decoder walks *runs* of records of one
event type: from the current record it reads the id field of every following record of the
same size with one strided :func:`numpy.frombuffer`, takes the run up to the first id that
differs, decodes the whole run with one structured dtype and continues after it. A file
holding only ``fixedFrequency`` records is therefore decoded in a single vectorised step.
"""

from __future__ import annotations

import struct
import warnings
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import CRCMismatchWarning, FDIWarning, FlightDataError
from .._flight import Flight
from ._ranges import crazyflie_input_range

__all__ = [
    "USD_MAGIC",
    "UsdEvent",
    "UsdLog",
    "decode_usd",
    "read_crazyflie",
    "CRAZYFLIE_Y",
    "CRAZYFLIE_U",
]

#: First byte of every Crazyflie uSD log.
USD_MAGIC = 0xBC

#: Default outputs: gyro body rates seen by the controller, rad/s.
CRAZYFLIE_Y = ("controller.r_roll", "controller.r_pitch", "controller.r_yaw")
#: Default inputs: attitude-rate PID outputs and the collective thrust command.
CRAZYFLIE_U = (
    "controller.cmd_roll",
    "controller.cmd_pitch",
    "controller.cmd_yaw",
    "controller.cmd_thrust",
)

# struct letter -> little-endian numpy type
_TYPES = {
    "f": "<f4",
    "d": "<f8",
    "b": "i1",
    "B": "u1",
    "h": "<i2",
    "H": "<u2",
    "i": "<i4",
    "I": "<u4",
    "q": "<i8",
    "Q": "<u8",
}
# Timestamp field per format version: (numpy type, seconds per tick)
_STAMP = {1: ("<u4", 1e-3), 2: ("<u8", 1e-6)}

# Units of the variables the CrazyPAD logs hold (README section 2); others are "".
_UNITS = {
    "controller.r_roll": "rad/s",
    "controller.r_pitch": "rad/s",
    "controller.r_yaw": "rad/s",
    "controller.cmd_roll": "cmd",
    "controller.cmd_pitch": "cmd",
    "controller.cmd_yaw": "cmd",
    "controller.cmd_thrust": "cmd",
    "controller.actuatorThrust": "cmd",
    "controller.ctr_yaw": "cmd",
    "controller.roll": "deg",
    "controller.pitch": "deg",
    "controller.yaw": "deg",
    "controller.rollRate": "deg/s",
    "controller.pitchRate": "deg/s",
    "controller.yawRate": "deg/s",
    "controller.accelz": "g",
    "stateEstimate.x": "m",
    "stateEstimate.y": "m",
    "stateEstimate.z": "m",
}


@dataclass(frozen=True)
class UsdEvent:
    """One event type of the header table.

    Attributes
    ----------
    id : int
        Event id as written before each record.
    name : str
        Event name, e.g. ``"fixedFrequency"``.
    variables : list of (str, str)
        ``(full name, struct letter)`` per variable, in payload order.
    """

    id: int
    name: str
    variables: list[tuple[str, str]]

    def record_dtype(self, version: int) -> np.dtype:
        """Packed record dtype: ``id``, ``timestamp``, then the variables.

        Parameters
        ----------
        version : int
            Format version: 1 has a uint32 millisecond timestamp, 2 a uint64 microsecond one.
        """
        fields = [("id", "<u2"), ("timestamp", _STAMP[version][0])]
        fields += [(name, _TYPES[c]) for name, c in self.variables]
        return np.dtype(fields)


@dataclass(frozen=True)
class UsdLog:
    """A decoded Crazyflie uSD log.

    Attributes
    ----------
    version : int
        Format version (1 or 2).
    events : list of UsdEvent
        The header's event table.
    data : dict of str to dict of str to ndarray
        Per event name, ``"timestamp"`` (seconds since boot, float64) and one array per
        variable, in record order. Events that never occur have empty arrays.
    header_bytes : int
        Size of the header (magic, version, table), i.e. the offset of the first record.
    crc_ok : bool
        Whether the trailing CRC-32 matched.
    complete : bool
        False when decoding stopped early (truncated record or unknown event id).
    stop_offset : int
        Byte offset where decoding stopped (the CRC offset when complete).
    problems : list of str
        What stopped decoding early, with byte offsets (empty when complete).
    """

    version: int
    events: list[UsdEvent]
    data: dict[str, dict[str, np.ndarray]]
    header_bytes: int
    crc_ok: bool
    complete: bool
    stop_offset: int
    problems: list[str] = field(default_factory=list)

    def variables(self) -> list[str]:
        """Every variable name, sorted."""
        return sorted(v for ev in self.events for v, _ in ev.variables)

    def event_of(self, variable: str) -> str:
        """Name of the event type that holds ``variable``.

        Parameters
        ----------
        variable : str
            Full variable name, e.g. ``"controller.r_roll"``.

        Raises
        ------
        KeyError
            If no event type has it.
        """
        for ev in self.events:
            if any(v == variable for v, _ in ev.variables):
                return ev.name
        raise KeyError(variable)


def _cstring(buf: bytes, pos: int, what: str, source: str) -> tuple[str, int]:
    end = buf.find(b"\x00", pos)
    if end < 0:
        raise FlightDataError(
            f"Crazyflie log {source!r} is truncated in its header: the {what} starting at "
            f"byte {pos} has no terminating NUL before the end of the file"
        )
    try:
        return buf[pos:end].decode("ascii"), end + 1
    except UnicodeDecodeError:
        raise FlightDataError(
            f"Crazyflie log {source!r} is corrupt: the {what} at byte {pos} is not ASCII "
            f"({buf[pos : min(end, pos + 16)]!r})"
        ) from None


def _u16(buf: bytes, pos: int, what: str, source: str) -> int:
    if pos + 2 > len(buf):
        raise FlightDataError(
            f"Crazyflie log {source!r} is truncated in its header: {what} at byte {pos} "
            f"needs 2 bytes, the file has {len(buf)}"
        )
    return struct.unpack_from("<H", buf, pos)[0]


def _parse_header(buf: bytes, source: str) -> tuple[int, list[UsdEvent], int]:
    if len(buf) < 5:
        raise FlightDataError(
            f"Crazyflie log {source!r} has {len(buf)} bytes, fewer than the 5-byte start of "
            "a header (magic, version, event count)"
        )
    if buf[0] != USD_MAGIC:
        raise FlightDataError(
            f"{source!r} is not a Crazyflie uSD log: byte 0 is 0x{buf[0]:02X}, expected 0xBC"
        )
    version = _u16(buf, 1, "the format version", source)
    if version not in _STAMP:
        raise FlightDataError(
            f"Crazyflie log {source!r} has format version {version} at byte 1; this reader "
            f"knows versions {sorted(_STAMP)}"
        )
    K = _u16(buf, 3, "the event count", source)
    pos = 5
    events: list[UsdEvent] = []
    for _ in range(K):
        eid = _u16(buf, pos, "an event id", source)
        name, pos = _cstring(buf, pos + 2, "event name", source)
        V = _u16(buf, pos, f"the variable count of event {name!r}", source)
        pos += 2
        variables = []
        for _ in range(V):
            at = pos
            desc, pos = _cstring(buf, pos, f"variable descriptor of event {name!r}", source)
            c = desc[-2:-1]
            if len(desc) < 4 or desc[-3] != "(" or desc[-1] != ")" or c not in _TYPES:
                raise FlightDataError(
                    f"Crazyflie log {source!r} has a malformed variable descriptor {desc!r} "
                    f"at byte {at} (event {name!r}); expected '<name>(<c>)' with <c> one of "
                    f"{sorted(_TYPES)}"
                )
            variables.append((desc[:-3], c))
        names = [v for v, _ in variables] + ["id", "timestamp"]  # record fields too
        twice = sorted({v for v in names if names.count(v) > 1})
        if twice:
            raise FlightDataError(
                f"Crazyflie log {source!r} is corrupt: event {name!r} in its header names "
                f"variable(s) {twice} twice (or as a record field 'id'/'timestamp'); each "
                "variable must appear once"
            )
        if any(e.id == eid for e in events):
            raise FlightDataError(
                f"Crazyflie log {source!r} defines event id {eid} twice in its header"
            )
        events.append(UsdEvent(eid, name, variables))
    return version, events, pos


def decode_usd(buf: bytes, *, source: str = "<bytes>", strict: bool = True) -> UsdLog:
    """Decode a Crazyflie uSD binary log held in memory.

    Parameters
    ----------
    buf : bytes
        The whole file.
    source : str, default="<bytes>"
        Name used in messages.
    strict : bool, default=True
        When True, a record cut short by the end of the data or an unknown event id raises
        :class:`FlightDataError` with the byte offset. When False, decoding stops there, a
        :class:`FDIWarning` says where, and the records decoded so far are kept.

    Returns
    -------
    UsdLog

    Raises
    ------
    FlightDataError
        Bad magic, unknown version, a truncated or malformed header, or (when ``strict``)
        a truncated record or unknown event id.

    Warns
    -----
    CRCMismatchWarning
        When the trailing CRC-32 does not match; every record is still decoded.

    Notes
    -----
    Records run up to the last 4 bytes (the CRC). Each run of same-type records is decoded
    with one ``np.frombuffer`` call on a packed structured dtype (no per-record Python loop).
    """
    buf = bytes(buf)
    version, events, header_bytes = _parse_header(buf, source)
    by_id = {e.id: e for e in events}
    dtypes = {e.id: e.record_dtype(version) for e in events}
    scale = _STAMP[version][1]
    end = len(buf) - 4
    problems: list[str] = []
    crc_ok = False
    if end < header_bytes:
        raise FlightDataError(
            f"Crazyflie log {source!r} ends at byte {len(buf)}, inside its header or before "
            f"the 4-byte CRC (the header alone is {header_bytes} bytes); the file is truncated"
        )
    stored = struct.unpack_from("<I", buf, end)[0]
    crc_ok = zlib.crc32(buf[:end]) == stored
    chunks: dict[int, list[np.ndarray]] = {e.id: [] for e in events}
    pos = header_bytes
    complete = True
    while pos < end:
        if end - pos < 2:
            problems.append(
                f"{end - pos} stray byte(s) at byte {pos} before the CRC; the file is truncated"
            )
            complete = False
            break
        eid = struct.unpack_from("<H", buf, pos)[0]
        if eid not in by_id:
            problems.append(
                f"unknown event id {eid} at byte {pos} (known ids {sorted(by_id)}); "
                "records cannot be followed past it"
            )
            complete = False
            break
        dt = dtypes[eid]
        size = dt.itemsize
        count = (end - pos) // size
        if count == 0:
            problems.append(
                f"record of event {by_id[eid].name!r} at byte {pos} needs {size} bytes but "
                f"only {end - pos} remain before the CRC; the file is truncated"
            )
            complete = False
            break
        # id field of every candidate record of this size: one strided read
        ids = np.ndarray((count,), dtype="<u2", buffer=buf, offset=pos, strides=(size,))
        diff = np.flatnonzero(ids != eid)
        run = int(diff[0]) if diff.size else count
        chunks[eid].append(np.frombuffer(buf, dtype=dt, count=run, offset=pos))
        pos += run * size
    if problems and strict:
        raise FlightDataError(f"Crazyflie log {source!r}: {problems[0]}")
    if problems:
        warnings.warn(
            f"Crazyflie log {source!r}: {problems[0]}; keeping the records before it",
            FDIWarning,
            stacklevel=2,
        )
    if not crc_ok:
        warnings.warn(
            f"Crazyflie log {source!r}: CRC-32 mismatch (stored 0x{stored:08X}, computed "
            f"0x{zlib.crc32(buf[:end]):08X} over bytes 0..{end - 1}); the records that "
            "decoded are kept",
            CRCMismatchWarning,
            stacklevel=2,
        )
    data: dict[str, dict[str, np.ndarray]] = {}
    for e in events:
        rec = np.concatenate(chunks[e.id]) if chunks[e.id] else np.zeros(0, dtypes[e.id])
        cols = {"timestamp": rec["timestamp"].astype(np.float64) * scale}
        for name, _ in e.variables:
            cols[name] = rec[name].copy()
        data[e.name] = cols
    return UsdLog(
        version=version,
        events=events,
        data=data,
        header_bytes=header_bytes,
        crc_ok=crc_ok,
        complete=complete,
        stop_offset=pos,
        problems=problems,
    )


def _resolve(names: Sequence[str], log: UsdLog, what: str, source: str) -> list[str]:
    """Full variable names; a bare name (``cmd_thrust``) is accepted when unique."""
    full = log.variables()
    out = []
    for n in names:
        if n in full:
            out.append(n)
            continue
        match = [v for v in full if v.split(".", 1)[-1] == n]
        if len(match) == 1:
            out.append(match[0])
            continue
        raise FlightDataError(
            f"Crazyflie log {source!r} has no variable {n!r} for {what}; its variables are {full}"
        )
    return out


def read_crazyflie(
    path: str | Path,
    *,
    y: Sequence[str] | None = None,
    u: Sequence[str] | None = None,
    label: str | None = None,
    strict: bool = True,
    data: bytes | None = None,
) -> Flight:
    """Read a Crazyflie uSD binary log into a :class:`Flight`.

    Parameters
    ----------
    path : str or Path
        The log file.
    y : sequence of str, optional
        Output variables. Default ``controller.r_roll, r_pitch, r_yaw`` (rad/s). A bare
        name such as ``"r_roll"`` is accepted when only one group has it.
    u : sequence of str, optional
        Input variables. Default ``controller.cmd_roll, cmd_pitch, cmd_yaw, cmd_thrust``
        (16-bit motor-command scale). All of y and u must belong to one event type, so
        they share its time stamps.
    label : str, optional
        The flight's health class.
    strict : bool, default=True
        See :func:`decode_usd`.
    data : bytes, optional
        The file's content when already read (avoids reading it twice).

    Returns
    -------
    Flight
        ``t`` in seconds on the aircraft's boot clock (not shifted to 0, like the
        manifest). ``meta``: ``airborne_threshold = 0`` on ``motor_channels =
        ["controller.cmd_thrust"]`` (when it is an input; ``cmd_thrust`` is exactly 0 on
        the ground), ``airborne_trim_s = [1.5, 1.0]``, ``rates_hz``, ``crc_ok``,
        ``version``.

    Raises
    ------
    FlightDataError
        Unknown variable (the message lists the variables), variables from different
        event types, no records, or a malformed file.
    """
    path = Path(path)
    source = str(path)
    buf = path.read_bytes() if data is None else data
    log = decode_usd(buf, source=source, strict=strict)
    y_full = _resolve(CRAZYFLIE_Y if y is None else _as_list(y), log, "y", source)
    u_full = _resolve(CRAZYFLIE_U if u is None else _as_list(u), log, "u", source)
    events = {log.event_of(v) for v in [*y_full, *u_full]}
    if len(events) != 1:
        raise FlightDataError(
            f"Crazyflie log {source!r}: y and u variables come from different event types "
            f"{sorted(events)}; pick variables logged in one event so they share time stamps"
        )
    ev = events.pop()
    cols = log.data[ev]
    t = cols["timestamp"]
    if t.size == 0:
        raise FlightDataError(
            f"Crazyflie log {source!r} has no {ev!r} records (the header defines it, but no "
            f"record follows byte {log.header_bytes})"
        )
    Y = np.column_stack([cols[v].astype(np.float64) for v in y_full])
    U = np.column_stack([cols[v].astype(np.float64) for v in u_full]) if u_full else None
    rate = float(1.0 / np.median(np.diff(t))) if t.size > 1 else float("nan")
    meta: dict[str, Any] = {
        "source": source,
        "name": path.stem,
        "format": "crazyflie",
        "version": log.version,
        "event": ev,
        "crc_ok": bool(log.crc_ok),
        "complete": bool(log.complete),
        "airborne_trim_s": [1.5, 1.0],
        "rates_hz": {v: rate for v in [*y_full, *u_full]},
        "y_default": list(CRAZYFLIE_Y),
        "u_default": list(CRAZYFLIE_U),
        "input_range": crazyflie_input_range(u_full),
    }
    if "controller.cmd_thrust" in u_full:
        meta["airborne_threshold"] = 0.0
        meta["motor_channels"] = ["controller.cmd_thrust"]
    return Flight(
        t,
        Y,
        U,
        y_names=y_full,
        u_names=u_full,
        y_units=[_UNITS.get(v, "") for v in y_full],
        u_units=[_UNITS.get(v, "") for v in u_full],
        label=label,
        meta=meta,
    )


def _as_list(x: Sequence[str] | str) -> list[str]:
    return [x] if isinstance(x, str) else list(x)
