"""What a report shows, section by section: an assessment laid out as one
:class:`~reports.render.document.Document`.

:func:`build_document` calls one function per section, in the report's fixed order:
:func:`summary_section`, :func:`~.caveats.caveats_section`, :func:`data_section`,
:func:`model_section`, :func:`detectors_section`, :func:`delay_section`,
:func:`ablation_section`, :func:`wavelet_section`, :func:`config_section`. Each takes
the assessment and a :class:`Tables` collector (the tables shown, by name, for
``Assessment.tables``) and returns its :class:`Section`. The renderers (:mod:`.html`,
:mod:`.pdf`) only walk the document.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import pandas as pd

from detect import registry

from .. import figures
from .caveats import caveats_section
from .comparison import comparison_frame, comparison_note, display_comparison
from .document import Document, Section, Timing
from .figjobs import DPI, FigureJob, current_batch, figure_batch, to_png
from .paper import paper_figure
from .summary import display_headline, flights_rate, pct, summary_lines

__all__ = [
    "SECTIONS",
    "Tables",
    "ablation_section",
    "build_document",
    "config_section",
    "data_section",
    "delay_section",
    "detectors_section",
    "model_section",
    "summary_section",
    "wavelet_section",
]

#: The tables of a report by name (``"headline"``, ``"flights/<dataset>"``, ...).
Tables = dict[str, pd.DataFrame]


def _png(fig: Any, dpi: float = DPI) -> bytes:
    """PNG bytes of a figure (:func:`.figjobs.to_png`)."""
    return to_png(fig, dpi)


def _figure(
    assessment: Any, section: Section, caption: str, plot: Callable[..., Any], *args, **kw
) -> None:
    """Draw ``plot(*args, **kw)`` into ``section`` when the report has figures; a plot
    that raises becomes a plain sentence, so one odd flight does not lose the report.
    Inside :func:`build_document` the figure is only requested here and drawn with the
    others when the layout is done (:mod:`.figjobs`)."""
    if not assessment.config.figures:
        return
    batch = current_batch()
    if batch is not None:
        batch.request(section, caption, FigureJob(plot, args, kw))
        return
    try:
        fig = plot(*args, **kw)
    except Exception as exc:
        section.text(f"(Figure not available: {caption}: {type(exc).__name__}: {exc})")
        return
    section.figure(_png(fig), caption, dpi=DPI)


def _slug(text: str) -> str:
    out = "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")
    return out or "x"


# ---------------------------------------------------------------------- 1. summary
def summary_section(assessment: Any, tables: Tables) -> Section:
    """The verdict, the headline table and the runs that did not finish."""
    cfg = assessment.config
    s = Section("summary", "Summary")
    for line in summary_lines(assessment, with_caveats=False, with_tables=False)[1:]:
        s.text(line.strip())
    tables["headline"] = assessment.metrics
    s.table(
        display_headline(assessment.datasets),
        "Headline table: every detector on the same test windows",
        note="Rates in % of test windows with 95 % intervals that count flights, not "
        "overlapping windows, as the unit (Wilson on the effective sample size). Flight "
        "columns: healthy flights with any false alarm, faulty flights with any window "
        "after the onset decided faulty. Accuracy is the exact "
        "class; '(det.)' marks detection accuracy (healthy vs fault) for detectors that do "
        "not identify the fault. Delay: seconds from fault onset to the end of the first "
        "window decided faulty. ms/window: wall time per decision on this machine (not "
        "reproducible). Paper: the figure the papers report, on their own flights.",
    )
    for ds in assessment.datasets:
        frame = comparison_frame(ds)
        tables[f"comparison/{ds.name}"] = frame
        s.table(
            display_comparison(ds, frame),
            f"Side by side on {ds.name}: every detector on the same test windows",
            note=comparison_note(ds, frame),
        )
        rows = assessment.metrics[assessment.metrics["dataset"] == ds.name]
        _figure(
            assessment,
            s,
            f"Detectors on {ds.name}: accuracy and false alarms with 95 % intervals "
            "(bars: measured; whiskers: interval; hatched and dotted: the baseline)",
            figures.plot_detector_comparison,
            rows,
            title=f"Dataset {ds.name}",
        )
    if assessment.unavailable:
        s.table(
            pd.DataFrame(list(assessment.unavailable), columns=["detector", "why not run"]),
            "Detectors that did not run or failed",
        )
    else:
        s.text("Every configured detector ran.")
    if not cfg.figures:
        s.text("Figures are off in this report (report.figures = false).")
    return s


# ---------------------------------------------------------------------- 2. data
def _flight_table(ds: Any) -> pd.DataFrame:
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
    return pd.DataFrame(rows)


def data_section(assessment: Any, tables: Tables) -> Section:
    """Each dataset's flights, classes, split and one time history per class."""
    s = Section("data", "Data")
    s.text(
        "Each dataset's flights, their labels and their role. Windows of "
        "a faulty flight that end before the fault onset count as healthy."
    )
    for ds in assessment.datasets:
        sub = s.subsection(_slug(ds.name), f"Dataset {ds.name}")
        ftab = _flight_table(ds)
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
            _figure(
                assessment,
                sub,
                f"Time history of {f.name} ({f.label})",
                figures.plot_time_history,
                f,
                max_seconds=60.0,
            )
    return s


