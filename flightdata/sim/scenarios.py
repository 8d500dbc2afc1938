"""The experimental protocols of the two methods in DESIGN.md, as simulated flight sets.

``mambo()``
    TSNN quad protocol (Dutta et al.): Parrot Mambo class quad, 200 Hz, hover at 1.1 m,
    front rotor (rotor 1, front-right) losing 10 % or 20 % of its commanded speed at
    t = 20 s. 16 healthy flights (3 for training), 8 with 10 % loss (3 for training),
    8 with 20 % loss (all for testing). Healthy steady segment 5-10 s, fault-compensated
    steady segment 30-45 s (:func:`healthy_segment`, :func:`fault_segment`).
``hexacopter()``
    TSNN hexa protocol: 8.65 kg hexa-x, 10 Hz log, 60 s hovers under wind whose
    intensity changes from day to day; 3 healthy flights (2 for training) and 15 each
    with a 16.67 % tip-loss propeller on the front (motor 3), side (motor 1) or back
    (motor 6) rotor (10 for training, 5 for testing each).
``ardrone()``
    Wavelet-packet + LSTM protocol: AR.Drone class quad, 200 Hz gyro, hover; healthy,
    5 % blade mass loss on the propellers of rotors 1 and 2 (``"broken5"``) and 15 % on
    rotors 2 and 4 (``"broken15"``). The steady airborne parts give exactly 277 / 91 / 77
    training and 200 / 50 / 50 test one-second windows. One propeller set per class
    (``propellers="per_class"``), as the paper flew, or a new one per flight.

Every flight carries ``label`` and ``meta["split"]`` (``"train"`` / ``"test"``),
``meta["scenario"]``, ``meta["severity"]``, ``meta["fault"]``, ``meta["seed"]`` (the
scenario seed) and ``meta["spawn_key"]``. Each flight draws its own random inputs from a
child of ``np.random.SeedSequence(seed)`` (``spawn``), so a scenario is bit-identical for
a given seed and its flights are independent.

Each protocol is its own module (:mod:`._mambo`, :mod:`._hexacopter`, :mod:`._ardrone`);
the segments and the split are in :mod:`._segments`, the shared argument checks and the
cache in :mod:`._scenario_base`. This module is the registry (:class:`Scenario`,
:data:`SCENARIOS`, :func:`get`) and the one place to import them from.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from .._errors import SimulationError
from .._flight import Flight
from ._ardrone import ARDRONE_VIBRATION, ARDRONE_WINDOWS, ardrone
from ._hexacopter import hexacopter
from ._mambo import mambo
from ._scenario_base import clear_cache
from ._segments import (
    MAMBO_FAULT_SEGMENT_S,
    MAMBO_HEALTHY_SEGMENT_S,
    fault_segment,
    healthy_segment,
    split,
    steady_segment,
)

__all__ = [
    "SCENARIOS",
    "Scenario",
    "MAMBO_HEALTHY_SEGMENT_S",
    "MAMBO_FAULT_SEGMENT_S",
    "ARDRONE_WINDOWS",
    "ARDRONE_VIBRATION",
    "mambo",
    "hexacopter",
    "ardrone",
    "get",
    "healthy_segment",
    "fault_segment",
    "steady_segment",
    "split",
    "clear_cache",
]


#: The scenarios by name.
@dataclasses.dataclass(frozen=True)
class Scenario:
    """One entry of the scenario registry: the function and what a report needs to know.

    Calling the entry calls the function, so ``get("mambo")(seed=0)`` simulates.

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"mambo"``.
    function : callable
        ``function(seed=0, *, quick=False, progress=False, ...) -> list[Flight]``.
    window_s, step_s : float
        Default window length and step, s (the paper's window geometry).
    paper : str
        The protocol it reproduces, e.g. ``"TSNN quad"``.

    Examples
    --------
    >>> from flightdata.sim import scenarios
    >>> entry = scenarios.get("hexacopter")
    >>> entry.window_s, entry.step_s, entry.paper
    (10.0, 1.0, 'TSNN hexa')
    """

    name: str
    function: Callable[..., list[Flight]]
    window_s: float
    step_s: float
    paper: str

    def __call__(self, *args: Any, **kwargs: Any) -> list[Flight]:
        """Simulate the scenario: ``self.function(*args, **kwargs)``."""
        return self.function(*args, **kwargs)


#: The built-in scenarios by name, with their default windows and the paper they follow.
SCENARIOS: dict[str, Scenario] = {
    "ardrone": Scenario("ardrone", ardrone, 1.0, 1.0, "wavelet LSTM"),
    "hexacopter": Scenario("hexacopter", hexacopter, 10.0, 1.0, "TSNN hexa"),
    "mambo": Scenario("mambo", mambo, 1.0, 1.0, "TSNN quad"),
}


def get(name: str) -> Scenario:
    """The registry entry called ``name`` (callable like its scenario function).

    Raises
    ------
    SimulationError
        If there is no such scenario; the message lists the known ones, sorted.
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        raise SimulationError(
            f"unknown scenario {name!r}; the scenarios are {sorted(SCENARIOS)}"
        ) from None
