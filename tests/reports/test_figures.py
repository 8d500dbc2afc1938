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
from reports.render.figjobs import FigureJob, draw_all, figure_batch, to_png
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


def test_report_figures_are_drawn_at_the_report_dpi_as_opaque_rgb():
    f = synth_flight(0, name="f")
    fig = figures.plot_time_history(f)
    png = _png(fig)
    from PIL import Image

    from reports.render.html import png_size

    w, h = png_size(png)
    assert DPI == 150
    assert (w, h) == (round(fig.get_figwidth() * DPI), round(fig.get_figheight() * DPI))
    assert io.BytesIO(png).read(8) == b"\x89PNG\r\n\x1a\n"
    im = Image.open(io.BytesIO(png))
    # PNG stores pixels per metre: the dpi read back is rounded
    assert im.mode == "RGB" and im.info["dpi"] == pytest.approx((DPI, DPI), abs=0.05)
    # the same pixels as matplotlib's own PNG writer, without its alpha channel
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    ref = np.asarray(Image.open(io.BytesIO(buf.getvalue())))
    assert (ref[..., 3] == 255).all()
    np.testing.assert_array_equal(np.asarray(im), ref[..., :3])


def _timeline(name: str, n: int, faulty_from: int | None = None, stat: bool = True):
    t_end = np.arange(1, n + 1, dtype=float)
    truth = np.array(["healthy"] * n, dtype=object)
    if faulty_from is not None:
        truth[faulty_from:] = "rotor1"
    rng = np.random.default_rng(n)
    tl = pd.DataFrame({"flight": name, "t_end": t_end, "truth": truth,
                       "decision": truth.copy()})  # fmt: skip
    if stat:
        tl["statistic"] = rng.chisquare(3, n) * np.where(truth == "healthy", 1.0, 8.0)
        tl["threshold"] = 7.8
        tl["decision"] = np.where(tl["statistic"] > 7.8, "fault", "healthy")
    return tl


def _figures() -> dict[str, object]:
    """One figure of every kind the report draws."""
    f = synth_flight(0, name="f", onset_s=4.0)
    conf = pd.DataFrame([[8, 2, 0], [1, 9, 3], [0, 1, 7]], index=["healthy", "broken15",
                        "broken5"], columns=["healthy", "broken15", "broken5"])  # fmt: skip
    tls = [_timeline("a", 20), _timeline("b", 30, 10), _timeline("c", 12, 4, stat=False)]
    big = tls[1].assign(statistic=tls[1]["statistic"] * 1e5)  # drawn with a "1e6" scale
    return {
        "time history": figures.plot_time_history(f),
        "confusion": figures.plot_confusion_matrix(conf, title="wavelet_lstm[x+y+z] on d"),
        "comparison": figures.plot_detector_comparison(_rows(), title="Dataset d"),
        "timelines": figures.plot_monitoring_timelines(
            tls, titles=["chi2: a", "chi2: b", "c"], onsets=[None, 10.0, 4.0]
        ),  # fmt: skip
        "timeline": figures.plot_monitoring_timeline(tls[1], title="chi2: b", onset_s=10.0),
        "scaled timelines": figures.plot_monitoring_timelines([tls[0], big], titles=["a", "b"]),
    }


@pytest.mark.parametrize("kind", ["time history", "confusion", "comparison", "timelines",
                                  "timeline", "scaled timelines"])  # fmt: skip
def test_fixed_layouts_keep_every_text_inside_the_figure(kind):
    fig = _figures()[kind]
    assert fig.get_layout_engine() is None  # fixed margins, no constrained layout
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    # everything drawn (tick labels, axis labels, titles, legends) inside the figure ...
    tight = fig.get_tightbbox(renderer)  # inches
    W, H = fig.get_size_inches()
    assert tight.x0 >= 0 and tight.y0 >= 0 and tight.x1 <= W and tight.y1 <= H, (tight, W, H)
    # ... and no panel's labels, title or legend reaching into another panel's
    boxes = [a.get_tightbbox(renderer).shrunk(0.98, 0.98) for a in fig.axes]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (kind, i, j)
    # a y scale text ("1e6") above an axes stays clear of its title
    scaled = 0
    for a in fig.axes:
        off = a.yaxis.get_offset_text()
        if off.get_visible() and off.get_text():
            scaled += 1
            for title in (a.title, a._left_title, a._right_title):
                if title.get_text():
                    bb = title.get_window_extent(renderer)
                    assert not off.get_window_extent(renderer).overlaps(bb), kind
    assert scaled == (kind == "scaled timelines")


