"""The one :class:`Detector` interface every statistical and learned detector implements.

A detector is fitted on labelled flights, then decides window by window::

    det = ChiSquareDetector(model, alpha=0.05).fit(healthy_flights)
    d = det.decide(window)            # -> Decision
    ds = det.decide_batch(windows)    # -> list[Decision], vectorised

Windows are :class:`flightdata.Flight` objects (e.g. from ``Flight.windows``) or a
:class:`flightdata.Windows` batch (from ``Flight.window_array``), which avoids building
one object per window.

The healthy model
-----------------
Every detector that filters windows through the healthy VARX takes it as its first
parameter, ``model`` (``detect.registry`` marks them with ``needs_model``). One rule holds
for all of them (:func:`fitted_model`):

* a **fitted** :class:`sysid.VARX` is used as it is (``fit`` never refits it);
* an **unfitted** one (e.g. ``VARX(4, 4, 0)``) is fitted by the detector's ``fit`` on the
  healthy flights given to it, as a clone: the object passed in stays unfitted.

The model used at decision time is the fitted attribute ``model_``. ``TSNNDetector``'s
cross-fitting additionally refits clones of it per training flight (see its Notes).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, clone

from flightdata import (
    HEALTHY,
    DetectionError,
    Flight,
    FlightDataError,
    IdentificationError,
    NotFittedError,
    Windows,
)
from flightdata._validation import check_is_fitted
from sysid import check_flight as check_model_flight

__all__ = [
    "Decision",
    "Detector",
    "as_windows",
    "check_flights",
    "check_is_fitted",
    "fitted_model",
    "is_fitted_model",
    "match_flight",
    "names_record",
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
        """Fit thresholds or models from labelled flights; returns ``self``.

        A detector with a healthy ``model`` uses a fitted one as it is and fits an
        unfitted one on ``healthy_flights`` first (see :func:`fitted_model`).
        """

    @abstractmethod
    def _decide_windows(self, windows: Windows) -> list[Decision]:
        """Decide every window of a validated batch, in order."""

    def decide(self, window: Flight) -> Decision:
        """Decide one window (a :class:`Flight`)."""
        return self.decide_batch([window])[0]

    def decide_batch(self, windows: Windows | Iterable[Flight]) -> list[Decision]:
        """Decide many equal-length windows at once (vectorised where the test allows).

        Windows are matched to the healthy model by channel name first
        (:meth:`check_flight`): permuted channels are reordered, other ones refused.
        """
        check_is_fitted(self)
        return self._decide_windows(self.check_flight(as_windows(windows)))

    def check_flight(
        self, flight: Flight | Windows, channel_map: Mapping[str, str] | None = None
    ) -> Flight | Windows:
        """Match a flight (or windows) to the fitted healthy model by channel name.

        The one check of every detector's decisions and of :func:`detect.monitor`:
        ``model_.check_flight`` (:func:`sysid.check_flight`) for a model-based detector;
        the same check against the training channels (``y_names_``, ``u_names_``,
        ``fs_``) for a detector without a model that records them (``u_names_ = None``:
        a detector that reads no inputs, such as the wavelet ones, matches outputs only);
        the identity for the others.

        Parameters
        ----------
        flight : Flight or Windows
        channel_map : mapping of str to str, optional
            ``{flight channel name: model channel name}``.

        Returns
        -------
        Flight or Windows
            ``flight``, or a copy with its channels renamed and reordered to the model's.

        Raises
        ------
        DetectionError
            If the flight's channels, motor count, sample rate, units, airframe or input
            normalisation differ from the model's (one line naming the difference).
        """
        model = getattr(self, "model_", None)
        if model is None and hasattr(self, "y_names_") and hasattr(self, "u_names_"):
            # a detector without a model: reorder a permutation of its training channels,
            # leave anything else to the detector's own checks
            model = names_record(
                flight, self.y_names_, self.u_names_, getattr(self, "fs_", None), channel_map
            )
        if model is None:
            if channel_map:
                raise DetectionError(
                    f"{type(self).__name__} has no healthy model to map channels to; "
                    "pass channel_map only with a model-based detector"
                )
            return flight
        return match_flight(model, flight, type(self).__name__, channel_map)

    def __sklearn_clone__(self) -> Detector:
        """An unfitted copy with the same parameters, sharing (not re-creating) them.

        Statistical and TSNN detectors take a *fitted* healthy model as a parameter;
        scikit-learn's default clone would rebuild it unfitted. Parameters are kept as
        they are, and nothing learned by ``fit`` (names ending in ``_``) is copied.
        """
        return type(self)(**self.get_params(deep=False))

    def save(self, path: Any) -> Any:
        """Save the fitted detector as a model file (no pickle); read it back with
        :func:`detect.load_detector`. See :func:`detect._persist.save_detector`.

        Returns
        -------
        pathlib.Path
            The JSON path.
        """
        from ._persist import save_detector

        return save_detector(self, path)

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


def names_record(
    flight: Flight | Windows,
    y_names: Sequence[str],
    u_names: Sequence[str] | None,
    fs: float | None,
    channel_map: Mapping[str, str] | None = None,
) -> Any:
    """Recorded training channels as the model record :func:`sysid.check_flight` reads.

    None when ``flight``'s channels are not a permutation of them (and no ``channel_map``
    is given): the detector's own checks then apply. ``u_names=None`` (a detector reading
    no inputs) takes the flight's own inputs, so only the outputs are matched.
    """
    y = list(y_names)
    u = list(flight.u_names if u_names is None else u_names)
    if not channel_map and (
        sorted(flight.y_names) != sorted(y) or sorted(flight.u_names) != sorted(u)
    ):
        return None
    return SimpleNamespace(
        y_names_=y,
        u_names_=u,
        n_outputs_=len(y),
        n_inputs_=len(u),
        fs_=float(flight.fs if fs is None else fs),
    )


def match_flight(
    model: Any,
    flight: Flight | Windows,
    owner: str,
    channel_map: Mapping[str, str] | None = None,
) -> Flight | Windows:
    """``model.check_flight(flight, channel_map)`` (:func:`sysid.check_flight` for a
    model without that method), its :class:`FlightDataError` raised as a
    :class:`DetectionError` of ``owner``."""
    own = getattr(model, "check_flight", None)
    try:
        if callable(own):
            return own(flight, channel_map)
        return check_model_flight(model, flight, channel_map)
    except FlightDataError as exc:
        raise DetectionError(f"{owner}: {exc}") from None


def is_fitted_model(model: Any) -> bool:
    """True when ``model`` is a fitted healthy VARX (it has ``A_`` and ``sigma_``)."""
    return hasattr(model, "A_") and hasattr(model, "sigma_")


def fitted_model(model: Any, healthy_flights: Any, owner: str) -> Any:
    """The healthy model a detector uses: the one rule for every model-based detector.

    Parameters
    ----------
    model : sysid.VARX
        Fitted: returned as it is. Unfitted: a clone (same orders and options) is fitted
        by ``clone(model).fit(healthy_flights)`` (OLS) and returned; ``model`` itself is
        left unfitted.
    healthy_flights : sequence of Flight or None
        The healthy flights given to the detector's ``fit``.
    owner : str
        The detector's class name, for messages.

    Returns
    -------
    sysid.VARX
        A fitted model.

    Raises
    ------
    DetectionError
        If ``model`` is not a model (no ``residuals_batch``/``fit``), or fitting it fails
        (the message carries the identification error).
    NotFittedError
        If ``model`` is unfitted and no healthy flight was given to fit it on.

    Notes
    -----
    Choice: an unfitted model is fitted on the same healthy flights that calibrate an
    empirical threshold, so its residuals there are in-sample (slightly smaller than on
    new flights). Pass a model fitted on other healthy flights when that matters.
    """
    if not callable(getattr(model, "residuals_batch", None)):
        raise DetectionError(
            f"parameter 'model' of {owner} must be a sysid.VARX (fitted, or unfitted to be "
            f"fitted on the healthy flights), got {type(model).__name__}"
        )
    if is_fitted_model(model):
        return model
    flights = check_flights(healthy_flights, "healthy_flights", allow_empty=True)
    if not flights:
        raise NotFittedError(
            f"the healthy model given to {owner} is not fitted and fit() got no healthy "
            "flights to fit it on; pass fit(healthy_flights) or a fitted model"
        )
    try:
        return clone(model).fit(flights)
    except IdentificationError as exc:
        raise DetectionError(
            f"{owner}: fitting the unfitted healthy model on the {len(flights)} healthy "
            f"flight(s) failed: {exc}"
        ) from None


def window_lengths_match(windows: Windows, need: int, owner: str) -> None:
    """Raise ``DetectionError`` when windows are shorter than ``need`` samples."""
    if windows.length < need:
        raise DetectionError(
            f"{owner} needs windows of at least {need} samples, got {windows.length} "
            f"sample{'' if windows.length == 1 else 's'} "
            f"({windows.length / windows.fs:.3g} s at {windows.fs:.4g} Hz); use longer "
            "windows or a model of lower order"
        )


def labels_array(windows: Windows) -> np.ndarray:
    """The source labels of a batch as an object array (None where unknown)."""
    return np.asarray(windows.labels, dtype=object)
