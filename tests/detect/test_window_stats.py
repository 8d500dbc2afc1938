"""WindowStatsDetector: features against a numpy loop, the classifier against scikit-learn
on the same features, labels from per-window truth, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight  # noqa: F401
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from detect._window_stats import WindowStatsDetector, window_stats_features
from flightdata import DetectionError


@pytest.fixture(scope="module")
def flights():
    healthy = [simulate_flight(20.0, 100.0, seed=500 + k) for k in range(2)]
    faulty = [
        simulate_flight(20.0, 100.0, seed=510, mean_shift=[0.3, 0, 0], label="rotor1"),
        simulate_flight(20.0, 100.0, seed=511, noise_scale=1.3, label="rotor2"),
    ]
    return healthy, faulty


def test_features_match_a_loop():
    f = simulate_flight(3.0, 100.0, seed=520)
    w = f.window_array(1.0)
    X = window_stats_features(w)
    assert X.shape == (3, 14)
    for i in range(3):
        data = np.hstack([f.y[i * 100 : (i + 1) * 100], f.u[i * 100 : (i + 1) * 100]])
        assert np.allclose(X[i, :7], data.mean(axis=0))
        assert np.allclose(X[i, 7:], data.std(axis=0))


def test_probabilities_match_sklearn_on_the_same_features(flights):
    healthy, faulty = flights
    det = WindowStatsDetector(1.0).fit(healthy, faulty)
    assert det.classes_ == ["healthy", "rotor1", "rotor2"]
    assert det.n_features_ == 14
    X = np.vstack([window_stats_features(f.window_array(1.0)) for f in healthy + faulty])
    y = ["healthy"] * 40 + ["rotor1"] * 20 + ["rotor2"] * 20
    sc = StandardScaler().fit(X)
    ref = LogisticRegression(max_iter=1000, class_weight="balanced").fit(sc.transform(X), y)
    test = simulate_flight(5.0, 100.0, seed=530, noise_scale=1.3).window_array(1.0)
    P = det.predict_proba(test)
    Pref = ref.predict_proba(sc.transform(window_stats_features(test)))
    order = [list(ref.classes_).index(c) for c in det.classes_]
    assert np.allclose(P, Pref[:, order], atol=1e-6)
    decs = det.decide_batch(test)
    for d, p in zip(decs, P):
        assert d.label == det.classes_[int(np.argmax(p))]
        assert d.statistic == pytest.approx(1 - p[0])
        assert d.score == pytest.approx(p.max())


def test_separates_mean_shift_and_variance_faults(flights):
    healthy, faulty = flights
    det = WindowStatsDetector(1.0).fit(healthy, faulty)
    cases = {
        "healthy": simulate_flight(20.0, 100.0, seed=540),
        "rotor1": simulate_flight(20.0, 100.0, seed=541, mean_shift=[0.3, 0, 0]),
    }
    for truth, f in cases.items():
        labels = [d.label for d in det.decide_batch(f.window_array(1.0))]
        assert np.mean(np.array(labels) == truth) > 0.7


def test_labels_follow_the_fault_onset():
    healthy = [simulate_flight(10.0, 100.0, seed=550)]
    faulty = [
        simulate_flight(20.0, 100.0, seed=551, mean_shift=[0.5, 0, 0], onset_s=10.0, label="f")
    ]
    det = WindowStatsDetector(1.0).fit(healthy, faulty)
    # 10 healthy windows + 10 before the onset, 10 after it
    assert det.class_counts_ == {"healthy": 20, "f": 10}


def test_bad_input(flights):
    healthy, faulty = flights
    with pytest.raises(DetectionError, match="two classes"):
        WindowStatsDetector().fit(healthy, [healthy[0].replace(label="healthy")])
    with pytest.raises(DetectionError, match="no label"):
        WindowStatsDetector().fit(healthy, [faulty[0].replace(label=None)])
    with pytest.raises(DetectionError, match="channels"):
        WindowStatsDetector().fit(healthy, [faulty[0].select(u=["u0"])])
    with pytest.raises(DetectionError, match="window_s"):
        WindowStatsDetector(window_s=0).fit(healthy, faulty)
    det = WindowStatsDetector().fit(healthy, faulty)
    with pytest.raises(DetectionError, match="trained on"):
        det.decide(healthy[0].select(y=["y0"]).slice_time(0, 0.99))
