"""detect.metrics: hand-computed rates, confusion matrix, Wilson intervals, delays."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from detect.metrics import (
    confusion_matrix,
    detection_delay,
    detection_metrics,
    evaluate,
    wilson_interval,
)
from flightdata import DetectionError

H = "healthy"
DEC = [H, "f1", H, H, "f1", "f2", H, "f2", "f1", H]
TRUTH = [H, H, H, "f1", "f1", "f1", "f2", "f2", "f2", H]


def wilson_by_hand(k, n, z=1.959963984540054):
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return 100 * (centre - half), 100 * (centre + half)


def test_rates_by_hand():
    m = detection_metrics(DEC, TRUTH)
    assert (m.n_windows, m.n_healthy, m.n_faulty) == (10, 4, 6)
    assert m.false_alarms == pytest.approx(25.0)  # 1 of 4 healthy windows
    assert m.missed_faults == pytest.approx(100 * 2 / 6)  # windows 3 and 6
    assert m.accuracy == pytest.approx(50.0)  # windows 0, 2, 4, 7, 9
    assert m.missed_by_class == pytest.approx({"f1": 100 / 3, "f2": 100 / 3})
    assert m.false_alarms_ci == pytest.approx(wilson_by_hand(1, 4))
    assert m.missed_faults_ci == pytest.approx(wilson_by_hand(2, 6))
    assert m.accuracy_ci == pytest.approx(wilson_by_hand(5, 10))


def test_confusion_matrix_by_hand():
    dec = ["f1", "f1", "f2", H, "f2", "f2", "f2", "f1"]
    truth = ["f1", "f1", "f1", "f1", "f2", "f2", "f2", "f2"]
    cm = confusion_matrix(dec, truth)
    assert list(cm.index) == ["f1", "f2"] and list(cm.columns) == ["f1", "f2"]
    # f1: 2 right, 1 as f2, 1 missed; f2: 3 right, 1 as f1
    assert cm.loc["f1", "f1"] == pytest.approx(50.0)
    assert cm.loc["f2", "f1"] == pytest.approx(25.0)
    assert cm.loc["f2", "f2"] == pytest.approx(75.0)
    assert cm.loc["f1", "f2"] == pytest.approx(25.0)
    # a column sums to 100 minus the class's missed rate
    assert cm["f1"].sum() == pytest.approx(75.0)
    assert cm["f2"].sum() == pytest.approx(100.0)


def test_generic_fault_decisions_count_as_detections():
    m = detection_metrics(["fault", "fault", H, H], ["f1", "f2", "f2", H])
    assert m.missed_faults == pytest.approx(100 / 3)
    assert m.accuracy == pytest.approx(75.0)
    assert list(m.confusion.index) == ["f1", "f2", "fault"]
    assert m.confusion.loc["fault", "f2"] == pytest.approx(50.0)


def test_wilson_matches_statsmodels_edge_cases():
    lo, hi = wilson_interval(0, 20)
    assert lo == pytest.approx(0.0, abs=1e-12)
    assert hi == pytest.approx(wilson_by_hand(0, 20)[1])
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


def test_unknown_truth_is_left_out_and_summary_is_stable():
    m = detection_metrics(DEC + ["f1"], TRUTH + [None], seconds=[0.001] * 11)
    assert m.n_windows == 10
    assert m.decision_time_s == pytest.approx(0.001)
    assert (
        m.summary()
        == detection_metrics(DEC + ["f1"], TRUTH + [None], seconds=[0.001] * 11).summary()
    )
    df = m.to_frame()
    assert df.loc[df.metric == "false_alarms_%", "value"].item() == pytest.approx(25.0)
    assert "false alarms" in m.summary()


def timeline(decisions, truth, onset):
    t0 = np.arange(len(decisions), dtype=float)
    df = pd.DataFrame(
        {
            "t_start": t0,
            "t_end": t0 + 0.995,
            "decision": decisions,
            "statistic": 0.0,
            "threshold": 1.0,
            "p_value": np.nan,
            "truth": truth,
            "seconds": 1e-4,
        }
    )
    df.attrs["fault_onset_s"] = onset
    return df


def test_detection_delay_and_evaluate():
    tl = timeline([H, "fault", H, H, "fault", "fault"], [H, H, H, "f", "f", "f"], 2.5)
    # first faulty decision ending after 2.5 s is window 4 (ends 4.995 s)
    assert detection_delay(tl) == pytest.approx(4.995 - 2.5)
    never = timeline([H] * 4, [H, H, "f", "f"], 2.0)
    assert math.isnan(detection_delay(never))
    m = evaluate([tl, never])
    assert m.n_windows == 10
    assert m.detection_delays_s[0] == pytest.approx(2.495)
    assert math.isnan(m.detection_delays_s[1])
    assert m.detection_delay_s == pytest.approx(2.495)
    assert m.false_alarms == pytest.approx(100 * 1 / 5)
    with pytest.raises(DetectionError, match="onset"):
        detection_delay(pd.DataFrame({"t_end": [], "decision": []}))


def test_bad_input():
    with pytest.raises(DetectionError, match="truth"):
        detection_metrics(["a"], ["a", "b"])
    with pytest.raises(DetectionError, match="known truth"):
        detection_metrics([H], [None])
    with pytest.raises(DetectionError, match="confidence"):
        detection_metrics([H], [H], confidence=1.5)
