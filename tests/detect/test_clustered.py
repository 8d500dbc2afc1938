"""detect._clustered: flight-aware intervals (design effect) and the paired sign-flip test.

References: Wilson intervals from statsmodels (``proportion_confint``), the sign-flip
null distribution by brute-force enumeration of every sign pattern (itertools).
"""

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import chi2
from statsmodels.stats.proportion import proportion_confint

from detect.metrics import (
    clustered_rate,
    paired_comparison,
    paired_flight_test,
    timeline_metrics,
    wilson_interval,
)
from flightdata import DetectionError


def wilson_sm(k, n):
    lo, hi = proportion_confint(k, n, alpha=0.05, method="wilson")
    return 100 * lo, 100 * hi


@pytest.mark.parametrize("k", [0, 1, 3, 8])
def test_perfectly_correlated_windows_give_the_flight_level_interval(k):
    # 8 flights of 40 windows, every window of a flight decided alike: the information is
    # that of 8 flights, so the interval is statsmodels' Wilson interval on k of 8 flights
    F, m = 8, 40
    ok = np.repeat(np.arange(F) < k, m)
    flights = np.repeat([f"f{i}" for i in range(F)], m)
    r = clustered_rate(ok, flights)
    assert r.n_eff == pytest.approx(F)
    assert (r.lo, r.hi) == pytest.approx(wilson_sm(k, F), abs=1e-9)
    assert r.rate == pytest.approx(100 * k / F)
    # Wilson on the 320 windows would be far narrower
    lo_w, hi_w = wilson_interval(k * m, F * m)
    if 0 < k < F:
        assert hi_w - lo_w < 0.5 * (r.hi - r.lo)


def test_independent_windows_agree_with_wilson_on_windows():
    # 200 flights of 25 independent windows (p = 0.3): deff ~ 1. deff is floored at 1, so
    # the interval is never narrower than Wilson's; and v / v_srs ~ chi2(F-1)/(F-1) under
    # independence, so its width is at most sqrt of the 99.9 % quantile of that ratio
    rng = np.random.default_rng(0)
    F, m = 200, 25
    ok = rng.random(F * m) < 0.3
    flights = np.repeat(np.arange(F), m)
    r = clustered_rate(ok, flights)
    lo_w, hi_w = wilson_sm(int(ok.sum()), F * m)
    ratio = (r.hi - r.lo) / (hi_w - lo_w)
    assert 1.0 <= ratio <= math.sqrt(chi2.ppf(0.999, F - 1) / (F - 1))
    assert r.lo == pytest.approx(lo_w, abs=0.15 * (hi_w - lo_w))
    assert r.hi == pytest.approx(hi_w, abs=0.15 * (hi_w - lo_w))


def test_coverage_with_flight_effects():
    # 10 flights of 50 windows, each flight with its own rate ~ Beta(2, 5) (mean 2/7):
    # the clustered interval keeps near its 95 % while Wilson on windows covers about half.
    # 400 replicates: binomial sd of a coverage near 0.9 is 0.015, the bounds are >= 3 sd
    rng = np.random.default_rng(0)
    R, F, m, truth = 400, 10, 50, 100 * 2 / 7
    g = np.repeat(np.arange(F), m)
    hits_c = hits_w = 0
    for _ in range(R):
        p = rng.beta(2, 5, size=F)
        y = (rng.random((F, m)) < p[:, None]).ravel()
        c = clustered_rate(y, g)
        lo, hi = wilson_interval(int(y.sum()), y.size)
        hits_c += c.lo <= truth <= c.hi
        hits_w += lo <= truth <= hi
    assert hits_c / R >= 0.85
    assert hits_w / R <= 0.65


def test_one_flight_is_the_worst_case():
    # the between-flight variance needs two flights: one flight counts as one trial
    r = clustered_rate([1, 0, 0, 0] * 10, ["only"] * 40)
    assert r.n_eff == pytest.approx(1.0)
    lo, hi = wilson_sm(0.25, 1)
    assert (r.lo, r.hi) == pytest.approx((lo, hi))


def test_clustered_rate_refuses_mismatched_lengths():
    with pytest.raises(DetectionError, match="one flight label per window"):
        clustered_rate([1, 0], ["a"])
    assert math.isnan(clustered_rate([], []).lo)


