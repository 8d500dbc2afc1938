"""The assessment runner: identify the healthy model, run every detector on the same flights,
and collect the tables, figures and report content that compare them.

``assess(config)`` validates the configuration first (:func:`reports._config.load_config`),
resolves every detector against the registry (a detector whose class is not importable in
this build is listed as *unavailable*, never silently dropped), and only then loads data,
fits and decides. It computes nothing itself: models come from :mod:`sysid`, decisions
from :mod:`detect`; here they are counted into tables (accuracy, false alarms, missed
faults, identification, detection delay, with Wilson intervals) and laid out by
:mod:`reports._content` into one :class:`~reports._document.Document`.
"""

from __future__ import annotations

import importlib
import inspect
import math
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from detect.metrics import timeline_metrics
from flightdata import HEALTHY, ConfigError, FDIError, Flight

from ._config import AssessConfig, DatasetSpec, DetectorSpec, load_config
from ._document import Document
from ._results import Assessment, DatasetResult, DetectorRun

__all__ = [
    "Assessment",
    "DatasetResult",
    "DetectorRun",
    "TqdmProgress",
    "assess",
    "one_torch_thread",
]

#: Parameters the runner fills from the configuration when a detector accepts them.
_FILLED = ("window_s", "step_s", "seed")

#: Names the first constructor parameter of a model-based detector may have.
_MODEL_PARAMS = ("healthy_model", "model")

#: Names of parameters consumed by the runner, never passed to a detector.
_RUNNER_PARAMS = ("axes_study",)

#: Progress callback: ``progress(stage, done, total)``.
Progress = Callable[[str, int, int], None]


# ---------------------------------------------------------------------- registry
@dataclass(frozen=True)
class _Resolved:
    spec: DetectorSpec
    cls: type | None
    reason: str
    needs_model: bool
    params: dict[str, Any]
    accepted: frozenset[str] = frozenset()


def _resolve(spec: DetectorSpec, ds: DatasetSpec, seed: int) -> _Resolved:
    """Find the detector class; check its parameters against the constructor signature."""
    entry = spec.entry
    try:
        detect = importlib.import_module("detect")
        cls = getattr(detect, entry.class_name)
    except (ImportError, AttributeError) as exc:
        return _Resolved(
            spec, None, f"detect.{entry.class_name} is not in this build ({exc})", False, {}
        )
    params = {k: v for k, v in spec.params.items() if k not in _RUNNER_PARAMS}
    try:
        sig = inspect.signature(cls.__init__)
    except (TypeError, ValueError):
        sig = None
    names = [] if sig is None else [p for p in sig.parameters if p != "self"]
    needs_model = bool(names) and names[0] in _MODEL_PARAMS
    accepted = set(names)
    for k, v in entry.fixed.items():
        if k not in accepted:
            return _Resolved(
                spec,
                None,
                f"{entry.class_name} has no parameter {k!r} in this build, so "
                f"{spec.type!r} ({entry.description}) cannot run",
                needs_model,
                {},
            )
        params[k] = v
    if sig is not None and not any(
        p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values()
    ):
        unknown = sorted(k for k in params if k not in accepted)
        if unknown:
            raise ConfigError(
                f"configuration key '{spec.key}.{unknown[0]}' is not a parameter of "
                f"{entry.class_name}; its parameters are "
                f"{sorted(accepted - set(_MODEL_PARAMS))}"
            )
    fill = {"window_s": ds.windows.length_s, "step_s": ds.windows.step_s, "seed": seed}
    for k in _FILLED:
        if k in accepted and k not in params:
            params[k] = fill[k]
    return _Resolved(spec, cls, "", needs_model, params, frozenset(accepted))


def _check_scenario(ds: DatasetSpec) -> str:
    """Return '' when the scenario function exists (checking options), else the reason."""
    try:
        scenarios = importlib.import_module("flightdata.sim.scenarios")
        fn = getattr(scenarios, ds.scenario)
    except (ImportError, AttributeError) as exc:
        return f"flightdata.sim.scenarios.{ds.scenario} is not in this build ({exc})"
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return ""
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values()):
        unknown = sorted(k for k in ds.options if k not in sig.parameters)
        if unknown:
            raise ConfigError(
                f"configuration key 'datasets.{ds.name}.options.{unknown[0]}' is not a "
                f"parameter of flightdata.sim.scenarios.{ds.scenario}; its parameters are "
                f"{sorted(k for k in sig.parameters if k != 'seed')}"
            )
    return ""


