"""PX4 ULog ``.ulg`` logs, read with pyulog.

Outputs default to ``vehicle_angular_velocity.xyz[0..2]`` (rad/s), falling back to
``sensor_combined.gyro_rad[0..2]`` in older logs. Inputs default to the motor channels:
``actuator_motors.control[..]`` (normalised 0..1) when logged, else the
``actuator_outputs`` instance and channels that drive the motors (PWM, us). Inputs are put
on the output time stamps by zero-order hold (PX4 holds an actuator output until the next
publication).
"""

from __future__ import annotations

import contextlib
import io
import re
import struct
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import FlightDataError, MotorNaNWarning
from .._events import as_events, empty_events
from .._flight import Flight
from ._ranges import ulog_input_range

__all__ = ["NAV_STATES", "ULOG_MAGIC", "read_ulog", "ulog_events", "PX4_Y", "PX4_Y_FALLBACK"]

#: First 7 bytes of every ULog file (magic and the start of the version byte).
ULOG_MAGIC = b"ULog\x01\x12\x35"

#: Default outputs.
PX4_Y = ("vehicle_angular_velocity.xyz[0]", "vehicle_angular_velocity.xyz[1]",
         "vehicle_angular_velocity.xyz[2]")  # fmt: skip
#: Outputs of logs without ``vehicle_angular_velocity``.
PX4_Y_FALLBACK = ("sensor_combined.gyro_rad[0]", "sensor_combined.gyro_rad[1]",
                  "sensor_combined.gyro_rad[2]")  # fmt: skip

# MAV_TYPE -> number of lift motors (quad 2, hexa 13, octo 14, tri 15, VTOL quadplanes
# 19..22 carry four lift motors, coaxial 3 two).
_MOTORS_BY_MAV_TYPE = {2: 4, 3: 2, 13: 6, 14: 8, 15: 3, 19: 4, 20: 4, 21: 4, 22: 4}
_SPEC = re.compile(r"^([A-Za-z0-9_]+)(?:\[(\d+)\])?\.(.+)$")


def _ulog_truncation(buf: bytes) -> int | None:
    """Offset of a message cut by the end of the file, or None when it ends cleanly."""
    pos = 16  # file header: magic (7), version (1), timestamp (8)
    n = len(buf)
    while pos + 3 <= n:
        (size,) = struct.unpack_from("<H", buf, pos)
        if pos + 3 + size > n:
            return pos
        pos += 3 + size
    return None if pos == n else pos


class _ReadLoop(Exception):
    """pyulog read far more than the file holds: it is going round in circles."""


class _BoundedFile(io.BytesIO):
    """The file's bytes for pyulog, refusing to hand out many times their size.

    pyulog (``_read_file_definitions``) steps back over a corrupt message header and can
    loop for ever near the end of a damaged file. A sound read touches each byte about
    once, in calls of at least 3 bytes each, so a budget of ``8 x size + 1 MiB`` bytes and
    ``size / 2 + 10 000`` calls only stops such loops.
    """

    def __init__(self, data: bytes) -> None:
        super().__init__(data)
        self._bytes_left = 8 * len(data) + 2**20
        self._calls_left = len(data) // 2 + 10_000

    def read(self, size: int | None = -1) -> bytes:
        self._calls_left -= 1
        out = super().read(size)
        self._bytes_left -= len(out)
        if self._bytes_left < 0 or self._calls_left < 0:
            raise _ReadLoop(f"pyulog kept re-reading the file (last at byte {self.tell()})")
        return out


