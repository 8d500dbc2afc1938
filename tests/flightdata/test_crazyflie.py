"""Crazyflie uSD decoder: property tests against a small struct-based encoder, and the reader."""

from __future__ import annotations

import struct
import warnings
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from flightdata import CRCMismatchWarning, FDIWarning, FlightDataError
from flightdata.logs._crazyflie import CRAZYFLIE_U, CRAZYFLIE_Y, decode_usd, read_crazyflie

# ---------------------------------------------------------------- a tiny independent encoder
# struct letters the format allows, with a value strategy for each
_VALUES = {
    "f": st.floats(width=32, allow_nan=False, allow_infinity=False),
    "d": st.floats(allow_nan=False, allow_infinity=False),
    "b": st.integers(-(2**7), 2**7 - 1),
    "B": st.integers(0, 2**8 - 1),
    "h": st.integers(-(2**15), 2**15 - 1),
    "H": st.integers(0, 2**16 - 1),
    "i": st.integers(-(2**31), 2**31 - 1),
    "I": st.integers(0, 2**32 - 1),
    "q": st.integers(-(2**63), 2**63 - 1),
    "Q": st.integers(0, 2**64 - 1),
}


def encode(version, events, records, *, crc=True):
    """Build a uSD log byte by byte with ``struct`` (one record at a time).

    events: list of (id, name, [(var, letter), ...]); records: list of (id, stamp, values).
    """
    out = bytearray(b"\xbc") + struct.pack("<HH", version, len(events))
    for eid, name, variables in events:
        out += struct.pack("<H", eid) + name.encode() + b"\x00"
        out += struct.pack("<H", len(variables))
        for var, c in variables:
            out += f"{var}({c})".encode() + b"\x00"
    layout = {eid: "".join(c for _, c in variables) for eid, _, variables in events}
    stamp = "<I" if version == 1 else "<Q"
    for eid, ts, values in records:
        out += struct.pack("<H", eid) + struct.pack(stamp, ts)
        out += struct.pack("<" + layout[eid], *values)
    out += struct.pack("<I", zlib.crc32(bytes(out)) if crc else 0xDEADBEEF)
    return bytes(out)


_name = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8)


@st.composite
def usd_logs(draw):
    version = draw(st.sampled_from([1, 2]))
    n_events = draw(st.integers(1, 3))
    ids = draw(st.lists(st.integers(0, 0xFFFF), min_size=n_events, max_size=n_events, unique=True))
    events = []
    for k, eid in enumerate(ids):
        names = draw(st.lists(_name, min_size=1, max_size=5, unique=True))
        letters = [draw(st.sampled_from(sorted(_VALUES))) for _ in names]
        events.append((eid, f"ev{k}", [(f"g{k}.{n}", c) for n, c in zip(names, letters)]))
    # records: runs of one event id (so the run-wise decoder meets both long runs and switches)
    records = []
    ts = draw(st.integers(0, 1000))
    for _ in range(draw(st.integers(0, 6))):
        eid, _, variables = draw(st.sampled_from(events))
        for _ in range(draw(st.integers(1, 12))):
            ts += draw(st.integers(1, 50))
            values = [draw(_VALUES[c]) for _, c in variables]
            records.append((eid, ts, values))
    return version, events, records


def _expected(version, events, records):
    scale = 1e-3 if version == 1 else 1e-6
    exp = {}
    for eid, name, variables in events:
        rows = [r for r in records if r[0] == eid]
        cols = {"timestamp": np.array([r[1] * scale for r in rows], dtype=np.float64)}
        for j, (var, c) in enumerate(variables):
            vals = [r[2][j] for r in rows]
            if c == "f":  # float32 round trip, as struct stores it
                vals = [struct.unpack("<f", struct.pack("<f", v))[0] for v in vals]
            cols[var] = vals
        exp[name] = cols
    return exp


def _assert_same(log, exp):
    for name, cols in exp.items():
        got = log.data[name]
        np.testing.assert_array_equal(got["timestamp"], cols["timestamp"])
        for var, vals in cols.items():
            if var == "timestamp":
                continue
            assert got[var].tolist() == list(vals), (name, var)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(usd_logs())
def test_decoder_round_trips_random_logs(spec):
    version, events, records = spec
    log = decode_usd(encode(version, events, records))
    assert log.crc_ok and log.complete and log.version == version
    assert [e.id for e in log.events] == [e[0] for e in events]
    _assert_same(log, _expected(version, events, records))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(usd_logs(), st.data())
def test_cut_log_keeps_exactly_the_complete_records(spec, data):
    version, events, records = spec
    buf = encode(version, events, records)
    header = len(encode(version, events, [])) - 4
    assume(len(buf) - 1 >= header + 4)
    cut = data.draw(st.integers(header + 4, len(buf) - 1))
    short = buf[:cut]
    # records that end before the new "CRC" position (last 4 bytes of the cut file)
    sizes = {
        eid: 2 + (4 if version == 1 else 8) + struct.calcsize("<" + "".join(c for _, c in v))
        for eid, _, v in events
    }
    pos, kept = header, []
    for r in records:
        if pos + sizes[r[0]] > cut - 4:
            break
        kept.append(r)
        pos += sizes[r[0]]
    exact = pos == cut - 4
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if not exact:
            with pytest.raises(FlightDataError, match=r"byte \d+"):
                decode_usd(short, strict=True)
        log = decode_usd(short, strict=False)
    assert not log.crc_ok or cut == len(buf)
    assert log.complete == exact
    assert any(issubclass(w.category, CRCMismatchWarning) for w in caught)
    if not exact:
        assert any(w.category is FDIWarning for w in caught)
    _assert_same(log, _expected(version, events, kept))


