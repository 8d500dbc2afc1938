"""reports.figures: what each chart draws, compared with the numbers it was given (the
headline rows, the flight's samples, the confusion counts computed with numpy)."""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest
from _assess_helpers import synth_flight

from reports import figures
from reports.render.sections import DPI, _png


def _rows() -> pd.DataFrame:
    return pd.DataFrame(
        [
            {"detector": "window_stats", "type": "window_stats", "status": "ok",
             "accuracy": 70.0, "accuracy_lo": 60.0, "accuracy_hi": 78.0,
             "false_alarm": 20.0, "false_alarm_lo": 12.0, "false_alarm_hi": 30.0},
            {"detector": "tsnn", "type": "tsnn", "status": "ok",
             "accuracy": 95.0, "accuracy_lo": 90.0, "accuracy_hi": 98.0,
             "false_alarm": 4.0, "false_alarm_lo": 1.0, "false_alarm_hi": 9.0},
            {"detector": "chi2", "type": "chi2", "status": "ok",
             "accuracy": math.nan, "accuracy_lo": math.nan, "accuracy_hi": math.nan,
             "detection": 88.0, "detection_lo": 80.0, "detection_hi": 93.0,
             "false_alarm": 10.0, "false_alarm_lo": 5.0, "false_alarm_hi": 17.0},
            {"detector": "broken", "type": "cusum", "status": "failed"},
        ]
    )  # fmt: skip


def _bar_widths(ax) -> list[float]:
    return [p.get_width() for p in ax.patches]


def test_comparison_bars_are_the_given_rates_with_their_intervals():
    fig = figures.plot_detector_comparison(_rows(), title="d")
    acc_ax, fa_ax = fig.axes[:2]
    # failed runs are left out; a detection-only detector shows its detection accuracy
    assert _bar_widths(acc_ax) == [70.0, 95.0, 88.0]
    assert _bar_widths(fa_ax) == [20.0, 4.0, 10.0]
    labels = [t.get_text() for t in acc_ax.get_yticklabels()]
    assert labels == ["window_stats (baseline)", "tsnn", "chi2 (det.)"]
    # whiskers span exactly [lo, hi]
    segs = acc_ax.collections[0].get_segments()
    spans = sorted((round(s[0][0], 6), round(s[1][0], 6)) for s in segs)
    assert spans == [(60.0, 78.0), (80.0, 93.0), (90.0, 98.0)]
    # the baseline: hatched bar and a dotted line at its score on each panel
    assert acc_ax.patches[0].get_hatch() == "///" and not acc_ax.patches[1].get_hatch()
    assert [ln.get_xdata()[0] for ln in acc_ax.lines if ln.get_linestyle() == ":"] == [70.0]
    assert [ln.get_xdata()[0] for ln in fa_ax.lines if ln.get_linestyle() == ":"] == [20.0]


def test_axis_fusion_marks_the_papers_numbers():
    rows = pd.DataFrame(
        [
            {"detector": n, "type": t, "status": "ok", "accuracy": a,
             "accuracy_lo": a - 5, "accuracy_hi": a + 2}
            for n, t, a in [("wavelet_lstm[x]", "wavelet_lstm", 60.0),
                            ("wavelet_lstm[x+y]", "wavelet_lstm", 80.0),
                            ("wavelet_lstm[x+y+z]", "wavelet_lstm", 90.0),
                            ("bp", "bp", 50.0)]
        ]
    )  # fmt: skip
    paper = {"wavelet_lstm[x]": 75.0, "wavelet_lstm[x+y]": 91.33, "wavelet_lstm[x+y+z]": 96.0,
             "bp": 65.0}  # fmt: skip
    ax = figures.plot_axis_fusion(rows, paper=paper).axes[0]
    assert [p.get_height() for p in ax.patches] == [60.0, 80.0, 90.0, 50.0]
    diamonds = [ln for ln in ax.lines if ln.get_marker() == "D"]
    assert list(diamonds[0].get_ydata()) == [75.0, 91.33, 96.0, 65.0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["x", "x+y", "x+y+z", "bp"]


def test_ablation_draws_both_networks_on_three_rates():
    rows = pd.DataFrame(
        [
            {"detector": "tsnn", "type": "tsnn", "status": "ok", "accuracy": 90.0,
             "false_alarm": 5.0, "missed": 1.0},
            {"detector": "tsnn_signal", "type": "tsnn_signal", "status": "ok",
             "accuracy": 75.0, "false_alarm": 15.0, "missed": 8.0},
        ]
    )  # fmt: skip
    ax = figures.plot_ablation(rows, paper={"tsnn": {"accuracy": 96.0}}).axes[0]
    assert [p.get_height() for p in ax.patches] == [90.0, 5.0, 1.0, 75.0, 15.0, 8.0]


def test_time_history_gives_each_output_its_own_axes():
    f = synth_flight(0, name="f")
    fig = figures.plot_time_history(f)
    assert len(fig.axes) == f.m + (1 if f.n else 0)
    t = np.asarray(f.t) - f.t[0]
    for j in range(f.m):
        (line,) = fig.axes[j].lines[:1]
        np.testing.assert_array_equal(line.get_xdata(), t)
        np.testing.assert_array_equal(line.get_ydata(), f.y[:, j])
    assert len(fig.axes[-1].lines) >= f.n  # every input in the last panel


def test_confusion_cells_show_count_and_share_of_the_row():
    conf = pd.DataFrame([[8, 2], [1, 9]], index=["healthy", "cut"], columns=["healthy", "cut"])
    ax = figures.plot_confusion_matrix(conf).axes[0]
    texts = [t.get_text() for t in ax.texts]
    share = conf.to_numpy() / conf.to_numpy().sum(axis=1, keepdims=True)
    expect = [f"{c}\n{100 * s:.1f} %" for c, s in zip(conf.to_numpy().ravel(), share.ravel())]
    assert texts == expect


def test_report_figures_are_drawn_at_200_dpi():
    f = synth_flight(0, name="f")
    fig = figures.plot_time_history(f)
    png = _png(fig)
    from reports.render.html import png_size

    w, _h = png_size(png)
    assert DPI >= 200
    assert w == pytest.approx(fig.get_figwidth() * DPI, abs=2)
    assert io.BytesIO(png).read(8) == b"\x89PNG\r\n\x1a\n"
