"""reports.cli.monitor: ``--detector`` names come from detect.registry (its statistical
detectors) and build the registry's class; the old ``chi2-mean`` spelling is an alias.
Truth from the command line (``--onset``, ``--label auto``), ``--start/--end``, several logs
with unique names, the per-flight summary (checked against counts from the written
timeline), short calibration, normalised-input models, and hexa-plus/m3.bin end to end.
(The other end-to-end runs of ``fdi monitor`` are in tests/detect/test_monitor.py.)"""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from _assess_helpers import synth_flight

from detect import registry
from flightdata import ConfigError
from reports.cli import monitor
from sysid import VARX


def test_choices_are_the_registry_statistical_names_and_the_alias():
    statistical = {n for n, e in registry.DETECTORS.items() if e.kind == "statistical"}
    assert set(monitor.choices()) == statistical | {"chi2-mean"}
    assert monitor.choices() == sorted(monitor.choices())


def _args(**over) -> argparse.Namespace:
    base = dict(alpha=0.01, beta=0.02, k=3.0, arl0=500.0, window=2.0, step=1.0)
    return argparse.Namespace(**{**base, **over})


@pytest.mark.parametrize("name", ["chi2", "chi2-mean", "chi2_mean", "sprt", "cusum", "kalman"])
def test_built_detector_is_the_registry_class_with_the_options(name):
    model = VARX(1, 1).fit(synth_flight(0))
    det = monitor.build_detector(name, model, _args(), empirical=True)
    entry = registry.get(monitor.ALIASES.get(name, name))
    assert type(det) is entry.cls
    params = det.get_params()
    assert params["model"] is model
    assert params["threshold"] == "empirical"
    assert (params["window_s"], params["step_s"]) == (2.0, 1.0)
    for option, value in (("alpha", 0.01), ("beta", 0.02), ("k", 3.0), ("arl0", 500.0)):
        if option in params:
            assert params[option] == value
    if name in ("chi2-mean", "chi2_mean"):
        assert params["mode"] == "mean"
    elif name == "chi2":
        assert params["mode"] == "nis"


def test_a_learned_detector_is_refused():
    with pytest.raises(ConfigError, match="--detector must be one of"):
        monitor.build_detector("tsnn", None, _args(), empirical=False)


# ------------------------------------------------------------- truth, onset, time range
_SERVO1 = {
    "time": 12.0,
    "kind": "param",
    "name": "SERVO1_FUNCTION",
    "text": "SERVO1_FUNCTION 33 -> 1",
    "value": 1.0,
    "previous": 33.0,
}


@pytest.fixture(scope="module")
def onset_files(tmp_path_factory):
    """A healthy model, and m1.csv: motor 1 loses 60 % of its gain from 12 s, which the log
    records only as a SERVO1_FUNCTION change (the file carries no fault_onset_s)."""
    from flightdata import write_csv

    d = tmp_path_factory.mktemp("onset")
    VARX(1, 1).fit([synth_flight(s, duration_s=30.0) for s in (1, 2)]).save(d / "healthy.json")
    f = synth_flight(3, "rotor1", duration_s=30.0, onset_s=12.0)
    meta = {k: v for k, v in f.meta.items() if k != "fault_onset_s"}
    write_csv(f.replace(meta=meta, label=None, events=[_SERVO1]), d / "m1.csv")
    write_csv(synth_flight(4, duration_s=10.0), d / "short.csv")
    for sub in ("a", "b"):
        (d / sub).mkdir()
        write_csv(f.replace(meta=meta, label=None, events=[_SERVO1]), d / sub / "m1.csv")
    return d


