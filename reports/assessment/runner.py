"""The assessment runner: identify the healthy model, run every detector on the same flights,
and collect the tables, figures and report content that compare them.

``assess(config)`` validates the configuration first (:func:`~reports.load_config`),
resolves every detector against :mod:`detect.registry` (checking its parameters), and only
then loads data, fits and decides. It computes nothing itself: models come from
:mod:`sysid` (through :mod:`.healthy`), decisions from :mod:`detect`; here they are
counted into tables (accuracy, false alarms, missed faults, identification, detection
delay, with Wilson intervals) and laid out by :mod:`reports.render` into one
:class:`~reports.render.document.Document`.
"""

from __future__ import annotations

import inspect
import math
import platform
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from detect import monitor
from detect.metrics import timeline_metrics
from detect.registry import DetectorType
from flightdata import (
    HEALTHY,
    ConfigError,
    FDIError,
    Flight,
    FlightDataError,
    read_log,
    scenarios,
)

from ..render.document import Document
from ..render.sections import build_document
from ..render.summary import headline_table
from .config import load_config
from .healthy import HealthyModel, identify
from .progress import Clock, Progress
from .results import Assessment, DatasetResult, DetectorRun
from .specs import AssessConfig, DatasetSpec, DetectorSpec
from .splits import Fold, check_training, make_folds, resolve_split

__all__ = ["assess"]

#: Parameters the runner fills from the configuration when a detector accepts them.
_FILLED = ("window_s", "step_s", "seed")

#: Names of parameters consumed by the runner, never passed to a detector.
_RUNNER_PARAMS = ("axes_study",)

#: The wavelet-LSTM axis-fusion study of the paper: x, x+y, x+y+z.
_AXES_STUDY = (("x",), ("x", "y"), ("x", "y", "z"))

#: Library versions shown in the report.
_VERSIONED = (
    "numpy", "scipy", "pandas", "statsmodels", "scikit-learn", "PyWavelets", "torch",
    "matplotlib", "reportlab", "Jinja2", "multirotor-fdi",
)  # fmt: skip
#: The names the report gives them (import names, as before).
_SHOWN = {"scikit-learn": "sklearn", "PyWavelets": "pywt", "Jinja2": "jinja2"}


# ---------------------------------------------------------------------- plan
@dataclass(frozen=True)
class _Plan:
    """One detector of one dataset, resolved against the registry.

    ``params`` go to ``entry.build(model, **params)``; ``shown`` adds the entry's fixed
    parameters, as the report lists them.
    """

    spec: DetectorSpec
    entry: DetectorType
    params: dict[str, Any]
    accepted: frozenset[str]

    @property
    def shown(self) -> dict[str, Any]:
        return {**self.params, **self.entry.fixed}


def _parameters(entry: DetectorType) -> dict[str, inspect.Parameter]:
    """Constructor parameters a configuration may set (the model parameter excluded)."""
    params = dict(inspect.signature(entry.cls.__init__).parameters)
    names = [p for p in params if p != "self"]
    if entry.needs_model:  # the healthy model is passed first, positionally
        names = names[1:]
    return {n: params[n] for n in names}


def _resolve(spec: DetectorSpec, ds: DatasetSpec, seed: int) -> _Plan:
    """Check the configured parameters against the constructor; fill window and seed."""
    entry = spec.entry
    params = {k: v for k, v in spec.params.items() if k not in _RUNNER_PARAMS}
    accepted = _parameters(entry)
    fixed = sorted(set(params) & set(entry.fixed))
    if fixed:
        raise ConfigError(
            f"configuration key '{spec.key}.{fixed[0]}' is fixed to "
            f"{entry.fixed[fixed[0]]!r} by detector type {spec.type!r}; remove it"
        )
    unknown = sorted(k for k in params if k not in accepted)
    if unknown:
        raise ConfigError(
            f"configuration key '{spec.key}.{unknown[0]}' is not a parameter of "
            f"{entry.class_name}; its parameters are {sorted(accepted)}"
        )
    fill = {"window_s": ds.windows.length_s, "step_s": ds.windows.step_s, "seed": seed}
    for k in _FILLED:
        if k in accepted and k not in params:
            params[k] = fill[k]
    return _Plan(spec, entry, params, frozenset(accepted))


