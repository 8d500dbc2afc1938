"""The honest baseline: per-window means and standard deviations into a logistic regression."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from flightdata import HEALTHY, DetectionError, Flight, Windows

from ._base import Decision, Detector, as_windows, check_flights, check_is_fitted
from ._validation import check_positive

__all__ = ["WindowStatsDetector", "window_stats_features"]


def window_stats_features(windows: Windows) -> np.ndarray:
    r"""Mean and standard deviation of every output and input channel of each window.

    .. math:: x_w = [\bar y_{w,1}, \dots, \bar u_{w,n},\ s_{y_{w,1}}, \dots, s_{u_{w,n}}]

    Parameters
    ----------
    windows : Windows
        A batch of W windows with m outputs and n inputs.

    Returns
    -------
    ndarray of shape (W, 2 (m + n))
        Means first (outputs then inputs), then standard deviations (``ddof=0``), in the
        channels' units.
    """
    X = np.concatenate([np.asarray(windows.y, float), np.asarray(windows.u, float)], axis=2)
    return np.concatenate([X.mean(axis=1), X.std(axis=1)], axis=1)


class WindowStatsDetector(Detector):
    r"""Logistic regression on per-window means and standard deviations.

    The baseline every learned detector is judged against (issue 6, item 4): no healthy
    model, no correlation features, just the trim offsets and variance changes that a
    damaged propeller causes. Features (:func:`window_stats_features`) are standardised
    on the training windows, then fed to a multinomial logistic regression,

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

    def fit(
        self,
        healthy_flights: Sequence[Flight],
        faulty_flights: Sequence[Flight] | None = None,
        *,
        window_s: float | None = None,
    ) -> WindowStatsDetector:
        """Train the logistic regression on labelled windows; returns ``self``.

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
            If there is only one class, a flight has no label, or the channels differ.
        """
        owner = type(self).__name__
        win = check_positive(
            self.window_s if window_s is None else window_s, "window_s", owner=owner
        )
        step = None if self.step_s is None else check_positive(self.step_s, "step_s", owner=owner)
        C = check_positive(self.C, "C", owner=owner)
        healthy = check_flights(healthy_flights, "healthy_flights")
        faulty = check_flights(faulty_flights, "faulty_flights")
        flights = healthy + faulty
        ref = flights[0]
        X, y = [], []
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
            w = f.window_array(win, step)
            if len(w):
                X.append(window_stats_features(w))
                y.extend(HEALTHY if lab is None else lab for lab in w.labels)
        if not X:
            raise DetectionError(f"{owner}: no flight holds a full window of {win} s")
        labels = sorted(set(y) - {HEALTHY})
        if HEALTHY not in y or not labels:
            raise DetectionError(
                f"{owner} needs windows of at least two classes, healthy and a fault; got "
                f"only {sorted(set(y))}"
            )
        self.classes_ = [HEALTHY, *labels]
        self.pipeline_ = make_pipeline(
            StandardScaler(),
            LogisticRegression(C=C, max_iter=int(self.max_iter), class_weight=self.class_weight),
        )
        self.pipeline_.fit(np.vstack(X), np.asarray(y, dtype=object))
        self.class_counts_ = {c: y.count(c) for c in self.classes_}
        self.window_s_ = win
        self.window_length_ = int(round(win * ref.fs))
        self.n_features_ = 2 * (ref.m + ref.n)
        self.y_names_, self.u_names_ = list(ref.y_names), list(ref.u_names)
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
        P = self.pipeline_.predict_proba(window_stats_features(w))
        order = [list(self.pipeline_.classes_).index(c) for c in self.classes_]
        return P[:, order]

    def _check(self, windows: Windows) -> None:
        if windows.y_names != self.y_names_ or windows.u_names != self.u_names_:
            if windows.y.shape[2] != len(self.y_names_) or windows.u.shape[2] != len(
                self.u_names_
            ):
                raise DetectionError(
                    f"{type(self).__name__}: windows have y={windows.y_names}, "
                    f"u={windows.u_names} but the detector was trained on y={self.y_names_}, "
                    f"u={self.u_names_}; select the training channels first"
                )

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        P = self.predict_proba(windows)
        best = np.argmax(P, axis=1)
        return [
            Decision(
                self.classes_[b],
                float(1.0 - p[0]),
                float("nan"),
                score=float(p[b]),
                extras={"proba": dict(zip(self.classes_, p.tolist()))},
            )
            for b, p in zip(best.tolist(), P)
        ]
