"""Statistical fault identification with one VARX per health class."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flightdata import FAULT, HEALTHY, DetectionError, FDIError, Flight, Windows

from ._base import Decision, as_windows, check_flights
from ._chi2 import ChiSquareDetector
from ._threshold import THRESHOLD_KINDS, ResidualDetector, atomic_fit, residuals_in_chunks
from ._validation import check_alpha, check_model, check_option, check_windows_for_model

__all__ = ["MultipleModelDetector"]


def _varying_inputs(flights: Sequence[Flight]) -> list[int]:
    """Input columns that vary somewhere in a class's flights (a stuck motor does not)."""
    lo = np.min([f.u.min(axis=0) for f in flights], axis=0)
    hi = np.max([f.u.max(axis=0) for f in flights], axis=0)
    scale = np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1e-300)
    return [int(j) for j in np.flatnonzero(hi - lo > 1e-12 * scale)]


def _take_inputs(w: Windows, cols: list[int]) -> Windows:
    """The windows with only the input columns ``cols`` (all of them: the batch itself)."""
    if len(cols) == w.u.shape[2]:
        return w
    return Windows(
        y=w.y,
        u=w.u[:, :, cols],
        t_start=w.t_start,
        t_end=w.t_end,
        fs=w.fs,
        y_names=w.y_names,
        u_names=[w.u_names[j] for j in cols],
        labels=w.labels,
        flight=w.flight,
    )


def _faulty_part(f: Flight) -> Flight:
    """The samples of a faulty flight from its fault onset on (all of it without one)."""
    onset = f.meta.get("fault_onset_s")
    return f if onset is None else f.slice_time(float(onset), None)


