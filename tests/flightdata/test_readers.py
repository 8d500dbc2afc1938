"""read_log: format sniffing, the DataFlash/ULog/tabular readers, bad input, real logs."""

from __future__ import annotations

import csv
import struct
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flightdata import FDIWarning, Flight, FlightDataError, read_log, write_csv, write_parquet
from flightdata.logs._readers import PRESETS, sniff_format

# ------------------------------------------------------------- a tiny DataFlash encoder
_FMT_TYPE = 0x80


def _fmt(tid: int, name: str, fmt: str, cols: str) -> bytes:
    letters = {"n": "4s", "N": "16s", "Z": "64s"}
    size = 3 + struct.calcsize("<" + "".join(letters.get(c, c) for c in fmt))
    body = struct.pack("<BB4s16s64s", tid, size, name.encode(), fmt.encode(), cols.encode())
    return b"\xa3\x95\x80" + body


def dataflash(rate, rcou, params, imu=()):
    """A DataFlash log with FMT, PARM, RATE (R,P,Y), RCOU (C1..C5) and IMU (I, GyrX..Z)."""
    out = bytearray(_fmt(_FMT_TYPE, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    out += _fmt(64, "PARM", "QNf", "TimeUS,Name,Value")
    out += _fmt(103, "RATE", "Qfff", "TimeUS,R,P,Y")
    out += _fmt(94, "RCOU", "QHHHHH", "TimeUS,C1,C2,C3,C4,C5")
    out += _fmt(162, "IMU", "QBfff", "TimeUS,I,GyrX,GyrY,GyrZ")
    for n, v in params.items():
        out += b"\xa3\x95\x40" + struct.pack("<Q16sf", 0, n.encode(), v)
    msgs = [(t, b"\xa3\x95\x67" + struct.pack("<Qfff", t, *v)) for t, v in rate]
    msgs += [(t, b"\xa3\x95\x5e" + struct.pack("<QHHHHH", t, *v)) for t, v in rcou]
    msgs += [(t, b"\xa3\x95\xa2" + struct.pack("<QBfff", t, i, *v)) for t, i, v in imu]
    for _, m in sorted(msgs, key=lambda x: x[0]):
        out += m
    return bytes(out)


_SERVOS = {f"SERVO{i}_FUNCTION": 32.0 + i for i in range(1, 5)} | {"SERVO5_FUNCTION": 0.0}


@pytest.fixture(scope="module")
def df_file(tmp_path_factory):
    """50 RATE at 10 Hz, RCOU 0.5 ms later except at k = 7, 3 IMU instances at 25 Hz."""
    rate = [(1_000_000 + k * 100_000, (k, 2.0 * k, -k)) for k in range(50)]
    rcou = [
        (1_000_500 + k * 100_000, (1000 + k, 1500, 1600, 1700, 0)) for k in range(50) if k != 7
    ]
    imu = [
        (1_000_000 + k * 40_000, i, (0.01 * k + i, 0.0, 0.0))
        for k in range(120)
        for i in (0, 1, 2)
    ]
    params = {**_SERVOS, "RC3_MIN": 1021.0, "RC3_MAX": 1990.0, "MOT_THST_HOVER": 0.37}
    p = tmp_path_factory.mktemp("df") / "synthetic.bin"
    p.write_bytes(dataflash(rate, rcou, params, imu))
    return p


def test_dataflash_pairs_nearest_rcou_and_drops_unpaired(df_file):
    f = read_log(df_file, label="healthy")
    k = np.array([i for i in range(50) if i != 7])
    np.testing.assert_array_equal(f.t, (1_000_000 + k * 100_000) * 1e-6)
    np.testing.assert_array_equal(f.y, np.column_stack([k, 2.0 * k, -k]))
    np.testing.assert_array_equal(f.u[:, 0], 1000 + k)
    assert f.u_names == ["RCOU.C1", "RCOU.C2", "RCOU.C3", "RCOU.C4"]
    assert f.meta["dropped_unpaired"] == 1 and f.label == "healthy"
    assert f.meta["pair_max_offset_s"] == pytest.approx(0.0005, abs=1e-9)
    assert f.meta["rc_range"] == [1021.0, 1990.0] and f.meta["airborne_threshold"] == 1400.0
    assert f.meta["motor_channels"] == f.u_names and f.meta["name"] == "synthetic"
    assert f.meta["params"]["MOT_THST_HOVER"] == pytest.approx(0.37, rel=1e-6)


def test_dataflash_imu_interpolates_rcou(df_file):
    f = read_log(df_file, y="imu")
    assert f.y_names == ["IMU.GyrX", "IMU.GyrY", "IMU.GyrZ"]
    # instance 0 only: GyrX = 0.01 k (float32)
    tu = np.array([1_000_500 + k * 100_000 for k in range(50) if k != 7]) * 1e-6
    cu = np.array([1000 + k for k in range(50) if k != 7], dtype=float)
    inside = (f.t >= tu[0]) & (f.t <= tu[-1])
    assert inside.all()
    np.testing.assert_allclose(f.u[:, 0], np.interp(f.t, tu, cu), rtol=0, atol=1e-9)
    k = np.round((f.t - 1.0) / 0.04).astype(int)
    np.testing.assert_allclose(f.y[:, 0], np.float32(0.01) * k, rtol=1e-6, atol=1e-7)


def test_dataflash_instance_syntax_and_preset(df_file):
    f = read_log(df_file, y=["IMU[2].GyrX"], u=["RCOU.C2"])
    assert f.y.min() >= 2.0  # instance 2 has GyrX = 0.01 k + 2
    assert "motor_channels" in f.meta  # C2 is a motor
    g = read_log(df_file, preset="ardupilot-imu")
    assert g.y_names[0] == "IMU.GyrX"


def test_dataflash_unknown_channel_lists_fields(df_file):
    with pytest.raises(FlightDataError, match=r"'RATE.Q'.*fields \['P', 'R', 'TimeUS', 'Y'\]"):
        read_log(df_file, y=["RATE.Q"])
    with pytest.raises(FlightDataError, match=r"messages are \['FMT', 'IMU', 'PARM', 'RATE'"):
        read_log(df_file, u=["XXX.C1"])
    with pytest.raises(FlightDataError, match="no instance I = 5"):
        read_log(df_file, y=["IMU[5].GyrX"])


def test_dataflash_cut_in_half_reads_shorter_and_says_where(df_file, tmp_path):
    raw = df_file.read_bytes()
    full = read_log(df_file)
    p = tmp_path / "half.bin"
    cut = len(raw) // 2 + 5
    p.write_bytes(raw[:cut])
    f = read_log(p)
    # DataFlash has no end marker or checksum: the reader keeps the complete messages and
    # reports the offset of the message the end of the file cut.
    assert 0 < f.meta["truncated_at_byte"] < cut
    assert f.n_samples < full.n_samples
    np.testing.assert_array_equal(f.y, full.y[: f.n_samples])


def test_dataflash_corrupt_bytes_warn_with_offset_and_stay_quiet(df_file, tmp_path, capfd):
    raw = bytearray(df_file.read_bytes())
    full = read_log(df_file)
    at = raw.find(b"\xa3\x95\x67", len(raw) // 2)  # a RATE message in the middle
    raw[at : at + 40] = b"\x00" * 40
    p = tmp_path / "corrupt.bin"
    p.write_bytes(bytes(raw))
    with pytest.warns(FDIWarning, match=r"corrupt byte\(s\).*first at byte \d+"):
        f = read_log(p)
    assert f.meta["corrupt_at_byte"] == at and f.meta["corrupt_bytes"] >= 40
    # that RATE sample is lost, and at most one more whose RCOU partner was overwritten
    assert 1 <= full.n_samples - f.n_samples <= 2
    out, err = capfd.readouterr()
    assert "bad header" not in out + err  # pymavlink's C indexer output is kept off


def test_dataflash_cut_before_any_sample_raises(df_file, tmp_path):
    p = tmp_path / "head.bin"
    p.write_bytes(df_file.read_bytes()[:700])  # FMT and PARM only
    with pytest.raises(FlightDataError, match="no complete RATE message"):
        read_log(p)


@pytest.mark.parametrize("magic", [b"\xa3\x95", b"ULog\x01\x12\x35\x01", b"\xbc\x02\x00"])
def test_magic_then_random_bytes_raise_flightdataerror(magic, tmp_path):
    rng = np.random.default_rng(7)
    p = tmp_path / "junk.bin"
    p.write_bytes(magic + rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FlightDataError, match="junk.bin"):
            read_log(p)


def test_empty_and_random_and_missing_files(tmp_path):
    p = tmp_path / "empty.bin"
    p.write_bytes(b"")
    with pytest.raises(FlightDataError, match=r"empty \(0 bytes\)"):
        read_log(p)
    q = tmp_path / "random.bin"
    q.write_bytes(bytes([0x00, 0x01, 0xFE, 0x7F]) + np.random.default_rng(1).bytes(500))
    with pytest.raises(FlightDataError, match="no known format: its first bytes are 00 01 fe 7f"):
        read_log(q)
    with pytest.raises(FlightDataError, match="does not exist"):
        read_log(tmp_path / "nope.bin")


def test_sniff_ignores_suffix(df_file, tmp_path):
    p = tmp_path / "looks_like.csv"
    p.write_bytes(df_file.read_bytes())
    assert sniff_format(p) == "dataflash"


def test_preset_and_option_errors(df_file):
    with pytest.raises(FlightDataError, match=r"one of \['ardupilot', 'ardupilot-imu'"):
        read_log(df_file, preset="nope")
    with pytest.raises(
        FlightDataError, match=r"for crazyflie logs.*\['ardupilot', 'ardupilot-imu'\]"
    ):
        read_log(df_file, preset="crazyflie")
    with pytest.raises(FlightDataError, match=r"option\(s\) \['strict'\].*\['pairing'\]"):
        read_log(df_file, strict=False)
    assert sorted(PRESETS) == sorted(set(PRESETS))


# ------------------------------------------------------------- tabular
def _flight(seed=0, n=300):
    rng = np.random.default_rng(seed)
    t = 3.0 + np.cumsum(rng.uniform(0.009, 0.011, n))
    return Flight(
        t,
        rng.normal(size=(n, 3)),
        rng.uniform(1000, 2000, size=(n, 4)),
        y_names=["p", "q", "r"],
        u_names=["m1", "m2", "m3", "m4"],
        y_units=["rad/s"] * 3,
        u_units=["us"] * 4,
        label="rotor1_tip",
        meta={
            "airframe": "hexa680",
            "fault_onset_s": 4.5,
            "motor_channels": ["m1", "m2"],
            "airborne_trim_s": [1.0, 2.0],
            "nested": {"a": [1, 2.5, None]},
        },
    )


def _same(a: Flight, b: Flight):
    for k in ("t", "y", "u"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert (a.y_names, a.u_names, a.y_units, a.u_units) == (
        b.y_names,
        b.u_names,
        b.y_units,
        b.u_units,
    )
    assert a.label == b.label and a.meta == b.meta and a.fs == b.fs


@pytest.mark.parametrize("writer", [write_parquet, write_csv])
def test_round_trip_is_exact(writer, tmp_path):
    f = _flight()
    p = writer(f, tmp_path / "sub" / "flight.dat")
    assert sniff_format(p) == ("parquet" if writer is write_parquet else "csv")
    _same(f, read_log(p))
    assert read_log(p, label="healthy").label == "healthy"
    assert [x.name for x in p.parent.iterdir()] == ["flight.dat"]  # no temp file left


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    n=st.integers(1, 40),
    m=st.integers(1, 3),
    k=st.integers(0, 3),
    values=st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=1),
    label=st.one_of(st.none(), st.text(min_size=1, max_size=10)),
)
def test_round_trip_property(tmp_path, n, m, k, values, label):
    vals = np.resize(np.array(values, dtype=np.float64), n * (m + k))
    t = np.cumsum(np.full(n, 0.013)) + 1e3
    f = Flight(
        t,
        vals[: n * m].reshape(n, m),
        vals[n * m :].reshape(n, k) if k else None,
        y_names=[f"y,{i}" if i == 1 else f"y{i}" for i in range(m)],  # a comma in a name
        label=label,
        meta={"x": [1, "a"], "\u00e9": None},
        fs=None if n > 1 else 50.0,
    )
    for writer, name in ((write_parquet, "f.parquet"), (write_csv, "f.csv")):
        _same(f, read_log(writer(f, tmp_path / name)))


def test_atomic_write_leaves_old_file_on_failure(tmp_path, monkeypatch):
    f = _flight()
    p = write_parquet(f, tmp_path / "f.parquet")
    before = p.read_bytes()
    import pyarrow.parquet as pq

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", boom)
    with pytest.raises(OSError, match="disk full"):
        write_parquet(_flight(seed=1), p)
    assert p.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_foreign_csv_with_column_mapping_and_time_unit(tmp_path):
    p = tmp_path / "log.txt"
    df = pd.DataFrame(
        {
            "time_ms": [0.0, 10.0, 20.0, 30.0],
            "gx": [1.0, 2, 3, 4],
            "gy": [0.5, 0.5, 0.5, 0.5],
            "pwm1": [1100.0, 1200, 1300, 1400],
        }
    )
    df.to_csv(p, index=False)
    f = read_log(
        p,
        y={"gx": "p", "gy": "q"},
        u=["pwm1"],
        time="time_ms",
        time_unit="ms",
        y_units=["rad/s", "rad/s"],
    )
    np.testing.assert_array_equal(f.t, [0.0, 0.01, 0.02, 0.03])
    assert f.y_names == ["p", "q"] and f.u_names == ["pwm1"] and f.y_units == ["rad/s"] * 2
    np.testing.assert_array_equal(f.u[:, 0], df["pwm1"])
    with pytest.raises(
        FlightDataError, match=r"no column\(s\) \['gz'\].*\['gx', 'gy', 'pwm1', 'time_ms'\]"
    ):
        read_log(p, y=["gz"], time="time_ms")
    with pytest.raises(FlightDataError, match="output columns must be named"):
        read_log(p)


def test_csv_with_bom_and_multibyte_header_is_sniffed(tmp_path):
    p = tmp_path / "excel.csv"
    col = "x" * 58 + "\u03c9"  # BOM (3) + "t," (2) + 58 bytes: the 2-byte omega is bytes 63-64
    raw = b"\xef\xbb\xbf" + f"t,{col},pwm\n0,1,5\n1,2,5\n".encode()
    assert raw[63:65] == "\u03c9".encode()
    p.write_bytes(raw)
    assert sniff_format(p) == "csv"
    f = read_log(p, y=[col], u=["pwm"])
    np.testing.assert_array_equal(f.t, [0.0, 1.0])
    np.testing.assert_array_equal(f.y[:, 0], [1.0, 2.0])


def test_foreign_parquet_with_mapping(tmp_path):
    p = tmp_path / "x.parquet"
    pd.DataFrame({"t": [0.0, 1.0, 2.0], "a": [1.0, 2.0, 3.0]}).to_parquet(p)
    f = read_log(p, y=["a"])
    assert f.m == 1 and f.n == 0 and f.meta["format"] == "Parquet"


def test_csv_nan_and_non_monotonic_and_short_row(tmp_path):
    p = tmp_path / "nan.csv"
    p.write_text("t,a,b\n0,1,2\n1,nan,2\n2,1,2\n")
    with pytest.raises(FlightDataError, match=r"y channel 'a'.*non-finite.*at sample 1"):
        read_log(p, y=["a"], u=["b"])
    p.write_text("t,a\n0,1\n2,1\n1,1\n")
    with pytest.raises(FlightDataError, match=r"strictly increasing, but t\[2\] = 1"):
        read_log(p, y=["a"])
    p.write_text("t,a,b\n0,1,2\n1,1\n2,1,2\n")  # a row one value short: mismatched lengths
    with pytest.raises(FlightDataError, match=r"u channel 'b'.*at sample 1"):
        read_log(p, y=["a"], u=["b"])


def test_corrupt_parquet(tmp_path):
    p = write_parquet(_flight(), tmp_path / "x.parquet")
    raw = p.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(FlightDataError, match="cannot be read"):
        read_log(p)


# ------------------------------------------------------------- real developer logs
@pytest.fixture(scope="session")
def manifest(shared_data):
    with open(shared_data / "manifest.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="session")
def real_logs(shared_data, manifest):
    """Every developer log, read once with the default mapping."""
    return {row["path"]: read_log(shared_data / row["path"]) for row in manifest}


def _rows(manifest, dataset):
    return [r for r in manifest if r["dataset"] == dataset]


@pytest.mark.realdata
def test_every_log_in_the_manifest_loads(real_logs, manifest):
    assert len(real_logs) == len(manifest) == 46
    for path, f in real_logs.items():
        assert f.meta["name"] == path.rsplit("/", 1)[-1].rsplit(".", 1)[0]
        assert f.m == 3 and f.n >= 4


@pytest.mark.realdata
def test_ardupilot_logs_match_manifest(real_logs, manifest):
    for r in _rows(manifest, "ardupilot-quad-props"):
        f = real_logs[r["path"]]
        rate = float(r["y_rate_hz"])
        # manifest rates have 2 decimals; ours use the same 1 / median interval
        assert abs(f.fs - rate) <= 0.006, r["path"]
        # the manifest's span also counts IMU/ATT messages, which may lie up to one RATE
        # tick beyond the first/last paired RATE sample: allow 1.5 RATE periods
        assert abs(f.duration_s - float(r["duration_s"])) <= 1.5 / rate, r["path"]
        assert f.n_samples + f.meta["dropped_unpaired"] == int(r["n_y"]), r["path"]
        assert f.meta["dropped_unpaired"] <= 1
        assert f.meta["pair_max_offset_s"] < 0.001  # README: RCOU < 1 ms after RATE
        seg = max(f.airborne_segments(trim_s=(0, 0)), key=lambda s: s.duration_s)
        a, b = seg.meta["airborne"]
        # manifest times are rounded to 1 ms
        assert abs(a - float(r["airborne_start_s"])) <= 0.0015, r["path"]
        assert abs(b - float(r["airborne_end_s"])) <= 0.0015, r["path"]
        assert f.u_names == r["u_fields"].split(";") and f.y_names == r["y_fields"].split(";")
        assert f.y_units == [r["y_units"]] * 3 and f.u_units == [r["u_units"]] * 4
        lo, hi = f.meta["rc_range"]
        assert (lo, hi) == ((1021.0, 1990.0) if "cut25mm" in r["path"] else (999.0, 2000.0))


@pytest.mark.realdata
def test_ardupilot_imu_rate_matches_manifest(shared_data, manifest):
    r = _rows(manifest, "ardupilot-quad-props")[0]
    f = read_log(shared_data / r["path"], y="imu")
    assert abs(f.fs - float(r["imu_rate_hz"])) <= 0.006
    assert f.y_units == ["rad/s"] * 3
    assert abs(f.n_samples - int(r["n_imu"])) <= 2  # IMU samples outside the RCOU span


@pytest.mark.realdata
def test_crazyflie_logs_match_manifest(real_logs, manifest):
    for r in _rows(manifest, "crazypad"):
        f = real_logs[r["path"]]
        assert f.meta["crc_ok"] and f.meta["complete"], r["path"]
        assert f.n_samples == int(r["n_y"])
        assert abs(f.t[0] - float(r["t_first_s"])) <= 0.0015
        assert abs(f.duration_s - float(r["duration_s"])) <= 0.006  # 2 decimals
        assert abs(f.fs - float(r["y_rate_hz"])) <= 0.006
        segs = f.airborne_segments(trim_s=(0, 0))
        assert len(segs) == 2, r["path"]
        want = [
            float(r[k])
            for k in ("airborne_start_s", "airborne_end_s", "airborne2_start_s", "airborne2_end_s")
        ]
        got = [*segs[0].meta["airborne"], *segs[1].meta["airborne"]]
        np.testing.assert_allclose(got, want, rtol=0, atol=0.0015, err_msg=r["path"])


@pytest.mark.realdata
def test_px4_fixtures_match_manifest(real_logs, manifest):
    for r in _rows(manifest, "px4-fixtures"):
        f = real_logs[r["path"]]
        assert f.n_samples == int(r["n_y"])
        assert abs(f.t[0] - float(r["t_first_s"])) <= 0.0015
        assert abs(f.duration_s - float(r["duration_s"])) <= 0.006
        # the manifest gives N / duration for these jittery topics (1 decimal)
        assert abs(f.n_samples / f.duration_s - float(r["y_rate_hz"])) <= 0.1
        assert f.y_names[0].split(".")[0] == r["y_fields"]
        assert f.u_names[0].split(".")[0] == r["u_fields"] and f.n == 4
    bench = real_logs["px4/bench_quad_2016.ulg"]
    assert bench.meta["ever_airborne"] is False
    with pytest.raises(FlightDataError, match="never stays airborne"):
        bench.airborne()
    vtol = real_logs["px4/vtol_excerpt.ulg"]
    assert vtol.meta["ever_airborne"] is True and len(vtol.meta["airborne_intervals_s"]) == 1


@pytest.mark.realdata
def test_px4_user_choice_of_topics_and_instances(shared_data):
    p = shared_data / "px4/vtol_excerpt.ulg"
    f = read_log(p, y=["sensor_combined.gyro_rad[2]"], u=["actuator_outputs[1].output[0]"])
    assert f.y_units == ["rad/s"] and f.u_units == ["us"] and "motor_channels" not in f.meta
    np.testing.assert_array_equal(f.u[:, 0], 1000.0)  # instance 1 (servos) holds 1000 us
    g = read_log(p, preset="px4-sensor-gyro")
    assert g.n_samples == f.n_samples and g.y_names[0] == "sensor_combined.gyro_rad[0]"
    np.testing.assert_array_equal(g.y[:, 2], f.y[:, 0])


@pytest.mark.realdata
def test_real_unknown_channels_list_available(shared_data):
    with pytest.raises(FlightDataError, match=r"no variable 'nope'.*'controller.accelz'"):
        read_log(shared_data / "crazypad/normal/E8_log00.bin", u=["nope"])
    with pytest.raises(
        FlightDataError,
        match=r"available: \['vehicle_angular_velocity.timestamp_sample', "
        r"'vehicle_angular_velocity.xyz\[0\]'",
    ):
        read_log(shared_data / "px4/vtol_excerpt.ulg", y=["vehicle_angular_velocity.nope"])
    with pytest.raises(FlightDataError, match=r"fields \[.*'RDes'"):
        read_log(shared_data / "ardupilot-quad-props/hover/good_1.bin", y=["RATE.nope"])


@pytest.mark.realdata
def test_real_logs_cut_in_half(shared_data, tmp_path):
    raw = (shared_data / "crazypad/normal/E8_log00.bin").read_bytes()
    p = tmp_path / "cf_half.bin"
    p.write_bytes(raw[: len(raw) // 2])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FlightDataError, match=r"cf_half.bin.*byte \d+"):
            read_log(p)
    raw = (shared_data / "px4/vtol_excerpt.ulg").read_bytes()
    q = tmp_path / "px4_half.ulg"
    q.write_bytes(raw[: len(raw) // 2])
    f = read_log(q)  # ULog has no end marker: complete messages are kept, the cut reported
    assert f.meta["truncated_at_byte"] < len(raw) // 2
    q.write_bytes(raw[:24])
    with pytest.raises(FlightDataError, match="px4_half.ulg"):
        read_log(q)


@pytest.mark.realdata
def test_px4_nan_motor_inputs_warn_once_per_channel(shared_data, monkeypatch):
    """PX4's NaN for a stopped motor is read as 0 with one MotorNaNWarning per channel.

    The vtol fixture logs no actuator_motors; one is added on the gyro's own time stamps,
    so the hold maps sample i to sample i and the warned counts are the NaNs put in."""
    from types import SimpleNamespace

    from flightdata import MotorNaNWarning
    from flightdata.logs import _ulog

    real_open, put = _ulog._open, {0: 7, 2: 120}  # motor index -> leading NaN samples

    def with_motors(*args, **kw):
        log = real_open(*args, **kw)
        ts = next(d for d in log.data_list if d.name == "vehicle_angular_velocity")
        ts = ts.data["timestamp"]
        cols = {f"control[{i}]": np.full(ts.size, 0.5, np.float32) for i in range(12)}
        for i, n in put.items():
            cols[f"control[{i}]"][:n] = np.nan
        log.data_list.append(
            SimpleNamespace(name="actuator_motors", multi_id=0, data={"timestamp": ts, **cols})
        )
        return log

    monkeypatch.setattr(_ulog, "_open", with_motors)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        f = read_log(shared_data / "px4/vtol_excerpt.ulg")
    nan = [w.message for w in got if issubclass(w.category, MotorNaNWarning)]
    assert [(w.channel, w.count) for w in nan] == [
        (f"actuator_motors.control[{i}]", n) for i, n in put.items()
    ]
    assert "'actuator_motors.control[2]' has 120 NaN sample(s)" in str(nan[1])
    assert f.u_names[0] == "actuator_motors.control[0]" and not np.isnan(f.u).any()
    np.testing.assert_array_equal(f.u[:7, 0], 0.0)
    np.testing.assert_array_equal(f.u[7:, 0], np.float32(0.5))


@pytest.mark.realdata
def test_dataflash_session_utc_is_the_first_gps_fix(real_logs, manifest):
    """meta["session_utc"] against the manifest's session_utc (minutes, from pymavlink's
    GPS clock): all 20 ardupilot-quad-props logs agree to the minute."""
    rows = _rows(manifest, "ardupilot-quad-props")
    assert len(rows) == 20
    got = [real_logs[r["path"]].meta["session_utc"] for r in rows]
    assert [g[:16] + "Z" for g in got] == [r["session_utc"] for r in rows]
    assert got[0] == "2022-03-14T09:19:12Z"  # GPS week 2201, 119970600 ms, minus 18 s


def test_gps_week_and_ms_to_utc_with_the_leap_second_in_force():
    """Against hand-computed dates: week 2201 begins Sunday 2022-03-13 and week 1930 Sunday
    2017-01-01 (GPS time; n * 7 days after 1980-01-06); UTC was then still in 2016, so
    the 17 s offset applies there, and the 18 s one a day later."""
    import datetime as dt

    from flightdata.logs._gpstime import first_fix_utc, gps_to_utc

    utc = dt.timezone.utc
    assert gps_to_utc(2201, 119_970_600) == dt.datetime(2022, 3, 14, 9, 19, 12, 600000, utc)
    assert gps_to_utc(1930, 0) == dt.datetime(2016, 12, 31, 23, 59, 43, tzinfo=utc)
    assert gps_to_utc(1930, 86_400_000) == dt.datetime(2017, 1, 1, 23, 59, 42, tzinfo=utc)
    rec = np.array(
        [(1, 0, 0), (3, 0, 5), (2, 2201, 1000), (3, 2201, 119_970_600)],
        dtype=[("Status", "u1"), ("GWk", "<u2"), ("GMS", "<u4")],
    )
    assert first_fix_utc(rec) == "2022-03-14T09:19:12Z"  # the first 3D fix with a week
    assert first_fix_utc(rec[:3]) is None
