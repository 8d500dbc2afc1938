"""``report.save_detectors``: hand over the detectors an assessment evaluated.

After the leave-one-out evaluation, each saveable detector of a dataset is fitted once on
*all* its flights, by the same function as a fold fit, with the dataset's healthy model of
the chosen orders fitted on all its healthy flights, and saved as
``detectors/<dataset>-<detector>.json`` (with its ``.npz`` and parts) inside the report
set the assessment writes atomically. ``fdi monitor DET.json LOG...`` reads such a file.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flightdata import HEALTHY, FDIError

__all__ = ["SavedDetector", "saveable", "save_detectors"]

#: The folder of the report set the detector files go in.
FOLDER = "detectors"


@dataclass(frozen=True)
class SavedDetector:
    """One detector handed over (or not) by ``report.save_detectors``.

    Attributes
    ----------
    dataset, detector : str
        Dataset and detector names of the configuration.
    file : str or None
        ``detectors/<dataset>-<detector>.json`` relative to the report folder; None when
        it was not saved.
    reason : str
        Why it was not saved (empty when it was).
    files : mapping of str to bytes
        The set's files (``detectors/...``: the JSON, its ``.npz`` and parts).
    """

    dataset: str
    detector: str
    file: str | None
    reason: str = ""
    files: Mapping[str, bytes] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: dataset, detector, file (or None) and reason."""
        return {
            "dataset": self.dataset,
            "detector": self.detector,
            "file": self.file,
            "reason": self.reason,
        }


def saveable(cls: type) -> bool:
    """Whether a detector class has a model-file layout (:func:`detect.load_detector`)."""
    from detect._persist import _LEARNED, SAVABLE
    from detect._tsnn import TSNNDetector

    return cls in SAVABLE or cls in _LEARNED.values() or issubclass(cls, TSNNDetector)


def _stem(dataset: str, detector: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{dataset}-{detector}")


def _to_bytes(det: Any, stem: str) -> dict[str, bytes]:
    """The files ``det.save`` writes, read back (``detectors/<name>``)."""
    with tempfile.TemporaryDirectory() as tmp:
        det.save(Path(tmp) / f"{stem}.json")
        return {f"{FOLDER}/{p.name}": p.read_bytes() for p in sorted(Path(tmp).iterdir())}


def save_detectors(
    prepared: list[tuple[Any, tuple[Any, ...]]],
    results: tuple[Any, ...],
    fit: Callable[..., Any],
) -> tuple[SavedDetector, ...]:
    """Fit every saveable detector of every dataset on all its flights and serialise it.

    Parameters
    ----------
    prepared : list of (DatasetSpec, prepared)
        The runner's prepared datasets: ``prepared[1]`` is ``(flights, folds, model, todo,
        notes)``, ``todo`` the ``(plan, label, extra)`` detector runs.
    results : tuple of DatasetResult
        The evaluated runs, in the same order.
    fit : callable
        ``fit(plan, ds, params, model, train) -> fitted detector``: the fold fit.

    Returns
    -------
    tuple of SavedDetector
        One per base detector run (axis-study variants are not saved), in configuration
        order; unsaveable detectors, failed runs and failed fits carry the reason.

    Notes
    -----
    Choice: the healthy model keeps the orders the assessment selected and is refitted on
    every healthy flight (the folds' models each leave one out); a detector that failed
    in the evaluation is not fitted again.
    """
    from sysid import VARX

    out = []
    for (ds, (flights, _folds, hm, todo, _notes)), res in zip(prepared, results):
        full_model = None
        runs = {r.name: r for r in res.runs}
        for plan, label, extra in todo:
            if extra is not None:
                continue
            name = label or plan.spec.name
            stem = _stem(ds.name, name)
            base = dict(dataset=ds.name, detector=name)
            run = runs.get(name)
            reason = ""
            if not saveable(plan.entry.cls):
                reason = (
                    f"{plan.entry.class_name} cannot be saved (its fitted state, a "
                    "scikit-learn pipeline, has no model-file layout; only pickle could store it)"
                )
            elif run is not None and not run.ok:
                reason = f"not fitted: its assessment run did not finish ({run.reason})"
            if reason:
                out.append(SavedDetector(**base, file=None, reason=reason))
                continue
            try:
                model = None
                if plan.entry.needs_model:
                    if full_model is None:
                        healthy = [f for f in flights if f.label == HEALTHY]
                        full_model = VARX(*hm.order).fit(healthy, method=ds.model.method)
                    model = full_model
                det = fit(plan, ds, plan.params, model, tuple(flights))
                files = _to_bytes(det, stem)
            except FDIError as exc:
                out.append(SavedDetector(**base, file=None, reason=f"fit on all flights: {exc}"))
                continue
            out.append(SavedDetector(**base, file=f"{FOLDER}/{stem}.json", files=files))
    return tuple(out)