# ---------------------------------------------------------------------- 3. healthy model
def _validation(assessment: Any, sub: Section, tables: Tables, ds: Any) -> None:
    mdl = ds.model
    val = mdl.validation
    if val is None:
        sub.text(f"Not validated: {mdl.validation_error}.")
        return
    sub.text(f"Validated on {mdl.validation_flight}.")
    for line in val.summary().splitlines():
        if line.strip():
            sub.text(line.strip())
    vt = val.to_frame()
    if len(vt):
        tables[f"validation/{ds.name}"] = vt
        sub.table(vt.head(30), "Validation tests", index=False)
    _figure(
        assessment,
        sub,
        f"Residual auto/cross-correlation functions with the band ({ds.name})",
        figures.plot_correlation_matrix,
        val,
    )
    _figure(
        assessment,
        sub,
        f"Residual-input cross-correlation functions with the band ({ds.name})",
        figures.plot_correlation_matrix,
        val,
        which="input",
    )


def model_section(assessment: Any, tables: Tables) -> Section:
    """The healthy VARX of each dataset: facts, order search and validation."""
    s = Section("model", "Healthy model")
    s.text(
        "A VARX model of the healthy aircraft, y[t] = sum A_i y[t-i] + sum B_i u[t-i-nk] + "
        "e[t], estimated by least squares on healthy training flights; order chosen by the "
        "configured criterion (the paper's BIC = ln trace(Sigma) + d ln(N)/N), then "
        "checked on a healthy flight not used for estimation: residual auto- and "
        "cross-correlations inside the 95 % band and a portmanteau test."
    )
    for ds in assessment.datasets:
        sub = s.subsection(_slug(ds.name), f"Dataset {ds.name}")
        mdl = ds.model
        if not mdl.ok:
            sub.text(f"Not available: {mdl.reason}.")
            continue
        facts = mdl.to_frame()
        tables[f"model/{ds.name}"] = facts
        sub.table(facts, f"Chosen healthy model of {ds.name}")
        sel = mdl.order_selection
        if sel is not None and len(sel):
            caption = f"Order selection for {ds.name}"
            _figure(assessment, sub, caption, figures.plot_order_selection, sel)
            crit = ds.spec.model.criterion
            table = sel.table
            t = table.reset_index() if crit not in table.columns else table
            top = t.sort_values(crit).head(8) if crit in t.columns else t.head(8)
            tables[f"order/{ds.name}"] = top
            sub.table(top, f"Best candidate orders by {crit} ({len(table)} candidates)")
        else:
            sub.text("Orders were fixed in the configuration (no order search).")
        _validation(assessment, sub, tables, ds)
    return s


# ---------------------------------------------------------------------- 4. detectors
def _shown_confusion(confusion: pd.DataFrame, detection_only: bool) -> pd.DataFrame:
    """The confusion matrix as shown: a detector that only detects never decides a fault
    class, so its all-zero class columns are left out (the table keeps them)."""
    if not detection_only:
        return confusion
    keep = [c for c in confusion.columns if c == "healthy" or confusion[c].sum() > 0]
    return confusion[keep] if keep else confusion


def _detector_run(assessment: Any, sub: Section, tables: Tables, ds: Any, r: Any) -> None:
    m = r.metrics
    mt = pd.DataFrame(
        [
            {
                "windows": m.get("windows"),
                "accuracy %": pct(m, "accuracy"),
                "detection %": pct(m, "detection"),
                "false alarms %": pct(m, "false_alarm"),
                "missed %": pct(m, "missed"),
                "identification %": pct(m, "identification"),
                "delay s": m.get("delay_s"),
                "faulty flights missed": f"{m.get('flights_missed', 0)} of "
                f"{m.get('faulty_flights', 0)}",
                "healthy flights with a false alarm": flights_rate(m, "flight_false_alarm"),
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
                    next((v for k, v in paper.get("recall", {}).items() if k in c), math.nan)
                    for c in recalls
                ],
            }
        )
        sub.table(rec, f"Per-class identification of {r.name}")
    if len(r.confusion):
        tables[f"confusion/{ds.name}/{r.name}"] = r.confusion
        shown = _shown_confusion(r.confusion, math.isnan(m.get("accuracy", math.nan)))
        caption = (
            f"Confusion matrix of {r.name} on {ds.name}: test windows by true class (rows) "
            "and decision (columns), count and share of the row"
        )
        if assessment.config.figures:
            _figure(
                assessment,
                sub,
                caption,
                figures.plot_confusion_matrix,
                shown,
                title=f"{r.name} on {ds.name}",
            )
        else:
            sub.table(shown, caption + " (windows)", index=True)
    tl = r.timeline
    picks = []
    for label in ds.classes:
        names = [f.name for f in ds.flights if f.label == label]
        hit = next((n for n in names if n in set(tl["flight"])), None)
        if hit is not None:
            picks.append(hit)
    onsets = {f.name: f.meta.get("fault_onset_s") for f in ds.flights if f.label != "healthy"}
    picks = picks[: assessment.config.max_timelines]
    if picks:
        _figure(
            assessment,
            sub,
            f"Online monitoring by {r.name}: " + ", ".join(picks),
            figures.plot_monitoring_timelines,
            [tl[tl["flight"] == name] for name in picks],
            titles=[f"{r.name}: {name}" for name in picks],
            onsets=[onsets.get(name) for name in picks],
        )


