"""Argument checks of the detect package.

The shared rules (:mod:`flightdata._validation`) bound to
:class:`~flightdata.DetectionError`, plus the checks only detect needs (a fitted healthy
model, windows that fit it, a per-channel vector). Each takes the argument's name (and
its owner) so that the message names the culprit, what was allowed, what arrived and
what to do.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import DetectionError, NotFittedError, Windows
from flightdata import _validation as _v
from flightdata._validation import bind_error

__all__ = [
    "check_alpha",
    "check_int",
    "check_option",
    "check_positive",
    "check_model",
    "check_windows_for_model",
    "check_vector",
]

#: Fitted attributes a healthy VARX must expose to drive a residual test.
MODEL_ATTRIBUTES = ("sigma_", "max_lag_", "n_outputs_", "n_inputs_")


check_alpha = bind_error(_v.check_alpha, DetectionError)
check_option = bind_error(_v.check_option, DetectionError)
check_positive = bind_error(_v.check_positive, DetectionError)
check_int = bind_error(_v.check_int, DetectionError)


def check_vector(value: Any, name: str, size: int, *, owner: str = "") -> np.ndarray:
    """Return ``value`` as a finite float64 vector of ``size`` entries, else raise.

    Raises
    ------
    DetectionError
        If ``value`` has another size or a non-finite entry.
    """
    where = f" of {owner}" if owner else ""
    try:
        v = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise DetectionError(
            f"parameter {name!r}{where} must be numeric with {size} entries, got {value!r}"
        ) from None
    if v.size != size or not np.isfinite(v).all():
        raise DetectionError(
            f"parameter {name!r}{where} must be {size} finite numbers (one per residual "
            f"channel), got {v.size} value(s): {np.array2string(v, precision=4)}"
        )
    return v


def check_model(model: Any, owner: str) -> None:
    """Check that ``model`` is a fitted healthy VARX usable by a residual test.

    Raises
    ------
    NotFittedError
        If the model lacks its fitted attributes (``sigma_``, ``max_lag_``, ...).
    DetectionError
        If it is not a model at all (no ``residuals_batch``), or its residual
        covariance is not symmetric positive definite.
    """
    if not callable(getattr(model, "residuals_batch", None)):
        raise DetectionError(
            f"parameter 'model' of {owner} must be a fitted sysid.VARX (an object with "
            f"residuals_batch), got {type(model).__name__}"
        )
    missing = [a for a in MODEL_ATTRIBUTES if not hasattr(model, a)]
    if missing:
        raise NotFittedError(
            f"the healthy model given to {owner} is not fitted (it has no {missing}); "
            "call model.fit(healthy_flights) first"
        )
    sigma = np.asarray(model.sigma_, dtype=np.float64)
    m = int(model.n_outputs_)
    if sigma.shape != (m, m) or not np.isfinite(sigma).all():
        raise DetectionError(
            f"the healthy model given to {owner} has sigma_ of shape {sigma.shape}, "
            f"expected ({m}, {m}) with finite entries"
        )
    try:
        np.linalg.cholesky(0.5 * (sigma + sigma.T))
    except np.linalg.LinAlgError:
        raise DetectionError(
            f"the residual covariance sigma_ of the healthy model given to {owner} is not "
            "positive definite, so Mahalanobis statistics are undefined; refit the model "
            "on data that excites every output channel"
        ) from None


def check_windows_for_model(windows: Windows, model: Any, owner: str) -> None:
    """Check that a window batch fits the model's channel counts and lag.

    Raises
    ------
    DetectionError
        If the numbers of outputs or inputs differ from the model's, the windows hold no
        more samples than the model's start-up lag ``max_lag_``, or they are sampled at
        another rate than the model's estimation flights (``fs_``, when known).
    """
    m, n, p = int(model.n_outputs_), int(model.n_inputs_), int(model.max_lag_)
    fs_model = float(getattr(model, "fs_", float("nan")))
    if np.isfinite(fs_model) and abs(windows.fs - fs_model) > 1e-3 * fs_model:
        raise DetectionError(
            f"{owner}: the windows are sampled at {windows.fs:.6g} Hz but the healthy model "
            f"was estimated at {fs_model:.6g} Hz, so its lags mean other delays; resample "
            f"the flight with Flight.resample({fs_model:.6g})"
        )
    got_m, got_n = windows.y.shape[2], windows.u.shape[2]
    if got_m != m or got_n != n:
        raise DetectionError(
            f"{owner}: the windows have {got_m} outputs {windows.y_names} and {got_n} inputs "
            f"{windows.u_names}, but the healthy model was fitted with m = {m} outputs and "
            f"n = {n} inputs; select the model's channels with Flight.select() first"
        )
    if windows.length <= p:
        raise DetectionError(
            f"{owner}: windows of {windows.length} sample{'' if windows.length == 1 else 's'} "
            f"({windows.length / windows.fs:.3g} s "
            f"at {windows.fs:.4g} Hz) are not longer than the model's lag max_lag_ = {p}, so "
            "they hold no residual; use longer windows or a model of lower order"
        )
