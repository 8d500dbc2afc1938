"""The figure of a monitoring timeline (statistic against threshold, or decided against
true class). matplotlib is imported lazily (through :func:`sysid._plots.new_figure`);
re-exported by :mod:`reports.figures` and drawn by :meth:`Timeline.plot`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sysid._plots import new_figure

__all__ = ["Timeline", "plot_monitoring_timeline"]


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
    fig = new_figure((7.0, 2.5)) if ax is None else ax.figure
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
