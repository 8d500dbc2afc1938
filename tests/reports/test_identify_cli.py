"""fdi identify / fdi validate end to end, on CSV logs written here and on real logs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from flightdata import Flight, write_csv
from reports.cli.identify import parse_orders
from reports.cli.main import main
from sysid import VARX


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


def flight(seed, N=1500, gain=1.0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((N, 2))
    y = np.zeros((N, 2))
    B = np.array([[1.0, 0.5], [-0.3, 0.8]])
    for t in range(1, N):
        y[t] = 0.5 * y[t - 1] + B @ (u[t - 1] * [gain, 1.0]) + 0.1 * rng.standard_normal(2)
    return Flight(
        np.arange(N) / 100.0, y, u, y_names=["p", "q"], u_names=["m1", "m2"],
        meta={"name": f"sim{seed}"},
    )  # fmt: skip


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    return {
        "train": write_csv(flight(0), d / "train.csv"),
        "healthy": write_csv(flight(1), d / "healthy.csv"),
        "fault": write_csv(flight(2, gain=0.3), d / "fault.csv"),
        "dir": d,
    }


def test_parse_orders():
    assert parse_orders("1:4", "--na") == [1, 2, 3, 4]
    assert parse_orders("3", "--na") == [3]
    assert parse_orders("0,2,5", "--nk") == [0, 2, 5]


def test_identify_then_validate(logs, capsys):
    out = logs["dir"] / "healthy.json"
    rc = main(["identify", str(logs["train"]), "--whole", "--na", "1:4", "--nb", "1:3",
               "--nk", "0:1", "--out", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0
    assert "chosen: VARX(1, 1, 1)" in text
    assert out.is_file() and (logs["dir"] / "healthy_orders.png").stat().st_size > 1000
    model = VARX.load(out)
    assert (model.na, model.nb, model.nk) == (1, 1, 1)
    assert model.y_names_ == ["p", "q"]
    rc = main(["validate", str(out), str(logs["healthy"]), "--whole", "--strict"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "Validation: PASS" in text and "verdict: 1 of 1 pass" in text
    assert (logs["dir"] / "healthy_correlation.png").stat().st_size > 1000
    rc = main(["validate", str(out), str(logs["healthy"]), str(logs["fault"]), "--whole"])
    text = capsys.readouterr().out
    assert rc == 1
    assert "verdict: 1 of 2 pass" in text and "reason: the residual variance" in text


def test_fixed_order_and_json_contents(logs, capsys):
    out = logs["dir"] / "fixed.json"
    assert main(["identify", str(logs["train"]), "--whole", "--order", "2,1,1",
                 "--out", str(out)]) == 0  # fmt: skip
    body = json.loads(out.read_text())["body"]
    assert body["params"]["na"] == 2 and body["fitted"]["n_params_"] == 2 * (2 * 2 + 2)
    assert "SPP" in capsys.readouterr().out


def test_errors_are_one_line_exit_2(logs, capsys):
    assert main(["identify", "--out", "x.json"]) == 2
    assert "needs either LOG files or --scenario" in capsys.readouterr().err
    assert main(["identify", str(logs["train"]), "--whole", "--na", "x", "--out", "x.json"]) == 2
    assert "--na" in capsys.readouterr().err
    bad = logs["dir"] / "bad.json"
    bad.write_text("{}")
    assert main(["validate", str(bad), str(logs["healthy"])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "schema" in err


@pytest.mark.realdata
def test_identify_real_ardupilot_hover(shared_data, tmp_path, capsys):
    log = shared_data / "ardupilot-quad-props" / "hover" / "good_1.bin"
    out = tmp_path / "ap.json"
    rc = main(["identify", str(log), "--na", "1:4", "--nb", "1:4", "--nk", "0:1",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    model = VARX.load(out)
    assert model.n_outputs_ == 3 and model.n_inputs_ == 4
    assert model.spp_ >= 15
    val = shared_data / "ardupilot-quad-props" / "hover" / "good_2.bin"
    rc = main(["validate", str(out), str(val)])
    assert "Validation:" in capsys.readouterr().out and rc in (0, 1)


def test_figures_from_results():
    from reports.figures import plot_correlation_matrix, plot_order_selection
    from sysid import select_order, validate

    f = flight(5, N=600)
    sel = select_order(f, na=range(1, 4), nb=range(1, 3), nk=[0, 1], progress=False)
    fig = plot_order_selection(sel)
    assert fig.axes and "chosen VARX" in " ".join(
        t.get_text() for t in fig.axes[0].get_legend().get_texts()
    )
    res = validate(VARX(*sel.order).fit(f), flight(6, N=600), max_lag=5)
    fig = plot_correlation_matrix(res)
    assert len(fig.axes) == 4
    fig = plot_correlation_matrix(res, which="input")
    lines = [ln for ln in fig.axes[0].get_lines() if len(set(ln.get_ydata())) == 1]
    assert {round(abs(float(ln.get_ydata()[0])), 12) for ln in lines} >= {round(res.band, 12)}


def test_identify_and_validate_start_end(logs, tmp_path, capsys):
    """--start/--end fit on exactly the samples Flight.between() keeps (no airborne cut)."""
    from flightdata import read_log

    out = tmp_path / "part.json"
    args = ["identify", str(logs["train"]), "--order", "1,1,0", "--start", "2", "--end", "9.5"]
    assert main([*args, "--out", str(out)]) == 0
    part = read_log(logs["train"]).between(2.0, 9.5)
    model = VARX.load(out)
    assert model.n_samples_ == part.n_samples and part.t[0] == 2.0
    ref = VARX(1, 1, 0).fit(part)
    np.testing.assert_allclose(model.A_, ref.A_, rtol=1e-12)
    capsys.readouterr()
    assert main(["validate", str(out), str(logs["healthy"]), "--start", "1", "--end", "8"]) in (
        0,
        1,
    )
    assert "verdict" in capsys.readouterr().out
    assert (
        main(["identify", str(logs["train"]), "--start", "9", "--end", "2", "--out", str(out)])
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "after the end" in err
