"""``[report] save_detectors``: after the leave-one-out evaluation each saveable detector
is fitted once on all flights of its dataset and written into the report set as
``detectors/<dataset>-<detector>.json``. A saved file, read with detect.load_detector, is
compared window by window with the same detector built and fitted directly in Python on
the same flights (its VARX refitted on all healthy flights); unsaveable detectors carry the
reason; the key defaults to off; a bad value is one ConfigError line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _assess_helpers import synth_flight, tiny_assessment, tiny_config, tiny_flights

from detect import ChiSquareDetector, TSNNImprovedDetector, load_detector, monitor
from flightdata import HEALTHY, ConfigError
from reports import assess, load_config
from sysid import VARX

_TSNN = {"hidden": 2, "max_iter": 5, "n_restarts": 1, "max_lag": 2}


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    cfg = tiny_config(chi2={"alpha": 0.01}, window_stats={}, tsnn_improved=dict(_TSNN))
    cfg["report"]["save_detectors"] = True
    result = assess(cfg)
    out = tmp_path_factory.mktemp("saved") / "out"
    result.write(out)
    return result, out


def _direct(name):
    """The detector fitted in Python on all tiny flights, VARX(1, 1, 0) on the healthy."""
    flights = tiny_flights()
    healthy = [f for f in flights if f.label == HEALTHY]
    faulty = [f for f in flights if f.label != HEALTHY]
    model = VARX(1, 1, 0).fit(healthy)
    if name == "chi2":
        det = ChiSquareDetector(model, alpha=0.01, window_s=1.0, step_s=1.0)
    else:
        det = TSNNImprovedDetector(
            model, **_TSNN, extra="moments_all", cross_fit=False, window_s=1.0, step_s=1.0,
            seed=0, model_flights=healthy,
        )  # fmt: skip
    det.fit(healthy, faulty)
    return det


@pytest.mark.parametrize("name", ["chi2", "tsnn_improved"])
def test_saved_detector_decides_as_one_fitted_directly(saved, name):
    _result, out = saved
    det = load_detector(out / "detectors" / f"tiny-{name}.json")
    ref = _direct(name)
    flight = synth_flight(99, "rotor1", onset_s=4.0, name="new")
    got, want = monitor(det, flight), monitor(ref, flight)
    assert len(got) == 12
    assert got.decision.tolist() == want.decision.tolist()
    np.testing.assert_array_equal(got.statistic.to_numpy(), want.statistic.to_numpy())


def test_unsaveable_detectors_are_listed_with_the_reason(saved):
    result, out = saved
    rows = json.loads((out / "report.json").read_text())["saved_detectors"]
    by = {r["detector"]: r for r in rows}
    assert list(by) == ["chi2", "window_stats", "tsnn_improved"]
    assert by["chi2"]["file"] == "detectors/tiny-chi2.json" and by["chi2"]["reason"] == ""
    assert by["window_stats"]["file"] is None
    assert "WindowStatsDetector cannot be saved" in by["window_stats"]["reason"]
    text = str(result.summary())
    assert "tiny/window_stats: not saved: WindowStatsDetector cannot be saved" in text
    assert "tiny/tsnn_improved: detectors/tiny-tsnn_improved.json" in text
    files = sorted(p.name for p in (out / "detectors").iterdir())
    assert "tiny-chi2.npz" in files and not any("window_stats" in f for f in files)


def test_off_by_default(tmp_path):
    result = tiny_assessment()
    assert result.saved_detectors == ()
    assert "saved_detectors" not in result.to_dict()
    assert "save_detectors" not in result.config.describe()["report"]
    assert "report.save_detectors" not in str(result.summary())
    assert load_config(tiny_config()).save_detectors is False


@pytest.mark.parametrize("value", ["yes", 1])
def test_bad_value_is_refused(value):
    cfg = tiny_config()
    cfg["report"]["save_detectors"] = value
    with pytest.raises(ConfigError, match="'report.save_detectors' must be true or false"):
        load_config(cfg)
