"""Rotor and propeller faults for the simulator.

Three physical faults, each from a settable onset time on one rotor:

thrust loss
    The motor delivers ``(1 - thrust_loss)`` times the commanded rotor speed, as the TSNN
    paper (Dutta et al.) emulates a degraded rotor by multiplying the speed command by
    0.9 and 0.8 for its "10 %" and "20 %" cases. The logged input stays the controller's
    command, so the controller's compensation shows in the logged trims.
propeller tip loss
    The diameter shrinks by the fraction ``tip_loss``. With :math:`T = C_T\\rho n^2 D^4`
    and :math:`Q = C_Q\\rho n^2 D^5` the coefficients scale by :math:`(1-\\delta)^4` and
    :math:`(1-\\delta)^5` (same :math:`C_T, C_Q`); 16.67 % tip loss halves the thrust at
    a given speed (factor 0.482).
blade mass loss
    One blade of each rotor in ``blades`` loses the fraction ``mass_loss`` of its mass at
    ``Airframe.loss_radius`` of the blade radius, a static imbalance
    :math:`\\epsilon = \\Delta m\\, r` that spins with the rotor and shakes the airframe at
    the rotor frequency (see :mod:`flightdata.sim._sensors`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._errors import SimulationError

__all__ = ["RotorFault", "FaultArrays", "fault_arrays", "check_onsets"]


@dataclass(frozen=True)
class RotorFault:
    """A fault on one rotor (and optionally broken blades on several), from ``onset_s``.

    Parameters
    ----------
    rotor : int, default=1
        Faulty rotor, 1-based (``w1`` / ``C1`` is rotor 1).
    onset_s : float, default=0.0
        Time the fault appears, s from the start of the flight.
    thrust_loss : float, default=0.0
        Fraction lost from the commanded rotor speed, in [0, 1).
    tip_loss : float, default=0.0
        Fraction of the propeller diameter lost, in [0, 1).
    mass_loss : float, default=0.0
        Fraction of one blade's mass lost, in [0, 1).
    blades : tuple of int, optional
        Rotors (1-based) whose propeller carries the broken blade; default ``(rotor,)``.
        The AR.Drone protocol's "blades 1 and 2" is ``blades=(1, 2)``.

    Examples
    --------
    >>> from flightdata import RotorFault
    >>> RotorFault(rotor=1, onset_s=20.0, thrust_loss=0.2).to_dict()["thrust_loss"]
    0.2
    """

    rotor: int = 1
    onset_s: float = 0.0
    thrust_loss: float = 0.0
    tip_loss: float = 0.0
    mass_loss: float = 0.0
    blades: tuple[int, ...] | None = None

    @property
    def blade_rotors(self) -> tuple[int, ...]:
        """Rotors (1-based) whose propeller has the broken blade."""
        return tuple(self.blades) if self.blades is not None else (int(self.rotor),)

    def validate(self, n_rotors: int) -> RotorFault:
        """Check the fault against an airframe with ``n_rotors`` rotors.

        Raises
        ------
        SimulationError
            If a rotor index is out of range, the onset negative, a fraction outside
            [0, 1), or all three fractions 0 (a fault label with no fault).
        """
        for r in (self.rotor, *self.blade_rotors):
            if not isinstance(r, (int, np.integer)) or not 1 <= int(r) <= n_rotors:
                raise SimulationError(
                    f"RotorFault rotor index {r!r} is out of range: this airframe has "
                    f"{n_rotors} rotors, numbered 1..{n_rotors}; pass rotor (and blades) "
                    "as 1-based integers"
                )
        onset = float(self.onset_s)
        if not math.isfinite(onset) or onset < 0:
            raise SimulationError(
                f"RotorFault.onset_s must be a finite time >= 0 s, got {self.onset_s!r}"
            )
        for name in ("thrust_loss", "tip_loss", "mass_loss"):
            v = float(getattr(self, name))
            if not 0.0 <= v < 1.0:
                raise SimulationError(
                    f"RotorFault.{name} must be a fraction in [0, 1), got {v!r}; write 10 % as 0.1"
                )
        if not (self.thrust_loss > 0 or self.tip_loss > 0 or self.mass_loss > 0):
            raise SimulationError(
                f"RotorFault(rotor={self.rotor}) has thrust_loss = tip_loss = mass_loss = 0, so "
                f"the flight would be labelled rotor{self.rotor} with no fault in it; set a "
                "severity (e.g. thrust_loss=0.2) or pass fault=None for a healthy flight"
            )
        return self

    def to_dict(self) -> dict[str, Any]:
        """The fields as a JSON-friendly dict (``blades`` as a list of the blade rotors)."""
        d = asdict(self)
        d["blades"] = list(self.blade_rotors)
        return d


@dataclass(frozen=True)
class FaultArrays:
    """Per-rotor, per-flight fault parameters of a batch, arrays of shape (n, B).

    Attributes
    ----------
    onset : ndarray
        Onset time of the rotor's thrust and tip fault, s (``inf`` when none).
    speed_factor : ndarray
        Factor on the speed command after onset.
    kt_factor, kq_factor : ndarray
        Factors on ``k_T`` and ``k_Q`` after onset.
    mass_loss : ndarray
        Blade mass-loss fraction.
    mass_onset : ndarray
        Onset of the mass loss, s (``inf`` when none).
    """

    onset: np.ndarray
    speed_factor: np.ndarray
    kt_factor: np.ndarray
    kq_factor: np.ndarray
    mass_loss: np.ndarray
    mass_onset: np.ndarray


def _as_list(fault: RotorFault | Sequence[RotorFault] | None) -> list[RotorFault]:
    if fault is None:
        return []
    if isinstance(fault, RotorFault):
        return [fault]
    items = list(fault)
    for f in items:
        if not isinstance(f, RotorFault):
            raise SimulationError(
                f"parameter 'fault' of simulate must be a RotorFault, a sequence of them or "
                f"None, got an item of type {type(f).__name__}"
            )
    return items


def fault_arrays(
    faults: Sequence[RotorFault | Sequence[RotorFault] | None], n_rotors: int
) -> FaultArrays:
    """Stack the faults of B flights into per-rotor arrays (see :class:`FaultArrays`)."""
    B = len(faults)
    onset = np.full((n_rotors, B), np.inf)
    speed = np.ones((n_rotors, B))
    kt = np.ones((n_rotors, B))
    kq = np.ones((n_rotors, B))
    ml = np.zeros((n_rotors, B))
    ml_on = np.full((n_rotors, B), np.inf)
    for b, fault in enumerate(faults):
        for f in _as_list(fault):
            f.validate(n_rotors)
            i = int(f.rotor) - 1
            if f.thrust_loss > 0 or f.tip_loss > 0:
                onset[i, b] = min(onset[i, b], float(f.onset_s))
                speed[i, b] *= 1.0 - f.thrust_loss
                kt[i, b] *= (1.0 - f.tip_loss) ** 4
                kq[i, b] *= (1.0 - f.tip_loss) ** 5
            if f.mass_loss > 0:
                for r in f.blade_rotors:
                    ml[r - 1, b] += f.mass_loss
                    ml_on[r - 1, b] = min(ml_on[r - 1, b], float(f.onset_s))
    return FaultArrays(onset, speed, kt, kq, ml, ml_on)


def check_onsets(
    faults: Sequence[RotorFault | Sequence[RotorFault] | None],
    last_s: Sequence[float],
    names: Sequence[str | None] | None = None,
) -> None:
    """Refuse a fault that starts after the last sample of its flight.

    Such a flight would carry a fault label (``rotor1``) and a fault in ``meta`` but no
    faulty sample: a silent wrong answer.

    Parameters
    ----------
    faults : sequence
        Per flight a :class:`RotorFault`, a sequence of them, or None.
    last_s : sequence of float
        Per flight, the time of its last sample, s from the start.
    names : sequence of str, optional
        Per flight, a name for the message.

    Raises
    ------
    SimulationError
        Naming the fault, the flight and the latest onset it allows.
    """
    for b, (fault, end) in enumerate(zip(faults, last_s)):
        for f in _as_list(fault):
            if float(f.onset_s) > end + 1e-9:
                who = f"flight {names[b]!r}" if names and names[b] else f"flight {b}"
                raise SimulationError(
                    f"RotorFault(rotor={f.rotor}, onset_s={f.onset_s}) of {who} starts after "
                    f"the flight ends (its last sample is at {end:.6g} s), so the flight would "
                    f"be labelled faulty with no fault in it; pass onset_s <= {end:.6g} s, a "
                    "longer duration_s, or fault=None for a healthy flight"
                )


def fault_meta(fault: RotorFault | Sequence[RotorFault] | None) -> Any:
    """JSON-friendly description: a dict (one fault), a list of dicts, or None."""
    items = _as_list(fault)
    if not items:
        return None
    if len(items) == 1:
        return items[0].to_dict()
    return [f.to_dict() for f in items]


def fault_onset(fault: RotorFault | Sequence[RotorFault] | None) -> float | None:
    """Earliest onset among the faults, s, or None when healthy."""
    items = _as_list(fault)
    return min(float(f.onset_s) for f in items) if items else None