def detectors_section(assessment: Any, tables: Tables) -> Section:
    """Every detector on every dataset: decisions, identification, confusion, timelines."""
    s = Section("detectors", "Detectors")
    s.text(
        "Each detector is fitted on the training flights of each fold and decides every "
        "window of the held-out test flights online, window after window."
    )
    for ds in assessment.datasets:
        for r in ds.runs:
            sub = s.subsection(_slug(f"{ds.name}-{r.name}"), f"{r.name} on {ds.name}")
            entry = registry.DETECTORS[r.type]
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
            _detector_run(assessment, sub, tables, ds, r)
    return s


# ---------------------------------------------------------------------- 4b. delay
def delay_section(assessment: Any, tables: Tables) -> Section:
    """Per faulty test flight with a known onset: first alarm, alarms before the onset,
    delay after it and missed, for every detector (``tables["delay/<dataset>"]``)."""
    from ..assessment.delays import delay_table

    s = Section("delay", "Detection delay per flight")
    s.text(
        "For each faulty test flight whose fault onset is known (the simulator's, or the "
        "dataset's onset rule on the log's events; truth only, never a detector input): "
        "the end of the first window decided faulty, the windows decided faulty that end "
        "before the onset (false alarms), the delay from the onset to the end of the first "
        "faulty window ending at or after it, and whether no such window exists (missed). "
        "Times in seconds on each flight's clock."
    )
    for ds in assessment.datasets:
        table = delay_table(ds)
        if table.empty:
            s.text(f"{ds.name}: no faulty test flight has a known fault onset.")
            continue
        tables[f"delay/{ds.name}"] = table
        shown = table.assign(missed=table["missed"].map({True: "yes", False: "no"}))
        s.table(shown.round(3), f"Detection delay per flight on {ds.name}")
    return s


# ---------------------------------------------------------------------- 5. ablation
def ablation_section(assessment: Any, tables: Tables) -> Section | None:
    """TSNN (residual CCF) beside the same network on signal CCF, per dataset.

    None (no section) when no dataset runs ``tsnn`` or ``tsnn_signal``.
    """
    s = Section("ablation", "Ablation: residual vs signal cross-correlations")
    s.text(
        "The TSNN feeds the network with cross-correlations of the healthy-model "
        "residuals and the inputs; the ablation feeds the same network with "
        "cross-correlations of the measured signals y and u. The paper: TSNN 93-96 % "
        "vs ablation 79.6 %."
    )
    any_ablation = False
    for ds in assessment.datasets:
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
                    "accuracy %": pct(m, "accuracy") if r.ok else "–",
                    "false alarms %": pct(m, "false_alarm") if r.ok else "–",
                    "missed %": pct(m, "missed") if r.ok else "–",
                    "paper": paper_figure(ds.spec.scenario, r.type, r.name).get("text", ""),
                }
            )
        t = pd.DataFrame(rows)
        tables[f"ablation/{ds.name}"] = t
        s.table(t, f"TSNN vs signal-CCF network on {ds.name} (same flights)")
        hm = assessment.metrics
        sel = hm[(hm["dataset"] == ds.name) & hm["type"].isin(["tsnn", "tsnn_signal"])]
        ref = {r.name: paper_figure(ds.spec.scenario, r.type, r.name) for r in pair}
        _figure(
            assessment,
            s,
            f"Ablation on {ds.name}: residual-CCF TSNN vs signal-CCF network, 95 % "
            "intervals; diamonds: the paper's figures",
            figures.plot_ablation,
            sel,
            paper=ref,
        )
    return s if any_ablation else None


