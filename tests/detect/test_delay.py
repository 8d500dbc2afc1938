"""detect.flight_summary / flight_outcome: first alarm, alarms before the onset, delay after
it and missed, per flight, against counts written out by hand and against
detect.metrics.detection_delay; monitor() carries the same in attrs["flight_summary"]."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from _detect_helpers import one_blas_thread, simulate_flight, true_model  # noqa: F401

from detect import FLIGHT_SUMMARY_COLUMNS, flight_summary, monitor
from detect._chi2 import ChiSquareDetector
from detect._delay import flight_outcome
from detect.metrics import detection_delay
from flightdata import DetectionError


def _tl(t_end, decision, **attrs):
    tl = pd.DataFrame({"t_end": t_end, "decision": decision})
    tl.attrs.update(attrs)
    return tl


def test_outcome_counts_by_hand():
    # alarms at 1, 4, 6; onset 3.5: one alarm before (1), the first at/after it ends at 4
    tl = _tl(
        [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        ["fault", "healthy", "healthy", "rotor2", "healthy", "fault"],
    )
    row = flight_summary(tl, onset_s=3.5).iloc[0]
    assert tuple(flight_summary(tl, 3.5).columns) == FLIGHT_SUMMARY_COLUMNS
    assert row.windows == 6 and row.alarms == 3 and row.first_alarm_s == 1.0
    assert row.alarms_before_onset == 1 and row.delay_s == pytest.approx(0.5) and not row.missed
    assert row.delay_s == pytest.approx(detection_delay(tl, 3.5))
    # a window ending exactly at the onset counts as after it (detection_delay's rule)
    assert flight_summary(tl, onset_s=4.0).iloc[0].delay_s == 0.0
    assert flight_summary(tl, onset_s=4.0).iloc[0].alarms_before_onset == 1


def test_missed_and_unknown_onset():
    tl = _tl([1.0, 2.0, 3.0], ["fault", "healthy", "healthy"])
    row = flight_summary(tl, onset_s=1.5).iloc[0]
    assert bool(row.missed) and math.isnan(row.delay_s) and row.alarms_before_onset == 1
    row = flight_summary(tl).iloc[0]  # no onset: counts that need it are <NA>
    assert math.isnan(row.onset_s) and pd.isna(row.missed) and pd.isna(row.alarms_before_onset)
    assert row.first_alarm_s == 1.0 and row.alarms == 1
    quiet = flight_summary(_tl([1.0, 2.0], ["healthy"] * 2), onset_s=0.5).iloc[0]
    assert (
        math.isnan(quiet.first_alarm_s) and bool(quiet.missed) and quiet.alarms_before_onset == 0
    )


def test_onset_from_attrs_and_several_flights():
    tl = _tl([1.0, 2.0, 3.0], ["healthy", "fault", "fault"], flight="a", fault_onset_s=1.5)
    assert flight_summary(tl).iloc[0].flight == "a"
    assert flight_summary(tl).iloc[0].delay_s == pytest.approx(0.5)
    both = pd.DataFrame(
        {
            "flight": ["b"] * 3 + ["a"] * 3,
            "t_end": [1.0, 2.0, 3.0] * 2,
            "decision": ["fault", "healthy", "fault", "healthy", "healthy", "healthy"],
        }
    )
    s = flight_summary(both, {"b": 2.5, "a": None})
    assert list(s.flight) == ["b", "a"]  # order of first appearance
    assert s.alarms_before_onset.iloc[0] == 1 and s.delay_s.iloc[0] == pytest.approx(0.5)
    assert pd.isna(s.missed.iloc[1]) and s.alarms.iloc[1] == 0


def test_bad_input():
    with pytest.raises(DetectionError, match="lack"):
        flight_summary(pd.DataFrame({"t_end": [1.0]}))
    with pytest.raises(DetectionError, match="one decision per window"):
        flight_outcome([1.0, 2.0], ["fault"], 1.0)


def test_monitor_attrs_hold_the_flight_summary():
    model = true_model()
    healthy = [simulate_flight(20.0, 200.0, seed=s) for s in (700, 701)]
    det = ChiSquareDetector(model, alpha=0.01).fit(healthy)
    f = simulate_flight(20.0, 200.0, seed=702, noise_scale=1.5, onset_s=10.0, label="rotor1")
    tl = monitor(det, f, window_s=1.0, step_s=1.0)
    got = tl.attrs["flight_summary"]
    table = flight_summary(tl).iloc[0]
    assert got["flight"] == f.name == table.flight and got["onset_s"] == 10.0
    alarm = tl.decision.to_numpy() != "healthy"
    t = tl.t_end.to_numpy()
    assert (
        got["alarms_before_onset"] == int(np.sum(alarm & (t < 10.0))) == table.alarms_before_onset
    )
    assert got["delay_s"] == pytest.approx(t[alarm & (t >= 10.0)][0] - 10.0)
    assert got["delay_s"] == pytest.approx(detection_delay(tl)) and got["missed"] is False
