"""The strong window learner on physical window features (:class:`WindowFeaturesDetector`),
with its feature blocks and persistence optionally chosen by an inner grouped
cross-validation over the training logs (:mod:`detect._inner_cv`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.neural_network import MLPClassifier

from flightdata import HEALTHY, DetectionError, Flight

from ._base import check_flights
from ._inner_cv import CANDIDATES, grouped_folds, inner_cv_scores
from ._motor_inputs import input_map
from ._persistence import persistence_windows
from ._validation import check_alpha, check_option, check_positive
from ._window_blocks import WINDOW_FEATURES, window_features
from ._window_stats import (
    _CALIBRATIONS,
    _CLASSIFIERS,
    _REFERENCES,
    DEFAULT_FEATURES,
    _WindowLearner,
)

__all__ = ["WindowFeaturesDetector"]

_SELECTS = ("inner_cv",)


class WindowFeaturesDetector(_WindowLearner):
    r"""A non-linear classifier on physical window features, thresholded for a target
    false-alarm rate on healthy flights.

    The motor-command trims (each motor's window mean minus the all-motor mean, on the
    actuator range), the collective command and the command activity (by default; the rate
    spread, the rate-increment spread and periodogram bands are vibration blocks to add;
    :func:`window_features`) are what a weak or unbalanced rotor changes; they are
    standardised and fed to a classifier (a small MLP by default). With ``alpha`` set, a
    window is faulty when

    .. math:: s_w = 1 - P(\mathrm{healthy} \mid x_w) > T_\alpha,

    :math:`T_\alpha` the ``1 - alpha`` order statistic of :math:`s` on healthy training
    windows (out of fold under ``calibration="cross"``), and its class is the most
    probable fault; without ``alpha`` the most probable class wins. Both rules read the
    class probabilities averaged over the last :math:`k` windows of the flight
    (:func:`detect._persistence.moving_mean_scores`, as :class:`TSNNImprovedDetector`;
    :math:`\lfloor k/2 \rfloor` windows of delay): a damaged propeller does not heal.

    Parameters
    ----------
    window_s : float, default=1.0
        Window length in seconds.
    step_s : float, optional
        Step between training windows in seconds; default ``window_s``.
    features : sequence of str, default=("trim", "level", "u_spread")
        Blocks among :data:`WINDOW_FEATURES` (see :func:`window_features`).
    classifier : {"mlp", "gbt", "logistic"}, default="mlp"
        ``"mlp"``: :class:`sklearn.neural_network.MLPClassifier` (ReLU, L-BFGS, which
        suits the few thousand windows of a flight-test campaign); ``"gbt"``:
        :class:`sklearn.ensemble.HistGradientBoostingClassifier`; ``"logistic"``:
        multinomial logistic regression (balanced class weights).
    hidden : tuple of int, default=(32,)
        Hidden layer sizes of the MLP.
    l2 : float, default=1e-3
        L2 penalty (MLP ``alpha``, 1/C of the logistic regression, ``l2_regularization``
        of the boosted trees).
    alpha : float or None, default=None
        Target false-alarm rate per healthy window, in (0, 1); None: the most probable
        class wins (no threshold).
    calibration : {"cross", "train"}, default="cross"
        Where the healthy scores for the threshold come from: out-of-fold predictions with
        the training flights grouped by log (at most 5 folds), or the training windows
        themselves (optimistic: a flexible classifier fits them too well).
    reference : {"pooled", "aircraft"}, default="pooled"
        ``"aircraft"`` centres every window's features on the healthy mean of its aircraft
        (``meta["aircraft"]``; :meth:`add_reference` for a new one), so that the classifier
        sees offsets from the aircraft's own healthy trim rather than absolute trims.
    max_iter : int, default=500
        Iterations of the MLP / boosting rounds / solver iterations.
    seed : int, default=0
        Seed of the MLP and boosting initialisation.
    persist_windows : int or "auto", default=1
        :math:`k`, windows per decision (1: each alone); ``"auto"``: ``round(window_s /
        step_s)`` (:func:`detect._persistence.persistence_windows`). Choice: see Notes.
    select : {"inner_cv"} or None, default=None
        ``"inner_cv"``: ``features`` and ``persist_windows`` are ignored and chosen in
        :meth:`fit` among :data:`detect._inner_cv.CANDIDATES` (blocks {default, default
        + ``"d_spread"``} x k {1, ``"auto"``}) by the balanced accuracy of an inner
        cross-validation over the training flights grouped by log
        (:func:`detect._inner_cv.grouped_folds`); then fitted on all training flights
        with the best one (the first on ties), exactly as if passed directly.
    inner_folds : int, default=3
        Most inner folds (fewer when a class has fewer training logs).
    candidates : sequence of dict, optional
        The candidates of ``select="inner_cv"``, each ``{"features": ...,
        "persist_windows": ...}`` (k defaults to 1), in order of preference; default
        :data:`detect._inner_cv.CANDIDATES`.

    Attributes
    ----------
    classes_ : list of str
    pipeline_ : sklearn.pipeline.Pipeline
        ``StandardScaler`` + the classifier.
    threshold_ : float
        :math:`T_\alpha` (NaN without ``alpha``).
    calibration_statistics_ : ndarray
        Sorted healthy calibration scores.
    healthy_false_alarm_ : float
        Share of the calibration scores above the threshold (single windows, before the
        k-window mean).
    persist_windows_ : int
        :math:`k` in use.
    sequential : bool
        True when :math:`k > 1`: decisions depend on the earlier windows of the flight
        since :meth:`reset` (``fdi monitor`` and ``fdi assess`` reset at each flight).
    references_ : dict of str to ndarray
        Healthy feature mean per aircraft (``"*"``: over all).
    scale_ : InputMap or None
        Input map of the first training flight.
    selected_ : dict
        ``features`` and ``persist_windows`` in use (under ``select="inner_cv"``, the
        chosen candidate).
    cv_scores_ : list of float
        Inner balanced accuracy per candidate (``select="inner_cv"``; empty without it
        or when the folds fall back).
    cv_note_ : str
        How the inner folds were made, or why the first candidate was taken without a
        score (fewer than two classes with two training logs).

    See Also
    --------
    WindowStatsDetector : the plain baseline.
    MotorBalanceDetector : a calibrated test on the same trims, from healthy flights only.

    Notes
    -----
    Choice: the default blocks are the trims, the collective and the command activity;
    why ``"d_spread"`` is not among them: :func:`window_features`, Notes. Choice:
    ``persist_windows=1``; ``"auto"`` (k = 10) on ArduPilot hover, leave-one-flight-out:
    detection 91.9 -> 94.9 %, severity 80.6 -> 82.9 % of windows but 100 -> 90 % of
    flights; straight 86.3 -> 87.5 % (false alarms 18.1 % both).

    Choice: the registry's ``window_features`` passes ``select="inner_cv"`` unless
    ``features``, ``persist_windows`` or ``candidates`` are given. Leave-one-log-out
    (``studies/motor_balance_real.py --quick``), fixed default blocks -> inner CV:
    CrazyPAD detection 89.9 -> 91.3 % (false alarms 25.0 -> 23.6 %), condition 68.8 ->
    70.5 %; ArduPilot hover detection 91.9 -> 92.5 %, severity 80.6 -> 87.4 %; straight
    detection 86.3 -> 87.5 % at 18.1 % false alarms both. The inner CV chose
    ``d_spread`` in 22 of 24 CrazyPAD detection folds and, with k = auto, in all 10
    hover-severity folds, but ``d_spread`` in only 3 of 10 straight folds (where it
    doubles the false alarms).

    Choice: under ``select="inner_cv"`` the candidates are scored on the most probable
    class (``alpha`` only sets the final threshold), on the pooled out-of-fold windows;
    a class with one training log is always trained on and never validated (an inner
    fold without it could not name it, whichever candidate). The shuffle of the folds and
    the classifiers use ``seed``.

    Choice: balanced sample weights (protocols have few healthy flights against many
    faulty ones). Choice: ``statistic`` is :math:`s_w` and ``threshold`` is
    :math:`T_\alpha`; ``score`` is the probability of the decided class.
    """

    def __init__(
        self,
        window_s: float = 1.0,
        step_s: float | None = None,
        *,
        features: Sequence[str] = DEFAULT_FEATURES,
        classifier: str = "mlp",
        hidden: tuple[int, ...] = (32,),
        l2: float = 1e-3,
        alpha: float | None = None,
        calibration: str = "cross",
        reference: str = "pooled",
        max_iter: int = 500,
        seed: int = 0,
        persist_windows: int | str = 1,
        select: str | None = None,
        inner_folds: int = 3,
        candidates: Sequence[dict[str, Any]] | None = None,
    ) -> None:
        self.window_s = window_s
        self.step_s = step_s
        self.features = features
        self.classifier = classifier
        self.hidden = hidden
        self.l2 = l2
        self.alpha = alpha
        self.calibration = calibration
        self.reference = reference
        self.max_iter = max_iter
        self.seed = seed
        self.persist_windows = persist_windows
        self.select = select
        self.inner_folds = inner_folds
        self.candidates = candidates

    def _validate(self) -> None:
        super()._validate()
        owner = type(self).__name__
        check_option(self.classifier, "classifier", _CLASSIFIERS, owner=owner)
        check_option(self.calibration, "calibration", _CALIBRATIONS, owner=owner)
        check_option(self.reference, "reference", _REFERENCES, owner=owner)
        check_positive(self.l2, "l2", owner=owner)
        if self.alpha is not None:
            check_alpha(self.alpha, owner=owner)
        if self.select is not None:
            check_option(self.select, "select", _SELECTS, owner=owner)
            folds = self.inner_folds
            if isinstance(folds, bool) or not isinstance(folds, int) or folds < 2:
                raise DetectionError(
                    f"parameter 'inner_folds' of {owner} must be a whole number >= 2, "
                    f"got {folds!r}"
                )

    def fit(
        self,
        healthy_flights: Sequence[Flight],
        faulty_flights: Sequence[Flight] | None = None,
        *,
        window_s: float | None = None,
    ) -> WindowFeaturesDetector:
        """Train on labelled windows (choosing the candidate first under
        ``select="inner_cv"``); returns ``self``. Parameters as
        :meth:`WindowStatsDetector.fit`."""
        self._validate()
        self.selected_ = {"features": self.features, "persist_windows": self.persist_windows}
        self.cv_scores_: list[float] = []
        self.cv_note_ = "no selection"
        if self.select == "inner_cv":
            self._select(healthy_flights, faulty_flights, window_s)
        super().fit(healthy_flights, faulty_flights, window_s=window_s)
        return self

    def _select(self, healthy: Any, faulty: Any, window_s: float | None) -> None:
        owner = type(self).__name__
        win = check_positive(
            self.window_s if window_s is None else window_s, "window_s", owner=owner
        )
        flights = check_flights(healthy, "healthy_flights") + check_flights(
            faulty, "faulty_flights"
        )
        wins = [(f, f.window_array(win, self.step_s)) for f in flights]
        wins = [(f, w) for f, w in wins if len(w)]
        labels = [[HEALTHY if lab is None else lab for lab in w.labels] for _, w in wins]
        folds, self.cv_note_ = grouped_folds(
            [f.log for f, _ in wins], labels, int(self.inner_folds), int(self.seed)
        )
        cands = self._candidates()
        self.reference_ = self._reference_kind()
        if not folds:
            self.selected_ = cands[0]
            self.cv_note_ += "; first candidate used"
            return
        blocks_of = {}
        for feats in dict.fromkeys(c["features"] for c in cands):
            blocks_of[feats] = [
                (window_features(w, feats, input_map(f.meta, f.u_names)), lab, self._aircraft(m))
                for (f, w), lab, m in zip(wins, labels, [f.meta for f, _ in wins])
            ]
        self.cv_scores_ = inner_cv_scores(self, blocks_of, folds, win, cands)
        best = max(range(len(cands)), key=lambda j: (self.cv_scores_[j], -j))
        self.selected_ = cands[best]

    def _candidates(self) -> list[dict[str, Any]]:
        cands = CANDIDATES if self.candidates is None else self.candidates
        out = []
        for c in cands:
            if (
                not isinstance(c, dict)
                or "features" not in c
                or set(c)
                - {
                    "features",
                    "persist_windows",
                }
            ):
                raise DetectionError(
                    f"parameter 'candidates' of {type(self).__name__} must hold dicts with "
                    f"'features' (and optionally 'persist_windows'), got {c!r}"
                )
            feats = (c["features"],) if isinstance(c["features"], str) else c["features"]
            out.append({"features": tuple(feats), "persist_windows": c.get("persist_windows", 1)})
        if not out:
            raise DetectionError(f"parameter 'candidates' of {type(self).__name__} is empty")
        return out

    def _features(self) -> tuple[str, ...]:
        feats = getattr(self, "selected_", {}).get("features", self.features)
        feats = (feats,) if isinstance(feats, str) else tuple(feats)
        bad = [f for f in feats if f not in WINDOW_FEATURES]
        if bad or not feats or len(set(feats)) != len(feats):
            raise DetectionError(
                f"parameter 'features' of {type(self).__name__} must be distinct names "
                f"among {sorted(WINDOW_FEATURES)}, got {list(feats)!r}"
            )
        return feats

    def _classifier(self) -> Any:
        if self.classifier == "mlp":
            return MLPClassifier(
                hidden_layer_sizes=tuple(int(h) for h in self.hidden),
                solver="lbfgs",
                alpha=float(self.l2),
                max_iter=int(self.max_iter),
                random_state=int(self.seed),
            )
        if self.classifier == "gbt":
            return HistGradientBoostingClassifier(
                max_iter=int(self.max_iter),
                l2_regularization=float(self.l2),
                random_state=int(self.seed),
            )
        return LogisticRegression(
            C=1.0 / float(self.l2), max_iter=int(self.max_iter) * 2, class_weight="balanced"
        )

    def _target_alpha(self) -> float | None:
        return None if self.alpha is None else float(self.alpha)

    def _reference_kind(self) -> str:
        return str(self.reference)

    def _persistence(self, window_s: float) -> int:
        step = window_s if self.step_s is None else self.step_s
        k = getattr(self, "selected_", {}).get("persist_windows", self.persist_windows)
        return persistence_windows(k, window_s, step, owner=type(self).__name__)

    def _calibration_kind(self) -> str:
        return str(self.calibration)
