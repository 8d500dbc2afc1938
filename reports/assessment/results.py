"""Results of an assessment: one :class:`DetectorRun` per detector and dataset, one
:class:`DatasetResult` per dataset, and the :class:`Assessment` that renders them to
HTML, PDF and JSON (through the one content model of :mod:`reports.render`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flightdata import HEALTHY, Flight, Summary
from flightdata._atomic import atomic_write, atomic_write_set, check_destination

from ..render.caveats import caveats
from ..render.comparison import best_sentence, comparison_frame
from ..render.document import Document
from ..render.html import render_html
from ..render.pdf import render_pdf
from ..render.summary import summary_lines
from .healthy import HealthyModel
from .specs import AssessConfig, DatasetSpec

__all__ = ["Assessment", "DatasetResult", "DetectorRun"]


# ---------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class DetectorRun:
    """One detector on one dataset.

    Attributes
    ----------
    dataset, name, type : str
        Dataset name, config name and registry type of the detector.
    status : {"ok", "unavailable", "failed"}
        ``"unavailable"``: a prerequisite is missing (the healthy model it needs could
        not be identified); ``"failed"``: raised while fitting or deciding (``reason``
        says what).
    reason : str
        Why it is not ``"ok"`` (empty when it is).
    timeline : DataFrame
        Every test window: ``flight``, ``fold``, ``t_start``, ``t_end``, ``decision``,
        ``statistic``, ``threshold``, ``p_value``, ``truth``.
    metrics : dict
        Counts and rates (see :func:`detect.metrics.timeline_metrics`).
    confusion : DataFrame
        Truth (rows) by decision (columns), window counts.
    seconds_per_window : float
        Mean wall time of one decision (not reproducible; kept out of ``metrics``).
    fit_seconds : float
        Wall time of fitting, summed over folds (not reproducible).
    warnings : tuple of str
        Distinct warnings raised while fitting and deciding (e.g. a miscalibrated
        theoretical threshold), shown in the report.
    """

    dataset: str
    name: str
    type: str
    status: str
    reason: str = ""
    timeline: pd.DataFrame = field(default_factory=pd.DataFrame)
    metrics: Mapping[str, Any] = field(default_factory=dict)
    confusion: pd.DataFrame = field(default_factory=pd.DataFrame)
    seconds_per_window: float = math.nan
    warnings: tuple[str, ...] = ()
    fit_seconds: float = math.nan
    params: Mapping[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the detector ran."""
        return self.status == "ok"


