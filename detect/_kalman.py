"""The classical innovation approach: the healthy VARX in companion state-space form, run
through filterpy's Kalman filter, with a chi-square test on its innovations."""

from __future__ import annotations

from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter

from flightdata import Flight, Windows

from ._base import as_windows, check_is_fitted
from ._chi2 import ChiSquareDetector
from ._validation import check_windows_for_model

__all__ = ["KalmanInnovationDetector", "companion_form"]


def companion_form(model: Any) -> dict[str, np.ndarray]:
    r"""The VARX as a linear state-space model in companion form.

    .. math::

        x_t = F x_{t-1} + G v_t + w_t, \qquad z_t = H x_t, \qquad
        w_t \sim N(0, Q), \quad Q = \mathrm{blkdiag}(\Sigma, 0, \dots)

    with state :math:`x_t = [y_t; y_{t-1}; \dots; y_{t-n_a+1}]` (``m na`` entries),
    known input :math:`v_t = [u_{t-n_k}; \dots; u_{t-n_k-n_b+1}; 1]` (the 1 only with an
    intercept), and

    .. math::

        F = \begin{bmatrix} A_1 & \cdots & A_{n_a-1} & A_{n_a} \\
                            I   &        &           & 0 \\
                                & \ddots &           & \vdots \\
                                &        & I         & 0 \end{bmatrix}, \quad
        G = \begin{bmatrix} B_0 & \cdots & B_{n_b-1} & c \\ 0 & & & \end{bmatrix}, \quad
        H = [I \; 0 \; \cdots \; 0]

    Parameters
    ----------
    model : sysid.VARX
        A fitted model (``A_``, ``B_``, ``c_``, ``sigma_``, ``na``, ``nb``, ``nk``).

    Returns
    -------
    dict
        ``F`` (mna, mna), ``G`` (mna, n nb [+1]), ``H`` (m, mna), ``Q`` (mna, mna),
        and the integers ``na`` (at least 1: a pure input model gets ``A_1 = 0``),
        ``nb``, ``nk``.
    """
    A = np.asarray(model.A_, dtype=np.float64)
    B = np.asarray(model.B_, dtype=np.float64)
    m = int(model.n_outputs_)
    n = int(model.n_inputs_)
    na, nb, nk = int(model.na), int(model.nb), int(model.nk)
    if na == 0:
        A, na = np.zeros((1, m, m)), 1
    dx = m * na
    F = np.zeros((dx, dx))
    F[:m] = np.concatenate(list(A), axis=1)
    F[m:, :-m] = np.eye(dx - m)
    trend = str(getattr(model, "trend", "n")) == "c"
    cols = [B[i] for i in range(nb)] + ([np.asarray(model.c_, float)[:, None]] if trend else [])
    dv = n * nb + (1 if trend else 0)
    G = np.zeros((dx, dv))
    if dv:
        G[:m] = np.concatenate(cols, axis=1)
    H = np.zeros((m, dx))
    H[:, :m] = np.eye(m)
    Q = np.zeros((dx, dx))
    Q[:m, :m] = np.asarray(model.sigma_, dtype=np.float64)
    return {"F": F, "G": G, "H": H, "Q": Q, "na": na, "nb": nb, "nk": nk, "trend": trend}


