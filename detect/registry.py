"""The one table of detector names: config/CLI name -> detector class and fixed parameters.

``fdi assess`` (the ``detectors`` table of a config), ``fdi monitor --detector`` and the
docs read this table, and nothing else. A name not in it is refused with the sorted list
of known names (as :func:`pywt.threshold` does for its modes).

Every detector that filters windows through the healthy VARX takes it as its first
parameter, ``model``; ``needs_model`` says which do, so the runner never guesses from a
constructor signature. The rule for that model is the same for all of them: a fitted
:class:`sysid.VARX` is used as it is; an unfitted one is fitted in ``fit`` on the healthy
flights, as a clone, before anything else (:func:`detect._base.fitted_model`; TSNN's
cross-fitting then refits clones of it per training flight). The model used at decision
time is the detector's ``model_``, and every decision matches the window's channels to it
by name (:meth:`detect.Detector.check_flight`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flightdata import ConfigError

from ._base import Detector
from ._chi2 import ChiSquareDetector
from ._cusum import CUSUMDetector
from ._kalman import KalmanInnovationDetector
from ._motor_balance import MotorBalanceDetector
from ._multiple_model import MultipleModelDetector
from ._sprt import SPRTDetector
from ._tsnn import TSNNDetector
from ._tsnn_improved import TSNNImprovedDetector
from ._wavelet import BPDetector, WaveletLSTMDetector
from ._window_features import WindowFeaturesDetector
from ._window_stats import WindowStatsDetector

__all__ = ["BASELINE", "DETECTORS", "KINDS", "DetectorType", "get"]

#: The kinds of detector: the baseline needs neither a model nor fault labels; statistical
#: tests are calibrated on healthy flights only; learned detectors need labelled flights.
KINDS = ("baseline", "learned", "statistical")


@dataclass(frozen=True)
class DetectorType:
    """One entry of the detector registry.

    Attributes
    ----------
    cls : type[Detector]
        The class that implements it.
    kind : {"baseline", "learned", "statistical"}
        See :data:`KINDS`.
    description : str
        One line for reports, ``--help`` and the docs.
    needs_model : bool
        Whether the class takes the healthy VARX as its first parameter ``model``.
    fixed : Mapping[str, Any]
        Parameters this entry always passes (e.g. the ablation's feature set).
    defaults : Mapping[str, Any]
        Parameters this entry passes unless the caller gives any of them or any of
        ``yields_to`` (e.g. ``window_features`` chooses its blocks by inner
        cross-validation unless ``features`` are given).
    yields_to : tuple of str
        Parameters whose presence drops :attr:`defaults`.
    """

    cls: type[Detector]
    kind: str
    description: str
    needs_model: bool
    fixed: Mapping[str, Any] = field(default_factory=dict)
    defaults: Mapping[str, Any] = field(default_factory=dict)
    yields_to: tuple[str, ...] = ()

    @property
    def class_name(self) -> str:
        """Name of the class in :mod:`detect`, e.g. ``"ChiSquareDetector"``."""
        return self.cls.__name__

    def build(self, model: Any = None, /, **params: Any) -> Detector:
        """An instance with ``params`` plus the entry's fixed parameters.

        Parameters
        ----------
        model : sysid.VARX, optional
            The healthy model, passed first when :attr:`needs_model`.
        **params
            Constructor parameters; a fixed parameter cannot be overridden.
        """
        clash = sorted(set(params) & set(self.fixed))
        if clash:
            raise ConfigError(
                f"parameter {clash[0]!r} is fixed to {self.fixed[clash[0]]!r} by this "
                f"registry entry ({self.description}); remove it"
            )
        given = set(params)
        keep = not given & (set(self.defaults) | set(self.yields_to))
        kw = {**(self.defaults if keep else {}), **params, **self.fixed}
        if self.needs_model:
            return self.cls(model, **kw)
        return self.cls(**kw)


#: Config and CLI names of the detectors.
DETECTORS: dict[str, DetectorType] = {
    "window_stats": DetectorType(
        WindowStatsDetector,
        "baseline",
        "plain window statistics (mean, std) baseline",
        needs_model=False,
    ),
    "chi2": DetectorType(
        ChiSquareDetector, "statistical", "chi-square test on residuals", needs_model=True
    ),
    "chi2_mean": DetectorType(
        ChiSquareDetector,
        "statistical",
        "chi-square test on the window mean of the residuals",
        needs_model=True,
        fixed={"mode": "mean"},
    ),
    "sprt": DetectorType(
        SPRTDetector, "statistical", "sequential probability ratio test", needs_model=True
    ),
    "cusum": DetectorType(
        CUSUMDetector, "statistical", "CUSUM on residual statistic", needs_model=True
    ),
    "kalman": DetectorType(
        KalmanInnovationDetector,
        "statistical",
        "Kalman-filter innovation test",
        needs_model=True,
    ),
    "multiple_model": DetectorType(
        MultipleModelDetector,
        "statistical",
        "multiple-model identification",
        needs_model=True,
    ),
    "motor_balance": DetectorType(
        MotorBalanceDetector,
        "statistical",
        "Hotelling T2 on the motor-command trim pattern; rotor from the mixer",
        needs_model=False,
    ),
    "tsnn": DetectorType(
        TSNNDetector,
        "learned",
        "time-series assisted neural network (residual CCF)",
        needs_model=True,
    ),
    "tsnn_signal": DetectorType(
        TSNNDetector,
        "learned",
        "ablation: the same network on cross-correlations of the measured signals",
        needs_model=True,
        fixed={"features": "signal"},
    ),
    "tsnn_improved": DetectorType(
        TSNNImprovedDetector,
        "learned",
        "TSNN on normalised inputs, residual and input moments, no cross-fitting; decides "
        "on the mean probability of the last window_s/step_s windows",
        needs_model=True,
        fixed={"extra": "moments_all", "cross_fit": False},
    ),
    "window_features": DetectorType(
        WindowFeaturesDetector,
        "learned",
        "motor trims, collective, command activity (and, by inner cross-validation over "
        "the training logs, gyro-increment spread and a k-window mean) into an MLP",
        needs_model=False,
        defaults={"select": "inner_cv"},
        yields_to=("features", "persist_windows", "candidates"),
    ),
    "wavelet_lstm": DetectorType(
        WaveletLSTMDetector,
        "learned",
        "wavelet-packet std features + LSTM",
        needs_model=False,
    ),
    "bp": DetectorType(
        BPDetector,
        "learned",
        "wavelet-packet std features + BP network",
        needs_model=False,
    ),
}

#: The baseline that every dataset runs, whether listed or not.
BASELINE = "window_stats"


def get(name: str) -> DetectorType:
    """The registry entry called ``name``.

    Raises
    ------
    ConfigError
        If there is no such detector; the message lists the known names, sorted.
    """
    try:
        return DETECTORS[name]
    except KeyError:
        raise ConfigError(
            f"unknown detector {name!r}; the detectors are {sorted(DETECTORS)}"
        ) from None