def brute_force_p(d):
    d = np.asarray(d)
    obs = abs(d.sum())
    pats = np.array(list(itertools.product([-1, 1], repeat=d.size)))
    return float(np.mean(np.abs(pats @ d) >= obs))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sign_flip_p_matches_enumeration(seed):
    rng = np.random.default_rng(seed)
    F, m = 9, 30
    flights = np.repeat(np.arange(F), m)
    a = rng.random(F * m) < 0.8
    b = rng.random(F * m) < rng.uniform(0.6, 0.8, size=F).repeat(m)
    d = np.bincount(flights, weights=a.astype(int) - b.astype(int)).astype(int)
    t = paired_flight_test(a, b, flights)
    assert t.p_value == pytest.approx(brute_force_p(d), abs=1e-12)
    assert t.statistic == pytest.approx(100 * (a.mean() - b.mean()))
    assert t.a_better == int(np.sum(d > 0)) and t.b_better == int(np.sum(d < 0))


def test_sign_flip_needs_flights_not_windows():
    # a better on every window of both flights: 2 flights cannot give p < 0.5
    flights = np.repeat(["f1", "f2"], 500)
    t = paired_flight_test(np.ones(1000), np.zeros(1000), flights)
    assert t.p_value == pytest.approx(0.5)
    assert t.decision == "do not reject" and not t.significant
    # ten flights all favouring a: p = 2 / 2^10
    flights = np.repeat(np.arange(10), 5)
    t = paired_flight_test(np.ones(50), np.zeros(50), flights)
    assert t.p_value == pytest.approx(2 / 1024)
    assert t.significant
    # identical outcomes: p = 1
    assert paired_flight_test([1, 0], [1, 0], ["a", "b"]).p_value == 1.0
    with pytest.raises(DetectionError, match="same windows"):
        paired_flight_test([1, 0], [1], ["a", "b"])


def _timeline(decisions, truth, flights):
    return pd.DataFrame(
        {
            "flight": flights,
            "t_end": np.tile(np.arange(1.0, 5.0), len(decisions) // 4),
            "decision": decisions,
            "truth": truth,
        }
    )


class _F:
    def __init__(self, name, label):
        self.name, self.label, self.meta, self.t = name, label, {}, np.array([0.0])


def test_timeline_metrics_per_flight_rates_and_paired_comparison():
    # three healthy flights (one with one false alarm), two cut flights (one never detected)
    names = ["h1"] * 4 + ["h2"] * 4 + ["h3"] * 4 + ["c1"] * 4 + ["c2"] * 4
    truth = ["healthy"] * 12 + ["cut"] * 8
    dec = ["healthy"] * 5 + ["fault"] + ["healthy"] * 6 + ["fault"] * 4 + ["healthy"] * 4
    labels = {"h1": "healthy", "h2": "healthy", "h3": "healthy", "c1": "cut", "c2": "cut"}
    flights = [_F(n, lab) for n, lab in labels.items()]
    m, _ = timeline_metrics(_timeline(dec, truth, names), flights)
    assert m["flight_false_alarm"] == pytest.approx(100 / 3)
    assert (m["flight_false_alarm_lo"], m["flight_false_alarm_hi"]) == pytest.approx(
        wilson_sm(1, 3)
    )
    assert m["flight_detected"] == pytest.approx(50.0) and m["flight_detected_n"] == 2
    assert m["healthy_flights"] == 3 and m["false_alarm_flights"] == 3
    # accuracy: 15 of 20 windows; its interval is the clustered one, not Wilson on windows
    right = np.where(np.array(dec) == "fault", "cut", np.array(dec)) == np.array(truth)
    r = clustered_rate(right, names)
    assert m["accuracy"] == pytest.approx(75.0)
    assert (m["accuracy_lo"], m["accuracy_hi"]) == pytest.approx((r.lo, r.hi))
    assert m["accuracy_hi"] - m["accuracy_lo"] > np.subtract(*wilson_sm(15, 20)[::-1])
    # paired with an always-healthy detector: better on c1 only, worse on h2
    base = _timeline(["healthy"] * 20, truth, names)
    t = paired_comparison(_timeline(dec, truth, names), base)
    assert (t.a_better, t.b_better) == (1, 1)
    assert t.statistic == pytest.approx(100 * (15 - 12) / 20)
    assert t.p_value == pytest.approx(brute_force_p([4, -1]))
