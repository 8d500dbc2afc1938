"""Evidence for method B (wavelet-packet gyro features + LSTM): prints the tables.

Run: ``.venv/bin/python benchmarks/eval_wavelet.py [--part sim|real|all] [--quick]``.

Part 1 (``sim``): the simulated ``ardrone`` scenario with the paper's split (train
277/91/77, test 200/50/50 one-second windows of healthy / broken5 / broken15): test
accuracy of the LSTM on x, x+y, x+y+z and of the BP network on x+y+z, beside the paper's
75 %, 91.33 %, 96 % and 65 %. The LSTM's sequence length (consecutive 1 s windows) is
chosen by grouped 4-fold cross-validation over the training flights only, never by the
test accuracy; the table also prints the seq_len = 1 LSTM and the plain-std ablation for
reference. Part 1b repeats the x+y+z study over scenario seeds 0..N-1 (``--seeds``), with
one propeller set per class (the paper's experiment) and with a new set every flight.

Part 2 (``real``): the CrazyPAD Crazyflie 2.1 flights in ``../shared/data/crazypad``
(100 Hz gyro ``r_roll, r_pitch, r_yaw``; both airborne segments of each log, trimmed,
resampled to 100 Hz): leave-one-flight-out (one log held out per fold) accuracy,
balanced accuracy and per-class recall, for detection (healthy vs any fault) and
identification (condition), for several window lengths. ``--quick`` runs 1 s windows
only.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from detect import BPDetector, WaveletLSTMDetector
from flightdata import HEALTHY, ConvergenceWarning, Flight, read_log

torch.set_num_threads(1)

SHARED = Path(
    os.environ.get("FDI_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)
#: The paper's split, windows per class.
PAPER_TRAIN = {"healthy": 277, "broken5": 91, "broken15": 77}
PAPER_TEST = {"healthy": 200, "broken5": 50, "broken15": 50}
PAPER_ACC = {"LSTM x": 75.0, "LSTM x+y": 91.33, "LSTM x+y+z": 96.0, "BP x+y+z": 65.0}


# ---------------------------------------------------------------------------- helpers
def _windows_by_class(flights: list[Flight], window_s: float) -> dict[str, list]:
    """(flight, window index) of every 1 s window, by per-window truth."""
    out: dict[str, list] = {}
    for f in flights:
        w = f.window_array(window_s, window_s)
        for i, lab in enumerate(w.labels):
            out.setdefault(str(lab), []).append((f, i))
    return out


def _decide_all(det, flights: list[Flight], window_s: float, step_s: float):
    """Truth and decided labels of every window of every flight."""
    truth, pred = [], []
    for f in flights:
        w = f.window_array(window_s, step_s)
        if len(w) == 0:
            continue
        det.reset()
        truth.extend(str(x) for x in w.labels)
        pred.extend(d.label for d in det.decide_batch(w))
    return np.asarray(truth), np.asarray(pred)


def _recalls(truth: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    return {c: float(np.mean(pred[truth == c] == c)) for c in sorted(set(truth.tolist()))}


# ---------------------------------------------------------------------------- part 1
def _count(flights: list[Flight]) -> dict[str, int]:
    """One-second windows per class (per-window truth)."""
    by = _windows_by_class(flights, 1.0)
    return {c: len(by.get(c, [])) for c in PAPER_TRAIN}


def _subsample(flights: list[Flight], counts: dict[str, int], seed: int) -> list[Flight]:
    """Flights cut to the windows of the paper's split: ``counts[c]`` 1 s windows of c.

    Windows are taken from the start of each flight's per-class run so that consecutive
    windows stay consecutive; each kept run becomes its own (shorter) flight.
    """
    by = _windows_by_class(flights, 1.0)
    rng = np.random.default_rng(seed)
    out = []
    for c, n in counts.items():
        have = by.get(c, [])
        if len(have) < n:
            raise SystemExit(
                f"the scenario gives {len(have)} windows of class {c!r}, the paper's split "
                f"needs {n}"
            )
        keep = sorted(rng.choice(len(have), n, replace=False))
        # group kept windows per flight and rebuild one flight per contiguous run
        per: dict[int, list[int]] = {}
        flights_by_id = {}
        for k in keep:
            f, i = have[k]
            per.setdefault(id(f), []).append(i)
            flights_by_id[id(f)] = f
        for fid, idx in per.items():
            f = flights_by_id[fid]
            L = int(round(f.fs))
            runs = np.split(np.asarray(idx), np.flatnonzero(np.diff(idx) != 1) + 1)
            for r in runs:
                a, b = int(r[0]) * L, (int(r[-1]) + 1) * L
                seg = f.replace(
                    t=f.t[a:b],
                    y=f.y[a:b],
                    u=f.u[a:b],
                    label=c,
                    meta={**f.meta, "fault_onset_s": None},
                )
                out.append(seg)
    return out


def _paper_split(seed: int, propellers: str) -> tuple[list[Flight], list[Flight], list]:
    """Training and test flights of ``scenarios.ardrone`` cut to the paper's split."""
    from flightdata import scenarios

    flights = [f.airborne() for f in scenarios.ardrone(seed=seed, propellers=propellers)]
    train = [f for f in flights if f.meta.get("split") == "train"]
    test = [f for f in flights if f.meta.get("split") == "test"]
    # cut to the paper's window counts when the scenario gives more
    if _count(train) != PAPER_TRAIN:
        train = _subsample(train, PAPER_TRAIN, seed)
    if _count(test) != PAPER_TEST:
        test = _subsample(test, PAPER_TEST, seed + 1)
    sets = {}
    for f in flights:
        sets.setdefault(f.label, tuple(round(x, 1) for x in f.meta["imbalance_pct"]))
    return train, test, sets


