"""Files that cannot be read and damaged binary logs end in a FlightDataError naming the
file (issue 15, item 2): permission denied, a folder, a missing file, a DataFlash FMT
without the fields the reader needs, a ULog whose damage sends pyulog round in circles."""

from __future__ import annotations

import gc
import os
import pathlib
import signal
import struct
import sys
import warnings
from contextlib import contextmanager

import numpy as np
import pytest

from flightdata import Flight, FlightDataError, read_log, write_csv
from flightdata.logs import _readers
from flightdata.logs._dataflash import DataFlashLog


@contextmanager
def _time_limit(seconds):
    def _alarm(signum, frame):
        raise TimeoutError(f"read_log took longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture
def csv_log(tmp_path):
    t = np.arange(10) * 0.1
    return write_csv(Flight(t, np.ones((10, 1)), y_names=["p"]), tmp_path / "f.csv")


# ----------------------------------------------------------------------------- unreadable
def test_missing_file_and_folder(tmp_path):
    with pytest.raises(FlightDataError, match=r"'.*nope\.bin' cannot be read: it does not exist"):
        read_log(tmp_path / "nope.bin")
    with pytest.raises(FlightDataError, match=r"cannot be read: it is a folder, not a file"):
        read_log(tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads files whatever their permissions")
def test_permission_denied_for_real(csv_log):
    csv_log.chmod(0)
    try:
        with pytest.raises(FlightDataError, match=r"f\.csv' cannot be read: permission denied"):
            read_log(csv_log)
    finally:
        csv_log.chmod(0o644)


def test_permission_denied_when_sniffing(csv_log, monkeypatch):
    def denied(path, mode="r", *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(_readers, "open", denied, raising=False)
    with pytest.raises(FlightDataError, match=r"f\.csv' cannot be read: permission denied; check"):
        read_log(csv_log)


@pytest.mark.parametrize("head", [b"\xa3\x95\x80", b"# fdi.flight {}\n"])
def test_permission_denied_when_reading_the_body(tmp_path, monkeypatch, head):
    """The head can be read, the whole file not (e.g. a lock taken in between)."""
    path = tmp_path / "log.bin"
    path.write_bytes(head + b"\x00" * 100)

    def denied(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(pathlib.Path, "read_bytes", denied)
    with pytest.raises(FlightDataError, match=r"log\.bin' cannot be read: permission denied"):
        read_log(path)


# ----------------------------------------------------------------------------- DataFlash
def _fmt(tid, name, fmt, cols):
    letters = {"n": "4s", "N": "16s", "Z": "64s"}
    size = 3 + struct.calcsize("<" + "".join(letters.get(c, c) for c in fmt))
    body = struct.pack("<BB4s16s64s", tid, size, name.encode(), fmt.encode(), cols.encode())
    return b"\xa3\x95\x80" + body


def _dataflash(parm_cols="TimeUS,Name,Value", rate_cols="TimeUS,R,P,Y", msg_cols=None):
    out = bytearray(_fmt(0x80, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    out += _fmt(64, "PARM", "QNf", parm_cols)
    out += _fmt(103, "RATE", "Qfff", rate_cols)
    out += _fmt(94, "RCOU", "QHHHH", "TimeUS,C1,C2,C3,C4")
    if msg_cols:
        out += _fmt(91, "MSG", "QZ", msg_cols)
        out += b"\xa3\x95\x5b" + struct.pack("<Q64s", 0, b"ArduCopter V4.1.3")
    for i in range(1, 5):
        out += b"\xa3\x95\x40" + struct.pack("<Q16sf", 0, f"SERVO{i}_FUNCTION".encode(), 32.0 + i)
    for k in range(20):
        out += b"\xa3\x95\x67" + struct.pack("<Qfff", 10**6 + k * 10**5, k, 0.0, -k)
        out += b"\xa3\x95\x5e" + struct.pack("<QHHHH", 10**6 + k * 10**5 + 500, 1500, 1500, 1500,
                                             1500)  # fmt: skip
    return bytes(out)


def test_dataflash_sound_log_reads(tmp_path):
    p = tmp_path / "ok.bin"
    p.write_bytes(_dataflash(msg_cols="TimeUS,Message"))
    f = read_log(p)
    assert f.n_samples == 20 and f.u_names == ["RCOU.C1", "RCOU.C2", "RCOU.C3", "RCOU.C4"]


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(parm_cols="TimeUS,Nbme,Value"), r"of PARM has no field\(s\) \['Name'\]"),
        (dict(parm_cols="TimeUS,Name,Vblue"), r"of PARM has no field\(s\) \['Value'\]"),
        (dict(rate_cols="TimeUT,R,P,Y"), r"of RATE has no field\(s\) \['TimeUS'\]"),
        (dict(msg_cols="TimeUS,Messbge"), r"of MSG has no field\(s\) \['Message'\]"),
    ],
)
def test_dataflash_fmt_without_a_needed_field(tmp_path, kw, match):
    """The fuzz test's DataFlash crash: `ValueError: no field of name Name` (issue 15)."""
    p = tmp_path / "fmt.bin"
    p.write_bytes(_dataflash(**kw))
    expected = rf"'.*fmt\.bin': the FMT message {match}.*the FMT is corrupt"
    with pytest.raises(FlightDataError, match=expected):
        read_log(p)


# ----------------------------------------------------------------------------- ULog
def test_ulog_that_sends_pyulog_round_in_circles(tmp_path):
    """A corrupt header (type 0, size 300) at the end of the definitions: pyulog seeks back
    300 bytes, walks forward one byte at a time and meets it again, for ever."""
    p = tmp_path / "loop.ulg"
    p.write_bytes(b"ULog\x01\x12\x35\x01" + struct.pack("<Q", 0) + bytes(1000)
                  + struct.pack("<HB", 300, 0))  # fmt: skip
    with _time_limit(20.0), pytest.raises(FlightDataError, match=r"loop\.ulg' is corrupt: pyulog"):
        read_log(p)


def test_dataflash_fmt_naming_a_field_twice(tmp_path):
    """Found by the fuzz test at 3000 mutants: `ValueError: field 'C1' occurs more than once`."""
    p = tmp_path / "twice.bin"
    data = _dataflash()
    p.write_bytes(data.replace(b"TimeUS,C1,C2,C3,C4", b"TimeUS,C1,C1,C3,C4", 1))
    with pytest.raises(FlightDataError, match=r"FMT message of RCOU gives fields \['TimeUS', "
                                              r"'C1', 'C1'.*occurs more than once"):  # fmt: skip
        read_log(p, u=["RCOU.C3"])


@pytest.mark.parametrize("second", ["controller.r_roll", "timestamp"])
def test_crazyflie_header_naming_a_variable_twice(tmp_path, second):
    """Found by the fuzz test at 3000 mutants: `ValueError: field ... occurs more than once`."""
    import zlib

    out = bytearray(b"\xbc") + struct.pack("<HHH", 2, 1, 0xFFFF) + b"fixedFrequency\x00"
    out += struct.pack("<H", 2) + b"controller.r_roll(f)\x00" + f"{second}(f)\x00".encode()
    out += struct.pack("<HQff", 0xFFFF, 10_000, 0.1, 0.2)
    p = tmp_path / "cf.bin"
    p.write_bytes(bytes(out) + struct.pack("<I", zlib.crc32(bytes(out))))
    expected = rf"cf\.bin' is corrupt: event 'fixedFrequency' .* variable\(s\) \['{second}'\]"
    with pytest.raises(FlightDataError, match=expected):
        read_log(p)


@pytest.mark.parametrize(
    ("damage", "why"),
    [
        (lambda b: b.replace(b"QNf", b"Q!f", 1), "Unsupported format char"),
        (lambda b: b"", "cannot mmap an empty file"),
    ],
)
def test_dataflash_indexer_failure_closes_the_file(tmp_path, monkeypatch, damage, why):
    """pymavlink's indexer raising in its __init__ left the file open (ResourceWarning)."""
    p = tmp_path / "damaged.bin"
    p.write_bytes(damage(_dataflash()))
    # an unclosed handle warns when collected, inside __del__: "error" makes that warning
    # an exception there, which Python hands to sys.unraisablehook
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResourceWarning)
        with pytest.raises(FlightDataError, match=rf"damaged\.bin' cannot be indexed.*{why}"):
            DataFlashLog(p)
        gc.collect()
    assert [str(u.exc_value) for u in unraisable] == []
