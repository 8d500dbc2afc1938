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
    scenarios,
)
from flightdata._threads import resolve_jobs, thread_limits, threads

from ..render.document import Document
from ..render.sections import build_document
from ..render.summary import headline_table
from .config import load_config
from .healthy import HealthyModel, identify
from .loading import before_onset, fold_groups, load_flights, single_log_classes
from .progress import Clock, Progress
from .results import Assessment, DatasetResult, DetectorRun
from .saving import SavedDetector, save_detectors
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


# ---------------------------------------------------------------------- detectors
def _geometry(spec: DetectorSpec, ds: DatasetSpec) -> tuple[float, float]:
    """The windows a detector decides: its own ``window_s``/``step_s`` when the
    configuration gives them (e.g. 2 s motor-balance windows beside 10 s windows, whose
    few independent windows per flight cannot estimate a covariance), else the
    dataset's."""
    length = float(spec.params.get("window_s", ds.windows.length_s))
    step = spec.params.get("step_s")
    if step is None:
        step = ds.windows.step_s if "window_s" not in spec.params else length
    return length, float(step)


def _timeline(det: Any, flight: Flight, geometry: tuple[float, float]) -> pd.DataFrame:
    det.reset()
    tl = monitor(det, flight, window_s=geometry[0], step_s=geometry[1])
    return pd.DataFrame(tl).copy()


@dataclass(frozen=True)
class _Task:
    """One fold of one detector run: what a worker process needs, and nothing more."""

    run: int
    fold: int
    n_folds: int
    plan: _Plan
    ds: DatasetSpec
    name: str
    params: Mapping[str, Any]
    model: Any
    train: tuple[Flight, ...]
    test: tuple[Flight, ...]


@dataclass(frozen=True)
class _FoldOut:
    """A fold's timelines, fit time and distinct warnings, or the reason it failed."""

    frames: tuple[pd.DataFrame, ...] = ()
    fit_s: float = 0.0
    seconds: float = 0.0
    warnings: frozenset[str] = frozenset()
    error: str | None = None


def _fit(
    plan: _Plan, ds: DatasetSpec, params: Mapping[str, Any], model: Any, train: Sequence[Flight]
) -> Any:
    """Build a detector and fit it on training flights (a fold's, or all of a dataset's
    for ``report.save_detectors``): healthy ones (and, with ``healthy_before_onset``, the
    faulty ones' parts before the onset) and faulty ones."""
    healthy = [f for f in train if f.label == HEALTHY]
    faulty = [f for f in train if f.label != HEALTHY]
    if ds.healthy_before_onset:
        healthy += before_onset(faulty)
    kw = dict(params)
    if plan.entry.needs_model and "model_flights" in plan.accepted and "model_flights" not in kw:
        kw["model_flights"] = healthy  # the flights the model was fitted on
    det = plan.entry.build(model, **kw)
    det.fit(healthy, faulty)
    return det


def _fold(task: _Task) -> _FoldOut:
    """Fit one fold's detector and monitor its test flights.

    A detector's failure is reported (``error``), not raised, so the other runs go on;
    an interruption is raised.
    """
    t_start = time.perf_counter()
    plan = task.plan
    frames = []
    try:
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            t0 = time.perf_counter()
            det = _fit(plan, task.ds, task.params, task.model, task.train)
            fit_s = time.perf_counter() - t0
            for f in task.test:
                tl = _timeline(det, f, _geometry(plan.spec, task.ds))
                tl.insert(0, "fold", task.fold)
                tl.insert(0, "flight", f.name)
                frames.append(tl)
        caught = frozenset(f"{w.category.__name__}: {w.message}" for w in record)
    except Exception as exc:  # a detector's failure is reported, not raised
        kind = "" if isinstance(exc, FDIError) else f"{type(exc).__name__}: "
        return _FoldOut(error=f"{kind}{exc}", seconds=time.perf_counter() - t_start)
    return _FoldOut(tuple(frames), fit_s, time.perf_counter() - t_start, caught)


def _fold_in_worker(task: _Task) -> _FoldOut:
    """:func:`_fold` in a worker process, under the same thread policy as the parent."""
    with thread_limits(torch=task.plan.entry.kind == "learned"):
        return _fold(task)