# ---------------------------------------------------------------------- stages
class _Clock:
    """Wall time per stage, and progress reporting (tqdm bars in the CLI)."""

    def __init__(self, progress: Progress | None) -> None:
        self.seconds: dict[str, float] = {}
        self.progress = progress

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0

    def tick(self, stage: str, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(stage, done, total)


def _load_flights(ds: DatasetSpec, seed: int) -> tuple[list[Flight], list[str]]:
    notes: list[str] = []
    if ds.source == "scenario":
        fn = getattr(importlib.import_module("flightdata.sim.scenarios"), ds.scenario)
        flights = list(fn(seed=seed, **dict(ds.options)))
    elif ds.source == "flights":
        flights = list(ds.flights)
    else:
        read_log = importlib.import_module("flightdata").read_log
        flights = []
        for spec in ds.logs:
            for path, shown in zip(spec.paths, spec.shown):
                f = read_log(path, label=spec.label)
                meta = dict(f.meta)
                meta["name"] = shown
                meta["source"] = shown
                if spec.split:
                    meta["split"] = spec.split
                flights.append(f.replace(meta=meta, label=spec.label))
    out = []
    for f in flights:
        if ds.y or ds.u:
            f = f.select(y=list(ds.y) if ds.y else None, u=list(ds.u) if ds.u else None)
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
    return out, notes


def _folds(ds: DatasetSpec, flights: Sequence[Flight]) -> tuple[list, str]:
    idx = list(range(len(flights)))
    split = ds.split
    if split in ("auto", "meta"):
        if all(f.meta.get("split") in ("train", "test") for f in flights):
            split = "meta"
        elif split == "meta":
            raise ConfigError(
                f"configuration key 'datasets.{ds.name}.split' = 'meta' needs "
                "meta['split'] on every flight, and some flights have none; use 'loo'"
            )
        else:
            split = "loo"
    if split in ("meta", "assigned"):
        train = tuple(i for i in idx if flights[i].meta.get("split") == "train")
        test = tuple(i for i in idx if flights[i].meta.get("split") == "test")
        return [(train, test)], split
    return [(tuple(j for j in idx if j != i), (i,)) for i in idx], "loo"


def _classes_check(ds: DatasetSpec, flights: Sequence[Flight], folds: list) -> None:
    for train, test in folds:
        have = {flights[i].label for i in train}
        for i in test:
            if flights[i].label not in have:
                raise ConfigError(
                    f"configuration key 'datasets.{ds.name}' class {flights[i].label!r} has "
                    f"no training flights when {flights[i].name!r} is tested; add flights of "
                    "this class or change the split"
                )
        if HEALTHY not in have:
            raise ConfigError(
                f"configuration key 'datasets.{ds.name}' has a fold without healthy "
                "training flights; the healthy model needs at least one"
            )


# ---------------------------------------------------------------------- healthy model
def _identify(ds: DatasetSpec, flights: list[Flight], folds: list, clock: _Clock) -> dict:
    """Order selection once, coefficients per fold; validation on an unused healthy flight.

    An identification error (data too short for the orders, rank deficiency) becomes
    ``status = "failed"`` with the reason, so the model-free detectors still run.
    """
    try:
        sysid = importlib.import_module("sysid")
        VARX = sysid.VARX
    except (ImportError, AttributeError) as exc:
        return {"status": "unavailable", "reason": f"sysid.VARX is not in this build ({exc})"}
    try:
        return _identify_with(sysid, VARX, ds, flights, folds, clock)
    except FDIError as exc:
        return {"status": "failed", "reason": f"identification failed: {exc}"}


def _identify_with(sysid: Any, VARX: Any, ds, flights, folds, clock) -> dict:
    spec = ds.model
    healthy = [i for i in range(len(flights)) if flights[i].label == HEALTHY]
    train0 = [i for i in folds[0][0] if flights[i].label == HEALTHY]
    if len(folds) > 1:  # leave-one-out: selection on all healthy flights but the last
        train0 = healthy[:-1] or healthy
    held = [i for i in healthy if i not in train0]
    out: dict[str, Any] = {"status": "ok", "order_table": None, "validation": None}
    na, nb, nk = spec.na[0], spec.nb[0], spec.nk[0]
    sel_flights = [flights[i] for i in train0]
    if spec.searches:
        if not hasattr(sysid, "select_order"):
            out["notes"] = [
                "sysid.select_order is not in this build; the first candidate orders were used"
            ]
        else:
            with clock.stage("identify: order selection"):
                sel = sysid.select_order(
                    sel_flights,
                    na=list(spec.na),
                    nb=list(spec.nb),
                    nk=list(spec.nk),
                    criterion=spec.criterion,
                    progress=False,
                )
            table = getattr(sel, "table", sel)
            out["order_selection"] = sel
            out["order_table"] = table
            if hasattr(sel, "order"):
                na, nb, nk = sel.order
            else:
                na, nb, nk = _best_orders(table, spec.criterion, (na, nb, nk))
    out["orders"] = {"na": int(na), "nb": int(nb), "nk": int(nk)}
    models = []
    with clock.stage("identify: fit"):
        for train, _test in folds:
            tr = [flights[i] for i in train if flights[i].label == HEALTHY]
            models.append(VARX(na, nb, nk).fit(tr, method=spec.method))
    ref = VARX(na, nb, nk).fit(sel_flights, method=spec.method)
    out["model"] = ref
    out["fold_models"] = models
    for attr, key in (
        ("rss_sss_", "rss_sss"),
        ("spp_", "spp"),
        ("bic_", "bic"),
        ("bic_det_", "bic_det"),
        ("aic_", "aic"),
        ("n_params_", "n_params"),
        ("n_obs_", "n_obs"),
    ):
        v = getattr(ref, attr, None)
        out[key] = None if v is None else float(v)
    try:
        out["summary"] = ref.summary()
    except Exception as exc:  # a summary failure must not hide the model
        out["summary"] = f"(summary not available: {exc})"
    out["validation_flight"] = flights[held[0]].name if held else None
    if held and hasattr(sysid, "validate"):
        with clock.stage("identify: validation"):
            try:
                out["validation"] = sysid.validate(
                    ref, flights[held[0]], max_lag=spec.max_lag, alpha=spec.alpha
                )
            except FDIError as exc:
                out["validation_error"] = str(exc)
    elif not held:
        out["validation_error"] = (
            "no healthy flight is left out of estimation, so the model is not validated "
            "on unseen data; add a healthy test flight"
        )
    return out


def _best_orders(table: pd.DataFrame, criterion: str, default: tuple[int, int, int]):
    if table is None or len(table) == 0:
        return default
    df = table.reset_index() if not {"na", "nb"} <= set(table.columns) else table
    col = (
        criterion
        if criterion in df.columns
        else next((c for c in ("bic", "BIC", "bic_det", "aic") if c in df.columns), None)
    )
    if col is None or not {"na", "nb"} <= set(df.columns):
        return default
    best = df.loc[df[col].astype(float).idxmin()]
    nk = int(best["nk"]) if "nk" in df.columns else default[2]
    return int(best["na"]), int(best["nb"]), nk


# ---------------------------------------------------------------------- detectors
def _timeline(det: Any, flight: Flight, ds: DatasetSpec) -> pd.DataFrame:
    try:
        monitor = importlib.import_module("detect").monitor
    except (ImportError, AttributeError):
        monitor = None
    det.reset()
    if monitor is not None:
        tl = monitor(det, flight, window_s=ds.windows.length_s, step_s=ds.windows.step_s)
        tl = pd.DataFrame(tl).copy()
    else:  # same rows as detect.monitor, from the vectorised decide_batch
        w = flight.window_array(ds.windows.length_s, ds.windows.step_s)
        t0 = time.perf_counter()
        decisions = det.decide_batch(w) if len(w) else []
        per = (time.perf_counter() - t0) / max(1, len(w))
        tl = pd.DataFrame(
            {
                "t_start": w.t_start,
                "t_end": w.t_end,
                "decision": [d.label for d in decisions],
                "statistic": [d.statistic for d in decisions],
                "threshold": [d.threshold for d in decisions],
                "p_value": [d.p_value for d in decisions],
                "truth": w.labels,
                "seconds": per,
            }
        )
    if "truth" not in tl.columns or tl["truth"].isna().all():
        truth = flight._window_truth(tl["t_end"].to_numpy())
        tl["truth"] = truth
    for col in ("statistic", "threshold", "p_value", "seconds"):
        if col not in tl.columns:
            tl[col] = math.nan
    return tl


def _fold(
    res: _Resolved,
    ds: DatasetSpec,
    flights: list[Flight],
    model: Mapping[str, Any],
    clock: _Clock,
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
    args = (model["fold_models"][k],) if res.needs_model else ()
    kw = dict(params)
    if res.needs_model and "model_flights" in res.accepted and "model_flights" not in kw:
        kw["model_flights"] = healthy  # the flights the fold's model was fitted on
    det = res.cls(*args, **kw)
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
    res: _Resolved,
    ds: DatasetSpec,
    flights: list[Flight],
    folds: list,
    model: Mapping[str, Any],
    clock: _Clock,
    label: str | None = None,
    extra: Mapping[str, Any] | None = None,
) -> DetectorRun:
    name = label or res.spec.name
    params = {**res.params, **dict(extra or {})}
    base = dict(dataset=ds.name, name=name, type=res.spec.type, params=params)
    if res.cls is None:
        return DetectorRun(status="unavailable", reason=res.reason, **base)
    if res.needs_model and model.get("status") != "ok":
        return DetectorRun(
            status="unavailable",
            reason=f"needs the healthy model, which is unavailable: {model.get('reason')}",
            **base,
        )
    frames, fit_s = [], 0.0
    caught: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            for k, (train, test) in enumerate(folds):
                fold = (k, len(folds), train, test)
                fit_s += _fold(res, ds, flights, model, clock, name, params, fold, frames)
        caught = sorted({f"{w.category.__name__}: {w.message}" for w in record})
    except Exception as exc:  # a detector's failure is reported, not raised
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


# ---------------------------------------------------------------------- runner
def _versions() -> dict[str, str]:
    import platform

    out = {"python": platform.python_version()}
    for mod in (
        "numpy",
        "scipy",
        "pandas",
        "statsmodels",
        "sklearn",
        "pywt",
        "torch",
        "matplotlib",
        "reportlab",
        "jinja2",
    ):
        try:
            out[mod] = str(importlib.import_module(mod).__version__)
        except (ImportError, AttributeError):
            out[mod] = "not installed"
    try:
        from importlib.metadata import version

        out["multirotor-fdi"] = version("multirotor-fdi")
    except Exception:
        out["multirotor-fdi"] = "unknown"
    return out


def _axes_of(res: _Resolved) -> tuple[str, ...] | None:
    """The axes the detector runs on as configured (its default when not given)."""
    if res.cls is None or "axes" not in res.accepted:
        return None
    if "axes" in res.params:
        return tuple(res.params["axes"])
    default = inspect.signature(res.cls.__init__).parameters["axes"].default
    return None if default is inspect.Parameter.empty else tuple(default)


def _axis_variants(res: _Resolved) -> list[tuple[str, dict[str, Any]]]:
    """The wavelet-LSTM axis-fusion study: the x, x+y, x+y+z runs other than the base run."""
    if not res.spec.params.get("axes_study") or res.cls is None:
        return []
    if "axes" not in res.accepted:
        return [("axes", {"_missing": True})]
    base = _axes_of(res)
    return [
        (f"{res.spec.name}[{'+'.join(ax)}]", {"axes": ax})
        for ax in (("x",), ("x", "y"), ("x", "y", "z"))
        if ax != base
    ]


def assess(
    config: str | Path | Mapping[str, Any] | AssessConfig,
    *,
    progress: Progress | None = None,
) -> Assessment:
    """Run an assessment: healthy model, every detector on the same flights, one report.

    Parameters
    ----------
    config : str, Path, mapping or AssessConfig
        A TOML file or dict (see :func:`reports._config.load_config`). It is validated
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
    clock = _Clock(progress)
    # resolve everything before heavy work
    plans = []
    for ds in cfg.datasets:
        reason = _check_scenario(ds) if ds.source == "scenario" else ""
        if ds.source == "logs" and not reason:
            try:
                importlib.import_module("flightdata").read_log  # noqa: B018
            except AttributeError as exc:
                reason = f"flightdata.read_log is not in this build ({exc})"
        resolved = [_resolve(s, ds, cfg.seed) for s in ds.detectors]
        plans.append((ds, reason, resolved))
    results = []
    for ds, reason, resolved in plans:
        results.append(_run_dataset(cfg, ds, reason, resolved, clock))
    from ._content import build_document, headline_table

    with clock.stage("report: figures and tables"):
        metrics = headline_table(results, reproducible=True)
        versions = _versions()
        unavailable = tuple(
            (f"{ds.name}/{r.name}", r.reason)
            for ds in results
            for r in ds.runs
            if r.status != "ok"
        ) + tuple((ds.name, ds.reason) for ds in results if ds.status != "ok")
        partial = Assessment(
            cfg,
            tuple(results),
            metrics,
            {},
            Document(cfg.title, ""),
            versions,
            clock.seconds,
            unavailable,
        )
        document, tables = build_document(partial)
    return Assessment(
        cfg, tuple(results), metrics, tables, document, versions, dict(clock.seconds), unavailable
    )


def _run_dataset(cfg: AssessConfig, ds: DatasetSpec, reason: str, resolved: list, clock):
    if reason:
        runs = tuple(
            DetectorRun(
                ds.name, r.spec.name, r.spec.type, "unavailable", f"dataset unavailable: {reason}"
            )
            for r in resolved
        )
        return DatasetResult(ds, "unavailable", reason, runs=runs)
    clock.tick(f"load: {ds.name}", 0, 1)
    with clock.stage(f"load: {ds.name}"):
        flights, notes = _load_flights(ds, cfg.seed)
        folds, split = _folds(ds, flights)
        _classes_check(ds, flights, folds)
    clock.tick(f"load: {ds.name}", 1, 1)
    if split != ds.split:
        notes.append(f"split {ds.split!r} resolved to {split!r}")
    clock.tick(f"identify: {ds.name}", 0, 1)
    if any(r.needs_model for r in resolved):
        model = _identify(ds, flights, folds, clock)
    else:
        model = {
            "status": "skipped",
            "reason": "no detector of this dataset uses a healthy model",
        }
    notes.extend(model.pop("notes", []) if isinstance(model, dict) else [])
    clock.tick(f"identify: {ds.name}", 1, 1)
    runs = []
    for res in resolved:
        label = None
        base_axes = _axes_of(res) if res.spec.params.get("axes_study") else None
        if base_axes:
            label = f"{res.spec.name}[{'+'.join(base_axes)}]"
        runs.append(_run_detector(res, ds, flights, folds, model, clock, label))
        for label, extra in _axis_variants(res):
            if extra.get("_missing"):
                notes.append(
                    f"{res.spec.name}: axis-fusion study skipped, the detector has no "
                    "'axes' parameter in this build"
                )
                continue
            runs.append(_run_detector(res, ds, flights, folds, model, clock, label, extra))
    return DatasetResult(
        ds, "ok", "", tuple(flights), tuple(folds), model, tuple(runs), tuple(notes)
    )


class TqdmProgress:
    """A ``progress`` callback for :func:`assess` that draws one tqdm bar for the run.

    Every stage (loading, identification, each detector's folds) adds its steps to the
    bar's total when it starts; the bar's label names the stage running now, and tqdm
    shows elapsed and remaining time.

    Parameters
    ----------
    disable : bool, default=False
        Draw nothing (for ``--quiet``).
    file : text stream, optional
        Where the bar goes; default ``sys.stderr``.
    """

    def __init__(self, *, disable: bool = False, file: Any = None) -> None:
        self.disable = disable
        self.file = file
        self._bar: Any = None
        self._done: dict[str, int] = {}

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self.disable:
            return
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(
                total=0,
                file=self.file,
                dynamic_ncols=True,
                bar_format="{desc} | {n_fmt}/{total_fmt} steps done [{elapsed}]",
            )
        bar = self._bar
        if stage not in self._done:
            self._done[stage] = 0
            bar.total += total
        bar.set_description_str(stage, refresh=False)
        bar.update(max(0, done - self._done[stage]))
        self._done[stage] = max(done, self._done[stage])

    def close(self) -> None:
        """Close the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def one_torch_thread() -> None:
    """One torch thread: the learned detectors' numbers then do not depend on the core
    count (float reductions are ordered), so the same seed gives the same report on any
    machine; the networks are small, so little speed is lost."""
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(1)
