"""Inner grouped cross-validation of WindowFeaturesDetector (select="inner_cv"): folds
never split a log, the candidate with the informative block wins (checked both ways),
the result equals fitting the chosen candidate directly, fallbacks and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread  # noqa: F401
from sklearn.metrics import balanced_accuracy_score

from detect import WindowFeaturesDetector, save_detector
from detect._inner_cv import CANDIDATES, balanced_accuracy, grouped_folds
from detect.registry import get
from flightdata import DetectionError, Flight

TRIM = {"features": ("trim",)}
DSP = {"features": ("d_spread",)}


def _flight(seed, name, *, trim=0.0, gyro=1.0, label="healthy", source=None, T=30.0):
    """10 Hz motor PWM around 1500 us (motor 1 offset by ``trim`` us) and body rates of
    standard deviation ``gyro``; ``source`` makes it a segment of a log file."""
    rng = np.random.default_rng(seed)
    N = int(T * 10)
    u = 1500.0 + np.array([trim, 0, 0, 0]) + 8.0 * rng.standard_normal((N, 4))
    y = gyro * rng.standard_normal((N, 3))
    meta = {"rc_range": [1000.0, 2000.0], "aircraft": "a", "name": name}
    if source is not None:
        meta.update(source=source, format="crazyflie")
    return Flight(np.arange(N) / 10.0, y, u, label=label, meta=meta)


def _problem(fault: str, n_logs: int = 4):
    """Healthy and rotor1 logs where only the trim (``fault="trim"``) or only the rate
    increments (``"gyro"``) tell them apart; the other block is pure noise."""
    kw = {"trim": 15.0} if fault == "trim" else {"gyro": 2.0}
    healthy = [_flight(100 + k, f"h{k}") for k in range(n_logs)]
    faulty = [_flight(200 + k, f"f{k}", label="rotor1", **kw) for k in range(n_logs)]
    return healthy, faulty


def test_folds_never_split_a_log_and_validate_every_class():
    # two segments per log (as CrazyPAD), 3 classes with 4, 3 and 1 logs
    logs = [f"h{k}" for k in range(4)] + [f"a{k}" for k in range(3)] + ["b0"]
    cls = ["healthy"] * 4 + ["cut"] * 3 + ["tape"]
    groups = [g for g in logs for _ in range(2)]
    labels = [[c] * 5 for c in cls for _ in range(2)]
    folds, note = grouped_folds(groups, labels, 3, seed=0)
    assert len(folds) == 3 and "3 grouped folds over 8 logs" in note and "tape" in note
    seen = []
    for train, val in folds:
        g_tr, g_va = {groups[i] for i in train}, {groups[i] for i in val}
        assert not g_tr & g_va  # no log on both sides
        assert set(train) | set(val) == set(range(len(groups)))
        assert "b0" in g_tr and "b0" not in g_va  # the one-log class: always trained on
        assert {cls[logs.index(g)] for g in g_va} == {"healthy", "cut"}
        seen += sorted(g_va)
    assert sorted(seen) == sorted(set(logs) - {"b0"})  # every other log validated once
    assert folds[0][1].tolist() == grouped_folds(groups, labels, 3, seed=0)[0][0][1].tolist()
    # fewer folds than asked when a class has fewer logs; none when nothing to validate
    two, _ = grouped_folds(groups[:12], labels[:12], 5, seed=1)  # cut has 2 logs there
    assert len(two) == 2
    none, why = grouped_folds(groups[:10], labels[:10], 3, seed=0)
    assert none == [] and "fewer than two classes" in why  # cut has one log there
    assert grouped_folds(["x", "y"], [["healthy"], ["cut"]], 3, seed=0)[0] == []


def test_detector_keeps_segments_of_one_log_together():
    h = [_flight(k, f"h{k}#{s}", source=f"h{k}.bin") for k in range(3) for s in range(2)]
    f = [
        _flight(9 + k, f"f{k}#{s}", trim=15.0, label="rotor1", source=f"f{k}.bin")
        for k in range(3)
        for s in range(2)
    ]
    det = WindowFeaturesDetector(1.0, select="inner_cv", candidates=[TRIM, DSP]).fit(h, f)
    # 6 logs, 12 segments: grouped by source, so 3 folds over 6 logs (not 12)
    assert det.cv_note_ == "3 grouped folds over 6 logs" and len(det.cv_scores_) == 2


def test_balanced_accuracy_matches_sklearn():
    rng = np.random.default_rng(3)
    t = rng.choice(["healthy", "cut", "tape"], 200).tolist()
    d = rng.choice(["healthy", "cut", "tape"], 200).tolist()
    assert balanced_accuracy(t, d) == pytest.approx(balanced_accuracy_score(t, d))


@pytest.mark.parametrize("fault, winner", [("trim", 0), ("gyro", 1)])
def test_selects_the_block_that_carries_the_fault(fault, winner):
    healthy, faulty = _problem(fault)
    det = WindowFeaturesDetector(1.0, select="inner_cv", candidates=[TRIM, DSP], hidden=(8,))
    det.fit(healthy, faulty)
    assert det.selected_ == {**[TRIM, DSP][winner], "persist_windows": 1}
    s = det.cv_scores_
    # the informative block separates the 30-window logs; the noise block is a coin:
    # 240 validation windows at p = 1/2 stay below 0.6 with probability > 0.999
    assert s[winner] > 0.9 and s[1 - winner] < 0.6, s


def test_equals_fitting_the_chosen_candidate_directly():
    healthy, faulty = _problem("gyro")
    cands = [TRIM, {"features": ("d_spread",), "persist_windows": 3}]
    kw = {"hidden": (8,), "seed": 4}
    det = WindowFeaturesDetector(1.0, select="inner_cv", candidates=cands, **kw)
    det.fit(healthy, faulty)
    assert det.selected_ == {"features": ("d_spread",), "persist_windows": 3}
    direct = WindowFeaturesDetector(1.0, features=("d_spread",), persist_windows=3, **kw)
    direct.fit(healthy, faulty)
    test = _flight(300, "t", gyro=2.0, label="rotor1").window_array(1.0)
    np.testing.assert_array_equal(det.predict_proba(test), direct.predict_proba(test))
    a = [(d.label, d.statistic) for d in det.reset().decide_batch(test)]
    assert a == [(d.label, d.statistic) for d in direct.reset().decide_batch(test)]
    assert det.persist_windows_ == 3 and det.features_ == ("d_spread",)
    # and the same fit again: deterministic
    again = WindowFeaturesDetector(1.0, select="inner_cv", candidates=cands, **kw)
    assert again.fit(healthy, faulty).cv_scores_ == det.cv_scores_


def test_falls_back_to_the_first_candidate_with_one_healthy_log():
    healthy, faulty = _problem("gyro")
    det = WindowFeaturesDetector(1.0, select="inner_cv", candidates=[TRIM, DSP])
    det.fit(healthy[:1], faulty)
    assert det.cv_scores_ == [] and det.selected_["features"] == ("trim",)
    assert "first candidate used" in det.cv_note_ and "'healthy': 1" in det.cv_note_


def test_registry_default_and_saving(tmp_path):
    entry = get("window_features")
    assert entry.build(window_s=2.0).select == "inner_cv"
    assert entry.build(features=("trim",)).select is None  # given blocks are kept
    assert entry.build(persist_windows=3).select is None
    assert CANDIDATES[0]["features"] == WindowFeaturesDetector().features
    healthy, faulty = _problem("trim", n_logs=2)
    det = entry.build(window_s=1.0).fit(healthy, faulty)
    assert det.cv_note_.startswith("2 grouped folds") and len(det.cv_scores_) == 4
    with pytest.raises(DetectionError, match="cannot be saved"):  # no pickle, as before
        save_detector(det, tmp_path / "wf.json")


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"select": "grid"}, "select"),
        ({"select": "inner_cv", "inner_folds": 1}, "inner_folds"),
        ({"select": "inner_cv", "candidates": [{"blocks": ("trim",)}]}, "candidates"),
        ({"select": "inner_cv", "candidates": []}, "empty"),
    ],
)
def test_bad_parameters(kw, match):
    healthy, faulty = _problem("trim", n_logs=2)
    with pytest.raises(DetectionError, match=match):
        WindowFeaturesDetector(1.0, **kw).fit(healthy, faulty)