def _run(capsys, *args):
    from reports.cli.main import main

    code = main(["monitor", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out, out.err


def _by_hand(tl, onset):
    """Alarms before the onset and the delay, from the written timeline alone."""
    alarm = tl.decision != "healthy"
    after = tl[alarm & (tl.t_end >= onset)]
    return int((alarm & (tl.t_end < onset)).sum()), float(after.t_end.iloc[0] - onset)


def test_onset_rule_sets_truth_and_the_per_flight_csv(onset_files, capsys):
    import pandas as pd

    from detect import FLIGHT_SUMMARY_COLUMNS

    d = onset_files
    out = d / "tl.csv"
    code, text, _ = _run(
        capsys, d / "healthy.json", d / "m1.csv", "--whole", "--onset", "parm:SERVO*_FUNCTION",
        "--label", "auto", "--out", out,
    )  # fmt: skip
    assert code == 0
    assert (
        "onset       12.000 s (parm:SERVO*_FUNCTION: SERVO1_FUNCTION 33 -> 1), truth rotor1"
        in text
    )
    tl = pd.read_csv(out)
    assert (tl.truth == (tl.t_end >= 12.0).map({True: "rotor1", False: "healthy"})).all()
    before, delay = _by_hand(tl, 12.0)
    assert f"delay       {delay:.3f} s" in text and f"{before} alarm(s) before the onset" in text
    side = pd.read_csv(d / "tl_flights.csv")
    assert tuple(side.columns) == FLIGHT_SUMMARY_COLUMNS and len(side) == 1
    row = side.iloc[0]
    assert row.flight == "m1" and row.onset_s == 12.0 and row.alarms_before_onset == before
    assert row.delay_s == pytest.approx(delay, abs=1e-12) and not row.missed
    assert row.alarms == int((tl.decision != "healthy").sum()) and row.windows == len(tl)
    # the same truth from seconds and the file name
    code, text2, _ = _run(
        capsys, d / "healthy.json", d / "m1.csv", "--whole", "--onset", "12",
        "--label-from-filename", "--out", d / "tl2.csv",
    )  # fmt: skip
    assert code == 0 and "onset       12.000 s, truth rotor1" in text2
    timing = ["seconds", "latency_s"]
    pd.testing.assert_frame_equal(
        pd.read_csv(d / "tl2.csv").drop(columns=timing), tl.drop(columns=timing)
    )


def test_truth_errors_are_one_line_exit_2(onset_files, capsys):
    d = onset_files
    base = [d / "healthy.json", d / "m1.csv", "--whole"]
    code, _, err = _run(capsys, *base, "--onset", "msg:Thrust*")
    assert code == 2 and err.count("\n") == 1 and "no message event" in err
    code, _, err = _run(capsys, *base, "--onset", "parm:SERVO*_FUNCTION", "--label-from-filename",
                        "--label", "healthy")  # fmt: skip
    assert code == 2 and err.count("\n") == 1 and "disagree" in err
    code, _, err = _run(capsys, d / "healthy.json", d / "short.csv", "--whole", "--label", "auto")
    assert code == 2 and err.count("\n") == 1 and "names no motor" in err


def test_start_end_replace_the_airborne_trimming(onset_files, capsys):
    import pandas as pd

    from flightdata import read_log

    d = onset_files
    code, _, _ = _run(capsys, d / "healthy.json", d / "m1.csv", "--start", "4.5", "--end", "20",
                      "--out", d / "range.csv")  # fmt: skip
    assert code == 0
    tl = pd.read_csv(d / "range.csv")
    part = read_log(d / "m1.csv").between(4.5, 20.0)
    assert tl.t_start.iloc[0] == part.t[0] and tl.t_end.max() <= 20.0
    assert len(tl) == len(part.window_array(1.0, 1.0))
    code, _, err = _run(capsys, d / "healthy.json", d / "m1.csv", "--start", "20", "--end", "4")
    assert code == 2 and err.count("\n") == 1 and "after the end" in err


def test_several_logs_keep_unique_names(onset_files, capsys):
    import pandas as pd

    d = onset_files
    code, text, _ = _run(
        capsys, d / "healthy.json", d / "a" / "m1.csv", d / "b" / "m1.csv", "--whole",
        "--onset", "parm:SERVO*_FUNCTION", "--out", d / "two.csv",
    )  # fmt: skip
    assert code == 0 and "per flight:" in text
    tl, side = pd.read_csv(d / "two.csv"), pd.read_csv(d / "two_flights.csv")
    assert list(side.flight) == ["a/m1.csv", "b/m1.csv"] and list(tl.columns)[0] == "flight"
    for name, g in tl.groupby("flight"):
        before, delay = _by_hand(g, 12.0)
        row = side[side.flight == name].iloc[0]
        assert row.alarms_before_onset == before and row.delay_s == pytest.approx(delay)


def test_calibration_too_short_for_alpha_is_one_line(onset_files, capsys):
    d = onset_files
    # 10 s of healthy flight give 10 windows of 1 s; alpha = 0.01 needs ceil(1/alpha) - 1 = 99
    code, _, err = _run(capsys, d / "healthy.json", d / "m1.csv", "--whole", "--alpha", "0.01",
                        "--calibrate", d / "short.csv")  # fmt: skip
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "needs at least 99 healthy calibration windows, got 10" in err
    # and the seconds: 99 windows of 1 s every 1 s span (99 - 1) * 1 + 1 = 99 s
    assert "(99 s of healthy flight in 1 s windows every 1 s; the flights gave about 10 s)" in err


@pytest.mark.realdata
def test_sitl_hexa_m3_onset_delay_and_pre_onset_alarms(shared_data, tmp_path, capsys):
    """Issue 16's "done when": fdi monitor on hexa-plus/m3.bin with an onset rule. The model
    is identified on the same log's airborne part before the failure (about 10 s)."""
    import re

    import pandas as pd

    from flightdata import find_onset, read_log
    from reports.cli.main import main

    log = shared_data / "ardupilot-sitl-motor" / "hexa-plus" / "m3.bin"
    flight = read_log(log)
    onset = find_onset(flight, "parm:SERVO*_FUNCTION")
    assert onset.rotors == (3,)
    lift = flight.airborne().t[0]
    model = tmp_path / "pre.json"
    args = ["identify", str(log), "--start", f"{lift}", "--end", f"{onset.time_s - 0.05}"]
    assert main([*args, "--order", "1,1,0", "--out", str(model)]) == 0
    capsys.readouterr()
    out = tmp_path / "m3.csv"
    code = main(["monitor", str(model), str(log), "--onset", "parm:SERVO*_FUNCTION",
                 "--label", "auto", "--out", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0
    printed = re.search(
        r"onset +([0-9.]+) s \(parm:SERVO\*_FUNCTION: SERVO3_FUNCTION 35 -> 1\)", text
    )
    assert printed and float(printed.group(1)) == round(onset.time_s, 3) and "truth rotor3" in text
    tl = pd.read_csv(out)
    before, delay = _by_hand(tl, onset.time_s)
    assert re.search(rf"delay +{delay:.3f} s \(first alarm after the onset at", text)
    assert f"; {before} alarm(s) before the onset" in text
    row = pd.read_csv(tmp_path / "m3_flights.csv").iloc[0]
    assert row.onset_s == pytest.approx(onset.time_s, abs=1e-9) and not row.missed
    assert row.delay_s == pytest.approx(delay, abs=1e-9) and row.alarms_before_onset == before
    # the airborne part (touch-down test) keeps the fault: windows after the onset exist
    assert (tl.truth == "rotor3").sum() >= 5 and (tl.truth == "healthy").sum() >= 5


def test_a_model_fitted_on_normalised_inputs_refuses_raw_pwm(tmp_path, capsys):
    from flightdata import write_csv
    from reports.cli.main import main

    def pwm(seed):
        f = synth_flight(seed, duration_s=20.0)
        rng = {c: {"min": 1000.0, "max": 2000.0, "source": "test"} for c in f.u_names}
        return f.replace(u=1500.0 + 100.0 * f.u, meta={**f.meta, "input_range": rng})

    for s in (1, 2):
        write_csv(pwm(s), tmp_path / f"good_{s}.csv")
    model = tmp_path / "norm.json"
    args = ["identify", str(tmp_path / "good_1.csv"), "--whole", "--order", "1,1,0"]
    assert main([*args, "--normalise", "--out", str(model)]) == 0
    fitted = VARX.load(model)
    assert fitted.fitted_on_["inputs_normalised"] is True  # the file records it
    # fitted on (u - 1000) / 1000: the same coefficients as a fit on the mapped inputs
    ref = VARX(1, 1).fit(pwm(1).replace(u=(pwm(1).u - 1000.0) / 1000.0))
    np.testing.assert_allclose(fitted.B_, ref.B_, rtol=1e-9)
    capsys.readouterr()
    for cmd in (["monitor", str(model)], ["validate", str(model)]):
        assert main([*cmd, str(tmp_path / "good_2.csv"), "--whole"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert "model fitted on normalised inputs" in err and "has raw inputs" in err
    assert (
        main(["monitor", str(model), str(tmp_path / "good_2.csv"), "--whole", "--normalise"]) == 0
    )