def _open(path: Path, topics: list[str] | None, data: bytes | None = None) -> Any:
    from pyulog import ULog

    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            src = str(path) if data is None else _BoundedFile(data)
            log = ULog(src, message_name_filter_list=topics)
    except _ReadLoop as exc:
        raise FlightDataError(
            f"ULog file {str(path)!r} is corrupt: {exc}, a damaged message header makes it "
            "loop; the file cannot be read"
        ) from None
    except Exception as exc:  # pyulog raises OSError/struct.error/... on corrupt input
        raise FlightDataError(
            f"ULog file {str(path)!r} cannot be parsed by pyulog ({type(exc).__name__}: "
            f"{exc}); the file is corrupt or truncated"
        ) from None
    if log.file_corruption:
        raise FlightDataError(
            f"ULog file {str(path)!r} is corrupt: pyulog reports "
            f"{out.getvalue().strip().splitlines()[:1] or ['a corrupt definitions section']}"
        )
    return log


def _topics(log: Any) -> dict[tuple[str, int], Any]:
    return {(d.name, d.multi_id): d for d in log.data_list}


def _available(topics: dict[tuple[str, int], Any]) -> list[str]:
    out = []
    for (name, inst), d in topics.items():
        pre = name if inst == 0 else f"{name}[{inst}]"
        out += [f"{pre}.{k}" for k in d.data if k not in ("timestamp",)]
    return sorted(out)


def _lookup(spec: str, topics: dict[tuple[str, int], Any], what: str, source: str) -> Any:
    m = _SPEC.match(spec)
    key = None if m is None else (m.group(1), int(m.group(2) or 0))
    if key is None or key not in topics or m.group(3) not in topics[key].data:
        avail = _available(topics)
        shown = avail if len(avail) <= 60 else [a for a in avail if key and a.startswith(key[0])]
        raise FlightDataError(
            f"ULog file {source!r} has no channel {spec!r} for {what}; name channels as "
            f"'topic.field' or 'topic[instance].field'; available: {shown or avail[:60]}"
        )
    d = topics[key]
    return d.data["timestamp"].astype(np.float64) * 1e-6, d.data[m.group(3)].astype(np.float64)


def _default_u(
    topics: dict[tuple[str, int], Any], params: dict[str, Any]
) -> tuple[list[str], str, float]:
    """Default motor inputs, their unit and an airborne threshold on their mean."""
    n_motors = params.get("CA_ROTOR_COUNT")
    if not n_motors:
        n_motors = _MOTORS_BY_MAV_TYPE.get(int(params.get("MAV_TYPE", 2)), 4)
    n_motors = int(n_motors)
    if ("actuator_motors", 0) in topics:
        names = [f"actuator_motors.control[{i}]" for i in range(n_motors)]
        # Choice: airborne when the mean normalised motor command exceeds 0.15.
        return names, "1", 0.15
    funcs = {
        int(m.group(1)): int(v)
        for k, v in params.items()
        if (m := re.fullmatch(r"PWM_MAIN_FUNC(\d+)", k))
    }
    motor_idx = sorted(i - 1 for i, f in funcs.items() if 101 <= f <= 112)
    if ("actuator_outputs", 0) not in topics:
        raise FlightDataError(
            "the log has neither actuator_motors nor actuator_outputs; pass u=[...] "
            "naming the input channels"
        )
    if not motor_idx:
        motor_idx = list(range(n_motors))
    names = [f"actuator_outputs.output[{i}]" for i in motor_idx]
    pwm_min = float(params.get("PWM_MAIN_MIN1", -1))
    if pwm_min <= 0:
        pwm_min = float(params.get("PWM_MIN", 1000))
    pwm_max = float(params.get("PWM_MAX", 2000))
    # Choice: airborne when the mean motor PWM exceeds PWM_MIN + 25 % of the PWM range.
    return names, "us", pwm_min + 0.25 * (pwm_max - pwm_min)


_UNITS = (
    ("vehicle_angular_velocity.xyz", "rad/s"),
    ("sensor_combined.gyro_rad", "rad/s"),
    ("sensor_gyro.", "rad/s"),
    ("sensor_combined.accelerometer_m_s2", "m/s/s"),
    ("vehicle_attitude.q", ""),
    ("actuator_outputs", "us"),
    ("actuator_motors.control", "1"),
)


