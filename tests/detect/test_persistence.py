"""The k-window decision of TSNNImprovedDetector: moving mean against a direct loop, the
decision rule and its delay on constructed scores, batch against window-by-window."""

import copy

import numpy as np
import pytest

from detect import TSNNImprovedDetector
from detect._persistence import added_delay_windows, moving_mean_scores, persistence_windows
from flightdata import DetectionError, Flight
from sysid import VARX


def _loop_mean(P, k):
    """Reference: the mean of rows max(0, t - k + 1)..t, one window at a time."""
    return np.array([P[max(0, t - k + 1) : t + 1].mean(axis=0) for t in range(len(P))])


@pytest.mark.parametrize("k", [1, 2, 5, 10])
def test_moving_mean_matches_a_loop_and_chunks(k):
    P = np.random.default_rng(k).random((23, 3))
    S, _ = moving_mean_scores(P, k)
    np.testing.assert_allclose(S, _loop_mean(P, k), rtol=0, atol=1e-12)
    # fed in uneven pieces with the returned history: the same numbers
    hist, parts = None, []
    for a, b in ((0, 1), (1, 4), (4, 5), (5, 17), (17, 23)):
        s, hist = moving_mean_scores(P[a:b], k, hist)
        parts.append(s)
        assert hist.shape == (min(k - 1, b), 3)
    np.testing.assert_array_equal(np.concatenate(parts), S)


def test_persistence_windows_auto_and_errors():
    assert persistence_windows("auto", 10.0, 1.0) == 10
    assert persistence_windows("auto", 1.0, 1.0) == 1
    assert persistence_windows("auto", 1.0, 2.0) == 1
    assert persistence_windows("auto", 2.0, 0.5) == 4
    assert persistence_windows(3, 10.0, 1.0) == 3
    for bad in (0, -1, 2.5, True, "vote"):
        with pytest.raises(DetectionError, match="'persist_windows'"):
            persistence_windows(bad, 10.0, 1.0)


def _pwm_flight(seed, *, trim=(0, 0, 0, 0), label="healthy", T=30.0):
    rng = np.random.default_rng(seed)
    N = int(T * 10)
    u = 1500.0 + np.asarray(trim, float) + 8.0 * rng.standard_normal((N, 4))
    y = rng.standard_normal((N, 3))
    return Flight(np.arange(N) / 10.0, y, u, label=label, meta={"rc_range": [1000.0, 2000.0]})


KW = dict(max_lag=2, hidden=2, window_s=2.0, step_s=0.5, n_restarts=1, max_iter=5)


@pytest.fixture(scope="module")
def fitted():
    healthy = [_pwm_flight(40), _pwm_flight(41)]
    faulty = [_pwm_flight(42, trim=(15, 0, 0, 0), label="rotor1")]
    return TSNNImprovedDetector(
        VARX(1, 1, trend="c"), extra="moments_all", cross_fit=False, **KW
    ).fit(healthy, faulty)


def test_auto_is_the_window_overlap_and_makes_it_sequential(fitted):
    assert fitted.persist_windows_ == 4 and fitted.sequential  # 2 s windows stepped 0.5 s
    alone = TSNNImprovedDetector(VARX(1, 1), **{**KW, "step_s": 2.0})
    assert not alone.sequential  # windows that do not overlap decide alone


@pytest.mark.parametrize("k", [1, 4, 10, 11])
def test_decision_rule_and_delay_on_constructed_scores(fitted, monkeypatch, k):
    """Scores healthy (1, 0) for 30 windows, then faulty (0, 1): the first fault decision
    comes floor(k/2) windows after the change; a false-alarm burst of fewer than k/2
    windows inside a healthy run is never decided faulty (k > 1)."""
    det = copy.deepcopy(fitted).set_params(persist_windows=k)
    det._check_params()
    w = _pwm_flight(43).window_array(2.0, 0.5)
    n = len(w)
    t0 = 30
    P = np.zeros((n, 2))
    P[:t0, 0], P[t0:, 1] = 1.0, 1.0
    monkeypatch.setattr(det, "predict_proba", lambda windows: P[: len(windows)])
    labels = [d.label for d in det.reset().decide_batch(w)]
    first = labels.index("rotor1")
    assert first - t0 == added_delay_windows(k) == k // 2
    assert all(lab == "healthy" for lab in labels[:first])
    assert all(lab == "rotor1" for lab in labels[first:])
    d = det.reset().decide_batch(w)[t0]
    assert d.extras["proba_window"] == {"healthy": 0.0, "rotor1": 1.0}
    assert d.extras["proba"]["rotor1"] == pytest.approx(1.0 / k)
    if k > 1:
        burst = np.zeros((n, 2))
        burst[:, 0] = 1.0
        b = (k - 1) // 2  # b / k < 1/2
        burst[10 : 10 + b] = [0.0, 1.0]
        monkeypatch.setattr(det, "predict_proba", lambda windows: burst[: len(windows)])
        assert all(x.label == "healthy" for x in det.reset().decide_batch(w))


def test_decisions_are_the_moving_mean_of_predict_proba(fitted):
    """Against a direct numpy computation; one batch = window by window; reset restarts."""
    w = _pwm_flight(44, trim=(15, 0, 0, 0), T=20.0).window_array(2.0, 0.5)
    P = fitted.predict_proba(w)
    S = _loop_mean(P, 4)
    ds = fitted.reset().decide_batch(w)
    assert [d.label for d in ds] == [fitted.classes_[i] for i in S.argmax(axis=1)]
    np.testing.assert_allclose([d.score for d in ds], S.max(axis=1), rtol=1e-12)
    fitted.reset()
    one = [fitted.decide_batch(w.batch_of(i))[0] for i in range(len(w))]
    assert [d.label for d in one] == [d.label for d in ds]
    # the network's per-window outputs agree to rounding between batch sizes (BLAS)
    np.testing.assert_allclose([d.score for d in one], [d.score for d in ds], rtol=1e-12)
    again = fitted.reset().decide_batch(w)
    assert [d.score for d in again] == [d.score for d in ds]


def test_persist_windows_is_saved(fitted, tmp_path):
    det = copy.deepcopy(fitted).set_params(persist_windows=3)
    det._check_params()
    back = TSNNImprovedDetector.load(det.save(tmp_path / "imp.json"))
    assert back.persist_windows == 3 and back.persist_windows_ == 3
    w = _pwm_flight(45).window_array(2.0, 0.5)
    ref = [d.score for d in det.reset().decide_batch(w)]
    assert [d.score for d in back.decide_batch(w)] == ref
