"""detect._stream.WindowStream: samples in, the detector's windows out.

References: ``Flight.window_array`` for the windows of a source already on the grid (the
same arrays, exactly), ``monitor()`` for the decisions on them, ``numpy.interp`` for the
resampling of a source at another rate.
"""

from __future__ import annotations

import numpy as np
import pytest

from detect import ChiSquareDetector, SPRTDetector, monitor
from detect._stream import StreamEvent, StreamWindow, WindowStream
from flightdata import DetectionError, Flight
from sysid import VARX


def _flight(n=300, fs=10.0, seed=0):
    rng = np.random.default_rng(seed)
    t = 50.0 + np.arange(n) / fs
    y = rng.normal(size=(n, 2)).cumsum(axis=0) * 0.1
    u = 1500 + rng.normal(size=(n, 3))
    return Flight(t, y, u, y_names=["a", "b"], u_names=["c1", "c2", "c3"], fs=fs)


def _feed(stream, f, order=None, *, split=True):
    """Push a flight as two sources (y and u messages), in ``order`` of samples."""
    out = []
    idx = range(f.n_samples) if order is None else order
    for i in idx:
        t = float(f.t[i])
        ys = dict(zip(f.y_names, f.y[i].tolist()))
        us = dict(zip(f.u_names, f.u[i].tolist()))
        if split:
            out += stream.push(t, ys, source="Y")
            out += stream.push(t, us, source="U")
        else:
            out += stream.push(t, {**ys, **us})
    return out


def _windows(items):
    return [i.windows for i in items if isinstance(i, StreamWindow)]


def _events(items, kind=None):
    return [i for i in items if isinstance(i, StreamEvent) and (kind is None or i.kind == kind)]


@pytest.mark.parametrize("window_s,step_s", [(2.0, 2.0), (1.0, 0.3), (3.0, 0.1)])
def test_on_grid_source_gives_the_offline_windows_exactly(window_s, step_s):
    f = _flight()
    s = WindowStream(f.y_names, f.u_names, f.fs, window_s, step_s)
    got = _windows(_feed(s, f))
    ref = f.window_array(window_s, step_s)
    assert len(got) == len(ref)
    for i, w in enumerate(got):
        np.testing.assert_array_equal(w.y[0], ref.y[i])
        np.testing.assert_array_equal(w.u[0], ref.u[i])
        assert w.t_start[0] == pytest.approx(ref.t_start[i], abs=1e-9)
        assert w.t_end[0] == pytest.approx(ref.t_end[i], abs=1e-9)


@pytest.mark.parametrize("make", [ChiSquareDetector, SPRTDetector])
def test_decisions_one_window_at_a_time_equal_monitor(make):
    f = _flight(400)
    det = make(VARX(2, 1, 0).fit(_flight(400, seed=1)), window_s=2.0, step_s=0.5).fit()
    tl = monitor(det, f, window_s=2.0, step_s=0.5, latency_windows=0)
    s = WindowStream(f.y_names, f.u_names, f.fs, 2.0, 0.5)
    det.reset()
    live = [det.decide_batch(w)[0] for w in _windows(_feed(s, f))]
    assert [d.label for d in live] == tl.decision.tolist()
    np.testing.assert_allclose([d.statistic for d in live], tl.statistic, rtol=1e-12)


def test_other_rate_is_interpolated_like_numpy_interp():
    f = _flight(200, fs=25.0)  # a 25 Hz source onto a 10 Hz grid
    s = WindowStream(f.y_names, f.u_names, 10.0, 1.0)
    items = _feed(s, f, split=False)
    assert "25 Hz" in _events(items, "rate")[0].message
    w = _windows(items)[3]
    tt = w.t_start[0] + np.arange(10) / 10.0
    np.testing.assert_allclose(w.y[0, :, 1], np.interp(tt, f.t, f.y[:, 1]), rtol=1e-12)


def test_rate_change_gives_a_line_and_keeps_the_grid():
    f = _flight(300)
    s = WindowStream(f.y_names, f.u_names, f.fs, 1.0)
    items = _feed(s, f, list(range(0, 150)) + list(range(150, 300, 2)), split=False)
    rates = _events(items, "rate")
    assert rates[0].message.startswith("a+b+c1+c2+c3: 10 Hz;")
    assert rates[-1].message.startswith("a+b+c1+c2+c3: 5 Hz (was ")
    assert "interpolated onto the detector's 10 Hz grid" in rates[-1].message
    assert not _events(items, "gap")
    assert len(_windows(items)) == 29  # 29.9 s of grid at 10 Hz, 1 s windows


def test_gap_drops_the_windows_across_it_and_restarts_the_grid():
    f = _flight(300)
    keep = [i for i in range(300) if not 100 <= i < 120]  # 2 s without any sample
    s = WindowStream(f.y_names, f.u_names, f.fs, 1.0)
    items = _feed(s, f, keep)
    gaps = _events(items, "gap")
    assert len(gaps) == 1 and "59.900 s to 62.000 s" in gaps[0].message
    ws = _windows(items)
    # 10 windows before the gap, 18 after it (grid restarted at 62.0 s)
    assert len(ws) == 28
    assert ws[10].t_start[0] == pytest.approx(62.0)
    ref = f.window_array(1.0)
    np.testing.assert_array_equal(ws[10].y[0], ref.y[12])


def test_reordered_samples_are_put_back_and_late_ones_dropped():
    f = _flight(100)
    s = WindowStream(f.y_names, f.u_names, f.fs, 1.0)
    items = _feed(s, f, range(40))

    def y(i):
        return dict(zip(f.y_names, f.y[i].tolist()))

    def u(i):
        return dict(zip(f.u_names, f.u[i].tolist()))

    # y samples 41 before 40 while the u source still lags: repaired
    for t, v in [(41, y(41)), (40, y(40)), (40, u(40)), (41, u(41))]:
        items += s.push(float(f.t[t]), v)
    items += _feed(s, f, range(42, 100))
    assert len(_events(items, "reorder")) == 1
    ref = f.window_array(1.0)
    got = _windows(items)
    assert len(got) == len(ref)
    for i in range(len(got)):
        np.testing.assert_array_equal(got[i].y[0], ref.y[i])
    late = s.push(float(f.t[95]), y(95))  # 0.4 s late: its grid time was used
    assert [e.kind for e in late] == ["late"]


def test_restart_starts_a_new_flight():
    f = _flight(100)
    s = WindowStream(f.y_names, f.u_names, f.fs, 1.0)
    first = _feed(s, f, split=False)
    again = _feed(s, f.replace(t=f.t - 49.0), split=False)  # the clock starts again at 1 s
    assert [e.kind for e in _events(again)][:2] == ["restart", "start"]
    assert s.restarts == 1
    assert len(_windows(first)) == len(_windows(again)) == 10


def test_bad_values_and_unknown_channels():
    s = WindowStream(["a"], ["b"], 10.0, 1.0)
    assert [e.kind for e in s.push(0.0, {"a": float("nan"), "b": 1.0})] == ["bad"]
    assert s.push(0.0, {"zzz": 1.0}) == []
    with pytest.raises(DetectionError, match="distinct channel names"):
        WindowStream(["a"], ["a"], 10.0, 1.0)
    with pytest.raises(DetectionError, match="windows of 1 samples"):
        WindowStream(["a"], [], 10.0, 0.1)
