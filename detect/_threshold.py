"""Thresholds shared by the statistical detectors, and their common residual plumbing.

Every statistical detector offers two thresholds:

* ``threshold="theoretical"``: the quantile of the statistic's distribution under the
  healthy hypothesis (e.g. chi-square with ``N m`` degrees of freedom), exact when the
  healthy VARX is the true model and its residuals are white Gaussian;
* ``threshold="empirical"``: the ``1 - alpha`` quantile of the statistic on healthy
  calibration windows, which stays valid under model mismatch (coloured or heavy-tailed
  residuals, a model fitted on other flights).

The gap between the two on real healthy flights is a finding in itself: it measures how
far the healthy model is from the truth.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np

from flightdata import DetectionError, Flight, Windows

from ._base import Detector, check_flights, fitted_model
from ._validation import check_model, check_positive, check_windows_for_model

__all__ = [
    "THRESHOLD_KINDS",
    "empirical_threshold",
    "empirical_p_value",
    "calibration_windows",
    "ResidualDetector",
    "atomic_fit",
    "residuals_in_chunks",
]

_F = TypeVar("_F", bound=Callable[..., Any])


def _clear_fitted(est: Any) -> None:
    for k in [k for k in vars(est) if k.endswith("_") and not k.startswith("__")]:
        delattr(est, k)


def atomic_fit(fit: _F) -> _F:
    """Decorate ``fit`` so that it starts from an unfitted estimator and, when it raises,
    leaves the estimator unfitted (never half fitted)."""

    @functools.wraps(fit)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        _clear_fitted(self)
        try:
            return fit(self, *args, **kwargs)
        except BaseException:
            _clear_fitted(self)
            raise

    return wrapper  # type: ignore[return-value]


#: Windows per call of ``model.residuals_batch`` (cache-sized chunks).
RESIDUAL_CHUNK = 64

#: The threshold kinds every statistical detector accepts.
THRESHOLD_KINDS = ("empirical", "theoretical")


def empirical_threshold(
    statistics: Any,
    alpha: float,
    *,
    owner: str = "",
    unit: str = "windows",
    window_s: float | None = None,
    step_s: float | None = None,
) -> float:
    r"""The ``1 - alpha`` quantile of healthy calibration statistics.

    .. math:: T = s_{(k)}, \qquad k = \lceil (n + 1)(1 - \alpha) \rceil

    where :math:`s_{(1)} \le \dots \le s_{(n)}` are the sorted statistics of ``n``
    healthy calibration windows.

    Parameters
    ----------
    statistics : array_like of shape (n,)
        The detector's statistic on healthy calibration windows.
    alpha : float
        Target false-alarm probability per window, in (0, 1).
    owner : str, default=""
        Name of the calling detector, for messages.
    unit : str, default="windows"
        What one statistic is computed on (``"windows"``, ``"test runs"``), for messages.
    window_s, step_s : float, optional
        Length and step of the calibration windows in seconds (``step_s`` None: the
        length); when given, a too-short calibration also says how many seconds of
        healthy flight the windows needed take.

    Returns
    -------
    float
        The threshold; a window is declared faulty when its statistic exceeds it.

    Raises
    ------
    DetectionError
        If there are fewer than ``ceil(1 / alpha) - 1`` calibration windows (the
        quantile does not exist; the message gives the windows needed and, with
        ``window_s``, the seconds of flight) or a statistic is not finite.

    Notes
    -----
    Choice: the order statistic :math:`k = \lceil (n+1)(1-\alpha) \rceil` (the split-conformal
    quantile) rather than an interpolated quantile. For exchangeable healthy windows it
    guarantees a false-alarm probability of at most ``alpha`` on a new healthy window,
    and at least ``alpha - 1 / (n + 1)``.
    """
    s = np.sort(np.asarray(statistics, dtype=np.float64).ravel())
    n = s.size
    where = f"{owner}: " if owner else ""
    if n == 0 or not np.isfinite(s).all():
        raise DetectionError(
            f"{where}the empirical threshold needs finite statistics on healthy calibration "
            f"{unit}, got {n} value(s) with {int((~np.isfinite(s)).sum())} non-finite"
        )
    k = math.ceil((n + 1) * (1.0 - alpha))
    if k > n:
        # k <= n  <=>  n >= ceil(1 / alpha) - 1
        need = math.ceil(1.0 / alpha) - 1
        span = ""
        if window_s is not None:
            step = float(window_s if step_s is None else step_s)
            # c windows of window_s every step cover (c - 1) step + window_s seconds
            need_s = (need - 1) * step + float(window_s)
            got_s = max((n - 1) * step + float(window_s), 0.0) if n else 0.0
            span = (
                f" ({need_s:.4g} s of healthy flight in {window_s:g} s windows every "
                f"{step:g} s; the flights gave about {got_s:.4g} s)"
            )
        raise DetectionError(
            f"{where}threshold='empirical' at alpha = {alpha} needs at least {need} healthy "
            f"calibration {unit}, got {n}{span}; pass more or longer healthy flights, a "
            "shorter step_s, or a larger alpha"
        )
    return float(s[k - 1])


def empirical_p_value(statistic: Any, sorted_calibration: np.ndarray) -> np.ndarray:
    r"""Conformal p-value of statistics against sorted healthy calibration statistics.

    .. math:: p = \frac{1 + \#\{i : s_i \ge s\}}{n + 1}

    Parameters
    ----------
    statistic : array_like
        Statistics of new windows.
    sorted_calibration : ndarray of shape (n,)
        Healthy calibration statistics, sorted ascending.

    Returns
    -------
    ndarray
        One p-value per statistic, in ``[1 / (n + 1), 1]``.
    """
    s = np.asarray(statistic, dtype=np.float64)
    n = sorted_calibration.size
    above = n - np.searchsorted(sorted_calibration, s, side="left")
    return (1.0 + above) / (n + 1.0)


def calibration_windows(
    flights: Sequence[Flight], window_s: float, step_s: float | None, *, owner: str
) -> list[Windows]:
    """Cut each healthy calibration flight into windows (one batch per flight).

    Parameters
    ----------
    flights : sequence of Flight
        Healthy flights; a flight with ``meta["fault_onset_s"]`` keeps only the
        windows whose truth is healthy.
    window_s : float
        Window length in seconds.
    step_s : float or None
        Step between window starts in seconds; ``None`` means ``window_s``.
    owner : str
        Name of the calling detector, for messages.

    Returns
    -------
    list of Windows
        One non-empty batch per flight that holds at least one window.

    Raises
    ------
    DetectionError
        If no flight holds a full window.
    """
    out = []
    for f in flights:
        w = f.window_array(window_s, step_s)
        keep = np.array([lab in (None, "healthy") for lab in w.labels], dtype=bool)
        if len(w) and not keep.all():
            w = _subset(w, keep)
        if len(w):
            out.append(w)
    if not out:
        raise DetectionError(
            f"{owner}: none of the {len(flights)} healthy flight(s) holds a full window of "
            f"{window_s} s; pass longer flights or a shorter window_s"
        )
    return out


def _subset(w: Windows, keep: np.ndarray) -> Windows:
    return Windows(
        y=w.y[keep],
        u=w.u[keep],
        t_start=w.t_start[keep],
        t_end=w.t_end[keep],
        fs=w.fs,
        y_names=w.y_names,
        u_names=w.u_names,
        labels=[lab for lab, k in zip(w.labels, keep) if k],
        flight=w.flight,
    )


def residuals_in_chunks(
    model: Any, windows: Windows, whitener: np.ndarray | None = None
) -> np.ndarray:
    """``model.residuals_batch`` over a batch, :data:`RESIDUAL_CHUNK` windows at a time.

    Parameters
    ----------
    model : sysid.VARX
        A fitted model.
    windows : Windows
        Windows already checked against the model.
    whitener : ndarray of shape (m, m), optional
        When given, each residual is returned as ``whitener @ e``.

    Returns
    -------
    ndarray of shape (W, L - p, m)
    """
    Y = np.asarray(windows.y, dtype=np.float64)
    U = np.asarray(windows.u, dtype=np.float64)
    W, C = Y.shape[0], RESIDUAL_CHUNK
    out = np.empty((W, Y.shape[1] - int(model.max_lag_), int(model.n_outputs_)))
    for a in range(0, W, C):
        E = np.asarray(model.residuals_batch(Y[a : a + C], U[a : a + C]), dtype=np.float64)
        out[a : a + C] = E if whitener is None else E @ whitener.T
    return out


class ResidualDetector(Detector):
    """Shared plumbing of the detectors that test the residuals of a healthy VARX.

    Subclasses store ``model``, ``window_s`` and ``step_s`` in their constructor and call
    :meth:`_setup_model` with the healthy flights at the start of ``fit``; it sets
    ``model_`` by the rule of :func:`~detect._base.fitted_model` (a fitted model as it
    is, an unfitted one fitted on the healthy flights). Cloning keeps ``model`` by
    reference instead of re-creating it.
    """

    # ------------------------------------------------------------------ set-up
    def _setup_model(self, healthy_flights: Any = None) -> None:
        owner = type(self).__name__
        check_positive(self.window_s, "window_s", owner=owner)
        if self.step_s is not None:
            check_positive(self.step_s, "step_s", owner=owner)
        model = fitted_model(self.model, healthy_flights, owner)
        check_model(model, owner)
        self.model_ = model
        sigma = np.asarray(model.sigma_, dtype=np.float64)
        sigma = 0.5 * (sigma + sigma.T)
        chol = np.linalg.cholesky(sigma)
        self.sigma0_ = sigma
        # z_t = L^{-1} e_t with Sigma0 = L L', so z_t' z_t = e_t' Sigma0^{-1} e_t
        self.whitener_ = np.linalg.inv(chol)
        self.n_outputs_ = int(model.n_outputs_)
        self.n_inputs_ = int(model.n_inputs_)
        self.max_lag_ = int(model.max_lag_)

    def _residuals(self, windows: Windows, whiten: bool = False) -> np.ndarray:
        """Healthy-model residuals of a batch, shape (W, L - p, m); whitened
        (``z = L^{-1} e``) when ``whiten``.

        The batch goes through ``model.residuals_batch`` in chunks of
        :data:`RESIDUAL_CHUNK` windows, which keeps the lag products in cache (about 1.5x
        faster than one call on 2000 one-second windows at 200 Hz).
        """
        windows = self.check_flight(windows)
        check_windows_for_model(windows, self.model_, type(self).__name__)
        return residuals_in_chunks(self.model_, windows, self.whitener_ if whiten else None)

    def _whitened(self, windows: Windows) -> np.ndarray:
        """Whitened residuals ``z = L^{-1} e``, shape (W, L - p, m)."""
        return self._residuals(windows, whiten=True)

    def _calibration(self, flights: Any) -> list[Windows]:
        flights = check_flights(flights, "healthy_flights")
        return calibration_windows(flights, self.window_s, self.step_s, owner=type(self).__name__)
