"""The steady segments of a scenario flight, and its train/test split.

The Mambo protocol studies two steady stretches of each flight: a healthy one before the
fault and a fault-compensated one after it (:func:`healthy_segment`,
:func:`fault_segment`); every scenario flight carries ``meta["split"]`` (:func:`split`).
"""

from __future__ import annotations

from collections.abc import Sequence

from .._errors import SimulationError
from .._flight import HEALTHY, Flight

__all__ = [
    "MAMBO_FAULT_SEGMENT_S",
    "MAMBO_HEALTHY_SEGMENT_S",
    "fault_segment",
    "healthy_segment",
    "split",
    "steady_segment",
]

#: The healthy steady segment of the Mambo protocol, s (half-open, 1000 samples at 200 Hz).
MAMBO_HEALTHY_SEGMENT_S = (5.0, 10.0)
#: The fault-compensated steady segment of the Mambo protocol, s.
MAMBO_FAULT_SEGMENT_S = (30.0, 45.0)


def _half_open(flight: Flight, segment: Sequence[float]) -> Flight:
    t0, t1 = float(segment[0]), float(segment[1])
    if flight.t[-1] < t1 - 1.0 / flight.fs - 1e-9 or flight.t[0] > t0 + 1e-9:
        raise SimulationError(
            f"flight {flight.name!r} spans {flight.t[0]:.6g}..{flight.t[-1]:.6g} s and does "
            f"not hold the segment [{t0}, {t1}) s; simulate it longer (duration_s)"
        )
    return flight.slice_time(t0, t1 - 0.5 / flight.fs)


def healthy_segment(flight: Flight) -> Flight:
    """The healthy steady segment ``[t0, t1)`` of a scenario flight.

    ``meta["healthy_segment_s"]`` when set (the Mambo protocol: 5-10 s, 1000 samples at
    200 Hz), else :data:`MAMBO_HEALTHY_SEGMENT_S`.

    Raises
    ------
    SimulationError
        If the flight is shorter than the segment.
    """
    return _half_open(flight, flight.meta.get("healthy_segment_s", MAMBO_HEALTHY_SEGMENT_S))


def fault_segment(flight: Flight) -> Flight:
    """The fault-compensated steady segment ``[t0, t1)`` of a scenario flight.

    ``meta["fault_segment_s"]`` when set (the Mambo protocol: 30-45 s, 3000 samples),
    else :data:`MAMBO_FAULT_SEGMENT_S`. For a healthy flight it is simply the same
    stretch of healthy flight.
    """
    return _half_open(flight, flight.meta.get("fault_segment_s", MAMBO_FAULT_SEGMENT_S))


def steady_segment(flight: Flight) -> Flight:
    """:func:`healthy_segment` for a healthy flight, :func:`fault_segment` otherwise."""
    if flight.label == HEALTHY:
        return healthy_segment(flight)
    return fault_segment(flight)


def split(flights: Sequence[Flight], which: str) -> list[Flight]:
    """The flights whose ``meta["split"]`` is ``which`` (``"train"`` or ``"test"``).

    Raises
    ------
    SimulationError
        If ``which`` is not ``"test"`` or ``"train"``.
    """
    if which not in ("test", "train"):
        raise SimulationError(
            f"parameter 'which' of split must be 'test' or 'train', got {which!r}"
        )
    return [f for f in flights if f.meta.get("split") == which]
