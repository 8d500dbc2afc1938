"""Small checks of configuration values, each raising one :class:`~flightdata.ConfigError`
that names the key (shared by :mod:`.config` and :mod:`.logspecs`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from flightdata import ConfigError


def _fmt(options: Sequence[str]) -> str:
    return "[" + ", ".join(repr(o) for o in sorted(options)) + "]"


def _check_keys(table: Mapping[str, Any], allowed: Sequence[str], key: str) -> None:
    unknown = sorted(k for k in table if k not in allowed)
    if unknown:
        where = f"{key}.{unknown[0]}" if key else unknown[0]
        raise ConfigError(
            f"configuration key {where!r} is not known; the keys allowed "
            f"{'in ' + repr(key) if key else 'at the top level'} are {_fmt(allowed)}; "
            "check the spelling"
        )


def _table(value: Any, key: str) -> Mapping[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"configuration key {key!r} must be a table (TOML [section] or inline "
            f"{{...}}), got {type(value).__name__} {value!r}"
        )
    return value


def _int(value: Any, key: str, *, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"configuration key {key!r} must be an integer >= {minimum}, got {value!r}"
        )
    if float(value) != int(value) or int(value) < minimum:
        raise ConfigError(
            f"configuration key {key!r} must be an integer >= {minimum}, got {value!r}"
        )
    return int(value)


def _positive(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"configuration key {key!r} must be a positive number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ConfigError(f"configuration key {key!r} must be a positive number, got {value!r}")
    return v


def _choice(value: Any, options: Sequence[str], key: str) -> str:
    if value not in options:
        raise ConfigError(
            f"configuration key {key!r} must be one of {_fmt(options)}, got {value!r}"
        )
    return str(value)