def part_sim(seed: int = 0, propellers: str = "per_class") -> None:
    print("=" * 78)
    print(f"Part 1. Simulated ardrone scenario, the paper's split (propellers={propellers!r})")
    print("=" * 78)
    t0 = time.perf_counter()
    train, test, sets = _paper_split(seed, propellers)
    n_tr, n_te = _count(train), _count(test)
    print(
        f"scenarios.ardrone(seed={seed}, propellers={propellers!r}): "
        f"{len(train) + len(test)} flights, {time.perf_counter() - t0:.1f} s to simulate"
    )
    print(f"train windows {n_tr}; test windows {n_te}")
    if propellers == "per_class":
        print(
            "propeller sets (total imbalance per rotor, % of a blade's mass): "
            + "; ".join(f"{c} {list(v)}" for c, v in sets.items())
        )
    T, cv = _select_seq_len(train, seed)
    print(
        "seq_len chosen by 4-fold cross-validation over the TRAINING flights only (whole "
        "flights held out, every 4th flight of each class per fold), LSTM x+y+z:"
    )
    print("  " + ", ".join(f"seq_len {k}: {a:.2f} %" for k, a in cv.items()) + f" -> {T}")
    rows = _fusion_table(train, test, seed, seq_len=T)
    print(
        f"\nLSTM rows: sequences of the last {T} consecutive 1 s windows of a flight (a "
        "flight's\nfirst windows with the shorter history they have), each window gets a "
        "decision;\nBP sees one window. Both read log wavelet-packet std features."
    )
    if T > 1:
        one = _fusion_table(train, test, seed, seq_len=1, bp=False)
        print("The same LSTM with seq_len 1: " + ", ".join(f"{n} {a:.2f} %" for n, a, _, _ in one))
    raw = _fusion_table(train, test, seed, seq_len=T, log_features=False)
    print(
        "Ablation, plain std features as the paper (log_features=False): "
        + ", ".join(f"{n} {a:.2f} %" for n, a, _, _ in raw[2:])
    )
    print(
        f"\n{'method':<12} {'ours %':>7} {'paper %':>8}   recall healthy/broken5/broken15"
        f"   fit+test s"
    )
    for name, acc, rec, secs in rows:
        r = "/".join(f"{100 * rec.get(c, np.nan):.0f}" for c in PAPER_TEST)
        print(f"{name:<12} {acc:7.2f} {PAPER_ACC[name]:8.2f}   {r:<30} {secs:8.1f}")
    lstm3 = rows[2][1]
    bp = rows[3][1]
    verdict = "yes" if lstm3 > bp else ("tie" if lstm3 == bp else "NO")
    print(
        f"\nLSTM x+y+z >= 96 %: {'yes' if lstm3 >= 96 else 'NO'} ({lstm3:.2f} %); "
        f"beats BP: {verdict} ({lstm3:.2f} vs {bp:.2f} %)"
    )
    spread = [
        _fusion_table(train, test, k, seq_len=T, bp=False, axes=(("x", "y", "z"),))[0][1]
        for k in range(5)
    ]
    print(
        "The same LSTM x+y+z with network seeds 0-4 (weights, validation split, batches): "
        + ", ".join(f"{a:.2f}" for a in spread)
        + f" %; mean {np.mean(spread):.2f} %, >= 96 % for {sum(a >= 96 for a in spread)} of 5"
    )
    shift = _axis_shift(train)
    print(
        "Where the fault shows: the largest mean shift of a node's log std from healthy, in"
        "\nhealthy standard deviations, per gyro axis (training windows): "
        + "; ".join(
            f"{c} " + ", ".join(f"{a} {v:.1f}" for a, v in zip("xyz", row))
            for c, row in shift.items()
        )
    )
    print(
        "\nStress test (not in the paper): white noise of standard deviation sigma added to"
        "\nevery gyro sample of the same flights (train and test, seed 123), same models:"
    )
    print(f"{'sigma rad/s':<12}" + "".join(f"{name:>12}" for name, *_ in rows))
    for sigma in (0.1, 0.2):
        rng = np.random.default_rng(123)
        noisy = [
            [f.replace(y=f.y + sigma * rng.standard_normal(f.y.shape)) for f in part]
            for part in (train, test)
        ]
        accs = [acc for _, acc, _, _ in _fusion_table(noisy[0], noisy[1], seed, seq_len=T)]
        print(f"{sigma:<12g}" + "".join(f"{a:12.2f}" for a in accs))


