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
