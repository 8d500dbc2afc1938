"""Every detector with a nominal false-alarm rate keeps it, WITH ITS DEFAULTS, on unseen
healthy flights (issue 14, case 4).

Data: flights simulated from a known VARX (tests/detect/_detect_helpers.py), fixed seeds:
two 100 s healthy flights to fit the model (an unfitted ``VARX(2, 2)``, fitted by each
detector's ``fit``: the one model rule) and calibrate, one faulty flight for the
detectors that need fault classes, and four unseen 100 s healthy flights monitored in the
default 1 s windows (400 windows). The count of alarmed windows is compared with the
99.9 % two-sided interval of Binomial(400, alpha) (scipy.stats.binom); CUSUM, whose
default is calibrated per sample (``arl0``), with that of Binomial(samples, 1 / arl0).

Measured here (2-core box): chi2 27, chi2_mean 19, sprt 23, kalman 27, multiple_model 27,
motor_balance 10 alarmed windows of 400 (interval [7, 36]); cusum 35 alarms over 39 200
tested samples (interval [20, 61]; 32 of 400 windows).
"""

from __future__ import annotations

import inspect

import pytest
from _detect_helpers import one_blas_thread, simulate_flight  # noqa: F401
from scipy import stats

from detect import monitor, registry
from sysid import VARX

#: Detectors whose defaults state a false-alarm rate: (unit, rate).
NOMINAL = {
    "chi2": ("window", 0.05),
    "chi2_mean": ("window", 0.05),
    "sprt": ("window", 0.05),
    "kalman": ("window", 0.05),
    "multiple_model": ("window", 0.05),
    "motor_balance": ("window", 0.05),
    "cusum": ("sample", 1.0 / 1000.0),
}

#: Detectors without a nominal rate with their defaults (learned classifiers decide by the
#: most probable class; window_features has alpha=None by default).
NO_NOMINAL = {
    "window_stats",
    "window_features",
    "tsnn",
    "tsnn_signal",
    "tsnn_improved",
    "wavelet_lstm",
    "bp",
}

LEVEL = 0.999


@pytest.fixture(scope="module")
def flights():
    train = [simulate_flight(100.0, 100.0, seed=800 + k) for k in range(2)]
    faulty = [simulate_flight(30.0, 100.0, seed=810, mean_shift=[0.4, 0, 0], label="rotor1")]
    unseen = [simulate_flight(100.0, 100.0, seed=820 + k) for k in range(4)]
    return train, faulty, unseen


def test_every_registry_detector_is_classified():
    assert set(NOMINAL) | NO_NOMINAL == set(registry.DETECTORS)
    assert not set(NOMINAL) & NO_NOMINAL


@pytest.mark.parametrize("name", sorted(NOMINAL))
def test_default_false_alarms_inside_the_binomial_interval(name, flights):
    train, faulty, unseen = flights
    entry = registry.get(name)
    det = entry.build(VARX(2, 2)) if entry.needs_model else entry.build()
    unit, rate = NOMINAL[name]
    defaults = {k: p.default for k, p in inspect.signature(entry.cls.__init__).parameters.items()}
    if unit == "window":
        assert defaults["alpha"] == rate
    else:
        assert 1.0 / defaults["arl0"] == rate
    det.fit(train, faulty)
    timelines = [monitor(det, f) for f in unseen]
    n = sum(len(tl) for tl in timelines)
    alarmed = sum(int((tl.decision != "healthy").sum()) for tl in timelines)
    assert n == 400
    if unit == "sample":
        # alarms per tested residual sample: each 1 s window tests its 100 - p samples
        alarms, samples = 0, 0
        for f in unseen:
            det.reset()
            for d in det.decide_batch(f.window_array(1.0)):
                alarms += len(d.extras["alarms"])
                samples += 100 - det.max_lag_
        n, alarmed = samples, alarms
    lo, hi = stats.binom.interval(LEVEL, n, rate)
    assert lo <= alarmed <= hi, f"{name}: {alarmed} of {n}, interval [{lo}, {hi}]"
