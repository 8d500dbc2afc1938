"""reports.assessment.runner with n_jobs: the folds and detectors over worker processes give
exactly the numbers of one process (issue 18)."""

from __future__ import annotations

import pandas as pd
import pytest
from _assess_helpers import tiny_config

from reports import assess


@pytest.fixture(scope="module")
def both():
    """The tiny assessment with a statistical, a sequential and a learned detector, run in
    this process (n_jobs=1) and over two worker processes (the config's n_jobs = 2)."""
    detectors = {
        "chi2": {"alpha": 0.01},
        "cusum": {},
        "tsnn": {"hidden": 2, "max_lag": 3, "n_restarts": 1, "max_iter": 5, "cross_fit": False},
        "bad": {"type": "chi2", "alpha": 2.0},  # fails in every fold: failures travel back
    }
    one = assess(tiny_config(3, **detectors))
    two = assess({**tiny_config(3, **detectors), "n_jobs": 2})
    return one, two


def test_same_timelines_and_metrics(both):
    one, two = both
    pd.testing.assert_frame_equal(one.metrics, two.metrics)
    runs1 = {r.name: r for r in one.datasets[0].runs}
    runs2 = {r.name: r for r in two.datasets[0].runs}
    assert list(runs1) == list(runs2)
    assert set(runs1) >= {"window_stats", "chi2", "cusum", "tsnn", "bad"}
    for name, r1 in runs1.items():
        r2 = runs2[name]
        assert (r1.status, r1.reason, r1.warnings) == (r2.status, r2.reason, r2.warnings)
        if r1.ok:
            cols = [c for c in r1.timeline.columns if c not in ("seconds", "latency_s")]
            pd.testing.assert_frame_equal(r1.timeline[cols], r2.timeline[cols])
            pd.testing.assert_frame_equal(r1.confusion, r2.confusion)
    assert runs1["bad"].status == "failed" and "alpha" in runs1["bad"].reason
    assert one.summary() == two.summary()


def test_n_jobs_argument_overrides_the_config(both, monkeypatch):
    """assess(n_jobs=1) on a config saying 2 starts no worker."""
    import joblib

    def no_pool(*a, **k):
        raise AssertionError("a worker pool was started")

    monkeypatch.setattr(joblib, "Parallel", no_pool)
    res = assess({**tiny_config(3, chi2={}), "n_jobs": 2}, n_jobs=1)
    assert res.datasets[0].runs[-1].ok
