"""detect.registry and the one healthy-model rule of the model-based detectors.

The rule (detect/_base.py): a fitted VARX is used as it is; an unfitted one is fitted by
the detector's ``fit`` on the healthy flights. Each check compares a detector built on an
unfitted VARX with the same detector built on ``VARX(...).fit(healthy)`` by hand.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight  # noqa: F401

from detect import TSNNDetector, registry
from flightdata import ConfigError, DetectionError, NotFittedError
from sysid import VARX

pytestmark = pytest.mark.filterwarnings("ignore::flightdata.ConvergenceWarning")

#: Small parameters per registry name, so each fit takes well under a second.
_SMALL = {
    "cusum": {"arl0": 300.0},
    "tsnn": {"max_lag": 3, "hidden": 2, "n_restarts": 1, "max_iter": 10, "cross_fit": False},
    "tsnn_signal": {"max_lag": 3, "hidden": 2, "n_restarts": 1, "max_iter": 10},
}

MODEL_BASED = sorted(k for k, e in registry.DETECTORS.items() if e.needs_model)


@pytest.fixture(scope="module")
def flights():
    healthy = [simulate_flight(12.0, 100.0, seed=700 + k) for k in range(2)]
    faulty = [simulate_flight(8.0, 100.0, seed=710, mean_shift=[0.4, 0, 0], label="rotor1")]
    probe = simulate_flight(6.0, 100.0, seed=720, noise_scale=1.3, label="rotor1")
    return healthy, faulty, probe.window_array(1.0)


@pytest.mark.parametrize("name", sorted(registry.DETECTORS))
def test_needs_model_matches_the_first_constructor_parameter(name):
    entry = registry.DETECTORS[name]
    params = [p for p in inspect.signature(entry.cls.__init__).parameters if p != "self"]
    assert (params[0] == "model") is entry.needs_model
    assert ("model" in params) is entry.needs_model


def test_unknown_name_lists_the_sorted_names():
    with pytest.raises(ConfigError, match=r"\['bp', 'chi2', 'chi2_mean'"):
        registry.get("chi3")


def test_tsnn_takes_the_model_positionally_as_design_writes_it():
    model = VARX(4, 4, 0)
    det = TSNNDetector(model, max_lag=20, hidden=8)
    assert det.get_params()["model"] is model
    assert "healthy_model" not in det.get_params()


@pytest.mark.parametrize("name", MODEL_BASED)
def test_unfitted_model_is_fitted_on_the_healthy_flights(name, flights):
    healthy, faulty, probe = flights
    entry = registry.get(name)
    kw = _SMALL.get(name, {})
    unfitted = VARX(2, 2)
    a = entry.build(unfitted, **kw).fit(healthy, faulty)
    # the object passed in stays unfitted; the detector holds a fitted clone
    assert not hasattr(unfitted, "A_")
    assert a.model_ is not unfitted
    by_hand = VARX(2, 2).fit(healthy)
    np.testing.assert_allclose(a.model_.A_, by_hand.A_, rtol=0, atol=1e-12)
    b = entry.build(by_hand, **kw).fit(healthy, faulty)
    assert b.model_ is by_hand  # a fitted model is used as it is
    a.reset()
    b.reset()
    da, db = a.decide_batch(probe), b.decide_batch(probe)
    assert [d.label for d in da] == [d.label for d in db]
    np.testing.assert_allclose(
        [d.statistic for d in da], [d.statistic for d in db], rtol=1e-9, atol=1e-12
    )


@pytest.mark.parametrize("name", MODEL_BASED)
def test_unfitted_model_without_healthy_flights_is_refused(name, flights):
    _, faulty, _ = flights
    det = registry.get(name).build(VARX(2, 2), **_SMALL.get(name, {}))
    with pytest.raises((NotFittedError, DetectionError), match="healthy"):
        det.fit([], faulty)