class MultipleModelDetector(ResidualDetector):
    r"""Fault identification by a bank of VARX models, one per health class.

    In the baseline phase (:meth:`fit`) a VARX with the healthy model's orders is fitted
    to the training flights of each fault class; the given healthy model is the
    ``"healthy"`` member. A window's residuals :math:`e^{(c)}_t` under each model give
    the Gaussian log-likelihood

    .. math::

        \ell_c = -\frac{1}{2} \sum_{t} e^{(c)\top}_t \Sigma_c^{-1} e^{(c)}_t
                 - \frac{N}{2} \ln\det(2 \pi \Sigma_c)

    (the model with the lowest residual determinant wins when the quadratic terms are
    alike). The healthy model's chi-square test (``mode="nis"``) is the gate: a window
    that passes it is ``"healthy"``; one that fails it is assigned to the fault class
    with the highest :math:`\ell_c`.

    Parameters
    ----------
    model : sysid.VARX
        The healthy model. Fitted: used as it is. Unfitted (e.g. ``VARX(4, 4, 0)``):
        fitted by :meth:`fit` on the healthy flights (the rule of every model-based
        detector, :func:`detect._base.fitted_model`).
        Its class and orders are reused for every fault class (``get_params``).
    alpha : float, default=0.05
        Significance level of the healthy chi-square gate, in (0, 1).
    gate : bool, default=True
        ``False`` assigns every window to the class of highest likelihood, healthy
        included (no test).
    threshold : {"empirical", "theoretical"}, default="theoretical"
        Threshold of the gate, as in :class:`ChiSquareDetector`.
    window_s : float, default=1.0
        Calibration window length of the gate, in seconds.
    step_s : float, optional
        Calibration window step in seconds; default ``window_s``.

    Attributes
    ----------
    model_ : sysid.VARX
        The fitted healthy model used at decision time (``model`` or its fitted clone).
    classes_ : list of str
        ``"healthy"`` then the fault labels, sorted.
    models_ : dict of str to VARX
        One fitted model per class.
    gate_ : ChiSquareDetector
        The fitted healthy gate.
    input_columns_ : dict of str to list of int
        Input columns each class model uses (all but the constant ones).
    log_det_ : dict of str to float
        :math:`\ln\det(2\pi\Sigma_c)` per class.

    Notes
    -----
    Why its detection equals chi-square's: with ``gate=True`` (the default) the
    healthy-versus-fault decision **is** the healthy model's chi-square test
    (``ChiSquareDetector(model, alpha, mode="nis", threshold=...)``, the attribute
    ``gate_``, same windows, same threshold); the bank of class models only names the
    fault of a window the gate already failed. So detection rate, false alarms and missed
    detections equal the ``chi2`` detector's by construction, and only the identification
    (which fault) is new. ``gate=False`` decides healthy versus fault by the likelihoods
    as well, and then detection differs from chi-square's.

    Choice: an input that is constant over a class's data (a stuck or cut motor's output)
    is dropped from that class's model, whose regressor would otherwise be rank deficient
    (the constant's lags are collinear); the class model explains the outputs with the
    other inputs (``input_columns_``), and its windows are filtered with those only.

    Choice: each faulty flight contributes only its samples from ``meta["fault_onset_s"]``
    on; classes are the faulty flights' labels. Equal priors: ``score`` is the posterior
    probability of the decided class among those compared (fault classes after the
    gate, all classes without it). ``extras["log_likelihoods"]`` holds every
    :math:`\ell_c`.

    References
    ----------
    Dutta et al., rotor fault detection and identification on multicopters (method A of
    DESIGN.md): one healthy VARX, faults identified from its residuals. R. Isermann,
    *Fault-Diagnosis Systems*, Springer, 2006, ch. 10 (parameter and model banks).
    """

    def __init__(
        self,
        model: Any,
        alpha: float = 0.05,
        *,
        gate: bool = True,
        threshold: str = "theoretical",
        window_s: float = 1.0,
        step_s: float | None = None,
    ) -> None:
        self.model = model
        self.alpha = alpha
        self.gate = gate
        self.threshold = threshold
        self.window_s = window_s
        self.step_s = step_s

    @atomic_fit
    def fit(
        self,
        healthy_flights: Sequence[Flight] | None,
        faulty_flights: Sequence[Flight] | None = None,
    ) -> MultipleModelDetector:
        """Fit one VARX per fault class and the healthy gate; returns ``self``.

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights for the gate's threshold (needed for ``"empirical"``).
        faulty_flights : sequence of Flight
            Labelled faulty flights, at least one per fault class.

        Raises
        ------
        DetectionError
            If no faulty flight is labelled, or a class model cannot be fitted (the
            message names the class).
        """
        owner = type(self).__name__
        check_alpha(self.alpha, owner=owner)
        check_option(self.threshold, "threshold", THRESHOLD_KINDS, owner=owner)
        self._setup_model(healthy_flights)
        faulty = check_flights(faulty_flights, "faulty_flights")
        by_class: dict[str, list[Flight]] = {}
        for f in faulty:
            if f.label in (None, HEALTHY):
                raise DetectionError(
                    f"{owner}: faulty flight {f.name!r} has label {f.label!r}; every faulty "
                    "flight needs its fault label (e.g. 'rotor1')"
                )
            by_class.setdefault(f.label, []).append(_faulty_part(f))
        self.gate_ = ChiSquareDetector(
            self.model_,
            self.alpha,
            mode="nis",
            threshold=self.threshold,
            window_s=self.window_s,
            step_s=self.step_s,
        ).fit(healthy_flights)
        self.models_ = {HEALTHY: self.model_}
        self.input_columns_ = {HEALTHY: list(range(self.n_inputs_))}
        for label in sorted(by_class):
            est = type(self.model)(**self.model.get_params(deep=False))
            cols = _varying_inputs(by_class[label])
            self.input_columns_[label] = cols
            names = [by_class[label][0].u_names[j] for j in cols]
            try:
                est.fit([f.select(u=names) for f in by_class[label]])
            except FDIError as exc:
                raise DetectionError(
                    f"{owner}: the VARX of class {label!r} cannot be fitted from its "
                    f"{len(by_class[label])} flight(s): {exc}"
                ) from exc
            check_model(est, owner)
            self.models_[label] = est
        self.classes_ = [HEALTHY, *sorted(by_class)]
        self.log_det_ = {}
        self._inv = {}
        for label, est in self.models_.items():
            sig = np.asarray(est.sigma_, dtype=np.float64)
            sig = 0.5 * (sig + sig.T)
            self.log_det_[label] = float(np.linalg.slogdet(2.0 * np.pi * sig)[1])
            self._inv[label] = np.linalg.inv(sig)
        return self

    def log_likelihoods(self, windows: Windows) -> np.ndarray:
        """Gaussian log-likelihood of every window under every class model.

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Equal-length windows with the model's channels (matched by name).

        Returns
        -------
        ndarray of shape (W, C)
            Columns in the order of ``classes_``.
        """
        windows = self.check_flight(as_windows(windows))
        out = np.empty((len(windows), len(self.classes_)))
        for j, label in enumerate(self.classes_):
            est = self.models_[label]
            w = _take_inputs(windows, self.input_columns_[label])
            check_windows_for_model(w, est, type(self).__name__)
            E = residuals_in_chunks(est, w)
            quad = np.einsum("wti,ij,wtj->w", E, self._inv[label], E)
            # l_c = -1/2 sum_t e' Sigma_c^-1 e - N/2 ln det(2 pi Sigma_c)
            out[:, j] = -0.5 * quad - 0.5 * E.shape[1] * self.log_det_[label]
        return out

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        gate = self.gate_._decide_windows(windows)
        ll = self.log_likelihoods(windows)
        faults = self.classes_[1:]
        out = []
        for i, g in enumerate(gate):
            if self.gate and not g.is_fault:
                label, cand = HEALTHY, np.arange(len(self.classes_))
            elif self.gate:
                cand = np.arange(1, len(self.classes_))
                label = self.classes_[int(cand[np.argmax(ll[i, cand])])] if faults else FAULT
            else:
                cand = np.arange(len(self.classes_))
                label = self.classes_[int(np.argmax(ll[i]))]
            z = ll[i, cand] - ll[i, cand].max()
            post = np.exp(z) / np.exp(z).sum()
            names = [self.classes_[c] for c in cand]
            score = float(post[names.index(label)]) if label in names else float("nan")
            out.append(
                Decision(
                    label,
                    g.statistic,
                    g.threshold,
                    g.p_value,
                    score,
                    extras={
                        "log_likelihoods": dict(zip(self.classes_, ll[i].tolist())),
                        "gate": g.label,
                    },
                )
            )
        return out
