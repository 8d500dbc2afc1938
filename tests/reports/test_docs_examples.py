"""The docs show the shipped example files, and globs may name an environment variable."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from flightdata import ConfigError
from reports.assessment.config import expand_vars, load_config

ROOT = Path(__file__).resolve().parents[2]


def test_quickstart_toml_is_the_shipped_example_verbatim():
    doc = (ROOT / "docs" / "quickstart.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```toml\n(.*?)```", doc, flags=re.S)
    shipped = (ROOT / "docs" / "examples" / "assess_real.toml").read_text(encoding="utf-8")
    assert shipped in blocks


def test_slow_examples_state_their_measured_time():
    for name in ("assess_quick.toml", "assess_real.toml"):
        head = (ROOT / "docs" / "examples" / name).read_text(encoding="utf-8")[:1200]
        assert re.search(r"Measured: [0-9.]+ (s|min)", head), name


def test_environment_variable_and_default_in_globs(tmp_path, monkeypatch):
    monkeypatch.setenv("FDI_TEST_DATA", str(tmp_path))
    assert expand_vars("${FDI_TEST_DATA}/a/*.bin", "k") == f"{tmp_path}/a/*.bin"
    assert expand_vars("${FDI_TEST_DATA:-x}/b", "k") == f"{tmp_path}/b"
    monkeypatch.delenv("FDI_TEST_DATA")
    assert expand_vars("${FDI_TEST_DATA:-../data}/b", "k") == "../data/b"
    with pytest.raises(ConfigError, match="FDI_TEST_DATA.*not set"):
        expand_vars("${FDI_TEST_DATA}/b", "datasets.d.logs[0].glob")


def test_default_of_a_glob_variable_is_relative_to_the_config_folder(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    for name in ("good_1.csv", "good_2.csv", "cut_1.csv", "cut_2.csv"):
        (tmp_path / "data" / name).write_text("t,p\n0,0\n", encoding="utf-8")
    (tmp_path / "cfg").mkdir()
    cfg = tmp_path / "cfg" / "a.toml"
    cfg.write_text(
        """
[datasets.d]
source = "logs"
split = "loo"
logs = [
  { glob = "${FDI_NO_SUCH_VAR:-../data}/good_*.csv", label = "healthy" },
  { glob = "${FDI_NO_SUCH_VAR:-../data}/cut_*.csv", label = "cut" },
]
[datasets.d.detectors]
chi2 = {}
""",
        encoding="utf-8",
    )
    monkeypatch.delenv("FDI_NO_SUCH_VAR", raising=False)
    monkeypatch.chdir(tmp_path)  # not the config's folder: globs still start there
    (ds,) = load_config(cfg).datasets
    assert [Path(p).name for s in ds.logs for p in s.paths] == [
        "good_1.csv",
        "good_2.csv",
        "cut_1.csv",
        "cut_2.csv",
    ]
