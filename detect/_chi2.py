"""Chi-square tests on the one-step residuals of a healthy VARX, window by window."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

from flightdata import FAULT, HEALTHY, CalibrationWarning, DetectionError, Flight, Windows

from ._base import Decision, as_windows, check_flights, check_is_fitted
from ._threshold import (
    THRESHOLD_KINDS,
    ResidualDetector,
    atomic_fit,
    empirical_p_value,
    empirical_threshold,
)
from ._validation import check_alpha, check_option

__all__ = ["ChiSquareDetector"]

#: The label statistical detectors give a window that fails the healthy test.

_MODES = ("mean", "nis")


class ChiSquareDetector(ResidualDetector):
    r"""Chi-square test of the healthy-model residuals of each window.

    With the healthy VARX's residual covariance :math:`\Sigma_0` and the window's
    ``N = L - p`` one-step residuals :math:`e_t` (``p`` = the model's start-up lag):

    ``mode="nis"`` (normalised innovations squared, sensitive to any change of the
    residual distribution, above all a variance increase)::

        q = sum_t e_t' Sigma0^{-1} e_t  ~  chi2(N m)   under H0

    ``mode="mean"`` (sensitive to a shift of the residual mean, e.g. a trim offset)::

        q = N ebar' Sigma0^{-1} ebar  ~  chi2(m),   ebar = (1/N) sum_t e_t

    .. math::

        q_{\mathrm{nis}} = \sum_{t} e_t^\top \Sigma_0^{-1} e_t, \qquad
        q_{\mathrm{mean}} = N\, \bar e^\top \Sigma_0^{-1} \bar e

    The window is declared faulty when ``q`` exceeds the threshold.

    Parameters
    ----------
    model : sysid.VARX
        The healthy model. Fitted: used as it is. Unfitted (e.g. ``VARX(4, 4, 0)``):
        fitted by :meth:`fit` on the healthy flights (the rule of every model-based
        detector, :func:`detect._base.fitted_model`).
    alpha : float, default=0.05
        Significance level: the target false-alarm probability per window, in (0, 1).
    mode : {"mean", "nis"}, default="nis"
        Which statistic (see above).
    threshold : {"empirical", "theoretical"}, default="theoretical"
        ``"theoretical"``: the chi-square ``1 - alpha`` quantile, recomputed for each
        window length. ``"empirical"``: the ``1 - alpha`` order statistic of ``q`` on the
        windows of the healthy flights given to :meth:`fit` (then every window must have
        the calibration length).
    window_s : float, default=1.0
        Length in seconds of the calibration windows cut from the healthy flights.
    step_s : float, optional
        Step in seconds between calibration windows; default ``window_s``.

    Attributes
    ----------
    model_ : sysid.VARX
        The fitted healthy model used at decision time (``model`` or its fitted clone).
    threshold_ : float
        Threshold for windows of the fit-time length (NaN for a theoretical ``nis``
        threshold fitted without flights: it depends on the window length).
    threshold_kind_ : str
        ``"theoretical"`` or ``"empirical"``.
    df_ : int
        Degrees of freedom for windows of the fit-time length (0 when unknown).
    window_length_ : int
        Samples per calibration window (0 when fitted without flights).
    calibration_statistics_ : ndarray
        Sorted statistics of the healthy calibration windows (empty if none).
    healthy_false_alarm_ : float
        Fraction of the healthy calibration windows above ``threshold_`` (NaN if none).
    sigma0_, whitener_ : ndarray of shape (m, m)
        Healthy residual covariance and ``L^{-1}`` with ``Sigma0 = L L'``.
    classes_ : list of str
        ``["healthy", "fault"]``.

    See Also
    --------
    KalmanInnovationDetector : the same test on Kalman-filter innovations.
    SPRTDetector, CUSUMDetector : sequential tests on the same residuals.

    Notes
    -----
    The null distributions hold when the residuals are white, Gaussian and have
    covariance ``Sigma0``. ``sigma_`` of a VARX is the degrees-of-freedom-corrected
    estimate; on a model fitted to real flights the residuals are neither white nor
    Gaussian, and the theoretical threshold then gives more false alarms than ``alpha``
    (see ``healthy_false_alarm_``, and a :class:`~flightdata.CalibrationWarning` from
    :meth:`fit`); use ``threshold="empirical"`` there.

    Choice: the fault label is the generic ``"fault"``: a residual test detects, it does
    not identify (see :class:`MultipleModelDetector` for that).

    References
    ----------
    Y. Bar-Shalom, X. R. Li, T. Kirubarajan, *Estimation with Applications to Tracking
    and Navigation*, Wiley, 2001, sec. 5.4 (normalised innovation squared tests).

    Examples
    --------
    >>> det = ChiSquareDetector(model, alpha=0.05).fit(healthy_flights)  # doctest: +SKIP
    >>> det.decide(window).label  # doctest: +SKIP
    'healthy'
    """

    def __init__(
        self,
        model: Any,
        alpha: float = 0.05,
        *,
        mode: str = "nis",
        threshold: str = "theoretical",
        window_s: float = 1.0,
        step_s: float | None = None,
    ) -> None:
        self.model = model
        self.alpha = alpha
        self.mode = mode
        self.threshold = threshold
        self.window_s = window_s
        self.step_s = step_s

    @atomic_fit
    def fit(
        self,
        healthy_flights: Sequence[Flight] | None = None,
        faulty_flights: Sequence[Flight] | None = None,
    ) -> ChiSquareDetector:
        """Set the threshold; returns ``self``.

        Parameters
        ----------
        healthy_flights : sequence of Flight, optional
            Healthy flights cut into calibration windows. Required for
            ``threshold="empirical"``; with ``"theoretical"`` they only measure
            ``healthy_false_alarm_``.
        faulty_flights : sequence of Flight, optional
            Unused (the test needs no fault data); accepted for the common interface.

        Raises
        ------
        DetectionError
            If a parameter is invalid or the flights do not fit the model.
        NotFittedError
            If the healthy model is not fitted.
        """
        owner = type(self).__name__
        alpha = check_alpha(self.alpha, owner=owner)
        check_option(self.mode, "mode", _MODES, owner=owner)
        kind = check_option(self.threshold, "threshold", THRESHOLD_KINDS, owner=owner)
        self._setup_model(healthy_flights)
        flights = check_flights(healthy_flights, "healthy_flights", allow_empty=True)
        if kind == "empirical" and not flights:
            raise DetectionError(
                f"{owner}(threshold='empirical') needs healthy calibration flights; pass "
                "fit(healthy_flights) or use threshold='theoretical'"
            )
        self.classes_ = [HEALTHY, FAULT]
        self.threshold_kind_ = kind
        self.calibration_statistics_ = np.zeros(0)
        self.window_length_ = 0
        self.df_ = self.n_outputs_ if self.mode == "mean" else 0
        self.threshold_ = (
            float(stats.chi2.isf(alpha, self.df_)) if self.mode == "mean" else float("nan")
        )
        self.healthy_false_alarm_ = float("nan")
        if not flights:
            return self
        batches = self._calibration(flights)
        q = np.concatenate([self._statistic(b)[0] for b in batches])
        self.window_length_ = batches[0].length
        self.df_ = self._df(self.window_length_ - self.max_lag_)
        self.calibration_statistics_ = np.sort(q)
        if kind == "empirical":
            self.threshold_ = empirical_threshold(
                q, alpha, owner=owner, window_s=self.window_s, step_s=self.step_s
            )
        else:
            self.threshold_ = float(stats.chi2.isf(alpha, self.df_))
        self.healthy_false_alarm_ = float(np.mean(q > self.threshold_))
        _warn_if_miscalibrated(owner, kind, alpha, self.healthy_false_alarm_, q.size)
        return self

    # ------------------------------------------------------------------ statistics
    def _df(self, N: int) -> int:
        return self.n_outputs_ if self.mode == "mean" else N * self.n_outputs_

    def _statistic(self, windows: Windows) -> tuple[np.ndarray, int]:
        """The statistic of every window and the residual count N per window."""
        Z = self._whitened(windows)
        N = Z.shape[1]
        if self.mode == "nis":
            # q = sum_t z_t' z_t = sum_t e_t' Sigma0^{-1} e_t
            q = np.einsum("wtm,wtm->w", Z, Z)
        else:
            # q = N zbar' zbar = N ebar' Sigma0^{-1} ebar
            zbar = Z.mean(axis=1)
            q = N * np.einsum("wm,wm->w", zbar, zbar)
        return q, N

    def statistic(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """The test statistic of each window, without deciding.

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Equal-length windows with the model's channels.

        Returns
        -------
        ndarray of shape (W,)
        """
        check_is_fitted(self)
        return self._statistic(self.check_flight(as_windows(windows)))[0]

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        q, N = self._statistic(windows)
        df = self._df(N)
        if self.threshold_kind_ == "empirical":
            if windows.length != self.window_length_:
                raise DetectionError(
                    f"{type(self).__name__}: the empirical threshold was calibrated on windows "
                    f"of {self.window_length_} samples, got windows of {windows.length} "
                    f"sample{'' if windows.length == 1 else 's'}; cut "
                    "windows with the window_s used in fit, or refit"
                )
            thr = self.threshold_
            p = empirical_p_value(q, self.calibration_statistics_)
        else:
            thr = float(stats.chi2.isf(self.alpha, df))
            p = stats.chi2.sf(q, df)
        fault = q > thr
        extras = {"df": df, "n_residuals": N}
        return [
            Decision(FAULT if f else HEALTHY, float(s), thr, float(pv), extras={**extras})
            for f, s, pv in zip(fault.tolist(), q.tolist(), p.tolist())
        ]


def _warn_if_miscalibrated(owner: str, kind: str, alpha: float, rate: float, n: int) -> None:
    """Warn when a theoretical threshold's false-alarm rate on healthy windows is far from
    alpha (outside the 99 % binomial interval), in either direction."""
    if kind != "theoretical" or n < 20:
        return
    lo, hi = (v / n for v in stats.binom.interval(0.99, n, alpha))
    if not lo <= rate <= hi:
        warnings.warn(
            f"{owner}: the theoretical threshold gives {rate:.1%} false alarms on the "
            f"{n} healthy calibration windows, outside the 99 % interval "
            f"[{lo:.1%}, {hi:.1%}] for alpha = {alpha}; the residuals are not white "
            "Gaussian with covariance sigma_. Use threshold='empirical'.",
            CalibrationWarning,
            stacklevel=4,
        )