def _axis_shift(flights: list[Flight]) -> dict[str, list[float]]:
    """Per fault class and axis, max over nodes of |mean - healthy mean| / healthy std."""
    det = WaveletLSTMDetector()
    feats: dict[str, list[np.ndarray]] = {}
    for f in flights:
        feats.setdefault(str(f.label), []).append(det.features(f.window_array(1.0, 1.0)))
    H = np.vstack(feats.pop(HEALTHY))
    out = {}
    for c, xs in sorted(feats.items()):
        z = np.abs(np.vstack(xs).mean(0) - H.mean(0)) / H.std(0)
        out[c] = [float(z[8 * a : 8 * a + 8].max()) for a in range(3)]
    return out


def part_seeds(seeds: list[int], propellers: tuple[str, ...]) -> None:
    """LSTM x+y+z (seq_len by CV on training flights) and BP x+y+z over scenario seeds."""
    print("=" * 78)
    print(f"Part 1b. The x+y+z study over scenario seeds {seeds}")
    print("=" * 78)
    print(
        "Each seed is a new simulated aircraft campaign (new propeller sets, wind, noise);"
        "\nthe LSTM's seq_len is chosen by the same training-flight CV for every seed."
    )
    for props in propellers:
        print(f"\npropellers={props!r}")
        print(f"{'seed':>4} {'seq_len':>7} {'LSTM x+y+z %':>13} {'BP x+y+z %':>11}  broken5 set %")
        lstm, bp = [], []
        for seed in seeds:
            train, test, sets = _paper_split(seed, props)
            T, _ = _select_seq_len(train, seed)
            rows = _fusion_table(train, test, seed, seq_len=T, axes=(("x", "y", "z"),))
            lstm.append(rows[0][1])
            bp.append(rows[1][1])
            b5 = list(sets["broken5"][:2]) if props == "per_class" else "one per flight"
            print(f"{seed:>4} {T:>7} {rows[0][1]:>13.2f} {rows[1][1]:>11.2f}  {b5}")
        wins = sum(a > b for a, b in zip(lstm, bp))
        print(
            f"mean {'':>7} {np.mean(lstm):>13.2f} {np.mean(bp):>11.2f}  "
            f"(LSTM min {min(lstm):.2f} %, >= 96 % on {sum(a >= 96 for a in lstm)} of "
            f"{len(seeds)} seeds, beats BP on {wins} of {len(seeds)})"
        )


def _select_seq_len(
    train: list[Flight], seed: int, candidates: tuple[int, ...] = (1, 2, 3, 5, 8, 10)
) -> tuple[int, dict[int, float]]:
    """LSTM x+y+z sequence length by grouped 4-fold cross-validation on training flights.

    Fold ``k`` holds out every flight ``i`` of each class with ``i % 4 == k``; the test
    flights are never seen. Ties go to the shorter sequence.
    """
    cv = {}
    for T in candidates:
        truth, pred = [], []
        for k in range(4):
            fit, val = [], []
            for c in PAPER_TRAIN:
                for i, f in enumerate(f for f in train if f.label == c):
                    (val if i % 4 == k else fit).append(f)
            det = WaveletLSTMDetector(axes=("x", "y", "z"), seed=seed, seq_len=T)
            det.fit([f for f in fit if f.label == HEALTHY], [f for f in fit if f.label != HEALTHY])
            t, p = _decide_all(det, val, 1.0, 1.0)
            truth.append(t)
            pred.append(p)
        cv[T] = 100 * float(np.mean(np.concatenate(truth) == np.concatenate(pred)))
    best = max(cv.values())
    return min(T for T, a in cv.items() if a == best), cv


