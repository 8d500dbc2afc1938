"""The improved TSNN recipe as a detector: inputs on the actuator range, moments beside the
correlations, no cross-fitting (the recipe of ``studies/tsnn_real_and_sim.py``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flightdata import Flight, Windows
from flightdata._modelfile import AnyJSON

from ._base import as_windows, check_flights, check_is_fitted, is_fitted_model
from ._motor_inputs import input_range
from ._tsnn import TSNNDetector

__all__ = ["TSNNImprovedDetector", "scale_inputs"]


def scale_inputs(u: np.ndarray, scale: tuple[float, float] | None) -> np.ndarray:
    """Inputs as fractions of the actuator range ``(low, high)``, channel by channel
    (no mixing); unchanged when the range is unknown."""
    u = np.asarray(u, dtype=np.float64)
    if scale is None:
        return u
    lo, hi = scale
    return (u - lo) / (hi - lo)


def _scaled_flight(f: Flight) -> Flight:
    return f.replace(u=scale_inputs(f.u, input_range(f.meta, f.u_names)))


class TSNNImprovedDetector(TSNNDetector):
    r"""The TSNN of :class:`TSNNDetector` on inputs normalised to the actuator range.

    Every input is mapped to ``(u - low) / (high - low)`` with the log's actuator range
    (ArduPilot ``MOT_PWM_MIN/MAX`` or ``RC3_MIN/MAX``; Crazyflie 0..65535), so that
    sessions logged with other ranges (the 25 mm ArduPilot flights after an RC
    recalibration) give comparable input moments. The registry entry ``tsnn_improved``
    fixes the rest of the recipe: ``extra="moments_all"`` (window mean and log-variance of
    every residual and input beside the correlations) and ``cross_fit=False``.

    Parameters
    ----------
    See :class:`TSNNDetector`; the parameters are the same.

    Attributes
    ----------
    scale_ : (float, float) or None
        Actuator range of the first training flight (used for windows that carry no
        flight metadata).

    Notes
    -----
    Choice: the inputs are normalised when the detector estimates the healthy model
    itself (``model`` unfitted: it is fitted on the normalised healthy flights). A fitted
    ``model`` is used as it is (the project's rule), on inputs in the units it was fitted
    on, so nothing is normalised then: fit it on normalised flights to get the whole
    recipe.
    """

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
        self.scale_ = input_range(first.meta, first.u_names) if normalise else None
        return self

    # ------------------------------------------------------------------ files
    _schema = "multirotor-fdi/tsnn-improved-detector"

    def _extra_state(self) -> dict[str, Any]:
        return {"scale": None if self.scale_ is None else [float(v) for v in self.scale_]}

    @classmethod
    def _extra_spec(cls) -> dict[str, Any]:
        return {"scale": AnyJSON()}

    def _set_extra_state(self, doc: dict[str, Any], mf: Any) -> None:
        scale = doc["scale"]
        ok = scale is None or (
            isinstance(scale, list)
            and len(scale) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in scale)
            and np.isfinite(scale).all()
            and scale[0] < scale[1]
        )
        if not ok:
            raise mf.error(
                f"field 'scale' must be null or [low, high] with low < high, got {scale!r}"
            )
        self.scale_ = None if scale is None else (float(scale[0]), float(scale[1]))

    def predict_proba(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """Class probabilities of windows whose inputs are normalised first (when the
        detector estimated its model on normalised inputs)."""
        check_is_fitted(self)
        w = as_windows(windows)
        if self.scale_ is None:  # a given model, or no known actuator range
            return super().predict_proba(w)
        meta: Any = None if w.flight is None else w.flight.meta
        scale = self.scale_ if meta is None else input_range(meta, w.u_names)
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
