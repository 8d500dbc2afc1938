"""A fitted VARX run on data: residuals of window batches, h-step predictions, simulation.

:meth:`VARX.residuals_batch`, :meth:`VARX.predict` and :meth:`VARX.simulate` delegate here
(their docstrings give the equations); :func:`one_segment` checks the data a fitted model
is applied to against the channels it was fitted with.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import Flight, IdentificationError

from ._regressors import Segments, as_segments
from ._validation import check_order

__all__ = ["one_segment", "predict", "residuals_batch", "simulate"]


def one_segment(model: Any, data: Any, u: Any, owner: str) -> Segments:
    """``data`` (one flight, or arrays) as segments, checked against the fitted ``model``."""
    model._check_fitted()
    if isinstance(data, list | tuple) and not isinstance(data, Flight):
        raise IdentificationError(
            f"{owner} filters one flight at a time, got a {type(data).__name__} of "
            f"{len(data)}; loop over the flights or use residuals_batch for windows"
        )
    if u is None and not isinstance(data, Flight) and model.n_inputs_ and model.nb:
        raise IdentificationError(
            f"{owner}: the model has {model.n_inputs_} inputs {model.u_names_}; pass u"
        )
    segs = as_segments(data, u, owner=owner)
    if segs.n == 0 and model.n_inputs_ and not model.nb:
        segs = Segments(
            segs.y,
            [np.zeros((segs.y[0].shape[0], model.n_inputs_))],
            segs.y_names,
            list(model.u_names_),
            segs.fs,
            segs.names,
            segs.from_flights,
        )
    if segs.m != model.n_outputs_ or segs.n != model.n_inputs_:
        raise IdentificationError(
            f"{owner}: the data have {segs.m} outputs and {segs.n} inputs but the model "
            f"was fitted with {model.n_outputs_} outputs {model.y_names_} and "
            f"{model.n_inputs_} inputs {model.u_names_}; select the same channels"
        )
    if segs.from_flights and (segs.y_names != model.y_names_ or segs.u_names != model.u_names_):
        fitted_on_arrays = model.y_names_ == [f"y{i}" for i in range(model.n_outputs_)]
        if not fitted_on_arrays:
            raise IdentificationError(
                f"{owner}: the flight has channels y={segs.y_names}, u={segs.u_names} "
                f"but the model expects y={model.y_names_}, u={model.u_names_}; "
                "reorder them with Flight.select"
            )
    return segs


def residuals_batch(model: Any, Y: Any, U: Any = None) -> np.ndarray:
    """One-step residuals of W windows at once, shape (W, L - p, m) (see the method)."""
    model._check_fitted()
    Y = np.asarray(Y, dtype=np.float64)
    m, n, p = model.n_outputs_, model.n_inputs_, model.max_lag_
    if Y.ndim != 3 or Y.shape[2] != m:
        raise IdentificationError(
            f"VARX.residuals_batch: Y must have shape (W, L, {m}), got {Y.shape}"
        )
    W, L = Y.shape[:2]
    if U is None:
        if model.nb and n:
            raise IdentificationError(
                f"VARX.residuals_batch: the model has {n} inputs; pass U of shape (W, L, {n})"
            )
        U = np.zeros((W, L, n))
    U = np.asarray(U, dtype=np.float64)
    if U.shape != (W, L, n):
        raise IdentificationError(
            f"VARX.residuals_batch: U must have shape ({W}, {L}, {n}), got {U.shape}"
        )
    if L <= p:
        raise IdentificationError(
            f"VARX.residuals_batch: windows of {L} samples are too short for max_lag "
            f"p = {p}; use windows of at least {p + 1} samples"
        )
    # e[t] = y[t] - sum_i A_i y[t-i] - sum_i B_i u[t-i-nk] - c, one matmul per lag
    E = Y[:, p:] - model.c_
    for i in range(1, int(model.na) + 1):
        E -= Y[:, p - i : L - i] @ model.A_[i - 1].T
    for i in range(int(model.nb)):
        lag = i + int(model.nk)
        E -= U[:, p - lag : L - lag] @ model.B_[i].T
    return E


def predict(model: Any, data: Any, u: Any = None, horizon: int = 1) -> np.ndarray:
    """``horizon``-step-ahead predictions of one flight (see :meth:`VARX.predict`)."""
    h = check_order(horizon, "horizon", owner="VARX.predict", minimum=1)
    segs = one_segment(model, data, u, "VARX.predict")
    y, uu = segs.y[0], segs.u[0]
    N, p = y.shape[0], model.max_lag_
    if N < p + h:
        raise IdentificationError(
            f"VARX.predict: {N} samples are too few for max_lag p = {p} and horizon "
            f"{h}; it needs at least {p + h} samples"
        )
    exo = np.zeros((N, model.n_outputs_)) + model.c_
    for i in range(int(model.nb)):
        lag = i + int(model.nk)
        exo[lag:] += uu[: N - lag] @ model.B_[i].T
    # P[s][t] = prediction of y[t] from data up to t - s; P[0] = y
    P = [y]
    for s in range(1, h + 1):
        Ps = exo.copy()
        for i in range(1, int(model.na) + 1):
            src = P[s - i] if i < s else y
            Ps[i:] += src[: N - i] @ model.A_[i - 1].T
        P.append(Ps)
    return P[h][p + h - 1 :]


def simulate(model: Any, u: Any, e: Any = None, seed: int | None = None) -> np.ndarray:
    """The model driven by ``u`` and innovations ``e`` from zero initial conditions."""
    model._check_fitted()
    m, n = model.n_outputs_, model.n_inputs_
    if isinstance(u, Flight):
        u = u.u
    if isinstance(u, int | np.integer) and not isinstance(u, bool):
        N = check_order(u, "u", owner="VARX.simulate", minimum=1)
        uu = np.zeros((N, n))
        if model.nb and n:
            raise IdentificationError(
                f"VARX.simulate: the model has {n} inputs; pass u of shape (N, {n})"
            )
    else:
        uu = np.asarray(u, dtype=np.float64)
        if uu.ndim == 1:
            uu = uu[:, None]
        if uu.ndim != 2 or uu.shape[1] != n:
            raise IdentificationError(f"VARX.simulate: u must have shape (N, {n}), got {uu.shape}")
        N = uu.shape[0]
    if e is None:
        rng = np.random.default_rng(seed)
        L = np.linalg.cholesky(model.sigma_)
        e = rng.standard_normal((N, m)) @ L.T
    e = np.asarray(e, dtype=np.float64)
    if e.shape != (N, m):
        raise IdentificationError(f"VARX.simulate: e must have shape ({N}, {m}), got {e.shape}")
    x = e + model.c_
    for i in range(int(model.nb)):
        lag = i + int(model.nk)
        x[lag:] += uu[: N - lag] @ model.B_[i].T
    na = int(model.na)
    if na == 0:
        return x
    # Ahat = [A_na ... A_1] so that Ahat @ vec(y[t-na .. t-1]) = sum_i A_i y[t-i]
    Ahat = np.concatenate(list(model.A_[::-1]), axis=1)
    ypad = np.zeros((N + na, m))
    for t in range(N):
        ypad[na + t] = x[t] + Ahat @ ypad[t : t + na].ravel()
    return ypad[na:]
