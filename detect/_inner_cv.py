r"""Choosing a window learner's feature blocks and persistence inside ``fit``: an inner
cross-validation over the training flights, grouped by log (as scikit-learn's
``GridSearchCV`` with a grouped splitter), among a small fixed candidate set.

Choosing the blocks by the score on the held-out logs would tune on the test logs; this
module scores each candidate on folds of the *training* logs only, so the outer
leave-one-log-out score of a detector fitted with ``select="inner_cv"`` stays honest.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flightdata import HEALTHY

from ._persistence import moving_mean_scores, persistence_windows

__all__ = ["CANDIDATES", "balanced_accuracy", "grouped_folds", "inner_cv_scores"]

#: The candidate set of ``select="inner_cv"``, in order of preference (the first is the
#: fallback and wins ties): blocks {default, default + d_spread} x k {1, "auto"}.
CANDIDATES: tuple[dict[str, Any], ...] = (
    {"features": ("trim", "level", "u_spread"), "persist_windows": 1},
    {"features": ("trim", "level", "u_spread"), "persist_windows": "auto"},
    {"features": ("trim", "level", "u_spread", "d_spread"), "persist_windows": 1},
    {"features": ("trim", "level", "u_spread", "d_spread"), "persist_windows": "auto"},
)


def _group_label(labels: Sequence[str]) -> str:
    """The class a group stands for: its first fault label, else healthy."""
    faults = [lab for lab in labels if lab != HEALTHY]
    return faults[0] if faults else HEALTHY


def grouped_folds(
    groups: Sequence[str], labels: Sequence[Sequence[str]], n_folds: int, seed: int
) -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    r"""Grouped, class-stratified folds over flights: a group (log) is never split.

    Each group stands for one class (:func:`_group_label`: its fault label, healthy when
    it has none). The groups of a class with at least two groups are shuffled
    (``numpy.random.default_rng(seed)``) and dealt round robin to the folds, so every
    fold validates every such class and trains on it as well; the groups of a class with
    a single group are in every training set and never validated.

    Parameters
    ----------
    groups : sequence of str
        Group (log file) of each flight.
    labels : sequence of sequence of str
        Window labels of each flight.
    n_folds : int
        Most folds wanted; fewer when a validated class has fewer groups.
    seed : int
        Seed of the shuffle.

    Returns
    -------
    folds : list of (ndarray, ndarray)
        ``(train, validation)`` flight indices per fold; empty when fewer than two
        classes have two groups (nothing to validate: the caller falls back).
    note : str
        Why the folds are as they are (for ``cv_note_``).
    """
    keys = sorted(set(groups))
    cls = {}
    for g in keys:
        labs = [lab for gi, ls in zip(groups, labels) if gi == g for lab in ls]
        cls[g] = _group_label(labs)
    by_class: dict[str, list[str]] = {}
    for g in keys:
        by_class.setdefault(cls[g], []).append(g)
    valid = {c: gs for c, gs in sorted(by_class.items()) if len(gs) >= 2}
    single = sorted(c for c, gs in by_class.items() if len(gs) < 2)
    if len(valid) < 2:
        counts = {c: len(gs) for c, gs in sorted(by_class.items())}
        return [], f"fewer than two classes with two or more training logs {counts}"
    k = int(min(n_folds, min(len(gs) for gs in valid.values())))
    rng = np.random.default_rng(seed)
    fold_of: dict[str, int] = {}
    start = 0
    for gs in valid.values():
        for j, g in enumerate(rng.permutation(gs).tolist()):
            fold_of[g] = (start + j) % k
        start += len(gs)
    idx = np.arange(len(groups))
    fold = np.array([fold_of.get(g, -1) for g in groups])
    folds = [(idx[fold != f], idx[fold == f]) for f in range(k)]
    note = f"{k} grouped folds over {len(keys)} logs"
    if single:
        note += f"; classes {single} have one log: always trained on, never validated"
    return folds, note


def balanced_accuracy(truth: Sequence[str], decided: Sequence[str]) -> float:
    r"""Mean recall over the classes present in ``truth``,
    :math:`\frac{1}{|C|} \sum_{c \in C} \#\{\hat y = c, y = c\} / \#\{y = c\}`
    (scikit-learn's ``balanced_accuracy_score``)."""
    t = np.asarray(truth, dtype=object)
    d = np.asarray(decided, dtype=object)
    return float(np.mean([np.mean(d[t == c] == c) for c in sorted(set(t.tolist()))]))


def inner_cv_scores(
    det: Any,
    blocks_of: dict[tuple[str, ...], list[tuple[np.ndarray, list, str]]],
    folds: list[tuple[np.ndarray, np.ndarray]],
    window_s: float,
    candidates: Sequence[dict[str, Any]] = CANDIDATES,
) -> list[float]:
    r"""Balanced accuracy of each candidate on the inner validation windows.

    For each fold, a classifier per distinct feature set is trained on the training
    flights' windows (``det._train``, the detector's own pipeline and weights); every
    validation flight's class probabilities are averaged over the candidate's last
    :math:`k` windows of that flight (:func:`moving_mean_scores`) and the most probable
    class is its decision. The decisions of all folds are pooled, then scored.

    Parameters
    ----------
    det : WindowFeaturesDetector
        Supplies ``_train``, ``_references``, ``_centre`` and ``step_s``.
    blocks_of : dict
        Feature set -> per-flight ``(X, labels, aircraft)`` blocks.
    folds : list of (ndarray, ndarray)
        From :func:`grouped_folds`.
    window_s : float
        Window length, seconds (for ``persist_windows="auto"``).
    candidates : sequence of dict
        ``features`` and ``persist_windows`` of each candidate.

    Returns
    -------
    list of float
        One score per candidate, in (0, 1].
    """
    step = window_s if det.step_s is None else det.step_s
    ks = [persistence_windows(c.get("persist_windows", 1), window_s, step) for c in candidates]
    truth: list[str] = []
    decided: list[list[str]] = [[] for _ in candidates]
    for train, val in folds:
        probs = {}
        for feats, blocks in blocks_of.items():
            tr = [blocks[i] for i in train]
            refs = det._references(tr)
            pipe = det._train(tr, refs)
            probs[feats] = (
                [pipe.predict_proba(det._centre(blocks[i][0], blocks[i][2], refs)) for i in val],
                np.asarray(pipe.classes_, dtype=object),
            )
        first = blocks_of[next(iter(blocks_of))]
        truth.extend(lab for i in val for lab in first[i][1])
        for j, (c, k) in enumerate(zip(candidates, ks)):
            Ps, classes = probs[tuple(c["features"])]
            for P in Ps:
                S = moving_mean_scores(P, k)[0] if k > 1 else P
                decided[j].extend(classes[np.argmax(S, axis=1)].tolist())
    return [balanced_accuracy(truth, d) for d in decided]
