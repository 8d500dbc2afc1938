"""reports.render.caveats and the headline verdict: each caveat computed from the data,
"clearly beaten" only when the paired test over flights rejects (issue 14 cases 3 and 5).

References: the sign-flip p-values are the closed forms 2 / 2^F (every flight favours one
detector) and 1 (no flight differs); Wilson intervals from statsmodels.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from _assess_helpers import synth_flight

from detect.metrics import timeline_metrics
from flightdata import ConfigError
from reports import assess, load_config
from reports.render.caveats import caveats, chance_rate
from reports.render.summary import baseline_verdict, pct, summary_lines


def _flights(n_healthy, n_cut, sessions=None):
    out = []
    names = [f"h{i}" for i in range(n_healthy)] + [f"c{i}" for i in range(n_cut)]
    for i, name in enumerate(names):
        meta = {} if sessions is None else {"session": sessions[i]}
        label = "healthy" if name.startswith("h") else "cut"
        out.append(SimpleNamespace(name=name, label=label, meta=meta, t=np.array([0.0])))
    return out


def _run(name, kind, flights, decide, m=10):
    """A run whose decision on window j of flight f is decide(f, j)."""
    rows = [
        {"flight": f.name, "t_end": float(j), "truth": f.label, "decision": decide(f, j)}
        for f in flights
        for j in range(m)
    ]
    tl = pd.DataFrame(rows)
    metrics, confusion = timeline_metrics(tl, flights)
    return SimpleNamespace(name=name, type=kind, ok=True, status="ok", reason="",
                           timeline=tl, metrics=metrics, confusion=confusion)  # fmt: skip


def _truth(f, j):
    return "healthy" if f.label == "healthy" else "fault"


def _assessment(flights, runs, source="logs", model=None):
    model = model or SimpleNamespace(ok=False, status="skipped", reason="none")
    ds = SimpleNamespace(name="hover", flights=flights, runs=runs, model=model,
                         spec=SimpleNamespace(source=source), folds=[()] * len(flights),
                         classes=["healthy", "cut"])  # fmt: skip
    cfg = SimpleNamespace(title="t", seed=0, min_healthy_flights=3)
    return SimpleNamespace(config=cfg, datasets=[ds])


def test_sessions_caveat_counts_the_flights_of_single_class_sessions():
    # healthy only on day 1; cut on day 1 (1 flight) and day 2 (2 flights)
    fl = _flights(3, 3, ["d1", "d1", "d1", "d1", "d2", "d2"])
    runs = [_run("window_stats", "window_stats", fl, _truth)]
    found = [c for c in caveats(_assessment(fl, runs)) if c.kind == "sessions"]
    assert len(found) == 1
    text = found[0].text
    assert "healthy from d1 (3)" in text and "cut from d1 (1), d2 (2)" in text
    assert "2 of 6 flights" in text
    # every session holds both classes: no caveat
    fl = _flights(2, 2, ["d1", "d2", "d1", "d2"])
    runs = [_run("window_stats", "window_stats", fl, _truth)]
    assert not [c for c in caveats(_assessment(fl, runs)) if c.kind == "sessions"]


def test_unknown_sessions_are_a_caveat_for_logs_only():
    fl = _flights(3, 3)
    runs = [_run("window_stats", "window_stats", fl, _truth)]
    kinds = [c.kind for c in caveats(_assessment(fl, runs))]
    assert "sessions" in kinds
    assert "sessions" not in [c.kind for c in caveats(_assessment(fl, runs, "scenario"))]


def test_sessions_from_the_logs_gps_date_when_the_config_gives_none():
    # healthy flown 2022-03-09, cut 2022-03-14 (times differ within a day: the date counts)
    fl = _flights(2, 2)
    utc = ["2022-03-09T10:17:18Z", "2022-03-09T11:07:37Z", "2022-03-14T09:19:12Z",
           "2022-03-14T09:54:52Z"]  # fmt: skip
    for f, u in zip(fl, utc):
        f.meta["session_utc"] = u
    runs = [_run("window_stats", "window_stats", fl, _truth)]
    (found,) = [c.text for c in caveats(_assessment(fl, runs)) if c.kind == "sessions"]
    assert "healthy from 2022-03-09 (2); cut from 2022-03-14 (2)" in found
    assert "4 of 4 flights" in found
    # the config's key wins over the GPS date: one session for all, no caveat
    for f in fl:
        f.meta["session"] = "day1"
    assert not [c for c in caveats(_assessment(fl, runs)) if c.kind == "sessions"]


def test_chance_caveat_from_the_upper_bound():
    # 2 healthy, 8 cut flights: chance (always 'cut') is 80 %
    fl = _flights(2, 8)
    assert chance_rate(_run("x", "chi2", fl, _truth).timeline) == (pytest.approx(80.0), "cut")
    wrong = _run("chi2", "chi2", fl, lambda f, j: "fault" if f.label == "healthy" else "healthy")
    right = _run("window_stats", "window_stats", fl, _truth)
    found = {c.detector: c.text for c in caveats(_assessment(fl, [right, wrong]))
             if c.kind == "chance"}  # fmt: skip
    assert set(found) == {"chi2", ""}
    # a perfect detector on 10 flights: 100 % but Wilson on 10 flights reaches 72.2 %
    assert found[""] == (
        "not distinguishable from chance (the interval reaches down to 80.0 % for always "
        "deciding 'cut'): window_stats accuracy 100.0 [72.2, 100.0] %"
    )
    assert found["chi2"].startswith("chi2 scores at or below chance: accuracy 0.0")
    assert "80.0 % for always deciding 'cut'" in found["chi2"]


def test_ablation_that_matches_the_full_method():
    fl = _flights(3, 3)
    tsnn = _run("tsnn", "tsnn", fl, lambda f, j: "healthy" if j == 0 else _truth(f, j))
    sig = _run(
        "tsnn_signal", "tsnn_signal", fl, lambda f, j: "healthy" if j == 0 else _truth(f, j)
    )
    found = [c for c in caveats(_assessment(fl, [tsnn, sig])) if c.kind == "ablation"]
    assert len(found) == 1
    assert found[0].text.startswith("the residuals add nothing measurable here")
    assert "p = 1)" in found[0].text  # identical outcomes on every flight


def test_order_edge_and_few_healthy_flights():
    fl = _flights(2, 4)
    runs = [_run("window_stats", "window_stats", fl, _truth)]
    table = pd.DataFrame({"na": [1, 2, 3, 4], "nb": [1, 1, 1, 1]})
    sel = type("Sel", (), {"table": table, "__len__": lambda s: 4})()
    model = SimpleNamespace(ok=True, status="ok", order=(4, 1, 0), order_selection=sel,
                            rss_sss=40.0, validation=None)  # fmt: skip
    found = {c.kind: c.text for c in caveats(_assessment(fl, runs, model=model))}
    assert "na = 4 is on the upper edge of the order grid (1..4)" in found["order_edge"]
    assert found["few_flights"].startswith("the false-alarm rates rest on 2 healthy test")
    assert "(20 windows)" in found["few_flights"]


def test_order_edge_from_select_order():
    # sysid's own edge flag and wording: a grid of na 1..2 on a VARX(3) flight ends at 2
    from sysid import select_order

    flight = synth_flight(0, duration_s=30.0)
    sel = select_order(flight, na=[1, 2], nb=[1], nk=0)
    assert sel.on_edge  # the selection itself says the choice is on an edge
    model = SimpleNamespace(ok=True, status="ok", order=sel.order, order_selection=sel,
                            rss_sss=1.0, validation=None)  # fmt: skip
    fl = _flights(3, 3)
    runs = [_run("window_stats", "window_stats", fl, _truth)]
    found = [c.text for c in caveats(_assessment(fl, runs, model=model)) if c.kind == "order_edge"]
    assert found == sel.edge_notes()


def test_clearly_beaten_only_when_the_paired_test_rejects():
    # better on every window of 2 cut flights: p = 2 / 2^2 = 0.5, not distinguishable
    fl = _flights(0, 2)
    best = _run("tsnn", "tsnn", fl, _truth)
    base = _run("window_stats", "window_stats", fl, lambda f, j: "healthy")
    text, t = baseline_verdict(best, base)
    assert t.p_value == pytest.approx(0.5)
    assert text == (
        "not distinguishable from the baseline on these 2 flights "
        "(paired sign-flip test over flights: better on 2, worse on 0, p = 0.5)"
    )
    # better on 10 of 10 flights: p = 2 / 2^10
    fl = _flights(5, 5)
    best = _run("tsnn", "tsnn", fl, _truth)
    base = _run("window_stats", "window_stats", fl,
                lambda f, j: "healthy" if f.label == "cut" and j == 0 else
                ("fault" if f.label == "healthy" and j == 0 else _truth(f, j)))  # fmt: skip
    text, t = baseline_verdict(best, base)
    assert t.p_value == pytest.approx(2 / 1024)
    assert text.startswith(
        "clearly beaten (paired sign-flip test over flights: better on 10, worse on 0, "
        "p = 0.002 <= 0.05)"
    )
    lines = summary_lines(_assessment(fl, [best, base]))
    assert any("baseline window_stats accuracy 90.0 %: clearly beaten" in ln for ln in lines)
    assert lines[-2] == "Caveats:" and "sessions of the flights are not known" in lines[-1]


def test_rates_over_no_windows_say_so():
    # monitor --label cut20mm: no healthy window, so no false-alarm rate
    fl = _flights(0, 2)
    r = _run("chi2", "chi2", fl, _truth)
    assert pct(r.metrics, "false_alarm") == "n/a (no healthy windows)"
    assert pct(r.metrics, "missed").startswith("0.0 [")


def test_detection_metrics_summary_without_healthy_windows():
    from detect.metrics import detection_metrics

    text = detection_metrics(["fault", "healthy"], ["cut20mm", "cut20mm"]).summary()
    assert "false alarms   n/a (no healthy windows)" in text
    assert "nan" not in text


# ---------------------------------------------------------------------- config and run
@pytest.fixture
def logs(tmp_path):
    from flightdata.logs._tabular import write_csv

    folder = tmp_path / "logs"
    for i in range(3):
        write_csv(synth_flight(i, duration_s=4.0), folder / f"good_{i}.csv")
    for i in range(2):
        write_csv(synth_flight(10 + i, "cut", duration_s=4.0), folder / f"cut_{i}.csv")
    return folder


def _config(folder, good_session, cut_session, **report):
    return {
        "seed": 1,
        "report": {"figures": False, **report},
        "datasets": {
            "hover": {
                "source": "logs",
                "split": "loo",
                "airborne": False,
                "logs": [
                    {
                        "glob": str(folder / "good_*.csv"),
                        "label": "healthy",
                        "session": good_session,
                    },
                    {"glob": str(folder / "cut_*.csv"), "label": "cut", "session": cut_session},
                ],  # fmt: skip
                "windows": {"length_s": 1.0},
                "detectors": {},
            }
        },
    }


def test_session_key_is_validated_and_reaches_the_report(logs):
    import datetime

    cfg = load_config(_config(logs, datetime.date(2022, 3, 9), "2022-03-14"))
    assert [s.session for s in cfg.datasets[0].logs] == ["2022-03-09", "2022-03-14"]
    with pytest.raises(ConfigError, match=r"logs\[1\]\.session' must be a non-empty string"):
        load_config(_config(logs, "d1", 14))
    with pytest.raises(ConfigError, match="report.min_healthy_flights"):
        load_config(_config(logs, "d1", "d2", min_healthy_flights=0))
    result = assess(_config(logs, "2022-03-09", "2022-03-14", min_healthy_flights=4))
    text = result.summary()
    assert "Caveats:" in text
    assert "classes come from different sessions: healthy from 2022-03-09 (3)" in text
    assert "rest on 3 healthy test flight(s)" in text and "fewer than 4" in text
    assert result.tables["caveats"]["kind"].tolist()[:1] == ["sessions"]
    html = result.render_html()
    assert '<section id="caveats">' in html
    assert html.index('id="caveats"') < html.index('id="data"')
    d = result.to_dict()
    assert d["summary"] == text
    assert [c["kind"] for c in d["caveats"]] == result.tables["caveats"]["kind"].tolist()


def test_fdi_monitor_labelled_faulty_log_prints_na_not_nan(tmp_path, capsys):
    # issue 14 case 5: `fdi monitor --label cut20mm` on a log with no healthy window
    from flightdata import write_csv
    from reports.cli.main import main
    from sysid import VARX

    VARX(1, 1).fit(synth_flight(0, duration_s=20.0)).save(tmp_path / "healthy.json")
    write_csv(synth_flight(10, "cut", duration_s=20.0), tmp_path / "cut.csv")
    args = ["monitor", str(tmp_path / "healthy.json"), str(tmp_path / "cut.csv"), "--whole"]
    assert main([*args, "--label", "cut20mm"]) == 0
    out = capsys.readouterr().out
    assert "false alarms   n/a (no healthy windows)" in out
    assert "nan" not in out


def test_validation_verdict_has_one_wording_in_summary_and_report():
    # issue 14 case 2 on the report side: sysid's verdict line, as fdi validate prints it
    import html as _html

    from _assess_helpers import tiny_assessment

    a = tiny_assessment()
    val = a.datasets[0].model.validation
    line = val.verdict_line()
    assert line.startswith("Validation: ")
    assert line in a.summary()
    page = a.render_html()
    plain = " ".join(_html.unescape(re.sub(r"<[^>]+>", " ", page)).split())
    for text in val.verdict_lines():
        assert " ".join(text.split()) in plain
    assert "Portmanteau verdict" not in plain
