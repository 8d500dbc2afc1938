"""``fdi demo`` and ``fdi assess``: exit codes, printed report path, one-line errors, no
partial report; the demo and example configurations validate."""

from __future__ import annotations

from pathlib import Path

import pytest
from _assess_helpers import synth_flight, tiny_config

from reports import load_config
from reports.cli import demo
from reports.cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def test_demo_writes_the_report_and_prints_its_path(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(demo, "demo_config", lambda quick, seed: tiny_config(seed))
    out = tmp_path / "demo-report"
    assert main(["demo", "--quick", "--out", str(out), "--seed", "2", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert f"report: {out / 'report.html'}" in printed
    for ext in ("html", "pdf", "json"):
        assert (out / f"report.{ext}").stat().st_size > 0
    assert "(seed 2)" in printed


@pytest.mark.parametrize("quick", [True, False])
def test_demo_config_is_valid(quick):
    cfg = load_config(demo.demo_config(quick=quick, seed=0))
    assert [d.name for d in cfg.datasets] == ["mambo", "hexacopter", "ardrone"]
    for ds in cfg.datasets:
        assert ds.detectors[0].type == "window_stats"
    types = {d.type for ds in cfg.datasets for d in ds.detectors}
    assert {"tsnn", "tsnn_signal", "wavelet_lstm", "bp", "chi2"} <= types


def _write_logs(folder: Path) -> None:
    from flightdata.logs._tabular import write_csv

    for i in range(2):
        write_csv(synth_flight(i, duration_s=5), folder / f"good_{i}.csv")
        write_csv(synth_flight(10 + i, "cut", duration_s=5), folder / f"cut_{i}.csv")


TOML = """
title = "cli"
report = {{ figures = false }}
[datasets.d]
source = "logs"
split = "loo"
airborne = false
logs = [ {{ glob = "{good}", label = "healthy" }}, {{ glob = "cut_*.csv", label = "cut" }} ]
windows = {{ length_s = 1.0 }}
model = {{ na = 1, nb = 1 }}
detectors = {{ chi2 = {{}} }}
"""


def test_assess_command_on_logs(tmp_path, capsys):
    _write_logs(tmp_path)
    cfg = tmp_path / "a.toml"
    cfg.write_text(TOML.format(good="good_*.csv"), encoding="utf-8")
    out = tmp_path / "rep"
    assert main(["assess", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert f"report: {out / 'report.html'}" in capsys.readouterr().out
    assert (out / "report.pdf").is_file()


def test_assess_command_bad_config_one_line_exit_2_no_report(tmp_path, capsys):
    _write_logs(tmp_path)
    cfg = tmp_path / "a.toml"
    cfg.write_text(TOML.format(good="nothing_*.csv"), encoding="utf-8")
    out = tmp_path / "rep"
    assert main(["assess", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("fdi assess: error: configuration key 'datasets.d.logs[0].glob'")
    assert not out.exists()


def test_example_quick_config_validates():
    cfg = load_config(ROOT / "docs" / "examples" / "assess_quick.toml")
    assert cfg.datasets
