"""The public API of DESIGN.md, used exactly as written there, end to end on small data.

Other code and checks rely on these names and signatures; this test fails when one of
them moves or changes meaning.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest


@pytest.fixture(scope="module")
def mambo():
    from flightdata import scenarios

    flights = scenarios.mambo(seed=0, quick=True)
    healthy = [f for f in flights if f.label == "healthy"]
    faulty = [f for f in flights if f.label != "healthy"]
    return healthy, faulty


def test_flightdata_names(mambo):
    from flightdata import Flight, RotorFault, Wind, read_log, scenarios, simulate

    assert callable(read_log) and callable(scenarios.hexacopter) and callable(scenarios.ardrone)
    f = simulate(
        "mambo",
        duration_s=4,
        fs=200,
        maneuver="hover",
        wind=Wind(turbulence=0.0),
        fault=RotorFault(rotor=1, onset_s=2, thrust_loss=0.2, tip_loss=0.0, mass_loss=0.0),
        seed=0,
    )
    assert isinstance(f, Flight) and f.fs == 200 and f.y.shape == (800, 3) and f.u.shape[1] == 4
    assert f.meta["fault_onset_s"] == 2
    g = f.resample(100.0)
    assert g.fs == 100.0 and np.allclose(np.diff(g.t), 0.01)
    assert f.airborne().n_samples <= f.n_samples
    w = list(f.windows(length_s=1.0, step_s=1.0))
    assert len(w) == 4 and all(x.n_samples == 200 for x in w)
    # windows ending before the 2 s onset are healthy, the others carry the fault label
    assert f.window_array(1.0, 1.0).labels == ["healthy", "healthy", f.label, f.label]


def test_sysid_names(mambo, tmp_path):
    from sysid import VARX, select_order, validate

    healthy, _ = mambo
    model = VARX(na=4, nb=4, nk=0).fit(healthy[:1], u=None, method="ols")
    m, n = 3, 4
    assert model.A_.shape == (4, m, m) and model.B_.shape == (4, m, n)
    assert model.sigma_.shape == (m, m) and model.n_params_ == m * (m * 4 + n * 4)
    N = healthy[0].n_samples
    assert model.spp_ == pytest.approx(N * (m + n) / model.n_params_)
    assert np.isfinite(model.bic_) and 0 < model.rss_sss_ < 300
    assert VARX(na=3, nb=0).fit(healthy[0].y).A_.shape == (3, m, m)
    e = model.residuals(healthy[1])
    assert e.shape == (healthy[1].n_samples - 4, m)
    table = select_order(healthy[:1], na=range(1, 3), nb=range(1, 3), nk=range(0, 2))
    assert len(table) == 8 and {"na", "nb", "nk", "bic", "rss_sss"} <= set(table.columns)
    # DESIGN.md: "pandas DataFrame"; the choice rides along as attributes
    assert isinstance(table, pd.DataFrame) and isinstance(table.to_frame(), pd.DataFrame)
    assert table.loc[table["chosen"], ["na", "nb", "nk"]].iloc[0].tolist() == list(table.order)
    assert type(table[table["eligible"]]) is pd.DataFrame
    report = validate(model, healthy[1], max_lag=20, alpha=0.05)
    assert "Validation" in str(report)
    model.save(tmp_path / "healthy.json")
    np.testing.assert_array_equal(VARX.load(tmp_path / "healthy.json").A_, model.A_)


def test_detect_and_classify_names(mambo):
    from classify import (  # noqa: F401  (names other code imports)
        TSNN,
        BPNet,
        WaveletLSTM,
        residual_ccf_features,
        signal_ccf_features,
        wpd_features,
    )
    from detect import (  # noqa: F401
        BPDetector,
        ChiSquareDetector,
        CUSUMDetector,
        KalmanInnovationDetector,
        MultipleModelDetector,
        SPRTDetector,
        TSNNDetector,
        WaveletLSTMDetector,
        monitor,
    )
    from sysid import VARX

    healthy, faulty = mambo
    model = VARX(na=4, nb=4, nk=0).fit(healthy[:1])
    det = ChiSquareDetector(model, alpha=0.05, threshold="empirical").fit(healthy)
    timeline = monitor(det, faulty[0], window_s=1.0, step_s=1.0)
    assert list(timeline.columns) == [
        "t_start",
        "t_end",
        "decision",
        "statistic",
        "threshold",
        "p_value",
        "truth",
        "seconds",
        "latency_s",
    ]
    assert set(timeline["decision"]) <= {"healthy", "fault"}
    assert set(timeline["truth"]) <= {"healthy", faulty[0].label}
    tsnn = TSNNDetector(model, max_lag=5, hidden=8, cross_fit=False, n_restarts=1, max_iter=5)
    tsnn.fit(healthy, faulty)
    assert set(monitor(tsnn, faulty[0]).decision) <= {"healthy", faulty[0].label}


def test_reports_names():
    from reports import assess

    assert callable(assess)


# Modules of another helper's work that are still being split; each line goes when its split
# lands (STYLE.md: "Aim under 600 lines"). Nothing else may pass the limit.
_LONG_MODULES_BEING_SPLIT: set[str] = set()
_MAX_MODULE_LINES = 600


def test_no_package_module_exceeds_600_lines():
    """Every module of the five packages, counted line by line, against STYLE.md's limit."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    packages = ("flightdata", "sysid", "classify", "detect", "reports")
    lines = {
        p.relative_to(root).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
        for pkg in packages
        for p in sorted((root / pkg).rglob("*.py"))
    }
    assert len(lines) > 50  # the walk found the packages
    over = {
        p: n
        for p, n in lines.items()
        if n > _MAX_MODULE_LINES and p not in _LONG_MODULES_BEING_SPLIT
    }
    assert over == {}, f"split these modules (under {_MAX_MODULE_LINES} lines each): {over}"
