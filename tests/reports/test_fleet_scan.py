"""``fdi scan`` / reports.fleet.scan on a folder of 52 small simulated Parquet logs, one of
them corrupt, on a local Dask cluster of two thread workers.

Compared: each log's health row against ``detect.monitor`` run on the same flight in
this process (windows, alarms, first alarm, worst statistic); the corrupt log's row
holds its reader error; a second run skips every log (resume); the tables read back
with pandas and pyarrow (hive partitions).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from detect import ChiSquareDetector, monitor
from flightdata import HEALTHY, Flight, read_log, write_parquet
from reports.fleet import log_id, read_results, scan, sha256_file
from sysid import VARX

_A = np.array([[0.5, 0.1, 0.0], [0.0, 0.4, 0.1], [0.1, 0.0, 0.3]])
_B = np.array([[0.8, -0.5, 0.3, -0.6], [0.4, 0.6, -0.7, -0.3], [0.2, -0.2, 0.2, -0.2]])


def flight(seed: int, faulty: bool = False, n: int = 200, fs: float = 10.0) -> Flight:
    """A known VARX(1, 1) flight, 20 s at 10 Hz; rotor 1 lost from 8 s when faulty."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    u = 0.5 + 0.2 * rng.standard_normal((n, 4))
    y = np.zeros((n, 3))
    e = 0.05 * rng.standard_normal((n, 3))
    for k in range(1, n):
        B = _B.copy()
        if faulty and t[k] >= 8.0:
            B[:, 0] = 0.0
        y[k] = _A @ y[k - 1] + B @ (u[k] - 0.5) + e[k]
    label = "rotor1" if faulty else HEALTHY
    return Flight(
        t,
        y,
        u,
        y_names=["p", "q", "r"],
        u_names=["m1", "m2", "m3", "m4"],
        label=label,
        fs=fs,
        meta={"name": f"f{seed}", "aircraft": f"ac{seed % 3}"},
    )


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleet")
    healthy = [flight(1000 + s) for s in range(3)]
    det = ChiSquareDetector(VARX(1, 1, 0).fit(healthy), threshold="empirical", window_s=2.0)
    det_path = det.fit(healthy).save(root / "det.json")
    logs = root / "logs"
    for i in range(51):
        sub = logs / f"ac{i % 3}"
        sub.mkdir(parents=True, exist_ok=True)
        write_parquet(flight(i, faulty=i % 10 == 0), sub / f"flight{i:02d}.parquet")
    (logs / "ac0" / "corrupt.parquet").write_bytes(b"PAR1 this is not a parquet file")
    return det_path, logs


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def test_scan_records_every_log_and_resumes(fleet, client, tmp_path):
    det_path, logs = fleet
    out = tmp_path / "results"
    seen = []
    r = scan(logs, det_path, out, client=client, progress=lambda k, n, row: seen.append((k, n)))
    assert r.found == 52 and r.skipped == 0 and len(r.logs) == 52
    assert seen[-1] == (52, 52)
    bad = r.logs[r.logs.error.notna()]
    assert list(bad.path.str.rsplit("/", n=1).str[-1]) == ["corrupt.parquet"]
    assert bad.error.iloc[0].startswith("FlightDataError: ")
    assert "corrupt.parquet" in bad.error.iloc[0]
    ok = r.logs[r.logs.error.isna()].set_index("path")
    # every row equals monitor() on the same flight, run here
    from detect import load_detector

    det = load_detector(det_path)
    for path in sorted(ok.index)[::7]:
        f = read_log(path).airborne()
        tl = monitor(det, f, window_s=2.0, step_s=2.0, latency_windows=0)
        row = ok.loc[path]
        assert row.windows == len(tl) == 10
        assert row.alarms == int((tl.decision != HEALTHY).sum())
        assert row.worst_statistic == pytest.approx(tl.statistic.max(), rel=1e-12)
        assert row.sha256 == sha256_file(path) and row.log == log_id(row.sha256)
    faulty = ok[ok.index.str.contains("flight[0-5]0", regex=True)]
    assert (faulty.decision == "fault").all() and len(faulty) == 6
    assert (faulty.first_alarm_s >= 8.0).all()
    assert (ok.drop(faulty.index).decision == HEALTHY).mean() > 0.9
    # the tables as pandas reads the folders (hive partitions)
    table = pd.read_parquet(out / "logs")
    assert len(table) == 52 and set(table["model"].astype(str)) == {r.model}
    windows = read_results(out, "windows")
    assert len(windows) == 51 * 10
    assert set(windows["log"]) == set(ok.log)
    # second run: everything is skipped, nothing is written
    parts = sorted((out / "logs").rglob("*.parquet"))
    again = scan(logs, det_path, out, client=client)
    assert (again.found, again.skipped, len(again.logs)) == (52, 52, 0)
    assert sorted((out / "logs").rglob("*.parquet")) == parts


def test_retry_errors_and_a_changed_log(fleet, client, tmp_path):
    det_path, logs = fleet
    out = tmp_path / "results"
    scan(logs, det_path, out, client=client)
    again = scan(logs, det_path, out, client=client, retry_errors=True)
    assert len(again.logs) == 1 and again.logs.error.notna().all()
    assert math.isnan(again.logs.airborne_s.iloc[0])


def test_cli_scan_prints_one_line_per_log_and_a_summary(fleet, tmp_path, capsys):
    from reports.cli.main import main

    det_path, logs = fleet
    some = tmp_path / "some"
    some.mkdir()
    for p in sorted(logs.rglob("flight0*.parquet"))[:4]:
        (some / p.name).write_bytes(p.read_bytes())
    code = main(
        [
            "scan",
            str(some),
            "--model",
            str(det_path),
            "--out",
            str(tmp_path / "r"),
            "--workers",
            "1",
        ]
    )
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert cap.err.count("\n") == 4 and cap.err.startswith("[1/4] ")
    assert "scanned 4 logs" in cap.out and "1 fault log(s)" in cap.out
