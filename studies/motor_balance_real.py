"""Evidence for issue 13: every detector side by side, leave-one-flight-out, on the real logs.

Run: ``FDI_SHARED_DATA=../shared/data .venv/bin/python studies/motor_balance_real.py
[--part all|crazypad|hover|straight|sitl] [--quick]`` (``--quick`` leaves out the TSNNs
and the multiple-model bank, the slow ones).

Sets (``../shared/data``, data README):
  * CrazyPAD (100 Hz, both airborne segments, 1 s windows): healthy vs fault, and the six
    conditions; per aircraft (E8, E9) too.
  * ArduPilot quad hover and straight (10 Hz, 10 s windows stepped 1 s): healthy vs cut,
    and the five severity classes in hover.
  * ArduPilot SITL quad-plus / hexa-plus motor failures: the failed motor named from the
    windows within 1 s after the onset (onset and motor from the log's PARM event, which
    only the truth sees).

Folds hold out one log (never a random split of windows). Detectors are built from
``detect.registry`` (the names ``fdi assess`` uses) and decide with ``decide_batch``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _lofo as L
from _per_log import crazypad_physics, hover_physics, per_log_table

from flightdata import HEALTHY


class _NestedK:
    """``tsnn_improved`` whose window count k is chosen inside the training folds (a check
    that the default k = window_s/step_s is not tuned on the held-out log).

    ``fit`` runs leave-one-log-out over the training logs with one window per decision,
    smooths each inner held-out log's probabilities for k = 1..20
    (:func:`detect._persistence.moving_mean_scores`), keeps the k with the most windows
    right (the smallest on ties, the least delay), then fits on all training logs with it.
    Inner folds without a healthy or a faulty training log are skipped.
    """

    GRID = range(1, 21)

    def __init__(self, params: dict[str, Any], orders) -> None:
        self.params, self.orders = params, orders

    def fit(self, healthy, faulty):
        from detect._persistence import moving_mean_scores

        flights = [*healthy, *(faulty or [])]
        logs = sorted({f.log for f in flights})
        held = []  # (truth labels, probabilities, classes) of every inner held-out log
        for g in logs:
            train = [f for f in flights if f.log != g]
            h = [f for f in train if f.label == HEALTHY]
            x = [f for f in train if f.label != HEALTHY]
            if not h or not x:
                continue
            det = L.build("tsnn_improved", {**self.params, "persist_windows": 1}, self.orders)
            det.fit(h, x)
            for f in flights:
                if f.log == g:
                    w = f.window_array(self.params["window_s"], self.params["step_s"])
                    if len(w):
                        held.append((np.asarray(w.labels), det.predict_proba(w), det.classes_))
        right = []
        for k in self.GRID:
            n = 0
            for truth, P, classes in held:
                S, _ = moving_mean_scores(P, k)
                n += int(np.sum(np.asarray(classes, dtype=object)[S.argmax(axis=1)] == truth))
            right.append(n)
        self.k_ = list(self.GRID)[int(np.argmax(right))]
        self.det_ = L.build(
            "tsnn_improved", {**self.params, "persist_windows": self.k_}, self.orders
        ).fit(healthy, faulty)
        return self

    @property
    def sequential(self) -> bool:
        return self.det_.sequential

    def reset(self):
        self.det_.reset()
        return self

    def decide_batch(self, windows):
        return self.det_.decide_batch(windows)


def _makers(window_s: float, step_s: float, orders, L_lag: int, hidden: int, quick: bool):
    """name -> (factory, healthy_only) for every detector of a table."""
    w = {"window_s": window_s, "step_s": step_s}
    stat = {"alpha": 0.05, "threshold": "empirical", **w}
    tsnn = {"max_lag": L_lag, "hidden": hidden, "n_restarts": 1, **w}
    # the fixed default blocks (the registry's window_features chooses them by inner CV)
    fw = {"features": ("trim", "level", "u_spread"), **w}
    out: dict[str, tuple[Any, bool]] = {
        "window_stats (baseline)": (lambda: L.build("window_stats", w, None), False),
        "chi2 (empirical)": (lambda: L.build("chi2", stat, orders), True),
        "sprt (empirical)": (
            lambda: L.build("sprt", {**stat, "alpha_scope": "window"}, orders),
            True,
        ),
        "cusum (empirical)": (lambda: L.build("cusum", stat, orders), True),
        "motor_balance (F)": (
            lambda: L.build("motor_balance", {"alpha": 0.03, **w}, None),
            True,
        ),
        "motor_balance (F, flight)": (
            lambda: L.build("motor_balance", {"alpha": 0.03, "evidence": "flight", **w}, None),
            True,
        ),
        "motor_balance (flt, acft)": (
            lambda: L.build(
                "motor_balance",
                {"alpha": 0.03, "evidence": "flight", "reference": "aircraft", **w},
                None,
            ),
            True,
        ),
        "motor_balance (emp, acft)": (
            lambda: L.build(
                "motor_balance",
                {"alpha": 0.03, "threshold": "empirical", "reference": "aircraft", **w},
                None,
            ),
            True,
        ),
        "window_features": (lambda: L.build("window_features", fw, None), False),
        "window_features (acft)": (
            lambda: L.build("window_features", {"reference": "aircraft", **fw}, None),
            False,
        ),
        "window_features (a=.03)": (
            lambda: L.build("window_features", {"alpha": 0.03, **fw}, None),
            False,
        ),
        "window_features (inner cv)": (
            lambda: L.build("window_features", {"select": "inner_cv", **w}, None),
            False,
        ),
    }
    if window_s > 2.0:  # few independent 10 s windows per flight: also 2 s windows
        short = {"alpha": 0.03, "window_s": 2.0, "step_s": 2.0}
        out["motor_balance (F, 2 s win)"] = (lambda: L.build("motor_balance", short, None), True)
    if not quick:
        out["tsnn"] = (lambda: L.build("tsnn", tsnn, orders), False)
        out["tsnn_improved"] = (lambda: L.build("tsnn_improved", tsnn, orders), False)
        if window_s > step_s:  # overlapping windows: the default decides on the last 10
            one = {**tsnn, "persist_windows": 1}
            out["tsnn_improved (1 window)"] = (
                lambda: L.build("tsnn_improved", one, orders),
                False,
            )
            out["tsnn_improved (nested k)"] = (lambda: _NestedK(tsnn, orders), False)
        out["multiple_model"] = (lambda: L.build("multiple_model", stat, orders), False)
    return out


def _with_d_spread(window_s: float, step_s: float, *, persist: bool = False):
    """window_features with the rate-increment spread (vibration proxy) added, and (with
    ``persist``) both with decisions on the mean of the overlapping windows (k = auto)."""
    w = {"window_s": window_s, "step_s": step_s}
    p = {"features": ("trim", "level", "u_spread", "d_spread"), **w}
    out = {"window_features (+d_spread)": (lambda: L.build("window_features", p, None), False)}
    if persist:
        k = {"persist_windows": "auto", **w}
        out["window_features (k=auto)"] = (lambda: L.build("window_features", k, None), False)
        pk = {**p, "persist_windows": "auto"}
        out["window_features (+dsp,k=a)"] = (
            lambda: L.build("window_features", pk, None),
            False,
        )
    return out


#: Detector names to run (``--only``); empty: all.
ONLY: list[str] = []


def _run_all(flights, makers, window_s, step_s):
    runs = []
    for name, (make, healthy_only) in makers.items():
        if ONLY and not any(name.startswith(o) for o in ONLY):
            continue
        t0 = time.perf_counter()
        ws, st = (2.0, 2.0) if "2 s win" in name else (window_s, step_s)
        chosen: list[str] = []

        def note(det, train, chosen=chosen):
            if getattr(det, "select", None) == "inner_cv":
                sel = det.selected_
                k = sel["persist_windows"]
                dsp = "+d_spread" if "d_spread" in sel["features"] else "default"
                chosen.append(f"{dsp},k={k}" + ("" if det.cv_scores_ else " (fallback)"))

        r = L.lofo(
            flights, make, name, window_s=ws, step_s=st, healthy_only=healthy_only, prep=note
        )
        print(f"    {name}: {time.perf_counter() - t0:.0f} s", flush=True)
        if chosen:
            counts = ", ".join(f"{c}: {chosen.count(c)}" for c in sorted(set(chosen)))
            print(f"      chosen per fold: {counts}", flush=True)
        runs.append(r)
    return runs


def _per_log(runs, title: str, flights, describe) -> None:
    """The per-log error table of the ``window_features`` run (when it ran)."""
    for r in runs:
        if r.name == "window_features" and not r.error:
            per_log_table(title, r, flights, describe)


def _rotor_summary(runs, rotor: int) -> None:
    for r in runs:
        if not r.name.startswith("motor_balance") or r.error:
            continue
        named = [
            e.get("rotor")
            for e, t, d in zip(r.extras, r.truth, r.decision)
            if t != HEALTHY and d != HEALTHY
        ]
        if named:
            share = 100.0 * np.mean([k == rotor for k in named])
            print(f"  {r.name}: rotor {rotor} named on {share:.1f} % of {len(named)} alarms")


def _persistence_note(runs) -> None:
    """Where the window errors sit per flight (x = wrong), for the k-window decision and
    the single-window one, and the delay the k-window mean adds."""
    from detect._persistence import added_delay_windows

    for r in runs:
        if not r.name.startswith("tsnn_improved") or r.error:
            continue
        ks = sorted({int(e.get("persist_windows", 1)) for e in r.extras})
        delay = ", ".join(str(added_delay_windows(k)) for k in ks)
        print(f"  {r.name}: k = {ks} windows (per fold), +{delay} windows after a change")
        fl = np.asarray(r.flight, dtype=object)
        wrong = (np.asarray(r.truth) == HEALTHY) != (np.asarray(r.decision) == HEALTHY)
        for name in dict.fromkeys(r.flight):
            sel = fl == name
            if wrong[sel].any():
                marks = "".join("x" if e else "." for e in wrong[sel])
                print(f"      {name:<22s} {int(wrong[sel].sum()):3d} wrong  {marks}")


def part_crazypad(quick: bool) -> None:
    t0 = time.perf_counter()
    flights = L.crazypad()
    makers = {**_makers(1.0, 1.0, (4, 4, 0), 10, 2, quick), **_with_d_spread(1.0, 1.0)}
    print("CrazyPAD detection (healthy vs any condition), leave-one-log-out:")
    runs = _run_all(L.relabel(flights, "fault"), makers, 1.0, 1.0)
    L.table("CrazyPAD, healthy vs fault, 24 logs (48 segments), 1 s windows", runs)
    for a in ("cf21_E8", "cf21_E9"):
        L.table(
            f"  ... aircraft {a} only", runs, mask_of=lambda r, a=a: [x == a for x in r.aircraft]
        )
    _rotor_summary(runs, 3)
    _per_log(runs, "CrazyPAD detection", flights, crazypad_physics)
    print("CrazyPAD condition (6 classes), leave-one-log-out:")
    runs = _run_all(flights, makers, 1.0, 1.0)
    L.table("CrazyPAD, six conditions (statistical tests: detection per condition)", runs)
    for a in ("cf21_E8", "cf21_E9"):
        L.table(
            f"  ... aircraft {a} only", runs, mask_of=lambda r, a=a: [x == a for x in r.aircraft]
        )
    _per_log(runs, "CrazyPAD condition", flights, crazypad_physics)
    print(
        "  (R, P, Y: mean cmd_roll/pitch/yaw, per mille of cmd_thrust; m3 = R/2 - P/2 + Y, the"
        " M3 command offset\n   through the Bitcraze mixer; T: thrust, per mille of 65535;"
        " inc_*: ln sd of the rate increments,\n   rad/s per sample, the d_spread block. A"
        " CoG offset moves R and P only; a weak M3 raises R, -P and Y\n   together (R = -P ="
        " 2 Y). normal/E8_log03 has R = 113 with P and Y like the other healthy E8 logs, a"
        " pure\n   roll trim; its m3 offset is above that of three E8 fault conditions, and"
        " every window of it\n   is called faulty when it is held out: 12 of 72 healthy"
        " windows, 16.7 % false alarms from\n   that log alone.)"
    )
    print(f"  [CrazyPAD {time.perf_counter() - t0:.0f} s]")


def part_ardupilot(regime: str, quick: bool) -> None:
    t0 = time.perf_counter()
    flights = L.ardupilot(regime)
    makers = _makers(10.0, 1.0, (3, 3, 0), 5, 2, quick)
    print(f"ArduPilot {regime} detection, leave-one-flight-out:")
    runs = _run_all(L.relabel(flights, "cut"), makers, 10.0, 1.0)
    L.table(f"ArduPilot {regime}, healthy vs cut, 10 flights, 10 s windows stepped 1 s", runs)
    _persistence_note(runs)
    if regime == "hover":
        print("ArduPilot hover severity (5 classes), leave-one-flight-out:")
        severity = {k: v for k, v in makers.items() if "nested" not in k}  # detection only
        severity.update(_with_d_spread(10.0, 1.0, persist=True))
        runs = _run_all(flights, severity, 10.0, 1.0)
        L.table("ArduPilot hover, severity good/5/10/20/25 mm (statistical: detection)", runs)
        _per_log(runs, "ArduPilot hover severity", flights, hover_physics)
        print(
            "  (C1..C4: motor trims, level: collective, per mille of the RC3 PWM range; max_at:"
            " the motor with\n   the largest trim; inc_*: ln sd of the rate increments, deg/s"
            " per sample, the d_spread block. Rows: (+d_spread) adds that block;\n   (k=auto)"
            " decides on the mean probability of the last 10 windows; (+dsp,k=a) both.)"
        )
    print(f"  [ArduPilot {regime} {time.perf_counter() - t0:.0f} s]")


# ---------------------------------------------------------------------------- SITL
def _furthest_from_trim(f, onset: float) -> int:
    """The issue's plain rule: the motor whose mean output over the first second after
    the onset moves furthest from its own pre-onset mean (1-based)."""
    pre = f.slice_time(None, onset).u.mean(axis=0)
    post = f.slice_time(onset + 1e-6, onset + 1.0).u.mean(axis=0)
    return int(np.argmax(np.abs(post - pre))) + 1


def part_sitl(quick: bool) -> None:
    from detect import monitor

    t0 = time.perf_counter()
    for frame in ("quad-plus", "hexa-plus"):
        flights = L.sitl(frame)
        n = 4 if frame == "quad-plus" else 6
        rows: dict[str, list] = {}
        for i, f in enumerate(flights):
            onset = f.meta["fault_onset_s"]
            motor = int(f.label[5:])
            others = [g for j, g in enumerate(flights) if j != i]
            healthy = [
                g.slice_time(None, g.meta["fault_onset_s"]).replace(label=HEALTHY) for g in others
            ]
            dets: dict[str, Any] = {
                "motor_balance (F)": L.build(
                    "motor_balance", {"alpha": 0.01, "window_s": 1.0, "step_s": 0.1}, None
                ).fit(healthy),
            }
            w = {"window_s": 1.0, "step_s": 0.1}
            if not quick:
                for name, params, orders in (
                    ("window_stats (baseline)", w, None),
                    ("window_features", w, None),
                    ("tsnn", {"max_lag": 3, "hidden": 2, "n_restarts": 1, **w}, (2, 2, 0)),
                    ("multiple_model", {"alpha": 0.01, "threshold": "empirical", **w}, (2, 2, 0)),
                ):
                    try:
                        dets[name] = L.build(name.split(" ")[0], params, orders).fit(
                            healthy, others
                        )
                    except Exception as exc:
                        dets[name] = exc
            for name, det in dets.items():
                if isinstance(det, Exception):
                    rows.setdefault(name, []).append((motor, None, None, None, str(det)[:80]))
                    continue
                tl_w = f.window_array(1.0, 0.1)
                ds = det.decide_batch(tl_w)
                post = [(t, d) for t, d in zip(tl_w.t_end, ds) if onset < t <= onset + 1.0 + 1e-6]
                pre_fa = np.mean([d.is_fault for t, d in zip(tl_w.t_end, ds) if t < onset])

                def named(d):
                    if "rotor" in d.extras:
                        return d.extras["rotor"] if d.is_fault else None
                    return int(d.label[5:]) if d.label.startswith("rotor") else None

                last = named(post[-1][1]) if post else None
                votes = [named(d) for _, d in post if named(d) is not None]
                vote = max(set(votes), key=votes.count) if votes else None
                first = next((t - onset for t, d in post if d.is_fault), np.nan)
                rows.setdefault(name, []).append((motor, last, vote, first, pre_fa))
            rule = _furthest_from_trim(f, onset)
            rows.setdefault("furthest from trim (rule)", []).append(
                (motor, rule, rule, np.nan, np.nan)
            )
        print()
        print(
            f"SITL {frame}: {len(flights)} logs, failed motor named from 1 s windows (10 Hz) "
            "ending within 1 s after the onset; leave-one-log-out"
        )
        print(
            f"  {'detector':<28s}{'last window':>13s}{'majority':>10s}{'delay s':>9s}"
            f"{'pre-onset FA %':>16s}"
        )
        for name, rs in rows.items():
            errs = [r for r in rs if r[1] is None and isinstance(r[-1], str)]
            if errs:
                print(f"  {name:<28s}  not fitted: {errs[0][-1]}")
                continue
            k_last = sum(r[0] == r[1] for r in rs)
            k_vote = sum(r[0] == r[2] for r in rs)
            delay = (
                np.nanmean([r[3] for r in rs]) if any(np.isfinite(r[3]) for r in rs) else np.nan
            )
            fa = (
                np.nanmean([r[4] for r in rs]) * 100
                if any(np.isfinite(r[4]) for r in rs)
                else np.nan
            )
            print(
                f"  {name:<28s}{k_last:>7d} / {len(rs):<3d}{k_vote:>6d} / {len(rs):<3d}"
                f"{delay:9.2f}{fa:16.1f}"
            )
            wrong = [f"m{r[0]}->{r[1]}" for r in rs if r[0] != r[1]]
            if wrong:
                print(f"      misnamed (last window): {', '.join(wrong)}")
        _ = monitor, n
    print(f"  [SITL {time.perf_counter() - t0:.0f} s]")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--part", choices=["all", "crazypad", "hover", "straight", "sitl"], default="all"
    )
    ap.add_argument("--quick", action="store_true", help="leave out the TSNNs and the bank")
    ap.add_argument("--only", nargs="*", default=[], help="detector name prefixes to run")
    args = ap.parse_args()
    ONLY[:] = args.only
    if not (L.SHARED / "manifest.csv").is_file():
        print(f"real flight logs not found at {L.SHARED}; set FDI_SHARED_DATA")
        return 0
    t0 = time.perf_counter()
    if args.part in ("all", "sitl"):
        part_sitl(args.quick)
    if args.part in ("all", "hover"):
        part_ardupilot("hover", args.quick)
    if args.part in ("all", "straight"):
        part_ardupilot("straight", args.quick)
    if args.part in ("all", "crazypad"):
        part_crazypad(args.quick)
    print(f"\n[total {time.perf_counter() - t0:.0f} s on this machine]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
