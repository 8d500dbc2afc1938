"""reports.render.comparison: the side-by-side table of every detector of a dataset, the
rotor named after the onset, and the sentence that says which detector is best.

References: the table's rates are compared with :func:`detect.metrics.timeline_metrics`
(the report's headline numbers) and with direct numpy counts over the decisions; the
sign-test p-value with its closed form 2 * 0.5^k (k logs, all favouring one detector).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from _assess_helpers import synth_flight, tiny_assessment

from detect.metrics import clustered_rate, timeline_metrics
from flightdata import ConfigError
from reports import assess
from reports.assessment.splits import check_training, make_folds
from reports.render.comparison import (
    best_sentence,
    comparison_frame,
    comparison_lines,
    comparison_note,
    display_comparison,
    rotor_naming,
)

CLASSES = ["healthy", "cut05", "cut20"]


def _flights(labels, onset=None):
    return [
        SimpleNamespace(
            name=f"{lab}-{i}",
            label=lab,
            meta={} if onset is None or lab == "healthy" else {"fault_onset_s": onset},
            t=np.array([0.0]),
        )
        for i, lab in enumerate(labels)
    ]


def _run(name, kind, flights, decide, m=20, t0=0.0):
    """A run whose decision on window j of flight f is decide(f, j); window truth healthy
    before a flight's onset."""
    rows = []
    for f in flights:
        onset = f.meta.get("fault_onset_s")
        for j in range(m):
            t_end = t0 + 0.1 * (j + 1)
            truth = f.label if onset is None or t_end >= onset else "healthy"
            rows.append({"flight": f.name, "t_end": t_end, "truth": truth,
                         "decision": decide(f, j)})  # fmt: skip
    tl = pd.DataFrame(rows)
    metrics, confusion = timeline_metrics(tl, flights)
    return SimpleNamespace(name=name, type=kind, ok=True, status="ok", reason="",
                           timeline=tl, metrics=metrics, confusion=confusion)  # fmt: skip


def _ds(flights, runs, name="d"):
    return SimpleNamespace(name=name, flights=flights, runs=runs)


def _noisy(seed, classes=CLASSES, p=0.3):
    """Decisions: the truth, replaced by a random class with probability p (seeded)."""
    rng = np.random.default_rng(seed)
    table = {}

    def decide(f, j):
        key = (f.name, j)
        if key not in table:
            table[key] = f.label if rng.random() > p else str(rng.choice(classes))
        return table[key]

    return decide


@pytest.fixture(scope="module")
def severity():
    fl = _flights(["healthy"] * 3 + ["cut05"] * 3 + ["cut20"] * 3)
    runs = [
        _run("window_stats", "window_stats", fl, _noisy(0)),
        _run("window_features", "window_features", fl, _noisy(1, p=0.1)),
        _run("motor_balance", "motor_balance", fl,
             lambda f, j: "healthy" if (f.label == "healthy") == (j % 5 != 0) else "fault"),
    ]  # fmt: skip
    return _ds(fl, runs)


def test_one_row_per_detector_with_the_headline_numbers(severity):
    frame = comparison_frame(severity)
    assert list(frame["detector"]) == [r.name for r in severity.runs]
    assert list(frame["baseline"]) == [True, False, False]
    assert list(frame["kind"]) == ["baseline", "learned", "statistical"]
    for r, (_, row) in zip(severity.runs, frame.iterrows()):
        for key in ("accuracy", "detection", "false_alarm"):
            for end in ("", "_lo", "_hi"):
                a, b = row[f"{key}{end}"], r.metrics.get(f"{key}{end}", math.nan)
                assert (math.isnan(a) and math.isnan(b)) or a == b
        # the rates themselves, counted directly from the decisions
        t = r.timeline["truth"].to_numpy()
        d = r.timeline["decision"].to_numpy()
        h = t == "healthy"
        assert row["detection"] == pytest.approx(100 * np.mean(h == (d == "healthy")))
        assert row["false_alarm"] == pytest.approx(100 * np.mean(d[h] != "healthy"))


