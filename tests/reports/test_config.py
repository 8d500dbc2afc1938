"""reports.assessment.config: TOML/dict loading and validation; every bad config gives one
ConfigError naming the key, before any heavy work (no log read, no scenario simulated)."""

from __future__ import annotations

import pytest
from _assess_helpers import synth_flight

import flightdata
from detect.registry import BASELINE, DETECTORS
from flightdata import ConfigError
from reports import assess, load_config


@pytest.fixture
def logs(tmp_path):
    """Three healthy and two cut CSV logs written with the project's writer."""
    from flightdata.logs._tabular import write_csv

    folder = tmp_path / "logs"
    for i in range(3):
        write_csv(synth_flight(i, duration_s=4.0), folder / f"good_{i}.csv")
    for i in range(2):
        write_csv(synth_flight(10 + i, "cut", duration_s=4.0), folder / f"cut_{i}.csv")
    return folder


def logs_config(folder, **over):
    ds = {
        "source": "logs",
        "split": "loo",
        "airborne": False,
        "logs": [
            {"glob": str(folder / "good_*.csv"), "label": "healthy"},
            {"glob": str(folder / "cut_*.csv"), "label": "cut"},
        ],
        "windows": {"length_s": 1.0},
        "model": {"na": 1, "nb": 1},
        "detectors": {"chi2": {}},
    }
    ds.update(over)
    return {"seed": 1, "datasets": {"hover": ds}}


@pytest.fixture
def no_heavy_work(monkeypatch):
    """Fail the test if a log is read or a scenario simulated."""
    calls = []

    def forbidden(*args, **kwargs):
        calls.append(args)
        raise AssertionError("heavy work started before the configuration was validated")

    monkeypatch.setattr(flightdata, "read_log", forbidden)
    return calls


def test_valid_dict_expands_globs_and_adds_the_baseline(logs):
    cfg = load_config(logs_config(logs))
    (ds,) = cfg.datasets
    assert [len(s.paths) for s in ds.logs] == [3, 2]
    assert [d.name for d in ds.detectors] == [BASELINE, "chi2"]
    assert ds.windows.step_s == ds.windows.length_s == 1.0
    assert ds.model.na == (1,) and not ds.model.searches


