"""VARX order selection over a grid, from one regressor and one orthogonal factorisation.

Every candidate ``(na, nb, nk)`` is scored on the same regression rows (each flight drops
the largest start-up ``p_max`` of the grid, as statsmodels' ``VAR.select_order`` does), so
the criteria are comparable. The largest regressor is factorised once, block by block
(the R factor of ``[Phi | Y]`` by TSQR, :mod:`sysid._lsq`: time linear in N, memory of
one block, Q never formed); each input block ``(nb, nk)`` then needs only a QR of a
permuted copy of the small triangular factor, and all output orders ``na`` of that block
follow from one reverse cumulative sum (order-recursive least squares).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from flightdata import Flight, IdentificationError, Summary

from ._fit import information_criteria
from ._lsq import first_dependent_column, qr_factor, regressor_factor
from ._regressors import as_segments, check_inputs_vary, column_labels, max_lag
from ._validation import check_option, check_orders

__all__ = ["OrderSelection", "select_order", "CRITERIA"]

#: Criteria ``select_order`` can minimise (columns of the table).
CRITERIA = ("aic", "bic", "bic_det", "rss_sss")

_COLUMNS = [
    "na",
    "nb",
    "nk",
    "n_params",
    "spp",
    "bic",
    "bic_det",
    "aic",
    "rss_sss",
    "max_lag",
    "eligible",
    "chosen",
]


class OrderSelection(pd.DataFrame):
    """The result of :func:`select_order`: the sweep table, a DataFrame, and the choice.

    A :class:`pandas.DataFrame` with one row per candidate (columns ``na, nb, nk,
    n_params`` (d), ``spp``, ``bic`` (ln trace), ``bic_det``, ``aic``, ``rss_sss`` (%),
    ``max_lag``, ``eligible`` (``spp >= min_spp``), ``chosen``), carrying the choice and
    the sweep's facts as attributes. Operations that make a new frame (filtering,
    sorting, ``copy()``) return plain DataFrames; the attributes belong to the result.

    Attributes
    ----------
    criterion : str
        The criterion minimised.
    min_spp : float
        The samples-per-parameter floor for eligibility.
    na, nb, nk : int
        The chosen order (the columns of the same names: ``sel["na"]``).
    n_obs : int
        Regression rows every candidate was scored on (N_eff).
    n_samples : int
        Samples before lag start-up (N, used in SPP).
    trend : str
        ``"n"`` or ``"c"``.
    on_edge : dict of str to str
        The parameters whose chosen value sits on an edge of the searched grid, with
        the edge: ``"upper"`` (no eligible candidate with a larger value and the other
        two parameters as chosen: the largest value of the grid, or the larger ones fall
        below ``min_spp``) or ``"lower"`` (the smallest value of the grid, when that is
        above 0). Empty when the choice is inside the grid. A parameter searched over a
        single value is never on an edge. The best order may lie outside the grid:
        widen it (or add data, for an SPP edge) before trusting the choice.
    edge_reason : dict of str to str
        For each parameter of ``on_edge``: ``"grid"`` (the end of the candidate values)
        or ``"min_spp"`` (larger values exist but are not eligible).
    """

    _metadata = [
        "criterion",
        "min_spp",
        "na",
        "nb",
        "nk",
        "n_obs",
        "n_samples",
        "trend",
        "on_edge",
        "edge_reason",
    ]

    def __init__(
        self,
        table: pd.DataFrame,
        *,
        criterion: str,
        min_spp: float,
        na: int,
        nb: int,
        nk: int,
        n_obs: int,
        n_samples: int,
        trend: str = "n",
        on_edge: dict[str, str] | None = None,
        edge_reason: dict[str, str] | None = None,
    ) -> None:
        super().__init__(table)
        self.criterion = criterion
        self.min_spp = min_spp
        self.na = na
        self.nb = nb
        self.nk = nk
        self.n_obs = n_obs
        self.n_samples = n_samples
        self.trend = trend
        self.on_edge = dict(on_edge or {})
        self.edge_reason = dict(edge_reason or {})

    def edge_notes(self) -> list[str]:
        """One sentence per parameter of :attr:`on_edge` (empty when inside the grid)."""
        t = self.table
        out = []
        for p, edge in self.on_edge.items():
            v = getattr(self, p)
            values = sorted(int(x) for x in t[p].unique())
            if edge == "lower":
                what = f"the smallest candidate ({p} in {_span(values)})"
                todo = f"add {p} = {v - 1}"
            elif self.edge_reason.get(p) == "min_spp":
                what = f"the largest eligible candidate (larger {p} have SPP < {self.min_spp:g})"
                todo = "add data or lower min_spp"
            else:
                what = f"the largest candidate ({p} in {_span(values)})"
                todo = f"widen the grid to {p} = {v + 1} and beyond"
            out.append(
                f"the chosen {p} = {v} is on the {edge} edge of the order grid: {what}; "
                f"the best order may lie outside, {todo}"
            )
        return out

    @property
    def _constructor(self) -> type[pd.DataFrame]:
        return pd.DataFrame

    @property
    def table(self) -> pd.DataFrame:
        """The sweep table as a plain DataFrame (a copy)."""
        return pd.DataFrame(self, copy=True)

    @property
    def order(self) -> tuple[int, int, int]:
        """The chosen ``(na, nb, nk)``."""
        return (self.na, self.nb, self.nk)

    @property
    def best(self) -> pd.Series:
        """The chosen row of the table."""
        t = self.table
        return t.loc[t["chosen"]].iloc[0]

    def to_frame(self) -> pd.DataFrame:
        """The sweep table as a plain DataFrame (a copy)."""
        return self.table

    def plot(self, ax: Any = None) -> Any:
        """BIC and RSS/SSS against the order (:func:`sysid._plots.plot_order_selection`,
        also :func:`reports.figures.plot_order_selection`); returns the matplotlib Axes.

        This replaces pandas' ``DataFrame.plot`` on the selection table; use
        ``sel.to_frame().plot(...)`` for that.
        """
        from ._plots import plot_order_selection

        fig = plot_order_selection(self, ax)
        return ax if ax is not None else fig.axes[0]

    def summary(self, top: int = 10) -> Summary:
        """The ``top`` eligible orders by criterion, and the choice. Deterministic text."""
        t = self.table
        el = t[t["eligible"]].sort_values([self.criterion, "n_params"]).head(top)
        cols = ["na", "nb", "nk", "n_params", "spp", "bic", "bic_det", "aic", "rss_sss"]
        body = el[cols].to_string(
            index=False,
            formatters={
                "spp": "{:.2f}".format,
                "bic": "{:.5f}".format,
                "bic_det": "{:.5f}".format,
                "aic": "{:.5f}".format,
                "rss_sss": "{:.4f}".format,
            },
        )
        b = self.best
        return Summary(
            "\n".join(
                [
                    f"VARX order selection: {len(t)} orders scored on N_eff = {self.n_obs} rows "
                    f"(N = {self.n_samples} samples), criterion = {self.criterion!r}, "
                    f"SPP >= {self.min_spp:g} ({int(t['eligible'].sum())} eligible)",
                    body,
                    f"chosen: VARX({self.na}, {self.nb}, {self.nk})  d = {int(b['n_params'])}  "
                    f"SPP = {b['spp']:.2f}  BIC = {b['bic']:.5f}  RSS/SSS = {b['rss_sss']:.4f} %",
                    *(f"warning: {w}" for w in self.edge_notes()),
                ]
            ),
            "VARX order selection",
        )


def _span(values: list[int]) -> str:
    contiguous = values == list(range(values[0], values[-1] + 1))
    return f"{values[0]}..{values[-1]}" if contiguous else str(values)


def _edges(table: pd.DataFrame, best: int, grids: dict[str, list[int]]) -> dict[str, str]:
    """Which chosen parameters sit on an edge of the grid (see ``OrderSelection.on_edge``)."""
    row = table.loc[best]
    out: dict[str, str] = {}
    for p, values in grids.items():
        if len(values) < 2 or (p == "nk" and int(row["nb"]) == 0):
            continue
        v = int(row[p])
        others = [q for q in grids if q != p and not (q == "nk" and p == "nb")]
        same = np.logical_and.reduce([table[q] == row[q] for q in others])
        if p == "nb":  # nb = 0 rows are scored once, with the first nk
            same &= (table["nk"] == row["nk"]) | (table["nb"] == 0)
        larger = table[same & (table[p] > v)]
        if not bool(larger["eligible"].any()):
            out[p] = "upper:grid" if larger.empty else "upper:min_spp"
        elif v == min(values) and v > 0:
            out[p] = "lower:grid"
    return out


def _progress(total: int, progress: bool | None) -> Any:
    from tqdm.auto import tqdm

    disable = (not sys.stderr.isatty()) if progress is None else not progress
    return tqdm(total=total, desc="VARX orders", unit="order", disable=disable, leave=False)


def select_order(
    data: Flight | Sequence[Flight] | np.ndarray,
    u: np.ndarray | None = None,
    *,
    na: int | Iterable[int] = range(1, 21),
    nb: int | Iterable[int] = range(1, 21),
    nk: int | Iterable[int] = range(0, 2),
    criterion: str = "bic",
    min_spp: float = 15.0,
    trend: str = "n",
    progress: bool | None = None,
) -> OrderSelection:
    r"""Score every VARX order of a grid and choose one.

    .. math::

        \mathrm{BIC} = \ln \operatorname{tr} \hat\Sigma + d \ln(N) / N, \qquad
        d = m (m n_a + n n_b), \qquad \mathrm{SPP} = N (m + n) / d

    Parameters
    ----------
    data : Flight, list of Flight, or array_like of shape (N, m)
        Estimation data (regressor rows never straddle two flights).
    u : array_like of shape (N, n), optional
        Inputs when ``data`` is an array.
    na, nb, nk : int or iterable of int
        Candidate output orders, input lag counts and input delays (samples).
        ``nb = 0`` candidates (plain VAR) are scored once, not once per ``nk``.
    criterion : {"aic", "bic", "bic_det", "rss_sss"}, default="bic"
        What is minimised; ``"bic"`` is the paper's trace form.
    min_spp : float, default=15
        Orders with fewer samples per parameter are listed but not eligible.
    trend : {"n", "c"}, default="n"
        Intercept or not, for every candidate.
    progress : bool, optional
        Show a tqdm progress bar; default only when stderr is a terminal.

    Returns
    -------
    OrderSelection
        The table (one row per order) and the chosen order.

    Raises
    ------
    IdentificationError
        When the data cannot support the largest order (the message says how many
        samples are needed), the regressor is rank deficient, or no order is eligible.

    Notes
    -----
    Algorithm: with :math:`[\Phi\; Y] = Q [R_{11}\; R_{12};\; 0\; R_{22}]` computed once
    for the largest regressor, the residual cross-product of any column subset
    :math:`J` is :math:`R_{22}^T R_{22} + T^T T + \sum_{r \geq |J|} z_r z_r^T`, where
    :math:`[R_2\; z;\; 0\; T]` is the triangular factor of :math:`[R_{11}[:, J']\; R_{12}]`
    (:math:`J` leading in the ordering :math:`J'`). Ordering the columns as
    [inputs of (nb, nk), y lags 1..na_max] makes every ``na`` a leading block, so one
    small QR per ``(nb, nk)`` scores all ``na``. Everything stays orthogonal (no normal
    equations), and the table equals separate fits on the same rows to rounding.

    Choice: every candidate is scored on the rows left after the grid's largest
    start-up ``p_max``; ``N`` in the criteria is that common row count, while SPP uses the
    samples before start-up (the paper's convention).

    Examples
    --------
    >>> import numpy as np
    >>> from sysid import select_order
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal((600, 1))
    >>> y = np.zeros((600, 1))
    >>> for t in range(2, 600):
    ...     y[t] = 0.5 * y[t - 1] - 0.3 * y[t - 2] + u[t - 1] + 0.1 * rng.standard_normal(1)
    >>> sel = select_order(y, u, na=range(1, 5), nb=range(1, 4), nk=[0, 1], progress=False)
    >>> sel.order
    (2, 1, 1)
    """
    owner = "select_order"
    NA = check_orders(na, "na", owner=owner)
    NB = check_orders(nb, "nb", owner=owner)
    NK = check_orders(nk, "nk", owner=owner)
    criterion = check_option(criterion, "criterion", CRITERIA, owner=owner)
    trend = check_option(trend, "trend", ("c", "n"), owner=owner)
    min_spp = float(min_spp)
    segs = as_segments(data, u, owner=owner)
    m, n = segs.m, segs.n
    if max(NB) > 0:
        if n == 0:
            raise IdentificationError(
                f"select_order: nb = {NB} needs inputs, but the data have none; pass u or "
                "flights with inputs, or nb=0 for plain VAR orders"
            )
        check_inputs_vary(segs, owner)
    # candidate input blocks (nb, nk); nb = 0 once
    blocks = [(b, k) for b in NB for k in NK if b > 0]
    if 0 in NB:
        blocks.insert(0, (0, NK[0]))
    n_trend = int(trend == "c")
    na_max = max(NA)
    p_max = max(max_lag(a, b, k) for a in NA for b, k in blocks)
    y_lags = list(range(1, na_max + 1))
    u_lo = min(k for b, k in blocks if b > 0) if max(NB) > 0 else 0
    u_hi = max(k + b - 1 for b, k in blocks if b > 0) if max(NB) > 0 else -1
    u_lags = list(range(u_lo, u_hi + 1))
    K = m * len(y_lags) + n * len(u_lags) + n_trend
    # the largest candidate needs k_max + 1 rows on top of p_max start-up samples
    k_max = m * na_max + n * max(NB) + n_trend
    n_rows = sum(max(y.shape[0] - p_max, 0) for y in segs.y)
    short = [(nm, y.shape[0]) for nm, y in zip(segs.names, segs.y) if y.shape[0] <= p_max]
    if short or n_rows < k_max + 1:
        got = ", ".join(f"{a}: {b}" for a, b in short) if short else f"{n_rows} rows"
        raise IdentificationError(
            f"select_order: the largest order VARX({na_max}, {max(NB)}, .) has "
            f"k = {k_max} regressors per equation and the grid's start-up is p_max = "
            f"{p_max} samples per flight, so the data need at least {p_max + k_max + 1} "
            f"samples in one flight; got {got}; lower the largest na/nb or pass longer flights"
        )
    N_eff = n_rows
    # R of [Phi | Y] by blocked TSQR: R11 (K x K), R12 = Q'Y (K x m), R22 (m x m)
    R = regressor_factor(segs, y_lags, u_lags, p_max, trend == "c", owner=owner)
    R11, R12, R22 = R[:K, :K], R[:K, K:], R[K:, K:]
    bad = first_dependent_column(R11, 1e-10)
    if bad is not None:
        labels = column_labels(segs.y_names, segs.u_names, y_lags, u_lags, trend == "c")
        raise IdentificationError(
            f"select_order: the largest regressor is rank deficient: column "
            f"{labels[bad[0]]!r} is a linear combination of the columns before it; "
            "drop constant or duplicated channels, or lower the orders"
        )
    S_full = R22.T @ R22
    YtY = np.sum([np.einsum("ti,ti->i", y[p_max:], y[p_max:]) for y in segs.y], axis=0)

    def ucols(b: int, k: int) -> list[int]:
        base = m * na_max
        return [base + (lag - u_lo) * n + j for lag in range(k, k + b) for j in range(n)]

    trend_col = [K - 1] if n_trend else []
    rows: list[tuple] = []
    S_list: list[np.ndarray] = []
    bar = _progress(len(blocks) * len(NA), progress)
    for b, k in blocks:
        lead = trend_col + ucols(b, k)
        cols = lead + list(range(m * na_max))
        kk = len(cols)
        # rows of R11[:, cols] below its last used column are zero: those rows of R12
        # only add to what no column fits
        r = max(cols) + 1
        A = np.empty((r, kk + m), order="F")
        A[:, :kk] = R11[:r, cols]
        A[:, kk:] = R12[:r]
        # R of [R11[:, cols] | R12] = [[R2, z], [0, T]]: z = Q2' R12, T'T = what no column fits
        R_aug = qr_factor(A)
        z, T = R_aug[:kk, kk:], R_aug[kk:, kk:]
        # tail[j] = T'T + sum_{r >= j} z_r z_r^T: the part of Y the first j columns miss
        outer = z[:, :, None] * z[:, None, :]
        tail = np.cumsum(outer[::-1], axis=0)[::-1]
        miss = T.T @ T + R12[r:].T @ R12[r:]
        tail = np.concatenate([tail, np.zeros((1, m, m))]) + miss
        for a in NA:
            if a == 0 and b == 0:
                continue
            j = len(lead) + m * a
            S_list.append(S_full + tail[j])
            rows.append((a, b, k if b > 0 else 0, m * (m * a + n * b + n_trend)))
        bar.update(len(NA))
    bar.close()

    S = np.stack(S_list)
    d = np.array([r[3] for r in rows], dtype=np.int64)
    crit = information_criteria(S, YtY, N_eff, d)
    n_used = np.array([n if r[1] > 0 else 0 for r in rows])
    table = pd.DataFrame(
        {
            "na": [r[0] for r in rows],
            "nb": [r[1] for r in rows],
            "nk": [r[2] for r in rows],
            "n_params": d,
            # SPP = N (m + n) / d, N before lag start-up
            "spp": segs.n_samples * (m + n_used) / d,
            "bic": crit["bic"],
            "bic_det": crit["bic_det"],
            "aic": crit["aic"],
            "rss_sss": crit["rss_sss"],
            "max_lag": [max_lag(r[0], r[1], r[2]) for r in rows],
        }
    )
    table = table.sort_values(["nk", "nb", "na"], kind="stable").reset_index(drop=True)
    table["eligible"] = table["spp"] >= min_spp
    if not table["eligible"].any():
        i = int(table["spp"].idxmax())
        raise IdentificationError(
            f"select_order: no order has SPP >= min_spp = {min_spp:g}; the largest SPP is "
            f"{table.loc[i, 'spp']:.2f} at VARX({table.loc[i, 'na']}, {table.loc[i, 'nb']}, "
            f"{table.loc[i, 'nk']}); pass more data, smaller orders or a lower min_spp"
        )
    score = table[criterion].where(table["eligible"], math.inf)
    best = int(np.argmin(score.to_numpy()))
    table["chosen"] = False
    table.loc[best, "chosen"] = True
    table = table[_COLUMNS]
    edges = _edges(table, best, {"na": NA, "nb": NB, "nk": NK})
    return OrderSelection(
        table=table,
        criterion=criterion,
        min_spp=min_spp,
        na=int(table.loc[best, "na"]),
        nb=int(table.loc[best, "nb"]),
        nk=int(table.loc[best, "nk"]),
        n_obs=int(N_eff),
        n_samples=int(segs.n_samples),
        trend=trend,
        on_edge={p: e.split(":")[0] for p, e in edges.items()},
        edge_reason={p: e.split(":")[1] for p, e in edges.items()},
    )
