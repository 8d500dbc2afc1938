"""VARX estimation by ordinary or weighted least squares (Dutta et al., Method A).

.. math::

    y[t] = \\sum_{i=1}^{n_a} A_i\\, y[t-i]
           + \\sum_{i=0}^{n_b-1} B_i\\, u[t-i-n_k] + c + e[t],
    \\qquad e[t] \\sim \\mathrm{iid}\\; N(0, \\Sigma)

This module is the estimator (parameters, fit, the public methods); the fit is computed in
:mod:`sysid._fit`, the fitted model is run on data in :mod:`sysid._predict`, and
:meth:`VARX.summary` is written by :mod:`sysid._varx_summary`.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator

from flightdata import Flight, IdentificationError, Summary, Windows
from flightdata._validation import check_is_fitted

from . import _predict
from ._channels import check_flight, fitted_on
from ._fit import _fold_sets, fit_data, fit_folds, information_criteria, samples_per_parameter
from ._fit import residuals as _stacked_residuals
from ._predict import one_segment
from ._regressors import as_segments, max_lag
from ._validation import check_option, check_order
from ._varx_summary import varx_summary

__all__ = ["VARX", "information_criteria", "samples_per_parameter"]

_METHODS = ("ols", "wls")
_TRENDS = ("c", "n")


class VARX(BaseEstimator):
    r"""Vector ARX model of the healthy aircraft, estimated by least squares.

    .. math::

        y[t] = \sum_{i=1}^{n_a} A_i\, y[t-i] + \sum_{i=0}^{n_b-1} B_i\, u[t-i-n_k]
               + c + e[t], \qquad e[t] \sim \mathrm{iid}\; N(0, \Sigma)

    (Dutta et al., the healthy VARX model of Method A), with y the m body rates and u
    the n motor commands.

    Parameters
    ----------
    na : int
        Output (autoregressive) order, >= 0.
    nb : int, default=0
        Number of input lags, >= 0; 0 gives a plain VAR.
    nk : int, default=0
        Input delay in samples, >= 0.
    trend : {"n", "c"}, default="n"
        ``"c"`` adds an intercept ``c`` (counted in ``n_params_``).
    huber_c : float, optional
        Tuning constant of the two-stage robust weighting used by ``method="wls"`` with
        ``weights=None``, in units of the Mahalanobis distance of a residual. Default
        ``sqrt(chi2.ppf(0.95, m))``.
    rank_tol : float, default=1e-10
        A regressor column whose QR pivot is below ``rank_tol`` times its norm makes the
        fit fail as rank deficient.

    Attributes
    ----------
    A_ : ndarray of shape (na, m, m)
        Autoregressive matrices, ``A_[i-1]`` multiplies ``y[t-i]``.
    B_ : ndarray of shape (nb, m, n)
        Input matrices, ``B_[i]`` multiplies ``u[t-i-nk]``.
    c_ : ndarray of shape (m,)
        Intercept (zeros when ``trend="n"``).
    sigma_ : ndarray of shape (m, m)
        Residual covariance, divided by ``N_eff - k`` (degrees-of-freedom corrected OLS).
    sigma_ml_ : ndarray of shape (m, m)
        Maximum-likelihood residual covariance, divided by ``N_eff``.
    residuals_ : ndarray of shape (N_eff, m)
        Estimation residuals of all flights, stacked.
    n_params_ : int
        d = m (m na + n nb) (+ m with ``trend="c"``).
    spp_ : float
        Samples per parameter, N (m + n) / d (see :func:`samples_per_parameter`).
    bic_, bic_det_, aic_ : float
        Information criteria (see :func:`information_criteria`).
    rss_sss_ : float
        RSS/SSS in %.
    n_obs_ : int
        N_eff, the number of regression rows (all flights).
    n_samples_ : int
        N, the number of samples before lag start-up.
    n_outputs_, n_inputs_ : int
        m and n.
    y_names_, u_names_ : list of str
        Channel names.
    max_lag_ : int
        p = max(na, nk + nb - 1) (na when nb = 0): the start-up samples of a segment.
    stderr_A_, stderr_B_, stderr_c_ : ndarray
        Standard errors of ``A_``, ``B_``, ``c_``, from :math:`\Sigma \otimes
        (\Phi^T W \Phi)^{-1}`.
    weights_ : ndarray of shape (N_eff,)
        Row weights used (ones for OLS), normalised to mean 1.
    fs_ : float
        Sample rate of the estimation flights in Hz (NaN for arrays).
    y_units_, u_units_ : list of str
        Units of the channels (``""`` where the flights do not say or disagree).
    fitted_on_ : dict
        What else the estimation flights say: ``airframe`` (``meta["airframe"]`` or
        ``meta["frame"]``), ``input_normalisation`` (e.g. ``{"rc_range": [1000, 2000]}``)
        and ``flights`` (names); see :meth:`check_flight`.
    method_ : str
        ``"ols"`` or ``"wls"``.

    See Also
    --------
    select_order : order selection by BIC over a grid, from one regressor.
    validate : whiteness and input-correlation checks on a new flight.

    Notes
    -----
    Every equation has the same regressors, so equation-by-equation OLS equals GLS
    (Zellner's SUR result; Lütkepohl, *New Introduction to Multiple Time Series
    Analysis*, 2005, sec. 3.2): the estimate does not depend on :math:`\Sigma`.
    WLS weighs every row ``t`` (all equations alike) by ``w[t]``. Regressor rows never
    straddle two flights: each flight loses its first ``max_lag_`` samples.

    Examples
    --------
    >>> import numpy as np
    >>> from sysid import VARX
    >>> rng = np.random.default_rng(0)
    >>> y = np.zeros((2000, 2))
    >>> for t in range(1, 2000):
    ...     y[t] = 0.5 * y[t - 1] + rng.standard_normal(2)
    >>> model = VARX(1).fit(y)
    >>> bool(np.all(np.abs(model.A_[0] - 0.5 * np.eye(2)) < 4 * model.stderr_A_[0]))
    True
    >>> model.n_params_
    4
    """

    def __init__(
        self,
        na: int,
        nb: int = 0,
        nk: int = 0,
        *,
        trend: str = "n",
        huber_c: float | None = None,
        rank_tol: float = 1e-10,
    ) -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.trend = trend
        self.huber_c = huber_c
        self.rank_tol = rank_tol

    # ------------------------------------------------------------------ helpers
    def _check_params(self) -> tuple[int, int, int]:
        owner = type(self).__name__
        na = check_order(self.na, "na", owner=owner)
        nb = check_order(self.nb, "nb", owner=owner)
        nk = check_order(self.nk, "nk", owner=owner)
        check_option(self.trend, "trend", _TRENDS, owner=owner)
        if na + nb == 0:
            raise IdentificationError(
                f"{owner}(na=0, nb=0) has no regressor; set na >= 1 or nb >= 1"
            )
        return na, nb, nk

    @property
    def _lags(self) -> tuple[list[int], list[int], int]:
        na, nb, nk = int(self.na), int(self.nb), int(self.nk)
        return list(range(1, na + 1)), list(range(nk, nk + nb)), max_lag(na, nb, nk)

    def _check_fitted(self) -> None:
        check_is_fitted(self, "A_")

    def _theta(self) -> np.ndarray:
        """Stacked coefficients ``Theta`` (k, m), ``Y = Phi Theta``, in regressor order."""
        self._check_fitted()
        m = self.n_outputs_
        parts = [self.A_.transpose(0, 2, 1).reshape(-1, m)]
        parts.append(self.B_.transpose(0, 2, 1).reshape(-1, m))
        if self.trend == "c":
            parts.append(self.c_[None, :])
        return np.concatenate(parts, axis=0)

    # ------------------------------------------------------------------ fit
    def fit(
        self,
        data: Flight | Sequence[Flight] | np.ndarray,
        u: np.ndarray | None = None,
        method: str = "ols",
        weights: np.ndarray | Sequence[np.ndarray] | None = None,
    ) -> VARX:
        r"""Estimate the model by OLS or WLS.

        Parameters
        ----------
        data : Flight, list of Flight, or array_like of shape (N, m)
            Estimation data. A list of flights is stacked without any regressor row
            straddling two flights.
        u : array_like of shape (N, n), optional
            Inputs when ``data`` is an array (motor commands, any unit).
        method : {"ols", "wls"}, default="ols"
            Least squares, or weighted least squares minimising
            :math:`\sum_t w[t] \lVert e[t] \rVert^2`.
        weights : array_like of shape (N,) or list of arrays, optional
            Per-sample weights (>= 0) for ``method="wls"``, one per sample of the data
            (per flight for a list); the start-up samples' weights are ignored. With
            ``method="wls"`` and no weights, a two-stage robust fit is made: OLS, then
            Huber weights :math:`w[t] = \min(1, c / \delta[t])` from the Mahalanobis
            distance :math:`\delta[t] = \sqrt{e[t]^T \Sigma^{-1} e[t]}` of each residual,
            then WLS.

        Returns
        -------
        VARX
            ``self``, fitted.

        Raises
        ------
        IdentificationError
            Bad orders, constant input channel, rank-deficient regressor, too few
            samples for the order (the message says how many are needed), non-finite
            values, or flights with different channels.
        """
        self._check_params()
        method = check_option(method, "method", _METHODS, owner="VARX.fit")
        segs = as_segments(data, u, owner="VARX.fit")
        fit_data(self, segs, method, weights)
        self._record_fitted_on(data)
        return self

    def fit_folds(
        self,
        flights: Sequence[Flight] | Sequence[np.ndarray],
        groups: Sequence[Hashable] | None = None,
        *,
        train: Sequence[Sequence[int]] | None = None,
        method: str = "ols",
        weights: Sequence[np.ndarray] | None = None,
        u: Sequence[np.ndarray] | None = None,
    ) -> list[VARX]:
        r"""Fit one model per fold (leave one flight or group out), sharing the work.

        Each fold's model equals ``clone(self).fit([flights[i] for i in fold])``, but
        the regressor of every flight is built and factorised once: with the per-flight
        factors :math:`R_f` of :math:`[\Phi_f \; Y_f]`, a fold needs only the QR of the
        stacked :math:`R_f` of its flights (TSQR identity, see Notes), then its
        residuals.

        Parameters
        ----------
        flights : list of Flight, or list of array_like of shape (N_f, m)
            All flights (every fold trains on a subset of them).
        groups : sequence of hashable, optional
            A label per flight; one fold per distinct label, in order of first
            appearance, training on the flights of every other label. Default: each
            flight its own group (leave-one-flight-out, fold ``i`` leaves flight ``i``
            out).
        train : sequence of sequences of int, optional
            Instead of ``groups``: the training flights (indices into ``flights``) of
            each fold, e.g. the healthy flights of each fold of an assessment.
        method : {"ols", "wls"}, default="ols"
            As for :meth:`fit`.
        weights : list of array_like, optional
            Per-sample weights for ``method="wls"``, one array per flight (as for
            :meth:`fit`); each fold normalises its own rows' weights to mean 1, as a
            fresh fit would.
        u : list of array_like, optional
            Inputs per flight when ``flights`` are arrays.

        Returns
        -------
        list of VARX
            Fitted copies of this (unfitted) estimator, one per fold, in fold order;
            ``self`` is left unchanged.

        Raises
        ------
        IdentificationError
            As :meth:`fit`, for any fold; and for ``groups`` with a single label, a
            ``train`` index out of range, or both ``groups`` and ``train``.

        Notes
        -----
        The R factor of a stack of row blocks is the R factor of the stack of the
        blocks' R factors (Demmel et al., SIAM J. Sci. Comput. 34(1), 2012), so
        :math:`\mathrm{qr}([R_f]_{f \in \text{fold}})` gives the fold's coefficients,
        residual covariance and standard errors exactly (to rounding). Cost: one
        factorisation of all the data (:math:`O(N k^2)`), a QR of :math:`F` stacked
        factors per fold (:math:`O(F k^3)`), and one pass over the data for the residuals
        of every fold (each regressor block multiplied by the coefficients of all the
        folds holding its flight), against :math:`O(N k^2)` per fold for refitting.
        With weights, the factors of the weighted rows are cached and rescaled by each
        fold's mean weight. Choice: the two-stage robust fit
        (``method="wls"``, no weights) reuses the cached OLS factor for its first stage;
        its second stage depends on the fold's Huber weights and is refactorised per
        fold.

        Examples
        --------
        >>> import numpy as np
        >>> from sysid import VARX
        >>> rng = np.random.default_rng(0)
        >>> ys = [rng.standard_normal((500, 2)) for _ in range(3)]
        >>> models = VARX(2).fit_folds(ys)       # models[i]: fitted without ys[i]
        >>> fresh = VARX(2).fit([ys[1], ys[2]])
        >>> bool(abs(models[0].A_ - fresh.A_).max() < 1e-10)
        True
        """
        self._check_params()
        method = check_option(method, "method", _METHODS, owner="VARX.fit_folds")
        models = fit_folds(self, flights, groups, train, method, weights, u)
        flights = list(flights)
        for model, idx in zip(models, _fold_sets(len(flights), groups, train)):
            model._record_fitted_on([flights[i] for i in idx])
        return models

    # ------------------------------------------------------------------ filtering
    def residuals(self, data: Flight | np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        r"""One-step-ahead prediction errors of one flight.

        .. math:: e[t] = y[t] - \hat y[t \mid t-1], \qquad t = p, \dots, N - 1

        Parameters
        ----------
        data : Flight or array_like of shape (N, m)
            One flight (or outputs).
        u : array_like of shape (N, n), optional
            Inputs when ``data`` is an array.

        Returns
        -------
        ndarray of shape (N - p, m)
            Residuals, ``p = max_lag_``, in the units of y.
        """
        segs = one_segment(self, data, u, "VARX.residuals")
        return _stacked_residuals(self, segs, self._theta(), owner="residuals")

    def residuals_batch(self, Y: np.ndarray, U: np.ndarray | None = None) -> np.ndarray:
        r"""One-step-ahead prediction errors of a batch of equal-length windows, vectorised.

        .. math::

            e_w[t] = y_w[t] - \sum_i A_i y_w[t-i] - \sum_i B_i u_w[t-i-n_k] - c,
            \qquad t = p, \dots, L - 1

        Parameters
        ----------
        Y : array_like of shape (W, L, m)
            Outputs of W windows of L samples (e.g. ``Flight.window_array(...).y``).
        U : array_like of shape (W, L, n), optional
            Inputs of the same windows (may be None for a model with nb = 0).

        Returns
        -------
        ndarray of shape (W, L - p, m)
            Residuals per window.

        Raises
        ------
        IdentificationError
            If shapes disagree with the model or windows are not longer than ``p``.
        """
        return _predict.residuals_batch(self, Y, U)

    def predict(
        self, data: Flight | np.ndarray, u: np.ndarray | None = None, horizon: int = 1
    ) -> np.ndarray:
        r"""``horizon``-step-ahead predictions of one flight.

        .. math::

            \hat y[t \mid t-h] = \sum_{i=1}^{n_a} A_i\, \tilde y_{h-i}[t-i]
            + \sum_i B_i u[t-i-n_k] + c, \quad
            \tilde y_s[\tau] = \hat y[\tau \mid \tau - s] \text{ if } s > 0
            \text{ else } y[\tau]

        Parameters
        ----------
        data : Flight or array_like of shape (N, m)
            One flight (or outputs).
        u : array_like of shape (N, n), optional
            Inputs when ``data`` is an array (known over the horizon).
        horizon : int, default=1
            Prediction horizon h in samples, >= 1.

        Returns
        -------
        ndarray of shape (N - p - h + 1, m)
            Predictions of ``y[t]`` for ``t = p + h - 1 .. N - 1``; with h = 1 this is
            ``y[p:] - residuals(data)``.
        """
        return _predict.predict(self, data, u, horizon)

    def simulate(
        self,
        u: Flight | np.ndarray | int,
        e: np.ndarray | None = None,
        seed: int | None = None,
    ) -> np.ndarray:
        r"""Simulate the model from zero initial conditions.

        .. math:: y[t] = \sum_i A_i y[t-i] + \sum_i B_i u[t-i-n_k] + c + e[t]

        with ``y`` and ``u`` zero before ``t = 0``.

        Parameters
        ----------
        u : Flight, array_like of shape (N, n), or int
            Input sequence (a flight's ``u``); an int N for a model without inputs.
        e : array_like of shape (N, m), optional
            Innovations; default draws :math:`N(0, \Sigma)` with ``sigma_``.
        seed : int, optional
            Seed of ``np.random.default_rng`` for the drawn innovations.

        Returns
        -------
        ndarray of shape (N, m)
            Simulated outputs.
        """
        return _predict.simulate(self, u, e, seed)

    # ------------------------------------------------------------------ reading
    def summary(self) -> Summary:
        """A text summary: orders, sizes, criteria, Sigma and coefficients with standard
        errors. Identical inputs give identical text."""
        return varx_summary(self)

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Save to ``path`` (JSON) and a ``.npz`` beside it; see :func:`sysid.save_model`.

        Returns the JSON path.
        """
        from ._persist import save_model

        return save_model(self, path)

    @classmethod
    def load(cls, path: str | Path) -> VARX:
        """Load a model written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If a file is missing, of another schema version, or tampered with.
        """
        from ._persist import load_model

        return load_model(path, cls=cls)

    # ------------------------------------------------------------------ provenance
    def _record_fitted_on(self, data: Any) -> None:
        """Set ``y_units_``, ``u_units_`` and ``fitted_on_`` from the estimation data."""
        if isinstance(data, Flight):
            data = [data]
        flights = (
            list(data)
            if isinstance(data, list | tuple) and all(isinstance(f, Flight) for f in data)
            else []
        )
        rec = fitted_on(flights)
        m, n = int(self.n_outputs_), int(self.n_inputs_)
        self.y_units_ = rec.pop("y_units") or [""] * m
        self.u_units_ = rec.pop("u_units") or [""] * n
        self.fitted_on_ = rec

    def check_flight(
        self, flight: Flight | Windows, channel_map: Mapping[str, str] | None = None
    ) -> Flight | Windows:
        """Check that a flight matches what the model was fitted on; reorder it by name.

        Channels are matched by name (``y_names_``, ``u_names_``): a permutation is
        reordered to the model's order; a missing or unknown channel, another motor
        count, a sample rate more than 0.1 % off ``fs_``, other units, another airframe
        or another input normalisation (``fitted_on_``) is refused. Every detector's
        decisions and :func:`detect.monitor` go through this check.

        Parameters
        ----------
        flight : Flight or Windows
            The flight (or window batch) to apply the model to.
        channel_map : mapping of str to str, optional
            ``{flight channel name: model channel name}``, applied first.

        Returns
        -------
        Flight or Windows
            ``flight`` itself when it already matches in order, else a reordered copy.

        Raises
        ------
        FlightDataError
            One line naming the difference and what to do.
        NotFittedError
            If the model is not fitted.

        Examples
        --------
        >>> import numpy as np
        >>> from flightdata import Flight
        >>> rng = np.random.default_rng(0)
        >>> f = Flight(np.arange(500) / 10, rng.standard_normal((500, 2)),
        ...            rng.standard_normal((500, 2)), y_names=["p", "q"], u_names=["m1", "m2"])
        >>> model = VARX(1, 1).fit(f)
        >>> model.check_flight(f.select(u=["m2", "m1"])).u_names
        ['m1', 'm2']
        """
        self._check_fitted()
        return check_flight(self, flight, channel_map)
