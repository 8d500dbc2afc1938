"""Window statistics into a classifier: the shared learner and the plain baseline
(:class:`WindowStatsDetector`); the strong learner on physical window features,
:class:`WindowFeaturesDetector`, is in :mod:`detect._window_features`."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.class_weight import compute_sample_weight

from flightdata import HEALTHY, DetectionError, Flight, Windows

from ._base import Decision, Detector, as_windows, check_flights, check_is_fitted
from ._motor_inputs import input_map
from ._persistence import moving_mean_scores
from ._threshold import empirical_threshold
from ._validation import check_positive
from ._window_blocks import window_features

__all__ = ["WindowStatsDetector"]

_CLASSIFIERS = ("gbt", "logistic", "mlp")
#: Default blocks of :class:`WindowFeaturesDetector` (see its Notes for the evidence).
DEFAULT_FEATURES = ("trim", "level", "u_spread")
_REFERENCES = ("aircraft", "pooled")
_CALIBRATIONS = ("cross", "train")
#: Most folds of the cross-fitted calibration.
_MAX_FOLDS = 5


class _WindowLearner(Detector):
    """Shared fit/decide of the window-statistics learners (see the two subclasses)."""

    # subclass hooks -------------------------------------------------------------
    @abstractmethod
    def _features(self) -> tuple[str, ...]:
        """The feature groups this learner reads."""

    @abstractmethod
    def _classifier(self) -> Any:
        """A new, unfitted scikit-learn classifier."""

    def _target_alpha(self) -> float | None:
        return None

    def _reference_kind(self) -> str:
        return "pooled"

    def _persistence(self, window_s: float) -> int:
        return 1  # windows a decision averages over: each window alone

    @property
    def sequential(self) -> bool:  # type: ignore[override]
        """True when decisions average more than one window (``persist_windows_ > 1``)."""
        return getattr(self, "persist_windows_", 1) > 1

    def reset(self) -> _WindowLearner:
        """Forget the earlier windows of the flight (call at the start of each flight)."""
        self._history: np.ndarray | None = None
        return self

    def _calibration_kind(self) -> str:
        return "train"

    def _weights(self) -> str | None:
        return "balanced"

    def _validate(self) -> None:
        owner = type(self).__name__
        check_positive(self.window_s, "window_s", owner=owner)
        if self.step_s is not None:
            check_positive(self.step_s, "step_s", owner=owner)

    # features ---------------------------------------------------------------------
    def _raw(self, windows: Windows, scale: Any) -> np.ndarray:
        return window_features(windows, self.features_, scale)

    def _aircraft(self, meta: dict[str, Any] | None) -> str:
        return "?" if meta is None else str(meta.get("aircraft") or "?")

    def _centre(self, X: np.ndarray, key: str, refs: dict[str, np.ndarray]) -> np.ndarray:
        if self.reference_ != "aircraft":
            return X
        return X - refs.get(key, refs.get("*", 0.0))

    def _references(self, blocks: list[tuple[np.ndarray, list, str]]) -> dict[str, np.ndarray]:
        """Healthy feature mean per aircraft, and over all (key ``"*"``)."""
        refs: dict[str, list[np.ndarray]] = {}
        for X, labels, key in blocks:
            h = np.array([lab == HEALTHY for lab in labels], dtype=bool)
            if h.any():
                refs.setdefault(key, []).append(X[h])
                refs.setdefault("*", []).append(X[h])
        return {k: np.vstack(v).mean(axis=0) for k, v in refs.items()}

    # fit -------------------------------------------------------------------------
    def fit(
        self,
        healthy_flights: Sequence[Flight],
        faulty_flights: Sequence[Flight] | None = None,
        *,
        window_s: float | None = None,
    ) -> _WindowLearner:
        """Train the classifier on labelled windows; returns ``self``.

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights.
        faulty_flights : sequence of Flight
            Flights labelled with their fault class.
        window_s : float, optional
            Overrides the constructor's window length (seconds) for this fit.

        Raises
        ------
        DetectionError
            If there is only one class, a flight has no label, a parameter is invalid, or
            the channels differ.
        """
        owner = type(self).__name__
        self._validate()
        win = check_positive(
            self.window_s if window_s is None else window_s, "window_s", owner=owner
        )
        self.features_ = self._features()
        self.reference_ = self._reference_kind()
        healthy = check_flights(healthy_flights, "healthy_flights")
        faulty = check_flights(faulty_flights, "faulty_flights")
        flights = healthy + faulty
        ref = flights[0]
        blocks, groups = [], []
        for f in flights:
            if f.label is None:
                raise DetectionError(
                    f"{owner}: flight {f.name!r} has no label; set Flight.label to 'healthy' "
                    "or its fault class"
                )
            if f.y_names != ref.y_names or f.u_names != ref.u_names:
                raise DetectionError(
                    f"{owner}: flight {f.name!r} has channels y={f.y_names}, u={f.u_names} "
                    f"but {ref.name!r} has y={ref.y_names}, u={ref.u_names}; select one set"
                )
            w = f.window_array(win, self.step_s)
            if len(w):
                X = self._raw(w, input_map(f.meta, f.u_names))
                labels = [HEALTHY if lab is None else lab for lab in w.labels]
                blocks.append((X, labels, self._aircraft(f.meta)))
                groups.append(f.log)
        if not blocks:
            raise DetectionError(f"{owner}: no flight holds a full window of {win} s")
        y = [lab for _, labels, _ in blocks for lab in labels]
        labels = sorted(set(y) - {HEALTHY})
        if HEALTHY not in y or not labels:
            raise DetectionError(
                f"{owner} needs windows of at least two classes, healthy and a fault; got "
                f"only {sorted(set(y))}"
            )
        self.classes_ = [HEALTHY, *labels]
        self.references_ = self._references(blocks)
        self.pipeline_ = self._train(blocks, self.references_)
        self.class_counts_ = {c: y.count(c) for c in self.classes_}
        self.window_s_ = win
        self.persist_windows_ = self._persistence(win)
        self.reset()
        self.window_length_ = int(round(win * ref.fs))
        self.n_features_ = int(blocks[0][0].shape[1])
        self.scale_ = input_map(ref.meta, ref.u_names)
        self.y_names_, self.u_names_ = list(ref.y_names), list(ref.u_names)
        alpha = self._target_alpha()
        self.threshold_ = float("nan")
        self.healthy_false_alarm_ = float("nan")
        if alpha is not None:
            s = self._healthy_scores(blocks, groups)
            self.threshold_ = empirical_threshold(s, alpha, owner=owner)
            self.calibration_statistics_ = np.sort(s)
            self.healthy_false_alarm_ = float(np.mean(s > self.threshold_))
        return self

    def _train(self, blocks: list, refs: dict[str, np.ndarray]) -> Any:
        X = np.vstack([self._centre(X, key, refs) for X, _, key in blocks])
        y = np.asarray([lab for _, labels, _ in blocks for lab in labels], dtype=object)
        pipe = make_pipeline(StandardScaler(), self._classifier())
        weights = self._weights()
        if weights is None or isinstance(pipe[-1], LogisticRegression):
            pipe.fit(X, y)
        else:
            sw = compute_sample_weight(weights, y)
            pipe.fit(X, y, **{f"{pipe.steps[-1][0]}__sample_weight": sw})
        return pipe

    def _healthy_scores(self, blocks: list, groups: list[str]) -> np.ndarray:
        """P(fault) of the healthy training windows: out of fold (flights grouped by log)
        under ``calibration="cross"``, else in-sample."""
        keys = sorted(set(groups))
        if self._calibration_kind() == "train" or len(keys) < 2:
            out = [self._fault_score(b[0], b[2], self.pipeline_, self.references_) for b in blocks]
            return np.concatenate(
                [s[[lab == HEALTHY for lab in b[1]]] for s, b in zip(out, blocks)]
            )
        folds = np.arange(len(keys)) % min(_MAX_FOLDS, len(keys))
        fold_of = dict(zip(keys, folds.tolist()))
        scores = []
        for k in sorted(set(fold_of.values())):
            train = [b for b, g in zip(blocks, groups) if fold_of[g] != k]
            test = [b for b, g in zip(blocks, groups) if fold_of[g] == k]
            ys = {lab for b in train for lab in b[1]}
            if HEALTHY not in ys or len(ys) < 2:
                continue
            refs = self._references(train)
            for key in {b[2] for b in test} - set(refs):
                refs[key] = self.references_[key]  # an aircraft seen only in this fold
            pipe = self._train(train, refs)
            for X, labels, key in test:
                h = np.array([lab == HEALTHY for lab in labels], dtype=bool)
                if h.any():
                    scores.append(self._fault_score(X[h], key, pipe, refs))
        if not scores:
            return self._healthy_scores(blocks, [groups[0]] * len(groups))
        return np.concatenate(scores)

    def _fault_score(self, X: np.ndarray, key: str, pipe: Any, refs: dict) -> np.ndarray:
        P = pipe.predict_proba(self._centre(X, key, refs))
        return 1.0 - P[:, list(pipe.classes_).index(HEALTHY)]

    # decide ------------------------------------------------------------------------
    def add_reference(
        self, healthy_flights: Sequence[Flight], *, aircraft: str | None = None
    ) -> _WindowLearner:
        """Reference one aircraft to its own healthy flights (``reference="aircraft"``):
        its windows are then centred on the mean features of these flights.

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights of one aircraft.
        aircraft : str, optional
            Its name; default the flights' ``meta["aircraft"]``.

        Returns
        -------
        self
        """
        check_is_fitted(self)
        owner = type(self).__name__
        if self.reference_ != "aircraft":
            raise DetectionError(f"{owner}.add_reference needs reference='aircraft'")
        flights = check_flights(healthy_flights, "healthy_flights")
        keys = {aircraft or self._aircraft(f.meta) for f in flights}
        if len(keys) != 1:
            raise DetectionError(
                f"{owner}.add_reference got flights of several aircraft {sorted(keys)}; "
                "pass one aircraft's flights (or aircraft='name')"
            )
        Xs = []
        for f in flights:
            w = f.window_array(self.window_s_, self.step_s)
            if len(w):
                Xs.append(self._raw(w, input_map(f.meta, f.u_names)))
        if not Xs:
            raise DetectionError(f"{owner}.add_reference: no flight holds a full window")
        self.references_[keys.pop()] = np.vstack(Xs).mean(axis=0)
        return self

    def predict_proba(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """Class probabilities of each window.

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Windows with the training channels.

        Returns
        -------
        ndarray of shape (W, C)
            Probabilities, columns in the order of ``classes_``.

        Raises
        ------
        DetectionError
            If the windows have other channel counts than the training flights.
        NotFittedError
            Before :meth:`fit`.
        """
        check_is_fitted(self)
        w = as_windows(windows)
        self._check(w)
        meta = None if w.flight is None else w.flight.meta
        scale = self.scale_ if meta is None else input_map(meta, w.u_names)
        X = self._centre(self._raw(w, scale), self._aircraft(meta), self.references_)
        P = self.pipeline_.predict_proba(X)
        order = [list(self.pipeline_.classes_).index(c) for c in self.classes_]
        return P[:, order]

    def _check(self, windows: Windows) -> None:
        m, n = windows.y.shape[2], windows.u.shape[2]
        if m != len(self.y_names_) or n != len(self.u_names_):
            raise DetectionError(
                f"{type(self).__name__}: windows have y={windows.y_names}, "
                f"u={windows.u_names} but the detector was trained on y={self.y_names_}, "
                f"u={self.u_names_}; select the training channels first"
            )

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        P = self.predict_proba(windows)
        k = getattr(self, "persist_windows_", 1)
        if k > 1:
            P, self._history = moving_mean_scores(P, k, getattr(self, "_history", None))
        thr = self.threshold_
        if np.isnan(thr):
            best = np.argmax(P, axis=1)
        else:
            fault = (1.0 - P[:, 0]) > thr
            best = np.where(fault, 1 + np.argmax(P[:, 1:], axis=1), 0)
        return [
            Decision(
                self.classes_[b],
                float(1.0 - p[0]),
                float(thr),
                score=float(p[b]),
                extras={"proba": dict(zip(self.classes_, p.tolist())), "persist_windows": k},
            )
            for b, p in zip(best.tolist(), P)
        ]


class WindowStatsDetector(_WindowLearner):
    r"""Logistic regression on per-window means and standard deviations.

    The baseline every learned detector is judged against (issue 6, item 4): no healthy
    model, no correlation features, just the trim offsets and variance changes that a
    damaged propeller causes. Features
    (:func:`~detect._window_blocks.window_stats_features`) are standardised on the
    training windows, then fed to a multinomial logistic regression,

    .. math:: P(c \mid x) = \frac{\exp(w_c^\top z + b_c)}{\sum_k \exp(w_k^\top z + b_k)},
              \qquad z = (x - \mu) / \sigma

    Parameters
    ----------
    window_s : float, default=1.0
        Window length in seconds.
    step_s : float, optional
        Step between training windows in seconds; default ``window_s``.
    C : float, default=1.0
        Inverse L2 regularisation strength of the logistic regression.
    max_iter : int, default=1000
        Iteration limit of the lbfgs solver.
    class_weight : {"balanced"} or None, default="balanced"
        ``"balanced"`` weighs classes inversely to their window counts.

    Attributes
    ----------
    classes_ : list of str
        ``"healthy"`` then the fault labels, sorted.
    pipeline_ : sklearn.pipeline.Pipeline
        The fitted ``StandardScaler`` + ``LogisticRegression``.
    window_s_ : float
        The window length the detector was trained on, in seconds.
    window_length_ : int
        Samples per training window.
    n_features_ : int
        ``2 (m + n)``.
    class_counts_ : dict of str to int
        Training windows per class.
    y_names_, u_names_ : list of str
        Channels of the training flights (decisions need the same).

    See Also
    --------
    WindowFeaturesDetector : physical features (trims, spread) and non-linear classifiers.

    Notes
    -----
    Labels come from the per-window truth of each flight (``Flight.window_array``): a
    faulty flight with ``meta["fault_onset_s"]`` contributes healthy windows before the
    onset. Choice: ``statistic`` is the probability of any fault, ``1 - P(healthy)``,
    ``threshold`` is NaN (the label is the most probable class), and ``score`` is the
    probability of the decided label.
    """

    def __init__(
        self,
        window_s: float = 1.0,
        step_s: float | None = None,
        *,
        C: float = 1.0,
        max_iter: int = 1000,
        class_weight: str | None = "balanced",
    ) -> None:
        self.window_s = window_s
        self.step_s = step_s
        self.C = C
        self.max_iter = max_iter
        self.class_weight = class_weight

    def _features(self) -> tuple[str, ...]:
        return ("mean", "std")

    def _classifier(self) -> Any:
        C = check_positive(self.C, "C", owner=type(self).__name__)
        return LogisticRegression(C=C, max_iter=int(self.max_iter), class_weight=self.class_weight)

    def _weights(self) -> str | None:
        return self.class_weight
