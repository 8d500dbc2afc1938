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
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight  # noqa: F401
from sklearn.base import clone

from detect import (
    BPDetector,
    ChiSquareDetector,
    CUSUMDetector,
    Detector,
    KalmanInnovationDetector,
    MultipleModelDetector,
    SPRTDetector,
    TSNNDetector,
    WaveletLSTMDetector,
    WindowStatsDetector,
    monitor,
)
from flightdata import HEALTHY, NotFittedError
from sysid import VARX

# the small learned detectors stop early on purpose
pytestmark = pytest.mark.filterwarnings("ignore::flightdata.ConvergenceWarning")


@pytest.fixture(scope="module", autouse=True)
def _one_torch_thread():
    """The LSTM detector uses torch: one thread on the shared machine."""
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[dict[str, Any]], tuple[Detector, list, list]]
    #: known failures, {test function name: reason}; strict, so a fix makes them fail
    xfail: dict[str, str] = field(default_factory=dict)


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
    # learned detectors of the other issues, kept small
    Case(
        "tsnn",
        lambda d: (
            TSNNDetector(d["model"], max_lag=3, hidden=2, n_restarts=1, max_iter=10),
            d["healthy"],
            d["faulty"],
        ),
    ),
    Case(
        "bp",
        lambda d: (BPDetector(max_epochs=50), d["healthy"], d["faulty"]),
    ),
    Case(
        "wavelet-lstm",
        lambda d: (
            WaveletLSTMDetector(hidden_size=4, max_epochs=5, seq_len=1),
            d["healthy"],
            d["faulty"],
        ),
    ),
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
    reason = request.param.xfail.get(request.node.originalname)
    if reason:
        # a known failure that costs a refit is not run; the cheap ones run, strictly
        run = request.node.originalname != "test_deterministic_refit"
        request.applymarker(pytest.mark.xfail(reason=reason, strict=True, run=run))
    return request.param.make(data)


_FITTED: dict[str, tuple[Detector, list, list]] = {}


@pytest.fixture
def fitted(request, case):
    """The case's detector fitted once per module (the checks below only read it)."""
    name = request.node.callspec.id
    if name not in _FITTED:
        det, healthy, faulty = case
        assert det.fit(healthy, faulty) is det
        _FITTED[name] = (det, healthy, faulty)
    return _FITTED[name]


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


def test_fit_returns_self_and_classes(fitted, data):
    det, _, _ = fitted
    assert det.classes_[0] == HEALTHY
    det.reset()
    for d in det.decide_batch(data["probe"]):
        assert d.label in det.classes_
        assert isinstance(d.statistic, float)


def test_clone_is_unfitted_with_same_params(fitted, data):
    det, _, _ = fitted
    c = clone(det)
    assert type(c) is type(det)
    p, q = c.get_params(deep=False), det.get_params(deep=False)
    assert p.keys() == q.keys()
    for k in p:
        assert p[k] is q[k] or p[k] == q[k]
    with pytest.raises(NotFittedError):
        c.decide_batch(data["probe"])


def test_decide_equals_decide_batch(fitted, data):
    det, _, _ = fitted
    probe = data["probe"]
    det.reset()
    batch = det.decide_batch(probe)
    det.reset()
    one = [det.decide(probe[i]) for i in range(len(probe))]
    _assert_same_decisions(batch, one)


def test_deterministic_refit(fitted, data):
    det, healthy, faulty = fitted
    det.reset()
    a = det.decide_batch(data["probe"])
    det2 = clone(det).fit(healthy, faulty)
    det2.reset()
    _assert_same_decisions(a, det2.decide_batch(data["probe"]))


def test_detects_the_probe_fault(fitted, data):
    det, _, _ = fitted
    det.reset()
    probe = data["probe"]
    labels = np.array([d.label for d in det.decide_batch(probe)])
    truth = np.array(probe.labels)
    # the last windows hold a 30 % noise increase and a mean shift; every detector flags
    assert (labels[truth != HEALTHY] != HEALTHY).any()


def test_permuted_channels_decide_the_same(fitted, data):
    """A flight whose y and u columns are permuted together with their names is reordered
    to the training channels by name: the decisions equal the unpermuted flight's."""
    det, _, _ = fitted
    flight = data["probe"].flight
    permuted = flight.select(y=flight.y_names[::-1], u=flight.u_names[::-1])
    assert permuted.y_names != flight.y_names
    ref, got = monitor(det, flight), monitor(det, permuted)
    assert list(got.decision) == list(ref.decision)
    np.testing.assert_allclose(got.statistic, ref.statistic, rtol=1e-9, atol=1e-12)
