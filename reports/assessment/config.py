"""Assessment configuration: load a TOML file or a dict and validate it before any heavy work.

A configuration names one or more *datasets*; each has a data source (a built-in simulated
scenario, the user's logs by glob with a label per glob, or ready :class:`~flightdata.Flight`
objects when called from Python), a train/test split, the window geometry, the healthy-model
identification settings and the detectors to run. Everything that can be checked without
reading a log or simulating a flight is checked here, and the first problem raises one
:class:`~flightdata.ConfigError` naming the key::

    seed = 0
    title = "Hover: healthy vs cut propeller"

    [datasets.hover]
    source = "logs"
    split = "loo"                       # leave-one-flight-out
    resample_hz = 10.0
    logs = [
      { glob = "../shared/data/ardupilot-quad-props/hover/good_*.bin", label = "healthy" },
      { glob = "../shared/data/ardupilot-quad-props/hover/cut*.bin", label = "cut" },
    ]
    windows = { length_s = 10.0, step_s = 1.0 }
    model = { na = [1, 2, 3, 4], nb = [1, 2, 3], nk = 0 }

    [datasets.hover.detectors]
    chi2 = { alpha = 0.01 }
    tsnn = { hidden = 2, max_lag = 5 }

    [datasets.sitl]                     # motors failed in flight, onset from the log
    source = "logs"
    split = "assigned"
    labels = "filename"                 # entries without a label: m3.bin -> rotor3
    onset = "parm:SERVO*_FUNCTION"      # or seconds; truth only, detectors never see it
    normalise_inputs = true             # inputs on 0..1 (Flight.normalised)
    logs = [{ glob = "sitl/m*.bin", split = "test" }, { glob = "good*.bin", label = "healthy" }]

Relative globs are resolved against the configuration file's folder (the current folder for
a dict), and shown relative to it in reports, so reports never contain absolute paths.
A glob may start with an environment variable, ``${NAME}`` or ``${NAME:-default}`` (the
default, relative to the configuration's folder, when ``NAME`` is unset or empty): the
shipped examples use ``${FDI_SHARED_DATA:-../../../shared/data}`` so they run from any
clone once ``FDI_SHARED_DATA`` names the data folder.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the tomli backport (a declared dependency)
    import tomli as tomllib

from detect import registry
from flightdata import ConfigError, Flight
from flightdata._onset import _KINDS as ONSET_KINDS
from flightdata._threads import resolve_jobs
from flightdata.sim import scenarios

from ._checks import _check_keys, _choice, _fmt, _int, _positive, _table
from .logspecs import LABEL_RULES, expand_vars, log_specs
from .specs import AssessConfig, DatasetSpec, DetectorSpec, LogSpec, ModelSpec, WindowSpec
from .splits import SPLITS, check_training, resolve_split

__all__ = ["expand_vars", "load_config"]


_CRITERIA = ("aic", "bic", "bic_det")
_SOURCES = ("flights", "logs", "scenario")
_TOP_KEYS = ("datasets", "detectors", "model", "n_jobs", "report", "seed", "title", "windows")
_REPORT_KEYS = ("figures", "max_timelines", "min_healthy_flights", "save_detectors")
_DATASET_KEYS = (
    "airborne",
    "detectors",
    "flights",
    "group",
    "healthy_before_onset",
    "labels",
    "logs",
    "model",
    "normalise_inputs",
    "onset",
    "options",
    "resample_hz",
    "scenario",
    "source",
    "split",
    "u",
    "windows",
    "y",
)
_GROUPS = ("flight", "log")
_WINDOW_KEYS = ("length_s", "step_s")
_MODEL_KEYS = ("alpha", "criterion", "max_lag", "method", "na", "nb", "nk")


def _orders(value: Any, key: str, minimum: int) -> tuple[int, ...]:
    if isinstance(value, list | tuple | range):
        if not value:
            raise ConfigError(f"configuration key {key!r} is an empty list; give at least one")
        vals = tuple(_int(v, f"{key}[{i}]", minimum=minimum) for i, v in enumerate(value))
        return tuple(sorted(set(vals)))
    return (_int(value, key, minimum=minimum),)


def _names(value: Any, key: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    if isinstance(value, str) or not isinstance(value, Sequence) or not value:
        raise ConfigError(
            f"configuration key {key!r} must be a non-empty list of channel names, got {value!r}"
        )
    return tuple(str(v) for v in value)


# ---------------------------------------------------------------------- sections
def _windows(raw: Mapping[str, Any], key: str, default: Mapping[str, Any]) -> WindowSpec:
    raw = {**default, **_table(raw, key)}
    _check_keys(raw, _WINDOW_KEYS, key)
    if "length_s" not in raw:
        raise ConfigError(f"configuration key '{key}.length_s' is missing; give the window s")
    length = _positive(raw["length_s"], f"{key}.length_s")
    step = _positive(raw.get("step_s", length), f"{key}.step_s")
    return WindowSpec(length, step)


def _model(raw: Mapping[str, Any], key: str) -> ModelSpec:
    _check_keys(raw, _MODEL_KEYS, key)
    alpha = raw.get("alpha", 0.05)
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not 0 < alpha < 1:
        raise ConfigError(f"configuration key '{key}.alpha' must lie in (0, 1), got {alpha!r}")
    return ModelSpec(
        na=_orders(raw.get("na", [1, 2, 3, 4]), f"{key}.na", 1),
        nb=_orders(raw.get("nb", [1, 2, 3]), f"{key}.nb", 0),
        nk=_orders(raw.get("nk", 0), f"{key}.nk", 0),
        criterion=_choice(raw.get("criterion", "bic"), _CRITERIA, f"{key}.criterion"),
        max_lag=_int(raw.get("max_lag", 20), f"{key}.max_lag", minimum=1),
        alpha=float(alpha),
        method=_choice(raw.get("method", "ols"), ("ols", "wls"), f"{key}.method"),
    )


def _detectors(raw: Mapping[str, Any], key: str) -> tuple[DetectorSpec, ...]:
    if isinstance(raw, list | tuple):
        raw = {str(name): {} for name in raw}
    raw = _table(raw, key)
    specs = []
    for name, params in raw.items():
        dkey = f"{key}.{name}"
        params = dict(_table(params, dkey))
        dtype = params.pop("type", name)
        if dtype not in registry.DETECTORS:
            raise ConfigError(
                f"configuration key {dkey!r} names an unknown detector {dtype!r}; the "
                f"detectors are {_fmt(registry.DETECTORS)} (set type = ... to run one under "
                "another name)"
            )
        specs.append(DetectorSpec(str(name), str(dtype), params, dkey))
    base = registry.BASELINE
    if not any(s.type == base for s in specs):
        specs.insert(0, DetectorSpec(base, base, {}, f"{key}.{base}"))
    return tuple(specs)


def _onset(value: Any, key: str) -> float | str | None:
    """``onset``: seconds, or ``KIND:PATTERN`` with a kind :func:`find_onset` knows."""
    if value is None:
        return None
    if isinstance(value, int | float) and not isinstance(value, bool):
        if not math.isfinite(float(value)):
            raise ConfigError(f"configuration key {key!r} must be finite seconds, got {value!r}")
        return float(value)
    kinds = sorted(ONSET_KINDS)
    if isinstance(value, str):
        try:
            return _onset(float(value), key)
        except ValueError:
            pass
        head, sep, pattern = value.partition(":")
        if sep and head.strip().lower() in ONSET_KINDS and pattern.strip():
            return value
    raise ConfigError(
        f"configuration key {key!r} must be seconds on the log clock or 'KIND:PATTERN' with "
        f"KIND one of {kinds} (e.g. 'parm:SERVO*_FUNCTION'), got {value!r}"
    )


def _pre_onset(raw: Mapping[str, Any], key: str) -> bool:
    """``healthy_before_onset``: a boolean, and for logs only with an ``onset`` rule (ready
    flights carry their onset in ``meta["fault_onset_s"]``)."""
    value = raw.get("healthy_before_onset", False)
    if not isinstance(value, bool):
        raise ConfigError(
            f"configuration key '{key}.healthy_before_onset' must be true or false, got {value!r}"
        )
    if value and raw.get("onset") is None and "flights" not in raw:
        raise ConfigError(
            f"configuration key '{key}.healthy_before_onset' needs '{key}.onset' (the rule "
            "or time that says where each fault starts); add onset = 'parm:SERVO*_FUNCTION' "
            "or seconds"
        )
    return value


def _source(raw: Mapping[str, Any], key: str) -> str:
    """The dataset's one data source: ``source``, or the one of ``flights``/``logs``/
    ``scenario`` given; keys of two sources, or a key of another source than ``source``
    names, are refused (neither would be silently ignored)."""
    given = [k for k in _SOURCES if k in raw]
    if len(given) > 1:
        raise ConfigError(
            f"configuration keys '{key}.{given[0]}' and '{key}.{given[1]}' cannot both be "
            "given: a dataset has one data source; keep one of them (or make two datasets)"
        )
    source = raw.get("source", given[0] if given else None)
    source = _choice(source, _SOURCES, f"{key}.source")
    if given and given[0] != source:
        raise ConfigError(
            f"configuration keys '{key}.source' = {source!r} and '{key}.{given[0]}' "
            f"contradict each other; remove '{given[0]}' or set source = {given[0]!r}"
        )
    if "options" in raw and source != "scenario":
        raise ConfigError(
            f"configuration keys '{key}.options' and '{key}.{source}' cannot both be "
            "given: options are the parameters of a simulated scenario; remove 'options'"
        )
    return source


def _dataset(name: str, raw: Mapping[str, Any], top: Mapping[str, Any], base: Path) -> DatasetSpec:
    key = f"datasets.{name}"
    raw = _table(raw, key)
    _check_keys(raw, _DATASET_KEYS, key)
    source = _source(raw, key)
    split = _choice(raw.get("split", "auto"), SPLITS, f"{key}.split")
    pre_onset = _pre_onset(raw, key)
    scenario = None
    options = dict(_table(raw.get("options"), f"{key}.options"))
    default_windows: Mapping[str, Any] = {"length_s": 10.0, "step_s": 1.0}
    logs: tuple[LogSpec, ...] = ()
    flights: tuple[Flight, ...] = ()
    if source == "scenario":
        scenario = _choice(raw.get("scenario"), scenarios.SCENARIOS, f"{key}.scenario")
        entry = scenarios.get(scenario)
        default_windows = {"length_s": entry.window_s, "step_s": entry.step_s}
        if split == "assigned":
            raise ConfigError(
                f"configuration key '{key}.split' = 'assigned' needs user logs; for a "
                "scenario use 'meta' (the scenario's own split), 'loo' or 'auto'"
            )
    elif source == "logs":
        if split in ("auto", "meta"):
            raise ConfigError(
                f"configuration key '{key}.split' must be 'loo' (leave-one-flight-out) or "
                f"'assigned' (split = 'train'/'test' per log) for user logs, got {split!r}"
            )
        label_rule = _choice(raw.get("labels", "given"), LABEL_RULES, f"{key}.labels")
        logs = log_specs(raw.get("logs"), f"{key}.logs", base, split, label_rule)
        labels = [lab for spec in logs for lab in spec.file_labels]
        marks = [spec.split for spec in logs for _ in spec.paths]
        check_training(f"{key}.logs", split, labels, marks, healthy_before_onset=pre_onset)
    else:
        items = raw.get("flights")
        if not isinstance(items, list | tuple) or not items:
            raise ConfigError(f"configuration key '{key}.flights' must be a non-empty list")
        bad = [type(f).__name__ for f in items if not isinstance(f, Flight)]
        if bad:
            raise ConfigError(
                f"configuration key '{key}.flights' must hold Flight objects, got {_fmt(set(bad))}"
            )
        flights = tuple(items)
        unlabeled = [f.name for f in flights if f.label is None]
        if unlabeled:
            raise ConfigError(
                f"configuration key '{key}.flights' has flights without a label: "
                f"{_fmt(unlabeled)}; set Flight.label"
            )
        if split == "assigned":
            raise ConfigError(
                f"configuration key '{key}.split' = 'assigned' is for logs; for Flight "
                "objects set meta['split'] and use 'meta'"
            )
        marks = [f.meta.get("split") for f in flights]
        split = resolve_split(split, marks, key)
        check_training(
            f"{key}.flights",
            split,
            [f.label for f in flights],
            marks,
            healthy_before_onset=pre_onset,
        )
    resample = raw.get("resample_hz")
    resample_hz = None if resample is None else _positive(resample, f"{key}.resample_hz")
    airborne = raw.get("airborne", True)
    if not isinstance(airborne, bool) and airborne != "all":
        raise ConfigError(
            f"configuration key '{key}.airborne' must be true (the longest steady airborne "
            "segment), false (the whole log) or 'all' (every airborne segment, one flight "
            f"each), got {airborne!r}"
        )
    group = _choice(raw.get("group", "log"), _GROUPS, f"{key}.group")
    normalise = raw.get("normalise_inputs", False)
    if not isinstance(normalise, bool):
        raise ConfigError(
            f"configuration key '{key}.normalise_inputs' must be true or false, got {normalise!r}"
        )
    if "labels" in raw and source != "logs":
        raise ConfigError(
            f"configuration key '{key}.labels' is for source = 'logs' (labels from file "
            f"names); dataset {name!r} has source = {source!r}"
        )
    win_raw = {**_table(top.get("windows"), "windows"), **_table(raw.get("windows"), key)}
    model_raw = {**_table(top.get("model"), "model"), **_table(raw.get("model"), f"{key}.model")}
    det_raw = raw.get("detectors", top.get("detectors", {}))
    return DatasetSpec(
        name=name,
        source=source,
        split=split,
        windows=_windows(win_raw, f"{key}.windows", default_windows),
        model=_model(model_raw, f"{key}.model"),
        detectors=_detectors(det_raw, f"{key}.detectors"),
        scenario=scenario,
        options=options,
        logs=logs,
        flights=flights,
        resample_hz=resample_hz,
        airborne=airborne,
        y=_names(raw.get("y"), f"{key}.y"),
        u=_names(raw.get("u"), f"{key}.u"),
        onset=_onset(raw.get("onset"), f"{key}.onset"),
        labels=str(raw.get("labels", "given")),
        normalise_inputs=normalise,
        group=group,
        healthy_before_onset=pre_onset,
    )


def load_config(config: str | Path | Mapping[str, Any] | AssessConfig) -> AssessConfig:
    """Load and validate an assessment configuration, without reading any log.

    Parameters
    ----------
    config : str, Path, mapping or AssessConfig
        A TOML file, or the same structure as a dict (a dict may also give ready
        :class:`~flightdata.Flight` objects with ``source = "flights"``). An
        ``AssessConfig`` is returned unchanged.

    Returns
    -------
    AssessConfig
        The validated configuration; globs are expanded and every file is known to exist.

    Raises
    ------
    ConfigError
        On the first problem, naming the key: an unknown key or detector, a missing file,
        a glob that matches nothing, a class with no training flights, a value of the
        wrong type or range, or a file that is not valid TOML.

    Examples
    --------
    >>> from reports import load_config
    >>> cfg = load_config({"datasets": {"q": {"scenario": "mambo"}}})
    >>> [d.name for d in cfg.datasets[0].detectors]
    ['window_stats']
    """
    if isinstance(config, AssessConfig):
        return config
    if isinstance(config, str | Path):
        path = Path(config)
        if not path.is_file():
            raise ConfigError(
                f"configuration file {str(config)!r} does not exist; pass the path of a "
                "TOML file (see docs/examples/assess_quick.toml)"
            )
        try:
            raw: Mapping[str, Any] = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(
                f"configuration file {path.name!r} is not valid TOML: {exc}; fix the syntax"
            ) from None
        base, source = path.resolve().parent, path.name
    elif isinstance(config, Mapping):
        raw, base, source = config, Path.cwd(), "<dict>"
    else:
        raise ConfigError(
            f"config must be a TOML path, a dict or an AssessConfig, got {type(config).__name__}"
        )
    _check_keys(raw, _TOP_KEYS, "")
    seed = _int(raw.get("seed", 0), "seed", minimum=0)
    title = raw.get("title", "Rotor fault detection assessment")
    if not isinstance(title, str):
        raise ConfigError(f"configuration key 'title' must be a string, got {title!r}")
    datasets_raw = _table(raw.get("datasets"), "datasets")
    if not datasets_raw:
        raise ConfigError(
            "configuration key 'datasets' is missing or empty; add at least one "
            "[datasets.<name>] table with a scenario or logs"
        )
    datasets = tuple(_dataset(str(name), ds, raw, base) for name, ds in datasets_raw.items())
    report = _table(raw.get("report"), "report")
    _check_keys(report, _REPORT_KEYS, "report")
    figures = report.get("figures", True)
    if not isinstance(figures, bool):
        raise ConfigError(
            f"configuration key 'report.figures' must be true or false, got {figures!r}"
        )
    save = report.get("save_detectors", False)
    if not isinstance(save, bool):
        raise ConfigError(
            f"configuration key 'report.save_detectors' must be true or false, got {save!r}"
        )
    max_tl = _int(report.get("max_timelines", 3), "report.max_timelines", minimum=0)
    min_hf = _int(report.get("min_healthy_flights", 3), "report.min_healthy_flights", minimum=1)
    n_jobs = raw.get("n_jobs", 1)
    resolve_jobs(n_jobs, "configuration key 'n_jobs'")  # checked here, resolved at run time
    return AssessConfig(
        title=title,
        seed=seed,
        datasets=datasets,
        source=source,
        figures=figures,
        max_timelines=max_tl,
        min_healthy_flights=min_hf,
        n_jobs=n_jobs,
        save_detectors=save,
    )
