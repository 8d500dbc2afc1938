"""reports.assessment.runner: the runner, decision metrics against independent references,
determinism, detectors without their prerequisite listed, atomic writes (no partial report)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from _assess_helpers import _A, _B, synth_flight, tiny_assessment, tiny_config, tiny_flights  # noqa: F401
from sklearn.metrics import confusion_matrix
from statsmodels.stats.proportion import proportion_confint

from detect import registry
from detect.metrics import timeline_metrics
from flightdata import Flight
from reports import Assessment, assess

# A known VARX(1, 1, 0): y[t] = A y[t-1] + B u[t] + e[t]; a rotor fault halves B's column 0.


def _timeline(rng: np.random.Generator, n: int = 400) -> tuple[pd.DataFrame, list[Flight]]:
    truth = rng.choice(["healthy", "front", "back"], size=n, p=[0.5, 0.3, 0.2])
    flip = rng.random(n) < 0.2
    dec = np.where(flip, rng.choice(["healthy", "front", "back"], size=n), truth)
    flights = [
        synth_flight(1, "front", duration_s=2, onset_s=0.0, name="F"),
        synth_flight(2, "back", duration_s=2, onset_s=0.0, name="B"),
    ]
    tl = pd.DataFrame(
        {
            "flight": "X",
            "t_end": np.arange(n, dtype=float),
            "decision": dec,
            "truth": truth,
        }
    )
    return tl, flights


def test_decision_metrics_against_sklearn_confusion_matrix():
    rng = np.random.default_rng(3)
    tl, flights = _timeline(rng)
    m, conf = timeline_metrics(tl, flights)
    labels = ["healthy", "back", "front"]
    ref = confusion_matrix(tl["truth"], tl["decision"], labels=labels)
    np.testing.assert_array_equal(conf.loc[labels, labels].to_numpy(), ref)
    truth, dec = tl["truth"].to_numpy(), tl["decision"].to_numpy()
    assert m["accuracy"] == pytest.approx(100 * np.mean(truth == dec))
    h = truth == "healthy"
    assert m["false_alarm"] == pytest.approx(100 * np.mean(dec[h] != "healthy"))
    assert m["missed"] == pytest.approx(100 * np.mean(dec[~h] == "healthy"))
    det = ~h & (dec != "healthy")
    assert m["identification"] == pytest.approx(100 * np.mean(dec[det] == truth[det]))
    # one flight: the between-flight variance is unknown, so the interval is the
    # worst case of Wilson's on one trial (windows of a flight are not independent)
    p = np.mean(truth == dec)
    lo, hi = proportion_confint(p, 1, method="wilson")
    assert (m["accuracy_lo"], m["accuracy_hi"]) == pytest.approx((100 * lo, 100 * hi))
    assert m["recall[front]"] == pytest.approx(100 * np.mean(dec[truth == "front"] == "front"))


def test_detection_only_decisions_count_as_the_single_fault_class():
    tl = pd.DataFrame(
        {
            "flight": ["f"] * 6,
            "t_end": [1.0, 2, 3, 4, 5, 6],
            "truth": ["healthy", "healthy", "cut", "cut", "cut", "cut"],
            "decision": ["healthy", "fault", "healthy", "healthy", "fault", "fault"],
        }
    )
    f = synth_flight(0, "cut", duration_s=7, onset_s=2.5, name="f")
    m, conf = timeline_metrics(tl, [f])
    assert m["accuracy"] == pytest.approx(100 * 3 / 6)
    assert m["false_alarm"] == pytest.approx(50.0)
    assert m["missed"] == pytest.approx(50.0)
    assert math.isnan(m["identification"])  # one fault class: nothing to identify
    # first faulty-decided window after the onset ends at 5 s; onset 2.5 s
    assert m["delay_s"] == pytest.approx(2.5)
    assert m["flights_missed"] == 0
    assert list(conf.columns) == ["healthy", "cut", "fault"]


# ---------------------------------------------------------------------- runner
def test_tiny_assessment_runs_every_stage_and_folds_cover_each_flight_once():
    a = tiny_assessment()
    ds = a.datasets[0]
    assert all(r.ok for r in ds.runs), [(r.name, r.reason) for r in ds.runs if not r.ok]
    assert len(ds.folds) == len(ds.flights) == 5
    tested = sorted(i for _tr, te in ds.folds for i in te)
    assert tested == list(range(5))
    for train, test in ds.folds:
        assert not set(train) & set(test)
    assert ds.model.status == "ok"
    assert ds.model.order == (1, 1, 0)
    # the healthy model recovers the known A and B (OLS, 1800 rows)
    model = ds.model.model
    np.testing.assert_allclose(model.A_[0], _A, atol=0.08)
    np.testing.assert_allclose(model.B_[0], _B, atol=0.05)
    chi2 = next(r for r in ds.runs if r.name == "chi2")
    assert chi2.ok, chi2.reason
    # every test window of every flight is decided once
    W = sum(len(f.window_array(1.0, 1.0)) for f in ds.flights)
    assert chi2.metrics["windows"] == W == len(chi2.timeline)
    # the baseline is always in the headline table, ran or listed as unavailable
    assert "window_stats" in set(a.metrics["detector"])


def test_chi2_false_alarms_stay_within_binomial_bound():
    """At alpha = 0.01 the healthy windows' false-alarm count is Binomial(n, ~0.01)."""
    from scipy.stats import binom

    a = tiny_assessment()
    m = next(r for r in a.datasets[0].runs if r.name == "chi2").metrics
    n = m["false_alarm_n"]
    k = round(m["false_alarm"] * n / 100)
    assert k <= binom.ppf(0.999, n, 0.01) + 2  # + model estimation slack
    # the fault (60 % loss of one rotor's effect) is large: most faulty windows detected
    assert m["missed"] < 50.0


