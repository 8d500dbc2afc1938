"""Figures of multirotor-fdi, all in one namespace. Every function takes a results object
and ``ax=None`` and returns the matplotlib Figure; matplotlib is imported lazily, and
figures are built without pyplot (``matplotlib.figure.Figure``, Agg canvas), so nothing
depends on a display.

The figures of ``sysid`` and ``detect`` results are drawn by their own packages
(``sysid/_plots.py``, ``detect/_plots.py``, re-exported here), so that their results'
``.plot()`` methods work without importing this upper layer (see docs/concepts.md,
"Plots").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from detect._plots import plot_monitoring_timeline, plot_monitoring_timelines
from sysid._plots import (
    fixed_margins,
    new_figure,
    plot_correlation_matrix,
    plot_order_selection,
    text_width,
    tick_width,
    title_y,
)

__all__ = [
    "plot_order_selection",
    "plot_correlation_matrix",
    "plot_time_history",
    "plot_monitoring_timeline",
    "plot_monitoring_timelines",
    "plot_confusion_matrix",
    "plot_detector_comparison",
    "plot_ablation",
    "plot_axis_fusion",
]


def _new_figure(figsize: tuple[float, float]) -> Any:
    return new_figure(figsize)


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
        Draw all outputs y on these axes. Default: a new figure with one panel per
        output (each on its own scale, so a large yaw rate does not flatten roll and
        pitch) and one panel of the inputs u below (when the flight has inputs).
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
    y_names = list(flight.y_names)
    y_units = list(flight.y_units) if flight.y_units else [""] * len(y_names)
    # one panel per output (yaw rate is often ten times roll/pitch and would hide them),
    # all inputs in one panel below
    panels = [(flight.y[:, [j]], [y_names[j]], [y_units[j]], y_names[j]) for j in range(flight.m)]
    if flight.n:
        panels.append((flight.u, flight.u_names, flight.u_units, "inputs u"))
    own = ax is None
    if own:
        heights = [1.0] * flight.m + ([1.4] if flight.n else [])
        fig = _new_figure((7.0, 0.9 + 0.95 * sum(heights)))
        axes = np.atleast_1d(
            fig.subplots(
                len(panels), 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": heights}
            )[:, 0]
        )
    else:
        fig, axes = ax.figure, np.array([ax])
        panels = [(flight.y, flight.y_names, flight.y_units, "outputs y")]
    onset = flight.meta.get("fault_onset_s")
    for k, (a, (x, names, units, what)) in enumerate(zip(axes, panels)):
        for j, name in enumerate(names):
            a.plot(t[keep], x[keep, j], lw=0.7, color=f"C{k if len(names) == 1 else j}",
                   label=str(name))  # fmt: skip
        unit = units[0] if units and len(set(units)) == 1 and units[0] else ""
        a.set_ylabel(what + (f"\n({unit})" if unit else ""), fontsize=7)
        if len(names) > 1:
            a.legend(fontsize=6, loc="upper right", ncol=min(len(names), 6), frameon=False)
        a.tick_params(labelsize=6.5)
        a.grid(True, alpha=0.3)
        if onset is not None:
            a.axvline(float(onset) - float(flight.t[0]), color="C3", ls="--", lw=0.9)
    axes[-1].set_xlabel("time since the first sample (s)", fontsize=8)
    label = f" ({flight.label})" if flight.label else ""
    axes[0].set_title(title or f"{flight.name}{label}", fontsize=9,
                      y=title_y(axes[0]) if own else None)  # fmt: skip
    if onset is not None:
        axes[0].annotate("fault onset", (float(onset) - float(flight.t[0]), 1.0),
                         xycoords=("data", "axes fraction"), fontsize=6, color="C3",
                         ha="left", va="bottom")  # fmt: skip
    if own:
        # the widest panel label (two lines of 7 pt, rotated) and tick labels (6.5 pt) on
        # the left; the title (9 pt) on top; tick labels and the x label (8 pt) below
        fixed_margins(fig, left=0.8, right=0.1, top=0.3, bottom=0.42, hspace=0.08)
        tick = max(tick_width(a.yaxis) for a in axes)
        fixed_margins(fig, left=0.42 + tick, right=0.1, top=0.3, bottom=0.42, hspace=0.08)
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
    own = ax is None
    fig = _new_figure(size) if own else ax.figure
    ax = fig.add_subplot(1, 1, 1) if own else ax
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
        ax.set_title(title, fontsize=9, y=1.0 if own else None)
    if own:
        # class names (7 pt) left and below (turned by 20 degrees), axis labels (8 pt)
        rows_w = text_width(confusion.index, 7)
        cols_w = text_width(confusion.columns, 7)
        below = cols_w * np.sin(np.radians(20)) + 0.1 * np.cos(np.radians(20))
        fixed_margins(fig, left=0.32 + rows_w, right=0.12, top=0.3 if title else 0.1,
                      bottom=0.36 + below)  # fmt: skip
    return fig


# --------------------------------------------------------------------------- comparisons
def _interval(row: Any, key: str) -> tuple[float, float, float]:
    """(value, lo, hi) of a rate in a headline row: the ``<key>_lo``/``_hi`` bounds, which
    :func:`detect.metrics.timeline_metrics` computes with flights as clusters."""
    v = float(row.get(key, np.nan))
    return v, float(row.get(f"{key}_lo", np.nan)), float(row.get(f"{key}_hi", np.nan))


def _score_key(row: Any) -> str:
    return "accuracy" if np.isfinite(float(row.get("accuracy", np.nan))) else "detection"


def _bars(ax: Any, labels: list[str], vals: list[tuple[float, float, float]], colors: list[str],
          hatches: list[str]) -> None:  # fmt: skip
    y = np.arange(len(labels))[::-1]
    v = np.array([x[0] for x in vals], float)
    lo = np.array([x[1] for x in vals], float)
    hi = np.array([x[2] for x in vals], float)
    bars = ax.barh(y, np.nan_to_num(v), color=colors, edgecolor="0.25", lw=0.6, height=0.62)
    for b, h in zip(bars, hatches):
        b.set_hatch(h)
    ok = np.isfinite(lo) & np.isfinite(hi)
    err = np.vstack([np.clip(v - lo, 0, None), np.clip(hi - v, 0, None)])
    ax.errorbar(v[ok], y[ok], xerr=err[:, ok], fmt="none", ecolor="k", elinewidth=0.9,
                capsize=2.5)  # fmt: skip
    for yi, vi in zip(y, v):
        if np.isfinite(vi):
            ax.text(min(vi, 100.0) + 1.0, yi + 0.18, f"{vi:.1f}", fontsize=6, va="bottom")
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_xlim(0, 105)
    ax.tick_params(axis="x", labelsize=7)
    ax.grid(True, axis="x", alpha=0.3)


def plot_detector_comparison(metrics: Any, ax: Any = None, *, title: str | None = None) -> Any:
    """Every detector of one dataset side by side: accuracy and false-alarm rate with
    95 % intervals; the plain-statistics baseline hatched and its score a dotted line.

    Parameters
    ----------
    metrics : pandas.DataFrame
        Rows of the headline table (:attr:`reports.Assessment.metrics`) of one dataset:
        ``detector, type, status, accuracy(_lo/_hi), detection(_lo/_hi),
        false_alarm(_lo/_hi)`` in %. Detectors that only detect (NaN accuracy) show
        detection accuracy, labelled "(det.)". Runs that did not finish are left out.
    ax : pair of matplotlib Axes, optional
        Where to draw (accuracy, false alarms); default a new figure.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from flightdata import FDIError

    rows = [r for _, r in metrics.iterrows() if r.get("status", "ok") == "ok"]
    if not rows:
        raise FDIError("no finished detector run to compare")
    h = 0.9 + 0.3 * len(rows)
    own = ax is None
    if own:
        fig = _new_figure((7.0, h))
        axes = fig.subplots(1, 2, sharey=True)
    else:
        axes = list(ax)
        fig = axes[0].figure
    labels, colors, hatches, acc, fa = [], [], [], [], []
    base = None
    for k, r in enumerate(rows):
        key = _score_key(r)
        is_base = r.get("type") == "window_stats"
        labels.append(str(r["detector"]) + (" (det.)" if key == "detection" else "")
                      + (" (baseline)" if is_base else ""))  # fmt: skip
        colors.append("0.8" if is_base else f"C{k % 10}")
        hatches.append("///" if is_base else "")
        acc.append(_interval(r, key))
        fa.append(_interval(r, "false_alarm"))
        if is_base:
            base = (acc[-1][0], fa[-1][0])
    _bars(axes[0], labels, acc, colors, hatches)
    _bars(axes[1], labels, fa, colors, hatches)
    axes[0].set_xlabel("accuracy (% of test windows)", fontsize=8)
    axes[1].set_xlabel("false alarms (% of healthy windows)", fontsize=8)
    if base is not None:
        for a, b in zip(axes, base):
            if np.isfinite(b):
                a.axvline(b, color="0.3", ls=":", lw=1.0)
    if title:
        fig.suptitle(title, fontsize=9)
    if own:
        # detector names (7 pt) left of the first panel; suptitle (9 pt) on top
        fixed_margins(fig, left=0.15 + text_width(labels, 7), right=0.1,
                      top=0.3 if title else 0.1, bottom=0.45, wspace=0.15)  # fmt: skip
    return fig


