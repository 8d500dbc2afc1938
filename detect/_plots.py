"""The figure of a monitoring timeline (statistic against threshold, or decided against
true class). matplotlib is imported lazily (through :func:`sysid._plots.new_figure`);
re-exported by :mod:`reports.figures` and drawn by :meth:`Timeline.plot`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sysid._plots import fixed_margins, new_figure, tick_width, title_y

__all__ = ["Timeline", "plot_monitoring_timeline", "plot_monitoring_timelines"]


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
    own = ax is None
    fig = new_figure((7.0, 2.5)) if own else ax.figure
    ax = fig.add_subplot(1, 1, 1) if own else ax
    t = timeline["t_end"].to_numpy(dtype=float)
    dec = timeline["decision"].astype(str).to_numpy()
    truth = timeline["truth"].astype(str).to_numpy() if "truth" in timeline else dec
    fault = dec != healthy
    nan = np.full(t.shape, np.nan)
    stat = timeline["statistic"].to_numpy(dtype=float) if "statistic" in timeline else nan
    thr = timeline["threshold"].to_numpy(dtype=float) if "threshold" in timeline else nan
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    # one shaded span per run of consecutive faulty windows, not one per window
    idx = np.flatnonzero(truth != healthy)
    if idx.size:
        gap = t[idx[1:]] - dt > t[idx[:-1]] + 1e-9 * max(dt, 1.0)
        breaks = np.flatnonzero(gap | (np.diff(idx) > 1))
        starts = np.r_[idx[0], idx[breaks + 1]]
        ends = np.r_[idx[breaks], idx[-1]]
        for i0, i1 in zip(starts, ends):
            ax.axvspan(t[i0] - dt, t[i1], color="0.88", lw=0)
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
        ax.set_title(title, fontsize=9, loc="left", y=title_y(ax) if own else None)
    if own:
        fixed_margins(fig, left=0.7, right=0.1, top=0.3, bottom=0.45)
        fixed_margins(fig, left=_left_margin(ax), right=0.1, top=0.3, bottom=0.45)
    return fig


def _left_margin(ax: Any) -> float:
    """Room (in) for the y tick labels and the y label of a timeline panel."""
    label = 0.2 if ax.get_ylabel() else 0.0  # 8 pt axis label, rotated
    return 0.2 + tick_width(ax.yaxis) + label


def plot_monitoring_timelines(
    timelines: Any,
    *,
    titles: Any = None,
    onsets: Any = None,
    healthy: str = "healthy",
) -> Any:
    """Several flights monitored by one detector, one panel per flight, in one figure.

    Each panel is :func:`plot_monitoring_timeline` of one flight (its own time axis, title
    and legend); one figure per detector instead of one per flight, so the report draws,
    lays out and embeds fewer images for the same panels.

    Parameters
    ----------
    timelines : sequence of pandas.DataFrame
        One timeline per flight, as from ``detect.monitor``.
    titles : sequence of str, optional
        Title of each panel.
    onsets : sequence of float or None, optional
        Fault onset of each flight (s, flight clock); default each timeline's
        ``attrs["fault_onset_s"]``.
    healthy : str, default="healthy"
        The healthy label.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from flightdata import FDIError

    timelines = list(timelines)
    k = len(timelines)
    if k == 0:
        raise FDIError("plot_monitoring_timelines needs at least one timeline")
    titles = list(titles) if titles is not None else [None] * k
    onsets = list(onsets) if onsets is not None else [None] * k
    # per panel: 1.45 in of axes, 0.3 in above for its title and legend, 0.2 in below for
    # its tick labels; the x label once, under the last panel
    top, gap, bottom = 0.3, 0.55, 0.45
    fig = new_figure((7.0, top + bottom + k * 1.45 + (k - 1) * gap))
    axes = np.atleast_1d(fig.subplots(k, 1, squeeze=False)[:, 0])
    for a, tl, title, onset in zip(axes, timelines, titles, onsets):
        plot_monitoring_timeline(tl, a, healthy=healthy, onset_s=onset)
        if title:
            a.set_title(title, fontsize=9, loc="left", y=title_y(a))
    for a in axes[:-1]:
        a.set_xlabel("")
    fixed_margins(fig, left=0.7, right=0.1, top=top, bottom=bottom, hspace=gap)
    left = max(_left_margin(a) for a in axes)
    return fixed_margins(fig, left=left, right=0.1, top=top, bottom=bottom, hspace=gap)


class Timeline(pd.DataFrame):
    """What :func:`detect.monitor` returns: a DataFrame, one row per window, that also
    draws itself (:meth:`plot`). Slices and copies are plain DataFrames."""

    @property
    def _constructor(self) -> type[pd.DataFrame]:
        return pd.DataFrame

    def plot(
        self,
        ax: Any = None,
        *,
        title: str | None = None,
        healthy: str = "healthy",
        onset_s: float | None = None,
    ):
        """Draw the timeline (:func:`plot_monitoring_timeline`); returns the matplotlib Axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw; default a new figure.
        title : str, optional
            Axes title.
        healthy : str, default="healthy"
            The healthy label.
        onset_s : float, optional
            Fault onset to mark (s); default ``attrs["fault_onset_s"]``.
        """
        fig = plot_monitoring_timeline(self, ax, title=title, healthy=healthy, onset_s=onset_s)
        return ax if ax is not None else fig.axes[0]
