"""Window feature blocks: the rate-increment spread ``d_spread`` against numpy and a closed
form, its blindness to a constant trim, and a learner on it telling a vibrating rotor from
a new constant trim that the trim features call faulty."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread  # noqa: F401

from detect._motor_inputs import InputMap
from detect._window_blocks import WINDOW_FEATURES, window_features
from flightdata import Flight

FS = 100.0
PWM = InputMap(1000.0, 2000.0)


def _flight(
    seed, *, trim=(0, 0, 0, 0), y_offset=0.0, vib=0.0, f_vib=23.0, label="healthy", T=30.0
):
    """Motor PWM around 1500 us plus a per-motor ``trim`` (us); body rates white noise
    (sd 1) plus a constant ``y_offset`` and a sinusoid of amplitude ``vib`` at ``f_vib``
    Hz (an unbalanced rotor's aliased vibration); 100 Hz, ArduPilot PWM range."""
    rng = np.random.default_rng(seed)
    N = int(T * FS)
    t = np.arange(N) / FS
    u = 1500.0 + np.asarray(trim, float) + 8.0 * rng.standard_normal((N, 4))
    y = rng.standard_normal((N, 3)) + y_offset
    y += vib * np.sin(2 * np.pi * f_vib * t[:, None] + rng.uniform(0, 2 * np.pi, 3))
    return Flight(t, y, u, label=label, meta={"rc_range": [1000.0, 2000.0]})


def test_d_spread_is_a_known_block():
    assert "d_spread" in WINDOW_FEATURES


def test_d_spread_matches_numpy():
    f = _flight(1, T=3.0, vib=0.5)
    X = window_features(f.window_array(1.0), ("trim", "d_spread"), PWM)
    assert X.shape == (3, 4 + 3)
    for i in range(3):
        y = f.y[i * 100 : (i + 1) * 100]
        inc = y[1:] - y[:-1]  # increments within the window, 99 of them
        ref = np.log(np.sqrt(((inc - inc.mean(0)) ** 2).mean(0)))
        np.testing.assert_allclose(X[i, 4:], ref, rtol=1e-9)


def test_d_spread_is_blind_to_a_constant_trim():
    # the same noise draw, with and without a session's constant trim in y and in u
    a = _flight(2, T=5.0).window_array(1.0)
    b = _flight(2, T=5.0, trim=(25, -5, 0, 0), y_offset=0.3).window_array(1.0)
    Xa = window_features(a, ("d_spread", "trim"), PWM)
    Xb = window_features(b, ("d_spread", "trim"), PWM)
    np.testing.assert_allclose(Xa[:, :3], Xb[:, :3], rtol=0, atol=1e-12)
    # the trim block does move: motor 1 sits (25 - 5) us above the 4-motor mean
    np.testing.assert_allclose(Xb[:, 3] - Xa[:, 3], 0.020, atol=1e-12)


def test_d_spread_against_the_closed_form_of_a_sinusoid_in_noise():
    # var(dy) = 2 sigma^2 + 2 a^2 sin^2(pi f / fs) for white noise (sigma) plus a sinusoid
    a, f_vib = 2.0, 23.0
    f = _flight(3, T=100.0, vib=a, f_vib=f_vib)
    X = window_features(f.window_array(100.0), ("d_spread",), PWM)[0]
    v_noise, v_sin = 2.0, 2 * a**2 * np.sin(np.pi * f_vib / FS) ** 2
    expect = 0.5 * np.log(v_noise + v_sin)
    # sd of the sample variance of N increments: the noise part is MA(1) (rho_1 = -1/2),
    # var = 3 v_noise^2 / N; the noise-sinusoid cross term adds 4 g v_noise v_sin / N, g
    # the noise increments' spectrum at f_vib over its mean (2 sin^2(pi f / fs)); the
    # log-sd moves by half the relative sd; 4 sd
    N, g = 10_000, 2 * np.sin(np.pi * f_vib / FS) ** 2
    rel = np.sqrt((3 * v_noise**2 + 4 * g * v_noise * v_sin) / N) / (v_noise + v_sin)
    np.testing.assert_allclose(X, expect, atol=4 * 0.5 * rel)


def test_learner_on_d_spread_tells_vibration_from_a_new_constant_trim():
    from detect import WindowFeaturesDetector

    healthy = [_flight(10), _flight(11, trim=(0, 6, 0, 0), y_offset=0.1)]
    # the training fault: an unbalanced, weak rotor 1 (vibration and a 15 us trim)
    faulty = [_flight(s, trim=(15, 0, 0, 0), vib=2.0, label="rotor1") for s in (12, 13)]
    # a new session: a larger constant trim (a CoG offset), no vibration
    new_trim = _flight(14, trim=(25, 0, 0, 0), y_offset=-0.2).window_array(1.0)
    vibrating = _flight(15, vib=2.0).window_array(1.0)
    kw = dict(classifier="logistic")

    def share(det, w, label):
        return np.mean([d.label == label for d in det.decide_batch(w)])

    inc = WindowFeaturesDetector(1.0, features=("d_spread",), **kw).fit(healthy, faulty)
    assert share(inc, new_trim, "healthy") > 0.9
    assert share(inc, vibrating, "rotor1") > 0.9
    trim = WindowFeaturesDetector(1.0, features=("trim",), **kw).fit(healthy, faulty)
    assert share(trim, new_trim, "rotor1") > 0.9  # what the trims alone conclude
    assert share(trim, vibrating, "healthy") > 0.9


def test_default_features_stay_the_trims_collective_and_command_activity():
    from detect import WindowFeaturesDetector

    # d_spread is an option (its Notes give the study numbers), not the default
    assert WindowFeaturesDetector().features == ("trim", "level", "u_spread")


@pytest.mark.parametrize("name", ["d_spread", "spread"])
def test_rate_blocks_have_one_column_per_output(name):
    w = _flight(4, T=2.0).window_array(1.0)
    assert window_features(w, (name,), PWM).shape == (2, 3)
