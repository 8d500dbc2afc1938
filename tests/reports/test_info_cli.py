"""``fdi info``: text and JSON output, errors as one line with exit code 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flightdata import Flight, read_log, write_parquet
from reports.cli.main import main


@pytest.fixture(scope="module")
def parquet_log(tmp_path_factory):
    fs = 50.0
    t = 2.0 + np.arange(0, 30, 1 / fs)
    on = (t > 7) & (t < 27)
    u = np.column_stack([np.where(on, 1500.0, 1000.0)] * 4)
    f = Flight(
        t,
        np.zeros((t.size, 3)),
        u,
        y_names=["p", "q", "r"],
        u_names=["m1", "m2", "m3", "m4"],
        y_units=["rad/s"] * 3,
        u_units=["us"] * 4,
        meta={"airborne_threshold": 1400.0, "format": "simulated", "source": "sim"},
    )
    return write_parquet(f, tmp_path_factory.mktemp("info") / "sim.parquet")


def test_info_json(parquet_log, capsys):
    assert main(["info", str(parquet_log), "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)
    f = read_log(parquet_log)
    assert d["samples"] == f.n_samples and d["duration_s"] == round(f.duration_s, 3)
    assert d["fs_hz"] == pytest.approx(50.0, abs=1e-3)
    assert [c["name"] for c in d["channels"]] == ["p", "q", "r", "m1", "m2", "m3", "m4"]
    assert [c["unit"] for c in d["channels"]] == ["rad/s"] * 3 + ["us"] * 4
    assert [c["role"] for c in d["channels"]] == ["y"] * 3 + ["u"] * 4
    # motors above 1400 us for 7 < t < 27 (grid step 0.02 s)
    ((a, b),) = d["airborne"]
    assert a == pytest.approx(7.02, abs=1e-6) and b == pytest.approx(26.98, abs=1e-6)
    assert d["default_y"] == ["p", "q", "r"] and d["default_u"] == ["m1", "m2", "m3", "m4"]


def test_info_text_lists_every_file(parquet_log, capsys):
    assert main(["info", str(parquet_log), str(parquet_log)]) == 0
    out = capsys.readouterr().out
    assert out.count("format     parquet") == 2
    assert "y  p   rad/s" in out and "airborne   7.020..26.980 s (20.0 s)" in out


def test_info_error_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"\x00\xff" * 10)
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fdi info: error: ") and err.count("\n") == 1
    assert "bad.bin" in err and "00 ff 00 ff" in err and "Traceback" not in err


def test_info_no_airborne_is_reported_not_raised(tmp_path, capsys):
    f = Flight(np.arange(100) * 0.1, np.zeros(100), np.zeros((100, 2)))
    p = write_parquet(f, tmp_path / "ground.parquet")
    assert main(["info", str(p), "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)
    assert d["airborne"] is None and "never stays airborne" in d["airborne_note"]


@pytest.mark.realdata
def test_info_on_real_logs(shared_data, capsys):
    paths = [
        shared_data / "crazypad/normal/E8_log00.bin",
        shared_data / "ardupilot-quad-props/hover/good_1.bin",
    ]
    assert main(["info", *map(str, paths), "--json"]) == 0
    cf, ap = json.loads(capsys.readouterr().out)
    assert cf["format"] == "crazyflie" and len(cf["airborne"]) == 2
    c0 = cf["channels"][0]
    assert (c0["name"], c0["role"], c0["unit"]) == ("controller.r_roll", "y", "rad/s")
    assert abs(c0["rate_hz"] - 101.15) <= 0.006  # manifest y_rate_hz, 2 decimals
    assert ap["format"] == "dataflash" and ap["airborne"] == [[76.449, 143.134]]
    assert ap["extra"]["firmware"].startswith("ArduCopter V4.1.3")
    assert main(["info", str(paths[1]), "--preset", "ardupilot-imu", "--json"]) == 0
    (imu,) = json.loads(capsys.readouterr().out)
    assert imu["channels"][0]["name"] == "IMU.GyrX" and imu["channels"][0]["unit"] == "rad/s"


def test_info_lists_events_and_start_end(tmp_path, capsys):
    fs = 10.0
    t = np.arange(0, 30, 1 / fs)
    u = np.column_stack([np.where((t > 2) & (t < 28), 1500.0, 1000.0)] * 4)
    events = [
        {"time": 5.0, "kind": "mode", "name": "LOITER", "text": "LOITER (reason 2)", "value": 5.0},
        {"time": 12.5, "kind": "param", "name": "SERVO2_FUNCTION",
         "text": "SERVO2_FUNCTION 34 -> 1", "value": 1.0, "previous": 34.0},
        {"time": 20.0, "kind": "message", "text": "Potential Thrust Loss (2)"},
    ]  # fmt: skip
    f = Flight(t, np.zeros((t.size, 3)), u, meta={"airborne_threshold": 1400.0}, events=events)
    p = write_parquet(f, tmp_path / "ev.parquet")
    assert main(["info", str(p), "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)
    assert [e["time"] for e in d["events"]] == [5.0, 12.5, 20.0] and d["time_range_s"] is None
    servo = {"time": 12.5, "kind": "param", "name": "SERVO2_FUNCTION",
             "text": "SERVO2_FUNCTION 34 -> 1", "value": 1.0, "previous": 34.0}  # fmt: skip
    assert d["events"][1] == servo
    assert d["events"][2]["value"] is None  # NaN as JSON null
    assert main(["info", str(p)]) == 0
    text = capsys.readouterr().out
    assert "events     3 (time s, kind, name, text)" in text
    assert "    12.500  param    SERVO2_FUNCTION  SERVO2_FUNCTION 34 -> 1" in text
    # --start/--end: the description and the events of that slice only
    assert main(["info", str(p), "--start", "10", "--end", "15", "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)
    assert d["time_range_s"] == [10.0, 15.0] and d["samples"] == f.between(10, 15).n_samples
    assert [e["name"] for e in d["events"]] == ["SERVO2_FUNCTION"]
    assert main(["info", str(p), "--start", "40"]) == 2
    assert "no samples between" in capsys.readouterr().err


@pytest.mark.realdata
def test_info_events_of_a_sitl_log(shared_data, capsys):
    from flightdata import find_onset

    log = shared_data / "ardupilot-sitl-motor/hexa-plus/m3.bin"
    assert main(["info", str(log), "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)
    servo = [e for e in d["events"] if e["name"] == "SERVO3_FUNCTION"]
    assert len(servo) == 1 and (servo[0]["value"], servo[0]["previous"]) == (1.0, 35.0)
    assert servo[0]["time"] == find_onset(read_log(log), "parm:SERVO*_FUNCTION").time_s
    assert any(e["text"].startswith("SIM Hit ground") for e in d["events"])
