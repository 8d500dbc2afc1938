"""Results objects print, render and plot: Summary from every summary(), short reprs,
``.plot()`` returning Axes, and ``to_frame()`` without float noise."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from _assess_helpers import synth_flight, tiny_assessment

from detect import ChiSquareDetector, Timeline, monitor
from flightdata import Summary
from reports.assessment.results import clean_rates
from sysid import VARX, select_order, validate


def _flights():
    return [synth_flight(s, name=f"h{s}") for s in (0, 1)]


def test_every_summary_is_a_summary_with_the_same_text():
    fl = _flights()
    sel = select_order(fl[:1], na=[1, 2], nb=[1], nk=[0])
    model = VARX(*sel.order).fit(fl[:1])
    val = validate(model, fl[1:])
    for s in (sel.summary(), model.summary(), val.summary(), tiny_assessment().summary()):
        assert isinstance(s, Summary) and isinstance(s, str)
        assert repr(s) == str(s) and "\\n" not in repr(s)
        assert s._repr_html_().count("<pre") == 1
    assert str(val) == val.summary().as_text()


def test_reprs_are_one_short_line():
    fl = _flights()
    model = VARX(1, 1, 0).fit(fl[:1])
    val = validate(model, fl[1:])
    r = repr(val)
    assert r.startswith(f"<ValidationResult {val.verdict}: N={val.n_obs}") and "\n" not in r
    assert "array" not in r and len(r) < 300
    a = tiny_assessment()
    ra = repr(a)
    assert ra.startswith("<Assessment ") and "AssessConfig" not in ra and len(ra) < 300


def test_plot_methods_return_axes():
    from matplotlib.axes import Axes

    fl = _flights()
    sel = select_order(fl[:1], na=[1, 2, 3], nb=[1], nk=[0])
    ax = sel.plot()
    assert isinstance(ax, Axes)
    ticks = ax.get_xticks()
    assert np.allclose(ticks, np.round(ticks))  # na is an integer axis
    model = VARX(*sel.order).fit(fl[:1])
    axes = validate(model, fl[1:]).plot()
    assert axes.shape == (3, 3) and all(isinstance(a, Axes) for a in axes.ravel())
    det = ChiSquareDetector(model).fit(fl[:1])
    tl = monitor(det, synth_flight(5, "rotor1", onset_s=6.0, name="f"), window_s=1.0)
    assert isinstance(tl, Timeline) and isinstance(tl, pd.DataFrame)
    assert type(tl[tl["decision"] == "healthy"]) is pd.DataFrame  # slices are plain
    assert isinstance(tl.plot(), Axes)
    pair = tiny_assessment().plot()
    assert len(pair) == 2 and all(isinstance(a, Axes) for a in pair)


def test_to_frame_snaps_interval_noise_and_clips_rates():
    f = pd.DataFrame(
        {"missed_lo": [4.34e-17, -1e-15, 3.0], "accuracy_hi": [100.0000000001, 99.0, 50.0],
         "delay_s": [1e-13, 2.0, math.nan], "detector": ["a", "b", "c"]}
    )  # fmt: skip
    out = clean_rates(f)
    assert out["missed_lo"].tolist() == [0.0, 0.0, 3.0]
    assert out["accuracy_hi"].tolist() == [100.0, 99.0, 50.0]
    assert out["delay_s"].iloc[0] == 0.0 and math.isnan(out["delay_s"].iloc[2])
    assert f["missed_lo"].iloc[0] == 4.34e-17  # the input is not changed
    a = tiny_assessment().to_frame()
    lo = a.filter(like="_lo").to_numpy(dtype=float)
    assert not ((np.abs(lo) > 0) & (np.abs(lo) < 1e-9)).any()