def _tasks(
    run: int,
    plan: _Plan,
    ds: DatasetSpec,
    flights: list[Flight],
    folds: Sequence[Fold],
    model: HealthyModel,
    name: str,
    params: Mapping[str, Any],
) -> list[_Task]:
    needs = plan.entry.needs_model
    return [
        _Task(
            run,
            k,
            len(folds),
            plan,
            ds,
            name,
            params,
            model.fold_models[k] if needs else None,
            tuple(flights[i] for i in train),
            tuple(flights[i] for i in test),
        )
        for k, (train, test) in enumerate(folds)
    ]


def _collect(base: Mapping[str, Any], outs: Sequence[_FoldOut], flights) -> DetectorRun:
    """One detector run from its folds' outputs (the first failed fold fails the run)."""
    for out in outs:
        if out.error is not None:
            return DetectorRun(status="failed", reason=out.error, **base)
    frames = [tl for out in outs for tl in out.frames]
    caught = sorted(set().union(*(out.warnings for out in outs)))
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
        fit_seconds=sum(out.fit_s for out in outs),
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


def _prepare(cfg: AssessConfig, ds: DatasetSpec, plans: list[_Plan], clock: Clock):
    """Load a dataset's flights, make its folds, identify its healthy model; list its
    detector runs (``(plan, label, extra)``, the axis-fusion variants included)."""
    notes: list[str] = []
    clock.tick(f"load: {ds.name}", 0, 1)
    with clock.stage(f"load: {ds.name}"):
        flights = load_flights(ds, cfg.seed)
        marks = [f.meta.get("split") for f in flights]
        split = resolve_split(ds.split, marks, f"datasets.{ds.name}")
        groups = fold_groups(ds, flights)
        check_training(
            f"datasets.{ds.name}",
            split,
            [f.label for f in flights],
            marks,
            groups=groups,
            healthy_before_onset=ds.healthy_before_onset,
        )
        folds = make_folds(split, marks, groups)
    clock.tick(f"load: {ds.name}", 1, 1)
    if split != ds.split:
        notes.append(f"split {ds.split!r} resolved to {split!r}")
    if split == "loo" and groups is not None and len(folds) < len(flights):
        notes.append(
            f"{len(flights)} flights from {len(folds)} logs: each fold holds out every "
            "flight of one log (group = 'log')"
        )
    for plan in plans:
        length, step = _geometry(plan.spec, ds)
        if (length, step) != (ds.windows.length_s, ds.windows.step_s):
            notes.append(
                f"{plan.spec.name} decides its own windows, {length:g} s every {step:g} s "
                f"(the dataset's: {ds.windows.length_s:g} s every {ds.windows.step_s:g} s); "
                "paired comparisons use the windows both decided (same flight and end)"
            )
    if ds.healthy_before_onset:
        notes.append(
            "the part of each faulty training flight before its fault onset trains as a "
            "healthy flight (healthy_before_onset; the onset is truth, never a detector input)"
        )
        single = single_log_classes(flights, groups) if split == "loo" else []
        if single:
            notes.append(
                f"class(es) {', '.join(single)} have one log each: when it is held out, no "
                "detector has a training example of its class; the statistical tests name "
                "the rotor from the mixer, the learned detectors cannot name it"
            )
    clock.tick(f"identify: {ds.name}", 0, 1)
    if any(p.entry.needs_model for p in plans):
        model = identify(ds, flights, folds, clock)
    else:
        model = HealthyModel("skipped", "no detector of this dataset uses a healthy model")
    clock.tick(f"identify: {ds.name}", 1, 1)
    runs: list[tuple[_Plan, str | None, Mapping[str, Any] | None]] = []
    for plan in plans:
        label = None
        base_axes = _axes_of(plan) if plan.spec.params.get("axes_study") else None
        if base_axes:
            label = f"{plan.spec.name}[{'+'.join(base_axes)}]"
        runs.append((plan, label, None))
        runs.extend((plan, label, extra) for label, extra in _axis_variants(plan))
    return flights, folds, model, runs, notes


def _outcomes(tasks: list[_Task], n_jobs: int, clock: Clock) -> list[_FoldOut]:
    """Every task's output, in task order: here, or over ``n_jobs`` worker processes
    (joblib's loky backend, each worker single-threaded; the tasks depend on nothing but
    their own arguments, so the numbers are the same)."""
    if n_jobs == 1 or len(tasks) <= 1:
        return _ticked(tasks, map(_fold, tasks), clock)
    from joblib import Parallel, delayed, parallel_config

    with parallel_config(backend="loky", inner_max_num_threads=threads()):
        run = Parallel(n_jobs=min(n_jobs, len(tasks)), return_as="generator")
        return _ticked(tasks, run(delayed(_fold_in_worker)(t) for t in tasks), clock)