@dataclass(frozen=True, eq=False)
class DatasetResult:
    """Everything computed for one dataset: flights, healthy model, detector runs.

    Attributes
    ----------
    spec : DatasetSpec
        The dataset's configuration.
    flights : tuple of Flight
        All flights, in load order.
    folds : tuple of (tuple of int, tuple of int)
        Train and test flight indices of each fold.
    model : HealthyModel
        The healthy-model stage (orders, fitted models, validation).
    runs : tuple of DetectorRun
        One per configured detector (plus the axis-fusion variants).
    notes : tuple of str
        Plain statements for the report (fallbacks taken, choices made).
    """

    spec: DatasetSpec
    flights: tuple[Flight, ...] = ()
    folds: tuple[tuple[tuple[int, ...], tuple[int, ...]], ...] = ()
    model: HealthyModel = field(default_factory=lambda: HealthyModel("skipped"))
    runs: tuple[DetectorRun, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The dataset name."""
        return self.spec.name

    @property
    def classes(self) -> list[str]:
        """Labels present, healthy first, the rest sorted."""
        labels = {f.label for f in self.flights if f.label}
        return [HEALTHY] + sorted(labels - {HEALTHY}) if HEALTHY in labels else sorted(labels)


@dataclass(frozen=True, eq=False)
class Assessment:
    """The outcome of :func:`assess`: tables, figures and the report content.

    Attributes
    ----------
    config : AssessConfig
        The validated configuration.
    datasets : tuple of DatasetResult
        Per-dataset results.
    metrics : DataFrame
        The headline table, one row per (dataset, detector): reproducible numbers only
        (same seed, same table).
    tables : dict of str to DataFrame
        Every table shown in the report, by name.
    document : Document
        The report content both renderers consume.
    versions : dict of str to str
        Python and library versions.
    timing : dict of str to float
        Wall seconds per stage (not reproducible; shown only in the timing table).
    unavailable : tuple of (str, str)
        ``("dataset/detector", reason)`` of every run that did not finish.
    clock : Clock, optional
        The run's clock; :meth:`write` times itself on it, so the report's timing table
        includes the writing.
    saved_detectors : tuple of SavedDetector
        With ``report.save_detectors``: each detector fitted on all flights of its
        dataset (:mod:`.saving`), or why it was not saved; :meth:`write` writes them.
    """

    config: AssessConfig
    datasets: tuple[DatasetResult, ...]
    metrics: pd.DataFrame
    tables: Mapping[str, pd.DataFrame]
    document: Document
    versions: Mapping[str, str]
    timing: Mapping[str, float]
    unavailable: tuple[tuple[str, str], ...] = ()
    clock: Any = field(default=None, repr=False, compare=False)
    saved_detectors: tuple[Any, ...] = ()

    def __repr__(self) -> str:
        runs = sum(len(ds.runs) for ds in self.datasets)
        names = ", ".join(ds.name for ds in self.datasets)
        return (
            f"<Assessment {self.config.title!r}: datasets [{names}], {runs} detector runs, "
            f"{len(self.unavailable)} not finished, seed {self.config.seed}>"
        )

    def to_frame(self) -> pd.DataFrame:
        """The headline metrics table (a copy); float noise of the interval arithmetic
        (such as 4e-17) is shown as 0 and rates are clipped to [0, 100] %."""
        return clean_rates(self.metrics)

    def plot(self, dataset: str | None = None, ax: Any = None) -> Any:
        """Every detector of one dataset side by side, accuracy and false alarms with
        their intervals (:func:`reports.figures.plot_detector_comparison`); returns the
        pair of matplotlib Axes.

        Parameters
        ----------
        dataset : str, optional
            The dataset's name; default the first.
        ax : pair of matplotlib Axes, optional
            Where to draw.
        """
        from .. import figures

        names = [ds.name for ds in self.datasets]
        name = names[0] if dataset is None else dataset
        if name not in names:
            from flightdata import ConfigError

            raise ConfigError(f"no dataset {name!r} in this assessment; choose from {names}")
        rows = self.metrics[self.metrics["dataset"] == name]
        fig = figures.plot_detector_comparison(rows, ax, title=f"Dataset {name}")
        return ax if ax is not None else fig.axes[:2]

    def summary(self) -> Summary:
        """A plain-text verdict: identical for identical configuration and seed (a
        :class:`flightdata.Summary`: prints as text, renders in a notebook)."""
        lines = summary_lines(self)
        if self.config.save_detectors:
            lines = [*lines, "", "Detectors fitted on all flights (report.save_detectors):"]
            for d in self.saved_detectors:
                said = d.file if d.file else f"not saved: {d.reason}"
                lines.append(f"  {d.dataset}/{d.detector}: {said}")
        return Summary("\n".join(lines), self.config.title)

    def render_html(self) -> str:
        """The HTML report as a string."""
        return render_html(self.document)

    def render_pdf(self) -> bytes:
        """The PDF report as bytes."""
        return render_pdf(self.document)[0]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict: summary, caveats, metrics, the side-by-side table of each
        dataset (``comparison``: rows and the best-detector sentence), confusion matrices,
        model, config, versions, timing."""
        runs = {}
        for ds in self.datasets:
            for r in ds.runs:
                runs[f"{ds.name}/{r.name}"] = {
                    "status": r.status,
                    "reason": r.reason,
                    "metrics": _jsonable(dict(r.metrics)),
                    "confusion": _jsonable(r.confusion.to_dict(orient="index")),
                }
        models = {ds.name: _jsonable(ds.model.to_dict()) for ds in self.datasets}
        comparison = {}
        for ds in self.datasets:
            frame = comparison_frame(ds)
            comparison[ds.name] = {
                "rows": _jsonable(frame.to_dict(orient="records")),
                "best": best_sentence(ds, frame),
            }
        return {
            "schema": "multirotor-fdi.assessment/1",
            "title": self.config.title,
            "summary": self.summary(),
            "caveats": [
                {"dataset": c.dataset, "kind": c.kind, "detector": c.detector, "text": c.text}
                for c in caveats(self)
            ],
            "metrics": _jsonable(self.metrics.to_dict(orient="records")),
            "comparison": comparison,
            "runs": runs,
            "models": models,
            "unavailable": [list(u) for u in self.unavailable],
            "config": _jsonable(self.config.describe()),
            "versions": dict(self.versions),
            "timing_s (not reproducible)": _jsonable(dict(self.timing)),
            **(
                {"saved_detectors": [d.to_dict() for d in self.saved_detectors]}
                if self.config.save_detectors
                else {}
            ),
        }

    def to_html(self, path: str | Path) -> Path:
        """Write the self-contained HTML report atomically; returns the path."""
        return atomic_write(path, self.render_html().encode("utf-8"))

    def to_pdf(self, path: str | Path) -> Path:
        """Write the PDF report atomically; returns the path."""
        return atomic_write(path, self.render_pdf())

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON atomically; returns the path."""
        text = json.dumps(self.to_dict(), indent=2, sort_keys=False, allow_nan=False)
        return atomic_write(path, text.encode("utf-8"))

    def _rendered(self) -> tuple[bytes, bytes, bytes]:
        html = self.render_html().encode("utf-8")
        pdf = self.render_pdf()
        js = json.dumps(self.to_dict(), indent=2, allow_nan=False).encode("utf-8")
        return html, pdf, js

    def write(self, out_dir: str | Path, stem: str = "report") -> dict[str, Path]:
        """Render HTML, PDF and JSON, then write the three into ``out_dir`` as a set.

        The destination is checked first, then everything is rendered in memory, then
        the files are written to a temporary folder beside ``out_dir`` and moved into
        place together (:func:`flightdata._atomic.atomic_write_set`): after an error or
        an interruption (SIGINT, SIGTERM) none of them is there, and earlier report
        files of the same name are as they were.

        With ``report.save_detectors`` the saved detectors' files
        (``detectors/<dataset>-<detector>.json`` and their ``.npz``) are part of the set.

        Returns
        -------
        dict
            ``{"html": path, "pdf": path, "json": path}``.

        Raises
        ------
        ConfigError
            If ``out_dir`` is a file or cannot be written.
        """
        check_destination(out_dir, folder=True, option="out_dir")
        if self.clock is not None:
            with self.clock.stage("report: writing HTML, PDF and JSON"):
                html, pdf, js = self._rendered()
        else:
            html, pdf, js = self._rendered()
        files = {f"{stem}.html": html, f"{stem}.pdf": pdf, f"{stem}.json": js}
        for saved in self.saved_detectors:
            files.update(saved.files)  # detectors/<dataset>-<detector>.json, .npz, parts
        written = atomic_write_set(out_dir, files)
        return {ext: written[f"{stem}.{ext}"] for ext in ("html", "pdf", "json")}


def clean_rates(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy with float noise removed: ``|x| < 1e-9`` becomes 0, and the rate columns
    (``accuracy``, ``detection``, ``false_alarm``, ``missed``, ``identification`` and
    their ``_lo``/``_hi`` bounds, in %) are clipped to [0, 100]."""
    out = frame.copy()
    rates = ("accuracy", "detection", "false_alarm", "missed", "identification")
    for c in out.columns:
        if out[c].dtype.kind != "f":
            continue
        v = out[c].to_numpy(dtype=float, copy=True)
        v[np.abs(v) < 1e-9] = 0.0
        if str(c).split("_lo")[0].split("_hi")[0] in rates:
            v = np.clip(v, 0.0, 100.0)
        out[c] = v
    return out


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, str | int | float | bool) or obj is None:
        return obj
    return str(obj)