def test_monitoring_timelines_draw_each_flight_as_the_single_timeline_does():
    tls = [_timeline("a", 20), _timeline("b", 30, 10)]
    fig = figures.plot_monitoring_timelines(tls, titles=["a", "b"], onsets=[None, 10.0])
    assert len(fig.axes) == 2
    for ax, tl in zip(fig.axes, tls):
        one = figures.plot_monitoring_timeline(tl, onset_s=10.0 if tl is tls[1] else None)
        ref = one.axes[0]
        assert [ln.get_label() for ln in ax.lines] == [ln.get_label() for ln in ref.lines]
        for a, b in zip(ax.lines, ref.lines):
            np.testing.assert_array_equal(a.get_xydata(), b.get_xydata())
    assert [a.get_title(loc="left") for a in fig.axes] == ["a", "b"]
    # the faulty windows of b (t_end 11..30, one per second) shaded as one span
    assert not fig.axes[0].patches
    (span,) = fig.axes[1].patches
    x0, x1 = span.get_x(), span.get_x() + span.get_width()
    assert (x0, x1) == (10.0, 30.0)
    assert fig.axes[0].get_xlabel() == "" and fig.axes[1].get_xlabel()  # x label once


def _jobs() -> list[FigureJob]:
    f = synth_flight(0, name="f", onset_s=4.0)
    conf = pd.DataFrame([[8, 2], [1, 9]], index=["healthy", "cut"], columns=["healthy", "cut"])
    tls = [_timeline("a", 20), _timeline("b", 30, 10)]
    return [
        FigureJob(figures.plot_time_history, (f,), {"max_seconds": 8.0}),
        FigureJob(figures.plot_confusion_matrix, (conf,), {"title": "t"}),
        FigureJob(figures.plot_monitoring_timelines, (tls,), {"onsets": [None, 10.0]}),
        FigureJob(figures.plot_detector_comparison, (_rows().iloc[3:],)),  # raises: no run
        FigureJob(figures.plot_detector_comparison, (_rows(),), {"title": "d"}),
    ]


def test_figures_drawn_by_workers_are_the_bytes_drawn_here():
    jobs = _jobs()
    serial = draw_all(jobs, n_jobs=1)
    parallel = draw_all(jobs, n_jobs=2)
    assert [k for k, _ in serial] == ["png", "png", "png", "error", "png"]
    assert serial[3][1].startswith("FDIError: no finished detector run")
    assert parallel == serial  # same kinds, same PNG bytes, same messages, same order
    # and the same as drawing each figure directly
    direct = to_png(jobs[1].plot(*jobs[1].args, **jobs[1].kwargs))
    assert serial[1][1] == direct


def test_workers_draw_with_the_parents_matplotlib_settings():
    import matplotlib as mpl

    jobs = _jobs()[:2]
    plain = draw_all(jobs, n_jobs=1)
    with mpl.rc_context({"lines.linewidth": 3.0, "axes.facecolor": "#eeeeee"}):
        serial = draw_all(jobs, n_jobs=1)
        parallel = draw_all(jobs, n_jobs=2)
    assert serial != plain  # the settings change the pixels ...
    assert parallel == serial  # ... in the workers too


def test_a_figure_batch_fills_each_placeholder_in_order():
    from reports.render.document import Figure, Paragraph, Section

    jobs = _jobs()
    s = Section("s", "S")
    with figure_batch(n_jobs=1) as batch:
        for k, job in enumerate(jobs):
            s.text(f"before {k}")
            batch.request(s, f"figure {k}", job)
        assert [type(b) for b in s.blocks[1::2]] == [Paragraph] * len(jobs)  # placeholders
    kinds = [type(b) for b in s.blocks]
    assert kinds == [Paragraph, Figure] * 3 + [Paragraph, Paragraph, Paragraph, Figure]
    assert [b.caption for b in s.blocks if isinstance(b, Figure)] == [
        "figure 0", "figure 1", "figure 2", "figure 4"]  # fmt: skip
    assert s.blocks[7].text.startswith("(Figure not available: figure 3: FDIError")
    ref = draw_all(jobs)
    assert [b.png for b in s.blocks if isinstance(b, Figure)] == [
        v for k, v in ref if k == "png"]  # fmt: skip
    assert all(b.dpi == DPI for b in s.blocks if isinstance(b, Figure))


def test_arguments_that_do_not_pickle_fall_back_to_drawing_here():
    import threading

    jobs = _jobs()[:2]
    jobs.append(FigureJob(figures.plot_confusion_matrix, (jobs[1].args[0],),
                          {"title": "t", "normalize": threading.Lock()}))  # fmt: skip
    serial = draw_all(jobs, n_jobs=1)
    with pytest.warns(RuntimeWarning, match="drawing them in this process"):
        parallel = draw_all(jobs, n_jobs=2)
    assert parallel == serial
