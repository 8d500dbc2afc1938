"""Figures of multirotor-fdi. Every function takes a results object and ``ax=None`` and
returns the matplotlib Figure; matplotlib is imported lazily, and figures are built
without pyplot (``matplotlib.figure.Figure``, Agg canvas), so nothing depends on a display.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "plot_order_selection",
    "plot_correlation_matrix",
    "plot_time_history",
    "plot_monitoring_timeline",
    "plot_confusion_matrix",
]


# --------------------------------------------------------------------------- sysid
def _new_figure(figsize: tuple[float, float]) -> Any:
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
    fig = _new_figure((7.0, 4.2)) if ax is None else ax.figure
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
        fig = _new_figure((2.3 * n + 0.6, 1.8 * m + 0.6))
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


# --------------------------------------------------------------------------- reports
def plot_time_history(
    flight: Any, ax: Any = None, *, max_seconds: float | None = None, title: str | None = None
) -> Any:
    """Time history of a flight's outputs and inputs (the papers' figs. 7, 10 and 11).

    Parameters
    ----------
    flight : flightdata.Flight
        The flight; ``meta["fault_onset_s"]`` (s, flight clock) is marked by a dashed line.
    ax : matplotlib Axes, optional
        Draw only the outputs y on these axes. Default: a new figure with two panels,
        outputs y (top) and inputs u (bottom, when the flight has inputs).
    max_seconds : float, optional
        Show only the first ``max_seconds`` seconds of the flight.
    title : str, optional
        Title; default the flight's name and label.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(flight.t, dtype=float) - float(flight.t[0])
    keep = np.ones(t.shape, bool) if max_seconds is None else t <= float(max_seconds)
    if ax is None:
        rows = 2 if flight.n else 1
        fig = _new_figure((7.0, 1.4 + 1.7 * rows))
        axes = np.atleast_1d(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
    else:
        fig, axes = ax.figure, np.array([ax])
    panels = [(flight.y, flight.y_names, flight.y_units, "outputs y")]
    if flight.n and len(axes) > 1:
        panels.append((flight.u, flight.u_names, flight.u_units, "inputs u"))
    onset = flight.meta.get("fault_onset_s")
    for a, (x, names, units, what) in zip(axes, panels):
        for j, name in enumerate(names):
            a.plot(t[keep], x[keep, j], lw=0.7, label=str(name))
        unit = units[0] if units and len(set(units)) == 1 and units[0] else ""
        a.set_ylabel(what + (f" ({unit})" if unit else ""), fontsize=8)
        a.legend(fontsize=6, loc="upper right", ncol=min(len(names), 6), frameon=False)
        a.tick_params(labelsize=7)
        a.grid(True, alpha=0.3)
        if onset is not None:
            a.axvline(float(onset) - float(flight.t[0]), color="C3", ls="--", lw=0.9)
    axes[-1].set_xlabel("time since the first sample (s)", fontsize=8)
    label = f" ({flight.label})" if flight.label else ""
    axes[0].set_title(title or f"{flight.name}{label}", fontsize=9)
    return fig


def plot_monitoring_timeline(
    timeline: Any,
    ax: Any = None,
    *,
    title: str | None = None,
    healthy: str = "healthy",
    onset_s: float | None = None,
) -> Any:
    """Online monitoring of one flight with decision markers (the papers' figs. 9 and 15).

    With a finite statistic and threshold (statistical detectors) the statistic is drawn
    against the threshold (log scale when it spans more than three decades); otherwise
    (learned detectors) the decided and the true class are drawn over time. Windows
    decided faulty carry a red cross; windows whose truth is a fault are shaded.

    Parameters
    ----------
    timeline : pandas.DataFrame
        One row per window, as from ``detect.monitor``: ``t_end`` (s), ``decision``,
        ``truth``, and ``statistic``, ``threshold`` where the detector has them.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    title : str, optional
        Axes title.
    healthy : str, default="healthy"
        The healthy label.
    onset_s : float, optional
        Fault onset (s, the flight's clock, as ``t_end``), drawn as a dashed red line;
        default ``timeline.attrs["fault_onset_s"]`` when set.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if onset_s is None:
        onset_s = getattr(timeline, "attrs", {}).get("fault_onset_s")
    fig = _new_figure((7.0, 2.5)) if ax is None else ax.figure
    ax = fig.add_subplot(1, 1, 1) if ax is None else ax
    t = timeline["t_end"].to_numpy(dtype=float)
    dec = timeline["decision"].astype(str).to_numpy()
    truth = timeline["truth"].astype(str).to_numpy() if "truth" in timeline else dec
    fault = dec != healthy
    nan = np.full(t.shape, np.nan)
    stat = timeline["statistic"].to_numpy(dtype=float) if "statistic" in timeline else nan
    thr = timeline["threshold"].to_numpy(dtype=float) if "threshold" in timeline else nan
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    for i in np.flatnonzero(truth != healthy):
        ax.axvspan(t[i] - dt, t[i], color="0.88", lw=0)
    if np.isfinite(stat).any() and np.isfinite(thr).any():
        ax.plot(t, stat, lw=0.8, color="C0", label="statistic")
        ax.plot(t, thr, lw=0.8, color="k", ls="--", label="threshold")
        ax.plot(t[fault], stat[fault], "x", color="C3", ms=4, label="decided faulty")
        pos = stat[np.isfinite(stat) & (stat > 0)]
        if pos.size and pos.max() / max(pos.min(), 1e-300) > 1e3:
            ax.set_yscale("log")
        ax.set_ylabel("statistic", fontsize=8)
    else:
        classes = [healthy] + sorted((set(dec) | set(truth)) - {healthy})
        code = {c: k for k, c in enumerate(classes)}
        ax.step(t, [code[c] for c in truth], where="post", color="0.4", lw=1.0, label="truth")
        yd = np.array([code[c] for c in dec], dtype=float)
        ax.plot(t, yd, ".", color="C0", ms=3, label="decision")
        ax.plot(t[fault], yd[fault], "x", color="C3", ms=4, label="decided faulty")
        ax.set_yticks(range(len(classes)))
        ax.set_yticklabels(classes, fontsize=7)
    if onset_s is not None:
        ax.axvline(float(onset_s), color="C3", ls="--", lw=0.9, label="fault onset")
    ax.set_xlabel("time, end of window (s)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False, ncol=4)
    if title:
        ax.set_title(title, fontsize=9, loc="left")
    return fig


def plot_confusion_matrix(
    confusion: Any, ax: Any = None, *, title: str | None = None, normalize: bool = True
) -> Any:
    """Confusion matrix heat map (the TSNN paper's table 6).

    Parameters
    ----------
    confusion : pandas.DataFrame
        Window counts: true classes as rows, decided classes as columns.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    title : str, optional
        Axes title.
    normalize : bool, default=True
        Colour by the share of each true class (row %); cells show count and row %.

    Returns
    -------
    matplotlib.figure.Figure
    """
    counts = confusion.to_numpy(dtype=float)
    rows = counts.sum(axis=1, keepdims=True)
    share = np.divide(counts, rows, out=np.zeros_like(counts), where=rows > 0)
    size = (max(3.2, 1.6 + 0.9 * counts.shape[1]), max(2.2, 1.2 + 0.6 * counts.shape[0]))
    fig = _new_figure(size) if ax is None else ax.figure
    ax = fig.add_subplot(1, 1, 1) if ax is None else ax
    ax.imshow(share if normalize else counts, cmap="Blues", vmin=0, aspect="auto")
    for i in range(counts.shape[0]):
        for j in range(counts.shape[1]):
            ax.text(
                j, i, f"{int(counts[i, j])}\n{100 * share[i, j]:.1f} %", ha="center",
                va="center", fontsize=7, color="white" if share[i, j] > 0.6 else "black",
            )  # fmt: skip
    ax.set_xticks(range(counts.shape[1]))
    ax.set_xticklabels([str(c) for c in confusion.columns], fontsize=7, rotation=20)
    ax.set_yticks(range(counts.shape[0]))
    ax.set_yticklabels([str(c) for c in confusion.index], fontsize=7)
    ax.set_xlabel("decision", fontsize=8)
    ax.set_ylabel("truth", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return fig
