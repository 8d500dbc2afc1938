"""Order selection: the sweep equals separate fits on the same rows; references; choice."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from statsmodels.tsa.api import VAR
from threadpoolctl import threadpool_limits

from flightdata import Flight
from sysid import VARX, IdentificationError, OrderSelection, select_order


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


def simulate(N, seed, m=2, n=2, nk=1):
    """VARX(2, 2, nk) with m=2, n=2, a known stable system."""
    rng = np.random.default_rng(seed)
    A1 = np.array([[0.5, 0.1], [-0.2, 0.4]])
    A2 = np.array([[-0.3, 0.0], [0.1, -0.2]])
    B0 = np.array([[1.0, -0.5], [0.3, 0.8]])
    B1 = np.array([[0.4, 0.2], [-0.6, 0.3]])
    u = rng.standard_normal((N, n))
    e = 0.1 * rng.standard_normal((N, m))
    y = np.zeros((N, m))
    for t in range(3, N):
        y[t] = A1 @ y[t - 1] + A2 @ y[t - 2] + B0 @ u[t - nk] + B1 @ u[t - nk - 1] + e[t]
    return y, u


@pytest.fixture(scope="module")
def flights():
    y, u = simulate(900, seed=0)
    t = np.arange(900) / 100.0
    return [Flight(t[:500], y[:500], u[:500]), Flight(t[500:], y[500:], u[500:])]


@pytest.fixture(scope="module")
def sweep(flights):
    return select_order(flights, na=range(1, 7), nb=range(0, 5), nk=[0, 1], progress=False)


def test_table_layout(sweep):
    assert isinstance(sweep, OrderSelection) and isinstance(sweep, pd.DataFrame)
    # nb = 0 is scored once, not once per nk: 6 * (1 + 4 * 2) orders
    assert len(sweep) == 6 * 9
    assert list(sweep.columns[:9]) == [
        "na",
        "nb",
        "nk",
        "n_params",
        "spp",
        "bic",
        "bic_det",
        "aic",
        "rss_sss",
    ]
    assert sweep["chosen"].sum() == 1
    assert isinstance(sweep.to_frame(), pd.DataFrame)
    assert sweep.n_obs == 900 - 2 * 6  # every order on the rows after p_max = 6


def test_sweep_equals_separate_fits_on_the_same_rows(flights, sweep):
    p_max = 6
    for _, row in sweep.table.iterrows():
        na, nb, nk = int(row.na), int(row.nb), int(row.nk)
        p = max(na, nk + nb - 1) if nb else na
        cut = [
            f.replace(t=f.t[p_max - p :], y=f.y[p_max - p :], u=f.u[p_max - p :]) for f in flights
        ]
        mod = VARX(na, nb, nk).fit(cut)
        assert mod.n_obs_ == sweep.n_obs
        assert row.n_params == mod.n_params_
        for col, attr in [
            ("bic", "bic_"),
            ("bic_det", "bic_det_"),
            ("aic", "aic_"),
            ("rss_sss", "rss_sss_"),
        ]:
            assert row[col] == pytest.approx(getattr(mod, attr), rel=1e-9, abs=1e-12), col


def test_var_sweep_equals_statsmodels_select_order():
    y, _ = simulate(500, seed=3)
    ref = VAR(y).select_order(maxlags=6, trend="n")
    sel = select_order(y, na=range(1, 7), nb=0, progress=False)
    np.testing.assert_allclose(sel["bic_det"], ref.ics["bic"], rtol=1e-9)
    np.testing.assert_allclose(sel["aic"], ref.ics["aic"], rtol=1e-9)


def test_bic_recovers_true_order():
    y, u = simulate(2000, seed=4)
    sel = select_order(y, u, na=range(1, 6), nb=range(1, 5), nk=[0, 1], progress=False)
    assert sel.order == (2, 2, 1)
    assert sel.best["chosen"]
    best = VARX(*sel.order).fit(y, u)
    assert best.bic_ < VARX(1, 1, 1).fit(y, u).bic_


def test_choice_is_min_criterion_among_eligible():
    y, u = simulate(300, 5)
    for crit in ["bic", "aic", "rss_sss"]:
        sel = select_order(
            y,
            u,
            na=range(1, 7),
            nb=range(1, 5),
            nk=[0, 1],
            criterion=crit,
            min_spp=20,
            progress=False,
        )
        t = sel.table
        assert (t["eligible"] == (t["spp"] >= 20)).all()
        expected = t[t["eligible"]][crit].idxmin()
        assert bool(t.loc[expected, "chosen"])
        assert sel.criterion == crit


def test_full_paper_grid_counts():
    rng = np.random.default_rng(0)
    y, u = rng.standard_normal((3000, 3)), rng.standard_normal((3000, 4))
    sel = select_order(y, u, progress=False)
    assert len(sel) == 800
    row = sel.table.query("na == 12 and nb == 12 and nk == 0").iloc[0]
    assert row.n_params == 252 and row.spp == pytest.approx(83.33, abs=0.01)
    assert sel.n_obs == 3000 - 20


def test_no_eligible_order():
    y, u = simulate(200, seed=1)
    with pytest.raises(IdentificationError, match="no order has SPP >= min_spp = 1000"):
        select_order(y, u, na=[1, 2], nb=[1], nk=[0], min_spp=1000, progress=False)


def test_too_few_samples_and_rank_deficiency():
    y, u = simulate(200, seed=1)
    # largest order: k = 2*20 + 2*20 = 80, p_max = 20 -> needs 101 samples
    with pytest.raises(IdentificationError, match="at least 101 samples"):
        select_order(y[:90], u[:90], progress=False)
    u2 = u.copy()
    u2[:, 1] = 3.0
    with pytest.raises(IdentificationError, match="'u1' is constant"):
        select_order(y, u2, na=[1], nb=[1], nk=[0], progress=False)
    with pytest.raises(IdentificationError, match="'criterion'"):
        select_order(y, u, criterion="hqic", progress=False)


def test_summary_is_deterministic(sweep):
    text = sweep.summary()
    assert text == sweep.summary()
    assert f"chosen: VARX({sweep.na}, {sweep.nb}, {sweep.nk})" in text


# ---------------------------------------------------------------- edge of the grid
@pytest.fixture(scope="module")
def true_221():
    """Data of the known VARX(2, 2, 1): BIC picks (2, 2, 1) on wide enough grids."""
    return simulate(2000, seed=4)


@pytest.mark.parametrize(
    "grid,edge,reason",
    [
        (dict(na=range(1, 6), nb=range(1, 5), nk=[0, 1, 2]), {}, {}),
        (dict(na=range(1, 3), nb=range(1, 5), nk=[0, 1, 2]), {"na": "upper"}, {"na": "grid"}),
        (dict(na=range(1, 6), nb=range(1, 3), nk=[0, 1, 2]), {"nb": "upper"}, {"nb": "grid"}),
        (dict(na=range(1, 6), nb=range(1, 5), nk=[1, 2]), {"nk": "lower"}, {"nk": "grid"}),
        # a parameter searched over one value is never on an edge
        (dict(na=[2], nb=[2], nk=[1]), {}, {}),
    ],
)
def test_choice_on_the_edge_of_the_grid_is_flagged(true_221, grid, edge, reason):
    y, u = true_221
    sel = select_order(y, u, progress=False, **grid)
    assert sel.order == (2, 2, 1)
    assert sel.on_edge == edge and sel.edge_reason == reason
    warnings = [line for line in sel.summary().splitlines() if line.startswith("warning:")]
    assert len(warnings) == len(edge)
    for p, e in edge.items():
        assert any(f"chosen {p} = {getattr(sel, p)} is on the {e} edge" in w for w in warnings)


def test_edge_set_by_the_spp_floor_is_flagged(true_221):
    y, u = true_221
    wide = dict(na=range(1, 6), nb=range(0, 5), nk=[0, 1, 2], progress=False)
    t = select_order(y, u, **wide).table.set_index(["na", "nb", "nk"])["spp"]
    # a floor between SPP of (2, 2, 1) and of (3, 2, 1) = (2, 3, 1): larger na, nb ineligible
    floor = (t[(2, 2, 1)] + t[(3, 2, 1)]) / 2
    sel = select_order(y, u, min_spp=floor, **wide)
    assert sel.order == (2, 2, 1)
    assert sel.on_edge == {"na": "upper", "nb": "upper"}
    assert sel.edge_reason == {"na": "min_spp", "nb": "min_spp"}
    assert "larger na have SPP <" in sel.summary()
