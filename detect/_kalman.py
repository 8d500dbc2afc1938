"""The classical innovation approach: the healthy VARX in companion state-space form, run
through a Kalman filter, with a chi-square test on its innovations.

The filter's covariances and gains do not depend on the data, so they are computed once
per window length (:func:`kalman_gains`) and the state recursion runs for all windows of
a batch at once (:func:`kalman_innovations`); filterpy's ``KalmanFilter`` is the
reference it is tested against."""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import DetectionError, Flight, Windows

from ._base import as_windows, check_is_fitted
from ._chi2 import ChiSquareDetector
from ._validation import check_windows_for_model

__all__ = ["KalmanInnovationDetector", "companion_form", "kalman_gains", "kalman_innovations"]

#: Windows filtered together: a step of the recursion costs a few NumPy calls whatever
#: the number of windows, so large batches amortise them (1024 windows of 200 samples
#: keep the per-step arrays in cache).
FILTER_CHUNK = 1024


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


def kalman_gains(
    system: dict[str, Any], N: int, R: np.ndarray | None = None, P0: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    r"""Kalman gains and innovation covariances of ``N`` predict-update steps.

    From :math:`P_{0|0} = P_0`, with filterpy's equations (Joseph form):

    .. math::

        P_{t|t-1} = F P_{t-1|t-1} F^\top + Q, \quad
        S_t = H P_{t|t-1} H^\top + R, \quad
        K_t = P_{t|t-1} H^\top S_t^{-1}, \\
        P_{t|t} = (I - K_t H) P_{t|t-1} (I - K_t H)^\top + K_t R K_t^\top

    Parameters
    ----------
    system : dict
        Companion form of the model (:func:`companion_form`).
    N : int
        Steps (innovations per window).
    R : ndarray of shape (m, m), optional
        Measurement noise covariance, in the outputs' units squared; default 0.
    P0 : ndarray of shape (m na, m na), optional
        Covariance of the initial state; default 0 (the state is measured).

    Returns
    -------
    K : ndarray of shape (N, m na, m)
        Gains.
    S : ndarray of shape (N, m, m)
        Innovation covariances.
    """
    F, H, Q = system["F"], system["H"], system["Q"]
    dx, m = F.shape[0], H.shape[0]
    R = np.zeros((m, m)) if R is None else np.asarray(R, dtype=np.float64)
    P = np.zeros((dx, dx)) if P0 is None else np.asarray(P0, dtype=np.float64)
    K, S = np.empty((N, dx, m)), np.empty((N, m, m))
    eye = np.eye(dx)
    for t in range(N):
        P = F @ P @ F.T + Q
        PHT = P @ H.T
        S[t] = H @ PHT + R
        K[t] = PHT @ np.linalg.inv(S[t])
        I_KH = eye - K[t] @ H
        P = I_KH @ P @ I_KH.T + K[t] @ R @ K[t].T
    return K, S


def kalman_innovations(
    system: dict[str, Any],
    Y: np.ndarray,
    U: np.ndarray,
    p: int,
    gains: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    r"""Innovations of the Kalman filter over a batch of windows, all windows at once.

    Each window starts at sample ``p - 1`` with the state
    :math:`\hat x = [y_{p-1}; \dots; y_{p-n_a}]`; then for :math:`t = p, \dots, L-1`

    .. math::

        \hat x \leftarrow F \hat x + G v_t, \qquad
        \nu_t = y_t - H \hat x, \qquad
        \hat x \leftarrow \hat x + K_t \nu_t

    with the gains of :func:`kalman_gains`. :math:`F` is a companion matrix and
    :math:`G v_t` touches the first ``m`` states only, so a step costs two
    ``(W, m na) x (m na, m)`` products; the input term :math:`G v_t` is computed for
    every step and window beforehand.

    Parameters
    ----------
    system : dict
        Companion form of the model (:func:`companion_form`).
    Y : ndarray of shape (W, L, m)
        Outputs per window.
    U : ndarray of shape (W, L, n)
        Inputs per window.
    p : int
        The model's start-up lag (``max_lag_``), at least ``na``.
    gains : (K, S)
        From :func:`kalman_gains` with ``N = L - p``.

    Returns
    -------
    ndarray of shape (W, L - p, m)
        Innovations, in the outputs' units.
    """
    F, G = system["F"], system["G"]
    na, nb, nk, trend = system["na"], system["nb"], system["nk"], system["trend"]
    W, L, m = Y.shape
    N = L - p
    K = gains[0]
    # G v_t = sum_i B_i u_{t-nk-i} (+ c), for t = p..L-1; time-major (N, W, m) arrays
    # keep each step's rows contiguous
    gv = np.zeros((N, W, m))
    n = U.shape[2]
    Ut = U.transpose(1, 0, 2)
    for i in range(nb):
        gv += Ut[p - nk - i : L - nk - i] @ G[:m, i * n : (i + 1) * n].T
    if trend:
        gv += G[:m, -1]
    Yt = Y[:, p:].transpose(1, 0, 2)
    Fm = np.ascontiguousarray(F[:m].T)  # (m na, m): the rows that are not a shift
    KT = np.ascontiguousarray(K.transpose(0, 2, 1))
    x = Y[:, p - na : p][:, ::-1].reshape(W, m * na).copy()
    xn = np.empty_like(x)
    nu = np.empty((N, W, m))
    for j in range(N):
        # predict: x <- F x + G v_t (the companion rows below m shift the state down)
        np.matmul(x, Fm, out=xn[:, :m])
        xn[:, :m] += gv[j]
        xn[:, m:] = x[:, :-m]
        # nu_t = y_t - H x
        np.subtract(Yt[j], xn[:, :m], out=nu[j])
        # update: x <- x + K_t nu_t
        x, xn = xn, x
        x += nu[j] @ KT[j]
    return nu.transpose(1, 0, 2)


class KalmanInnovationDetector(ChiSquareDetector):
    r"""Chi-square test on the innovations of a Kalman filter built from the healthy VARX.

    The VARX is written in companion form (:func:`companion_form`) and each window is
    run through a Kalman filter (:func:`kalman_gains` once per window length, then
    :func:`kalman_innovations` for all windows of a batch at once; equal to
    :class:`filterpy.kalman.KalmanFilter` to rounding, tested); the test statistic is
    the window sum of normalised innovations squared,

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
    R : array_like of shape (m, m), optional
        Measurement-noise covariance of the outputs, in their units squared: the
        measured rates are the model's outputs plus white noise of covariance ``R``.
        Default: none (0).
    P0 : array_like of shape (m na, m na), optional
        Covariance of the initial state (the ``na`` outputs before each window's first
        innovation), in the outputs' units squared. Default: 0 (the state is measured).
    window_s : float, default=1.0
        Calibration window length in seconds.
    step_s : float, optional
        Calibration window step in seconds; default ``window_s``.

    Attributes
    ----------
    system_ : dict
        The companion-form matrices (``F``, ``G``, ``H``, ``Q``).
    filtered_ : bool
        True when ``R`` or ``P0`` is non-zero, so the statistic comes from the Kalman
        recursion; False when it is the residual chi-square test (see Notes).
    threshold_, threshold_kind_, df_, window_length_, calibration_statistics_ :
        As in :class:`ChiSquareDetector`.

    Notes
    -----
    When it differs from :class:`ChiSquareDetector`: the filter starts each window at
    sample ``p - 1`` (``p = max_lag_``) with the state set to the measured outputs
    ``y_{p-1}, ..., y_{p-na}``. With the defaults ``R = 0`` and ``P0 = 0`` the state is
    known, so :math:`P_{t|t-1} = Q`, :math:`S_t = \Sigma` and the innovations **equal the
    VARX one-step residuals** (the classical equivalence; tested to 1e-10): the detector
    is then ``ChiSquareDetector(mode="nis")`` with the same decisions, and computes its
    statistic the same way (the residuals, no recursion), at the same cost. It differs
    only with measurement noise ``R > 0`` (the filter weighs prediction against the
    noisy measurement; :math:`S_t \to H P H^\top + R` is larger than :math:`\Sigma` and
    the innovations are smoothed) or an uncertain start ``P0 > 0`` (the first
    innovations of a window have larger :math:`S_t`, so the start-up samples weigh less):
    then the innovations come from :func:`kalman_gains` and :func:`kalman_innovations`.
    Choice: ``R`` and ``P0`` default to 0 because the VARX predicts the measured outputs,
    whose noise is already inside :math:`\Sigma`; setting ``R`` means the VARX describes
    the noise-free rates, a different model.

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
        R: Any = None,
        P0: Any = None,
        window_s: float = 1.0,
        step_s: float | None = None,
    ) -> None:
        self.model = model
        self.alpha = alpha
        self.threshold = threshold
        self.R = R
        self.P0 = P0
        self.window_s = window_s
        self.step_s = step_s

    def _setup_model(self, healthy_flights: Any = None) -> None:
        super()._setup_model(healthy_flights)
        self.system_ = companion_form(self.model_)
        dx = self.system_["F"].shape[0]
        self._R = _covariance(self.R, "R", self.n_outputs_, type(self).__name__)
        self._P0 = _covariance(self.P0, "P0", dx, type(self).__name__)
        self.filtered_ = bool(self._R.any() or self._P0.any())
        self._gains_by_length: dict[int, tuple[np.ndarray, ...]] = {}

    def _gains(self, N: int) -> tuple[np.ndarray, ...]:
        """Gains, innovation covariances and their inverses for windows of ``N``
        innovations (computed once per window length)."""
        cache = self._gains_by_length
        if N not in cache:
            K, S = kalman_gains(self.system_, N, self._R, self._P0)
            cache[N] = (K, S, np.linalg.inv(S))
        return cache[N]

    def _filter(self, Y: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Innovations (W, N, m) of a batch and their covariances (N, m, m)."""
        p = self.max_lag_
        K, S, _ = self._gains(Y.shape[1] - p)
        return kalman_innovations(self.system_, Y, U, p, (K, S)), S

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
        w = self._check(as_windows(window))
        nu, S = self._filter(np.asarray(w.y[:1], float), np.asarray(w.u[:1], float))
        return nu[0], S

    def _check(self, windows: Windows) -> Windows:
        windows = self.check_flight(windows)
        check_windows_for_model(windows, self.model_, type(self).__name__)
        return windows

    def _statistic(self, windows: Windows) -> tuple[np.ndarray, int]:
        if not self.filtered_:
            # R = 0, P0 = 0: the innovations are the VARX residuals and S_t = Sigma, so
            # q = sum_t nu_t' S_t^{-1} nu_t is the chi-square statistic (see Notes)
            return super()._statistic(windows)
        windows = self._check(windows)
        Y, U = np.asarray(windows.y, float), np.asarray(windows.u, float)
        _, S, S_inv = self._gains(windows.length - self.max_lag_)
        steady = bool((S == S[0]).all())
        q = np.empty(len(windows))
        C = FILTER_CHUNK
        for a in range(0, len(windows), C):
            nu, _ = self._filter(Y[a : a + C], U[a : a + C])
            # q = sum_t nu_t' S_t^{-1} nu_t
            Snu = nu @ S_inv[0] if steady else np.einsum("tmk,wtk->wtm", S_inv, nu)
            q[a : a + C] = np.einsum("wtm,wtm->w", nu, Snu)
        return q, windows.length - self.max_lag_


def _covariance(value: Any, name: str, size: int, owner: str) -> np.ndarray:
    """``value`` as a symmetric positive semi-definite (size, size) matrix (0 for None)."""
    if value is None:
        return np.zeros((size, size))
    try:
        C = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        C = np.full((0, 0), np.nan)
    if C.shape != (size, size) or not np.isfinite(C).all():
        raise DetectionError(
            f"parameter {name!r} of {owner} must be a finite ({size}, {size}) covariance "
            f"matrix, got shape {C.shape}"
        )
    if not np.allclose(C, C.T, rtol=1e-10, atol=0.0) or np.linalg.eigvalsh(C).min() < -1e-12 * max(
        1.0, float(np.abs(C).max())
    ):
        raise DetectionError(
            f"parameter {name!r} of {owner} must be symmetric positive semi-definite"
        )
    return 0.5 * (C + C.T)