def _fusion_table(
    train: list[Flight],
    test: list[Flight],
    seed: int,
    seq_len: int = 1,
    bp: bool = True,
    axes: tuple[tuple[str, ...], ...] = (("x",), ("x", "y"), ("x", "y", "z")),
    log_features: bool = True,
) -> list[tuple]:
    """(name, accuracy %, recalls, seconds) of the LSTM on each of ``axes``, then BP x+y+z."""
    healthy = [f for f in train if f.label == HEALTHY]
    faulty = [f for f in train if f.label != HEALTHY]
    rows = []
    kw = dict(seed=seed, log_features=log_features)
    models = [
        ("LSTM " + "+".join(a), WaveletLSTMDetector(axes=a, seq_len=seq_len, **kw)) for a in axes
    ]
    if bp:
        models.append(("BP x+y+z", BPDetector(axes=("x", "y", "z"), **kw)))
    for name, det in models:
        t1 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            det.fit(healthy, faulty)
        truth, pred = _decide_all(det, test, 1.0, 1.0)
        acc = 100 * float(np.mean(truth == pred))
        rows.append((name, acc, _recalls(truth, pred), time.perf_counter() - t1))
    return rows


# ---------------------------------------------------------------------------- part 2
def _crazypad_flights() -> list[tuple[str, str, str, list[Flight]]]:
    """(condition, aircraft, log, airborne segments at 100 Hz) of every CrazyPAD log."""
    manifest = SHARED / "manifest.csv"
    if not manifest.is_file():
        raise SystemExit(f"real flight logs not found at {SHARED} (set FDI_SHARED_DATA)")
    with open(manifest, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["dataset"] == "crazypad"]
    out = []
    for r in rows:
        f = read_log(SHARED / r["path"])
        label = HEALTHY if r["healthy"] == "1" else r["condition"]
        segs = []
        for k, s in enumerate(f.airborne_segments()):
            s = s.resample(100.0)
            s = s.replace(label=label, meta={**s.meta, "name": f"{r['path']}#{k}"})
            segs.append(s)
        out.append((label, r["aircraft"], r["path"], segs))
    return out


def _as_fault(f: Flight) -> Flight:
    """The flight relabelled for detection: healthy stays, every fault becomes "fault"."""
    return f if f.label == HEALTHY else f.replace(label="fault")


def _lofo(data, window_s: float, step_s: float, task: str, lstm_kw: dict, model: str = "LSTM"):
    """Leave-one-flight-out truth/pred over all logs for one task."""
    truth, pred = [], []
    for k in range(len(data)):
        train = [s for j, d in enumerate(data) if j != k for s in d[3]]
        test = data[k][3]
        if task == "detection":
            train = [_as_fault(f) for f in train]
            test = [_as_fault(f) for f in test]
        if model == "LSTM":
            det = WaveletLSTMDetector(
                axes=("x", "y", "z"), seed=0, window_s=window_s, step_s=step_s, **lstm_kw
            )
        else:
            det = BPDetector(axes=("x", "y", "z"), seed=0, window_s=window_s, step_s=step_s)
        det.fit([f for f in train if f.label == HEALTHY], [f for f in train if f.label != HEALTHY])
        t, p = _decide_all(det, test, window_s, step_s)
        truth.append(t)
        pred.append(p)
    return np.concatenate(truth), np.concatenate(pred)