def _check_options(ds: DatasetSpec) -> None:
    """The scenario options are parameters of the scenario function."""
    sig = inspect.signature(scenarios.get(ds.scenario).function)
    unknown = sorted(k for k in ds.options if k not in sig.parameters)
    if unknown:
        raise ConfigError(
            f"configuration key 'datasets.{ds.name}.options.{unknown[0]}' is not a "
            f"parameter of flightdata.sim.scenarios.{ds.scenario}; its parameters are "
            f"{sorted(k for k in sig.parameters if k != 'seed')}"
        )


# ---------------------------------------------------------------------- data
def _load_flights(ds: DatasetSpec, seed: int) -> list[Flight]:
    if ds.source == "scenario":
        flights = list(scenarios.get(ds.scenario)(seed=seed, **dict(ds.options)))
    elif ds.source == "flights":
        flights = list(ds.flights)
    else:
        flights = []
        for spec in ds.logs:
            for path, shown, label in zip(spec.paths, spec.shown, spec.file_labels):
                f = read_log(path, label=label)
                meta = dict(f.meta)
                meta["name"] = shown
                meta["source"] = shown
                if spec.split:
                    meta["split"] = spec.split
                if spec.session is not None:
                    meta["session"] = spec.session
                flights.append(f.replace(meta=meta, label=label))
    out = []
    for f in flights:
        if ds.onset is not None and f.label not in (None, HEALTHY):
            try:  # truth only; the label stays
                f = f.with_onset(ds.onset, label=None)
            except FlightDataError as exc:
                raise ConfigError(f"configuration key 'datasets.{ds.name}.onset': {exc}") from None
        if ds.y or ds.u:
            f = f.select(y=list(ds.y) if ds.y else None, u=list(ds.u) if ds.u else None)
        if ds.normalise_inputs:
            f = f.normalised()
        if ds.resample_hz:
            f = f.resample(ds.resample_hz)
        elif not f.is_uniform:
            raise ConfigError(
                f"flight {f.name!r} of dataset {ds.name!r} is not uniformly sampled; set "
                f"'datasets.{ds.name}.resample_hz' (e.g. 10.0)"
            )
        if ds.source == "logs" and ds.airborne:
            f = f.airborne()
        out.append(f)
    return out


# ---------------------------------------------------------------------- detectors
def _timeline(det: Any, flight: Flight, ds: DatasetSpec) -> pd.DataFrame:
    det.reset()
    tl = monitor(det, flight, window_s=ds.windows.length_s, step_s=ds.windows.step_s)
    return pd.DataFrame(tl).copy()


def _fold(
    plan: _Plan,
    ds: DatasetSpec,
    flights: list[Flight],
    model: HealthyModel,
    clock: Clock,
    name: str,
    params: Mapping[str, Any],
    fold: tuple[int, int, Sequence[int], Sequence[int]],
    frames: list[pd.DataFrame],
) -> float:
    """Fit one fold's detector and monitor its test flights (timelines appended to
    ``frames``); returns the fit wall time in seconds."""
    k, n_folds, train, test = fold
    healthy = [flights[i] for i in train if flights[i].label == HEALTHY]
    faulty = [flights[i] for i in train if flights[i].label != HEALTHY]
    kw = dict(params)
    needs = plan.entry.needs_model
    if needs and "model_flights" in plan.accepted and "model_flights" not in kw:
        kw["model_flights"] = healthy  # the flights the fold's model was fitted on
    fold_model = model.fold_models[k] if needs else None
    det = plan.entry.build(fold_model, **kw)
    clock.tick(f"detect: {name}", k, n_folds)
    with clock.stage(f"detect: {name}"):
        t0 = time.perf_counter()
        det.fit(healthy, faulty)
        fit_s = time.perf_counter() - t0
        for i in test:
            tl = _timeline(det, flights[i], ds)
            tl.insert(0, "fold", k)
            tl.insert(0, "flight", flights[i].name)
            frames.append(tl)
    clock.tick(f"detect: {name}", k + 1, n_folds)
    return fit_s


