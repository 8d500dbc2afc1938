"""``fdi simulate``: Parquet per flight plus manifest, read back unchanged; clear errors."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from flightdata import read_log, scenarios
from reports.cli.main import main


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "ardrone"
    rc = main(["simulate", "ardrone", "--out", str(out), "--quick", "--seed", "2", "--quiet"])
    return rc, out


def test_writes_one_parquet_per_flight_and_a_manifest(written, capsys):
    rc, out = written
    assert rc == 0
    with open(out / "manifest.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    parquet = sorted(p.name for p in out.glob("*.parquet"))
    assert sorted(r["file"] for r in rows) == parquet
    assert len(rows) == 9
    assert {r["label"] for r in rows} == {"healthy", "broken5", "broken15"}
    assert {r["split"] for r in rows} == {"train", "test"}
    assert all(r["scenario"] == "ardrone" and r["seed"] == "2" for r in rows)
    assert not list(out.glob("*.tmp"))


def test_read_log_reads_the_flights_back_unchanged(written):
    _, out = written
    reference = {f.name: f for f in scenarios.ardrone(seed=2, quick=True)}
    assert len(reference) == 9
    for name, ref in reference.items():
        f = read_log(out / f"{name}.parquet")
        assert np.array_equal(f.t, ref.t) and np.array_equal(f.y, ref.y)
        assert np.array_equal(f.u, ref.u)
        assert f.label == ref.label and f.y_names == ref.y_names and f.u_names == ref.u_names
        assert f.meta["split"] == ref.meta["split"] and f.meta["fault"] == ref.meta["fault"]
        assert f.meta["fault_onset_s"] == ref.meta["fault_onset_s"]


def test_unknown_scenario_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["simulate", "crazyflie", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "['ardrone', 'hexacopter', 'mambo']" in err
    assert not (tmp_path / "x").exists()


def test_negative_seed_and_file_as_out_are_refused(tmp_path, capsys):
    assert main(["simulate", "mambo", "--out", str(tmp_path), "--seed", "-3", "--quiet"]) == 2
    assert "--seed" in capsys.readouterr().err
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert main(["simulate", "mambo", "--out", str(f), "--quiet"]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_help_has_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    out = capsys.readouterr().out
    assert "fdi simulate mambo --out" in out and "--seed" in out
    # the scenarios of the registry, each with its paper tag
    help_text = " ".join(out.split())
    for name, entry in scenarios.SCENARIOS.items():
        assert f"{name} ({entry.paper})" in help_text


def test_propellers_option_reaches_the_ardrone_scenario(tmp_path, capsys):
    out = tmp_path / "pf"
    args = ["simulate", "ardrone", "--out", str(out), "--quick", "--quiet"]
    assert main([*args, "--propellers", "per_flight"]) == 0
    reference = scenarios.ardrone(seed=0, quick=True, propellers="per_flight")
    for ref in reference:
        f = read_log(out / f"{ref.name}.parquet")
        assert f.meta["imbalance_pct"] == ref.meta["imbalance_pct"]
        np.testing.assert_array_equal(f.y, ref.y)
    broken5 = {tuple(r.meta["imbalance_pct"]) for r in reference if r.label == "broken5"}
    assert len(broken5) > 1  # a new propeller set every flight
    assert (
        main(["simulate", "mambo", "--out", str(tmp_path / "m"), "--propellers", "per_class"]) == 2
    )
    assert "ardrone scenario only" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()
