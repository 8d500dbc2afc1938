"""The DataFlash message parser: FMT formats, units and every record of a type as one array.

pymavlink's :class:`~pymavlink.DFReader.DFReader_binary` scans the file once (its Cython
indexer) and gives the message formats (FMT), units (FMTU/UNIT) and the byte offset of
every message per type. :class:`DataFlashLog` then decodes only the message types it is
asked for, each in one vectorised step: gather the bytes of all messages of a type with one
fancy index and view them through a packed structured dtype built from the FMT format
string. That avoids building one Python object per message (``recv_match``), which
dominates the reading time of a plain pymavlink loop (see ``benchmarks/bench_readers.py``).
The mapping of these records to a :class:`~flightdata.Flight` is in :mod:`._dataflash`.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .._errors import FlightDataError

__all__ = ["DATAFLASH_MAGIC", "DataFlashLog"]

#: First two bytes of every DataFlash message.
DATAFLASH_MAGIC = b"\xa3\x95"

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
