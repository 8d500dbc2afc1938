"""validate(): band, binomial limits, variance ratio, verdicts on correct and wrong models."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy import stats
from threadpoolctl import threadpool_limits

from flightdata import Flight, read_log
from sysid import VARX, IdentificationError, ValidationResult, select_order, validate
from sysid._validate import WHITENESS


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
    assert r.passed and not r.reasons
    assert r.variance_ratio == pytest.approx(1.0, abs=0.15)


def test_white_case_passes_every_criterion(model):
    # the correct model on a fresh simulated flight: white residuals, independent inputs
    r = validate(model, sim(3000, 7))
    crit = r.criteria()
    assert [c.name for c in crit] == [
        "variance",
        "band",
        "input_band",
        "portmanteau",
        "ljung_box",
        "input_test",
    ]
    assert all(c.passed and c.applicable for c in crit), r.summary()
    assert r.verdict == "PASS" and r.decision == "pass" and r.warnings == ()
    lines = r.verdict_lines()
    assert lines[0].startswith("Validation: PASS: every criterion passes")
    assert sum(line.lstrip().startswith("PASS ") for line in lines) == 6
    assert r.verdict_title() == "PASS (all 6 criteria)"


def test_rate_of_non_pass_verdicts_on_white_residuals_is_bounded(model):
    # each of the 6 criteria rejects white residuals with probability <= ~alpha = 0.05,
    # so P(verdict != PASS) <= 0.3 (union bound); 99.9 % binomial upper bound over R seeds
    R = 40
    bad = sum(validate(model, sim(800, 300 + s)).verdict != "PASS" for s in range(R))
    assert bad <= stats.binom.ppf(0.999, R, 0.3)


def test_criteria_values_and_wording_follow_the_fields(model):
    r = validate(model, sim(1500, 1), max_lag=10)
    by = {c.name: c for c in r.criteria()}
    assert by["variance"].value == r.variance_ratio and by["variance"].limit == 3.0
    assert by["band"].value == r.frac_outside and by["band"].limit == r.outside_limit
    assert by["input_band"].value == r.frac_outside_input
    assert by["portmanteau"].value == r.portmanteau.p_value and by["portmanteau"].limit == 0.05
    assert by["ljung_box"].value == r.ljung_box["p_value"].min()
    assert by["ljung_box"].limit == pytest.approx(0.05 / 2)
    assert by["input_test"].value == r.input_test["p_value"].min()
    assert by["input_test"].limit == pytest.approx(0.05 / len(r.input_test))
    assert [c.required for c in r.criteria()] == [True] + [False] * 5
    assert all(c.passed == r.checks[c.name] for c in r.criteria())
    assert r.summary().splitlines()[: len(r.verdict_lines())] == r.verdict_lines()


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
    assert not r.passed and r.verdict == "FAIL" and r.decision == "fail"
    line = r.verdict_line()
    assert line.startswith("Validation: FAIL: ") and "also whiteness failures:" in line
    assert "residual-input p = " in line and r.verdict_title().startswith("FAIL (")
    assert not r.checks["input_test"]
    assert any("residual-input" in s or "variance" in s for s in r.reasons)
    # a model without the input lag leaves the input in the residuals
    r2 = validate(VARX(1).fit(sim(2000, 0)), sim(2000, 4), require=("input_test",))
    assert not r2.passed and "correlate with inputs" in r2.reasons[0]


def test_several_flights_are_pooled(model):
    fl = [sim(600, 5), sim(700, 6)]
    r = validate(model, fl, max_lag=8)
    assert r.n_obs == 600 + 700 - 2 * model.max_lag_


def test_variance_failure_under_strict_is_a_warning(model):
    # strict: the bands decide; a worse-predicted flight with white residuals still warns
    f = sim(2000, 9)
    f2 = Flight(f.t, f.y * 2.0, f.u * 2.0, y_names=f.y_names, u_names=f.u_names)
    r = validate(model, f2, strict=True)
    assert r.require == ("band", "input_band")
    assert not r.checks["variance"]
    assert r.verdict == "PASS-WITH-WARNINGS" and r.warnings == ("variance",), r.summary()
    assert re.search(r"\) pass; failures: variance ratio 4\.\d+ > 3$", r.verdict_line())


def test_model_without_inputs_marks_input_criteria_not_applicable():
    rng = np.random.default_rng(0)
    e = rng.standard_normal((3000, 2))
    y = np.zeros_like(e)
    for t in range(1, 3000):
        y[t] = 0.5 * y[t - 1] + e[t]
    r = validate(VARX(1).fit(y[:2000]), y[2000:])
    by = {c.name: c for c in r.criteria()}
    assert not by["input_band"].applicable and not by["input_test"].applicable
    assert re.search(r"n/a +input band +n/a: the model has no inputs", r.summary())


def test_bad_arguments(model):
    with pytest.raises(IdentificationError, match="not both"):
        validate(model, sim(300, 1), strict=True, require=("variance",))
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


@pytest.mark.realdata
def test_real_hover_good_2_is_never_a_bare_pass(shared_data):
    # issue 14, case 2: the model of good_1, validated on good_2 (fdi identify/validate)
    hover = shared_data / "ardupilot-quad-props" / "hover"
    train = read_log(hover / "good_1.bin").airborne()
    val = read_log(hover / "good_2.bin").airborne()
    sel = select_order(train, na=range(1, 5), nb=range(1, 5), nk=[0, 1], progress=False)
    model = VARX(*sel.order).fit(train)
    r = validate(model, val)
    assert r.passed and r.checks["variance"]  # the default criterion passes ...
    failed = {c.name for c in r.criteria() if not c.passed}
    assert failed == set(WHITENESS)  # ... and every whiteness criterion fails
    assert r.verdict == "PASS-WITH-WARNINGS" and set(r.warnings) == set(WHITENESS)
    text = r.summary()
    assert "Validation: PASS:" not in text and "Validation: PASS " not in text
    line = r.verdict_line()
    assert line.startswith("Validation: PASS-WITH-WARNINGS: variance ratio ")
    for words in ["band ", "input band ", "portmanteau p = ", "Ljung-Box p = "]:
        assert words in line
    assert "residual-input p = " in line
    assert sum(x.lstrip().startswith("FAIL ") for x in r.verdict_lines()) == 5
    assert validate(model, val, strict=True).verdict == "FAIL"
