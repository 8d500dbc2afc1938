"""flightdata.sim: the multirotor simulator and the papers' seed-protocol scenarios.

Airframe presets (:mod:`._airframes`), rigid-body dynamics (:mod:`._dynamics`), the
cascaded PID controller and mixer (:mod:`._control`), sensors and vibration
(:mod:`._sensors`), wind (:mod:`._wind`), rotor faults (:mod:`._faults`), the vectorised
simulator (:mod:`._simulate`) and the scenario registry (:mod:`.scenarios`).
"""

from . import scenarios
from ._faults import RotorFault
from ._simulate import MANEUVERS, simulate, simulate_batch
from ._wind import Wind

__all__ = ["MANEUVERS", "RotorFault", "Wind", "scenarios", "simulate", "simulate_batch"]
