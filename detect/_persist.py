"""Saved detectors: the statistical tests in the one model-file format, and one loader
for every detector file (:func:`load_detector`).

The learned detectors (:class:`~detect.TSNNDetector`, :class:`~detect.WaveletLSTMDetector`,
:class:`~detect.BPDetector`) have their own ``save``/``load`` (their networks are parts).
The statistical ones share one schema, ``"multirotor-fdi/statistical-detector"``
(:mod:`flightdata._modelfile`): the JSON body holds the registry name, the constructor
parameters and the scalar fitted state; the ``.npz`` holds the fitted arrays; the healthy
VARX, for the detectors that take one, is the part ``"model"`` (``<stem>.varx.json``).
Loading rebuilds what follows from those (the whitener from the model's ``sigma_``, the
motor-balance mixer from its frame), so a loaded detector decides exactly as the saved
one (tested on the windows of a flight, every decision and statistic equal).

``fdi monitor ... --save-detector det.json`` writes one; ``fdi watch`` and ``fdi scan``
read any of them with :func:`load_detector`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flightdata import HEALTHY, DetectionError, ModelFileError
from flightdata._modelfile import (
    AnyJSON,
    Int,
    Labels,
    Names,
    Real,
    Str,
    read_model,
    write_model,
)

from ._base import Detector, check_is_fitted
from ._chi2 import ChiSquareDetector
from ._cusum import CUSUMDetector
from ._kalman import KalmanInnovationDetector
from ._motor_balance import MotorBalanceDetector
from ._motor_covariance import Whitener
from ._motor_inputs import InputMap, mixer, weak_rotor_patterns
from ._sprt import SPRTDetector
from ._tsnn import TSNNDetector
from ._tsnn_improved import TSNNImprovedDetector
from ._wavelet import BPDetector, WaveletLSTMDetector

__all__ = ["SCHEMA", "SAVABLE", "save_detector", "load_detector", "detector_channels"]

#: Schema id of a saved statistical detector.
SCHEMA = "multirotor-fdi/statistical-detector"

#: Schema id -> loader of the learned detectors' own files.
_LEARNED = {
    "multirotor-fdi/tsnn-detector": TSNNDetector,
    "multirotor-fdi/tsnn-improved-detector": TSNNImprovedDetector,
    "multirotor-fdi/wavelet-lstm-detector": WaveletLSTMDetector,
    "multirotor-fdi/bp-detector": BPDetector,
}


@dataclass(frozen=True)
class _Layout:
    """What of a fitted statistical detector is stored: scalar fields (JSON, with their
    spec), arrays (with their shape from the detector, ``m`` outputs / ``p`` features),
    and the function that rebuilds the derived state after loading. ``generic``: every
    other fitted attribute is stored too, typed (:func:`_encode`), so state a detector
    gains later is kept without a new layout; the listed scalars are still checked."""

    scalars: Mapping[str, Any]
    arrays: Callable[[Any], dict[str, tuple[int | None, ...]]]
    restore: Callable[[Any], None] = lambda det: None
    generic: bool = False


_RESIDUAL = {
    "classes_": Labels(first=HEALTHY),
    "threshold_kind_": Str(("empirical", "theoretical")),
}


def _sequential_arrays(det: Any) -> dict[str, tuple[int | None, ...]]:
    m = int(det.model_.n_outputs_)
    return {"shift_": (m,), "delta_": (m,)}


def _restore_model(det: Any) -> None:
    # whitener, channel counts (and the Kalman companion form) from the fitted VARX
    det._setup_model(None)


def _restore_sequential(det: Any) -> None:
    _restore_model(det)
    det.reset()


def _restore_motor_balance(det: Any) -> None:
    det.features_ = det._check_params()
    det.mixer_ = mixer(det.frame_)
    det.patterns_ = weak_rotor_patterns(det.mixer_)
    det._white = Whitener(det.covariance_)
    det.reset()  # a loaded detector starts a new flight (evidence="flight")
    if isinstance(det.df_, list):
        det.df_ = (int(det.df_[0]), float(det.df_[1]))


def _motor_balance_arrays(det: Any) -> dict[str, tuple[int | None, ...]]:
    feats = det._check_params()
    n, m = len(det.u_names_), len(det.y_names_)
    # trim: n - 1 Helmert coordinates, spread: one per output, level: one
    p = n - 1 + (m if "spread" in feats else 0) + (1 if "level" in feats else 0)
    return {"mean_": (p,), "covariance_": (p, p), "sample_sd_": (n,)}


#: Attributes rebuilt on load, never stored (generic layouts).
_DERIVED = ("features_", "mixer_", "patterns_", "_white", "_run")


def _fitted_names(det: Any, layout: _Layout) -> list[str]:
    """The other fitted attributes of ``det`` a generic layout stores, sorted."""
    skip = set(layout.scalars) | set(_DERIVED)
    return sorted(
        k
        for k in vars(det)
        if (k.endswith("_") or (k.startswith("_") and not k.startswith("__"))) and k not in skip
    )


def _encode(value: Any, key: str, arrays: dict[str, np.ndarray]) -> Any:
    """A fitted value as typed JSON; arrays go to ``arrays`` under ``key``."""
    if isinstance(value, np.ndarray):
        arrays[key] = np.asarray(value, dtype=np.float64)
        return {"array": key}
    if (
        isinstance(value, dict)
        and value
        and all(isinstance(v, np.ndarray) for v in value.values())
    ):
        names = sorted(value)
        for i, k in enumerate(names):
            arrays[f"{key}{i}"] = np.asarray(value[k], dtype=np.float64)
        return {"arrays": names, "key": key}
    if isinstance(value, tuple):
        return {"tuple": [_encode(v, f"{key}{i}", arrays) for i, v in enumerate(value)]}
    if dataclasses.is_dataclass(value) and type(value).__name__ in _DATACLASSES:
        return {type(value).__name__: dataclasses.asdict(value)}
    if isinstance(value, np.generic):
        value = value.item()
    return {"json": value}


_DATACLASSES = {"InputMap": InputMap}


def _decode(doc: Any, arrays: dict[str, np.ndarray], mf: Any, where: str) -> Any:
    if not isinstance(doc, dict) or len(doc) not in (1, 2):
        raise mf.error(f"state field {where!r} is not a typed value: {doc!r}")
    (kind,) = [k for k in doc if k != "key"] or ["?"]
    try:
        if kind == "array":
            return arrays[doc["array"]]
        if kind == "arrays":
            return {k: arrays[f"{doc['key']}{i}"] for i, k in enumerate(doc["arrays"])}
        if kind == "tuple":
            return tuple(_decode(v, arrays, mf, where) for v in doc["tuple"])
        if kind in _DATACLASSES:
            fields = {k: tuple(v) if isinstance(v, list) else v for k, v in doc[kind].items()}
            return _DATACLASSES[kind](**fields)
        if kind == "json":
            return doc["json"]
    except (KeyError, TypeError) as exc:
        raise mf.error(f"state field {where!r} does not fit its arrays ({exc})") from None
    raise mf.error(f"state field {where!r} has the unknown type {kind!r}")


#: The window chi-square tests (chi2, and Kalman innovations: the same statistic).
_WINDOW_TEST = _Layout(
    {
        **_RESIDUAL,
        "window_length_": Int(0),
        "df_": Int(0),
        "threshold_": Real(finite=False),
        "healthy_false_alarm_": Real(finite=False),
    },
    lambda det: {"calibration_statistics_": (None,)},
    _restore_model,
)

#: The statistical detectors that can be saved, and what of each is stored.
SAVABLE: dict[type, _Layout] = {
    ChiSquareDetector: _WINDOW_TEST,
    KalmanInnovationDetector: _WINDOW_TEST,
    SPRTDetector: _Layout(
        {**_RESIDUAL, "threshold_": Real(), "lower_threshold_": Real()},
        _sequential_arrays,
        _restore_sequential,
    ),
    CUSUMDetector: _Layout(
        {**_RESIDUAL, "threshold_": Real(positive=True), "arl_method_": Str()},
        _sequential_arrays,
        _restore_sequential,
    ),
    MotorBalanceDetector: _Layout(
        {
            "classes_": Labels(first=HEALTHY),
            "threshold_kind_": Str(("empirical", "theoretical")),
            "frame_": Str(),
            "n_windows_": Int(1),
            "n_eff_": Real(positive=True),
            "window_length_": Int(1),
            "fs_": Real(positive=True),
            "u_names_": Names(),
            "y_names_": Names(),
            "threshold_": Real(positive=True),
            "healthy_false_alarm_": Real(finite=False),
        },
        _motor_balance_arrays,
        _restore_motor_balance,
        generic=True,
    ),
}


def _registry_name(det: Detector) -> str:
    """The registry name of ``det``: the entry of its class whose fixed parameters it
    has, the most specific one first (``chi2_mean`` before ``chi2``)."""
    from .registry import DETECTORS

    params = det.get_params(deep=False)
    hits = [
        (len(e.fixed), name)
        for name, e in DETECTORS.items()
        if e.cls is type(det) and all(params.get(k) == v for k, v in e.fixed.items())
    ]
    if not hits:
        raise DetectionError(f"{type(det).__name__} is not in detect.registry; it cannot be saved")
    return max(hits)[1]


def save_detector(det: Detector, path: str | Path) -> Path:
    """Save a fitted detector as a model file (statistical or learned). No pickle.

    Parameters
    ----------
    det : Detector
        A fitted detector: one of :data:`SAVABLE` (schema
        ``"multirotor-fdi/statistical-detector"``, its VARX as the part ``model``) or a
        learned detector with its own ``save``.
    path : str or Path
        The JSON file to write (its folder must exist).

    Returns
    -------
    Path
        The JSON path.

    Raises
    ------
    DetectionError
        If the detector cannot be saved (the window-feature detectors hold a
        scikit-learn pipeline, which only pickle could store).
    NotFittedError
        If it is not fitted.
    """
    if type(det) in _LEARNED.values() or isinstance(det, TSNNDetector):
        return Path(det.save(path))
    layout = SAVABLE.get(type(det))
    if layout is None:
        known = sorted(c.__name__ for c in [*SAVABLE, *_LEARNED.values()])
        raise DetectionError(
            f"{type(det).__name__} cannot be saved (its fitted state has no model-file "
            f"layout); the detectors that can are {known}"
        )
    check_is_fitted(det)
    path = Path(path)
    if path.suffix != ".json":
        path = path.with_name(path.name + ".json")
    params = {k: v for k, v in det.get_params(deep=False).items() if k != "model"}
    state: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    for key in layout.scalars:
        value = getattr(det, key)
        state[key] = list(value) if isinstance(value, tuple) else value
    extra = {}
    if layout.generic:
        for key in _fitted_names(det, layout):
            extra[key] = _encode(getattr(det, key), key, arrays)
    else:
        for key in layout.arrays(det):
            if key not in arrays:
                arrays[key] = np.asarray(getattr(det, key), dtype=np.float64)
    if extra:
        state["fitted"] = extra
    body = {
        "detector": _registry_name(det),
        "class": type(det).__name__,
        "params": params,
        "state": state,
    }
    parts = None
    if "model" in det.get_params(deep=False):
        parts = {"model": (path.with_name(path.stem + ".varx.json"), det.model_)}
    return write_model(path, SCHEMA, body, arrays=arrays, parts=parts)


def _load_statistical(path: Path) -> Detector:
    from sysid import VARX

    from .registry import DETECTORS

    probe = json.loads(path.read_text(encoding="utf-8"))
    has_model = "model" in (probe.get("files") or {})
    mf = read_model(path, SCHEMA, arrays=True, parts=("model",) if has_model else ())
    spec = {"detector": Str(sorted(DETECTORS)), "class": Str()}
    head = mf.fields({**spec, "params": AnyJSON(), "state": AnyJSON()})
    entry = DETECTORS[head["detector"]]
    layout = SAVABLE.get(entry.cls)
    if layout is None or entry.cls.__name__ != head["class"]:
        raise mf.error(
            f"detector {head['detector']!r} is a {entry.cls.__name__}, but the file says "
            f"{head['class']!r}"
        )
    if entry.needs_model != has_model:
        need = "needs" if entry.needs_model else "takes no"
        raise mf.error(f"detector {head['detector']!r} {need} healthy model part")
    params = head["params"]
    if not isinstance(params, dict):
        raise mf.error("'params' must be a JSON object")
    try:
        if has_model:
            det = entry.cls(VARX.load(mf.parts["model"]), **params)
        else:
            det = entry.cls(**params)
    except TypeError as exc:
        raise mf.error(f"'params' do not fit {entry.cls.__name__} ({exc})") from None
    raw_state = head["state"]
    fitted = {}
    if layout.generic and isinstance(raw_state, dict):
        raw_state = dict(raw_state)
        fitted = raw_state.pop("fitted", {})
    state = mf.fields(layout.scalars, raw_state, "state")
    for key, value in state.items():
        setattr(det, key, value)
    if has_model:
        det.model_ = det.model
    if layout.generic:
        known = layout.arrays(det)
        stored = mf._arrays
        shapes = {k: known.get(k, tuple(None for _ in stored[k].shape)) for k in stored}
        missing = sorted(set(known) - set(stored))
        if missing:
            raise mf.error(f"array file lacks the array(s) {missing}")
        allowed = [k for k in stored if k.startswith("calibration_statistics_")]
        arrays = mf.arrays(shapes, nonfinite=allowed)
        if not isinstance(fitted, dict):
            raise mf.error("'state.fitted' must be a JSON object")
        for key, doc in fitted.items():
            setattr(det, key, _decode(doc, arrays, mf, f"state.fitted.{key}"))
        arrays = {}
    else:
        arrays = mf.arrays(layout.arrays(det))
    for key, value in arrays.items():
        setattr(det, key, value)
    try:
        layout.restore(det)
    except (DetectionError, ValueError, TypeError, IndexError, np.linalg.LinAlgError) as exc:
        raise mf.error(f"the stored state does not make a working detector ({exc})") from None
    return det


def load_detector(path: str | Path) -> Detector:
    """Load any saved detector: a statistical one (:func:`save_detector`) or a learned one.

    Parameters
    ----------
    path : str or Path
        The detector's JSON file.

    Returns
    -------
    Detector
        Fitted, deciding as the one that was saved.

    Raises
    ------
    ModelFileError
        If the file is missing, not a detector file, or fails any model-file check
        (hashes, parts, shapes, content).
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(
            f"detector file {str(path)!r} does not exist; save one with "
            "`fdi monitor MODEL LOG ... --save-detector det.json`"
        )
    try:
        schema = json.loads(path.read_text(encoding="utf-8")).get("schema")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        schema = None
    if schema == SCHEMA:
        return _load_statistical(path)
    if schema in _LEARNED:
        return _LEARNED[schema].load(path)
    kinds = sorted([SCHEMA, *_LEARNED])
    hint = (
        "; it is a healthy model: save a detector built on it with "
        "`fdi monitor MODEL LOG --calibrate ... --save-detector det.json`"
        if schema == "multirotor-fdi/varx"
        else ""
    )
    raise ModelFileError(
        f"{str(path)!r} is not a saved detector (schema {schema!r}, expected one of {kinds}){hint}"
    )


def detector_channels(det: Detector) -> dict[str, Any]:
    """The channels, rate and window geometry a fitted detector decides on.

    Returns
    -------
    dict
        ``y_names``, ``u_names`` (lists), ``fs`` (Hz, NaN when unknown), ``window_s``
        and ``step_s`` (s; ``step_s`` defaults to ``window_s``), ``window_length``
        (samples at ``fs``).
    """
    check_is_fitted(det)
    src = getattr(det, "model_", None)
    if src is not None and hasattr(src, "y_names_"):
        y, u, fs = list(src.y_names_), list(src.u_names_), float(src.fs_)
    else:
        y, u = list(det.y_names_), list(det.u_names_ or [])
        fs = float(getattr(det, "fs_", float("nan")))
    if hasattr(det, "fs_") and np.isfinite(getattr(det, "fs_", np.nan)):
        fs = float(det.fs_)
    window_s = float(det.window_s)
    step = getattr(det, "step_s", None)
    return {
        "y_names": y,
        "u_names": u,
        "fs": fs,
        "window_s": window_s,
        "step_s": window_s if step is None else float(step),
        "window_length": int(round(window_s * fs)) if np.isfinite(fs) else 0,
    }