def test_same_seed_gives_identical_metrics_and_summary():
    a1 = assess(tiny_config(seed=5))
    a2 = assess(tiny_config(seed=5))
    pd.testing.assert_frame_equal(a1.metrics, a2.metrics)
    assert a1.summary() == a2.summary()
    assert "/" not in a1.summary().replace("RSS/SSS", "")  # no paths


def test_detector_without_its_healthy_model_is_listed_not_dropped():
    """VARX(300, 1, 0) has 3 * 300 + 4 = 904 regressors per equation, more than the
    2 x (600 - 300) rows two healthy 12 s flights at 50 Hz give, so identification fails
    and the detectors that need the model are listed as unavailable; the baseline runs."""
    cfg = tiny_config(chi2={}, cusum={})
    cfg["datasets"]["tiny"]["model"] = {"na": 300, "nb": 1, "nk": 0, "max_lag": 5}
    a = assess(cfg)
    ds = a.datasets[0]
    assert ds.model.status == "failed"
    assert ds.model.reason.startswith("identification failed: ")
    run = next(r for r in ds.runs if r.name == "cusum")
    assert run.status == "unavailable"
    assert "needs the healthy model" in run.reason
    assert "cusum" in a.summary()
    assert ("tiny/cusum", run.reason) in a.unavailable
    row = a.metrics.set_index("detector").loc["cusum"]
    assert row["status"] == "unavailable"
    assert next(r for r in ds.runs if r.name == "window_stats").ok


def test_to_json_is_valid_and_carries_the_metrics(tmp_path):
    a = tiny_assessment()
    p = a.to_json(tmp_path / "r.json")
    data = json.loads(p.read_text())
    assert data["schema"] == "multirotor-fdi.assessment/1"
    got = {(r["dataset"], r["detector"]): r for r in data["metrics"]}
    for _, row in a.metrics.iterrows():
        want = row["accuracy"]
        have = got[(row["dataset"], row["detector"])]["accuracy"]
        assert (have is None and math.isnan(want)) or have == pytest.approx(want)


def test_failed_render_leaves_no_partial_report(tmp_path, monkeypatch):
    a = tiny_assessment()

    def boom(self):
        raise RuntimeError("renderer failed")

    monkeypatch.setattr(Assessment, "render_pdf", boom)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        a.write(out)
    assert not out.exists() or not any(out.iterdir())


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    import flightdata._atomic as atomic

    target = tmp_path / "report.html"
    atomic.atomic_write(target, b"old")

    def fail(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", fail)
    with pytest.raises(OSError):
        atomic.atomic_write(target, b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]


def test_rates_agree_with_detect_metrics():
    """Cross-check with the detect layer's own counting (an independent implementation)."""
    from detect import metrics

    rng = np.random.default_rng(11)
    tl, flights = _timeline(rng)
    m, _ = timeline_metrics(tl, flights)
    ref = metrics.detection_metrics(tl["decision"].tolist(), tl["truth"].tolist())
    assert m["false_alarm"] == pytest.approx(ref.false_alarms)
    assert m["missed"] == pytest.approx(ref.missed_faults)
    assert m["accuracy"] == pytest.approx(ref.accuracy)
    # the assessment's intervals count flights (here one): wider than detect_metrics'
    # Wilson intervals on windows, which contain the rate as well
    lo, hi = ref.false_alarms_ci
    assert m["false_alarm_lo"] <= lo and m["false_alarm_hi"] >= hi


def test_a_detector_that_raises_is_reported_as_failed(monkeypatch):
    import detect
    from flightdata import DetectionError

    class Broken(detect.ChiSquareDetector):
        def fit(self, healthy_flights=None, faulty_flights=None):
            raise DetectionError("broken on purpose")

    monkeypatch.setitem(
        registry.DETECTORS,
        "cusum",
        registry.DetectorType(Broken, "statistical", "x", needs_model=True),
    )
    a = assess(tiny_config(cusum={}))
    run = next(r for r in a.datasets[0].runs if r.name == "cusum")
    assert run.status == "failed" and run.reason == "broken on purpose"
    assert "cusum: failed: broken on purpose" in a.summary()
    assert next(r for r in a.datasets[0].runs if r.name == "window_stats").ok
