"""The learned detector of method A: healthy-model residual CCFs into a Bayesian MLP.

Each window is filtered through the healthy VARX model, the cross-correlation functions of
all residual and input pairs are taken at lags ``0..max_lag``
(:func:`classify.residual_ccf_features`), and a Bayesian-regularised network
(:class:`classify.TSNN`) decides the health class. ``features="signal"`` is the ablation:
the same network fed with the correlations of the measured outputs and inputs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import clone

from classify import TSNN, residual_ccf_features, signal_ccf_features
from flightdata import (
    HEALTHY,
    ClassificationError,
    DetectionError,
    Flight,
    FlightDataError,
    IdentificationError,
    Windows,
)
from flightdata._modelfile import AnyJSON, Int, Labels, Names, Real, read_model, write_model

from ._base import (
    Decision,
    Detector,
    check_flights,
    fitted_model,
    is_fitted_model,
    match_flight,
)
from ._validation import check_int, check_option, check_positive

__all__ = ["TSNNDetector"]

#: The schema id of a TSNNDetector file (its version: ``flightdata._modelfile.SCHEMAS``).
SCHEMA = "multirotor-fdi/tsnn-detector"
#: Parameters not stored in the file: the healthy model is a part of its own, and the
#: flights behind it are training data.
_NOT_SAVED = ("model", "model_flights")
#: Parameters the detector passes to its network, which must agree after loading.
_SHARED_WITH_NET = ("hidden", "n_restarts", "max_iter", "class_weight", "seed")

_FEATURES = ("residual", "signal")
_EXTRAS = ("moments", "moments_all", "none")


def _same_flight(a: Flight, b: Flight) -> bool:
    if a is b:
        return True
    return (
        a.name == b.name
        and a.n_samples == b.n_samples
        and np.array_equal(a.y, b.y)
        and np.array_equal(a.u, b.u)
    )


class TSNNDetector(Detector):
    r"""Time-series assisted neural network detector (Dutta et al., method A).

    For each window, the residuals :math:`e[t] = y[t] - \hat y[t \mid t-1]` of the healthy
    VARX model and the inputs give :math:`(m+n)^2 (L+1)` normalised cross-correlations
    (1029 for the quad, 486 for the hexa), which a one-hidden-layer tanh network
    :math:`h(x) = \tanh(W_2^\top \tanh(W_1^\top x + b_1) + b_2)` trained with Bayesian
    regularisation maps to a health class.

    Parameters
    ----------
    model : sysid.VARX
        The healthy model. Fitted: used as it is. Unfitted (e.g. ``VARX(4, 4, 0)``):
        fitted (OLS) on the healthy training flights by :meth:`fit` (the rule of every
        model-based detector, :func:`detect._base.fitted_model`). Cross-fitting refits
        clones of it per flight either way (see Notes).
    max_lag : int, default=20
        Largest correlation lag L in samples (20 for the quad at 200 Hz, 5 for the hexa).
    hidden : int, default=8
        Hidden units (8 quad, 2 hexa).
    features : {"residual", "signal"}, default="residual"
        ``"residual"``: the TSNN. ``"signal"``: the ablation (outputs instead of residuals).
    extra : {"moments", "moments_all", "none"}, default="none"
        Extra features (see :func:`classify.residual_ccf_features`): the improved recipe
        adds each residual channel's window mean and log-variance (``"moments"``), or
        those of the inputs too (``"moments_all"``).
    window_s : float, default=1.0
        Window length in seconds (1 s quad, 10 s hexa).
    step_s : float, default=1.0
        Step between training windows in seconds.
    cross_fit : bool, default=True
        Take the residuals of each training flight that also trained the healthy model
        from a VARX refitted without that flight (see Notes).
    model_flights : sequence of Flight, optional
        The flights the (fitted) ``model`` was estimated on, for cross-fitting.
        Not needed when ``model`` is unfitted (then it is the healthy flights).
    n_restarts : int, default=3
        Network restarts (best evidence kept).
    max_iter : int, default=100
        Levenberg-Marquardt iterations per restart.
    class_weight : {"balanced"} or None, default="balanced"
        Weighting of the network's squared errors (see :class:`classify.TSNN`). Choice:
        balanced, because protocols have few healthy flights against many faulty ones
        (hexacopter: 2 against 30) and an unweighted MSE then calls nearly every window
        faulty; None is the paper's plain MSE.
    seed : int, default=0
        Seed of the network initialisation.

    Attributes
    ----------
    classes_ : list of str
        ``"healthy"`` then the fault labels, sorted.
    classifier_ : classify.TSNN
        The fitted network.
    model_ : sysid.VARX
        The fitted healthy model used at decision time (``model`` or its fitted clone).
    n_features_ : int
        Features per window.
    n_windows_ : int
        Training windows.
    class_counts_ : dict of str to int
        Training windows per class.
    cross_fitted_ : list of str
        Names of the training flights whose residuals came from a refitted VARX.
    window_length_ : int
        Samples per window; ``fs_`` the sample rate in Hz.
    y_names_, u_names_ : list of str
        Channels.

    Notes
    -----
    Cross-fitting: the flights that estimated the VARX have optimistically small,
    white residuals (the model was fitted to them), while the healthy windows seen in
    operation come from other flights. A network trained on the former would learn
    "small residual = healthy" too tightly and raise false alarms on new healthy
    flights. With ``cross_fit=True`` each such flight's training residuals come from a
    VARX of the same orders refitted on the other model flights, so its windows look as
    new healthy data would. Faulty flights never trained the model and use it as is.
    This needs at least two model flights; with a fitted ``model`` and no
    ``model_flights``, no flight is cross-fitted (``cross_fitted_`` is empty). Measured in
    ``studies/tsnn_real_and_sim.py``: cross-fitting does not pay on the few-flight protocols
    there (ArduPilot hover leave-one-flight-out: 31.5 % false alarms with it, 7.4 %
    without; simulated hexacopter: more false alarms too), so compare both on your data.

    Choice: windows take their label from the per-window truth
    (``Flight.window_array(...).labels``): a faulty flight with ``meta["fault_onset_s"]``
    gives healthy windows before the onset. Choice: ``statistic`` and ``score`` are the
    probability of the decided class and ``threshold`` is NaN (the largest output wins).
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
    ) -> None:
        self.model = model
        self.max_lag = max_lag
        self.hidden = hidden
        self.features = features
        self.extra = extra
        self.window_s = window_s
        self.step_s = step_s
        self.cross_fit = cross_fit
        self.model_flights = model_flights
        self.n_restarts = n_restarts
        self.max_iter = max_iter
        self.class_weight = class_weight
        self.seed = seed

    # ------------------------------------------------------------------ helpers
    def _check_params(self) -> None:
        owner = type(self).__name__
        check_option(self.features, "features", _FEATURES, owner=owner)
        check_option(self.extra, "extra", _EXTRAS, owner=owner)
        check_positive(self.window_s, "window_s", owner=owner)
        check_positive(self.step_s, "step_s", owner=owner)
        check_int(self.max_lag, "max_lag", owner=owner, minimum=0)

    def _check_channels(
        self, y_names: list[str], u_names: list[str], m: int, n: int, where: str, model: Any
    ) -> None:
        owner = type(self).__name__
        if m != model.n_outputs_ or n != model.n_inputs_:
            raise DetectionError(
                f"{owner}: {where} has {m} outputs and {n} inputs, but the healthy model "
                f"has {model.n_outputs_} outputs {model.y_names_} and {model.n_inputs_} "
                f"inputs {model.u_names_}; select the model's channels (Flight.select)"
            )

    def _features(self, windows: Windows, model: Any) -> np.ndarray:
        """Feature matrix of a window batch under ``model``."""
        owner = type(self).__name__
        self._check_channels(
            windows.y_names,
            windows.u_names,
            windows.y.shape[2],
            windows.u.shape[2],
            "the windows",
            model,
        )
        try:
            if self.features == "signal":
                return signal_ccf_features(
                    windows.y, windows.u, int(self.max_lag), extra=self.extra
                )
            E = model.residuals_batch(windows.y, windows.u)
            return residual_ccf_features(E, windows.u, int(self.max_lag), extra=self.extra)
        except (ClassificationError, IdentificationError) as exc:
            raise DetectionError(f"{owner}: {exc}") from None

    def features_of(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """Features the fitted detector computes for a batch of windows.

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Equal-length windows with the model's channels.

        Returns
        -------
        ndarray of shape (W, n_features_)
        """
        from ._base import as_windows, check_is_fitted

        check_is_fitted(self)
        return self._features(self.check_flight(as_windows(windows)), self.model_)

    # ------------------------------------------------------------------ fit
    def fit(
        self, healthy_flights: Sequence[Flight], faulty_flights: Sequence[Flight] | None = None
    ) -> TSNNDetector:
        """Train the network on the labelled windows of healthy and faulty flights.

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights (label ``"healthy"``), uniformly sampled.
        faulty_flights : sequence of Flight
            Flights labelled with their fault class; with ``meta["fault_onset_s"]`` the
            windows before the onset count as healthy.

        Returns
        -------
        TSNNDetector
            ``self``, fitted.

        Raises
        ------
        DetectionError
            Invalid parameters, unlabelled flights, channels other than the model's,
            flights at another rate, windows too short for the model and ``max_lag``, a
            single class, a class with a single window, or cross-fitting with fewer than
            two model flights.
        """
        owner = type(self).__name__
        self._check_params()
        healthy = check_flights(healthy_flights, "healthy_flights")
        faulty = check_flights(faulty_flights, "faulty_flights", allow_empty=True)
        flights = healthy + faulty
        for f in flights:
            if f.label is None:
                raise DetectionError(
                    f"{owner}: flight {f.name!r} has no label; set Flight.label to "
                    "'healthy' or its fault class before training"
                )
        fs0 = flights[0].fs
        for f in flights:
            if abs(f.fs - fs0) > 1e-6 * fs0:
                raise DetectionError(
                    f"{owner}: flight {f.name!r} is sampled at {f.fs:.6g} Hz but "
                    f"{flights[0].name!r} at {fs0:.6g} Hz; resample all flights to one rate"
                )
        if is_fitted_model(self.model):
            model_flights = check_flights(self.model_flights, "model_flights", allow_empty=True)
        else:
            model_flights = healthy
        model = fitted_model(self.model, healthy, owner)
        needs_cf = self.cross_fit and self.features == "residual"
        if (
            needs_cf
            and len(model_flights) == 1
            and any(_same_flight(f, model_flights[0]) for f in flights)
        ):
            raise DetectionError(
                f"{owner}(cross_fit=True) needs at least two flights behind the healthy model "
                f"to refit it without each, got one ({model_flights[0].name!r}); pass more "
                "healthy flights or set cross_fit=False"
            )
        feats, labels, crossed = [], [], []
        for f in flights:
            self._check_channels(f.y_names, f.u_names, f.m, f.n, f"flight {f.name!r}", model)
            try:
                w = match_flight(model, f, owner).window_array(self.window_s, self.step_s)
            except FlightDataError as exc:
                raise DetectionError(f"{owner}.fit: {exc}") from None
            if len(w) == 0:
                continue
            use = model
            if needs_cf:
                others = [g for g in model_flights if not _same_flight(g, f)]
                if len(others) < len(model_flights):
                    try:
                        use = clone(model).fit(others)
                    except IdentificationError as exc:
                        raise DetectionError(
                            f"{owner}: refitting the healthy model without {f.name!r} for "
                            f"cross-fitting failed: {exc}; set cross_fit=False"
                        ) from None
                    crossed.append(f.name)
            feats.append(self._features(w, use))
            labels.extend(HEALTHY if lab is None else str(lab) for lab in w.labels)
        if not feats:
            raise DetectionError(
                f"{owner}: no flight holds a full window of {self.window_s} s; pass longer "
                "flights or shorter windows"
            )
        X = np.concatenate(feats)
        y = np.asarray(labels, dtype=object).astype(str)
        present, counts = np.unique(y, return_counts=True)
        if present.size < 2:
            raise DetectionError(
                f"{owner}.fit got windows of one class only ({present.tolist()}); pass healthy "
                "and faulty flights"
            )
        few = sorted(str(c) for c, k in zip(present, counts) if k < 2)
        if few:
            raise DetectionError(
                f"{owner}.fit: class(es) {few} have a single training window; the network "
                "needs at least two windows per class, pass longer or more flights"
            )
        clf = TSNN(
            hidden=self.hidden,
            n_restarts=self.n_restarts,
            max_iter=self.max_iter,
            class_weight=self.class_weight,
            seed=self.seed,
        )
        try:
            clf.fit(X, y)
        except ClassificationError as exc:
            raise DetectionError(f"{owner}.fit: {exc}") from None
        self.classifier_ = clf
        self.model_ = model
        self.classes_ = [HEALTHY] + [str(c) for c in present if c != HEALTHY]
        self.class_counts_ = {str(c): int(k) for c, k in zip(present, counts)}
        self.n_features_ = int(X.shape[1])
        self.n_windows_ = int(X.shape[0])
        self.cross_fitted_ = crossed
        self.fs_ = float(fs0)
        self.window_length_ = int(round(self.window_s * fs0))
        self.y_names_ = list(flights[0].y_names)
        self.u_names_ = list(flights[0].u_names)
        return self

    # ------------------------------------------------------------------ decide
    def decide_batch(self, windows: Windows | Sequence[Flight]) -> list[Decision]:
        """Decide many equal-length windows at once (one feature and network pass).

        Raises
        ------
        DetectionError
            If the windows differ in length or channels, or do not fit the detector.
        """
        try:
            return super().decide_batch(windows)
        except FlightDataError as exc:
            raise DetectionError(f"{type(self).__name__}: {exc}") from None

    def predict_proba(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """Class probabilities per window, columns in the order of ``classes_``.

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Windows of the training length and rate.

        Returns
        -------
        ndarray of shape (W, len(classes_))
        """
        from ._base import as_windows, check_is_fitted

        check_is_fitted(self)
        try:
            w = self.check_flight(as_windows(windows))
        except FlightDataError as exc:
            raise DetectionError(f"{type(self).__name__}: {exc}") from None
        self._check_windows(w)
        P = self.classifier_.predict_proba(self._features(w, self.model_))
        order = [list(self.classifier_.classes_).index(c) for c in self.classes_]
        return P[:, order]

    def _check_windows(self, windows: Windows) -> None:
        if windows.length != self.window_length_ or abs(windows.fs - self.fs_) > 1e-6 * self.fs_:
            raise DetectionError(
                f"{type(self).__name__} was trained on windows of {self.window_length_} "
                f"samples at {self.fs_:.6g} Hz ({self.window_s} s), got {windows.length} "
                f"samples at {windows.fs:.6g} Hz; cut windows with window_s={self.window_s} "
                "from flights at the training rate"
            )

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        P = self.predict_proba(windows)
        best = np.argmax(P, axis=1)
        out = []
        for i, k in enumerate(best):
            prob = float(P[i, k])
            out.append(
                Decision(
                    label=self.classes_[k],
                    statistic=prob,
                    score=prob,
                    extras={"proba": dict(zip(self.classes_, map(float, P[i])))},
                )
            )
        return out

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Save the fitted detector as a model file with its two parts. No pickle.

        ``path`` (schema ``"multirotor-fdi/tsnn-detector"``) holds the detector's
        parameters and window geometry and names, with their SHA-256, the healthy model
        ``<stem>.varx.json`` (``VARX.save``) and the network ``<stem>.net.json``
        (``TSNN.save``), each with its ``.npz``. It is written last.

        Parameters
        ----------
        path : str or Path
            The JSON file to write.

        Returns
        -------
        Path
            The JSON path.
        """
        from ._base import check_is_fitted

        check_is_fitted(self)
        path = Path(path)
        params = {k: v for k, v in self.get_params(deep=False).items() if k not in _NOT_SAVED}
        body = {
            **self._extra_state(),
            "params": params,
            "classes": self.classes_,
            "class_counts": self.class_counts_,
            "n_features": self.n_features_,
            "n_windows": self.n_windows_,
            "cross_fitted": self.cross_fitted_,
            "fs": self.fs_,
            "window_length": self.window_length_,
            "y_names": self.y_names_,
            "u_names": self.u_names_,
        }
        parts = {
            "model": (path.with_name(path.stem + ".varx.json"), self.model_),
            "classifier": (path.with_name(path.stem + ".net.json"), self.classifier_),
        }
        return write_model(path, self._schema, body, parts=parts)

    @classmethod
    def load(cls, path: str | Path) -> TSNNDetector:
        """Load a detector written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If a file is missing, of another schema or version, edited after saving
            (the detector file or either part), or its content does not fit together:
            parameters, the class list (``"healthy"`` first, the faults sorted) against
            the network's, window counts, feature and channel counts against the parts.
        """
        from sysid import VARX

        mf = read_model(path, cls._schema, parts=("model", "classifier"))
        keys = set(cls(None).get_params(deep=False)) - set(_NOT_SAVED)
        doc = mf.fields(
            {
                "params": {k: AnyJSON() for k in keys},
                "classes": Labels(first=HEALTHY),
                "class_counts": AnyJSON(),
                "n_features": Int(1),
                "n_windows": Int(2),
                "cross_fitted": Names(unique=False),
                "fs": Real(positive=True),
                "window_length": Int(1),
                "y_names": Names(),
                "u_names": Names(),
                **cls._extra_spec(),
            }
        )
        model = VARX.load(mf.parts["model"])
        clf = TSNN.load(mf.parts["classifier"])
        det = cls(model, **doc["params"])
        try:
            det._check_params()
        except DetectionError as exc:
            raise mf.error(str(exc)) from None
        classes, counts = doc["classes"], doc["class_counts"]
        checks = [
            (
                sorted(classes) == sorted(str(c) for c in clf.classes_),
                f"classes {classes} differ from the network's {clf.classes_.tolist()}",
            ),
            (
                isinstance(counts, dict)
                and sorted(counts) == sorted(classes)
                and all(
                    isinstance(v, int) and not isinstance(v, bool) and v >= 2
                    for v in counts.values()
                ),
                f"class_counts {counts!r} must give a count >= 2 for each of {classes}",
            ),
            (
                isinstance(counts, dict) and sum(counts.values()) == doc["n_windows"],
                f"n_windows {doc['n_windows']} is not the sum of class_counts",
            ),
            (
                doc["n_features"] == clf.n_features_in_,
                f"n_features {doc['n_features']} differs from the network's {clf.n_features_in_}",
            ),
            (
                len(doc["y_names"]) == model.n_outputs_ and len(doc["u_names"]) == model.n_inputs_,
                f"channels y={doc['y_names']}, u={doc['u_names']} do not match the healthy "
                f"model's {model.n_outputs_} outputs and {model.n_inputs_} inputs",
            ),
            (
                all(getattr(det, k) == clf.get_params()[k] for k in _SHARED_WITH_NET),
                f"parameters {list(_SHARED_WITH_NET)} differ from the network's",
            ),
            (
                doc["window_length"] == int(round(det.window_s * doc["fs"])),
                f"window_length {doc['window_length']} is not window_s x fs = "
                f"{det.window_s} x {doc['fs']}",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise mf.error(message)
        det.classifier_ = clf
        det.model_ = model
        det.classes_ = classes
        det.class_counts_ = dict(counts)
        det.n_features_ = doc["n_features"]
        det.n_windows_ = doc["n_windows"]
        det.cross_fitted_ = doc["cross_fitted"]
        det.fs_ = doc["fs"]
        det.window_length_ = doc["window_length"]
        det.y_names_ = doc["y_names"]
        det.u_names_ = doc["u_names"]
        det._set_extra_state(doc, mf)
        return det

    # subclasses with more fitted state store it beside the detector's own (and have a
    # schema id of their own, so that the base class refuses their files)
    _schema = SCHEMA

    def _extra_state(self) -> dict[str, Any]:
        """Fitted state of a subclass, stored in the body (JSON values)."""
        return {}

    @classmethod
    def _extra_spec(cls) -> dict[str, Any]:
        """Field specs of :meth:`_extra_state`'s keys, checked on load."""
        return {}

    def _set_extra_state(self, doc: dict[str, Any], mf: Any) -> None:
        """Restore :meth:`_extra_state` from the checked body ``doc`` (``mf`` for errors)."""
