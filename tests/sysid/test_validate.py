"""validate(): band, binomial limits, variance ratio, verdicts on correct and wrong models."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from threadpoolctl import threadpool_limits

from flightdata import Flight
from sysid import VARX, IdentificationError, ValidationResult, select_order, validate


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


B = np.array([[1.0, 0.5], [-0.3, 0.8]])


def sim(N, seed, gain=1.0):
    """y[t] = 0.5 y[t-1] + B diag(gain, 1) u[t-1] + e[t]; gain < 1 is a 'rotor loss'."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((N, 2))
    y = np.zeros((N, 2))
    e = 0.1 * rng.standard_normal((N, 2))
    for t in range(1, N):
        y[t] = 0.5 * y[t - 1] + B @ (u[t - 1] * [gain, 1.0]) + e[t]
    return Flight(np.arange(N) / 100.0, y, u, y_names=["p", "q"], u_names=["m1", "m2"])


@pytest.fixture(scope="module")
def model():
    return VARX(1, 1, 1).fit(sim(2000, 0))


def test_fields_follow_their_definitions(model):
    f = sim(1500, 1)
    r = validate(model, f, max_lag=10, alpha=0.05)
    assert isinstance(r, ValidationResult)
    N = 1500 - model.max_lag_
    assert r.n_obs == N
    assert r.band == pytest.approx(1.959964 / np.sqrt(N), rel=1e-6)
    assert r.acf.shape == (11, 2, 2) and r.ccf_input.shape == (11, 2, 2)
    assert r.frac_outside == pytest.approx(np.mean(np.abs(r.acf[1:]) > r.band))
    assert r.outside_limit == stats.binom.ppf(0.95, 40, 0.05) / 40
    e = model.residuals(f)
    vr = np.mean(np.einsum("ti,ij,tj->t", e, np.linalg.inv(model.sigma_), e)) / 2
    assert r.variance_ratio == pytest.approx(vr)
    frame = r.to_frame()
    assert list(frame["check"]) == [
        "band",
        "input_band",
        "input_test",
        "ljung_box",
        "portmanteau",
        "variance",
    ]
    assert r.summary() == validate(model, f, max_lag=10).summary()


def test_correct_model_passes_on_fresh_flight(model):
    r = validate(model, sim(2000, 2), require=("band", "input_band", "variance"))
    assert r.passed and r.decision == "pass" and not r.reasons
    assert r.variance_ratio == pytest.approx(1.0, abs=0.15)


def test_strict_false_fail_rate_is_controlled(model):
    # band + input_band each fail white residuals with probability <= ~alpha
    R = 40
    fails = sum(
        not validate(model, sim(800, 100 + s), require=("band", "input_band")).passed
        for s in range(R)
    )
    assert fails <= stats.binom.ppf(0.999, R, 0.10)


def test_wrong_model_fails_with_reasons(model):
    r = validate(model, sim(2000, 3, gain=0.5), require=("band", "input_band", "variance"))
    assert not r.passed
    assert not r.checks["input_test"]
    assert any("residual-input" in s or "variance" in s for s in r.reasons)
    # a model without the input lag leaves the input in the residuals
    r2 = validate(VARX(1).fit(sim(2000, 0)), sim(2000, 4), require=("input_test",))
    assert not r2.passed and "correlate with inputs" in r2.reasons[0]


def test_several_flights_are_pooled(model):
    fl = [sim(600, 5), sim(700, 6)]
    r = validate(model, fl, max_lag=8)
    assert r.n_obs == 600 + 700 - 2 * model.max_lag_


def test_bad_arguments(model):
    with pytest.raises(IdentificationError, match="'require'"):
        validate(model, sim(300, 1), require=("whiteness",))
    with pytest.raises(IdentificationError, match="'alpha'"):
        validate(model, sim(300, 1), alpha=1.5)
    with pytest.raises(IdentificationError, match="too few for max_lag"):
        validate(model, sim(15, 1), max_lag=20)
    with pytest.raises(AttributeError, match="not fitted"):
        validate(VARX(1), sim(300, 1))


@pytest.mark.slow
def test_mambo_selected_model_passes_healthy_and_fails_20pct_fault():
    scenarios = pytest.importorskip("flightdata.sim.scenarios")
    fl = scenarios.mambo(seed=0, quick=True)
    healthy = [f for f in fl if f.label == "healthy"]
    train = [scenarios.healthy_segment(f) for f in healthy if f.meta["split"] == "train"]
    unseen = [scenarios.healthy_segment(f) for f in healthy if f.meta["split"] == "test"]
    fault20 = [scenarios.fault_segment(f) for f in fl if f.meta.get("severity") == 0.2]
    assert train and unseen and fault20
    sel = select_order(train, na=range(1, 11), nb=range(1, 11), nk=[0, 1], progress=False)
    model = VARX(*sel.order).fit(train)
    ok = validate(model, unseen[0])
    bad = validate(model, fault20[0])
    assert ok.passed, ok.summary()
    assert not bad.passed and bad.reasons
    assert bad.variance_ratio > 10 * ok.variance_ratio