def test_per_class_recall_is_the_direct_count(severity):
    frame = comparison_frame(severity)
    for r, (_, row) in zip(severity.runs, frame.iterrows()):
        t = r.timeline["truth"].to_numpy()
        d = r.timeline["decision"].to_numpy()
        detects_only = set(d) <= {"healthy", "fault"}
        for c in CLASSES:
            sel = t == c
            if c == "healthy":
                want = np.mean(d[sel] == "healthy")
            elif detects_only:  # its detection rate of the class, flagged
                want = np.mean(d[sel] != "healthy")
            else:
                want = np.mean(d[sel] == c)
            assert row[f"recall[{c}]"] == pytest.approx(100 * want)
            assert row[f"recall[{c}]_detection"] == (detects_only and c != "healthy")
            ok = (d[sel] == c) if not detects_only or c == "healthy" else (d[sel] != "healthy")
            if c == "healthy":
                ok = d[sel] == "healthy"
            ci = clustered_rate(ok, r.timeline["flight"].to_numpy()[sel])
            assert (row[f"recall[{c}]_lo"], row[f"recall[{c}]_hi"]) == (ci.lo, ci.hi)
            # exact-class detectors: the same recall as detect.metrics
            if not detects_only and c != "healthy":
                assert row[f"recall[{c}]"] == pytest.approx(r.metrics[f"recall[{c}]"])
    # one fault class: "fault" is that class, so its recall is exact and not flagged
    fl = _flights(["healthy"] * 2 + ["cut05"] * 2)
    chi2 = _run("chi2", "chi2", fl, lambda f, j: "healthy" if j < 5 else "fault")
    row = comparison_frame(_ds(fl, [chi2])).iloc[0]
    assert row["recall[cut05]"] == 75.0 and not row["recall[cut05]_detection"]
    assert row["recall[cut05]"] == pytest.approx(chi2.metrics["recall[cut05]"])
    shown = display_comparison(severity)
    assert shown["detector"].iloc[0] == "window_stats (baseline)"
    assert shown["recall cut20 %"].iloc[2].endswith("(det.)")
    assert "rotor named within 1 s of the onset" not in shown.columns


def test_best_sentence_names_ours_when_it_scores_higher(severity):
    text = best_sentence(severity)
    assert text.startswith("Best: window_features (ours, accuracy ")
    assert "; baseline window_stats accuracy " in text
    lines = comparison_lines(severity)
    assert lines[-1] == "  " + text
    assert lines[2].startswith("  * window_stats")


def test_best_sentence_says_plainly_when_the_baseline_wins():
    fl = _flights(["healthy"] * 3 + ["cut05"] * 3)
    truth = lambda f, j: f.label  # noqa: E731
    runs = [
        _run("window_stats", "window_stats", fl, truth),
        _run("tsnn", "tsnn", fl, _noisy(3, ["healthy", "cut05"])),
    ]
    text = best_sentence(_ds(fl, runs))
    assert text == (
        "The best detector here is the plain baseline window_stats (accuracy 100.0 %); "
        "none of ours scores higher."
    )
    # a tie is not a win: the baseline stays best
    runs = [_run("window_stats", "window_stats", fl, truth), _run("tsnn", "tsnn", fl, truth)]
    assert best_sentence(_ds(fl, runs)).startswith("The best detector here is the plain")


def test_rotor_named_within_one_second_of_the_onset():
    # onset at 1.0 s; windows end every 0.1 s; the decision at t_end = 2.0 s counts
    fl = _flights(["rotor1", "rotor2", "rotor3", "rotor3"], onset=1.0)

    def mb(f, j):  # names the rotor from 1.5 s, wrong rotor for rotor3-3 at 2.0 s
        if j < 14:
            return "healthy"
        return "rotor1" if f.name == "rotor3-3" and j == 19 else f.label

    def ws(f, j):  # names rotor1 and rotor2 right, calls rotor3 rotor1
        return "healthy" if j < 12 else ("rotor1" if f.label == "rotor3" else f.label)

    runs = [
        _run("window_stats", "window_stats", fl, ws, m=30),
        _run("motor_balance", "motor_balance", fl, mb, m=30),
        _run("chi2", "chi2", fl, lambda f, j: "healthy" if j < 12 else "fault", m=30),
    ]
    ds = _ds(fl, runs)
    assert rotor_naming(ds, runs[0]) == (2, 4)
    assert rotor_naming(ds, runs[1]) == (3, 4)
    assert rotor_naming(ds, runs[2]) is None  # never names a rotor
    frame = comparison_frame(ds)
    assert list(frame["rotor_named_k"].fillna(-1)) == [2, 3, -1]
    text = best_sentence(ds, frame)
    assert text.startswith("Best: motor_balance (ours, failed rotor named within 1 s in 3 of")
    # named by motor_balance only: rotor3-2; by the baseline only: none -> p = 1
    assert "named by it only 1, by the baseline only 0, p = 1)" in text
    shown = display_comparison(ds, frame)
    assert list(shown["rotor named within 1 s of the onset"]) == ["2 of 4", "3 of 4", "–"]


