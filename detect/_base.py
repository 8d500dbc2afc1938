"""The one :class:`Detector` interface every statistical and learned detector implements.

A detector is fitted on labelled flights, then decides window by window::

    det = ChiSquareDetector(model, alpha=0.05).fit(healthy_flights)
    d = det.decide(window)            # -> Decision
    ds = det.decide_batch(windows)    # -> list[Decision], vectorised

Windows are :class:`flightdata.Flight` objects (e.g. from ``Flight.windows``) or a
:class:`flightdata.Windows` batch (from ``Flight.window_array``), which avoids building
one object per window.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator

from flightdata import HEALTHY, DetectionError, Flight, NotFittedError, Windows

__all__ = [
    "Decision",
    "Detector",
    "as_windows",
    "check_flights",
    "check_is_fitted",
    "labels_array",
    "window_lengths_match",
]


@dataclass(frozen=True)
class Decision:
    """The outcome of one detector on one window.

    Attributes
    ----------
    label : str
        ``"healthy"`` or the fault label decided.
    statistic : float
        The test statistic (statistical detectors) or the winning class score.
    threshold : float
        The value ``statistic`` is compared with (NaN when the detector has none).
    p_value : float
        P-value of the healthy hypothesis, where the detector has one, else NaN.
    score : float
        Probability or evidence for ``label`` (learned detectors), else NaN.
    extras : dict
        Detector-specific details (e.g. ``decision_samples`` for the SPRT,
        ``log_likelihoods`` for the multiple-model detector).
    """

    label: str
    statistic: float
    threshold: float = math.nan
    p_value: float = math.nan
    score: float = math.nan
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def is_fault(self) -> bool:
        """True when the decision is any fault label."""
        return self.label != HEALTHY


class Detector(BaseEstimator, ABC):
    """Base class of every detector.

    Subclasses implement ``fit`` and ``_decide_windows(windows) -> list[Decision]``;
    sequential tests (SPRT, CUSUM) also override :meth:`reset`. Constructors only store
    their parameters (scikit-learn convention), so ``get_params``/``set_params`` and the
    repr (changed parameters only) work.

    Attributes
    ----------
    classes_ : list of str
        Labels the detector can decide, ``"healthy"`` first (set by ``fit``).
    sequential : bool
        True when decisions depend on earlier windows (state cleared by :meth:`reset`).
    """

    sequential: bool = False

    @abstractmethod
    def fit(
        self, healthy_flights: Sequence[Flight], faulty_flights: Sequence[Flight] | None = None
    ) -> Detector:
        """Fit thresholds or models from labelled flights; returns ``self``."""

    @abstractmethod
    def _decide_windows(self, windows: Windows) -> list[Decision]:
        """Decide every window of a validated batch, in order."""

    def decide(self, window: Flight) -> Decision:
        """Decide one window (a :class:`Flight`)."""
        return self.decide_batch([window])[0]

    def decide_batch(self, windows: Windows | Iterable[Flight]) -> list[Decision]:
        """Decide many equal-length windows at once (vectorised where the test allows)."""
        check_is_fitted(self)
        return self._decide_windows(as_windows(windows))

    def __sklearn_clone__(self) -> Detector:
        """An unfitted copy with the same parameters, sharing (not re-creating) them.

        Statistical and TSNN detectors take a *fitted* healthy model as a parameter;
        scikit-learn's default clone would rebuild it unfitted. Parameters are kept as
        they are, and nothing learned by ``fit`` (names ending in ``_``) is copied.
        """
        return type(self)(**self.get_params(deep=False))

    def reset(self) -> Detector:
        """Clear sequential state (start of a new flight); a no-op for memoryless tests."""
        return self

    @property
    def name(self) -> str:
        """The class name without the ``Detector`` suffix, e.g. ``"ChiSquare"``."""
        return type(self).__name__.removesuffix("Detector")


def as_windows(windows: Windows | Flight | Iterable[Flight]) -> Windows:
    """Normalise one window, a list of windows or a :class:`Windows` batch to ``Windows``."""
    if isinstance(windows, Windows):
        return windows
    if isinstance(windows, Flight):
        return Windows.stack([windows])
    items = list(windows)
    if not items:
        raise DetectionError("decide_batch got no windows; pass at least one window")
    bad = [type(w).__name__ for w in items if not isinstance(w, Flight | Windows)]
    if bad:
        raise DetectionError(
            f"windows must be Flight objects or a Windows batch, got {sorted(set(bad))}"
        )
    return Windows.stack(items)


def check_flights(flights: Any, name: str, *, allow_empty: bool = False) -> list[Flight]:
    """Return ``flights`` as a list of :class:`Flight`, raising ``DetectionError`` if not."""
    if flights is None:
        flights = []
    if isinstance(flights, Flight):
        flights = [flights]
    flights = list(flights)
    bad = [type(f).__name__ for f in flights if not isinstance(f, Flight)]
    if bad:
        raise DetectionError(f"{name} must be a list of Flight objects, got {sorted(set(bad))}")
    if not flights and not allow_empty:
        raise DetectionError(f"{name} is empty; pass at least one flight")
    return flights


def check_is_fitted(est: Any, attributes: Sequence[str] | None = None) -> None:
    """Raise :class:`NotFittedError` unless ``est`` has its fitted (``*_``) attributes."""
    if attributes is None:
        fitted = [k for k in vars(est) if k.endswith("_") and not k.startswith("__")]
    else:
        fitted = [a for a in attributes if hasattr(est, a)]
    if not fitted:
        raise NotFittedError(
            f"this {type(est).__name__} is not fitted yet; call fit() before using it"
        )


def window_lengths_match(windows: Windows, need: int, owner: str) -> None:
    """Raise ``DetectionError`` when windows are shorter than ``need`` samples."""
    if windows.length < need:
        raise DetectionError(
            f"{owner} needs windows of at least {need} samples, got {windows.length} "
            f"({windows.length / windows.fs:.3g} s at {windows.fs:.4g} Hz); use longer "
            "windows or a model of lower order"
        )


def labels_array(windows: Windows) -> np.ndarray:
    """The source labels of a batch as an object array (None where unknown)."""
    return np.asarray(windows.labels, dtype=object)
