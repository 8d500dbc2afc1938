"""Tests of detect._tsnn: the TSNN detector end to end on a small simulated scenario."""

from __future__ import annotations

import numpy as np
import pytest

from detect import TSNNDetector, monitor
from flightdata import HEALTHY, DetectionError, Flight, ModelFileError, scenarios
from sysid import VARX


def _halves(f: Flight) -> list[Flight]:
    mid = f.t[0] + 0.5 * f.duration_s
    a = f.slice_time(None, mid - 1e-9)
    b = f.slice_time(mid, None)
    return [
        a.replace(meta={**f.meta, "name": f.name + "_a"}),
        b.replace(meta={**f.meta, "name": f.name + "_b"}),
    ]


@pytest.fixture(scope="module")
def scenario():
    """Quick mambo protocol: train/test flights cut to their steady segments."""
    fl = scenarios.mambo(seed=0, quick=True)
    train, test = scenarios.split(fl, "train"), scenarios.split(fl, "test")
    healthy = []
    for f in train:
        if f.label == HEALTHY:
            # healthy and (still healthy) fault segment: two model flights each
            healthy += _halves(scenarios.healthy_segment(f)) + [scenarios.fault_segment(f)]
    faulty = [scenarios.fault_segment(f) for f in train if f.label != HEALTHY]
    tests = [scenarios.steady_segment(f) for f in test]
    return healthy, faulty, tests


@pytest.fixture(scope="module")
def fitted(scenario):
    healthy, faulty, _ = scenario
    return TSNNDetector(VARX(4, 4, 0), max_lag=20, hidden=8, n_restarts=2, max_iter=40).fit(
        healthy, faulty
    )


def test_end_to_end_accuracy_and_cross_fitting(scenario, fitted):
    healthy, _, tests = scenario
    assert fitted.n_features_ == 1029  # (m + n)^2 (L + 1), m = 3, n = 4, L = 20
    assert fitted.classifier_.n_weights_ == 8258
    assert sorted(fitted.cross_fitted_) == sorted(f.name for f in healthy)
    correct = total = 0
    for f in tests:
        d = fitted.decide_batch(f.window_array(1.0, 1.0))
        correct += sum(x.label == f.label for x in d)
        total += len(d)
    # 21 test windows; floor 15/21: below it a detector with a true accuracy of 0.9
    # would land with probability < 1.5 % (binomial tail)
    assert correct >= 15, (correct, total)


def test_deterministic_with_a_seed(scenario, fitted):
    healthy, faulty, tests = scenario
    again = TSNNDetector(VARX(4, 4, 0), max_lag=20, hidden=8, n_restarts=2, max_iter=40).fit(
        healthy, faulty
    )
    w = tests[0].window_array(1.0, 1.0)
    np.testing.assert_array_equal(fitted.predict_proba(w), again.predict_proba(w))


def test_decisions_and_monitor(scenario, fitted):
    f = scenario[2][1]
    d = fitted.decide(next(f.windows(1.0, 1.0)))
    assert d.label in fitted.classes_ and np.isnan(d.threshold)
    assert d.statistic == d.score == max(d.extras["proba"].values())
    tl = monitor(fitted, f, window_s=1.0, step_s=1.0)
    assert len(tl) == len(f.window_array(1.0, 1.0))
    assert set(tl["decision"]) <= set(fitted.classes_)


def test_ablation_uses_signal_features(scenario):
    healthy, faulty, tests = scenario
    det = TSNNDetector(
        VARX(4, 4, 0), max_lag=5, hidden=2, features="signal", n_restarts=1, max_iter=20
    ).fit(healthy, faulty)
    assert det.n_features_ == 49 * 6 and det.cross_fitted_ == []
    w = tests[0].window_array(1.0, 1.0)
    from classify import signal_ccf_features

    np.testing.assert_allclose(det.features_of(w), signal_ccf_features(w.y, w.u, 5))


def test_save_load_round_trip(tmp_path, scenario, fitted):
    path = fitted.save(tmp_path / "tsnn.json")
    back = TSNNDetector.load(path)
    w = scenario[2][2].window_array(1.0, 1.0)
    np.testing.assert_array_equal(back.predict_proba(w), fitted.predict_proba(w))
    assert (tmp_path / "tsnn.varx.json").is_file()
    npz = tmp_path / "tsnn.npz"
    npz.write_bytes(npz.read_bytes()[:-3] + b"xyz")
    with pytest.raises(ModelFileError, match="SHA-256"):
        TSNNDetector.load(path)


def test_bad_input(scenario, fitted):
    healthy, faulty, tests = scenario
    f = tests[0]
    # windows of mixed lengths
    w1 = f.slice_time(f.t[0], f.t[0] + 0.995)
    w2 = f.slice_time(f.t[0], f.t[0] + 0.5)
    with pytest.raises(DetectionError, match="length"):
        fitted.decide_batch([w1, w2])
    # windows of another length than the training windows
    with pytest.raises(DetectionError, match="trained on windows"):
        fitted.decide_batch(f.window_array(0.5, 0.5))
    # a healthy model with other channel counts than the flights
    two = VARX(2, 2, 0).fit([h.select(y=["p", "q"]) for h in healthy])
    with pytest.raises(DetectionError, match="outputs"):
        TSNNDetector(two, max_lag=3, model_flights=None).fit(healthy, faulty)
    with pytest.raises(DetectionError, match="outputs"):
        fitted.decide_batch(f.select(y=["p", "q"]).window_array(1.0, 1.0))
    # a class with a single window
    one = faulty[0].slice_time(faulty[0].t[0], faulty[0].t[0] + 1.2)
    with pytest.raises(DetectionError, match="single training window"):
        TSNNDetector(VARX(2, 2, 0), max_lag=3).fit(healthy, [one])
    # cross-fitting needs two model flights
    with pytest.raises(DetectionError, match="at least two flights"):
        TSNNDetector(VARX(2, 2, 0), max_lag=3).fit(healthy[:1], faulty)
    with pytest.raises(DetectionError, match="features"):
        TSNNDetector(VARX(2, 2, 0), features="raw").fit(healthy, faulty)
    unlabeled = healthy[0].replace(label=None)
    with pytest.raises(DetectionError, match="no label"):
        TSNNDetector(VARX(2, 2, 0)).fit([unlabeled], faulty)
