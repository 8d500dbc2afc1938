"""Figures of sysid results: the order-selection curve and the residual correlation
matrix function. matplotlib is imported inside each function, so importing sysid never
loads it; figures are built without pyplot (Agg canvas). Re-exported by
:mod:`reports.figures`, and drawn by :meth:`OrderSelection.plot` and
:meth:`ValidationResult.plot`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "fixed_margins",
    "new_figure",
    "plot_correlation_matrix",
    "plot_order_selection",
    "text_width",
    "tick_width",
    "title_y",
]


def new_figure(figsize: tuple[float, float]) -> Any:
    """A matplotlib Figure on an Agg canvas (no pyplot, no display), without a layout
    engine: each plot function places its axes with :func:`fixed_margins`.

    Notes
    -----
    Choice: fixed margins instead of constrained layout. The content of every figure is
    known when it is drawn (fonts and sizes are fixed, only a few labels vary, and those
    are measured with :func:`text_width`), while constrained layout costs a second
    drawing pass and its solver on every save: about a third of a report's figure time
    (issue 18).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def fixed_margins(
    fig: Any,
    *,
    left: float,
    right: float,
    top: float,
    bottom: float,
    hspace: float = 0.0,
    wspace: float = 0.0,
) -> Any:
    """Place the figure's subplot grid with margins and gaps given in inches.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure whose axes come from one grid (``fig.subplots``/``add_subplot``).
    left, right, top, bottom : float
        Space (in) between the figure edge and the grid: room for tick labels, axis
        labels, titles and legends outside the axes.
    hspace, wspace : float, default=0
        Gap (in) between rows and between columns of the grid.

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``, for chaining.
    """
    w, h = fig.get_size_inches()
    rows, cols = 1, 1
    if fig.axes and fig.axes[0].get_subplotspec() is not None:
        rows, cols = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
    # matplotlib's hspace/wspace are fractions of the mean axes height/width
    ax_h = max(h - top - bottom - (rows - 1) * hspace, 1e-3) / rows
    ax_w = max(w - left - right - (cols - 1) * wspace, 1e-3) / cols
    fig.subplots_adjust(
        left=left / w, right=1.0 - right / w, bottom=bottom / h, top=1.0 - top / h,
        hspace=hspace / ax_h, wspace=wspace / ax_w,
    )  # fmt: skip
    return fig


def text_width(strings: Any, fontsize: float) -> float:
    """Width (in) of the widest of ``strings`` set in the default font at ``fontsize`` pt,
    measured from the glyphs (no drawing), for margins that fit variable labels."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    prop = FontProperties(size=fontsize)
    widths = [text_to_path.get_text_width_height_descent(str(s), prop,
                                                         ismath=str(s).count("$") >= 2)[0]
              for s in strings]  # fmt: skip
    return max(widths, default=0.0) / 72.0


def tick_width(axis: Any) -> float:
    """Width (in) of the widest tick label a matplotlib Axis would draw now: its locator
    and formatter applied to the current view limits, as matplotlib does when drawing,
    but without creating the tick artists."""
    import matplotlib as mpl

    lo, hi = sorted(axis.get_view_interval())
    eps = 1e-9 * max(abs(lo), abs(hi), 1.0)
    texts = []
    pairs = [(axis.get_major_locator(), axis.get_major_formatter()),
             (axis.get_minor_locator(), axis.get_minor_formatter())]  # fmt: skip
    for locator, formatter in pairs:
        locs = np.asarray(locator(), dtype=float)
        labels = formatter.format_ticks(locs) if locs.size else []
        texts += [t for x, t in zip(locs, labels) if lo - eps <= x <= hi + eps and t]
    if not texts:
        return 0.0
    size = axis.get_tick_params().get("labelsize")
    if size is None:
        size = mpl.rcParams[f"{axis.axis_name}tick.labelsize"]
    return text_width(texts, mpl.font_manager.FontProperties(size=size).get_size_in_points())


def title_y(*axes: Any) -> float | None:
    """Title position for :meth:`Axes.set_title`: 1.0 (fixed, so matplotlib does not
    measure the axes to place it), or None (its automatic position) when a y axis shows
    an offset or scale text such as ``1e6`` at its top, which the automatic position
    keeps clear of the title."""
    for ax in axes:
        fmt = ax.yaxis.get_major_formatter()
        if hasattr(fmt, "get_offset"):
            fmt.set_locs(ax.yaxis.get_major_locator()())
            if fmt.get_offset():
                return None
    return 1.0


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
    own = ax is None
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
    # a fixed title position (y given) spares matplotlib measuring the axes to place it
    ax.set_title(f"VARX order selection (SPP >= {selection.min_spp:g}, hollow: below)",
                 y=title_y(ax, ax2) if own else None)  # fmt: skip
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    ax.grid(True, alpha=0.3)
    if own:
        # tick labels (10 pt) + axis label (10 pt) on both sides; title (12 pt) on top
        fixed_margins(fig, left=0.8, right=0.8, top=0.4, bottom=0.55)
        fixed_margins(fig, left=0.42 + tick_width(ax.yaxis), right=0.42 + tick_width(ax2.yaxis),
                      top=0.4, bottom=0.55)  # fmt: skip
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
    own = ax is None
    if own:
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
            a.set_title(f"{rows[i]}[t] ~ {cols[j]}[t-k]", fontsize=8, y=1.0 if own else None)
            if i == m - 1:
                a.set_xlabel("lag k (samples)", fontsize=8)
    what = "residual" if which == "residual" else "residual-input"
    fig.suptitle(
        f"{what} correlations, band ±{b:.3f} ({100 * (1 - result.alpha):g} %), "
        f"N = {result.n_obs}\n{result.verdict_title()}",
        fontsize=9,
    )
    if own:
        # two-line suptitle (9 pt) on top, a title (8 pt) over every panel, tick labels
        # (10 pt) left and below, the lag label (8 pt) below the last row
        fixed_margins(fig, left=0.5, right=0.12, top=0.62, bottom=0.5, hspace=0.3, wspace=0.1)
        fixed_margins(fig, left=0.12 + tick_width(axes[0, 0].yaxis), right=0.12, top=0.62,
                      bottom=0.5, hspace=0.3, wspace=0.1)  # fmt: skip
    return fig
