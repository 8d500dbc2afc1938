"""Flight.events: read from DataFlash and ULog logs, kept through slicing and files."""

from __future__ import annotations

import struct

import numpy as np
import pandas as pd
import pytest

from flightdata import (
    Flight,
    FlightDataError,
    label_from_filename,
    read_log,
    rotors_from_filename,
    unique_names,
    write_csv,
    write_parquet,
)
from flightdata._events import EVENT_COLUMNS, as_events

# ------------------------------------------------------------- a tiny DataFlash encoder
_LETTERS = {"n": "4s", "N": "16s", "Z": "64s", "M": "B"}
_TYPES = {
    "PARM": (64, "QNf", "TimeUS,Name,Value"),
    "RATE": (103, "Qfff", "TimeUS,R,P,Y"),
    "RCOU": (94, "QHHHH", "TimeUS,C1,C2,C3,C4"),
    "MSG": (91, "QZ", "TimeUS,Message"),
    "EV": (92, "QB", "TimeUS,Id"),
    "ERR": (93, "QBB", "TimeUS,Subsys,ECode"),
    "MODE": (95, "QMBB", "TimeUS,Mode,ModeNum,Rsn"),
}


def _struct(fmt: str) -> str:
    return "<" + "".join(_LETTERS.get(c, c) for c in fmt)


def _fmt_msg(tid: int, name: str, fmt: str, cols: str) -> bytes:
    size = 3 + struct.calcsize(_struct(fmt))
    body = struct.pack("<BB4s16s64s", tid, size, name.encode(), fmt.encode(), cols.encode())
    return b"\xa3\x95\x80" + body