def _unit(spec: str) -> str:
    """Unit of a channel from its topic and field name (ULog carries no units)."""
    topic_field = re.sub(r"\[\d+\]\.", ".", spec, count=1)
    for prefix, unit in _UNITS:
        if topic_field.startswith(prefix):
            return unit
    return ""


def _hold(t: np.ndarray, tu: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Zero-order hold of (tu, x) at times t; before the first sample, the first value."""
    idx = np.clip(np.searchsorted(tu, t, side="right") - 1, 0, tu.size - 1)
    return x[idx]


def _motor_nan_to_zero(U: np.ndarray, names: Sequence[str], source: str) -> np.ndarray:
    """The default motor inputs with NaN read as 0, one :class:`MotorNaNWarning` per channel.

    Choice: PX4 writes NaN to ``actuator_motors.control[i]`` for a motor that is stopped
    (disarmed, or a slot it does not drive), so 0 (no thrust) is what the sample means and
    the flight stays usable; the warning says how many samples were read so, because a
    motor that reads NaN in the air is a logging fault a detector would take for a stop.
    """
    bad = np.isnan(U).sum(axis=0)
    for name, n in zip(names, bad):
        if n:
            warnings.warn(
                MotorNaNWarning(
                    f"ULog file {source!r}: motor input {name!r} has {int(n)} NaN sample(s) "
                    f"of {U.shape[0]}, read as 0 (PX4 writes NaN for a stopped motor); pass "
                    "u=[...] to read the channels as logged",
                    channel=str(name),
                    count=int(n),
                ),
                stacklevel=4,
            )
    return np.nan_to_num(U, nan=0.0) if bad.any() else U


def _airborne_from_land_detector(topics: dict[tuple[str, int], Any]) -> list[list[float]] | None:
    d = topics.get(("vehicle_land_detected", 0))
    if d is None or "landed" not in d.data:
        return None
    t = d.data["timestamp"].astype(np.float64) * 1e-6
    landed = d.data["landed"].astype(bool)
    runs, start = [], None
    for ti, ld in zip(t, landed):
        if not ld and start is None:
            start = float(ti)
        elif ld and start is not None:
            runs.append([start, float(ti)])
            start = None
    if start is not None:
        runs.append([start, float(t[-1])])
    return runs


#: PX4 ``vehicle_status.nav_state`` numbers (``msg/VehicleStatus.msg``).
NAV_STATES = {
    0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER",
    5: "AUTO_RTL", 10: "ACRO", 12: "DESCEND", 13: "TERMINATION", 14: "OFFBOARD",
    15: "STAB", 17: "AUTO_TAKEOFF", 18: "AUTO_LAND", 19: "AUTO_FOLLOW_TARGET",
    20: "AUTO_PRECLAND", 21: "ORBIT", 22: "AUTO_VTOL_TAKEOFF",
}  # fmt: skip


def _changes(d: Any, field: str) -> list[tuple[float, float, float]]:
    """``(time_s, new, old)`` wherever a topic field changes value (not its first sample)."""
    if d is None or field not in d.data or d.data[field].size < 2:
        return []
    t = d.data["timestamp"].astype(np.float64) * 1e-6
    x = d.data[field].astype(np.float64)
    at = np.flatnonzero(x[1:] != x[:-1]) + 1
    return [(float(t[i]), float(x[i]), float(x[i - 1])) for i in at]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.number)) and not isinstance(v, bool)


def _numeric_params(params: Any) -> dict[str, float]:
    """Parameters whose value is a number (a damaged log can give bytes or strings)."""
    return {k: float(v) for k, v in params.items() if _is_number(v)}


def ulog_events(log: Any, topics: dict[tuple[str, int], Any]) -> Any:
    """The event table of a ULog (see :mod:`flightdata._events` for the columns).

    ``message`` rows for the ``logging`` messages (tagged ones too; ``name`` is the
    severity, e.g. ``"info"``), ``param`` rows for parameters changed during the log with a
    new value, ``arming`` / ``nav_state`` rows where ``vehicle_status`` changes
    (``arming_state == 2`` is armed), and ``landed`` rows where
    ``vehicle_land_detected.landed`` changes.
    """
    rows: list[dict[str, Any]] = []
    msgs = list(log.logged_messages)
    for tagged in getattr(log, "logged_messages_tagged", {}).values():
        msgs += list(tagged)
    for m in msgs:
        level = m.log_level_str().lower() if hasattr(m, "log_level_str") else ""
        rows.append({"time": m.timestamp * 1e-6, "kind": "message", "name": level,
                     "text": str(m.message)})  # fmt: skip
    last = _numeric_params(log.initial_parameters)
    for ts, name, value in log.changed_parameters:
        if not _is_number(value):  # a damaged parameter message
            continue
        v = float(value)
        if name in last and v != last[name]:
            rows.append({"time": ts * 1e-6, "kind": "param", "name": name,
                         "text": f"{name} {last[name]:g} -> {v:g}", "value": v,
                         "previous": last[name]})  # fmt: skip
        last[name] = v
    status = topics.get(("vehicle_status", 0))
    for ti, new, old in _changes(status, "arming_state"):
        if (new == 2) != (old == 2):
            name = "armed" if new == 2 else "disarmed"
            rows.append({"time": ti, "kind": "arming", "name": name, "text": name,
                         "value": float(new == 2), "previous": float(old == 2)})  # fmt: skip
    for ti, new, old in _changes(status, "nav_state"):
        name = NAV_STATES.get(int(new), f"NAV_STATE{int(new)}")
        rows.append({"time": ti, "kind": "nav_state", "name": name, "text": name,
                     "value": new, "previous": old})  # fmt: skip
    for ti, new, old in _changes(topics.get(("vehicle_land_detected", 0)), "landed"):
        name = "landed" if new else "in_air"
        rows.append({"time": ti, "kind": "landed", "name": name, "text": name,
                     "value": new, "previous": old})  # fmt: skip
    return as_events(rows) if rows else empty_events()


def read_ulog(
    path: str | Path,
    *,
    y: Sequence[str] | None = None,
    u: Sequence[str] | None = None,
    label: str | None = None,
    data: bytes | None = None,
) -> Flight:
    """Read a PX4 ULog file into a :class:`Flight`.

    Parameters
    ----------
    path : str or Path
        The ``.ulg`` file.
    y : sequence of str, optional
        Output channels as ``"topic.field"`` or ``"topic[instance].field"``, all from one
        topic instance, whose time stamps become ``t``. Default
        ``vehicle_angular_velocity.xyz[0..2]``, else ``sensor_combined.gyro_rad[0..2]``
        (rad/s).
    u : sequence of str, optional
        Input channels. Default ``actuator_motors.control[0..n-1]`` when logged, else
        ``actuator_outputs.output[..]`` of instance 0 on the motor outputs
        (``PWM_MAIN_FUNCi`` = 101..112 when the log has them, else the first n outputs).
        n is ``CA_ROTOR_COUNT``, else derived from ``MAV_TYPE`` (quad 4, hexa 6, octo 8).
    label : str, optional
        The flight's health class.
    data : bytes, optional
        The file's content, when already read.

    Returns
    -------
    Flight
        ``t`` in seconds on the log's boot clock; inputs by zero-order hold on the output
        times (the first input value is held back to the first output sample).
        ``meta["ever_airborne"]`` is False when the log never leaves the ground: from
        ``vehicle_land_detected.landed`` when logged (``meta["airborne_intervals_s"]``),
        else from the motor threshold ``meta["airborne_threshold"]``; :meth:`Flight.airborne`
        then raises :class:`FlightDataError`. ``events``: see :func:`ulog_events`.

    Raises
    ------
    FlightDataError
        Unknown channel (the message lists the available ones), no gyro topic, a file that
        pyulog cannot parse, or one it reports corrupt.

    Warns
    -----
    MotorNaNWarning
        Once per default motor input holding NaN samples (PX4's value for a stopped
        motor), which are read as 0; inputs named with ``u=`` are kept as logged.
    """
    path = Path(path)
    source = str(path)
    buf = path.read_bytes() if data is None else data
    log = _open(path, None, buf)
    topics = _topics(log)
    params = _numeric_params(log.initial_parameters)
    if ("vehicle_angular_velocity", 0) in topics:
        default_y = list(PX4_Y)
    elif ("sensor_combined", 0) in topics:
        default_y = list(PX4_Y_FALLBACK)
    else:
        default_y = []
    if y is None:
        if default_y:
            y_specs = default_y
        else:
            raise FlightDataError(
                f"ULog file {source!r} has neither vehicle_angular_velocity nor "
                "sensor_combined; pass y=[...] naming the output channels"
            )
    else:
        y_specs = [y] if isinstance(y, str) else list(y)
    threshold = None
    if u is None:
        try:
            u_specs, _, threshold = _default_u(topics, params)
        except FlightDataError as exc:
            raise FlightDataError(f"ULog file {source!r}: {exc}") from None
        motors = list(u_specs)
    else:
        u_specs, motors = ([u] if isinstance(u, str) else list(u)), []
    y_topics = {_SPEC.match(s).group(1, 2) if _SPEC.match(s) else s for s in y_specs}
    if len(y_topics) != 1:
        raise FlightDataError(
            f"ULog file {source!r}: y channels {y_specs} come from several topics; take all "
            "outputs from one topic instance"
        )
    ycols = [_lookup(s, topics, "y", source) for s in y_specs]
    t = ycols[0][0]
    if t.size == 0:
        raise FlightDataError(f"ULog file {source!r} has no samples of {y_specs[0]!r}")
    Y = np.column_stack([c[1] for c in ycols])
    ucols = [_lookup(s, topics, "u", source) for s in u_specs]
    U = np.column_stack([_hold(t, tu, x) for tu, x in ucols]) if ucols else None
    if U is not None:
        if u is None:
            U = _motor_nan_to_zero(U, u_specs, source)
    rates = {s: float(1 / np.median(np.diff(c[0]))) if c[0].size > 1 else float("nan")
             for s, c in zip([*y_specs, *u_specs], [*ycols, *ucols])}  # fmt: skip
    meta: dict[str, Any] = {
        "source": source,
        "name": path.stem,
        "format": "ulog",
        "y_default": default_y,
        "u_default": list(motors),
        "rates_hz": rates,
        "sys_name": str(log.msg_info_dict.get("sys_name", "")),
        "ver_hw": str(log.msg_info_dict.get("ver_hw", "")),
        "params": {
            k: float(params[k])
            for k in ("MAV_TYPE", "SYS_AUTOSTART", "CA_ROTOR_COUNT", "PWM_MIN", "PWM_MAX")
            if k in params
        },
    }
    if motors and threshold is not None:
        meta["motor_channels"] = motors
        meta["airborne_threshold"] = float(threshold)
        meta["airborne_trim_s"] = [1.0, 1.0]
    meta["input_range"] = ulog_input_range(params, u_specs)
    runs = _airborne_from_land_detector(topics)
    if runs is not None:
        meta["airborne_intervals_s"] = runs
        meta["ever_airborne"] = bool(runs)
    elif U is not None and motors:
        meta["ever_airborne"] = bool((U.mean(axis=1) > threshold).any())
    cut = _ulog_truncation(buf)
    if cut is not None:
        meta["truncated_at_byte"] = cut
    return Flight(
        t,
        Y,
        U,
        y_names=y_specs,
        u_names=u_specs,
        y_units=[_unit(v) for v in y_specs],
        u_units=[_unit(v) for v in u_specs],
        label=label,
        meta=meta,
        events=ulog_events(log, topics),
    )