def _run_detector(
    plan: _Plan,
    ds: DatasetSpec,
    flights: list[Flight],
    folds: Sequence[Fold],
    model: HealthyModel,
    clock: Clock,
    label: str | None = None,
    extra: Mapping[str, Any] | None = None,
) -> DetectorRun:
    name = label or plan.spec.name
    params = {**plan.params, **dict(extra or {})}
    shown = {**plan.shown, **dict(extra or {})}
    base = dict(dataset=ds.name, name=name, type=plan.spec.type, params=shown)
    if plan.entry.needs_model and not model.ok:
        clock.tick(f"detect: {name}", 1, 1)
        return DetectorRun(
            status="unavailable",
            reason=f"needs the healthy model, which is unavailable: {model.reason}",
            **base,
        )
    frames: list[pd.DataFrame] = []
    fit_s = 0.0
    try:
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            for k, (train, test) in enumerate(folds):
                fold = (k, len(folds), train, test)
                fit_s += _fold(plan, ds, flights, model, clock, name, params, fold, frames)
        caught = sorted({f"{w.category.__name__}: {w.message}" for w in record})
    except Exception as exc:  # a detector's failure is reported, not raised
        clock.tick(f"detect: {name}", 1, 1)
        kind = "" if isinstance(exc, FDIError) else f"{type(exc).__name__}: "
        return DetectorRun(status="failed", reason=f"{kind}{exc}", **base)
    timeline = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    metrics, confusion = timeline_metrics(timeline, flights)
    spw = float(timeline["seconds"].mean()) if len(timeline) else math.nan
    return DetectorRun(
        status="ok",
        timeline=timeline,
        metrics=metrics,
        confusion=confusion,
        seconds_per_window=spw,
        warnings=tuple(caught),
        fit_seconds=fit_s,
        **base,
    )


def _axes_of(plan: _Plan) -> tuple[str, ...] | None:
    """The axes the detector runs on as configured (its default when not given)."""
    if "axes" not in plan.accepted:
        return None
    if "axes" in plan.params:
        return tuple(plan.params["axes"])
    default = _parameters(plan.entry)["axes"].default
    return None if default is inspect.Parameter.empty else tuple(default)


def _axis_variants(plan: _Plan) -> list[tuple[str, dict[str, Any]]]:
    """The wavelet-LSTM axis-fusion study: the x, x+y, x+y+z runs other than the base run."""
    if not plan.spec.params.get("axes_study"):
        return []
    if "axes" not in plan.accepted:
        raise ConfigError(
            f"configuration key '{plan.spec.key}.axes_study' needs a detector with an "
            f"'axes' parameter; {plan.entry.class_name} has none"
        )
    base = _axes_of(plan)
    return [
        (f"{plan.spec.name}[{'+'.join(ax)}]", {"axes": ax}) for ax in _AXES_STUDY if ax != base
    ]


# ---------------------------------------------------------------------- runner
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in _VERSIONED:
        try:
            out[_SHOWN.get(dist, dist)] = version(dist)
        except PackageNotFoundError:
            out[_SHOWN.get(dist, dist)] = "not installed"
    return out