def encode(messages: list[tuple[str, tuple]]) -> bytes:
    """A DataFlash log of FMT records then ``(type, fields)`` messages in the order given."""
    out = bytearray(_fmt_msg(0x80, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    for name, (tid, fmt, cols) in _TYPES.items():
        out += _fmt_msg(tid, name, fmt, cols)
    for name, fields in messages:
        tid, fmt, _ = _TYPES[name]
        vals = [v.encode() if isinstance(v, str) else v for v in fields]
        out += bytes([0xA3, 0x95, tid]) + struct.pack(_struct(fmt), *vals)
    return bytes(out)


def sitl_like(onset_us: int = 3_000_000) -> bytes:
    """Parameter dump at t = 0, 10 Hz RATE/RCOU for 6 s, motor 3 failed by a PARM change."""
    msgs: list[tuple[str, tuple]] = [
        ("PARM", (0, f"SERVO{i}_FUNCTION", 32.0 + i)) for i in range(1, 5)
    ]
    msgs += [("PARM", (0, "MOT_PWM_MIN", 1000.0)), ("PARM", (0, "MOT_PWM_MAX", 2000.0))]
    msgs += [("MSG", (0, "ArduCopter V4.2.0-dev (308f4e99)")), ("MODE", (500_000, 4, 4, 2))]
    timed = [
        (1_100_000, ("EV", (1_100_000, 28))),
        (onset_us, ("PARM", (onset_us, "SERVO3_FUNCTION", 1.0))),
        (onset_us + 1000, ("PARM", (onset_us + 1000, "SERVO3_FUNCTION", 1.0))),  # a repeat
        (3_500_000, ("ERR", (3_500_000, 25, 1))),
        (3_500_000, ("MSG", (3_500_000, "Potential Thrust Loss (3)"))),
        (4_000_000, ("MSG", (4_000_000, "SIM Hit ground at 5.0 m/s"))),
    ]
    for k in range(60):
        tk = 100_000 * k
        c3 = 1000 if tk > onset_us else 1600
        up = 1100 if k < 10 else 1600  # motors spin up at 1 s
        timed.append((tk, ("RATE", (tk, 0.1 * k, 0.0, 0.0))))
        timed.append((tk + 300, ("RCOU", (tk + 300, up, up, c3 if k >= 10 else up, up))))
    msgs += [m for _, m in sorted(timed, key=lambda x: x[0])]
    return encode(msgs)


@pytest.fixture(scope="module")
def sitl_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("ev") / "quad" / "m3.bin"
    p.parent.mkdir()
    p.write_bytes(sitl_like())
    return p


def test_dataflash_events_table(sitl_file):
    ev = read_log(sitl_file).events
    assert list(ev.columns) == list(EVENT_COLUMNS)
    # compared with the messages the encoder wrote, in time order; the repeated
    # SERVO3_FUNCTION = 1 record and the start-up parameter dump are not changes
    want = [
        (0.0, "message", "", "ArduCopter V4.2.0-dev (308f4e99)"),
        (0.5, "mode", "GUIDED", "GUIDED (reason 2)"),
        (1.1, "event", "NOT_LANDED", "NOT_LANDED"),
        (3.0, "param", "SERVO3_FUNCTION", "SERVO3_FUNCTION 35 -> 1"),
        (3.5, "error", "THRUST_LOSS_CHECK", "THRUST_LOSS_CHECK code 1"),
        (3.5, "message", "", "Potential Thrust Loss (3)"),
        (4.0, "message", "", "SIM Hit ground at 5.0 m/s"),
    ]
    got = list(zip(ev["time"].round(9), ev["kind"], ev["name"], ev["text"]))
    assert got == want
    parm = ev[ev["kind"] == "param"].iloc[0]
    assert (parm["value"], parm["previous"]) == (1.0, 35.0)
    assert ev.loc[ev["kind"] == "mode", "value"].tolist() == [4.0]
    assert ev.loc[ev["kind"] == "error", "value"].tolist() == [1.0]


def test_events_survive_slicing_and_keep_times(sitl_file):
    f = read_log(sitl_file)
    ev = f.events
    cut = [
        f.slice_time(2.0, 4.0),
        f.resample(5.0),
        f.select(u=["RCOU.C1"]),
        f.replace(label="x"),
        next(iter(f.windows(1.0))),
        f.resample(10.0).window_array(1.0)[2],
    ]
    for g in cut:
        pd.testing.assert_frame_equal(g.events, ev)  # the whole log's table, times unchanged
    inside = f.slice_time(2.0, 4.0).events_between()
    assert inside["time"].tolist() == [3.0, 3.5, 3.5, 4.0]
    assert f.events_between(0.4, 1.2)["name"].tolist() == ["GUIDED", "NOT_LANDED"]
    mine = f.events
    mine.loc[0, "text"] = "changed"  # a copy: the flight's table cannot be edited
    assert f.events.loc[0, "text"] == ev.loc[0, "text"] != "changed"


@pytest.mark.parametrize("writer", [write_csv, write_parquet])
def test_events_round_trip_through_files(sitl_file, tmp_path, writer):
    f = read_log(sitl_file)
    g = read_log(writer(f, tmp_path / "f.out"))
    pd.testing.assert_frame_equal(g.events, f.events)
    pd.testing.assert_frame_equal(Flight.from_pandas(f.to_pandas()).events, f.events)


def test_flights_without_events_have_an_empty_table_with_the_columns():
    f = Flight(np.arange(3.0), np.zeros((3, 1)))
    assert f.events.empty and list(f.events.columns) == list(EVENT_COLUMNS)
    assert "events" not in f.to_pandas().attrs  # files of event-less flights are unchanged


def test_event_table_validation():
    with pytest.raises(FlightDataError, match=r"unknown kind\(s\) \['crash'\]"):
        as_events([{"time": 1.0, "kind": "crash"}])
    with pytest.raises(FlightDataError, match=r"no column\(s\) \['kind'\]"):
        as_events(pd.DataFrame({"time": [1.0]}))
    with pytest.raises(FlightDataError, match="row 0 has a non-finite time"):
        as_events([{"time": float("nan"), "kind": "message"}])
    ev = as_events([{"time": 2.0, "kind": "message"}, {"time": 1.0, "kind": "param", "value": 3}])
    assert ev["time"].tolist() == [1.0, 2.0] and np.isnan(ev["previous"]).all()


@pytest.mark.realdata
def test_ulog_events_from_the_vtol_fixture(shared_data):
    ev = read_log(shared_data / "px4/vtol_excerpt.ulg").events
    # compared with pyulog's own reading of the file: the land detector leaves "landed"
    # at 22.674 s and returns at 23.822 s, commander logs both, then disarms on landing
    rows = list(zip(ev["time"].round(6), ev["kind"], ev["name"], ev["text"]))
    assert rows == [
        (22.673775, "landed", "in_air", "in_air"),
        (22.683736, "message", "info", "[commander] Takeoff detected"),
        (23.822439, "landed", "landed", "landed"),
        (23.827776, "message", "info", "[commander] Landing detected"),
        (25.829685, "message", "info", "[commander] Disarmed by landing"),
        (25.829736, "arming", "disarmed", "disarmed"),
    ]
    bench = read_log(shared_data / "px4/bench_quad_2016.ulg").events
    assert bench.loc[bench["kind"] == "param", "text"].tolist() == [
        "COM_AUTOS_PAR 1 -> 0",
        "COM_AUTOS_PAR 0 -> 1",
        "COM_AUTOS_PAR 1 -> 0",
        "COM_AUTOS_PAR 0 -> 1",
    ]
    assert (bench["kind"] == "message").sum() == 4


@pytest.mark.realdata
def test_crazyflie_logs_have_no_events(shared_data):
    f = read_log(shared_data / "crazypad/normal/E8_log00.bin")
    assert f.events.empty and list(f.events.columns) == list(EVENT_COLUMNS)


# ------------------------------------------------------------- onset and labels
def test_onset_from_the_parameter_change_labels_the_motor(sitl_file):
    f = read_log(sitl_file).resample(10.0)
    g = f.with_onset("parm:SERVO*_FUNCTION")
    assert g.meta["fault_onset_s"] == pytest.approx(3.0, abs=1e-9)
    assert g.label == "rotor3" and g.meta["fault_rotors"] == [3]
    assert g.meta["fault_onset_event"] == "SERVO3_FUNCTION 35 -> 1"
    assert f.label is None and "fault_onset_s" not in f.meta  # a copy
    w = g.window_array(1.0, 0.5)
    # truth by hand: a window is faulty once it ends at or after the onset
    want = ["rotor3" if te >= 3.0 else "healthy" for te in w.t_end]
    assert w.labels == want and "healthy" in want and "rotor3" in want
    # the rule still finds the onset on a slice that starts after it (events kept whole)
    assert g.slice_time(3.5, 5.0).with_onset("parm:SERVO*").meta["fault_onset_s"] == 3.0


def test_onset_from_seconds_and_messages_takes_the_label_from_the_file_name(sitl_file):
    f = read_log(sitl_file)
    g = f.with_onset(2.5)
    assert g.meta["fault_onset_s"] == 2.5 and g.label == "rotor3"  # from m3.bin
    assert g.meta["fault_rotors"] == [3] and g.meta["fault_onset_rule"] == "2.5"
    h = f.with_onset("msg:*hit GROUND*", label="crash")
    assert h.meta["fault_onset_s"] == pytest.approx(4.0) and h.label == "crash"
    assert f.with_onset("3.25", label=None).label is None
    assert f.with_onset("err:THRUST_LOSS*").meta["fault_onset_s"] == pytest.approx(3.5)


def test_onset_rule_errors_say_what_exists(sitl_file):
    f = read_log(sitl_file)
    with pytest.raises(FlightDataError, match=r"no param event.*'SERVO3_FUNCTION'"):
        f.with_onset("parm:MOT_*")
    with pytest.raises(FlightDataError, match=r"unknown event kind 'foo'; kinds are \['arming'"):
        f.with_onset("foo:bar")
    with pytest.raises(FlightDataError, match="seconds on the flight's clock or 'KIND:PATTERN'"):
        f.with_onset("soon")
    with pytest.raises(FlightDataError, match="not finite"):
        f.with_onset(float("inf"))


@pytest.mark.parametrize(
    ("name", "rotors", "label"),
    [
        ("m3.bin", [3], "rotor3"),
        ("sitl/quad-plus/m1m2.bin", [1, 2], "rotor1"),
        ("M12.BIN", [12], "rotor12"),
        ("good_1.bin", [], None),
        ("m3_extra.bin", [], None),
    ],
)
def test_labels_from_file_names(name, rotors, label):
    assert rotors_from_filename(name) == rotors and label_from_filename(name) == label


def test_between_absolute_and_relative(sitl_file):
    f = read_log(sitl_file)
    g = f.between(2.0, 3.0)
    assert g.t[0] == pytest.approx(2.0) and g.t[-1] == pytest.approx(3.0)
    assert g.meta["time_range_s"] == [g.t[0], g.t[-1]]
    h = f.between(1.0, 2.0, relative=True)  # seconds after t[0] = 0.0003 s (the RCOU pairing)
    np.testing.assert_array_equal(h.t, f.t[(f.t >= f.t[0] + 1.0) & (f.t <= f.t[0] + 2.0)])
    assert f.between(end_s=0.45).n_samples == 5 and f.between(5.5).n_samples == 5
    with pytest.raises(FlightDataError, match="start 3 s is after the end 2 s"):
        f.between(3, 2)
    with pytest.raises(FlightDataError, match="no samples between 100"):
        f.between(100, 200)


def test_names_stay_unique_across_folders(sitl_file, tmp_path):
    other = tmp_path / "hexa" / "m3.bin"
    other.parent.mkdir()
    other.write_bytes(sitl_file.read_bytes())
    paths = [sitl_file, other, tmp_path / "hexa" / "good_1.bin"]
    assert unique_names(paths) == ["quad/m3.bin", "hexa/m3.bin", "hexa/good_1.bin"]
    assert unique_names(paths[1:]) == ["m3", "good_1"]
    assert read_log(other).name == "m3"  # default: the file stem, as before
    assert read_log(other, name_root=tmp_path).name == "hexa/m3.bin"
    assert read_log(other, name="flight A").meta["name"] == "flight A"
    with pytest.raises(FlightDataError, match="is not inside"):
        read_log(other, name_root=sitl_file.parent)


def _servo_changes_from_bytes(raw: bytes) -> list[tuple[float, int, float, float]]:
    """(time, n, old, new) of every SERVOn_FUNCTION change, decoded with struct from the
    FMT and PARM bytes (independent of the reader's NumPy decoding and of pymavlink)."""
    fmts = {}
    for i in range(len(raw) - 89):
        if raw[i : i + 3] == b"\xa3\x95\x80":
            tid, size, name, fmt, _ = struct.unpack_from("<BB4s16s64s", raw, i + 3)
            fmts[name.rstrip(b"\x00")] = (tid, size, fmt.rstrip(b"\x00"))
            if b"PARM" in fmts:
                break
    tid, size, fmt = fmts[b"PARM"]
    assert fmt == b"QNf"
    head = b"\xa3\x95" + bytes([tid])
    last, out, i = {}, [], raw.find(head)
    while i >= 0:
        us, name, value = struct.unpack_from("<Q16sf", raw, i + 3)
        name = name.split(b"\x00", 1)[0].decode("ascii", "replace")
        if name.startswith("SERVO") and name.endswith("_FUNCTION"):
            if name in last and last[name] != value:
                out.append((us * 1e-6, int(name[5:-9]), last[name], value))
            last[name] = value
        i = raw.find(head, i + 1)
    return out


@pytest.mark.realdata
def test_every_sitl_log_gives_its_onset_and_motor(shared_data):
    root = shared_data / "ardupilot-sitl-motor"
    paths = sorted(root.glob("*/*.bin"))
    assert len(paths) == 16
    names = [read_log(p, name_root=root).name for p in paths]
    assert len(set(names)) == 16 and "hexa-plus/m3.bin" in names
    for p in paths:
        g = read_log(p).with_onset("parm:SERVO*_FUNCTION")
        changes = _servo_changes_from_bytes(p.read_bytes())
        # the onset is the first SERVOn_FUNCTION change in the file's bytes, and the
        # motors the rule names (from the parameter's old motor function 32 + k) are the
        # ones the file name states, in the order they failed
        assert g.meta["fault_onset_s"] == pytest.approx(changes[0][0], abs=1e-6), p.name
        assert g.meta["fault_rotors"] == [n for _, n, _, _ in changes] == rotors_from_filename(p)
        assert all(old == 32 + n and new == 1 for _, n, old, new in changes), p.name
        assert g.label == label_from_filename(p) == f"rotor{rotors_from_filename(p)[0]}"
