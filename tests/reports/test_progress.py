"""reports.assessment.progress: a fixed-total bar on a terminal, one plain line per
finished stage elsewhere, and a clock that shows running stages."""

from __future__ import annotations

import io
import time

from reports.assessment.progress import Clock, TqdmProgress


def _run(p: TqdmProgress) -> None:
    p.plan(3)
    p("load: d", 0, 1)
    p("load: d", 1, 1)
    for k in range(4):  # a detector's four folds advance one stage
        p("detect: tsnn", k, 4)
    p("detect: tsnn", 4, 4)
    p("report: figures and tables", 0, 1)
    p("report: figures and tables", 1, 1)
    p("report: writing", 0, 1)
    p("report: writing", 1, 1)


def test_plain_lines_when_not_a_terminal():
    out = io.StringIO()
    p = TqdmProgress(file=out, extra=1, tty=False)
    _run(p)
    p.close()
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert [ln.split(":")[0] for ln in lines] == [
        "[1/4] load",
        "[2/4] detect",
        "[3/4] report",
        "[4/4] report",
    ]
    assert lines[2].startswith("[3/4] report: figures and tables: ")


def test_bar_total_is_fixed_from_the_start():
    out = io.StringIO()
    p = TqdmProgress(file=out, extra=1, tty=True)
    p.plan(3)
    totals, ns = [], []
    orig = p._draw_bar

    def spy(stage, n):
        orig(stage, n)
        totals.append(p._bar.total)
        ns.append(p._bar.n)

    p._draw_bar = spy
    _run(p)
    assert set(totals) == {4}
    assert ns == sorted(ns) and ns[-1] == 4  # never goes back, ends full
    assert any(1.0 < n < 2.0 for n in ns)  # folds advance the detector's stage in fractions
    p.close()


def test_clock_snapshot_includes_the_running_stage():
    c = Clock()
    with c.stage("a"):
        pass
    with c.stage("writing"):
        time.sleep(0.01)
        snap = dict(c.snapshot())
    assert set(snap) == {"a", "writing"} and snap["writing"] >= 0.01
    assert "writing" in c.seconds and not c.running