# ---------------------------------------------------------------------- 6. wavelet LSTM
def wavelet_section(assessment: Any, tables: Tables) -> Section | None:
    """The wavelet-LSTM axis-fusion study and the BP network, per dataset.

    None (no section) when no dataset runs ``wavelet_lstm`` or ``bp``.
    """
    s = Section("wavelet", "Wavelet-packet LSTM: axis fusion and BP comparison")
    s.text(
        "Level-3 wavelet packet decomposition of 1 s gyro windows, standard deviation "
        "of each node: 8 features per axis. The paper: x 75 %, x+y 91.33 %, x+y+z 96 % "
        "(LSTM); BP network on the same 24 features 65 %."
    )
    any_wav = False
    for ds in assessment.datasets:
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
                    "accuracy %": pct(m, "accuracy") if r.ok else "–",
                    "false alarms %": pct(m, "false_alarm") if r.ok else "–",
                    "paper %": paper_figure(ds.spec.scenario, r.type, r.name).get(
                        "accuracy", math.nan
                    ),
                }
            )
        t = pd.DataFrame(rows)
        tables[f"wavelet/{ds.name}"] = t
        s.table(t, f"Axis fusion and BP comparison on {ds.name}")
        hm = assessment.metrics
        sel = hm[(hm["dataset"] == ds.name) & hm["type"].isin(["wavelet_lstm", "bp"])]
        ref = {
            r.name: paper_figure(ds.spec.scenario, r.type, r.name).get("accuracy", math.nan)
            for r in runs
        }
        _figure(
            assessment,
            s,
            f"Axis fusion on {ds.name}: wavelet-packet LSTM on x, x+y, x+y+z gyro axes and "
            "the BP network, accuracy with 95 % intervals; diamonds: the paper's figures "
            "(x 75 %, x+y 91.33 %, x+y+z 96 %, BP 65 %)",
            figures.plot_axis_fusion,
            sel,
            paper=ref,
        )
    return s if any_wav else None


# ---------------------------------------------------------------------- 7. configuration
def config_section(assessment: Any, tables: Tables) -> Section:
    """The configuration, the detector registry, software versions and wall times."""
    cfg = assessment.config
    s = Section("config", "Configuration and software")
    s.text(
        f"Configuration: {cfg.source}; seed {cfg.seed}. The same configuration and seed "
        "give the same metrics and the same summary text."
    )
    desc = cfg.describe()
    for name, d in desc["datasets"].items():
        flat = [
            {"key": f"datasets.{name}.{k}", "value": json.dumps(v, sort_keys=True, default=str)}
            for k, v in d.items()
        ]
        s.table(pd.DataFrame(flat), f"Configuration of dataset {name}")
    reg = pd.DataFrame(
        [
            {
                "config name": name,
                "class": f"detect.{entry.class_name}",
                "kind": entry.kind,
                "needs model": entry.needs_model,
            }
            for name, entry in sorted(registry.DETECTORS.items())
        ]
    )
    tables["registry"] = reg
    s.table(reg, "Detector registry (detect.registry)")
    ver = pd.DataFrame(sorted(assessment.versions.items()), columns=["package", "version"])
    tables["versions"] = ver
    s.table(ver, "Software versions")
    clock = getattr(assessment, "clock", None)
    if clock is not None:
        s.add(Timing("Wall time per stage on this machine (not reproducible)", clock))
    return s


#: The sections of a report, in order; a section function returning None is left out
#: (the papers' comparisons appear only when their detectors ran).
SECTIONS: tuple[Callable[[Any, Tables], Section | None], ...] = (
    summary_section,
    caveats_section,
    data_section,
    model_section,
    detectors_section,
    delay_section,
    ablation_section,
    wavelet_section,
    config_section,
)


def build_document(assessment: Any, *, n_jobs: int = 1) -> tuple[Document, Tables]:
    """Lay out an assessment as one :class:`Document`, in the order of :data:`SECTIONS`.

    Parameters
    ----------
    assessment : Assessment
        The results (its ``document`` and ``tables`` are ignored).
    n_jobs : int, default=1
        Worker processes that draw the figures once the layout is done (1: in this
        process); the figures are the same bytes for any count.

    Returns
    -------
    document : Document
        Sections: summary, caveats, data, healthy model, detectors, detection delay,
        ablation and wavelet-LSTM axis fusion / BP comparison (only when a dataset runs
        those detectors), configuration and versions.
    tables : dict of str to DataFrame
        The tables shown, by name (for ``Assessment.tables``).
    """
    cfg = assessment.config
    names = ", ".join(d.name for d in assessment.datasets)
    doc = Document(cfg.title, f"multirotor-fdi assessment of {names}; seed {cfg.seed}")
    tables: Tables = {}
    with figure_batch(n_jobs):
        built = (section(assessment, tables) for section in SECTIONS)
        doc.sections.extend(s for s in built if s is not None)
    return doc.check(), tables
