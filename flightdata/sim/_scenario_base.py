"""What every scenario function shares: argument checks, class sizes, the cache, the tags.

A scenario call is costly (tens of simulated flights), and tests and studies ask for the
same ones again; :func:`cached` and :func:`store` keep the last calls' flights in this
process and hand out copies. :func:`tag` writes ``meta["scenario"]`` and the seed.
"""

from __future__ import annotations

import json
from collections import OrderedDict
from typing import Any

import numpy as np

from .._errors import SimulationError
from .._flight import Flight

__all__ = [
    "cache_key",
    "cached",
    "check_count",
    "check_seed",
    "clear_cache",
    "split_counts",
    "store",
    "tag",
]


def check_seed(seed: Any, owner: str) -> int:
    if not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise SimulationError(
            f"parameter 'seed' of scenarios.{owner} must be an int >= 0, got {seed!r}"
        )
    return int(seed)


def check_count(value: Any, name: str, owner: str) -> int | None:
    if value is None:
        return None
    if not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise SimulationError(
            f"parameter {name!r} of scenarios.{owner} must be an int >= 1 or None, got {value!r}"
        )
    return int(value)


def split_counts(total: int, paper_train: int, paper_total: int) -> tuple[int, int]:
    """Training and test flights when a class is scaled from ``paper_total`` to ``total``."""
    if total == paper_total:
        return paper_train, paper_total - paper_train
    if paper_train == 0:
        return 0, total
    if paper_train == paper_total:
        return total, 0
    train = min(paper_train, max(1, total // 2))
    return train, total - train


#: Flights of earlier calls, by call arguments (most recent last).
_CACHE: OrderedDict[str, list[Flight]] = OrderedDict()
_CACHE_SIZE = 8


def cache_key(*args: Any) -> str:
    return json.dumps(args, sort_keys=True, default=repr)


def _copies(flights: list[Flight]) -> list[Flight]:
    # arrays are read-only and shared; meta is deep-copied by Flight.replace
    return [f.replace() for f in flights]


def store(key: str, flights: list[Flight]) -> list[Flight]:
    _CACHE[key] = flights
    _CACHE.move_to_end(key)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return _copies(flights)


def cached(key: str) -> list[Flight] | None:
    """Copies of the flights stored under ``key``, or None."""
    return _copies(_CACHE[key]) if key in _CACHE else None


def clear_cache() -> None:
    """Forget the flights kept from earlier scenario calls."""
    _CACHE.clear()


def tag(flights: list[Flight], scenario: str, seed: int) -> list[Flight]:
    for f in flights:
        f.meta["scenario"] = scenario
        f.meta["scenario_seed"] = seed
        f.meta["seed"] = seed
    return flights
