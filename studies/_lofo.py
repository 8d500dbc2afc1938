"""Leave-one-flight-out on the real logs of ``../shared/data``: loaders, the split, metrics.

The folds are the assessment runner's own (:func:`reports.assessment.splits.make_folds`,
``split="loo"``), taken over logs instead of flights. Folds hold out one *log* (an
ArduPilot flight, a CrazyPAD log with its two airborne segments); never a random split
of windows, because windows of one flight share its session, battery and trim.

Detectors come from :mod:`detect.registry` (the table ``fdi assess`` reads) and decide
with ``decide_batch`` on each held-out flight's windows, as ``fdi monitor`` does.
"""

from __future__ import annotations

import csv
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from detect.registry import get
from flightdata import HEALTHY, Flight, read_log
from reports.assessment.splits import make_folds
from sysid import VARX

SHARED = Path(
    os.environ.get("FDI_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


# ---------------------------------------------------------------------------- loaders
def manifest() -> list[dict[str, str]]:
    with open(SHARED / "manifest.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def ardupilot(regime: str) -> list[Flight]:
    """The 10 flights of one regime, 10 Hz, steady airborne part; label = condition."""
    out = []
    for r in manifest():
        if r["dataset"] != "ardupilot-quad-props" or r["regime"] != regime:
            continue
        f = read_log(SHARED / r["path"]).resample(10.0).airborne()
        label = HEALTHY if r["condition"] == "good" else r["condition"]
        meta = {
            **f.meta,
            "name": f"{regime}/{f.name}",
            "log": r["path"],
            "aircraft": r["aircraft"],
            "session": r["session_utc"][:10],
            "condition": label,
        }
        out.append(f.replace(label=label, meta=meta))
    return out


def crazypad() -> list[Flight]:
    """Both airborne segments of the 24 CrazyPAD logs, 100 Hz; label = condition."""
    out = []
    for r in manifest():
        if r["dataset"] != "crazypad":
            continue
        f = read_log(SHARED / r["path"])
        label = HEALTHY if r["condition"] == "normal" else r["condition"]
        for k, s in enumerate(f.airborne_segments()):
            s = s.resample(100.0)
            meta = {
                **s.meta,
                "name": f"{r['path'].split('/', 1)[1]}#{k}",
                "log": r["path"],
                "aircraft": r["aircraft"],
                "condition": label,
            }
            out.append(s.replace(label=label, meta=meta))
    return out


def sitl_onset(f: Flight) -> tuple[float, int]:
    """Truth of a SITL log (never shown to a detector): time and motor of the first
    ``SERVOn_FUNCTION`` change in the log's events."""
    ev = f.events
    ev = ev[(ev["kind"] == "param") & ev["name"].str.match(r"SERVO\d+_FUNCTION")]
    if ev.empty:
        raise ValueError(f"{f.name}: no SERVOn_FUNCTION change among the events")
    row = ev.iloc[0]
    return float(row["time"]), int(str(row["name"])[5:-9])


def sitl(frame: str, *, lead_s: float = 2.0, after_s: float = 1.5) -> list[Flight]:
    """SITL motor-failure logs of one frame, from lift-off + ``lead_s`` to ``after_s``
    past the onset; ``meta["fault_onset_s"]`` and the label ``rotor<k>`` from the first
    PARM change (its motor agrees with the file name, checked)."""
    out = []
    for path in sorted((SHARED / "ardupilot-sitl-motor" / frame).glob("*.bin")):
        f = read_log(path)
        onset, motor = sitl_onset(f)
        if motor != int(path.stem[1]):
            raise ValueError(f"{path}: first failed motor {motor} disagrees with the name")
        start = f.airborne_segments()[0].t[0] + lead_s
        g = f.slice_time(start, onset + after_s)
        meta = {**g.meta, "name": f"{frame}/{path.stem}", "fault_onset_s": onset}
        out.append(g.replace(label=f"rotor{motor}", meta=meta))
    return out


def relabel(flights: Sequence[Flight], label: str) -> list[Flight]:
    """Every faulty flight relabelled ``label`` (detection tables)."""
    return [f if f.label == HEALTHY else f.replace(label=label) for f in flights]


# ---------------------------------------------------------------------------- LOFO
@dataclass
class Run:
    """Held-out decisions of one detector over all folds."""

    name: str
    flight: list[str] = field(default_factory=list)
    truth: list[str] = field(default_factory=list)
    decision: list[str] = field(default_factory=list)
    aircraft: list[str] = field(default_factory=list)
    extras: list[dict[str, Any]] = field(default_factory=list)
    fit_s: float = 0.0
    failed: list[tuple[str, str]] = field(default_factory=list)

    @property
    def error(self) -> str:
        """Why no fold could be fitted (empty when at least one was)."""
        return self.failed[0][1] if self.failed and not self.truth else ""


def build(name: str, params: dict[str, Any], model_orders: tuple[int, int, int] | None):
    """A detector from the registry, with an unfitted VARX when it needs a model."""
    entry = get(name)
    if entry.needs_model:
        return entry.build(VARX(*model_orders), **params)
    return entry.build(**params)


def lofo(
    flights: Sequence[Flight],
    make: Callable[[], Any],
    name: str,
    *,
    window_s: float,
    step_s: float,
    group: Callable[[Flight], str] = lambda f: f.log,
    healthy_only: bool = False,
    prep: Callable[[Sequence[Flight], Sequence[Flight]], None] | None = None,
) -> Run:
    """Hold out one log at a time: fit ``make()`` on the rest, decide the held-out windows.

    ``healthy_only`` fits on the healthy training flights alone (statistical tests).
    ``prep(detector, train_flights)`` runs after fit (e.g. a per-aircraft reference).
    """
    run = Run(name)
    groups = sorted({group(f) for f in flights})
    for _, (held_out,) in make_folds("loo", [None] * len(groups)):
        g = groups[held_out]
        train = [f for f in flights if group(f) != g]
        test = [f for f in flights if group(f) == g]
        healthy = [f for f in train if f.label == HEALTHY]
        faulty = [f for f in train if f.label != HEALTHY]
        det = make()
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                det.fit(healthy, None if healthy_only else faulty)
                if prep is not None:
                    prep(det, train)
        except Exception as exc:  # a fold that cannot be fitted is reported, not fatal
            run.failed.append((g, f"{type(exc).__name__}: {exc}"))
            continue
        run.fit_s += time.perf_counter() - t0
        for f in test:
            w = f.window_array(window_s, step_s)
            if not len(w):
                continue
            det.reset()
            if det.sequential:  # one window at a time, in order, as monitor() feeds them
                ds = [d for i in range(len(w)) for d in det.decide_batch(w.batch_of(i))]
            else:
                ds = det.decide_batch(w)
            run.flight += [f.name] * len(ds)
            run.truth += [HEALTHY if lab is None else lab for lab in w.labels]
            run.decision += [d.label for d in ds]
            run.aircraft += [str(f.meta.get("aircraft", ""))] * len(ds)
            run.extras += [dict(d.extras, t_end=float(t)) for d, t in zip(ds, w.t_end)]
    return run


# ---------------------------------------------------------------------------- metrics
def _pct(k: float, n: float) -> float:
    return 100.0 * k / n if n else math.nan


def metrics(run: Run, *, mask: Sequence[bool] | None = None) -> dict[str, Any]:
    """Window- and flight-level rates of a run (%), per-class recall included.

    ``det`` = healthy/fault correct; ``fa`` = healthy windows called faulty; ``miss`` =
    faulty windows called healthy; ``acc`` = exact class (a generic ``"fault"`` counts on a
    faulty window only when there is one fault class); ``recall[c]``. Flight level: a
    flight's decision is the most frequent decision of its windows.
    """
    keep = np.ones(len(run.truth), bool) if mask is None else np.asarray(mask, bool)
    t = np.asarray(run.truth, dtype=object)[keep]
    d = np.asarray(run.decision, dtype=object)[keep]
    fl = np.asarray(run.flight, dtype=object)[keep]
    out: dict[str, Any] = {"n": int(t.size)}
    if not t.size:
        return out
    faults = sorted(set(t) - {HEALTHY})
    generic = set(d) <= {HEALTHY, "fault"}
    mapped = np.where((d == "fault") & (len(faults) == 1), faults[0] if faults else "", d)
    h = t == HEALTHY
    out["det"] = _pct(np.sum(h == (d == HEALTHY)), t.size)
    out["fa"] = _pct(np.sum(h & (d != HEALTHY)), h.sum())
    out["miss"] = _pct(np.sum(~h & (d == HEALTHY)), (~h).sum())
    out["acc"] = math.nan if generic and len(faults) > 1 else _pct(np.sum(mapped == t), t.size)
    for c in [HEALTHY, *faults]:
        sel = t == c
        if c == HEALTHY:
            out[f"recall[{c}]"] = _pct(np.sum(d[sel] == HEALTHY), sel.sum())
        elif generic and len(faults) > 1:
            out[f"recall[{c}]"] = _pct(np.sum(d[sel] != HEALTHY), sel.sum())  # detection
        else:
            out[f"recall[{c}]"] = _pct(np.sum(mapped[sel] == c), sel.sum())
    # flight level: majority decision per flight
    ft, fd = [], []
    for name in dict.fromkeys(fl):
        sel = fl == name
        vals, counts = np.unique(d[sel].astype(str), return_counts=True)
        fd.append(vals[np.argmax(counts)])
        ft.append(t[sel][0])
    ft, fd = np.asarray(ft, dtype=object), np.asarray(fd, dtype=object)
    fmapped = np.where((fd == "fault") & (len(faults) == 1), faults[0] if faults else "", fd)
    fh = ft == HEALTHY
    out["flights"] = int(ft.size)
    out["f_det"] = _pct(np.sum(fh == (fd == HEALTHY)), ft.size)
    out["f_fa"] = _pct(np.sum(fh & (fd != HEALTHY)), fh.sum())
    out["f_acc"] = (
        math.nan if generic and len(faults) > 1 else _pct(np.sum(fmapped == ft), ft.size)
    )
    return out


def table(title: str, runs: Sequence[Run], *, mask_of: Callable[[Run], Any] | None = None):
    """Print every run side by side: window-level rates, per-class recall, flight level."""
    rows = [(r, metrics(r, mask=None if mask_of is None else mask_of(r))) for r in runs]
    classes = []
    for _, m in rows:
        classes += [k for k in m if k.startswith("recall[") and k not in classes]
    cols = ["det", "fa", "miss", "acc", *classes, "f_det", "f_fa", "f_acc"]
    short = {c: c.replace("recall[", "").replace("]", "")[:10] for c in cols}
    print()
    print(title)
    print(
        f"  {'detector':<26s}{'win':>6s}" + "".join(f"{short[c]:>11s}" for c in cols) + "   fit s"
    )
    for r, m in rows:
        if r.error:
            print(f"  {r.name:<26s}  not run: {r.error[:150]}")
            continue
        vals = "".join(
            f"{m[c]:11.1f}"
            if isinstance(m.get(c), float) and not math.isnan(m[c])
            else f"{'-':>11s}"
            for c in cols
        )
        print(f"  {r.name:<26s}{m['n']:6d}{vals}{r.fit_s:8.1f}")
        if r.failed:
            names = ", ".join(str(g).rsplit("/", 1)[-1] for g, _ in r.failed)
            print(f"      {len(r.failed)} fold(s) not fitted ({names}): {r.failed[0][1][:110]}")
    print(
        "  (window level: det = healthy/fault correct, fa = false alarms, miss = missed, acc ="
        " exact class, then recall per class; f_* = flight level, majority of windows)"
    )
