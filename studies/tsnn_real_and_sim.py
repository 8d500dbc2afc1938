"""Evidence for method A (TSNN: healthy-model residual CCFs + Bayesian MLP): prints the tables.

Run: ``.venv/bin/python benchmarks/eval_tsnn.py [--part sim|real|all] [--quick]``
(``FDI_CACHE=/some/dir`` caches the simulated scenarios between runs).

Part ``sim``:
  * ``mambo``, the paper's protocol (healthy VARX(12,12,0) and network trained on the
    designated training flights, tested on the rest, 1 s windows, L = 20, 8 hidden):
    false alarms, missed faults and accuracy beside the paper's 9.63 % / 0 % / 96 %.
  * ``hexacopter`` (VARX(3,3,0), 10 s windows stepped 1 s, L = 5, 2 hidden, 4 classes):
    detection and the identification confusion matrix beside the paper's table 6, and
    the ablation (``features="signal"``) on the same split beside table 7.
Part ``real`` (``../shared/data``), leave-one-flight-out only (one log held out per fold,
never a window-level random split; each condition was flown in one session):
  * ArduPilot quad, cut propellers, hover and straight (10 Hz RATE / RCOU, 10 s windows
    stepped 1 s): healthy vs cut, and the severity classes.
  * CrazyPAD (100 Hz, both airborne segments, 1 s windows): healthy vs each condition.
Every table shows ``WindowStatsDetector`` (per-window means and standard deviations into
a logistic regression) beside the TSNN, its ablation and the improved recipe.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "benchmarks"))

from _tsnn_data import halves, mambo_protocol, scenario

from detect import TSNNDetector, WindowStatsDetector
from detect.metrics import confusion_matrix, detection_metrics
from flightdata import HEALTHY, Flight, read_log, scenarios
from sysid import VARX

SHARED = Path(
    os.environ.get("FDI_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)
PAPER_MAMBO = {"false alarms %": 9.63, "missed %": 0.0, "accuracy %": 96.0}
PAPER_HEXA = {"accuracy %": 93.0, "false alarms %": 6.87, "missed %": 0.0}
PAPER_HEXA_ID = {"front": 100.0, "side": 91.11, "back": 97.25}
PAPER_ABLATION = 79.6


# ---------------------------------------------------------------------------- helpers
def _decide(det, flights: list[Flight], window_s: float, step_s: float):
    dec, truth = [], []
    for f in flights:
        w = f.window_array(window_s, step_s)
        if len(w) == 0:
            continue
        dec += [d.label for d in det.decide_batch(w)]
        truth += [HEALTHY if lab is None else lab for lab in w.labels]
    return dec, truth


def _row(name: str, dec, truth) -> dict:
    m = detection_metrics(dec, truth)
    return {
        "detector": name,
        "windows": m.n_windows,
        "false alarms %": m.false_alarms,
        "missed %": m.missed_faults,
        "detection acc %": 100.0
        * np.mean([(d != HEALTHY) == (t != HEALTHY) for d, t in zip(dec, truth)]),
        "accuracy %": m.accuracy,
        "missed_by_class": m.missed_by_class,
    }


def _print_table(title: str, rows: list[dict], paper: dict | None = None) -> None:
    print()
    print(title)
    cols = ["false alarms %", "missed %", "detection acc %", "accuracy %"]
    print(f"  {'detector':<34s}{'windows':>8s}" + "".join(f"{c:>17s}" for c in cols))
    if paper:
        print(
            f"  {'paper':<34s}{'':>8s}"
            + "".join(f"{paper[c]:17.2f}" if c in paper else f"{'':>17s}" for c in cols)
        )
    for r in rows:
        print(f"  {r['detector']:<34s}{r['windows']:8d}" + "".join(f"{r[c]:17.2f}" for c in cols))


def _relabel(f: Flight, label: str) -> Flight:
    return f.replace(label=label, meta={**f.meta, "condition": f.label})


# ---------------------------------------------------------------------------- sim
def part_mambo(quick: bool) -> None:
    t0 = time.perf_counter()
    model_flights, healthy, faulty, tests = mambo_protocol(seed=0, quick=quick)
    na = 4 if quick else 12
    model = VARX(na, na, 0).fit(model_flights)
    print()
    print(
        f"mambo protocol{' (quick)' if quick else ''}: healthy VARX({na},{na},0) on "
        f"{len(model_flights)} healthy segments, d = {model.n_params_}, "
        f"SPP = {model.spp_:.2f}, RSS/SSS = {model.rss_sss_:.2f} %"
    )
    dets = {
        "TSNN (residual CCF, paper recipe)": TSNNDetector(
            model, 20, 8, model_flights=model_flights
        ),
        "TSNN, no cross-fitting": TSNNDetector(model, 20, 8, cross_fit=False),
        "ablation (signal CCF)": TSNNDetector(model, 20, 8, features="signal"),
        "TSNN + residual moments": TSNNDetector(
            model, 20, 8, extra="moments", model_flights=model_flights
        ),
        "WindowStatsDetector": WindowStatsDetector(1.0, 1.0),
    }
    rows = []
    for name, det in dets.items():
        t1 = time.perf_counter()
        det.fit(healthy, faulty)
        fit_s = time.perf_counter() - t1
        dec, truth = _decide(det, tests, 1.0, 1.0)
        r = _row(name, dec, truth)
        r["detector"] = f"{name} [{fit_s:.1f} s]"
        rows.append(r)
    _print_table(
        "Table: mambo, test flights, 1 s windows (paper: Dutta et al., quad)", rows, PAPER_MAMBO
    )
    print(f"  ({time.perf_counter() - t0:.0f} s in all; [..] = training time)")


def _hexa_flights(quick: bool):
    fl = scenario("hexacopter", 0, quick)
    train = [f.airborne() for f in scenarios.split(fl, "train")]
    test = [f.airborne() for f in scenarios.split(fl, "test")]
    return train, test


def part_hexa(quick: bool) -> None:
    train, test = _hexa_flights(quick)
    healthy = [f for f in train if f.label == HEALTHY]
    faulty = [f for f in train if f.label != HEALTHY]
    model = VARX(3, 3, 0).fit(healthy)
    print()
    print(
        f"hexacopter protocol: healthy VARX(3,3,0) on {len(healthy)} healthy flights, "
        f"d = {model.n_params_}, SPP = {model.spp_:.2f}, RSS/SSS = {model.rss_sss_:.2f} %; "
        f"train {len(train)} flights, test {len(test)}"
    )
    dets = {
        "TSNN (residual CCF)": TSNNDetector(
            model, 5, 2, window_s=10.0, step_s=1.0, model_flights=healthy
        ),
        "TSNN, no cross-fitting": TSNNDetector(
            model, 5, 2, window_s=10.0, step_s=1.0, cross_fit=False
        ),
        "ablation (signal CCF)": TSNNDetector(
            model, 5, 2, features="signal", window_s=10.0, step_s=1.0
        ),
        "TSNN + residual moments": TSNNDetector(
            model, 5, 2, extra="moments", window_s=10.0, step_s=1.0, model_flights=healthy
        ),
        "WindowStatsDetector": WindowStatsDetector(10.0, 1.0),
    }
    rows, confs = [], {}
    for name, det in dets.items():
        det.fit(healthy, faulty)
        dec, truth = _decide(det, test, 10.0, 1.0)
        rows.append(_row(name, dec, truth))
        confs[name] = confusion_matrix(dec, truth, classes=["back", "front", "side"])
    _print_table("Table 6/7: hexacopter, test flights, 10 s windows stepped 1 s", rows, PAPER_HEXA)
    print(f"  paper table 7 (ablation accuracy): {PAPER_ABLATION:.1f} %")
    for name, c in confs.items():
        print(f"  identification, {name} (% of true class; rows = decision):")
        print(
            "    paper (front/side/back correct): "
            + ", ".join(f"{k} {v:.2f}" for k, v in PAPER_HEXA_ID.items())
        )
        for ln in c.round(2).to_string().splitlines():
            print("    " + ln)


# ---------------------------------------------------------------------------- real
def _manifest() -> list[dict]:
    with open(SHARED / "manifest.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _normalise_pwm(f: Flight) -> Flight:
    lo, hi = f.meta.get("rc_range", (1000.0, 2000.0))
    return f.replace(u=(np.asarray(f.u) - lo) / (hi - lo))


def _ardupilot(regime: str) -> list[Flight]:
    out = []
    for r in _manifest():
        if r["dataset"] != "ardupilot-quad-props" or r["regime"] != regime:
            continue
        f = read_log(SHARED / r["path"]).resample(10.0).airborne()
        label = HEALTHY if r["condition"] == "good" else r["condition"]
        out.append(f.replace(label=label, meta={**f.meta, "name": f"{regime}/{f.name}"}))
    return out


def _crazypad() -> list[Flight]:
    out = []
    for r in _manifest():
        if r["dataset"] != "crazypad":
            continue
        f = read_log(SHARED / r["path"])
        label = HEALTHY if r["condition"] == "normal" else r["condition"]
        name = r["path"].split("/", 1)[1]
        for k, s in enumerate(f.airborne_segments()):
            s = s.resample(100.0)
            out.append(s.replace(label=label, meta={**s.meta, "name": f"{name}#{k}", "log": name}))
    return out


def _lofo(
    flights: list[Flight],
    groups: list[str],
    makers: dict[str, Callable[[], object]],
    window_s: float,
    step_s: float,
    prep: dict[str, Callable[[Flight], Flight]] | None = None,
) -> dict[str, tuple[list, list, list]]:
    """Leave one group (log) out: fit every detector on the others, decide the held-out.

    Returns decisions, truths and the original condition of every held-out window.
    """
    out: dict[str, tuple[list, list, list]] = {k: ([], [], []) for k in makers}
    for g in sorted(set(groups)):
        train = [f for f, gg in zip(flights, groups) if gg != g]
        test = [f for f, gg in zip(flights, groups) if gg == g]
        for name, make in makers.items():
            p = (prep or {}).get(name, lambda f: f)
            tr = [p(f) for f in train]
            healthy = [h for f in tr if f.label == HEALTHY for h in halves(f)]
            faulty = [f for f in tr if f.label != HEALTHY]
            det = make()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                det.fit(healthy, faulty)
            dec, truth = _decide(det, [p(f) for f in test], window_s, step_s)
            out[name][0].extend(dec)
            out[name][1].extend(truth)
            for f in test:
                n = len(f.window_array(window_s, step_s))
                out[name][2].extend([f.meta.get("condition", f.label)] * n)
    return out


def _real_makers(na: int, L: int, hidden: int, window_s: float, step_s: float, quick: bool):
    kw = dict(window_s=window_s, step_s=step_s, n_restarts=1)
    return {
        "TSNN paper recipe (cross-fit)": lambda: TSNNDetector(VARX(na, na, 0), L, hidden, **kw),
        "TSNN paper recipe, no cross-fit": lambda: TSNNDetector(
            VARX(na, na, 0), L, hidden, cross_fit=False, **kw
        ),
        "ablation (signal CCF)": lambda: TSNNDetector(
            VARX(na, na, 0), L, hidden, features="signal", **kw
        ),
        IMPROVED: lambda: TSNNDetector(
            VARX(na, na, 0), L, hidden, extra="moments_all", cross_fit=False, **kw
        ),
        "WindowStatsDetector": lambda: WindowStatsDetector(window_s, step_s),
    }


#: The improved recipe: residual and input window means and log-variances beside the
#: correlations, PWM normalised by the logged RC range (ArduPilot), no cross-fitting.
IMPROVED = "TSNN improved (+moments, no c-f)"


def part_ardupilot(quick: bool, severity: bool, regimes: list[str]) -> None:
    for regime in regimes:
        flights = _ardupilot(regime)
        groups = [f.name for f in flights]
        makers = _real_makers(3, 5, 2, 10.0, 1.0, quick)
        prep = {IMPROVED: _normalise_pwm}
        det_flights = [f if f.label == HEALTHY else _relabel(f, "cut") for f in flights]
        t0 = time.perf_counter()
        res = _lofo(det_flights, groups, makers, 10.0, 1.0, prep)
        rows = [_row(k, v[0], v[1]) for k, v in res.items()]
        _print_table(
            f"ArduPilot {regime}: healthy vs cut, leave-one-flight-out over {len(flights)} "
            f"flights, 10 s windows stepped 1 s (target: detection >= 90 %, FA <= 10 %) "
            f"[{time.perf_counter() - t0:.0f} s]",
            rows,
        )
        if not severity:
            continue
        res = _lofo(flights, groups, makers, 10.0, 1.0, prep)
        rows = [_row(k, v[0], v[1]) for k, v in res.items()]
        _print_table(
            f"ArduPilot {regime}: severity classes (good, 5, 10, 20, 25 mm), LOFO; "
            "'accuracy' is the identification accuracy",
            rows,
        )


def part_crazypad(quick: bool) -> None:
    flights = _crazypad()
    groups = [f.log for f in flights]
    makers = _real_makers(4, 10, 2, 1.0, 1.0 if quick else 0.5, quick)
    det_flights = [f if f.label == HEALTHY else _relabel(f, "fault") for f in flights]
    t0 = time.perf_counter()
    res = _lofo(det_flights, groups, makers, 1.0, 1.0)
    rows = [_row(k, v[0], v[1]) for k, v in res.items()]
    _print_table(
        f"CrazyPAD: healthy vs any condition, leave-one-log-out over {len(set(groups))} logs "
        f"(both airborne segments), 1 s windows [{time.perf_counter() - t0:.0f} s]",
        rows,
    )
    # per-condition detection rate, from the same folds
    conds = sorted({f.label for f in flights} - {HEALTHY})
    per = {}
    for name, (dec, _truth, cond_of_window) in res.items():
        rates = []
        for c in conds:
            sel = [d for d, cw in zip(dec, cond_of_window) if cw == c]
            rates.append(100.0 * np.mean([d != HEALTHY for d in sel]) if sel else np.nan)
        per[name] = rates
    print("  detection rate per condition, % of that condition's windows decided faulty:")
    print(f"  {'detector':<38s}" + "".join(f"{c:>14s}" for c in conds))
    for name in res:
        print(f"  {name:<38s}" + "".join(f"{v:14.1f}" for v in per[name]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--part", choices=["all", "ardupilot", "crazypad", "real", "sim"], default="all"
    )
    ap.add_argument("--regime", choices=["both", "hover", "straight"], default="both")
    ap.add_argument("--severity", action="store_true", help="also the ArduPilot severity LOFO")
    ap.add_argument("--quick", action="store_true", help="small scenario, fewer restarts")
    args = ap.parse_args()
    if args.part in ("all", "sim"):
        part_mambo(args.quick)
        part_hexa(args.quick)
    if args.part in ("all", "real", "ardupilot", "crazypad"):
        if not (SHARED / "manifest.csv").is_file():
            print(f"real flight logs not found at {SHARED}; skipping the real-data tables")
            return 0
        regimes = ["hover", "straight"] if args.regime == "both" else [args.regime]
        if args.part != "crazypad":
            part_ardupilot(args.quick, args.severity, regimes)
        if args.part != "ardupilot":
            part_crazypad(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
