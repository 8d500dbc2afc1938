"""scan_windows against a sample-by-sample loop; the vectorised SPRT and CUSUM against the
per-window path they replaced (scan_crossings / cusum_scan on each window's new samples)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight, true_model  # noqa: F401

from detect._cusum import CUSUMDetector, cusum_scan
from detect._scan import LOCKSTEP_MIN, scan_windows
from detect._sprt import SPRTDetector, scan_crossings
from flightdata import FAULT, HEALTHY, Windows

A, B = math.log(0.95 / 0.05), math.log(0.05 / 0.95)


def loop_reference(X, entry, fresh, upper, lower, clamp):
    """The recursion one sample at a time, windows chained in order."""
    V, H, F = np.empty_like(X), np.zeros(X.shape, bool), np.empty(X.shape[0])
    S = entry
    for i in range(X.shape[0]):
        if fresh[i]:
            S = 0.0
        for t in range(X.shape[1]):
            S = max(0.0, S + X[i, t]) if clamp else S + X[i, t]
            V[i, t] = S
            if S >= upper or (not clamp and S <= lower):
                H[i, t], S = True, 0.0
        F[i] = S
    return V, H, F


def variance_llr(rng, W, N, scale=1.0, k=2.0):
    q = ((scale * rng.standard_normal((W, N, 3))) ** 2).sum(axis=2)
    return -1.5 * math.log(k) + 0.5 * (1.0 - 1.0 / k) * q


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("W", [1, LOCKSTEP_MIN - 1, 300])
@pytest.mark.parametrize("scale", [1.0, math.sqrt(2.0)])
def test_scan_equals_a_sample_by_sample_loop(clamp, W, scale):
    rng = np.random.default_rng(W + int(10 * scale) + clamp)
    X = variance_llr(rng, W, 60, scale)
    X[W // 2, :25] = 0.0  # samples an overlapping window skips
    fresh = np.zeros(W, bool)
    fresh[W // 3 :: 97] = True  # new flights inside the batch
    upper = 4.6 if clamp else A
    got = scan_windows(X, 0.7, fresh, upper=upper, lower=B, clamp=clamp)
    ref = loop_reference(X, 0.7, fresh, upper, B, clamp)
    # the same floating-point operations in the same order: equal, not close
    for g, r in zip(got, ref):
        assert np.array_equal(g, r)


def test_scan_with_runs_longer_than_a_window():
    """Weak drift: runs span many windows and entries rarely settle, so the lockstep
    passes run out and the loop finishes; the result is the same."""
    rng = np.random.default_rng(3)
    X = rng.normal(-0.01, 0.1, (200, 20))
    got = scan_windows(X, 0.0, None, upper=3.0, lower=-3.0)
    ref = loop_reference(X, 0.0, np.zeros(200, bool), 3.0, -3.0, False)
    for g, r in zip(got, ref):
        assert np.array_equal(g, r)
    assert ref[1].sum() > 3  # some runs did stop
    V, H, F = scan_windows(X, 0.0, None, upper=math.inf, lower=-math.inf)
    assert not H.any() and F[-1] == pytest.approx(X.sum(), abs=1e-9)


# ------------------------------------------------------------- the replaced per-window path
def old_stream(det, windows):
    """Each window's new increments and whether it starts a new flight, as the detectors
    computed them one window at a time before the vectorised scan."""
    S = det._increments(windows)
    out, last_t, last_start = [], None, None
    for i in range(S.shape[0]):
        ts = float(windows.t_start[i])
        fresh = last_start is not None and ts < last_start
        if fresh:
            last_t = None
        times = ts + (det.max_lag_ + np.arange(S.shape[1])) / windows.fs
        s = S[i] if last_t is None else S[i][times > last_t + 0.5 / windows.fs]
        last_t, last_start = float(times[-1]), ts
        out.append((s, fresh))
    return out


def old_sprt(det, windows):
    a, b = det.threshold_, det.lower_threshold_
    out, stat, count = [], 0.0, 0
    for s, fresh in old_stream(det, windows):
        if fresh:
            stat, count = 0.0, 0
        start = stat
        events, stat, peak = scan_crossings(s, stat, a, b)
        run_start, times = -count, []
        for idx, _, _ in events:
            times.append(idx - run_start + 1)
            run_start = idx + 1
        count = s.shape[0] - run_start
        labels = [FAULT if v >= a else HEALTHY for _, v, _ in events]
        out.append((labels, times, peak if s.shape[0] else start, stat))
    return out, count


def old_cusum(det, windows):
    out, g, count = [], 0.0, 0
    for s, fresh in old_stream(det, windows):
        if fresh:
            g, count = 0.0, 0
        start = g
        alarms, g, peak = cusum_scan(s, g, det.threshold_)
        run_start, times = -count, []
        for idx in alarms:
            times.append(idx - run_start + 1)
            run_start = idx + 1
        count = s.shape[0] - run_start
        out.append((alarms, times, peak if s.shape[0] else start, g))
    return out, count


def old_sprt_threshold(det, flights, scope):
    det.reset()
    maxima = []
    for w in det._calibration(flights):
        stream = [s for s, _ in old_stream(det, w)]
        if scope == "window":
            stat = 0.0
            for s in stream:
                _, stat, peak = scan_crossings(s, stat, math.inf, det.lower_threshold_)
                maxima.append(max(0.0, peak if s.shape[0] else stat))
        else:
            b = det.lower_threshold_
            events, _, _ = scan_crossings(np.concatenate(stream), 0.0, math.inf, b)
            maxima.extend(max(0.0, rp) for _, _, rp in events)
    s = np.sort(maxima)
    return float(s[math.ceil((s.size + 1) * (1 - det.alpha)) - 1])


def old_cusum_threshold(det, flights):
    peaks = []
    for w in det._calibration(flights):
        g = 0.0
        for s, _ in old_stream(det, w):
            _, g, peak = cusum_scan(s, g, math.inf)
            if s.shape[0]:
                peaks.append(peak)
    s = np.sort(peaks)
    return float(s[math.ceil((s.size + 1) * (1 - det.alpha)) - 1])


def two_flights(f, g, length_s, step_s):
    """One batch holding the windows of two flights: the second restarts the test."""
    a, b = f.window_array(length_s, step_s), g.window_array(length_s, step_s)
    return Windows(
        y=np.concatenate([a.y, b.y]),
        u=np.concatenate([a.u, b.u]),
        t_start=np.concatenate([a.t_start, b.t_start]),
        t_end=np.concatenate([a.t_end, b.t_end]),
        fs=a.fs,
        y_names=a.y_names,
        u_names=a.u_names,
        labels=a.labels + b.labels,
    )


@pytest.fixture(scope="module")
def batches():
    h0 = simulate_flight(60.0, 200.0, seed=21)
    h1 = simulate_flight(40.0, 200.0, seed=22, noise_scale=1.3, onset_s=20.0, label="fault")
    return [
        h0.window_array(1.0),
        h1.window_array(1.0, 0.5),
        h1.window_array(0.5, 0.7),
        two_flights(h0, h1.slice_time(0.0, 15.0), 1.0, 1.0),
    ]


@pytest.fixture(scope="module")
def calib():
    return [simulate_flight(120.0, 200.0, seed=30)]


@pytest.mark.parametrize(
    "params",
    [
        dict(),
        dict(alpha_scope="run"),
        dict(k=1.5),
        dict(threshold="empirical", alpha_scope="run"),
        dict(threshold="empirical", alpha_scope="window", step_s=0.25),
        dict(mode="mean", shift=[0.4, 0.0, 0.0]),
    ],
)
def test_sprt_decides_as_the_per_window_path(params, batches, calib):
    det = SPRTDetector(true_model(), **params).fit(calib)
    if det.threshold_kind_ == "empirical":
        ref = old_sprt_threshold(det, calib, det.alpha_scope)
        assert det.threshold_ == pytest.approx(ref, rel=1e-10, abs=1e-10)
    for w in batches:
        det.reset()
        got = det.decide_batch(w)
        ref, count = old_sprt(det, w)
        assert det._count == count
        for d, (labels, times, stat, llr) in zip(got, ref, strict=True):
            assert d.extras["decisions"] == labels
            assert d.extras["decision_samples"] == times
            assert d.label == (FAULT if FAULT in labels else HEALTHY)
            assert d.statistic == pytest.approx(stat, rel=1e-10, abs=1e-10)
            assert d.extras["llr"] == pytest.approx(llr, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize(
    "params",
    [
        dict(),
        dict(arl0=300.0, k=1.5),
        dict(threshold="empirical", step_s=0.3),
        dict(mode="mean", shift=[0.4, 0.0, 0.0]),
    ],
)
def test_cusum_decides_as_the_per_window_path(params, batches, calib):
    det = CUSUMDetector(true_model(), **params).fit(calib)
    if det.threshold_kind_ == "empirical":
        assert det.threshold_ == pytest.approx(old_cusum_threshold(det, calib), rel=1e-10)
    for w in batches:
        det.reset()
        got = det.decide_batch(w)
        ref, count = old_cusum(det, w)
        assert det._count == count
        assert sum(bool(r[0]) for r in ref) > 0  # alarms happen: the test can fail
        for d, (alarms, times, stat, g) in zip(got, ref, strict=True):
            assert d.extras["alarms"] == alarms
            assert d.extras["decision_samples"] == times
            assert d.is_fault == bool(alarms)
            assert d.statistic == pytest.approx(stat, rel=1e-10, abs=1e-10)
            assert d.extras["g"] == pytest.approx(g, rel=1e-10, abs=1e-10)


def test_batch_equals_one_window_at_a_time(batches):
    """Through the lockstep path (a batch) and the loop path (one window per call)."""
    w = batches[3]
    for det in (
        SPRTDetector(true_model(), alpha_scope="run").fit(),
        CUSUMDetector(true_model(), 300.0).fit(),
    ):
        det.reset()
        batch = det.decide_batch(w)
        det.reset()
        single = [det.decide(w[i]) for i in range(len(w))]
        assert [d.label for d in batch] == [d.label for d in single]
        for d, e in zip(batch, single):
            assert d.statistic == pytest.approx(e.statistic, rel=1e-12, abs=1e-12)
            assert d.extras["decision_samples"] == e.extras["decision_samples"]
