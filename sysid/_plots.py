"""Figures of sysid results: the order-selection curve and the residual correlation
matrix function. matplotlib is imported inside each function, so importing sysid never
loads it; figures are built without pyplot (Agg canvas). Re-exported by
:mod:`reports.figures`, and drawn by :meth:`OrderSelection.plot` and
:meth:`ValidationResult.plot`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["new_figure", "plot_correlation_matrix", "plot_order_selection"]


def new_figure(figsize: tuple[float, float]) -> Any:
    """A constrained-layout matplotlib Figure on an Agg canvas (no pyplot, no display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_order_selection(selection: Any, ax: Any = None) -> Any:
    """BIC and RSS/SSS against the model order (the TSNN paper's figure 8).

    For each input delay ``nk`` one criterion curve (left axis) and one RSS/SSS curve
    (right axis, %) over ``na``, each point the best ``nb`` for that ``na`` (among the
    eligible orders when every ``na`` has one). Points below the SPP floor are hollow;
    the chosen order is starred.

    Parameters
    ----------
    selection : sysid.OrderSelection
        The result of :func:`sysid.select_order`.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = selection.to_frame()
    fig = new_figure((7.0, 4.2)) if ax is None else ax.figure
    ax = fig.add_subplot(1, 1, 1) if ax is None else ax
    ax2 = ax.twinx()
    crit = selection.criterion if selection.criterion in ("bic", "bic_det", "aic") else "bic"
    colors = ["C0", "C1", "C2", "C3", "C4", "C5"]
    for c, (nk, g) in enumerate(t.groupby("nk")):
        el = g[g["eligible"]]
        src = el if el["na"].nunique() == g["na"].nunique() else g
        curve = src.loc[src.groupby("na")[crit].idxmin()].sort_values("na")
        how = "best nb"
        col = colors[c % len(colors)]
        x = curve["na"].to_numpy()
        ok = curve["eligible"].to_numpy(bool)
        ax.plot(x, curve[crit], "-", color=col, label=f"{crit.upper()} (nk={nk}, {how})")
        ax.plot(x[ok], curve[crit].to_numpy()[ok], "o", color=col, ms=4)
        ax.plot(x[~ok], curve[crit].to_numpy()[~ok], "o", mfc="none", color=col, ms=4)
        ax2.plot(x, curve["rss_sss"], "--", color=col, alpha=0.7, label=f"RSS/SSS (nk={nk})")
    best = selection.best
    ax.plot(
        [best["na"]], [best[crit]], "*", color="k", ms=13,
        label=f"chosen VARX({selection.na}, {selection.nb}, {selection.nk})",
    )  # fmt: skip
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("model order na")
    ax.set_ylabel(crit.upper() + (" (ln trace)" if crit == "bic" else ""))
    ax2.set_ylabel("RSS/SSS (%)")
    ax.set_title(f"VARX order selection (SPP >= {selection.min_spp:g}, hollow: below)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    ax.grid(True, alpha=0.3)
    return fig


def plot_correlation_matrix(result: Any, ax: Any = None, *, which: str = "residual") -> Any:
    """Residual correlation matrix function with the ±band (the TSNN paper's figs. 13/14).

    One panel per pair: ``rho_ij(k)`` for lags 0..L as stems, the band
    ``±z_{1-alpha/2}/sqrt(N)`` dashed.

    Parameters
    ----------
    result : sysid.ValidationResult
        The result of :func:`sysid.validate`.
    ax : array of matplotlib Axes, optional
        ``m x m`` axes (``m x n`` for ``which="input"``); default a new figure.
    which : {"input", "residual"}, default="residual"
        Residual auto/cross-correlations, or residual-input cross-correlations.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from flightdata import FDIError

    if which not in ("input", "residual"):
        raise FDIError(
            f"parameter 'which' of plot_correlation_matrix must be one of ['input', "
            f"'residual'], got {which!r}"
        )
    R = result.acf if which == "residual" else result.ccf_input
    rows = list(result.y_names) or [f"e{i}" for i in range(R.shape[1])]
    cols = rows if which == "residual" else list(result.u_names)
    m, n = R.shape[1], R.shape[2]
    if n == 0:
        raise FDIError("the model has no inputs: nothing to plot for which='input'")
    if ax is None:
        fig = new_figure((2.3 * n + 0.6, 1.8 * m + 0.6))
        axes = np.asarray(fig.subplots(m, n, sharex=True, sharey=True, squeeze=False))
    else:
        axes = np.asarray(ax, dtype=object).reshape(m, n)
        fig = axes[0, 0].figure
    lags = np.arange(R.shape[0])
    b = result.band
    for i in range(m):
        for j in range(n):
            a = axes[i, j]
            a.vlines(lags, 0, R[:, i, j], color="C0", lw=1.2)
            a.plot(lags, R[:, i, j], "o", color="C0", ms=2.5)
            a.axhline(b, color="C3", ls="--", lw=0.9)
            a.axhline(-b, color="C3", ls="--", lw=0.9)
            a.axhline(0, color="k", lw=0.5)
            a.set_title(f"{rows[i]}[t] ~ {cols[j]}[t-k]", fontsize=8)
            if i == m - 1:
                a.set_xlabel("lag k (samples)", fontsize=8)
    what = "residual" if which == "residual" else "residual-input"
    fig.suptitle(
        f"{what} correlations, band ±{b:.3f} ({100 * (1 - result.alpha):g} %), "
        f"N = {result.n_obs}\n{result.verdict_title()}",
        fontsize=9,
    )
    return fig
