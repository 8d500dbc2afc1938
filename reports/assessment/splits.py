"""Train/test splits of an assessment: how a split name resolves, the folds it gives, and
the check that every class has training flights. Written once, used both when a
configuration is validated (logs and ready flights: before any log is read) and when a
scenario's flights exist (after simulation).

Splits, by name:

``"loo"``
    Leave one flight out: one fold per flight, tested on it and trained on the others;
    with ``groups`` (the log file of each flight), one fold per log, so the airborne
    segments of one log are held out together.
``"assigned"``
    User logs marked ``split = "train"`` or ``"test"`` per glob: one fold.
``"meta"``
    Flights marked ``meta["split"]`` (the scenarios mark theirs): one fold.
``"auto"``
    ``"meta"`` when every flight is marked, else ``"loo"``.

Examples
--------
>>> resolve_split("auto", ["train", "test", "test"], "datasets.s")
'meta'
>>> make_folds("loo", [None, None, None])
[((1, 2), (0,)), ((0, 2), (1,)), ((0, 1), (2,))]
>>> make_folds("loo", [None, None, None], groups=["a.bin", "a.bin", "b.bin"])
[((2,), (0, 1)), ((0, 1), (2,))]
"""

from __future__ import annotations

from collections.abc import Sequence

from flightdata import HEALTHY, ConfigError

__all__ = ["MARKS", "SPLITS", "check_training", "make_folds", "resolve_split"]

#: Split names a configuration may give.
SPLITS = ("assigned", "auto", "loo", "meta")
#: The marks a flight or log may carry.
MARKS = ("test", "train")

#: A fold: (training flight indices, test flight indices).
Fold = tuple[tuple[int, ...], tuple[int, ...]]


def _fmt(options: Sequence[str]) -> str:
    return "[" + ", ".join(repr(o) for o in sorted(options)) + "]"


def resolve_split(split: str, marks: Sequence[str | None], key: str) -> str:
    """The split that runs: ``"auto"`` and ``"meta"`` become ``"meta"`` or ``"loo"``.

    Parameters
    ----------
    split : str
        One of :data:`SPLITS`.
    marks : sequence of str or None
        Each flight's ``"train"``/``"test"`` mark (None when it has none).
    key : str
        The dataset's configuration key, named in the error.

    Raises
    ------
    ConfigError
        For ``"meta"`` when some flight has no mark.
    """
    if split not in ("auto", "meta"):
        return split
    if marks and all(m in MARKS for m in marks):
        return "meta"
    if split == "meta":
        raise ConfigError(
            f"configuration key '{key}.split' = 'meta' needs meta['split'] ('train' or "
            "'test') on every flight, and some flights have none; set it or use 'loo'"
        )
    return "loo"


def make_folds(
    split: str, marks: Sequence[str | None], groups: Sequence[str] | None = None
) -> list[Fold]:
    """The folds of a resolved split (``"loo"``, ``"assigned"`` or ``"meta"``).

    Parameters
    ----------
    split : str
        A split returned by :func:`resolve_split`.
    marks : sequence of str or None
        Each flight's mark; flights marked neither ``"train"`` nor ``"test"`` are unused
        by a one-fold split.
    groups : sequence of str, optional
        Each flight's group (its log file): ``"loo"`` then holds out one group per fold,
        in the order the groups first appear. Default: every flight its own group.

    Returns
    -------
    list of (tuple of int, tuple of int)
        Training and test indices of each fold.
    """
    idx = range(len(marks))
    if split in ("assigned", "meta"):
        train = tuple(i for i in idx if marks[i] == "train")
        test = tuple(i for i in idx if marks[i] == "test")
        return [(train, test)]
    keys = list(idx) if groups is None else list(groups)
    folds = []
    for g in dict.fromkeys(keys):
        test = tuple(i for i in idx if keys[i] == g)
        folds.append((tuple(i for i in idx if keys[i] != g), test))
    return folds


def check_training(
    key: str,
    split: str,
    labels: Sequence[str],
    marks: Sequence[str | None],
    *,
    groups: Sequence[str] | None = None,
    healthy_before_onset: bool = False,
) -> None:
    """Every class needs training flights in every fold, and healthy must be a class.

    Parameters
    ----------
    key : str
        Configuration key named in the error (e.g. ``"datasets.hover.logs"``).
    split : str
        A resolved split.
    labels, marks : sequence
        Each flight's class and ``"train"``/``"test"`` mark.
    groups : sequence of str, optional
        Each flight's log file (see :func:`make_folds`): leave-one-out counts logs.
    healthy_before_onset : bool, default=False
        The dataset's ``healthy_before_onset``: the part of every faulty log before its
        fault onset trains as healthy flight, so no log need be labelled healthy, and a
        fault class may have one log (held out, it is named only by detectors that need
        no examples of it: the statistical tests name the rotor from the mixer).

    Raises
    ------
    ConfigError
        When there is no healthy flight; with leave-one-flight-out, when a class has one
        flight; with a one-fold split, when a class has no training flight or the healthy
        class no test flight (false alarms could not be measured).
    """
    counts: dict[str, dict[str, int]] = {}
    seen: dict[str, set] = {}
    for i, (label, mark) in enumerate(zip(labels, marks)):
        c = counts.setdefault(label, {"all": 0, "train": 0, "test": 0})
        seen.setdefault(label, set()).add(i if groups is None else groups[i])
        c["all"] = len(seen[label])
        if mark in MARKS:
            c[mark] += 1
    if HEALTHY not in counts and not healthy_before_onset:
        raise ConfigError(
            f"configuration key '{key}' has no {HEALTHY!r} flights (labels found: "
            f"{_fmt(counts)}); the healthy model needs at least one healthy flight. When "
            "every log has a fault that starts in flight (an onset rule), set "
            "healthy_before_onset = true: the part before each onset then trains as healthy"
        )
    for label in sorted(counts):
        c = counts[label]
        if split == "loo" and c["all"] < 2 and not healthy_before_onset:
            raise ConfigError(
                f"configuration key '{key}' class {label!r} has one flight, so "
                "leave-one-flight-out leaves it no training flight when that flight is "
                "held out; add a flight of this class, use split = 'assigned', or (faults "
                "that start in flight, named by a statistical test) set "
                "healthy_before_onset = true"
            )
        if split != "loo" and c["train"] < 1:
            raise ConfigError(
                f"configuration key '{key}' class {label!r} has no training flights "
                f"({c['test']} test flight(s)); mark at least one of its flights "
                "split = 'train'"
            )
        if split != "loo" and label == HEALTHY and c["test"] < 1:
            raise ConfigError(
                f"configuration key '{key}' class {label!r} has no test flights, so "
                "false alarms cannot be measured; mark one of its flights split = 'test'"
            )
