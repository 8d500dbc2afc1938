"""The Flight record: validation, resampling, airborne trimming, windows, select, pandas."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flightdata import HEALTHY, Flight, FlightDataError, Windows


def _flight(n=200, fs=100.0, m=3, k=4, **kw):
    rng = np.random.default_rng(0)
    t = np.arange(n) / fs
    return Flight(t, rng.normal(size=(n, m)), rng.normal(size=(n, k)), **kw)


# ------------------------------------------------------------------ construction
def test_non_finite_sample_names_channel_and_index():
    t = np.arange(10) * 0.1
    y = np.zeros((10, 3))
    y[6, 1] = np.nan
    with pytest.raises(
        FlightDataError, match=r"y channel 'q' .*non-finite.*at sample 6 \(t = 0\.6 s\)"
    ):
        Flight(t, y, y_names=["p", "q", "r"])
    u = np.ones((10, 2))
    u[3, 0] = np.inf
    with pytest.raises(FlightDataError, match=r"u channel 'u0'.*inf.*at sample 3"):
        Flight(t, np.zeros((10, 3)), u)


def test_time_errors_name_the_index():
    with pytest.raises(
        FlightDataError, match=r"strictly increasing, but t\[3\] = 0\.2 s follows t\[2\]"
    ):
        Flight([0.0, 0.1, 0.2, 0.2, 0.4], np.zeros(5))
    with pytest.raises(FlightDataError, match=r"t\[2\] = 0\.05 s follows t\[1\] = 0\.1"):
        Flight([0.0, 0.1, 0.05], np.zeros(3))
    with pytest.raises(FlightDataError, match="non-finite value at sample 1"):
        Flight([0.0, np.nan, 0.2], np.zeros(3))
    with pytest.raises(FlightDataError, match="no samples"):
        Flight([], np.zeros((0, 3)))
    with pytest.raises(FlightDataError, match="one sample; pass fs"):
        Flight([0.0], np.zeros((1, 3)))
    assert Flight([0.0], np.zeros((1, 3)), fs=10.0).fs == 10.0


def test_shape_and_name_errors():
    t = np.arange(5.0)
    with pytest.raises(FlightDataError, match="y has 4 samples but t has 5"):
        Flight(t, np.zeros((4, 3)))
    with pytest.raises(FlightDataError, match="u has 6 samples but t has 5"):
        Flight(t, np.zeros((5, 3)), np.zeros((6, 4)))
    with pytest.raises(FlightDataError, match=r"y must be 2-D.*\(5, 3, 1\)"):
        Flight(t, np.zeros((5, 3, 1)))
    with pytest.raises(FlightDataError, match="y_names has 2 names"):
        Flight(t, np.zeros((5, 3)), y_names=["a", "b"])
    with pytest.raises(FlightDataError, match=r"repeats channel names \['a'\]"):
        Flight(t, np.zeros((5, 3)), y_names=["a", "b", "a"])
    with pytest.raises(FlightDataError, match=r"\['a'\] are used for both y and u"):
        Flight(t, np.zeros((5, 1)), np.zeros((5, 1)), y_names=["a"], u_names=["a"])
    with pytest.raises(FlightDataError, match="y_units has 1 entries for 3 channels"):
        Flight(t, np.zeros((5, 3)), y_units=["rad/s"])


def test_arrays_are_read_only_float64():
    f = _flight()
    assert f.y.dtype == np.float64 and not f.y.flags.writeable
    with pytest.raises(ValueError):
        f.t[0] = 1.0


# ------------------------------------------------------------------ resample
def test_resample_sine_within_linear_interpolation_bound():
    # jittery time stamps (+-40 % around 10 ms), y = A sin(w t)
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.006, 0.014, 2000))
    A, w = 2.0, 2 * np.pi * 1.5
    f = Flight(t, A * np.sin(w * t)[:, None], (A * np.cos(w * t))[:, None])
    g = f.resample(50.0)
    # linear interpolation error <= h^2 / 8 * max|y''| with h the widest sample interval
    h = np.diff(t).max()
    bound = h**2 / 8 * A * w**2
    err_y = np.abs(g.y[:, 0] - A * np.sin(w * g.t)).max()
    err_u = np.abs(g.u[:, 0] - A * np.cos(w * g.t)).max()
    assert err_y <= bound and err_u <= bound
    assert err_y > bound / 100  # the bound is not vacuous for this signal
    np.testing.assert_allclose(np.diff(g.t), 1 / 50.0, rtol=0, atol=1e-12)
    assert g.t[0] == t[0] and g.t[-1] <= t[-1] and g.fs == 50.0
    assert g.meta["resampled_from_hz"] == f.fs and g.is_uniform


def test_resample_previous_and_nearest_by_hand():
    t = [0.0, 0.3, 1.1, 1.5, 2.9]
    x = np.arange(5.0)
    f = Flight(t, x, x + 10)
    g = f.resample(1.0, y_method="previous", u_method="nearest")
    np.testing.assert_array_equal(g.t, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(g.y[:, 0], [0, 1, 3])  # last sample at or before
    np.testing.assert_array_equal(g.u[:, 0], [10, 12, 13])  # 1.0 -> 1.1, 2.0 -> 1.5


def test_resample_errors():
    f = _flight()
    with pytest.raises(
        FlightDataError, match=r"one of \['linear', 'nearest', 'previous'\], got 'cubic'"
    ):
        f.resample(10.0, y_method="cubic")
    with pytest.raises(FlightDataError, match="positive number"):
        f.resample(-1)
    with pytest.raises(FlightDataError, match="too short"):
        f.resample(0.1)


def test_split_at_gaps():
    t = np.r_[np.arange(10) * 0.1, 5 + np.arange(10) * 0.1]
    parts = Flight(t, np.zeros(20)).split_at_gaps(1.0)
    assert [p.n_samples for p in parts] == [10, 10] and parts[1].t[0] == 5.0


# ------------------------------------------------------------------ airborne
def _motor_flight():
    fs = 10.0
    t = np.arange(0, 60, 1 / fs)
    on = ((t >= 10) & (t < 30)) | ((t >= 40) & (t < 45))
    pwm = np.where(on, 1500.0, 1100.0)
    u = np.column_stack([pwm, pwm + 20, pwm - 20, pwm, np.zeros_like(t)])
    return Flight(
        t,
        np.zeros((t.size, 3)),
        u,
        u_names=["C1", "C2", "C3", "C4", "C5"],
        meta={
            "airborne_threshold": 1400,
            "motor_channels": ["C1", "C2", "C3", "C4"],
            "airborne_trim_s": [2.0, 1.0],
        },
    )


def test_airborne_segments_use_meta_threshold_and_trim():
    f = _motor_flight()
    segs = f.airborne_segments()
    got = [s.meta["airborne"] for s in segs]
    np.testing.assert_allclose(got, [[10.0, 29.9], [40.0, 44.9]], rtol=0, atol=1e-9)
    assert segs[0].t[0] == pytest.approx(12.0) and segs[0].t[-1] == pytest.approx(28.9)
    longest = f.airborne()
    assert longest.t[0] == pytest.approx(12.0)
    raw = f.airborne_segments(trim_s=(0, 0))
    assert raw[0].t[0] == 10.0 and raw[0].n_samples == 200


def test_airborne_overrides_and_errors():
    f = _motor_flight()
    # with C5 (always 0) in the mean, the mean is 0.8 * 1500 = 1200 < 1400
    with pytest.raises(FlightDataError, match=r"never stays airborne for 1.0 s.*C5"):
        f.airborne(channels=["C1", "C2", "C3", "C4", "C5"])
    assert len(f.airborne_segments(threshold=1000, trim_s=(0, 0))) == 1  # whole flight
    assert len(f.airborne_segments(min_duration_s=10)) == 1
    with pytest.raises(FlightDataError, match=r"motor channels \['C9'\] used to find"):
        f.airborne(channels=["C9"])
    with pytest.raises(FlightDataError, match="has no inputs"):
        Flight(np.arange(5.0), np.zeros(5)).airborne()


# ------------------------------------------------------------------ windows
def test_window_array_shapes_content_and_truth():
    f = _flight(n=250, fs=100.0, label="rotor1", meta={"fault_onset_s": 1.0})
    w = f.window_array(0.5, 0.25)
    L, S = 50, 25
    assert len(w) == (250 - L) // S + 1 == 9 and w.y.shape == (9, L, 3) and w.u.shape == (9, L, 4)
    for i in range(len(w)):
        np.testing.assert_array_equal(w.y[i], f.y[i * S : i * S + L])
        assert w.t_start[i] == f.t[i * S] and w.t_end[i] == f.t[i * S + L - 1]
    # a window is faulty as soon as it ends at or after the onset
    assert w.labels == [HEALTHY if te < 1.0 else "rotor1" for te in w.t_end]
    assert w.labels.count(HEALTHY) == 3
    assert [x.n_samples for x in f.windows(0.5, 0.25)] == [L] * 9
    # iterating gives the same per-window truth as the array form
    assert [x.label for x in f.windows(0.5, 0.25)] == w.labels == [x.label for x in w]


def test_batch_of_is_one_window_as_views_with_its_truth():
    f = _flight(n=250, fs=100.0, label="rotor1", meta={"fault_onset_s": 1.0})
    w = f.window_array(0.5, 0.25)
    for i in (0, 4, len(w) - 1):
        one = w.batch_of(i)
        assert len(one) == 1 and one.labels == [w.labels[i]] and one.fs == w.fs
        np.testing.assert_array_equal(one.y[0], w.y[i])
        np.testing.assert_array_equal(one.u[0], w.u[i])
        assert one.t_start[0] == w.t_start[i] and one.t_end[0] == w.t_end[i]
        assert np.shares_memory(one.y, w.y)  # a view, not a copy


def test_windows_require_uniform_sampling_and_a_sample():
    t = np.r_[np.arange(10) * 0.1, 2.0 + np.arange(10) * 0.1]
    with pytest.raises(FlightDataError, match="not uniformly sampled.*resample"):
        Flight(t, np.zeros(20)).window_array(0.5)
    with pytest.raises(FlightDataError, match="fewer than one sample"):
        _flight().window_array(0.001)


def test_windows_stack_and_errors():
    f = _flight(n=300)
    w = Windows.stack(list(f.windows(1.0)))
    np.testing.assert_array_equal(w.y, f.window_array(1.0).y)
    with pytest.raises(FlightDataError, match="differ in length"):
        Windows.stack([f.window_array(1.0), f.window_array(0.5)])
    with pytest.raises(FlightDataError, match="no windows"):
        Windows.stack([])


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(1, 400),
    fs=st.sampled_from([1.0, 10.0, 24.9, 100.0, 200.0]),
    L=st.integers(1, 120),
    S=st.integers(1, 120),
    t0=st.floats(-100, 1000),
)
def test_windows_edge_cases(n, fs, L, S, t0):
    t = t0 + np.arange(n) / fs
    y = np.arange(n, dtype=float)[:, None] * [1.0, -1.0]
    f = Flight(t, y, fs=fs)
    w = f.window_array(L / fs, S / fs)
    W = 0 if n < L else (n - L) // S + 1
    assert len(w) == W and w.y.shape == (W, L, 2) and w.u.shape == (W, L, 0)
    it = list(f.windows(L / fs, S / fs))
    assert len(it) == W
    for i, x in enumerate(it):
        # window i covers samples i*S .. i*S + L - 1, and no window runs past the end
        np.testing.assert_array_equal(x.y[:, 0], np.arange(i * S, i * S + L))
        np.testing.assert_array_equal(w.y[i], x.y)
        assert w.t_start[i] == t[i * S] and w.t_end[i] == t[i * S + L - 1]
    if W:
        assert (W - 1) * S + L <= n < W * S + L


# ------------------------------------------------------------------ select / pandas
def test_select_reorders_and_keeps_units():
    f = _flight(y_names=["p", "q", "r"], y_units=["a", "b", "c"])
    g = f.select(y=["r", "p"], u=["u3"])
    assert g.y_names == ["r", "p"] and g.y_units == ["c", "a"] and g.u_names == ["u3"]
    np.testing.assert_array_equal(g.y, f.y[:, [2, 0]])
    np.testing.assert_array_equal(g.u[:, 0], f.u[:, 3])


def test_select_unknown_lists_channels_sorted():
    f = _flight(y_names=["r", "p", "q"])
    with pytest.raises(
        FlightDataError, match=r"no y channel\(s\) \['x'\]; its y channels are \['p', 'q', 'r'\]"
    ):
        f.select(y=["x"])


def test_pandas_round_trip_is_exact():
    f = _flight(
        y_names=["p", "q", "r"],
        y_units=["rad/s"] * 3,
        u_units=["us"] * 4,
        label="healthy",
        meta={"airframe": "mambo", "trim": [1.0, 2.0]},
    )
    df = f.to_pandas()
    assert list(df.columns) == ["t", "p", "q", "r", "u0", "u1", "u2", "u3"]
    g = Flight.from_pandas(df)
    for k in ("t", "y", "u"):
        np.testing.assert_array_equal(getattr(g, k), getattr(f, k))
    assert (g.y_units, g.u_units, g.label, g.meta, g.fs) == (
        f.y_units,
        f.u_units,
        f.label,
        f.meta,
        f.fs,
    )
    h = Flight.from_pandas(df.copy(), y=["q"], u=[], label="x")
    assert h.y_names == ["q"] and h.n == 0 and h.label == "x"
    df.attrs = {}
    with pytest.raises(FlightDataError, match="pass y="):
        Flight.from_pandas(df)
    with pytest.raises(FlightDataError, match=r"no column\(s\) \['zz'\]"):
        Flight.from_pandas(df, y=["zz"])


def test_to_pandas_rejects_channel_named_t():
    f = Flight(np.arange(3.0), np.zeros(3), y_names=["t"])
    with pytest.raises(FlightDataError, match="named 't'"):
        f.to_pandas()


def test_airborne_after_select_dropped_the_motor_channels_says_what_to_do():
    t = np.arange(0.0, 5.0, 0.01)
    u = np.column_stack([np.full_like(t, 1500.0), np.full_like(t, 1500.0), t])
    f = Flight(
        t,
        np.zeros((t.size, 1)),
        u,
        u_names=["C1", "C2", "thr"],
        meta={"motor_channels": ["C1", "C2"], "airborne_threshold": 1400.0},
    )
    assert f.airborne().duration_s == pytest.approx(f.duration_s)
    with pytest.raises(FlightDataError, match=r"motor channels \['C1', 'C2'\].*select\(\)"):
        f.select(u=["thr"]).airborne()


def test_log_is_the_file_shared_by_the_segments_of_one_log():
    """Flight.log, the unit of leave-one-log-out folds (runner and inner CV alike)."""
    read = _flight(meta={"source": "/data/E8_log00.bin", "name": "E8_log00#1"})
    assert read.log == "/data/E8_log00.bin"
    assert read.replace(meta={**read.meta, "log": "crazypad/E8_log00.bin"}).log == (
        "crazypad/E8_log00.bin"
    )
    sim = _flight(meta={"source": "simulate", "format": "simulated", "name": "hexa_03"})
    assert sim.log == "hexa_03"  # every simulated flight its own group
    assert _flight(meta={"name": "built"}).log == "built"
