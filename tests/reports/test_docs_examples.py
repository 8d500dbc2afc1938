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


#: Each shipped real-data configuration: dataset -> (logs, classes, airborne, detectors
#: that must be in it), the data README's counts.
_NEW = {"motor_balance", "window_features", "tsnn_improved"}
_SHIPPED = {
    "assess_real.toml": {
        "hover": (10, {"healthy", "cut"}, True, _NEW),
        "hover_severity": (10, {"healthy", "cut05mm", "cut10mm", "cut20mm", "cut25mm"}, True,
                           {"motor_balance", "window_features"}),
    },
    "assess_straight.toml": {
        "straight": (10, {"healthy", "cut"}, True, _NEW),
    },
    "assess_crazypad.toml": {
        "crazypad": (24, {"healthy", "fault"}, "all", {"motor_balance", "window_features"}),
        "crazypad_condition": (24, {"healthy", "cut_m3_1mm", "cut_m3_2mm", "cut_m3_3mm",
                                    "tape_m3", "weight_w1_m3"}, "all",
                               {"motor_balance", "window_features"}),
    },
    "assess_sitl.toml": {
        "quad_plus": (10, {"rotor1", "rotor2", "rotor3", "rotor4"}, True, {"motor_balance"}),
        "hexa_plus": (6, {f"rotor{k}" for k in range(1, 7)}, True, {"motor_balance"}),
    },
}  # fmt: skip


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(_SHIPPED))
def test_shipped_real_configs_validate(name, shared_data, monkeypatch):
    """Each shipped config loads with the data folder of FDI_SHARED_DATA: every dataset
    leave-one-out, the README's log count and classes, baseline always present."""
    monkeypatch.setenv("FDI_SHARED_DATA", str(shared_data))
    cfg = load_config(ROOT / "docs" / "examples" / name)
    want = _SHIPPED[name]
    assert [ds.name for ds in cfg.datasets] == list(want)
    for ds in cfg.datasets:
        n_logs, classes, airborne, detectors = want[ds.name]
        assert ds.split == "loo" and ds.group == "log"
        assert sum(len(s.paths) for s in ds.logs) == n_logs
        assert {lab for s in ds.logs for lab in s.file_labels} == classes
        assert ds.airborne == airborne
        names = {d.type for d in ds.detectors}
        assert detectors <= names and "window_stats" in names
    if name == "assess_sitl.toml":
        assert all(ds.healthy_before_onset and ds.onset for ds in cfg.datasets)
    if name == "assess_crazypad.toml":  # every log entry names its aircraft and session
        assert all(s.aircraft == s.session for ds in cfg.datasets for s in ds.logs)


def test_every_shipped_example_states_its_measured_time():
    for path in sorted((ROOT / "docs" / "examples").glob("assess_*.toml")):
        head = path.read_text(encoding="utf-8")[:2500]
        assert re.search(r"Measured: [0-9.]+ (s|min)", head), path.name
