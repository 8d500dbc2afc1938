"""The shipped real-data configurations, end to end on a few logs each (test-only subsets
of docs/examples/assess_sitl.toml and assess_crazypad.toml; figures off).

References: the rotor count is recounted here from the run's own timeline (the decision
of the last window ending within 1 s after each log's onset), the folds from the log
files of the flights.
"""

from __future__ import annotations

from pathlib import Path

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import pytest

from reports import assess
from reports.render.comparison import best_sentence, comparison_frame

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.realdata


def _shipped(name: str, keep: str, shared: Path, logs: list[dict], detectors: dict) -> dict:
    raw = tomllib.loads((ROOT / "docs" / "examples" / name).read_text(encoding="utf-8"))
    ds = raw["datasets"][keep]
    ds["logs"] = [{**e, "glob": str(shared / e["glob"])} for e in logs]
    ds["detectors"] = {k: ds["detectors"][k] for k in detectors}
    return {"title": raw["title"], "report": {"figures": False}, "datasets": {keep: ds}}


def test_sitl_quad_single_motor_logs_name_the_failed_rotor(shared_data):
    cfg = _shipped(
        "assess_sitl.toml",
        "quad_plus",
        shared_data,
        [{"glob": "ardupilot-sitl-motor/quad-plus/m[1-4].bin"}],
        ["window_stats", "motor_balance"],
    )
    a = assess(cfg)
    (ds,) = a.datasets
    assert [f.label for f in ds.flights] == ["rotor1", "rotor2", "rotor3", "rotor4"]
    assert len(ds.folds) == 4 and all(r.ok for r in ds.runs)
    mb = next(r for r in ds.runs if r.name == "motor_balance")
    k = 0
    for f in ds.flights:
        onset = f.meta["fault_onset_s"]
        g = mb.timeline[mb.timeline["flight"] == f.name]
        post = g[(g["t_end"] > onset) & (g["t_end"] <= onset + 1.0 + 1e-9)]
        k += int(post["decision"].iloc[-1] == f.label)
    row = comparison_frame(ds).set_index("detector").loc["motor_balance"]
    assert (row["rotor_named_k"], row["rotor_named_n"]) == (k, 4)
    assert k == 4  # the study's result on these logs (issue 13: 10 of 10 quad-plus)
    assert best_sentence(ds).startswith("Best: motor_balance (ours, failed rotor named")
    assert "Side by side on quad_plus" in str(a.summary())


def test_crazypad_segments_of_one_log_are_held_out_together(shared_data):
    cp = "crazypad/{}/E8_log0[01].bin"
    cfg = _shipped(
        "assess_crazypad.toml",
        "crazypad",
        shared_data,
        [
            {"glob": cp.format("normal"), "label": "healthy", "aircraft": "cf21_E8"},
            {"glob": cp.format("cut_m3_3mm"), "label": "fault", "aircraft": "cf21_E8"},
        ],
        ["window_stats", "window_features"],
    )
    a = assess(cfg)
    (ds,) = a.datasets
    logs = [f.log for f in ds.flights]
    assert len(ds.flights) == 8 and len(set(logs)) == 4  # two airborne segments per log
    assert [f.name.rsplit("#", 1)[1] for f in ds.flights] == ["0", "1"] * 4
    assert all(f.meta["aircraft"] == "cf21_E8" for f in ds.flights)
    assert len(ds.folds) == 4
    for train, test in ds.folds:
        held = {logs[i] for i in test}
        assert len(held) == 1 and len(test) == 2 and not held & {logs[i] for i in train}
    assert all(r.ok for r in ds.runs), [r.reason for r in ds.runs]