def part_real(quick: bool = False) -> None:
    print("=" * 78)
    print("Part 2. Real CrazyPAD flights (Crazyflie 2.1, 100 Hz gyro), leave-one-flight-out")
    print("=" * 78)
    data = _crazypad_flights()
    n_seg = sum(len(d[3]) for d in data)
    dur = sum(s.duration_s for d in data for s in d[3])
    print(
        f"{len(data)} logs, {n_seg} airborne segments, {dur:.0f} s airborne in all; "
        f"conditions: {sorted({d[0] for d in data})}"
    )
    print("""
What a 100 Hz gyro can see: the log samples the rates at 100 Hz, so its Nyquist
frequency is 50 Hz and a level-3 packet splits 0-50 Hz into 8 bands of 6.25 Hz. A
Crazyflie's rotors turn at roughly 18,000-30,000 rpm, a once-per-revolution (1P)
imbalance line of about 300-500 Hz and a blade-pass line of twice that. Those lines are
far above 50 Hz: what reaches this log is only what survives the firmware's gyro low-pass
filter, folded (aliased) to |f - k 100 Hz|, at a frequency that moves with rotor speed.
So the features here mostly measure low-frequency control activity (how hard the
attitude loop works around an asymmetric rotor), not the blade vibration the paper's
200 Hz gyro records; expect weak identification of mild damage.""")
    lengths = [1.0] if quick else [0.6, 1.0, 2.0, 4.0]
    lstm_kw = dict(max_epochs=150, patience=20)
    step_s = 0.5
    summary = []
    tops: dict[str, list[float]] = {}
    for task in ("detection", "identification"):
        for L in lengths:
            t0 = time.perf_counter()
            truth, pred = _lofo(data, L, step_s, task, lstm_kw)
            rec = _recalls(truth, pred)
            acc = 100 * float(np.mean(truth == pred))
            bal = 100 * float(np.mean(list(rec.values())))
            summary.append((task, L, acc, bal))
            if task == "identification":
                top = max(rec, key=rec.get)
                tops.setdefault(top, []).append(100 * rec[top])
            print(
                f"\n{task}, {L:g} s windows every {step_s:g} s: {truth.size} test windows, "
                f"accuracy {acc:.1f} %, balanced accuracy {bal:.1f} % "
                f"(chance {100 / len(rec):.1f} %), {time.perf_counter() - t0:.0f} s"
            )
            for c, r in rec.items():
                print(f"    recall {c:<14} {100 * r:5.1f} %  ({int(np.sum(truth == c))} windows)")
    for task in ("detection", "identification"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            truth, pred = _lofo(data, 1.0, step_s, task, {}, model="BP")
        rec = _recalls(truth, pred)
        print(
            f"\nBP baseline, {task}, 1 s windows: accuracy "
            f"{100 * float(np.mean(truth == pred)):.1f} %, balanced accuracy "
            f"{100 * float(np.mean(list(rec.values()))):.1f} %"
        )
    print("\nwindow length vs balanced accuracy (LSTM, x+y+z):")
    for task in ("detection", "identification"):
        best = max((s for s in summary if s[0] == task), key=lambda s: s[3])
        line = ", ".join(f"{L:g} s: {bal:.1f} %" for t, L, _, bal in summary if t == task)
        print(f"  {task:<15} {line}  -> best {best[1]:g} s")
    det_bal = [bal for t, _, _, bal in summary if t == "detection"]
    idn_bal = [bal for t, _, _, bal in summary if t == "identification"]
    lead = max(tops, key=lambda c: len(tops[c]))
    lines = [
        f"Detection stays near chance (balanced accuracy {min(det_bal):.1f}-{max(det_bal):.1f} %",
        "against 50 %) at every window length; identification is above chance",
        f"({min(idn_bal):.1f}-{max(idn_bal):.1f} % against {100 / 6:.1f} %), mainly through "
        f"{lead!r} (best-recalled class at {len(tops[lead])} of {len(lengths)} lengths, "
        f"recall {min(tops[lead]):.0f}-{max(tops[lead]):.0f} %).",
        "Longer windows give steadier node standard deviations but fewer, more overlapping",
        "windows per 6-7 s segment (step 0.5 s), so windows of one segment are correlated:",
        "with 24 logs, differences of a few points between window lengths are within the",
        "fold-to-fold spread. Healthy recall is low partly because 6 of the 24 logs are",
        "healthy (the network learns the class frequencies); the data README also warns",
        "that the two airframes and their sessions differ.",
    ]
    print("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["all", "real", "sim"], default="all")
    ap.add_argument("--quick", action="store_true", help="real part: 1 s windows only")
    ap.add_argument("--seed", type=int, default=0, help="scenario seed of part 1 (default 0)")
    ap.add_argument(
        "--propellers",
        choices=["per_class", "per_flight"],
        default="per_class",
        help="part 1: one propeller set per class (the paper) or a new set every flight",
    )
    ap.add_argument(
        "--seeds",
        type=int,
        default=5,
        help="part 1b: repeat the x+y+z study on seeds 0..N-1 for both propeller models "
        "(0 skips it; default 5)",
    )
    args = ap.parse_args(argv)
    if args.part in ("all", "sim"):
        part_sim(args.seed, args.propellers)
        if args.seeds > 0:
            part_seeds(list(range(args.seeds)), ("per_class", "per_flight"))
    if args.part in ("all", "real"):
        part_real(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
