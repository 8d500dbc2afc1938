"""reports.assessment.splits: split resolution, folds and the training-class check, once
for configurations and for simulated flights."""

from __future__ import annotations

import pytest

from flightdata import ConfigError
from reports.assessment.splits import check_training, make_folds, resolve_split


def test_auto_resolves_to_meta_only_when_every_flight_is_marked():
    assert resolve_split("auto", ["train", "test"], "d") == "meta"
    assert resolve_split("auto", ["train", None], "d") == "loo"
    assert resolve_split("loo", ["train", "test"], "d") == "loo"
    with pytest.raises(ConfigError, match=r"'d\.split' = 'meta'"):
        resolve_split("meta", ["train", None], "d")


def test_folds_cover_every_flight_once():
    loo = make_folds("loo", [None] * 4)
    assert [te for _tr, te in loo] == [(0,), (1,), (2,), (3,)]
    assert all(set(tr) | set(te) == {0, 1, 2, 3} and not set(tr) & set(te) for tr, te in loo)
    assert make_folds("meta", ["train", "test", "x", "train"]) == [((0, 3), (1,))]


@pytest.mark.parametrize(
    ("split", "labels", "marks", "match"),
    [
        ("loo", ["cut", "cut"], [None, None], "no 'healthy' flights"),
        ("loo", ["healthy", "healthy", "cut"], [None] * 3, "'cut' has one flight"),
        ("meta", ["healthy", "healthy", "cut"], ["train", "test", "test"], "'cut' has no train"),
        ("meta", ["healthy", "cut"], ["train", "train"], "'healthy' has no test flights"),
    ],
)
def test_training_check_names_the_class(split, labels, marks, match):
    with pytest.raises(ConfigError, match=match):
        check_training("datasets.x", split, labels, marks)


def test_training_check_passes_a_usable_split():
    check_training("d", "loo", ["healthy", "healthy", "cut", "cut"], [None] * 4)
    check_training("d", "meta", ["healthy", "healthy", "cut"], ["train", "test", "train"])