def _run_dataset(cfg: AssessConfig, ds: DatasetSpec, plans: list[_Plan], clock: Clock):
    notes: list[str] = []
    clock.tick(f"load: {ds.name}", 0, 1)
    with clock.stage(f"load: {ds.name}"):
        flights = _load_flights(ds, cfg.seed)
        marks = [f.meta.get("split") for f in flights]
        split = resolve_split(ds.split, marks, f"datasets.{ds.name}")
        check_training(f"datasets.{ds.name}", split, [f.label for f in flights], marks)
        folds = make_folds(split, marks)
    clock.tick(f"load: {ds.name}", 1, 1)
    if split != ds.split:
        notes.append(f"split {ds.split!r} resolved to {split!r}")
    clock.tick(f"identify: {ds.name}", 0, 1)
    if any(p.entry.needs_model for p in plans):
        model = identify(ds, flights, folds, clock)
    else:
        model = HealthyModel("skipped", "no detector of this dataset uses a healthy model")
    clock.tick(f"identify: {ds.name}", 1, 1)
    runs = []
    for plan in plans:
        label = None
        base_axes = _axes_of(plan) if plan.spec.params.get("axes_study") else None
        if base_axes:
            label = f"{plan.spec.name}[{'+'.join(base_axes)}]"
        runs.append(_run_detector(plan, ds, flights, folds, model, clock, label))
        for label, extra in _axis_variants(plan):
            runs.append(_run_detector(plan, ds, flights, folds, model, clock, label, extra))
    return DatasetResult(ds, tuple(flights), tuple(folds), model, tuple(runs), tuple(notes))


def assess(
    config: str | Path | Mapping[str, Any] | AssessConfig,
    *,
    progress: Progress | None = None,
) -> Assessment:
    """Run an assessment: healthy model, every detector on the same flights, one report.

    Parameters
    ----------
    config : str, Path, mapping or AssessConfig
        A TOML file or dict (see :func:`reports.load_config`). It is validated
        completely, and every detector is resolved, before any data is loaded.
    progress : callable, optional
        ``progress(stage, done, total)``, called as stages advance (the CLI draws
        tqdm bars with it).

    Returns
    -------
    Assessment
        Tables, the report content and its renderers (``to_html``, ``to_pdf``,
        ``to_json``).

    Raises
    ------
    ConfigError
        For an invalid configuration (unknown key or detector, detector parameter that
        the detector does not have, missing file, empty glob, class without training
        flights), before heavy work.
    FlightDataError
        When a log cannot be read.

    Notes
    -----
    Choice: with leave-one-flight-out the model orders are selected once, on every
    healthy flight but the last (which validates the model); coefficients and
    detectors are then refitted in each fold without the held-out flight.
    """
    cfg = load_config(config)
    clock = Clock(progress)
    # resolve everything before heavy work
    plans = []
    for ds in cfg.datasets:
        if ds.source == "scenario":
            _check_options(ds)
        resolved = [_resolve(s, ds, cfg.seed) for s in ds.detectors]
        for plan in resolved:
            _axis_variants(plan)  # an axes_study without an 'axes' parameter fails here
        plans.append((ds, resolved))
    # stages announced up front: load + identify per dataset, one per detector run
    # (axis-study variants included), one for the report's figures and tables
    clock.plan(
        sum(2 + sum(1 + len(_axis_variants(p)) for p in resolved) for _ds, resolved in plans) + 1
    )
    results = tuple(_run_dataset(cfg, ds, resolved, clock) for ds, resolved in plans)
    clock.tick("report: figures and tables", 0, 1)
    with clock.stage("report: figures and tables"):
        metrics = headline_table(results, reproducible=True)
        versions = _versions()
        unavailable = tuple(
            (f"{ds.name}/{r.name}", r.reason) for ds in results for r in ds.runs if not r.ok
        )
        empty = Document(cfg.title, "")
        partial = Assessment(
            cfg, results, metrics, {}, empty, versions, clock.seconds, unavailable, clock
        )
        document, tables = build_document(partial)
    clock.tick("report: figures and tables", 1, 1)
    return Assessment(
        cfg, results, metrics, tables, document, versions, clock.seconds, unavailable, clock
    )
