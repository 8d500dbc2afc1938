"""ArduPilot DataFlash ``.bin`` logs, read with pymavlink's indexer and decoded with NumPy.

pymavlink's :class:`~pymavlink.DFReader.DFReader_binary` scans the file once (its Cython
indexer) and gives the message formats (FMT), units (FMTU/UNIT) and the byte offset of
every message per type. This module then decodes only the message types it needs, each in
one vectorised step: gather the bytes of all messages of a type with one fancy index and
view them through a packed structured dtype built from the FMT format string. That avoids
building one Python object per message (``recv_match``), which dominates the reading time
of a plain pymavlink loop (see ``benchmarks/bench_readers.py``).
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import re
import sys
import tempfile
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import FDIWarning, FlightDataError
from .._flight import Flight
from ._ardupilot_events import dataflash_events
from ._gpstime import first_fix_utc
from ._ranges import dataflash_input_range

__all__ = ["DATAFLASH_MAGIC", "DataFlashLog", "read_dataflash", "ARDUPILOT_Y", "ARDUPILOT_IMU_Y"]

#: First two bytes of every DataFlash message.
DATAFLASH_MAGIC = b"\xa3\x95"

#: Default outputs: measured body rates, deg/s (~9.8 Hz).
ARDUPILOT_Y = ("RATE.R", "RATE.P", "RATE.Y")
#: ``y="imu"``: gyro of IMU instance 0, rad/s (~25 Hz).
ARDUPILOT_IMU_Y = ("IMU.GyrX", "IMU.GyrY", "IMU.GyrZ")

# DataFlash format letter -> (numpy type, multiplier). Same table as pymavlink's
# FORMAT_TO_STRUCT; the multipliers of c/C/e/E/L are applied, as pymavlink does.
_DF_TYPES: dict[str, tuple[str, float | None]] = {
    "a": ("(32,)<i2", None),
    "b": ("i1", None),
    "B": ("u1", None),
    "g": ("<f2", None),
    "h": ("<i2", None),
    "H": ("<u2", None),
    "i": ("<i4", None),
    "I": ("<u4", None),
    "f": ("<f4", None),
    "d": ("<f8", None),
    "n": ("S4", None),
    "N": ("S16", None),
    "Z": ("S64", None),
    "c": ("<i2", 0.01),
    "C": ("<u2", 0.01),
    "e": ("<i4", 0.01),
    "E": ("<u4", 0.01),
    "L": ("<i4", 1e-7),
    "M": ("u1", None),
    "q": ("<i8", None),
    "Q": ("<u8", None),
}

# Parameters copied into Flight.meta["params"] when the log has them.
_PARAMS_OF_INTEREST = (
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
# SERVOx_FUNCTION values of motors 1..12 (ArduPilot: 33..40 motors 1-8, 82..85 motors 9-12)
_MOTOR_FUNCTIONS = {**{33 + k: k + 1 for k in range(8)}, **{82 + k: k + 9 for k in range(4)}}
_FIELD = re.compile(r"^([A-Za-z0-9_]+)(?:\[(\d+)\])?\.([A-Za-z0-9_]+)$")


@contextlib.contextmanager
def _quiet_c_output() -> Iterator[None]:
    """Send file descriptors 1 and 2 to a scratch file while pymavlink's C indexer runs.

    Its Cython indexer prints one ``bad header`` line per corrupt byte with C ``printf``,
    which ``contextlib.redirect_stdout`` cannot catch. Corruption is reported instead by a
    warning built from the message offsets (:meth:`DataFlashLog._skipped_regions`).
    """
    saved: list[tuple[int, int]] = []
    with tempfile.TemporaryFile() as scratch:
        try:
            for fd in (1, 2):
                with contextlib.suppress(Exception):
                    (sys.stdout if fd == 1 else sys.stderr).flush()
                saved.append((fd, os.dup(fd)))
                os.dup2(scratch.fileno(), fd)
        except OSError:
            pass  # no real descriptors (embedded interpreter): leave output alone
        try:
            yield
        finally:
            with contextlib.suppress(Exception):
                ctypes.CDLL(None).fflush(None)
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)


def _indexer_class() -> type:
    """pymavlink's binary reader without its clock set-up.

    ``DFReader_binary.__init__`` indexes the file (fast, Cython) and then ``init_clock``
    parses messages one by one looking for GPS time, which takes most of its time. This
    module reads ``TimeUS`` itself, so the subclass installs the plain microsecond clock.
    """
    from pymavlink import DFReader

    class _Indexer(DFReader.DFReader_binary):
        def __init__(self, filename: str) -> None:
            try:
                super().__init__(filename)
            except BaseException:
                # pymavlink leaves its file and mmap open when indexing fails
                for handle in ("data_map", "filehandle"):
                    with contextlib.suppress(Exception):
                        getattr(self, handle).close()
                raise

        def init_clock(self) -> None:
            self._rewind()
            self.init_clock_usec()
            self._rewind()

    return _Indexer


class DataFlashLog:
    """Vectorised access to the messages of one DataFlash log.

    Parameters
    ----------
    path : str or Path
        The ``.bin`` file.
    data : bytes, optional
        The file's content, when already read.

    Raises
    ------
    FlightDataError
        When pymavlink cannot index the file (the message names the file and pymavlink's
        reason) or the file holds no message formats.
    """

    def __init__(self, path: str | Path, data: bytes | None = None) -> None:
        self.path = Path(path)
        self.source = str(path)
        raw = self.path.read_bytes() if data is None else data
        self.buf = np.frombuffer(raw, dtype=np.uint8)
        err = io.StringIO()
        try:
            with (
                _quiet_c_output(),
                contextlib.redirect_stderr(err),
                contextlib.redirect_stdout(err),
            ):
                reader = _indexer_class()(self.source)
        except Exception as exc:  # pymavlink raises bare Exceptions on corrupt input
            raise FlightDataError(
                f"DataFlash log {self.source!r} cannot be indexed by pymavlink "
                f"({type(exc).__name__}: {exc}); the file is corrupt or truncated"
            ) from None
        try:
            self.formats = {f.name: f for k, f in reader.formats.items() if k != 0x80}
            self.formats["FMT"] = reader.formats[0x80]
            self.offsets = {
                f.name: np.asarray(reader.offsets[k], dtype=np.int64)
                for k, f in reader.formats.items()
                if len(reader.offsets[k])
            }
        finally:
            with contextlib.suppress(Exception):
                reader.close()
        self.messages_on_stderr = [ln for ln in err.getvalue().splitlines() if ln.strip()]
        self.skipped = self._skipped_regions()
        # A message cut by the end of the file (ArduPilot logs often end so).
        self.truncated_at_byte: int | None = None
        for name, offs in self.offsets.items():
            if name in self.formats and offs.size and offs[-1] + self.formats[name].len > len(raw):
                self.truncated_at_byte = int(offs[-1])
        self._cache: dict[str, np.ndarray] = {}
        if len(self.formats) <= 1:
            raise FlightDataError(
                f"DataFlash log {self.source!r} holds no message formats (FMT) in its "
                f"{self.buf.size} bytes; the file is empty, truncated or not a DataFlash log"
            )

    def _skipped_regions(self) -> list[tuple[int, int]]:
        """``(offset, n_bytes)`` of every stretch the indexer skipped as corrupt.

        Messages are back to back in a sound log, so each one starts where the previous one
        ends; a gap between them is bytes that did not parse as a message.
        """
        known = [n for n in self.offsets if n in self.formats]
        if not known:
            return []
        starts = np.concatenate([self.offsets[n] for n in known])
        ends = np.concatenate([self.offsets[n] + self.formats[n].len for n in known])
        order = np.argsort(starts, kind="stable")
        starts, ends = starts[order], ends[order]
        prev_end = np.concatenate([[0], ends[:-1]])
        gap = starts - prev_end
        return [(int(a), int(g)) for a, g in zip(prev_end[gap > 0], gap[gap > 0])]

    def names(self) -> list[str]:
        """Message types that occur in the log, sorted."""
        return sorted(n for n in self.offsets if n in self.formats)

    def columns(self, name: str) -> list[str]:
        """Field names of message type ``name``.

        Parameters
        ----------
        name : str
            Message type, e.g. ``"RATE"``.
        """
        return list(self.formats[name].columns)

    def unit(self, name: str, col: str) -> str:
        """Unit of a field from FMTU/UNIT, or ``""``.

        Parameters
        ----------
        name : str
            Message type, e.g. ``"RATE"``.
        col : str
            Field name, e.g. ``"R"`` (unit ``"deg/s"``).
        """
        f = self.formats[name]
        units = getattr(f, "units", None)
        if not units:
            return ""
        i = f.columns.index(col)
        return "" if i >= len(units) or units[i] is None else str(units[i])

    def dtype(self, name: str) -> np.dtype:
        """Packed dtype of the message body (after the 3-byte header).

        Parameters
        ----------
        name : str
            Message type; its FMT format string gives one field per letter.
        """
        f = self.formats[name]
        fields = []
        for col, c in zip(f.columns, f.format):
            if c not in _DF_TYPES:
                raise FlightDataError(
                    f"DataFlash log {self.source!r}: message {name} uses the unknown format "
                    f"letter {c!r} (field {col}); known letters are {sorted(_DF_TYPES)}"
                )
            fields.append((col, _DF_TYPES[c][0]))
        try:
            return np.dtype(fields)
        except (TypeError, ValueError) as exc:  # e.g. a field name given twice
            raise FlightDataError(
                f"DataFlash log {self.source!r}: the FMT message of {name} gives fields "
                f"{list(f.columns)} that cannot be decoded ({exc}); the FMT is corrupt"
            ) from None

    def records(self, name: str) -> np.ndarray:
        """All complete messages of type ``name`` as one structured array (no scaling).

        Parameters
        ----------
        name : str
            Message type. Its messages are gathered with one fancy index at the offsets
            from pymavlink's index; a message cut by the end of the file is left out.
        """
        if name in self._cache:
            return self._cache[name]
        dt = self.dtype(name)
        f = self.formats[name]
        offs = self.offsets.get(name, np.zeros(0, np.int64))
        if dt.itemsize + 3 != f.len:
            raise FlightDataError(
                f"DataFlash log {self.source!r}: FMT says message {name} is {f.len} bytes but "
                f"its format {f.format!r} adds up to {dt.itemsize + 3}; the FMT is corrupt"
            )
        whole = offs + f.len <= self.buf.size
        offs = offs[whole]
        idx = offs[:, None] + 3 + np.arange(dt.itemsize)[None, :]
        rec = np.ascontiguousarray(self.buf[idx]).view(dt).ravel()
        self._cache[name] = rec
        return rec

    def field(self, name: str, col: str, instance: int | None = None) -> tuple[np.ndarray, ...]:
        """``(time_s, values)`` of one field, scaled like pymavlink, for one instance.

        Parameters
        ----------
        name : str
            Message type.
        col : str
            Field name.
        instance : int, optional
            Instance number for message types with instances (default 0).

        Returns
        -------
        (ndarray, ndarray)
            ``TimeUS / 1e6`` in seconds since boot, and the values as float64 with the
            format letter's multiplier applied (c/C/e/E: 0.01, L: 1e-7).
        """
        self.need(name, "TimeUS", col)
        rec = self.select_instance(name, instance)
        f = self.formats[name]
        c = f.format[f.columns.index(col)]
        x = rec[col].astype(np.float64)
        mult = _DF_TYPES[c][1]
        if mult is not None:
            x = x * mult
        return rec["TimeUS"].astype(np.float64) * 1e-6, x

    def instance_field(self, name: str) -> str | None:
        """The field that numbers instances of ``name`` (e.g. ``I`` for IMU), if any.

        Parameters
        ----------
        name : str
            Message type.
        """
        f = self.formats[name]
        inst = getattr(f, "instance_field", None)
        if inst:
            return str(inst)
        return "I" if "I" in f.columns and f.format[f.columns.index("I")] == "B" else None

    def select_instance(self, name: str, instance: int | None) -> np.ndarray:
        """Messages of ``name`` of one instance (default 0 when the type has instances).

        Parameters
        ----------
        name : str
            Message type.
        instance : int or None
            Instance number; ignored for message types without instances.
        """
        rec = self.records(name)
        inst = self.instance_field(name)
        if inst is None:
            return rec
        k = 0 if instance is None else instance
        sel = rec[rec[inst] == k]
        if sel.size == 0 and rec.size:
            raise FlightDataError(
                f"DataFlash log {self.source!r}: message {name} has no instance {inst} = {k}; "
                f"its instances are {sorted(set(rec[inst].tolist()))}"
            )
        return sel

    def need(self, name: str, *cols: str) -> None:
        """Raise :class:`FlightDataError` unless message ``name``'s FMT has fields ``cols``.

        A damaged FMT message can rename or drop fields (``TimeUS``, PARM's ``Name``).
        """
        missing = [c for c in cols if c not in self.formats[name].columns]
        if missing:
            raise FlightDataError(
                f"DataFlash log {self.source!r}: the FMT message of {name} has no field(s) "
                f"{missing} (its fields are {list(self.formats[name].columns)}); the FMT is "
                f"corrupt, so {name} cannot be read"
            )

    def params(self) -> dict[str, float]:
        """Parameter values from PARM, first value of each name (the values at log start)."""
        if "PARM" not in self.offsets:
            return {}
        self.need("PARM", "Name", "Value")
        rec = self.records("PARM")
        names = [bytes(n).split(b"\x00", 1)[0].decode("ascii", "replace") for n in rec["Name"]]
        out: dict[str, float] = {}
        for n, v in zip(names, rec["Value"].astype(np.float64)):
            out.setdefault(n, float(v))
        return out

    def text_messages(self) -> list[str]:
        """The MSG texts (firmware, frame, ...), in log order."""
        if "MSG" not in self.offsets:
            return []
        self.need("MSG", "Message")
        rec = self.records("MSG")
        return [bytes(m).split(b"\x00", 1)[0].decode("ascii", "replace") for m in rec["Message"]]

    def available(self) -> list[str]:
        """Every ``MSG.Field`` in the log, sorted (for error messages)."""
        return sorted(
            f"{n}.{c}" for n in self.names() for c in self.columns(n) if c not in ("TimeUS",)
        )


def _parse(spec: str, log: DataFlashLog, what: str) -> tuple[str, int | None, str]:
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


def _motor_channels(params: dict[str, float], log: DataFlashLog) -> list[str]:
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


def _median_rate(t: np.ndarray) -> float:
    return float(1.0 / np.median(np.diff(t))) if t.size > 1 else float("nan")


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
    motors = _motor_channels(params, log)
    u_specs = list(motors) if u is None else ([u] if isinstance(u, str) else list(u))
    if pairing not in ("auto", "nearest", "linear"):
        raise FlightDataError(
            f"parameter 'pairing' of read_dataflash must be one of ['auto', 'linear', "
            f"'nearest'], got {pairing!r}"
        )
    ys = [_parse(s, log, "y") for s in y_specs]
    us = [_parse(s, log, "u") for s in u_specs]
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
    rates = {s: _median_rate(t) for s in y_specs}
    keep = np.ones(t.size, dtype=bool)
    U_cols = []
    offsets: list[np.ndarray] = []
    for spec, (msg, inst, col) in zip(u_specs, us):
        tu, x = log.field(msg, col, inst)
        rates[spec] = _median_rate(tu)
        if (msg, inst) == (ymsg, yinst):
            U_cols.append(x)
            continue
        if tu.size == 0:
            raise FlightDataError(
                f"DataFlash log {source!r} has no complete {msg} message for u channel {spec!r}"
            )
        how = pairing
        if how == "auto":
            ratio = rates[spec] / rates[y_specs[0]] if tu.size > 1 and t.size > 1 else 1.0
            how = "nearest" if 0.8 <= ratio <= 1.25 else "linear"
        if how == "nearest":
            # nearest input message to each output time, kept when < half a period away
            right = np.clip(np.searchsorted(tu, t), 0, tu.size - 1)
            left = np.clip(right - 1, 0, tu.size - 1)
            pick = np.where(np.abs(t - tu[left]) <= np.abs(tu[right] - t), left, right)
            half = 0.5 / rates[y_specs[0]] if np.isfinite(rates[y_specs[0]]) else np.inf
            keep &= np.abs(tu[pick] - t) <= half
            offsets.append(np.abs(tu[pick] - t))
            U_cols.append(x[pick])
        else:
            keep &= (t >= tu[0]) & (t <= tu[-1])
            U_cols.append(np.interp(t, tu, x))
    if not keep.any():
        raise FlightDataError(
            f"DataFlash log {source!r}: no {ymsg} sample has an input message {u_specs} "
            "close enough to pair with; choose inputs logged during the same period"
        )
    U = np.column_stack(U_cols)[keep] if U_cols else None
    meta: dict[str, Any] = {
        "source": source,
        "name": log.path.stem,
        "format": "dataflash",
        "y_default": list(ARDUPILOT_Y),
        "u_default": list(motors),
        "rates_hz": rates,
        "params": {k: params[k] for k in _PARAMS_OF_INTEREST if k in params},
        "dropped_unpaired": int((~keep).sum()),
    }
    if offsets and keep.any():
        # largest time between an output sample and the input message paired with it
        meta["pair_max_offset_s"] = float(max(o[keep].max() for o in offsets))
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
        U,
        y_names=y_specs,
        u_names=u_specs,
        y_units=[log.unit(m, c) for m, _, c in ys],
        u_units=[log.unit(m, c) for m, _, c in us],
        label=label,
        meta=meta,
        events=dataflash_events(log, vehicle),
    )
