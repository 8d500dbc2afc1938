"""``fdi monitor DET.json LOG...``: a saved detector (here a small TSNNImprovedDetector that
averages 3 windows, so sequential) in place of the healthy model. Its CLI timeline is
compared with :func:`detect.monitor` of the loaded detector on the same flights in Python,
flight by flight (the sequential state reset per flight); the options that would build a
detector are refused in one line naming the option; a statistical saved detector works the
same way. (VARX files: tests/reports/test_monitor_cli.py and tests/detect/test_monitor.py.)"""

from __future__ import annotations

import pandas as pd
import pytest
from _assess_helpers import synth_flight

from detect import TSNNImprovedDetector, load_detector, monitor
from flightdata import read_log, write_csv
from sysid import VARX

_TIMING = ["seconds", "latency_s"]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """det.json (TSNNImprovedDetector, hidden=2, max_iter=5, 2 s windows every 1 s,
    persist_windows=3) fitted on tiny synthetic flights, and two logs to monitor."""
    d = tmp_path_factory.mktemp("saved")
    healthy = [synth_flight(s, duration_s=16.0, name=f"h{s}") for s in (1, 2)]
    faulty = [synth_flight(s, "cut", duration_s=16.0, name=f"c{s}") for s in (3, 4)]
    det = TSNNImprovedDetector(
        VARX(1, 1),
        max_lag=2,
        hidden=2,
        window_s=2.0,
        step_s=1.0,
        cross_fit=False,
        n_restarts=1,
        max_iter=5,
        persist_windows=3,
    ).fit(healthy, faulty)
    assert det.sequential
    det.save(d / "det.json")
    write_csv(synth_flight(5, duration_s=14.0, name="a"), d / "a.csv")
    write_csv(synth_flight(6, "cut", duration_s=14.0, onset_s=5.0, name="b"), d / "b.csv")
    f = synth_flight(8, duration_s=14.0, name="p")
    rng = {c: {"min": -5.0, "max": 5.0, "source": "test"} for c in f.u_names}
    write_csv(f.replace(meta={**f.meta, "input_range": rng}), d / "p.csv")
    return d


def _run(capsys, *args):
    from reports.cli.main import main

    code = main(["monitor", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_decisions_equal_detect_monitor_per_flight(saved, capsys):
    d = saved
    code, text, err = _run(
        capsys, d / "det.json", d / "a.csv", d / "b.csv", "--whole", "--onset", "5",
        "--label", "cut", "--out", d / "tl.csv",
    )  # fmt: skip
    assert code == 0, err
    tl = pd.read_csv(d / "tl.csv")
    det = load_detector(d / "det.json")
    for name in ("a", "b"):
        flight = read_log(d / f"{name}.csv").with_onset(5.0, label="cut")
        ref = monitor(det, flight, window_s=2.0, step_s=1.0).drop(columns=_TIMING)
        got = tl[tl.flight == name].drop(columns=["flight", *_TIMING]).reset_index(drop=True)
        assert len(got) == len(ref) == 13  # (14 - 2) / 1 + 1 windows
        assert got.decision.tolist() == ref.decision.tolist()
        pd.testing.assert_series_equal(got.statistic, ref.statistic, check_names=False)
        assert got.truth.tolist() == ref.truth.tolist()
    assert "windows of 2 s every 1 s, TSNNImprovedDetector" in text
    assert "detector    saved TSNNImprovedDetector" in text
    assert set(tl.decision) <= {"healthy", "cut"}
    side = pd.read_csv(d / "tl_flights.csv")
    assert side.alarms.tolist() == [
        int((tl[tl.flight == n].decision != "healthy").sum()) for n in ("a", "b")
    ]


@pytest.mark.parametrize(
    "extra, flag",
    [
        (["--detector", "sprt"], "--detector"),
        (["--alpha", "0.01"], "--alpha"),
        (["--beta", "0.01"], "--beta"),
        (["--k", "3"], "--k"),
        (["--arl0", "100"], "--arl0"),
        (["--calibrate", "a.csv"], "--calibrate"),
        (["--save-detector", "x.json"], "--save-detector"),
        (["--window", "1"], "--window 1"),
        (["--step", "2"], "--step 2"),
    ],
)
def test_options_that_build_a_detector_are_refused(saved, capsys, extra, flag):
    code, _, err = _run(capsys, saved / "det.json", saved / "a.csv", "--whole", *extra)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert flag in err and "TSNNImprovedDetector" in err


def test_its_own_window_and_step_are_accepted(saved, capsys):
    args = [saved / "det.json", saved / "a.csv", "--whole", "--window", "2", "--step", "1"]
    code, text, err = _run(capsys, *args)
    assert code == 0, err
    assert "13 windows of 2 s every 1 s" in text


def test_normalise_for_a_raw_trained_detector_is_refused(saved, capsys):
    """The detector's model was fitted on raw inputs: normalised flights are refused by
    its own channel check (one line)."""
    code, _, err = _run(capsys, saved / "det.json", saved / "p.csv", "--whole", "--normalise")
    assert code == 2 and err.count("\n") == 1
    assert "raw inputs" in err


def test_a_saved_statistical_detector_decides_as_the_one_built(tmp_path, capsys):
    """--save-detector from a VARX run, then the saved file as MODEL: the same timeline."""
    VARX(1, 1).fit([synth_flight(s, duration_s=20.0) for s in (1, 2)]).save(tmp_path / "m.json")
    write_csv(synth_flight(7, "rotor1", duration_s=12.0, onset_s=4.0), tmp_path / "f.csv")
    f = tmp_path / "f.csv"
    base = ["--whole", "--onset", "4", "--label", "rotor1"]
    code, _, err = _run(
        capsys, tmp_path / "m.json", f, *base, "--detector", "cusum", "--window", "2",
        "--save-detector", tmp_path / "det.json", "--out", tmp_path / "one.csv",
    )  # fmt: skip
    assert code == 0, err
    code, text, err = _run(capsys, tmp_path / "det.json", f, *base, "--out", tmp_path / "two.csv")
    assert code == 0, err
    assert "threshold   theoretical" in text and "windows of 2 s every 1 s" in text
    one, two = (pd.read_csv(tmp_path / n).drop(columns=_TIMING) for n in ("one.csv", "two.csv"))
    pd.testing.assert_frame_equal(one, two)