def test_folds_group_the_flights_of_one_log():
    folds = make_folds("loo", [None] * 5, groups=["a", "a", "b", "c", "c"])
    assert [te for _tr, te in folds] == [(0, 1), (2,), (3, 4)]
    assert all(not set(tr) & set(te) and len(tr) + len(te) == 5 for tr, te in folds)
    # classes are counted in logs: two segments of one healthy log are one log
    with pytest.raises(ConfigError, match="'healthy' has one flight"):
        check_training("d", "loo", ["healthy", "healthy", "cut", "cut"], [None] * 4,
                       groups=["a", "a", "b", "c"])  # fmt: skip


def test_faults_in_flight_train_healthy_on_the_part_before_the_onset():
    labels = ["rotor1", "rotor1", "rotor2", "rotor3"]
    with pytest.raises(ConfigError, match="healthy_before_onset = true"):
        check_training("d", "loo", labels, [None] * 4)
    check_training("d", "loo", labels, [None] * 4, healthy_before_onset=True)
    flights = [
        synth_flight(20 + i, lab, onset_s=6.0, name=f"{lab}-{i}", duration_s=14.0)
        for i, lab in enumerate(labels)
    ]
    cfg = {
        "report": {"figures": False},
        "datasets": {
            "inflight": {
                "source": "flights",
                "flights": flights,
                "split": "loo",
                "healthy_before_onset": True,
                "windows": {"length_s": 1.0, "step_s": 0.5},
                "detectors": {"motor_balance": {"alpha": 0.01, "label": "rotor"}},
            }
        },
    }
    a = assess(cfg)
    (ds,) = a.datasets
    assert all(r.ok for r in ds.runs), [r.reason for r in ds.runs]
    assert any("before its fault onset trains as a healthy flight" in n for n in ds.notes)
    assert any("rotor2, rotor3 have one log each" in n for n in ds.notes)
    mb = next(r for r in ds.runs if r.name == "motor_balance")
    assert set(mb.timeline["truth"]) >= {"healthy", "rotor1"}
    assert set(mb.timeline["decision"]) <= {"healthy", "rotor1", "rotor2", "rotor3", "rotor4"}
    named = rotor_naming(ds, mb)  # the four faulty flights, when it names a rotor at all
    assert named is None or named[1] == 4
    text = a.summary()
    assert "Side by side on inflight" in str(text)
    with pytest.raises(ConfigError, match="needs 'datasets.x.onset'"):
        from reports import load_config

        load_config({"datasets": {"x": {"source": "logs", "healthy_before_onset": True,
                                        "logs": [{"glob": "*.bin", "label": "a"}]}}})  # fmt: skip


def test_the_report_carries_the_table_in_every_form():
    a = tiny_assessment()
    (ds,) = a.datasets
    frame = a.tables[f"comparison/{ds.name}"]
    assert list(frame["detector"]) == [r.name for r in ds.runs]
    js = a.to_dict()["comparison"][ds.name]
    assert [row["detector"] for row in js["rows"]] == list(frame["detector"])
    assert js["best"] == best_sentence(ds)
    for row, (_, hm) in zip(js["rows"], a.metrics.iterrows()):
        assert row["accuracy"] == pytest.approx(hm["accuracy"])
    html = a.render_html()
    assert f"Side by side on {ds.name}" in html and js["best"] in html
    assert "Side by side on tiny" in str(a.summary())


def test_the_note_explains_the_rotor_column_only_when_the_table_has_it():
    fl = _flights(["rotor1", "rotor2"], onset=1.0)
    named = _run("motor_balance", "motor_balance", fl, lambda f, j: f.label, m=30)
    detect_only = _run("chi2", "chi2", fl, lambda f, j: "fault", m=30)
    with_rotor, without = _ds(fl, [named]), _ds(fl, [detect_only])
    assert "Rotor named:" in comparison_note(with_rotor)
    assert "Rotor named:" not in comparison_note(without)
    for ds in (with_rotor, without):
        assert comparison_note(ds).endswith(best_sentence(ds))
