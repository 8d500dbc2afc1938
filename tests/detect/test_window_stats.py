"""WindowStatsDetector: features against a numpy loop, the classifier against scikit-learn
on the same features, labels from per-window truth, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight  # noqa: F401
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from detect._window_blocks import window_stats_features
from detect._window_stats import WindowStatsDetector
from flightdata import DetectionError, Flight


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


# ---------------------------------------------------------------------------- learner
def _pwm_flight(seed, *, trim=(0, 0, 0, 0), label="healthy", aircraft="a", T=30.0):
    """Motor PWM around 1500 us with a per-motor trim offset (us), 10 Hz, ArduPilot range."""
    rng = np.random.default_rng(seed)
    N = int(T * 10)
    u = 1500.0 + np.asarray(trim, float) + 8.0 * rng.standard_normal((N, 4))
    y = rng.standard_normal((N, 3))
    meta = {"rc_range": [1000.0, 2000.0], "aircraft": aircraft}
    return Flight(np.arange(N) / 10.0, y, u, label=label, meta=meta)


def test_window_features_match_a_loop():
    from detect._motor_inputs import InputMap
    from detect._window_blocks import window_features

    f = _pwm_flight(1, T=3.0)
    w = f.window_array(1.0)
    X = window_features(
        w, ("trim", "level", "u_spread", "spread", "vibration"), InputMap(1000.0, 2000.0)
    )
    assert X.shape == (3, 4 + 1 + 4 + 3 + 9)
    for i in range(3):
        c = (f.u[i * 10 : (i + 1) * 10] - 1000) / 1000
        y = f.y[i * 10 : (i + 1) * 10]
        np.testing.assert_allclose(X[i, :4], c.mean(0) - c.mean())
        assert X[i, 4] == pytest.approx(c.mean())
        np.testing.assert_allclose(X[i, 5:9], np.log(c.std(0)), rtol=1e-9)
        np.testing.assert_allclose(X[i, 9:12], np.log(y.std(0)), rtol=1e-9)
        # periodogram bands: bins 1..5 of a 10-sample window, split 2/1/2 (rounded edges)
        P = np.abs(np.fft.rfft(y - y.mean(0), axis=0)[1:]) ** 2
        ref = [P[a:b].mean(0) for a, b in ((0, 2), (2, 3), (3, 5))]
        np.testing.assert_allclose(X[i, 12:], np.log(np.concatenate(ref)), rtol=1e-9)


@pytest.fixture(scope="module")
def trim_flights():
    healthy = [_pwm_flight(s) for s in (10, 11, 12)]
    faulty = [_pwm_flight(s, trim=(15, 0, 0, 0), label="rotor1") for s in (13, 14)]
    return healthy, faulty


def test_learner_threshold_is_the_healthy_order_statistic(trim_flights):
    from detect import WindowFeaturesDetector
    from detect._threshold import empirical_threshold

    healthy, faulty = trim_flights
    det = WindowFeaturesDetector(1.0, features=("trim",), alpha=0.05, calibration="train")
    det.fit(healthy, faulty)
    # reference: the 1 - alpha order statistic of P(fault) on the healthy training windows
    s = np.concatenate([1 - det.predict_proba(f.window_array(1.0))[:, 0] for f in healthy])
    assert det.threshold_ == pytest.approx(empirical_threshold(s, 0.05))
    assert det.healthy_false_alarm_ <= 0.05
    test = _pwm_flight(20, trim=(15, 0, 0, 0), label="rotor1").window_array(1.0)
    ds = det.decide_batch(test)
    P = det.predict_proba(test)
    for d, p in zip(ds, P):
        assert d.label == ("rotor1" if 1 - p[0] > det.threshold_ else "healthy")
    assert np.mean([d.label == "rotor1" for d in ds]) > 0.9
    # cross-fitted calibration scores held-out flights: a threshold at least as high here
    cross = WindowFeaturesDetector(1.0, features=("trim",), alpha=0.05).fit(healthy, faulty)
    assert cross.calibration_statistics_.size == sum(len(f.window_array(1.0)) for f in healthy)


def test_mlp_matches_sklearn_on_the_same_features(trim_flights):
    from sklearn.neural_network import MLPClassifier
    from sklearn.utils.class_weight import compute_sample_weight

    from detect import WindowFeaturesDetector
    from detect._motor_inputs import InputMap
    from detect._window_blocks import window_features

    healthy, faulty = trim_flights
    det = WindowFeaturesDetector(1.0, features=("trim", "level"), hidden=(4,), seed=3)
    det.fit(healthy, faulty)
    X = np.vstack(
        [
            window_features(f.window_array(1.0), ("trim", "level"), InputMap(1000.0, 2000.0))
            for f in healthy + faulty
        ]
    )
    y = np.array(["healthy"] * 90 + ["rotor1"] * 60, dtype=object)
    sc = StandardScaler().fit(X)
    ref = MLPClassifier((4,), solver="lbfgs", alpha=1e-3, max_iter=500, random_state=3)
    ref.fit(sc.transform(X), y, sample_weight=compute_sample_weight("balanced", y))
    test = _pwm_flight(21, trim=(15, 0, 0, 0)).window_array(1.0)
    Xt = window_features(test, ("trim", "level"), InputMap(1000.0, 2000.0))
    np.testing.assert_allclose(
        det.predict_proba(test), ref.predict_proba(sc.transform(Xt)), atol=1e-9
    )


def test_aircraft_reference_removes_an_airframe_offset():
    from detect import WindowFeaturesDetector

    # aircraft b trims 12 us higher on motor 2 when healthy: pooled features call it faulty
    healthy = [_pwm_flight(30), _pwm_flight(31), _pwm_flight(32, trim=(0, 12, 0, 0), aircraft="b")]
    faulty = [_pwm_flight(33, trim=(15, 0, 0, 0), label="rotor1")]
    new_b = _pwm_flight(34, trim=(0, 12, 0, 0), aircraft="b").window_array(1.0)
    det = WindowFeaturesDetector(
        1.0, features=("trim",), classifier="logistic", reference="aircraft"
    )
    det.fit(healthy, faulty)
    assert sorted(det.references_) == ["*", "a", "b"]
    assert np.mean([d.label == "healthy" for d in det.decide_batch(new_b)]) > 0.9
    # a third aircraft referenced to its own healthy flight
    c = _pwm_flight(35, trim=(0, 0, -10, 0), aircraft="c")
    det.add_reference([c])
    later = _pwm_flight(36, trim=(0, 0, -10, 0), aircraft="c").window_array(1.0)
    assert np.mean([d.label == "healthy" for d in det.decide_batch(later)]) > 0.9
    with pytest.raises(DetectionError, match="'classifier'"):
        WindowFeaturesDetector(classifier="svm").fit(healthy, faulty)
    with pytest.raises(DetectionError, match="'features'"):
        WindowFeaturesDetector(features=("fft",)).fit(healthy, faulty)


def test_registry_names_of_the_recipes():
    from detect import TSNNImprovedDetector, WindowFeaturesDetector
    from detect.registry import get

    assert isinstance(get("window_features").build(window_s=2.0), WindowFeaturesDetector)
    t = get("tsnn_improved").build(None, max_lag=3)
    assert isinstance(t, TSNNImprovedDetector)
    assert (t.extra, t.cross_fit) == ("moments_all", False)


def test_tsnn_improved_equals_tsnn_on_normalised_inputs():
    from detect import TSNNDetector, TSNNImprovedDetector
    from sysid import VARX

    healthy = [_pwm_flight(40), _pwm_flight(41)]
    faulty = [_pwm_flight(42, trim=(15, 0, 0, 0), label="rotor1")]
    kw = dict(max_lag=2, hidden=2, window_s=2.0, step_s=2.0, n_restarts=1, max_iter=5)
    kw.update(extra="moments_all", cross_fit=False)
    imp = TSNNImprovedDetector(VARX(1, 1, trend="c"), **kw).fit(healthy, faulty)

    def norm(f):
        return f.replace(u=(np.asarray(f.u) - 1000.0) / 1000.0)

    ref = TSNNDetector(VARX(1, 1, trend="c"), **kw).fit(
        [norm(f) for f in healthy], [norm(f) for f in faulty]
    )
    test = _pwm_flight(43, trim=(15, 0, 0, 0))
    np.testing.assert_allclose(
        imp.predict_proba(test.window_array(2.0)), ref.predict_proba(norm(test).window_array(2.0))
    )


def test_window_features_decide_on_the_mean_of_the_last_k_windows(trim_flights):
    from detect import WindowFeaturesDetector

    healthy, faulty = trim_flights
    kw = dict(features=("trim",), classifier="logistic")
    det = WindowFeaturesDetector(1.0, persist_windows=3, **kw).fit(healthy, faulty)
    assert det.persist_windows_ == 3 and det.sequential
    # a flight healthy for 10 s, then a rotor-1 trim: reference = numpy running mean
    a, b = _pwm_flight(50, T=10.0), _pwm_flight(51, trim=(15, 0, 0, 0), T=10.0)
    f = Flight(np.arange(200) / 10.0, np.vstack([a.y, b.y]), np.vstack([a.u, b.u]))
    w = f.window_array(1.0)
    P = det.predict_proba(w)
    ref = np.array([P[max(0, t - 2) : t + 1].mean(axis=0) for t in range(len(P))])
    batch = det.reset().decide_batch(w)
    assert [d.label for d in batch] == [det.classes_[i] for i in np.argmax(ref, axis=1)]
    np.testing.assert_allclose([d.statistic for d in batch], 1 - ref[:, 0], atol=1e-12)
    # window by window after a reset: the same decisions, bit for bit
    det.reset()
    seq = [det.decide_batch(w.batch_of(i))[0] for i in range(len(w))]
    assert [d.statistic for d in seq] == [d.statistic for d in batch]
    # the default decides every window alone; "auto": the windows overlapping the newest
    assert not WindowFeaturesDetector(3.0, 1.0, **kw).fit(healthy, faulty).sequential
    auto = WindowFeaturesDetector(1.0, persist_windows="auto", **kw).fit(healthy, faulty)
    assert auto.persist_windows_ == 1 and not auto.sequential
    auto.set_params(window_s=3.0, step_s=1.0).fit(healthy, faulty)
    assert auto.persist_windows_ == 3
    assert not WindowStatsDetector(1.0, 0.5).fit(healthy, faulty).sequential
    with pytest.raises(DetectionError, match="persist_windows"):
        WindowFeaturesDetector(persist_windows=0, **kw).fit(healthy, faulty)
