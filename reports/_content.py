"""What a report says: an :class:`~reports._document.Document` built from an assessment.

:func:`build_document` turns an :class:`~reports._results.Assessment` into the sections
of the report (summary, headline table, per-dataset results, figures, the papers'
figures beside ours); :func:`headline_table` and :func:`summary_lines` are the parts
printed on the terminal too. The renderers (:mod:`reports._html`, :mod:`reports._pdf`)
only walk the document.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ._document import Document, Section

__all__ = ["build_document", "headline_table", "paper_figure", "summary_lines"]


# ---------------------------------------------------------------------- the report
#: The papers' reported figures, by (scenario, detector type); ``None`` scenario = any.
PAPER: dict[tuple[str | None, str], dict[str, Any]] = {
    ("mambo", "tsnn"): {
        "text": "96 % acc, 9.63 % FA, 0 % missed (quad, 200 Hz)",
        "accuracy": 96.0,
        "false_alarm": 9.63,
        "missed": 0.0,
    },
    ("hexacopter", "tsnn"): {
        "text": "detection 93 %, 6.87 % FA, 0 missed; identification front 100 / side "
        "91.11 / back 97.25 % (hexa, 10 Hz)",
        "detection": 93.0,
        "false_alarm": 6.87,
        "missed": 0.0,
        "recall": {"front": 100.0, "side": 91.11, "back": 97.25},
    },
    (None, "tsnn"): {"text": "93-96 % (quad 96 %, hexa 93 %)", "accuracy": 96.0},
    (None, "tsnn_signal"): {"text": "79.6 % (signal-CCF ablation)", "accuracy": 79.6},
    (None, "wavelet_lstm"): {"text": "96 % (x+y+z axes)", "accuracy": 96.0},
    (None, "bp"): {"text": "65 % (BP on 24 wavelet features)", "accuracy": 65.0},
}

#: The wavelet-LSTM axis-fusion study as reported (accuracy, %).
PAPER_AXES = {"x": 75.0, "x+y": 91.33, "x+y+z": 96.0}


def paper_figure(scenario: str | None, dtype: str, name: str = "") -> dict[str, Any]:
    """The paper's reported figure for a detector type on a scenario ({} when none)."""
    if dtype == "wavelet_lstm" and "[" in name:
        axes = name[name.index("[") + 1 : name.rindex("]")]
        if axes in PAPER_AXES:
            return {"text": f"{PAPER_AXES[axes]:g} % ({axes})", "accuracy": PAPER_AXES[axes]}
    return dict(PAPER.get((scenario, dtype)) or PAPER.get((None, dtype)) or {})


def _pct(m: Mapping[str, Any], key: str, ci: bool = True) -> str:
    v = m.get(key, math.nan)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if not ci:
        return f"{v:.1f}"
    lo, hi = m.get(f"{key}_lo", math.nan), m.get(f"{key}_hi", math.nan)
    return f"{v:.1f} [{lo:.1f}, {hi:.1f}]"


def headline_table(results: Sequence[Any], *, reproducible: bool = True) -> pd.DataFrame:
    """One row per (dataset, detector): the numbers of the summary table.

    Parameters
    ----------
    results : sequence of DatasetResult
        The per-dataset results of an assessment.
    reproducible : bool, default=True
        Leave out wall-time columns (decision time), which differ between runs.

    Returns
    -------
    DataFrame
        Columns ``dataset, detector, type, status, windows, accuracy, accuracy_lo,
        accuracy_hi, detection, false_alarm(_lo/_hi), missed(_lo/_hi), identification,
        delay_s, flights_missed, paper`` (rates in %), plus ``ms_per_window`` when not
        ``reproducible``.
    """
    rows = []
    for ds in results:
        for r in ds.runs:
            m = r.metrics
            row: dict[str, Any] = {
                "dataset": ds.name,
                "detector": r.name,
                "type": r.type,
                "status": r.status,
                "windows": int(m.get("windows", 0)),
            }
            for key in ("accuracy", "detection", "false_alarm", "missed", "identification"):
                row[key] = float(m.get(key, math.nan))
                row[f"{key}_lo"] = float(m.get(f"{key}_lo", math.nan))
                row[f"{key}_hi"] = float(m.get(f"{key}_hi", math.nan))
            row["delay_s"] = float(m.get("delay_s", math.nan))
            row["flights_missed"] = int(m.get("flights_missed", 0))
            if not reproducible:
                row["ms_per_window"] = 1000.0 * r.seconds_per_window
            row["paper"] = paper_figure(ds.spec.scenario, r.type, r.name).get("text", "")
            rows.append(row)
    return pd.DataFrame(rows)


