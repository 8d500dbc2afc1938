"""VARX model files: ``healthy.json`` + ``healthy.npz`` in the one model-file format.

The JSON (schema ``"multirotor-fdi/varx"``, see :mod:`flightdata._modelfile`) holds the
parameters and the scalar fitted attributes, the ``.npz`` the coefficient, covariance,
standard-error, residual and weight arrays. Loading verifies the hashes of the whole
file, then the content: orders are integers, every array has the shape its orders and
channel counts give, every value is finite, the derived counts agree
(``n_params_ = m (m na + n nb + [trend])``, ``max_lag_``). Never pickle.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from flightdata import IdentificationError
from flightdata._modelfile import AnyJSON, Int, Names, Real, Str, read_model, write_model

from ._regressors import max_lag

__all__ = ["SCHEMA", "save_model", "load_model"]

#: The schema id of a VARX model file (its version: ``flightdata._modelfile.SCHEMAS``).
SCHEMA = "multirotor-fdi/varx"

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

_PARAMS = {
    "na": Int(0),
    "nb": Int(0),
    "nk": Int(0),
    "trend": Str(("c", "n")),
    "huber_c": Real(positive=True, none=True),
    "rank_tol": Real(positive=True),
}

_FITTED = {
    "n_params_": Int(1),
    "spp_": Real(positive=True),
    "bic_": Real(finite=False),
    "bic_det_": Real(finite=False),
    "aic_": Real(finite=False),
    "rss_sss_": Real(finite=False),
    "n_obs_": Int(1),
    "n_samples_": Int(1),
    "n_outputs_": Int(1),
    "n_inputs_": Int(0),
    "max_lag_": Int(0),
    "fs_": Real(finite=False),
    "method_": Str(("ols", "wls")),
    "y_names_": Names(),
    "u_names_": Names(),
    "y_units_": Names(unique=False),
    "u_units_": Names(unique=False),
    "fitted_on_": AnyJSON(),
}
_SCALARS = tuple(_FITTED)

#: What the model was fitted on (units, airframe, input normalisation): a file written
#: before these were recorded loads with them unknown.
_UNKNOWN_RECORD = {"y_units_": None, "u_units_": None, "fitted_on_": {}}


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
    body = {
        "params": model.get_params(),
        "fitted": {k: getattr(model, k, _UNKNOWN_RECORD.get(k)) for k in _SCALARS},
    }
    fitted = body["fitted"]
    for what, count in (("y", "n_outputs_"), ("u", "n_inputs_")):
        if fitted[f"{what}_units_"] is None:
            fitted[f"{what}_units_"] = [""] * int(fitted[count])
    arrays = {k: np.asarray(getattr(model, k), dtype=np.float64) for k in _ARRAYS}
    return write_model(path, SCHEMA, body, arrays=arrays)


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
        If a file is missing, unreadable, of another schema or version, edited after it
        was saved (any JSON value or array), refers outside its folder, or holds values
        that do not fit together (orders, shapes, non-finite values, channel names).
    """
    if cls is None:
        from ._varx import VARX as cls
    mf = read_model(path, SCHEMA, arrays=True)
    body = dict(mf.body)
    if isinstance(body.get("fitted"), dict):
        body["fitted"] = {**_UNKNOWN_RECORD, **body["fitted"]}
        f = body["fitted"]
        for what, count in (("y", "n_outputs_"), ("u", "n_inputs_")):
            if f[f"{what}_units_"] is None and isinstance(f.get(count), int):
                f[f"{what}_units_"] = [""] * f[count]
    doc = mf.fields({"params": _PARAMS, "fitted": _FITTED}, body)
    params, fitted = doc["params"], doc["fitted"]
    model = cls(**params)
    try:
        model._check_params()
    except IdentificationError as exc:
        raise mf.error(str(exc)) from None
    na, nb, nk = params["na"], params["nb"], params["nk"]
    m, n = fitted["n_outputs_"], fitted["n_inputs_"]
    N = fitted["n_obs_"]
    trend = params["trend"] == "c"
    # d = m (m na + n nb) (+ m for an intercept)
    expect = {
        "n_params_": m * (m * na + n * nb + int(trend)),
        "max_lag_": max_lag(na, nb, nk),
        "n_outputs_": len(fitted["y_names_"]),
        "n_inputs_": len(fitted["u_names_"]),
    }
    for key, want in expect.items():
        if fitted[key] != want:
            raise mf.error(
                f"field 'fitted.{key}' is {fitted[key]}, but na={na}, nb={nb}, nk={nk}, "
                f"trend={params['trend']!r} and the channel names give {want}"
            )
    for what, names in (("y", "y_names_"), ("u", "u_names_")):
        if len(fitted[f"{what}_units_"]) != len(fitted[names]):
            raise mf.error(
                f"field 'fitted.{what}_units_' has {len(fitted[f'{what}_units_'])} entries "
                f"for the {len(fitted[names])} channels of 'fitted.{names}'"
            )
    if not isinstance(fitted["fitted_on_"], dict):
        raise mf.error(
            f"field 'fitted.fitted_on_' must be a JSON object, got {fitted['fitted_on_']!r}"
        )
    if N > fitted["n_samples_"]:
        raise mf.error(
            f"field 'fitted.n_obs_' ({N}) exceeds 'fitted.n_samples_' ({fitted['n_samples_']})"
        )
    if not (np.isnan(fitted["fs_"]) or 0 < fitted["fs_"] < np.inf):
        raise mf.error(f"field 'fitted.fs_' must be a positive rate or NaN, got {fitted['fs_']}")
    arrays = mf.arrays(
        {
            "A_": (na, m, m),
            "B_": (nb, m, n),
            "c_": (m,),
            "sigma_": (m, m),
            "sigma_ml_": (m, m),
            "stderr_A_": (na, m, m),
            "stderr_B_": (nb, m, n),
            "stderr_c_": (m,),
            "residuals_": (N, m),
            "weights_": (N,),
        },
        why=f"na={na}, nb={nb}, m={m}, n={n}, n_obs_={N}",
    )
    for k, v in arrays.items():
        setattr(model, k, v)
    for k, v in fitted.items():
        setattr(model, k, v)
    return model
