"""One common check suite over every Detector subclass (as scikit-learn's estimator checks).

To add a detector, append a ``Case`` to ``CASES``: a name and a factory
``make(data) -> (detector, healthy_flights, faulty_flights)`` building an *unfitted*
detector from the shared ``data`` fixture (a known VARX, healthy and faulty simulated
flights of 3 outputs and 4 inputs at 100 Hz, labels ``"healthy"``, ``"rotor1"``,
``"rotor2"``). Every check then runs on it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from _detect_helpers import simulate_flight
from sklearn.base import clone

from detect import (
    ChiSquareDetector,
    CUSUMDetector,
    Detector,
    KalmanInnovationDetector,
    MultipleModelDetector,
    SPRTDetector,
    WindowStatsDetector,
)
from flightdata import HEALTHY, NotFittedError
from sysid import VARX


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[dict[str, Any]], tuple[Detector, list, list]]


def _stat(cls, **kw):
    def make(d):
        return cls(d["model"], **kw), d["healthy"], d["faulty"]

    return make


CASES = [
    Case("chi2-nis", _stat(ChiSquareDetector)),
    Case("chi2-mean-empirical", _stat(ChiSquareDetector, mode="mean", threshold="empirical")),
    Case("sprt-variance", _stat(SPRTDetector, k=1.5)),
    Case(
        "sprt-mean-empirical",
        _stat(SPRTDetector, mode="mean", shift=[0.4, 0.0, 0.0], threshold="empirical"),
    ),
    Case("cusum-variance", _stat(CUSUMDetector, arl0=300.0, k=1.5)),
    Case("cusum-mean-empirical", _stat(CUSUMDetector, mode="mean", threshold="empirical")),
    Case("kalman", _stat(KalmanInnovationDetector)),
    Case("multiple-model", _stat(MultipleModelDetector)),
    Case("window-stats", lambda d: (WindowStatsDetector(1.0), d["healthy"], d["faulty"])),
]


@pytest.fixture(scope="module")
def data():
    healthy = [simulate_flight(25.0, 100.0, seed=900 + k) for k in range(2)]
    faulty = [
        simulate_flight(12.0, 100.0, seed=910, input_gain=[0.3, 1, 1, 1], label="rotor1"),
        simulate_flight(12.0, 100.0, seed=911, mean_shift=[0.3, 0, 0], label="rotor2"),
    ]
    probe = simulate_flight(
        8.0,
        100.0,
        seed=920,
        noise_scale=1.3,
        mean_shift=[0.3, 0, 0],
        onset_s=4.0,
        label="rotor1",
    ).window_array(1.0)
    return {
        "model": VARX(2, 2).fit(healthy[:1]),
        "healthy": healthy,
        "faulty": faulty,
        "probe": probe,
    }


@pytest.fixture(params=CASES, ids=[c.name for c in CASES])
def case(request, data):
    return request.param.make(data)


def _same(a, b) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9, abs=1e-12)


def _assert_same_decisions(xs, ys):
    assert len(xs) == len(ys)
    for x, y in zip(xs, ys):
        assert x.label == y.label
        for f in ("statistic", "threshold", "p_value", "score"):
            assert _same(getattr(x, f), getattr(y, f)), f


def test_is_a_detector_with_params(case):
    det, _, _ = case
    assert isinstance(det, Detector)
    params = det.get_params(deep=False)
    assert det.set_params(**params) is det
    assert det.get_params(deep=False).keys() == params.keys()
    assert repr(det).startswith(type(det).__name__ + "(")


def test_not_fitted_before_fit(case, data):
    det, _, _ = case
    with pytest.raises(NotFittedError):
        det.decide_batch(data["probe"])
    with pytest.raises(NotFittedError):
        det.decide(data["probe"][0])


def test_fit_returns_self_and_classes(case, data):
    det, healthy, faulty = case
    assert det.fit(healthy, faulty) is det
    assert det.classes_[0] == HEALTHY
    det.reset()
    for d in det.decide_batch(data["probe"]):
        assert d.label in det.classes_
        assert isinstance(d.statistic, float)


def test_clone_is_unfitted_with_same_params(case, data):
    det, healthy, faulty = case
    det.fit(healthy, faulty)
    c = clone(det)
    assert type(c) is type(det)
    p, q = c.get_params(deep=False), det.get_params(deep=False)
    assert p.keys() == q.keys()
    for k in p:
        assert p[k] is q[k] or p[k] == q[k]
    with pytest.raises(NotFittedError):
        c.decide_batch(data["probe"])


def test_decide_equals_decide_batch(case, data):
    det, healthy, faulty = case
    det.fit(healthy, faulty)
    probe = data["probe"]
    det.reset()
    batch = det.decide_batch(probe)
    det.reset()
    one = [det.decide(probe[i]) for i in range(len(probe))]
    _assert_same_decisions(batch, one)


def test_deterministic_refit(case, data):
    det, healthy, faulty = case
    det.fit(healthy, faulty)
    det.reset()
    a = det.decide_batch(data["probe"])
    det2 = clone(det).fit(healthy, faulty)
    det2.reset()
    _assert_same_decisions(a, det2.decide_batch(data["probe"]))


def test_detects_the_probe_fault(case, data):
    det, healthy, faulty = case
    det.fit(healthy, faulty)
    det.reset()
    probe = data["probe"]
    labels = np.array([d.label for d in det.decide_batch(probe)])
    truth = np.array(probe.labels)
    # the last windows hold a 30 % noise increase and a mean shift; every detector flags
    assert (labels[truth != HEALTHY] != HEALTHY).any()
