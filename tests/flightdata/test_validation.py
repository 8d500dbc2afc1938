"""The one parameter-validation module: messages, package errors, check_is_fitted."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError as SklearnNotFittedError

import classify._validation as cv
import detect._validation as dv
import sysid._validation as sv
from flightdata import (
    ClassificationError,
    DetectionError,
    FlightDataError,
    IdentificationError,
    NotFittedError,
)
from flightdata._validation import (
    check_alpha,
    check_int,
    check_is_fitted,
    check_option,
    check_positive,
)

ROOT = Path(__file__).resolve().parents[2]


def test_option_message_has_name_owner_sorted_options_and_value():
    with pytest.raises(FlightDataError) as info:
        check_option("mean", "mode", ("sum", "max", "abs"), owner="SPRTDetector")
    assert str(info.value) == (
        "parameter 'mode' of SPRTDetector must be one of ['abs', 'max', 'sum'], got 'mean'"
    )
    # a non-string never matches, even if it compares equal to nothing else
    with pytest.raises(FlightDataError, match="got 3"):
        check_option(3, "mode", ("sum",))
    assert check_option("sum", "mode", ("sum",)) == "sum"


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "x", None, True])
def test_positive_refuses(bad):
    with pytest.raises(FlightDataError, match=r"parameter 'fs' of Flight must be a positive"):
        check_positive(bad, "fs", owner="Flight")


def test_positive_with_minimum_and_accepts():
    assert check_positive(2, "k", minimum=1.0) == 2.0
    with pytest.raises(FlightDataError, match="greater than 1.0, got 1"):
        check_positive(1, "k", minimum=1.0)


@pytest.mark.parametrize("bad", [0, 1, 1.5, -0.1, "five", None, float("nan"), True])
def test_alpha_refuses(bad):
    with pytest.raises(FlightDataError, match="must lie strictly between 0 and 1"):
        check_alpha(bad, owner="ChiSquareDetector")


def test_int_refuses_bools_floats_and_small_values():
    assert check_int(np.int64(3), "na", minimum=1) == 3
    for bad in (True, 2.0, "2", 0):
        with pytest.raises(FlightDataError, match=r"'na' of VARX must be an integer >= 1"):
            check_int(bad, "na", owner="VARX", minimum=1)


@pytest.mark.parametrize(
    ("module", "error"),
    [(sv, IdentificationError), (cv, ClassificationError), (dv, DetectionError)],
)
def test_each_package_raises_its_own_error_with_the_shared_message(module, error):
    with pytest.raises(error) as info:
        module.check_option("z", "trend", ("n", "c"), owner="X")
    assert str(info.value) == "parameter 'trend' of X must be one of ['c', 'n'], got 'z'"
    assert not isinstance(info.value, FlightDataError)


def test_check_is_fitted_names_class_and_says_what_to_call():
    class Est:
        def __init__(self):
            self.alpha = 1

        @classmethod
        def load(cls, path):
            return cls()

    est = Est()
    with pytest.raises(NotFittedError, match=r"this Est is not fitted yet; call fit\(\) or Est"):
        check_is_fitted(est)
    est.coef_ = 1
    check_is_fitted(est)
    with pytest.raises(NotFittedError):
        check_is_fitted(est, ("coef_", "classes_"))
    check_is_fitted(est, "coef_")


def test_not_fitted_error_is_also_sklearns_and_the_builtins():
    err = NotFittedError("x")
    assert isinstance(err, SklearnNotFittedError)
    assert isinstance(err, ValueError) and isinstance(err, AttributeError)


def _definitions(names: set[str]) -> list[str]:
    out = []
    for pkg in ("flightdata", "sysid", "classify", "detect", "reports"):
        for path in (ROOT / pkg).rglob("*.py"):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef | ast.ClassDef) and node.name in names:
                    out.append(f"{path.relative_to(ROOT)}:{node.name}")
    return sorted(out)


def test_one_definition_of_each_shared_rule():
    """The rules repeated in three packages before live in flightdata/_validation.py only."""
    shared = {
        "check_option",
        "check_positive",
        "check_alpha",
        "check_is_fitted",
        "_check_is_fitted",
        "check_positive_float",
    }
    found = _definitions(shared)
    assert found == sorted(
        f"flightdata/_validation.py:{n}"
        for n in shared - {"_check_is_fitted", "check_positive_float"}
    )
    # and no NotFittedError subclass anywhere: one class for every package
    subclasses = []
    for pkg in ("flightdata", "sysid", "classify", "detect", "reports"):
        for path in (ROOT / pkg).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ClassDef):
                    bases = {getattr(b, "id", getattr(b, "attr", "")) for b in node.bases}
                    if bases & {"NotFittedError", "_SklearnNotFittedError"}:
                        subclasses.append(f"{path.relative_to(ROOT)}:{node.name}")
    assert subclasses == ["flightdata/_errors.py:NotFittedError"]