def plot_ablation(metrics: Any, ax: Any = None, *, paper: Any = None) -> Any:
    """TSNN (residual CCF) beside the same network on signal CCF: accuracy, false alarms
    and missed faults with 95 % intervals; the papers' figures as black diamonds.

    Parameters
    ----------
    metrics : pandas.DataFrame
        Headline rows of one dataset with ``type`` ``tsnn`` and ``tsnn_signal``.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    paper : mapping, optional
        ``{detector name: {"accuracy": %, "false_alarm": %, "missed": %}}`` as reported.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from flightdata import FDIError

    rows = [r for _, r in metrics.iterrows() if r.get("status", "ok") == "ok"]
    if not rows:
        raise FDIError("no finished tsnn/tsnn_signal run")
    own = ax is None
    fig = _new_figure((5.6, 2.6)) if own else ax.figure
    ax = fig.add_subplot(1, 1, 1) if own else ax
    keys = [("accuracy", "accuracy"), ("false_alarm", "false alarms"), ("missed", "missed")]
    width = 0.8 / len(rows)
    x = np.arange(len(keys))
    for k, r in enumerate(rows):
        vals = [_interval(r, _score_key(r) if key == "accuracy" else key) for key, _ in keys]
        v = np.array([a[0] for a in vals])
        lo = np.array([a[1] for a in vals])
        hi = np.array([a[2] for a in vals])
        xs = x - 0.4 + width * (k + 0.5)
        feat = "signal CCF" if r.get("type") == "tsnn_signal" else "residual CCF"
        ax.bar(xs, np.nan_to_num(v), width * 0.9, color=f"C{k}", label=f"{r['detector']} ({feat})")
        ok = np.isfinite(lo) & np.isfinite(hi)
        err = np.vstack([np.clip(v - lo, 0, None), np.clip(hi - v, 0, None)])
        ax.errorbar(xs[ok], v[ok], yerr=err[:, ok], fmt="none", ecolor="k", elinewidth=0.9,
                    capsize=2.5)  # fmt: skip
        ref = (paper or {}).get(str(r["detector"]), {})
        pv = np.array([float(ref.get(key, np.nan)) for key, _ in keys])
        label = "paper" if k == 0 else None
        ax.plot(xs, pv, "D", color="k", ms=4, label=label if np.isfinite(pv).any() else None)
    ax.set_xticks(x)
    ax.set_xticklabels([t for _, t in keys], fontsize=8)
    ax.set_ylabel("% of test windows", fontsize=8)
    ax.set_ylim(0, 105)
    ax.tick_params(labelsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=6.5, frameon=False, loc="upper right")
    if own:
        fixed_margins(fig, left=0.55, right=0.1, top=0.1, bottom=0.35)
    return fig


def plot_axis_fusion(metrics: Any, ax: Any = None, *, paper: Any = None) -> Any:
    """The wavelet-packet LSTM's axis-fusion study (x, x+y, x+y+z) beside the BP network:
    measured accuracy with 95 % intervals, the paper's figures as black diamonds.

    Parameters
    ----------
    metrics : pandas.DataFrame
        Headline rows of one dataset with ``type`` ``wavelet_lstm`` (names such as
        ``wavelet_lstm[x+y]``) and ``bp``.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    paper : mapping, optional
        ``{detector name: accuracy %}`` as reported (x 75, x+y 91.33, x+y+z 96, BP 65).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from flightdata import FDIError

    rows = [r for _, r in metrics.iterrows() if r.get("status", "ok") == "ok"]
    if not rows:
        raise FDIError("no finished wavelet_lstm/bp run")
    # x, x+y, x+y+z (by the number of axes fused), then the BP network
    rows.sort(key=lambda r: (r.get("type") == "bp", str(r["detector"]).count("+")))
    own = ax is None
    fig = _new_figure((5.6, 2.6)) if own else ax.figure
    ax = fig.add_subplot(1, 1, 1) if own else ax
    x = np.arange(len(rows))
    vals = [_interval(r, _score_key(r)) for r in rows]
    v = np.array([a[0] for a in vals])
    lo = np.array([a[1] for a in vals])
    hi = np.array([a[2] for a in vals])
    colors = ["0.75" if r.get("type") == "bp" else "C0" for r in rows]
    ax.bar(x, np.nan_to_num(v), 0.6, color=colors, edgecolor="0.25", lw=0.6, label="measured")
    ok = np.isfinite(lo) & np.isfinite(hi)
    err = np.vstack([np.clip(v - lo, 0, None), np.clip(hi - v, 0, None)])
    ax.errorbar(x[ok], v[ok], yerr=err[:, ok], fmt="none", ecolor="k", elinewidth=0.9, capsize=3)
    pv = np.array([float((paper or {}).get(str(r["detector"]), np.nan)) for r in rows])
    if np.isfinite(pv).any():
        ax.plot(x, pv, "D", color="k", ms=5, label="paper")
        for xi, p in zip(x, pv):
            if np.isfinite(p):
                ax.annotate(f"{p:g}", (xi, p), xytext=(6, -3), textcoords="offset points",
                            fontsize=6)  # fmt: skip
    names = [str(r["detector"]) for r in rows]
    short = [n[n.index("[") + 1 : -1] if "[" in n and n.endswith("]") else n for n in names]
    ax.set_xticks(x)
    ax.set_xticklabels(short, fontsize=7)
    ax.set_xlabel("axes fused (wavelet LSTM) and the BP network", fontsize=8)
    ax.set_ylabel("accuracy (%)", fontsize=8)
    ax.set_ylim(0, 105)
    ax.tick_params(labelsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=6.5, frameon=False, loc="lower right")
    if own:
        fixed_margins(fig, left=0.55, right=0.1, top=0.1, bottom=0.5)
    return fig