def _ticked(tasks: list[_Task], stream, clock: Clock) -> list[_FoldOut]:
    outs = []
    for task in tasks:
        stage = f"detect: {task.name}"
        if task.fold == 0:
            clock.tick(stage, 0, task.n_folds)
        out = next(stream)
        clock.seconds[stage] = clock.seconds.get(stage, 0.0) + out.seconds
        clock.tick(stage, task.fold + 1, task.n_folds)
        outs.append(out)
    return outs


def _run_datasets(
    cfg: AssessConfig, plans, clock: Clock, n_jobs: int
) -> tuple[tuple[DatasetResult, ...], tuple[SavedDetector, ...]]:
    """Prepare every dataset, then run every fold of every detector, then collect; then,
    with ``report.save_detectors``, fit the saveable detectors on all flights."""
    prepared = [(ds, _prepare(cfg, ds, resolved, clock)) for ds, resolved in plans]
    runs: list[tuple[dict[str, Any], Sequence[Flight]]] = []
    tasks: list[_Task] = []
    for ds, (flights, folds, model, todo, _notes) in prepared:
        for plan, label, extra in todo:
            name = label or plan.spec.name
            params = {**plan.params, **dict(extra or {})}
            shown = {**plan.shown, **dict(extra or {})}
            base = dict(dataset=ds.name, name=name, type=plan.spec.type, params=shown)
            if plan.entry.needs_model and not model.ok:
                reason = f"needs the healthy model, which is unavailable: {model.reason}"
                base.update(status="unavailable", reason=reason)
                clock.tick(f"detect: {name}", 1, 1)
            else:
                tasks += _tasks(len(runs), plan, ds, flights, folds, model, name, params)
            runs.append((base, flights))
    outs: list[list[_FoldOut]] = [[] for _ in runs]
    for task, out in zip(tasks, _outcomes(tasks, n_jobs, clock)):
        outs[task.run].append(out)
    done = [
        DetectorRun(**base) if "status" in base else _collect(base, outs[r], flights)
        for r, (base, flights) in enumerate(runs)
    ]
    results, r = [], 0
    for ds, (flights, folds, model, todo, notes) in prepared:
        ds_runs = tuple(done[r : r + len(todo)])
        r += len(todo)
        results.append(
            DatasetResult(ds, tuple(flights), tuple(folds), model, ds_runs, tuple(notes))
        )
    saved = ()
    if cfg.save_detectors:
        clock.tick("save: detectors fitted on all flights", 0, 1)
        with clock.stage("save: detectors fitted on all flights"):
            saved = save_detectors(prepared, tuple(results), _fit)
        clock.tick("save: detectors fitted on all flights", 1, 1)
    return tuple(results), saved


def assess(
    config: str | Path | Mapping[str, Any] | AssessConfig,
    *,
    progress: Progress | None = None,
    n_jobs: int | None = None,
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
    n_jobs : int, optional
        Worker processes for the folds and detectors (-1: one per core); default the
        configuration's ``n_jobs`` (1: everything in this process). Each process runs
        its numerical kernels on ``$FDI_THREADS`` threads (default 1), so the workers
        never compete for the cores with BLAS threads; the numbers do not depend on it.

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
        sum(2 + sum(1 + len(_axis_variants(p)) for p in resolved) for _ds, resolved in plans)
        + 1
        + int(cfg.save_detectors)
    )
    learned = any(p.entry.kind == "learned" for _ds, resolved in plans for p in resolved)
    with thread_limits(torch=learned):
        jobs = resolve_jobs(cfg.n_jobs if n_jobs is None else n_jobs)
        results, saved = _run_datasets(cfg, plans, clock, jobs)
        return _assessment(cfg, results, clock, jobs, saved)


def _assessment(
    cfg: AssessConfig, results, clock: Clock, n_jobs: int = 1, saved: tuple = ()
) -> Assessment:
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
        document, tables = build_document(partial, n_jobs=n_jobs)  # figures over n_jobs
    clock.tick("report: figures and tables", 1, 1)
    return Assessment(
        cfg,
        results,
        metrics,
        tables,
        document,
        versions,
        clock.seconds,
        unavailable,
        clock,
        saved_detectors=saved,
    )
