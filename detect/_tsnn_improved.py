"""The improved TSNN recipe as a detector: inputs on the actuator range, moments beside the
correlations, no cross-fitting (the recipe of ``studies/tsnn_real_and_sim.py``), and a
decision on the mean class probability of the last windows (:mod:`detect._persistence`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flightdata import Flight, FlightDataError, Windows
from flightdata._modelfile import AnyJSON

from ._base import Decision, as_windows, check_flights, check_is_fitted, is_fitted_model
from ._motor_inputs import input_range
from ._persistence import moving_mean_scores, persistence_windows
from ._tsnn import TSNNDetector

__all__ = ["TSNNImprovedDetector", "scale_inputs"]


def scale_inputs(u: np.ndarray, scale: tuple[Any, Any] | None) -> np.ndarray:
    """Inputs as ``(u - offset) / scale`` (per channel or one pair for all); unchanged
    when ``scale`` is None."""
    u = np.asarray(u, dtype=np.float64)
    if scale is None:
        return u
    offset, width = (np.asarray(v, dtype=np.float64) for v in scale)
    return (u - offset) / width


def _input_scale(f: Flight) -> tuple[Any, Any] | None:
    """``(offset, scale)`` that puts a flight's inputs on 0..1: ``Flight.normalised()``'s
    record (readers' ``meta["input_range"]``), else the range of
    :func:`detect._motor_inputs.input_range`; ``(0, 1)`` for a normalised flight."""
    n = len(f.u_names)
    if f.meta.get("input_normalisation"):
        return ((0.0,) * n, (1.0,) * n)
    try:
        ch = f.normalised().meta["input_normalisation"]["channels"]
    except FlightDataError:
        rng = input_range(f.meta, f.u_names)
        return None if rng is None else ((rng[0],) * n, (rng[1] - rng[0],) * n)
    return (
        tuple(float(ch[c]["offset"]) for c in f.u_names),
        tuple(float(ch[c]["scale"]) for c in f.u_names),
    )


def _scaled_flight(f: Flight) -> Flight:
    return f.replace(u=scale_inputs(f.u, _input_scale(f)))


class TSNNImprovedDetector(TSNNDetector):
    r"""The TSNN of :class:`TSNNDetector` on inputs normalised to the actuator range, deciding
    on the evidence of the last ``persist_windows`` windows.

    Every input is put on 0..1 (signed commands on -1..1) as ``Flight.normalised()`` does,
    from the readers' actuator ranges (ArduPilot ``MOT_PWM_MIN/MAX`` or ``RC3_MIN/MAX``;
    Crazyflie 0..65535 and +-32767), so that
    sessions logged with other ranges (the 25 mm ArduPilot flights after an RC
    recalibration) give comparable input moments. The registry entry ``tsnn_improved``
    fixes the rest of the recipe: ``extra="moments_all"`` (window mean and log-variance of
    every residual and input beside the correlations) and ``cross_fit=False``.

    Each window's class probabilities :math:`p_t` (the network's outputs, as
    :meth:`predict_proba` returns them) are averaged over the last :math:`k` windows of the
    flight, :math:`\bar p_t = \frac{1}{n_t}\sum_{j=t-n_t+1}^{t} p_j`, :math:`n_t = \min(k, t)`
    (:func:`detect._persistence.moving_mean_scores`), and the decision is
    :math:`\arg\max_c \bar p_{t,c}` (ties to ``"healthy"``). A propeller does not heal in
    flight, while the trim it causes hides during a climb or a descent for a few windows;
    the mean keeps the fault through them and drops short false alarms. It adds
    :math:`\lfloor k/2 \rfloor` windows of delay after a change of class
    (:func:`detect._persistence.added_delay_windows`; 5 s for 10 s windows stepped 1 s).

    Parameters
    ----------
    persist_windows : int or "auto", default="auto"
        :math:`k`, windows per decision (1: each window alone). ``"auto"``:
        ``round(window_s / step_s)``, the windows that overlap the newest one (10 for
        10 s windows stepped 1 s, 1 for windows that do not overlap); see
        :func:`detect._persistence.persistence_windows`.
    **others
        See :class:`TSNNDetector`; the other parameters are the same.

    Attributes
    ----------
    scale_ : (tuple of float, tuple of float) or None
        Per-channel ``(offset, scale)`` of the first training flight (used for windows
        that carry no flight); None when nothing is normalised.
    persist_windows_ : int
        :math:`k` in use.
    sequential : bool
        True when :math:`k > 1`: decisions depend on the earlier windows of the flight
        since :meth:`reset` (``fdi monitor`` and ``fdi assess`` reset at each flight).

    Notes
    -----
    Measured in ``studies/motor_balance_real.py`` (ArduPilot quad, leave-one-log-out,
    10 s windows stepped 1 s, windows right / false alarms): the errors of single windows
    sit in runs, at the end of the 5 mm hover flights (the descent) and in the straight
    leg of the straight-line flights; k = 10 takes hover from 96.9 / 0.0 % to
    98.6 / 0.0 % and straight from 91.5 / 8.5 % to 96.5 / 6.4 % (the same for network
    seeds 0, 1, 2). A k chosen by nested leave-one-log-out inside the training folds
    comes out at 15-20 (more delay for a little more accuracy), so 10 is not a
    held-out optimum.

    Choice: k counts decided windows, so it spans ``k * step`` seconds of the stream
    the detector is fed; with ``"auto"`` it is computed from the detector's own
    ``window_s`` and ``step_s`` (decide with the step it was configured with).

    Choice: the mean of probabilities rather than a majority vote of window decisions
    (which ignores how sure each window is) or a CUSUM (which needs a drift and a
    threshold calibrated on healthy flights, and two healthy flights per regime are too
    few to calibrate it). :meth:`predict_proba` stays per window.

    Choice: the inputs are normalised when the detector estimates the healthy model
    itself (``model`` unfitted: it is fitted on the normalised healthy flights). A fitted
    ``model`` is used as it is (the project's rule), on inputs in the units it was fitted
    on, so nothing is normalised then: fit it on normalised flights to get the whole
    recipe.
    """

    def __init__(
        self,
        model: Any,
        max_lag: int = 20,
        hidden: int = 8,
        *,
        features: str = "residual",
        extra: str = "none",
        window_s: float = 1.0,
        step_s: float = 1.0,
        cross_fit: bool = True,
        model_flights: Sequence[Flight] | None = None,
        n_restarts: int = 3,
        max_iter: int = 100,
        class_weight: str | None = "balanced",
        seed: int = 0,
        persist_windows: int | str = "auto",
    ) -> None:
        super().__init__(
            model,
            max_lag,
            hidden,
            features=features,
            extra=extra,
            window_s=window_s,
            step_s=step_s,
            cross_fit=cross_fit,
            model_flights=model_flights,
            n_restarts=n_restarts,
            max_iter=max_iter,
            class_weight=class_weight,
            seed=seed,
        )
        self.persist_windows = persist_windows

    def _check_params(self) -> None:
        super()._check_params()
        self.persist_windows_ = persistence_windows(
            self.persist_windows, self.window_s, self.step_s, owner=type(self).__name__
        )

    @property
    def sequential(self) -> bool:  # type: ignore[override]
        """True when decisions average more than one window (``persist_windows_ > 1``)."""
        k = getattr(self, "persist_windows_", None)
        if k is None:
            k = persistence_windows(self.persist_windows, self.window_s, self.step_s)
        return k > 1

    def reset(self) -> TSNNImprovedDetector:
        """Forget the earlier windows of the flight (call at the start of each flight)."""
        self._history: np.ndarray | None = None
        return self

    def fit(
        self,
        healthy_flights: Sequence[Flight],
        faulty_flights: Sequence[Flight] | None = None,
    ) -> TSNNImprovedDetector:
        """Normalise the inputs of every flight (see Notes), then fit as
        :meth:`TSNNDetector.fit`."""
        raw = check_flights(healthy_flights, "healthy_flights")
        faulty = check_flights(faulty_flights, "faulty_flights", allow_empty=True)
        normalise = not is_fitted_model(self.model)
        if normalise:
            raw, faulty = [_scaled_flight(f) for f in raw], [_scaled_flight(f) for f in faulty]
        super().fit(raw, faulty)
        first = check_flights(healthy_flights, "healthy_flights")[0]
        self.scale_ = _input_scale(first) if normalise else None
        return self.reset()

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        P = self.predict_proba(windows)
        k = self.persist_windows_
        S, self._history = moving_mean_scores(P, k, getattr(self, "_history", None))
        out = []
        for p, s in zip(P, S):
            c = int(np.argmax(s))  # the first maximum: a tie goes to "healthy"
            out.append(
                Decision(
                    label=self.classes_[c],
                    statistic=float(s[c]),
                    score=float(s[c]),
                    extras={
                        "proba": dict(zip(self.classes_, map(float, s))),
                        "proba_window": dict(zip(self.classes_, map(float, p))),
                        "persist_windows": k,
                    },
                )
            )
        return out

    # ------------------------------------------------------------------ files
    _schema = "multirotor-fdi/tsnn-improved-detector"

    def _extra_state(self) -> dict[str, Any]:
        if self.scale_ is None:
            return {"scale": None}
        offset, width = self.scale_
        return {
            "scale": {"offset": [float(v) for v in offset], "scale": [float(v) for v in width]}
        }

    @classmethod
    def _extra_spec(cls) -> dict[str, Any]:
        return {"scale": AnyJSON()}

    def _set_extra_state(self, doc: dict[str, Any], mf: Any) -> None:
        scale = doc["scale"]

        def numbers(v: Any) -> bool:
            return (
                isinstance(v, list)
                and len(v) == len(self.u_names_)
                and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
                and bool(np.isfinite(v).all())
            )

        ok = scale is None or (
            isinstance(scale, dict)
            and set(scale) == {"offset", "scale"}
            and numbers(scale["offset"])
            and numbers(scale["scale"])
            and min(scale["scale"]) > 0
        )
        if not ok:
            raise mf.error(
                "field 'scale' must be null or {'offset': [...], 'scale': [...]} with one "
                f"finite number per input and positive scales, got {scale!r}"
            )
        self.scale_ = None if scale is None else (tuple(scale["offset"]), tuple(scale["scale"]))
        self.reset()

    def predict_proba(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """Class probabilities of windows whose inputs are normalised first (when the
        detector estimated its model on normalised inputs)."""
        check_is_fitted(self)
        w = as_windows(windows)
        if self.scale_ is None:  # a given model, or no known actuator range
            return super().predict_proba(w)
        scale = self.scale_ if w.flight is None else _input_scale(w.flight)
        return super().predict_proba(
            Windows(
                y=w.y,
                u=scale_inputs(w.u, scale),
                t_start=w.t_start,
                t_end=w.t_end,
                fs=w.fs,
                y_names=w.y_names,
                u_names=w.u_names,
                labels=w.labels,
                flight=w.flight,
            )
        )
