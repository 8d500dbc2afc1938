"""Saved statistical detectors: a loaded detector decides exactly as the one saved.

Compared: every decision label, statistic, threshold and p-value of the saved detector
against the loaded one, on the windows of a faulty simulated flight (sequential tests
from a reset state, overlapping windows).
"""

from __future__ import annotations

import json
import math

import pytest
from _detect_helpers import one_blas_thread  # noqa: F401

from detect import (
    ChiSquareDetector,
    CUSUMDetector,
    KalmanInnovationDetector,
    MotorBalanceDetector,
    SPRTDetector,
    WindowStatsDetector,
    load_detector,
    save_detector,
)
from flightdata import HEALTHY, DetectionError, ModelFileError, RotorFault, simulate
from flightdata._modelfile import seal
from sysid import VARX


@pytest.fixture(scope="module")
def flights():
    healthy = [simulate("hexa680", duration_s=30, fs=10, seed=s) for s in (0, 1)]
    fault = RotorFault(rotor=2, onset_s=15, thrust_loss=0.3)
    faulty = simulate("hexa680", duration_s=30, fs=10, fault=fault, seed=5)
    model = VARX(2, 2, 0).fit(healthy)
    return healthy, faulty, model


def _same(a, b):
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


DETECTORS = [
    ("chi2", lambda m: ChiSquareDetector(m, alpha=0.05, window_s=2.0, step_s=0.5)),
    ("chi2_emp", lambda m: ChiSquareDetector(m, threshold="empirical", window_s=2.0)),
    ("chi2_mean", lambda m: ChiSquareDetector(m, mode="mean", window_s=2.0)),
    ("kalman", lambda m: KalmanInnovationDetector(m, window_s=2.0)),
    ("sprt", lambda m: SPRTDetector(m, alpha=0.01, window_s=2.0, step_s=0.5)),
    ("cusum", lambda m: CUSUMDetector(m, arl0=500, window_s=2.0, step_s=0.5)),
    ("motor_balance", lambda m: MotorBalanceDetector(alpha=0.01, window_s=2.0, step_s=0.5)),
]


@pytest.mark.filterwarnings("ignore::flightdata.CalibrationWarning")
@pytest.mark.parametrize("name,make", DETECTORS, ids=[d[0] for d in DETECTORS])
def test_round_trip_decides_identically(tmp_path, flights, name, make):
    healthy, faulty, model = flights
    det = make(model).fit(healthy)
    path = det.save(tmp_path / "det.json")
    loaded = load_detector(path)
    assert type(loaded) is type(det)
    assert loaded.get_params(deep=False).keys() == det.get_params(deep=False).keys()
    w = faulty.window_array(2.0, 0.5)
    det.reset()
    loaded.reset()
    a, b = det.decide_batch(w), loaded.decide_batch(w)
    assert [d.label for d in a] == [d.label for d in b]
    assert any(d.is_fault for d in a)  # the comparison includes fault decisions
    for x, y in zip(a, b):
        assert _same(x.statistic, y.statistic)
        assert _same(x.threshold, y.threshold)
        assert _same(x.p_value, y.p_value)


def test_registry_name_and_parts(tmp_path, flights):
    healthy, _, model = flights
    det = ChiSquareDetector(model, mode="mean", window_s=2.0).fit(healthy)
    path = save_detector(det, tmp_path / "cm")
    doc = json.loads(path.read_text())
    assert path.name == "cm.json"
    assert doc["body"]["detector"] == "chi2_mean"
    assert sorted(doc["files"]) == ["arrays", "model"]
    assert (tmp_path / "cm.varx.json").is_file()
    mb = MotorBalanceDetector(window_s=2.0).fit(healthy).save(tmp_path / "mb.json")
    assert sorted(json.loads(mb.read_text())["files"]) == ["arrays"]


def test_edited_state_is_refused(tmp_path, flights):
    healthy, _, model = flights
    path = ChiSquareDetector(model, window_s=2.0).fit(healthy).save(tmp_path / "d.json")
    doc = json.loads(path.read_text())
    doc["body"]["state"]["df_"] = 1
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match=r"state\.df_"):
        load_detector(path)
    doc["body"]["state"]["df_"] = -3
    path.write_text(json.dumps(seal(doc)))  # re-hashed: the content check refuses it
    with pytest.raises(ModelFileError, match="df_"):
        load_detector(path)


def test_not_a_detector_and_unsavable(tmp_path, flights):
    healthy, _, model = flights
    varx = model.save(tmp_path / "healthy.json")
    with pytest.raises(ModelFileError, match="healthy model"):
        load_detector(varx)
    with pytest.raises(ModelFileError, match="does not exist"):
        load_detector(tmp_path / "none.json")
    ws = WindowStatsDetector(window_s=2.0).fit(
        healthy, [h.replace(label="rotor1") for h in healthy]
    )
    with pytest.raises(DetectionError, match="cannot be saved"):
        ws.save(tmp_path / "ws.json")
    assert HEALTHY == "healthy"
