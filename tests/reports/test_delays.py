"""reports.assessment.delays and the report's delay section: an assessment of CSV logs
whose fault onset is a parameter change in the log (dataset key ``onset``), labels from
the file names, inputs normalised; the table equals detect.flight_summary computed from
the run's timeline, and the onset is truth only."""

from __future__ import annotations

import numpy as np
import pytest
from _assess_helpers import synth_flight

from detect import flight_summary
from flightdata import Flight
from reports import assess
from reports.assessment.delays import DELAY_COLUMNS, delay_table


def _pwm(f: Flight) -> Flight:
    """Inputs as PWM around 1500 us with a known range (for Flight.normalised)."""
    rng = {c: {"min": 1000.0, "max": 2000.0, "source": "test"} for c in f.u_names}
    return f.replace(u=1500.0 + 100.0 * f.u, meta={**f.meta, "input_range": rng})


@pytest.fixture(scope="module")
def sitl_like(tmp_path_factory):
    from flightdata import write_csv

    d = tmp_path_factory.mktemp("sitl")
    for i in range(3):
        write_csv(_pwm(synth_flight(i, duration_s=12.0)), d / f"good_{i}.csv")
    # two folders of m1.csv / m2.csv (two flights per class for leave-one-flight-out)
    for j, sub in enumerate(("a", "b")):
        for k, t0 in ((1, 6.0), (2, 7.5)):
            f = _pwm(synth_flight(10 + 2 * k + j, "x", duration_s=12.0, onset_s=t0))
            ev = {"time": t0, "kind": "param", "name": f"SERVO{k}_FUNCTION", "value": 1.0,
                  "previous": 32.0 + k, "text": f"SERVO{k}_FUNCTION {32 + k} -> 1"}  # fmt: skip
            meta = {k2: v for k2, v in f.meta.items() if k2 != "fault_onset_s"}
            write_csv(f.replace(meta=meta, label=None, events=[ev]), d / sub / f"m{k}.csv")
    return d


def _config(d, **over):
    ds = {
        "source": "logs",
        "split": "loo",
        "airborne": False,
        "labels": "filename",
        "onset": "parm:SERVO*_FUNCTION",
        "normalise_inputs": True,
        "logs": [
            {"glob": str(d / "good_*.csv"), "label": "healthy"},
            {"glob": str(d / "*" / "m*.csv")},
        ],
        "windows": {"length_s": 1.0},
        "model": {"na": 1, "nb": 1},
        "detectors": {"chi2": {}},
        **over,
    }
    return {"seed": 0, "datasets": {"sitl": ds}, "report": {"figures": False}}


def test_delay_table_from_the_onset_rule(sitl_like):
    res = assess(_config(sitl_like))
    (ds,) = res.datasets
    by_name = {f.name.split("/", 1)[1]: f for f in ds.flights}  # names: "<folder>/a/m1.csv"
    m1 = by_name["a/m1.csv"]
    assert sorted(by_name) == ["a/m1.csv", "a/m2.csv", "b/m1.csv", "b/m2.csv", "good_0.csv",
                               "good_1.csv", "good_2.csv"]  # fmt: skip
    assert m1.label == "rotor1" and m1.meta["fault_onset_s"] == 6.0
    assert m1.meta["input_normalisation"]["schema"] == 1 and np.all(m1.u < 1.0)
    assert ds.model.fold_models[0].fitted_on_["inputs_normalised"] is True
    table = delay_table(ds)
    assert tuple(table.columns) == DELAY_COLUMNS
    assert set(table.detector) == {r.name for r in ds.runs if r.ok}
    assert sorted(table.onset_s.unique()) == [6.0, 7.5] and len(table) == 4 * len(
        set(table.detector)
    )
    run = next(r for r in ds.runs if r.name == "chi2")
    onsets = {f.name: f.meta["fault_onset_s"] for f in ds.flights if f.label != "healthy"}
    assert len(onsets) == 4 and len(set(onsets)) == 4  # the two m1.csv keep distinct names
    ref = flight_summary(run.timeline[run.timeline.flight.isin(list(onsets))], onsets)
    got = table[table.detector == "chi2"].drop(columns="detector").reset_index(drop=True)
    assert got.equals(ref)
    # the window truth flips at the onset: healthy windows before it, rotor<k> after
    tl = run.timeline[run.timeline.flight == m1.name]
    assert (tl.truth == np.where(tl.t_end >= 6.0, "rotor1", "healthy")).all()
    assert "delay/sitl" in res.tables and "Detection delay per flight" in res.render_html()


def test_onset_rule_without_a_match_names_the_key(sitl_like):
    from flightdata import ConfigError

    with pytest.raises(ConfigError, match=r"datasets\.sitl\.onset.*no message event"):
        assess(_config(sitl_like, onset="msg:Thrust*"))


def test_monitoring_figure_marks_the_onset():
    import pandas as pd

    from reports.figures import plot_monitoring_timeline

    tl = pd.DataFrame({"t_end": [1.0, 2.0, 3.0], "decision": ["healthy", "fault", "fault"],
                       "truth": ["healthy", "x", "x"], "statistic": [1.0, 5.0, 6.0],
                       "threshold": [3.0] * 3})  # fmt: skip
    fig = plot_monitoring_timeline(tl, onset_s=1.5)
    lines = [ln for ln in fig.axes[0].lines if ln.get_label() == "fault onset"]
    assert len(lines) == 1 and list(lines[0].get_xdata()) == [1.5, 1.5]
    tl.attrs["fault_onset_s"] = 2.5  # the default: the timeline's own onset
    (line,) = [
        ln for ln in plot_monitoring_timeline(tl).axes[0].lines if ln.get_label() == "fault onset"
    ]
    assert list(line.get_xdata()) == [2.5, 2.5]
