"""monitor(): timeline columns, truth from the fault onset, sequential reset, batched
decisions equal to one-at-a-time ones, batch share and live latency, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight, true_model  # noqa: F401

from detect._chi2 import ChiSquareDetector
from detect._cusum import CUSUMDetector
from detect._monitor import TIMELINE_COLUMNS, monitor
from flightdata import DetectionError, NotFittedError


@pytest.fixture(scope="module")
def model():
    return true_model()


@pytest.fixture(scope="module")
def faulty():
    return simulate_flight(20.0, 200.0, seed=600, noise_scale=1.4, onset_s=10.0, label="rotor1")


def test_columns_truth_and_decisions(model, faulty):
    det = ChiSquareDetector(model).fit()
    tl = monitor(det, faulty, window_s=1.0, step_s=1.0)
    assert tuple(tl.columns) == TIMELINE_COLUMNS
    assert len(tl) == 20
    assert np.allclose(tl.t_start, np.arange(20.0))
    assert np.allclose(tl.t_end, np.arange(20.0) + 0.995)
    # windows ending before the 10 s onset are healthy truth
    assert list(tl.truth) == ["healthy"] * 10 + ["rotor1"] * 10
    assert (tl.seconds > 0).all()
    assert tl.attrs["fault_onset_s"] == 10.0
    ref = det.decide_batch(faulty.window_array(1.0))
    assert list(tl.decision) == [d.label for d in ref]
    assert np.allclose(tl.statistic, [d.statistic for d in ref])
    # after the onset the variance inflation is detected
    assert (tl.decision[10:] == "fault").mean() > 0.9


def test_overlapping_windows(model, faulty):
    tl = monitor(ChiSquareDetector(model).fit(), faulty, window_s=1.0, step_s=0.5)
    assert len(tl) == 39
    assert np.allclose(np.diff(tl.t_start), 0.5)


def test_sequential_detector_is_reset_at_flight_start(model, faulty):
    det = CUSUMDetector(model, 500.0).fit()
    first = monitor(det, faulty)
    second = monitor(det, faulty)  # state left over from the first run must not leak
    times = ["seconds", "latency_s"]
    assert first.drop(columns=times).equals(second.drop(columns=times))
    det.reset()
    ref = [det.decide(w) for w in faulty.windows(1.0, 1.0)]
    assert list(first.decision) == [d.label for d in ref]


def test_seconds_is_the_batch_share_and_latency_single_windows(model, faulty):
    det = CUSUMDetector(model, 500.0).fit()
    tl = monitor(det, faulty, latency_windows=5)
    measured = tl.latency_s.notna().to_numpy()
    # five windows spread over the flight, the first and the last among them
    assert np.flatnonzero(measured).tolist() == [0, 5, 10, 14, 19]
    assert (tl.latency_s[measured] > 0).all()
    assert tl.attrs["latency_s"] == np.median(tl.latency_s[measured])
    assert np.allclose(tl.seconds, tl.attrs["batch_s"] / len(tl), rtol=0, atol=0)
    # measuring every window decided alone leaves the decisions as they were
    every = monitor(det, faulty, latency_windows=None)
    assert every.latency_s.notna().all()
    assert every.decision.equals(tl.decision) and every.statistic.equals(tl.statistic)
    none = monitor(det, faulty, latency_windows=0)
    assert none.latency_s.isna().all() and np.isnan(none.attrs["latency_s"])


def test_bad_input(model, faulty):
    with pytest.raises(DetectionError, match="Detector"):
        monitor(model, faulty)
    with pytest.raises(NotFittedError):
        monitor(ChiSquareDetector(model), faulty)
    det = ChiSquareDetector(model).fit()
    with pytest.raises(DetectionError, match="shorter than one window"):
        monitor(det, faulty.slice_time(0, 0.5), window_s=1.0)
    with pytest.raises(DetectionError, match="step_s"):
        monitor(det, faulty, step_s=-1)
    for bad in (-1, 2.5, True):
        with pytest.raises(DetectionError, match="latency_windows"):
            monitor(det, faulty, latency_windows=bad)


# ---------------------------------------------------------------------------- fdi monitor
@pytest.fixture(scope="module")
def cli_files(tmp_path_factory):
    from flightdata import write_csv
    from sysid import VARX

    d = tmp_path_factory.mktemp("monitor")
    healthy = simulate_flight(20.0, 100.0, seed=610)
    VARX(2, 2).fit(healthy).save(d / "healthy.json")
    write_csv(simulate_flight(20.0, 100.0, seed=611), d / "calib.csv")
    write_csv(
        simulate_flight(20.0, 100.0, seed=612, noise_scale=1.5, onset_s=10.0, label="rotor1"),
        d / "faulty.csv",
    )
    return d


@pytest.mark.parametrize("detector", ["chi2", "chi2-mean", "sprt", "cusum", "kalman"])
def test_cli_monitor_writes_the_timeline(cli_files, detector, capsys):
    import pandas as pd

    from reports.cli.main import main

    out = cli_files / f"{detector}.csv"
    code = main(
        [
            "monitor",
            str(cli_files / "healthy.json"),
            str(cli_files / "faulty.csv"),
            "--detector",
            detector,
            "--whole",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "windows" in text and "missed faults" in text
    tl = pd.read_csv(out)
    assert tuple(tl.columns) == TIMELINE_COLUMNS
    assert len(tl) == 20
    assert list(tl.truth) == ["healthy"] * 10 + ["rotor1"] * 10
    if detector != "chi2-mean":  # a variance fault: the mean test is not built for it
        assert (tl.decision[10:] != "healthy").mean() > 0.8


def test_cli_monitor_empirical_and_errors(cli_files, capsys):
    from reports.cli.main import main

    args = ["monitor", str(cli_files / "healthy.json"), str(cli_files / "faulty.csv"), "--whole"]
    assert main([*args, "--calibrate", str(cli_files / "calib.csv"), "--step", "0.5"]) == 0
    assert "empirical from 1 healthy log" in capsys.readouterr().out
    assert main([*args, "--alpha", "1.5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "alpha" in err
    assert main([*args, "--window", "0.01"]) == 2
    assert "max_lag_" in capsys.readouterr().err


@pytest.mark.realdata
def test_cli_monitor_on_a_real_cut_propeller_log(shared_data, tmp_path, capsys):
    import pandas as pd

    from flightdata import read_log
    from reports.cli.main import main
    from sysid import VARX

    hover = shared_data / "ardupilot-quad-props" / "hover"
    healthy = read_log(hover / "good_1.bin").airborne().resample(10.0)
    VARX(2, 2).fit(healthy).save(tmp_path / "healthy.json")
    out = tmp_path / "timeline.csv"
    args = ["monitor", str(tmp_path / "healthy.json"), str(hover / "cut20mm_1.bin")]
    args += ["--window", "2", "--step", "1", "--calibrate", str(hover / "good_1.bin")]
    assert main([*args, "--label", "cut20mm", "--out", str(out)]) == 0
    assert "missed faults" in capsys.readouterr().out
    tl = pd.read_csv(out)
    assert (tl.truth == "cut20mm").all()
    assert (tl.t_end - tl.t_start).round(6).eq(1.9).all()  # 20 samples at 10 Hz
    # the healthy flight itself, with the threshold calibrated on it, alarms less often
    assert main([*args[:2], str(hover / "good_1.bin"), *args[3:], "--out", str(out)]) == 0
    assert (pd.read_csv(out).decision != "healthy").mean() < (tl.decision != "healthy").mean()


# ---------------------------------------------------------------------------- by name
def _renamed(f, y, u):
    return f.replace(y_names=y, u_names=u)


CF_Y = ["controller.r_roll", "controller.r_pitch", "controller.r_yaw"]
CF_U = [
    "controller.cmd_roll",
    "controller.cmd_pitch",
    "controller.cmd_yaw",
    "controller.cmd_thrust",
]
AP_Y = ["RATE.R", "RATE.P", "RATE.Y"]
AP_U = ["RCOU.C1", "RCOU.C2", "RCOU.C3", "RCOU.C4"]


def test_a_model_of_another_aircraft_is_refused_by_monitor_and_decide():
    """A model fitted on CrazyPAD-named channels, applied to an ArduPilot-named flight of
    the same shape: before, 'fault 68 of 68 windows'; now one line naming the channels."""
    from sysid import VARX

    crazy = [_renamed(simulate_flight(10.0, 100.0, seed=630 + k), CF_Y, CF_U) for k in range(2)]
    ardu = _renamed(simulate_flight(10.0, 100.0, seed=640), AP_Y, AP_U)
    det = ChiSquareDetector(VARX(2, 2)).fit(crazy)
    for call in (lambda: monitor(det, ardu), lambda: det.decide_batch(ardu.window_array(1.0))):
        with pytest.raises(DetectionError) as exc:
            call()
        msg = str(exc.value)
        assert "\n" not in msg
        assert "model fitted on 3 outputs y = [controller.r_roll" in msg
        assert "flight 'sim-healthy-640' has 3 outputs y = [RATE.R, RATE.P, RATE.Y]" in msg
        assert "channel_map=" in msg
    # the explicit map makes the same flight acceptable, with the decisions of the
    # flight under the model's own names
    mapping = dict(zip(AP_Y + AP_U, CF_Y + CF_U))
    mapped = monitor(det, ardu, channel_map=mapping)
    same = monitor(det, _renamed(ardu, CF_Y, CF_U))
    assert list(mapped.decision) == list(same.decision)
    np.testing.assert_allclose(mapped.statistic, same.statistic, rtol=0, atol=0)


def test_permuted_inputs_change_no_decision():
    """Issue 14 case 1: u columns and u_names permuted together changed 4 of 6 decisions."""
    from sysid import VARX

    healthy = [simulate_flight(20.0, 100.0, seed=650 + k) for k in range(2)]
    probe = simulate_flight(8.0, 100.0, seed=660, noise_scale=1.2, onset_s=4.0, label="r1")
    det = ChiSquareDetector(VARX(2, 2), threshold="empirical").fit(healthy)
    perm = probe.select(u=["u2", "u0", "u3", "u1"])
    a, b = monitor(det, probe), monitor(det, perm)
    assert list(a.decision) == list(b.decision)
    np.testing.assert_allclose(a.statistic, b.statistic, rtol=1e-12)
    # read by position (the old behaviour), the permuted inputs give other statistics
    blind = perm.replace(u_names=probe.u_names)
    assert not np.allclose(monitor(det, blind).statistic, a.statistic, rtol=0.05)


def test_other_rate_and_motor_count_are_refused():
    from sysid import VARX

    healthy = simulate_flight(20.0, 100.0, seed=670)
    det = ChiSquareDetector(VARX(2, 2)).fit([healthy])
    slow = simulate_flight(20.0, 50.0, seed=671)
    with pytest.raises(
        DetectionError, match="model fitted at 100 Hz; flight 'sim-healthy-671' is"
    ):
        monitor(det, slow)
    hexa = simulate_flight(20.0, 100.0, seed=672).replace(
        u=np.zeros((2000, 6)) + np.arange(6),
        u_names=[f"u{i}" for i in range(6)],
        u_units=[""] * 6,
    )
    with pytest.raises(DetectionError, match="another motor count"):
        monitor(det, hexa)


@pytest.mark.realdata
def test_crazypad_model_on_an_ardupilot_log_is_refused(shared_data, tmp_path, capsys):
    from flightdata import read_log
    from reports.cli.main import main
    from sysid import VARX

    normal = shared_data / "crazypad" / "normal"
    crazy = [read_log(normal / f"E8_log0{i}.bin").airborne().resample(100.0) for i in (0, 1)]
    model = VARX(2, 2).fit(crazy)
    good_2 = shared_data / "ardupilot-quad-props" / "hover" / "good_2.bin"
    ardu = read_log(good_2).airborne().resample(100.0)
    with pytest.raises(DetectionError, match=r"y = \[controller.r_roll.*'good_2' has 3 outputs"):
        monitor(ChiSquareDetector(model).fit(), ardu)
    model.save(tmp_path / "crazy.json")
    assert main(["monitor", str(tmp_path / "crazy.json"), str(good_2)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RATE.R" in err and "controller.r_roll" in err