class KalmanInnovationDetector(ChiSquareDetector):
    r"""Chi-square test on the innovations of a Kalman filter built from the healthy VARX.

    The VARX is written in companion form (:func:`companion_form`) and run through
    :class:`filterpy.kalman.KalmanFilter` over each window; the test statistic is the
    window sum of normalised innovations squared,

    .. math:: q = \sum_t \nu_t^\top S_t^{-1} \nu_t \sim \chi^2(N m) \quad \text{under } H_0,

    with :math:`\nu_t = z_t - H \hat x_{t|t-1}` and :math:`S_t = H P_{t|t-1} H^\top + R`.

    Parameters
    ----------
    model : sysid.VARX
        The healthy model. Fitted: used as it is. Unfitted (e.g. ``VARX(4, 4, 0)``):
        fitted by :meth:`fit` on the healthy flights (the rule of every model-based
        detector, :func:`detect._base.fitted_model`).
    alpha : float, default=0.05
        Target false-alarm probability per window, in (0, 1).
    threshold : {"empirical", "theoretical"}, default="theoretical"
        As in :class:`ChiSquareDetector`.
    window_s : float, default=1.0
        Calibration window length in seconds.
    step_s : float, optional
        Calibration window step in seconds; default ``window_s``.

    Attributes
    ----------
    system_ : dict
        The companion-form matrices (``F``, ``G``, ``H``, ``Q``).
    threshold_, threshold_kind_, df_, window_length_, calibration_statistics_ :
        As in :class:`ChiSquareDetector`.

    Notes
    -----
    Choice: the filter starts each window at sample ``p - 1`` (``p = max_lag_``) with the
    state set to the measured outputs ``y_{p-1}, ..., y_{p-na}`` and ``P = 0``, and
    ``R = 0``: the VARX predicts the measured outputs, whose noise is already inside
    ``Sigma``. Then :math:`P_{t|t-1} = Q`, :math:`S_t = \Sigma`, and the innovations equal
    the VARX one-step residuals exactly (the classical equivalence, tested), so the
    detector decides as ``ChiSquareDetector(mode="nis")`` does, at the price of a
    sample-by-sample filter (see ``benchmarks/bench_detect.py``). It is the starting
    point for filters with measurement noise or unknown initial states.

    References
    ----------
    R. K. Mehra, J. Peschon, "An innovations approach to fault detection and diagnosis
    in dynamic systems", *Automatica* 7, 637-640, 1971. R. Labbe, *Kalman and Bayesian
    Filters in Python* (filterpy), ch. 6.
    """

    mode = "nis"

    def __init__(
        self,
        model: Any,
        alpha: float = 0.05,
        *,
        threshold: str = "theoretical",
        window_s: float = 1.0,
        step_s: float | None = None,
    ) -> None:
        self.model = model
        self.alpha = alpha
        self.threshold = threshold
        self.window_s = window_s
        self.step_s = step_s

    def _setup_model(self, healthy_flights: Any = None) -> None:
        super()._setup_model(healthy_flights)
        self.system_ = companion_form(self.model_)

    def _filter(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Innovations (N, m) and their covariances (N, m, m) of one window."""
        sysm = self.system_
        m, p = self.n_outputs_, self.max_lag_
        na, nb, nk, trend = sysm["na"], sysm["nb"], sysm["nk"], sysm["trend"]
        dx, dv = sysm["F"].shape[0], sysm["G"].shape[1]
        L = y.shape[0]
        kf = KalmanFilter(dim_x=dx, dim_z=m, dim_u=dv)
        kf.F, kf.H, kf.Q = sysm["F"], sysm["H"], sysm["Q"]
        kf.B = sysm["G"] if dv else None
        kf.R = np.zeros((m, m))
        # x_{p-1} = [y_{p-1}; ...; y_{p-na}] (outputs before the window start are zero
        # when na > p, which cannot happen: p >= na)
        kf.x = y[p - na : p][::-1].reshape(dx, 1)
        kf.P = np.zeros((dx, dx))
        N = L - p
        nu = np.empty((N, m))
        S = np.empty((N, m, m))
        for j, t in enumerate(range(p, L)):
            if dv:
                # v_t = [u_{t-nk}; ...; u_{t-nk-nb+1}; 1]
                parts = [u[t - nk - i] for i in range(nb)] + ([np.ones(1)] if trend else [])
                kf.predict(u=np.concatenate(parts).reshape(dv, 1))
            else:
                kf.predict()
            kf.update(y[t].reshape(m, 1))
            nu[j] = kf.y[:, 0]
            S[j] = kf.S
        return nu, S

    def innovations(self, window: Flight | Windows) -> tuple[np.ndarray, np.ndarray]:
        """Kalman innovations of one window and their covariances.

        Parameters
        ----------
        window : Flight or Windows
            One window (a ``Windows`` batch uses its first window).

        Returns
        -------
        nu : ndarray of shape (L - p, m)
            Innovations, in the outputs' units.
        S : ndarray of shape (L - p, m, m)
            Innovation covariances.
        """
        check_is_fitted(self)
        w = as_windows(window)
        self._check(w)
        return self._filter(np.asarray(w.y[0], float), np.asarray(w.u[0], float))

    def _check(self, windows: Windows) -> None:
        check_windows_for_model(windows, self.model_, type(self).__name__)

    def _statistic(self, windows: Windows) -> tuple[np.ndarray, int]:
        self._check(windows)
        q = np.empty(len(windows))
        for i in range(len(windows)):
            nu, S = self._filter(np.asarray(windows.y[i], float), np.asarray(windows.u[i], float))
            # q = sum_t nu_t' S_t^{-1} nu_t
            q[i] = float(np.einsum("tm,tm->", nu, np.linalg.solve(S, nu[..., None])[..., 0]))
        return q, windows.length - self.max_lag_
