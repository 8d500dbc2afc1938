"""Field specs of model-file bodies: what each stored value must be (used on load).

A loader describes its body as a dict of :class:`Field` objects (nested dicts for
nested objects); :meth:`flightdata._modelfile.ModelFile.fields` checks that exactly those
keys are present and converts each value, naming the field, what it must be and what
it is, much as scikit-learn's ``_param_validation`` constraints do for parameters.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Field", "AnyJSON", "Int", "Real", "Str", "Bool", "Names", "Labels"]

#: How non-finite floats are stored in the JSON body (standard JSON has no NaN).
NONFINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


class _Bad(Exception):
    """A field value that does not pass its spec (the message, without the file)."""


class Field:
    """A check of one body value; ``check(value, where)`` returns it converted."""

    what = "a JSON value"

    def check(self, value: Any, where: str) -> Any:
        return value

    def fail(self, value: Any, where: str) -> None:
        shown = repr(value) if len(repr(value)) < 80 else repr(value)[:77] + "..."
        raise _Bad(f"field {where!r} must be {self.what}, got {shown}")


class AnyJSON(Field):
    """Any JSON value, passed through (checked by the model's own constructor)."""


@dataclass
class Int(Field):
    """An integer (not a bool) ``>= minimum``."""

    minimum: int = 0

    @property
    def what(self) -> str:  # type: ignore[override]
        return f"an integer >= {self.minimum}"

    def check(self, value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < self.minimum:
            self.fail(value, where)
        return int(value)


@dataclass
class Real(Field):
    """A float; ``finite`` refuses NaN/inf, ``positive`` requires > 0, ``none`` allows null."""

    finite: bool = True
    positive: bool = False
    none: bool = False

    @property
    def what(self) -> str:  # type: ignore[override]
        s = "a positive number" if self.positive else "a number"
        s += "" if not self.finite else " (finite)"
        return s + (" or null" if self.none else "")

    def check(self, value: Any, where: str) -> float | None:
        if value is None and self.none:
            return None
        if isinstance(value, str) and value in NONFINITE and not self.finite:
            return NONFINITE[value]
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(value, where)
        v = float(value)
        if (self.finite and not math.isfinite(v)) or (self.positive and not v > 0):
            self.fail(value, where)
        return v


@dataclass
class Str(Field):
    """A string, one of ``options`` when given."""

    options: Sequence[str] | None = None

    @property
    def what(self) -> str:  # type: ignore[override]
        return "a string" if self.options is None else f"one of {sorted(self.options)}"

    def check(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or (self.options is not None and value not in self.options):
            self.fail(value, where)
        return value


class Bool(Field):
    """true or false."""

    what = "true or false"

    def check(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            self.fail(value, where)
        return value


@dataclass
class Names(Field):
    """A list of strings (channel or flight names), distinct when ``unique``."""

    unique: bool = True
    length: int | None = None

    @property
    def what(self) -> str:  # type: ignore[override]
        n = "" if self.length is None else f"{self.length} "
        return f"a list of {n}{'distinct ' if self.unique else ''}strings"

    def check(self, value: Any, where: str) -> list[str]:
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
        if ok and self.unique:
            ok = len(set(value)) == len(value)
        if ok and self.length is not None:
            ok = len(value) == self.length
        if not ok:
            self.fail(value, where)
        return list(value)


@dataclass
class Labels(Field):
    """Class labels: two or more distinct values of one type, sorted unless ``first``.

    ``first`` is a label that must come first, followed by the others sorted (the
    detectors' ``["healthy", faults...]``); otherwise the whole list must be sorted, as
    ``np.unique`` makes a classifier's ``classes_``. A reordered class list therefore
    fails even when its hashes were recomputed.
    """

    first: str | None = None

    @property
    def what(self) -> str:  # type: ignore[override]
        if self.first is not None:
            return f"a list of distinct class labels, {self.first!r} first and the rest sorted"
        return "a sorted list of two or more distinct class labels of one type"

    def check(self, value: Any, where: str) -> list[Any]:
        ok = isinstance(value, list) and len(value) >= 2
        if ok:
            kinds = {type(v) for v in value}
            ok = kinds in ({str}, {int}, {float}, {bool}) and len(set(value)) == len(value)
        if ok:
            rest = value
            if self.first is not None:
                ok = value[0] == self.first
                rest = value[1:]
            ok = ok and rest == sorted(rest)
        if not ok:
            self.fail(value, where)
        return list(value)
