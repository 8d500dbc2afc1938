"""Model files: a JSON description plus a ``.npz`` of the arrays, never pickle.

``healthy.json`` holds the schema version, the class, its parameters, the scalar fitted
attributes, the channel names, the name of the array file (``healthy.npz``, beside it)
and the SHA-256 of that file. Loading checks the schema version and the digest, so a
file of another version, a missing array file or a tampered one fails with
:class:`~flightdata.ModelFileError`. Both files are written atomically (temporary file in
the same folder, then rename).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from flightdata import ModelFileError
from flightdata._atomic import atomic_write

__all__ = ["SCHEMA", "SCHEMA_VERSION", "save_model", "load_model"]

#: Identifies the file kind.
SCHEMA = "multirotor-fdi/varx"
#: Bumped whenever the layout changes; :func:`load_model` refuses other versions.
SCHEMA_VERSION = 1

_ARRAYS = (
    "A_",
    "B_",
    "c_",
    "sigma_",
    "sigma_ml_",
    "stderr_A_",
    "stderr_B_",
    "stderr_c_",
    "residuals_",
    "weights_",
)
_SCALARS = (
    "n_params_",
    "spp_",
    "bic_",
    "bic_det_",
    "aic_",
    "rss_sss_",
    "n_obs_",
    "n_samples_",
    "n_outputs_",
    "n_inputs_",
    "max_lag_",
    "fs_",
    "method_",
    "y_names_",
    "u_names_",
)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def save_model(model: Any, path: str | Path) -> Path:
    """Write a fitted :class:`~sysid.VARX` to ``path`` (JSON) and ``path.with_suffix('.npz')``.

    Parameters
    ----------
    model : VARX
        A fitted model.
    path : str or Path
        The JSON file to write; a ``.json`` suffix is added when absent.

    Returns
    -------
    Path
        The JSON path written.

    Raises
    ------
    NotFittedError
        If the model is not fitted.
    ModelFileError
        If the folder does not exist.
    """
    model._check_fitted()
    path = Path(path)
    if path.suffix != ".json":
        path = path.with_name(path.name + ".json")
    if not path.parent.is_dir():
        raise ModelFileError(
            f"cannot save the model to {str(path)!r}: folder {str(path.parent)!r} does not "
            "exist; create it first"
        )
    npz_path = path.with_suffix(".npz")
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(getattr(model, k), dtype=np.float64) for k in _ARRAYS})
    blob = buf.getvalue()
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "class": type(model).__name__,
        "params": {k: _jsonable(v) for k, v in model.get_params().items()},
        "fitted": {k: _jsonable(getattr(model, k)) for k in _SCALARS},
        "arrays": {"file": npz_path.name, "sha256": hashlib.sha256(blob).hexdigest()},
    }
    text = json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write(npz_path, blob)
    atomic_write(path, text)
    return path


def load_model(path: str | Path, *, cls: type | None = None) -> Any:
    """Read a model written by :func:`save_model`.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    cls : type, optional
        The class to build; default :class:`~sysid.VARX`.

    Returns
    -------
    VARX
        The fitted model, equal in every parameter and fitted attribute.

    Raises
    ------
    ModelFileError
        If the JSON or the array file is missing or unreadable, the schema or its version
        differ, or the array file's SHA-256 does not match the one recorded.
    """
    if cls is None:
        from ._varx import VARX as cls
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(
            f"model file {str(path)!r} does not exist; write one with VARX.save() or "
            "`fdi identify ... --out FILE.json`"
        )
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(
            f"model file {str(path)!r} is not valid JSON ({exc}); it is damaged or not a "
            "model file"
        ) from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        got = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise ModelFileError(
            f"model file {str(path)!r} has schema {got!r}, expected {SCHEMA!r}; it is not a "
            "VARX model file"
        )
    if doc.get("schema_version") != SCHEMA_VERSION:
        raise ModelFileError(
            f"model file {str(path)!r} has schema version {doc.get('schema_version')!r}, this "
            f"version of multirotor-fdi reads version {SCHEMA_VERSION}; re-identify the "
            "model with `fdi identify`"
        )
    try:
        arrays = doc["arrays"]
        npz_path = path.parent / str(arrays["file"])
        digest = str(arrays["sha256"])
        params, fitted = dict(doc["params"]), dict(doc["fitted"])
    except (KeyError, TypeError) as exc:
        raise ModelFileError(
            f"model file {str(path)!r} lacks the entry {exc}; it is damaged, re-save the model"
        ) from None
    if not npz_path.is_file():
        raise ModelFileError(
            f"the array file {str(npz_path)!r} named by {str(path)!r} does not exist; keep "
            "the .json and .npz files together"
        )
    blob = npz_path.read_bytes()
    actual = hashlib.sha256(blob).hexdigest()
    if actual != digest:
        raise ModelFileError(
            f"the array file {str(npz_path)!r} has SHA-256 {actual[:16]}..., but "
            f"{str(path)!r} records {digest[:16]}...; one of the files was modified or they "
            "come from different saves; re-save the model"
        )
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            data = {k: np.array(z[k]) for k in _ARRAYS}
    except (OSError, ValueError, KeyError) as exc:
        raise ModelFileError(f"array file {str(npz_path)!r} is unreadable: {exc}") from None
    try:
        model = cls(**params)
    except TypeError as exc:
        raise ModelFileError(f"model file {str(path)!r} has bad parameters: {exc}") from None
    for k, v in data.items():
        setattr(model, k, v)
    for k in _SCALARS:
        if k not in fitted:
            raise ModelFileError(f"model file {str(path)!r} lacks the fitted entry {k!r}")
        v = fitted[k]
        if k == "fs_":
            v = math.nan if v is None else float(v)
        elif k in ("y_names_", "u_names_"):
            v = [str(s) for s in v]
        setattr(model, k, v)
    return model