def _cf_events(extra_event=False):
    ff = [(v, "f") for v in ("stateEstimate.z", *CRAZYFLIE_U, *CRAZYFLIE_Y)]
    ff.append(("controller.ctr_yaw", "h"))
    events = [(0xFFFF, "fixedFrequency", ff)]
    if extra_event:
        events.append((12, "activeMarkerModeChanged", [("activeMarker.mode", "B")]))
    return events


def _cf_records(n, seed=0, t0_us=9_700_000, dt_us=9_900):
    rng = np.random.default_rng(seed)
    thrust = np.where((np.arange(n) > n // 4) & (np.arange(n) < 3 * n // 4), 40000.0, 0.0)
    recs = []
    for k in range(n):
        vals = [0.5, *rng.normal(0, 100, 3).tolist(), float(thrust[k]), *rng.normal(0, 1, 3)]
        vals.append(int(rng.integers(-100, 100)))
        recs.append((0xFFFF, t0_us + k * dt_us, vals))
    return recs


def test_crc_mismatch_warns_and_keeps_records(tmp_path):
    recs = _cf_records(50)
    buf = bytearray(encode(2, _cf_events(True), recs))
    buf[-1] ^= 0xFF  # corrupt the stored CRC only
    p = tmp_path / "crc.bin"
    p.write_bytes(bytes(buf))
    with pytest.warns(CRCMismatchWarning, match="CRC-32 mismatch"):
        f = read_crazyflie(p)
    assert f.n_samples == 50 and f.meta["crc_ok"] is False
    np.testing.assert_allclose(f.t, (9_700_000 + 9_900 * np.arange(50)) * 1e-6, rtol=0, atol=0)


def test_reader_defaults_units_and_airborne(tmp_path):
    recs = _cf_records(400)
    p = tmp_path / "E8_log00.bin"
    p.write_bytes(encode(2, _cf_events(True), recs))
    f = read_crazyflie(p, label="healthy")
    assert f.y_names == list(CRAZYFLIE_Y) and f.u_names == list(CRAZYFLIE_U)
    assert f.y_units == ["rad/s"] * 3 and f.label == "healthy"
    assert f.meta["name"] == "E8_log00" and f.meta["format"] == "crazyflie"
    expected_u = np.array([r[2][1:5] for r in recs], dtype=np.float32).astype(np.float64)
    np.testing.assert_array_equal(f.u, expected_u)
    seg = f.airborne_segments(trim_s=(0, 0))
    on = np.flatnonzero(expected_u[:, 3] > 0)
    assert len(seg) == 1 and seg[0].meta["airborne"] == [f.t[on[0]], f.t[on[-1]]]
    assert abs(f.fs - 1e6 / 9_900) < 1e-6


def test_reader_short_names_and_other_variables(tmp_path):
    p = tmp_path / "x.bin"
    p.write_bytes(encode(2, _cf_events(), _cf_records(20)))
    f = read_crazyflie(p, y=["z"], u=["cmd_thrust"])
    assert f.y_names == ["stateEstimate.z"] and f.u_names == ["controller.cmd_thrust"]
    assert f.y_units == ["m"]


def test_reader_unknown_variable_lists_the_ones_that_exist(tmp_path):
    p = tmp_path / "x.bin"
    p.write_bytes(encode(2, _cf_events(), _cf_records(20)))
    with pytest.raises(FlightDataError, match=r"no variable 'nope'.*controller\.cmd_pitch"):
        read_crazyflie(p, y=["nope"])


def test_reader_rejects_variables_from_two_events(tmp_path):
    p = tmp_path / "x.bin"
    p.write_bytes(encode(2, _cf_events(True), _cf_records(20)))
    with pytest.raises(FlightDataError, match="different event types"):
        read_crazyflie(p, y=["activeMarker.mode"])


def test_unknown_event_id_mid_file_gives_offset(tmp_path):
    buf = bytearray(encode(2, _cf_events(), _cf_records(10)))
    header = len(encode(2, _cf_events(), [])) - 4
    size = 2 + 8 + 4 * (1 + len(CRAZYFLIE_U) + len(CRAZYFLIE_Y)) + 2
    at = header + 3 * size
    buf[at : at + 2] = struct.pack("<H", 7)
    with pytest.raises(FlightDataError, match=rf"unknown event id 7 at byte {at}"):
        decode_usd(bytes(buf))


def test_non_monotonic_timestamps_raise(tmp_path):
    recs = _cf_records(10)
    recs[5] = (recs[5][0], recs[3][1], recs[5][2])
    p = tmp_path / "x.bin"
    p.write_bytes(encode(2, _cf_events(), recs))
    with pytest.raises(FlightDataError, match=r"strictly increasing, but t\[5\]"):
        read_crazyflie(p)


@pytest.mark.parametrize(
    ("buf", "match"),
    [
        (b"\xbc\x02", "fewer than the 5-byte start"),
        (b"\xbc\x03\x00\x01\x00" + b"\x00" * 8, "format version 3"),
        (b"\xbc\x02\x00\x01\x00\xff\xffabc", "no terminating NUL"),
        (b"\xbc\x02\x00\x01\x00\xff\xffev\x00\x01\x00x(z)\x00" + b"\x00" * 4, "malformed"),
    ],
)
def test_malformed_headers(buf, match):
    with pytest.raises(FlightDataError, match=match):
        decode_usd(buf)