def _display_headline(results: Sequence[Any]) -> pd.DataFrame:
    rows = []
    for ds in results:
        for r in ds.runs:
            m = r.metrics
            if r.status != "ok":
                rows.append(
                    {
                        "dataset": ds.name,
                        "detector": r.name,
                        "windows": "–",
                        "accuracy %": r.status,
                        "false alarms %": "–",
                        "missed %": "–",
                        "identification %": "–",
                        "delay s": "–",
                        "ms/window": "–",
                        "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                    }
                )
                continue
            acc = "accuracy" if not math.isnan(m.get("accuracy", math.nan)) else "detection"
            delay = m.get("delay_s", math.nan)
            rows.append(
                {
                    "dataset": ds.name,
                    "detector": r.name,
                    "windows": int(m.get("windows", 0)),
                    "accuracy %": _pct(m, acc) + (" (det.)" if acc == "detection" else ""),
                    "false alarms %": _pct(m, "false_alarm"),
                    "missed %": _pct(m, "missed"),
                    "identification %": _pct(m, "identification"),
                    "delay s": "–" if math.isnan(delay) else f"{delay:.2f}",
                    "ms/window": f"{1000.0 * r.seconds_per_window:.3g}",
                    "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                }
            )
    return pd.DataFrame(rows)


def summary_lines(assessment: Any) -> list[str]:
    """The verdict, one statement per line; reproducible (no times, no paths)."""
    lines = [f"{assessment.config.title} (seed {assessment.config.seed})"]
    for ds in assessment.datasets:
        if ds.status != "ok":
            lines.append(f"Dataset {ds.name}: not available in this build: {ds.reason}.")
            continue
        n_f = len(ds.flights)
        lines.append(
            f"Dataset {ds.name}: {n_f} flight(s), classes {', '.join(ds.classes)}, "
            f"{len(ds.folds)} fold(s)."
        )
        mdl = ds.model
        if mdl.get("status") == "ok":
            o = mdl["orders"]
            rss = mdl.get("rss_sss")
            rss_txt = f", RSS/SSS {rss:.3g} %" if rss is not None else ""
            lines.append(f"  Healthy model VARX({o['na']}, {o['nb']}, {o['nk']}){rss_txt}.")
        elif mdl.get("status") == "skipped":
            lines.append(f"  No healthy model: {mdl.get('reason')}.")
        else:
            lines.append(f"  Healthy model not available: {mdl.get('reason')}.")
        ok = [r for r in ds.runs if r.ok]
        for r in ok:
            m = r.metrics
            key = "accuracy" if not math.isnan(m.get("accuracy", math.nan)) else "detection"
            lines.append(
                f"  {r.name}: {key} {_pct(m, key)} %, false alarms {_pct(m, 'false_alarm')} %, "
                f"missed {_pct(m, 'missed')} % over {m.get('windows', 0)} windows."
            )
        if ok:

            def score(r: Any) -> float:
                v = r.metrics.get("accuracy", math.nan)
                return r.metrics.get("detection", math.nan) if math.isnan(v) else v

            best = max(ok, key=lambda r: (np.nan_to_num(score(r), nan=-1.0), r.name))
            base = [r for r in ok if r.type == "window_stats"]
            verdict = f"  Best: {best.name} ({score(best):.1f} %)"
            if base and base[0] is not best:
                b = base[0]
                lo = best.metrics.get("accuracy_lo", best.metrics.get("detection_lo"))
                beats = lo is not None and not math.isnan(lo) and lo > score(b)
                verdict += (
                    f"; baseline {b.name} {score(b):.1f} %: "
                    + ("clearly beaten" if beats else "not clearly beaten")
                    + " (lower 95 % bound vs baseline)"
                )
            lines.append(verdict + ".")
        bad = [r for r in ds.runs if not r.ok]
        for r in bad:
            lines.append(f"  {r.name}: {r.status}: {r.reason}")
    return lines


def _png(fig: Any, dpi: int = 80) -> bytes:
    """PNG bytes of a figure (no software/date metadata, so identical runs give identical
    bytes); a pyplot-managed figure is closed."""
    import io
    import sys

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close(fig)
    return buf.getvalue()


def _try_figure(section: Section, caption: str, name: str, *args: Any, **kw: Any) -> None:
    """Draw a figure with ``reports.figures.<name>``; a failure becomes a plain sentence."""
    try:
        fn = getattr(_figures_module(), name)
        fig = fn(*args, **kw)
    except Exception as exc:
        section.text(f"(Figure not available: {caption}: {type(exc).__name__}: {exc})")
        return
    section.figure(_png(fig), caption)


def _figures_module() -> Any:
    import importlib

    return importlib.import_module("reports.figures")


def _slug(text: str) -> str:
    out = "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")
    return out or "x"


def build_document(assessment: Any) -> tuple[Document, dict[str, pd.DataFrame]]:
    """Lay out an assessment as one :class:`Document`, in the report's fixed order.

    Parameters
    ----------
    assessment : Assessment
        The results (its ``document`` and ``tables`` are ignored).

    Returns
    -------
    document : Document
        Sections: summary, data, healthy model, detectors, ablation, wavelet-LSTM axis
        fusion and BP comparison, configuration and versions.
    tables : dict of str to DataFrame
        The tables shown, by name (for ``Assessment.tables``).
    """
    cfg = assessment.config

    def figure(section: Section, caption: str, name: str, *args: Any, **kw: Any) -> None:
        if cfg.figures:
            _try_figure(section, caption, name, *args, **kw)

    results = assessment.datasets
    tables: dict[str, pd.DataFrame] = {}
    names = ", ".join(d.name for d in results)
    doc = Document(cfg.title, f"multirotor-fdi assessment of {names}; seed {cfg.seed}")

    # 1. summary
    s = Section("summary", "Summary")
    for line in summary_lines(assessment)[1:]:
        s.text(line.strip())
    head = _display_headline(results)
    tables["headline"] = assessment.metrics
    s.table(
        head,
        "Headline table: every detector on the same test windows",
        note="Rates in % of test windows with 95 % Wilson intervals. Accuracy is the exact "
        "class; '(det.)' marks detection accuracy (healthy vs fault) for detectors that do "
        "not identify the fault. Delay: seconds from fault onset to the end of the first "
        "window decided faulty. ms/window: wall time per decision on this machine (not "
        "reproducible). Paper: the figure the papers report, on their own flights.",
    )
    missing = [(k, v) for k, v in assessment.unavailable]
    if missing:
        s.table(
            pd.DataFrame(missing, columns=["detector or dataset", "why not run"]),
            "Not available or failed in this build",
        )
    else:
        s.text("Every configured detector ran.")
    if not cfg.figures:
        s.text("Figures are off in this report (report.figures = false).")
    doc.sections.append(s)

    # 2. data
    s = Section("data", "Data")
    s.text(
        "Each dataset's flights, their labels and their role. Windows of "
        "a faulty flight that end before the fault onset count as healthy."
    )
    for ds in results:
        sub = s.subsection(_slug(ds.name), f"Dataset {ds.name}")
        if ds.status != "ok":
            sub.text(f"Not available in this build: {ds.reason}.")
            continue
        rows = []
        tested = {i for _tr, te in ds.folds for i in te}
        trained = {i for tr, _te in ds.folds for i in tr}
        for i, f in enumerate(ds.flights):
            role = "loo" if len(ds.folds) > 1 else ("test" if i in tested else "train")
            if len(ds.folds) == 1 and i not in tested and i not in trained:
                role = "unused"
            rows.append(
                {
                    "flight": f.name,
                    "label": f.label,
                    "role": role,
                    "duration s": round(f.duration_s, 3),
                    "rate Hz": round(f.fs, 3),
                    "samples": f.n_samples,
                    "y": ", ".join(f.y_names),
                    "u": ", ".join(f.u_names),
                    "fault onset s": f.meta.get("fault_onset_s"),
                }
            )
        ftab = pd.DataFrame(rows)
        tables[f"flights/{ds.name}"] = ftab
        src = ds.spec.scenario if ds.spec.source == "scenario" else ds.spec.source
        sub.text(
            f"Source: {src}; split: {ds.spec.split}"
            + (f" ({len(ds.folds)} leave-one-flight-out folds)" if len(ds.folds) > 1 else "")
            + f"; windows {ds.spec.windows.length_s:g} s every {ds.spec.windows.step_s:g} s."
        )
        for note in ds.notes:
            sub.text(f"Note: {note}.")
        sub.table(ftab, f"Flights of {ds.name}")
        cls = ftab.groupby("label", sort=True).agg(
            flights=("flight", "count"), total_s=("duration s", "sum")
        )
        sub.table(cls.reset_index(), f"Classes of {ds.name}")
        shown = []
        for label in ds.classes:
            f = next((f for f in ds.flights if f.label == label), None)
            if f is not None:
                shown.append(f)
        for f in shown[:4]:
            figure(
                sub,
                f"Time history of {f.name} ({f.label})",
                "plot_time_history",
                f,
                max_seconds=60.0,
            )
    doc.sections.append(s)

    # 3. healthy model
    s = Section("model", "Healthy model")
    s.text(
        "A VARX model of the healthy aircraft, y[t] = sum A_i y[t-i] + sum B_i u[t-i-nk] + "
        "e[t], estimated by least squares on healthy training flights; order chosen by the "
        "configured criterion (the paper's BIC = ln trace(Sigma) + d ln(N)/N), then "
        "checked on a healthy flight not used for estimation: residual auto- and "
        "cross-correlations inside the 95 % band and a portmanteau test."
    )
    for ds in results:
        sub = s.subsection(_slug(ds.name), f"Dataset {ds.name}")
        mdl = ds.model
        if ds.status != "ok" or mdl.get("status") != "ok":
            why = ds.reason if ds.status != "ok" else mdl.get("reason")
            sub.text(f"Not available: {why}.")
            continue
        o = mdl["orders"]
        facts = pd.DataFrame(
            [
                {
                    "orders": f"VARX({o['na']}, {o['nb']}, {o['nk']})",
                    "parameters d": mdl.get("n_params"),
                    "samples N": mdl.get("n_obs"),
                    "SPP": mdl.get("spp"),
                    "RSS/SSS %": mdl.get("rss_sss"),
                    "BIC (trace)": mdl.get("bic"),
                    "BIC (det)": mdl.get("bic_det"),
                    "AIC": mdl.get("aic"),
                }
            ]
        )
        tables[f"model/{ds.name}"] = facts
        sub.table(facts, f"Chosen healthy model of {ds.name}")
        table = mdl.get("order_table")
        if table is not None and len(table):
            figure(
                sub,
                f"Order selection for {ds.name}",
                "plot_order_selection",
                mdl.get("order_selection", table),
            )
            crit = ds.spec.model.criterion
            t = table.reset_index() if crit not in table.columns else table
            top = t.sort_values(crit).head(8) if crit in t.columns else t.head(8)
            tables[f"order/{ds.name}"] = top
            sub.table(top, f"Best candidate orders by {crit} ({len(table)} candidates)")
        else:
            sub.text("Orders were fixed in the configuration (no order search).")
        val = mdl.get("validation")
        if val is not None:
            sub.text(f"Validated on {mdl.get('validation_flight')}.")
            checks = getattr(val, "checks", {}) or {}
            if "portmanteau" in checks:
                pm = getattr(val, "portmanteau", None)
                p_txt = f" (p = {pm.p_value:.3g})" if hasattr(pm, "p_value") else ""
                sub.text(
                    "Portmanteau verdict: "
                    + (
                        "residual whiteness not rejected"
                        if checks["portmanteau"]
                        else "residual whiteness rejected"
                    )
                    + p_txt
                    + "; overall verdict decided by: "
                    + ", ".join(getattr(val, "require", ()) or ("-",))
                    + "."
                )
            try:
                text = val.summary()
            except Exception as exc:
                text = f"(validation summary not available: {exc})"
            for line in str(text).splitlines():
                if line.strip():
                    sub.text(line.strip())
            try:
                vt = val.to_frame()
                if isinstance(vt, pd.DataFrame) and len(vt):
                    tables[f"validation/{ds.name}"] = vt
                    sub.table(vt.head(30), "Validation tests", index=False)
            except Exception:
                pass
            figure(
                sub,
                f"Residual auto/cross-correlation functions with the band ({ds.name})",
                "plot_correlation_matrix",
                val,
            )
            figure(
                sub,
                f"Residual-input cross-correlation functions with the band ({ds.name})",
                "plot_correlation_matrix",
                val,
                which="input",
            )
        else:
            sub.text(
                "Not validated: "
                + str(mdl.get("validation_error", "sysid.validate is not in this build"))
                + "."
            )
    doc.sections.append(s)

    # 4. detectors
    s = Section("detectors", "Detectors")
    s.text(
        "Each detector is fitted on the training flights of each fold and decides every "
        "window of the held-out test flights online, window after window."
    )
    for ds in results:
        for r in ds.runs:
            sub = s.subsection(_slug(f"{ds.name}-{r.name}"), f"{r.name} on {ds.name}")
            from ._config import DETECTOR_TYPES

            entry = DETECTOR_TYPES[r.type]
            sub.text(f"{entry.class_name}: {entry.description}.")
            if r.params:
                shown_params = ", ".join(f"{k}={v!r}" for k, v in sorted(r.params.items()))
                sub.text(f"Parameters: {shown_params}.")
            if not r.ok:
                sub.text(f"{r.status.capitalize()}: {r.reason}")
                continue
            for w in r.warnings[:5]:
                sub.text(f"Warning while fitting or deciding: {w}")
            if len(r.warnings) > 5:
                sub.text(f"... and {len(r.warnings) - 5} more distinct warnings.")
            m = r.metrics
            mt = pd.DataFrame(
                [
                    {
                        "windows": m.get("windows"),
                        "accuracy %": _pct(m, "accuracy"),
                        "detection %": _pct(m, "detection"),
                        "false alarms %": _pct(m, "false_alarm"),
                        "missed %": _pct(m, "missed"),
                        "identification %": _pct(m, "identification"),
                        "delay s": m.get("delay_s"),
                        "faulty flights missed": f"{m.get('flights_missed', 0)} of "
                        f"{m.get('faulty_flights', 0)}",
                    }
                ]
            )
            sub.table(mt, f"Decisions of {r.name} on {ds.name}")
            paper = paper_figure(ds.spec.scenario, r.type, r.name)
            recalls = {k[7:-1]: v for k, v in m.items() if k.startswith("recall[")}
            if recalls:
                rec = pd.DataFrame(
                    {
                        "class": list(recalls),
                        "identified %": list(recalls.values()),
                        "paper %": [
                            next(
                                (v for k, v in paper.get("recall", {}).items() if k in c),
                                math.nan,
                            )
                            for c in recalls
                        ],
                    }
                )
                sub.table(rec, f"Per-class identification of {r.name}")
            if len(r.confusion):
                tables[f"confusion/{ds.name}/{r.name}"] = r.confusion
                sub.table(r.confusion, f"Confusion matrix of {r.name} (windows)", index=True)
                figure(
                    sub,
                    f"Confusion matrix of {r.name} on {ds.name}",
                    "plot_confusion_matrix",
                    r.confusion,
                    title=f"{r.name} on {ds.name}",
                )
            tl = r.timeline
            picks = []
            for label in ds.classes:
                names = [f.name for f in ds.flights if f.label == label]
                hit = next((n for n in names if n in set(tl["flight"])), None)
                if hit is not None:
                    picks.append(hit)
            for name in picks[: cfg.max_timelines]:
                g = tl[tl["flight"] == name]
                figure(
                    sub,
                    f"Online monitoring of {name} by {r.name}",
                    "plot_monitoring_timeline",
                    g,
                    title=f"{r.name}: {name}",
                )
    doc.sections.append(s)

    # 5. ablation
    s = Section("ablation", "Ablation: residual vs signal cross-correlations")
    s.text(
        "The TSNN feeds the network with cross-correlations of the healthy-model "
        "residuals and the inputs; the ablation feeds the same network with "
        "cross-correlations of the measured signals y and u. The paper: TSNN 93-96 % "
        "vs ablation 79.6 %."
    )
    any_ablation = False
    for ds in results:
        pair = [r for r in ds.runs if r.type in ("tsnn", "tsnn_signal")]
        if not pair:
            continue
        any_ablation = True
        rows = []
        for r in pair:
            m = r.metrics
            rows.append(
                {
                    "dataset": ds.name,
                    "network": r.name,
                    "features": "signal CCF" if r.type == "tsnn_signal" else "residual CCF",
                    "status": r.status,
                    "accuracy %": _pct(m, "accuracy") if r.ok else "–",
                    "false alarms %": _pct(m, "false_alarm") if r.ok else "–",
                    "missed %": _pct(m, "missed") if r.ok else "–",
                    "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                }
            )
        t = pd.DataFrame(rows)
        tables[f"ablation/{ds.name}"] = t
        s.table(t, f"TSNN vs signal-CCF network on {ds.name} (same flights)")
    if not any_ablation:
        s.text("Not run: no dataset lists tsnn and tsnn_signal.")
    doc.sections.append(s)

    # 6. wavelet LSTM
    s = Section("wavelet", "Wavelet-packet LSTM: axis fusion and BP comparison")
    s.text(
        "Level-3 wavelet packet decomposition of 1 s gyro windows, standard deviation "
        "of each node: 8 features per axis. The paper: x 75 %, x+y 91.33 %, x+y+z 96 % "
        "(LSTM); BP network on the same 24 features 65 %."
    )
    any_wav = False
    for ds in results:
        runs = [r for r in ds.runs if r.type in ("wavelet_lstm", "bp")]
        if not runs:
            continue
        any_wav = True
        rows = []
        for r in runs:
            m = r.metrics
            rows.append(
                {
                    "dataset": ds.name,
                    "model": r.name,
                    "status": r.status,
                    "accuracy %": _pct(m, "accuracy") if r.ok else "–",
                    "false alarms %": _pct(m, "false_alarm") if r.ok else "–",
                    "paper %": paper_figure(ds.spec.scenario, r.type, r.name).get(
                        "accuracy", math.nan
                    ),
                }
            )
        t = pd.DataFrame(rows)
        tables[f"wavelet/{ds.name}"] = t
        s.table(t, f"Axis fusion and BP comparison on {ds.name}")
    if not any_wav:
        s.text("Not run: no dataset lists wavelet_lstm or bp.")
    doc.sections.append(s)

    # 7. configuration and versions
    s = Section("config", "Configuration and software")
    s.text(
        f"Configuration: {cfg.source}; seed {cfg.seed}. The same configuration and seed "
        "give the same metrics and the same summary text."
    )
    import json

    desc = cfg.describe()
    for name, d in desc["datasets"].items():
        flat = [
            {"key": f"datasets.{name}.{k}", "value": json.dumps(v, sort_keys=True, default=str)}
            for k, v in d.items()
        ]
        s.table(pd.DataFrame(flat), f"Configuration of dataset {name}")
    from ._config import DETECTOR_TYPES

    try:
        import detect as _detect
    except ImportError:
        _detect = None
    reg = pd.DataFrame(
        [
            {
                "config name": name,
                "class": f"detect.{entry.class_name}",
                "kind": entry.kind,
                "in this build": _detect is not None and hasattr(_detect, entry.class_name),
            }
            for name, entry in sorted(DETECTOR_TYPES.items())
        ]
    )
    tables["registry"] = reg
    s.table(reg, "Detector registry of this build")
    ver = pd.DataFrame(sorted(assessment.versions.items()), columns=["package", "version"])
    tables["versions"] = ver
    s.table(ver, "Software versions")
    timing = pd.DataFrame(
        [{"stage": k, "seconds": round(v, 3)} for k, v in assessment.timing.items()]
    )
    if len(timing):
        s.table(timing, "Wall time per stage on this machine (not reproducible)")
    doc.sections.append(s)
    return doc.check(), tables