def test_toml_file_with_relative_globs(tmp_path, logs):
    path = tmp_path / "assess.toml"
    path.write_text(
        """
seed = 3
title = "from toml"
[datasets.hover]
source = "logs"
split = "assigned"
airborne = false
logs = [
  { glob = "logs/good_[01].csv", label = "healthy", split = "train" },
  { glob = "logs/good_2.csv", label = "healthy", split = "test" },
  { glob = "logs/cut_0.csv", label = "cut", split = "train" },
  { glob = "logs/cut_1.csv", label = "cut", split = "test" },
]
windows = { length_s = 1.0, step_s = 0.5 }
model = { na = [1, 2], nb = [1], nk = 0 }
[datasets.hover.detectors]
chi2 = { alpha = 0.01 }
""",
        encoding="utf-8",
    )
    cfg = load_config(path)
    assert cfg.seed == 3 and cfg.title == "from toml" and cfg.source == "assess.toml"
    ds = cfg.datasets[0]
    assert ds.logs[0].shown == ("logs/good_0.csv", "logs/good_1.csv")
    assert ds.model.na == (1, 2) and ds.model.searches
    desc = str(cfg.describe())
    assert str(tmp_path) not in desc  # reports never show absolute paths


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"detectors": {"chi2": {}, "magic": {}}}, "datasets.hover.detectors.magic"),
        ({"detectors": {"x": {"type": "nope"}}}, "datasets.hover.detectors.x"),
        ({"windws": {"length_s": 1.0}}, "datasets.hover.windws"),
        ({"split": "random"}, "datasets.hover.split"),
        ({"windows": {"length_s": -1.0}}, "datasets.hover.windows.length_s"),
        ({"model": {"na": 0}}, "datasets.hover.model.na"),
        ({"model": {"criterion": "hqic"}}, "datasets.hover.model.criterion"),
    ],
)
def test_bad_value_names_the_key(logs, no_heavy_work, change, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        assess(logs_config(logs, **change))
    assert not no_heavy_work


def test_unknown_detector_lists_the_known_ones(logs, no_heavy_work):
    with pytest.raises(ConfigError) as exc:
        assess(logs_config(logs, detectors={"magic": {}}))
    msg = str(exc.value)
    assert "'datasets.hover.detectors.magic'" in msg
    assert str(sorted(DETECTORS)).replace('"', "'") in msg
    assert not no_heavy_work


def test_missing_file_names_the_glob_key(logs, no_heavy_work):
    cfg = logs_config(logs)
    cfg["datasets"]["hover"]["logs"][1]["glob"] = str(logs / "cut_9.csv")
    with pytest.raises(ConfigError, match=r"datasets\.hover\.logs\[1\]\.glob.*does not exist"):
        assess(cfg)
    assert not no_heavy_work


def test_empty_glob_names_the_glob_key(logs, no_heavy_work):
    cfg = logs_config(logs)
    cfg["datasets"]["hover"]["logs"][0]["glob"] = str(logs / "none_*.csv")
    with pytest.raises(ConfigError, match=r"datasets\.hover\.logs\[0\]\.glob.*matches no file"):
        assess(cfg)
    assert not no_heavy_work


def test_class_without_training_flights(logs, no_heavy_work):
    cfg = logs_config(logs, split="assigned")
    cfg["datasets"]["hover"]["logs"] = [
        {"glob": str(logs / "good_[01].csv"), "label": "healthy", "split": "train"},
        {"glob": str(logs / "good_2.csv"), "label": "healthy", "split": "test"},
        {"glob": str(logs / "cut_*.csv"), "label": "cut", "split": "test"},
    ]
    with pytest.raises(ConfigError, match=r"datasets\.hover\.logs.*'cut' has no training"):
        assess(cfg)
    assert not no_heavy_work


def test_leave_one_out_needs_two_flights_per_class(logs, no_heavy_work):
    cfg = logs_config(logs)
    cfg["datasets"]["hover"]["logs"][1]["glob"] = str(logs / "cut_0.csv")
    with pytest.raises(ConfigError, match=r"datasets\.hover\.logs.*'cut' has one flight"):
        assess(cfg)
    assert not no_heavy_work


def test_unknown_detector_parameter_is_caught_before_reading(logs, no_heavy_work):
    with pytest.raises(ConfigError, match=r"datasets\.hover\.detectors\.chi2\.alpah"):
        assess(logs_config(logs, detectors={"chi2": {"alpah": 0.1}}))
    assert not no_heavy_work


def test_no_healthy_class(logs):
    cfg = logs_config(logs)
    cfg["datasets"]["hover"]["logs"][0]["label"] = "other"
    with pytest.raises(ConfigError, match="no 'healthy' flights"):
        load_config(cfg)


def test_missing_or_invalid_toml(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[datasets\nx = 1", encoding="utf-8")
    with pytest.raises(ConfigError, match="'bad.toml' is not valid TOML"):
        load_config(bad)
    with pytest.raises(ConfigError, match="'datasets' is missing"):
        load_config({"seed": 0})
    with pytest.raises(ConfigError, match="'sede'"):
        load_config({"sede": 0, "datasets": {}})


def test_scenario_names_and_flights_source():
    with pytest.raises(ConfigError, match=r"datasets\.s\.scenario"):
        load_config({"datasets": {"s": {"scenario": "concorde"}}})
    cfg = load_config({"datasets": {"s": {"scenario": "hexacopter"}}})
    assert cfg.datasets[0].windows.length_s == 10.0  # the paper's hexa windows
    with pytest.raises(ConfigError, match=r"datasets\.f\.flights.*without a label"):
        f = synth_flight(0).replace(label=None)
        load_config({"datasets": {"f": {"flights": [f, f]}}})


def test_report_options():
    ok = load_config({"report": {"figures": False}, "datasets": {"s": {"scenario": "mambo"}}})
    assert ok.figures is False and ok.max_timelines == 3
    with pytest.raises(ConfigError, match="'report.figures'"):
        load_config({"report": {"figures": "no"}, "datasets": {"s": {"scenario": "mambo"}}})
    with pytest.raises(ConfigError, match="'report.colour'"):
        load_config({"report": {"colour": 1}, "datasets": {"s": {"scenario": "mambo"}}})


# ----------------------------------------------------- onset, labels, normalise_inputs
@pytest.mark.parametrize(
    ("change", "key", "text"),
    [
        ({"onset": "servo"}, "datasets.hover.onset", "KIND:PATTERN"),
        ({"onset": "nope:SERVO*"}, "datasets.hover.onset", "parm"),
        ({"onset": float("inf")}, "datasets.hover.onset", "finite"),
        ({"onset": True}, "datasets.hover.onset", "seconds"),
        ({"labels": "folder"}, "datasets.hover.labels", "filename"),
        ({"normalise_inputs": "yes"}, "datasets.hover.normalise_inputs", "true or false"),
    ],
)
def test_onset_labels_normalise_bad_values_name_the_key(logs, no_heavy_work, change, key, text):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")) as err:
        assess(logs_config(logs, **change))
    assert text in str(err.value) and not no_heavy_work


def test_onset_labels_normalise_are_read(logs, tmp_path):
    from flightdata.logs._tabular import write_csv

    for sub in ("a", "b"):  # two flights per class for leave-one-flight-out
        for k in (2, 3):
            write_csv(synth_flight(20 + k, "x", duration_s=4.0), logs / sub / f"m{k}.csv")
    cfg = load_config(
        logs_config(
            logs,
            onset="parm:SERVO*_FUNCTION",
            labels="filename",
            normalise_inputs=True,
            logs=[{"glob": str(logs / "good_*.csv"), "label": "healthy"},
                  {"glob": str(logs / "*" / "m*.csv")}],
        )
    )  # fmt: skip
    (ds,) = cfg.datasets
    assert ds.onset == "parm:SERVO*_FUNCTION" and ds.normalise_inputs and ds.labels == "filename"
    assert ds.logs[1].file_labels == ("rotor2", "rotor3") * 2
    assert [s.split("/", 1)[1] for s in ds.logs[1].shown] == [
        "a/m2.csv",
        "a/m3.csv",
        "b/m2.csv",
        "b/m3.csv",
    ]
    assert ds.logs[0].file_labels[0] == "healthy"
    d = ds.describe()
    assert d["onset"] == "parm:SERVO*_FUNCTION" and d["labels"] == "filename"
    assert d["normalise_inputs"] is True
    assert load_config(logs_config(logs, onset="12.5")).datasets[0].onset == 12.5
    # a file name that names no motor, in an entry without a label
    bad = logs_config(logs, labels="filename", logs=[{"glob": str(logs / "good_*.csv")}])
    with pytest.raises(ConfigError, match=r"datasets\.hover\.logs\[0\]\.label.*names no motor"):
        load_config(bad)
    with pytest.raises(ConfigError, match=r"datasets\.q\.labels"):
        load_config({"datasets": {"q": {"scenario": "mambo", "labels": "filename"}}})


# ---------------------------------------------------------------------- one data source
@pytest.mark.parametrize(
    ("extra", "keys"),
    [
        ({"scenario": "mambo"}, ("logs", "scenario")),
        ({"source": "scenario", "scenario": "mambo"}, ("logs", "scenario")),
        ({"flights": [synth_flight(0)]}, ("flights", "logs")),
        ({"options": {"quick": True}}, ("options", "logs")),
    ],
)
def test_two_data_sources_name_both_keys(logs, no_heavy_work, extra, keys):
    """Both keys were accepted and one silently ignored (issue 15 item 5)."""
    cfg = logs_config(logs, **extra)
    with pytest.raises(ConfigError) as exc:
        assess(cfg)
    msg = str(exc.value)
    assert all(f"'datasets.hover.{k}'" in msg for k in keys), msg
    assert not no_heavy_work


def test_source_contradicting_its_key(logs, no_heavy_work):
    cfg = {"datasets": {"sim": {"source": "logs", "scenario": "mambo"}}}
    with pytest.raises(
        ConfigError, match=r"'datasets\.sim\.source' = 'logs' and 'datasets\.sim\.scenario'"
    ):
        assess(cfg)


def test_logs_and_scenario_with_an_empty_glob(logs, no_heavy_work):
    """The two-sources error comes first: the scenario used to run, the glob unnoticed."""
    cfg = logs_config(logs, scenario="mambo")
    cfg["datasets"]["hover"]["logs"][0]["glob"] = "nothing_*.bin"
    with pytest.raises(
        ConfigError, match=r"'datasets\.hover\.logs' and 'datasets\.hover\.scenario'"
    ):
        assess(cfg)


def test_empty_relative_glob_names_the_folder_it_was_resolved_against(tmp_path, logs):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[datasets.hover]\nsource = "logs"\nsplit = "loo"\nlogs = [\n'
        '  { glob = "logs/good_*.csv", label = "healthy" },\n'
        '  { glob = "flights/cut_*.bin", label = "cut" },\n]\n'
    )
    with pytest.raises(ConfigError) as exc:
        load_config(cfg)
    msg = str(exc.value)
    assert "'datasets.hover.logs[1].glob' = 'flights/cut_*.bin' matches no file" in msg
    assert f"resolved against the folder {str(tmp_path)!r}" in msg


@pytest.mark.parametrize("bad", [0, -2, 1.5, "2", True])
def test_n_jobs_is_checked(logs, no_heavy_work, bad):
    cfg = {**logs_config(logs), "n_jobs": bad}
    with pytest.raises(ConfigError, match=r"configuration key 'n_jobs' must be a positive"):
        assess(cfg)


def test_n_jobs_is_kept(logs):
    assert load_config({**logs_config(logs), "n_jobs": -1}).n_jobs == -1
    assert load_config(logs_config(logs)).n_jobs == 1
