"""The TSNN hexa protocol (Dutta et al.): 60 s hovers of a hexa-x at 10 Hz, tip loss on one rotor.

3 healthy flights (2 for training) and 15 each with a 16.67 % tip-loss propeller on the
front (motor 3), side (motor 1) or back (motor 6) rotor (10 for training, 5 for testing
each), under wind whose intensity changes from day to day. See
:mod:`flightdata.sim.scenarios`.
"""

from __future__ import annotations

import numpy as np

from .._errors import SimulationError
from .._flight import HEALTHY, Flight
from ._faults import RotorFault
from ._scenario_base import cache_key, cached, check_count, check_seed, split_counts, store, tag
from ._simulate import simulate_batch
from ._wind import Wind

__all__ = ["HEXA_FAULT_ROTORS", "hexacopter"]

#: Rotor of each hexacopter fault class (ArduPilot HEXA/X numbering).
HEXA_FAULT_ROTORS = {"front": 3, "side": 1, "back": 6}


def hexacopter(
    seed: int = 0,
    *,
    duration_s: float | None = None,
    n_flights: int | None = None,
    quick: bool = False,
    n_days: int = 5,
    tip_loss: float = 1.0 / 6.0,
    progress: bool = False,
    cache: bool = True,
) -> list[Flight]:
    """The TSNN hexa protocol: 60 s hovers of a hexa-x at 10 Hz, tip loss on one rotor.

    Parameters
    ----------
    seed : int, default=0
        Scenario seed.
    duration_s : float, optional
        Flight duration, s; default 60 (30 when ``quick``).
    n_flights : int, optional
        Flights per class (healthy, front, side, back) instead of 3 / 15 / 15 / 15.
    quick : bool, default=False
        A small version for tests: 2 flights per class (1 train, 1 test), 30 s.
    n_days : int, default=5
        Number of "days": each has its own mean wind and turbulence intensity, and the
        flights of every class are spread over the days (``meta["day"]``).
    tip_loss : float, default=1/6
        Fraction of the faulty propeller's diameter lost (16.67 %).
    progress : bool, default=False
        Show a progress bar.
    cache : bool, default=True
        Reuse the flights of an identical earlier call in this process (copies are
        returned, so callers may edit ``meta``); ``False`` always simulates.

    Returns
    -------
    list of Flight
        Labels ``"healthy"``, ``"front"`` (motor 3), ``"side"`` (motor 1), ``"back"``
        (motor 6); ``u`` is PWM ``C1..C6`` in us; the fault is present from take-off
        (``fault_onset_s = 0``).

    Notes
    -----
    Choice: day ``d`` has mean wind ``U(0.5, 4) m/s`` from a random direction,
    turbulence intensity ``U(0.3, 1.5) m/s`` and two "1 - cosine" gusts a minute of
    ``U(0.5, 2) m/s``, drawn from the scenario seed; flights of a class are assigned to
    days in turn, so no class is tied to one day. The hover is at 5 m; the log keeps
    a 10 Hz snapshot of the raw gyro and of the motor PWM (no anti-alias filter, as
    ArduPilot's logger), so a VARX at 10 Hz sees aliased noise and unresolved
    rate-loop dynamics.
    """
    seed = check_seed(seed, "hexacopter")
    key = cache_key("hexacopter", seed, duration_s, n_flights, quick, n_days, tip_loss)
    if cache and (hit := cached(key)) is not None:
        return hit
    n_flights = check_count(n_flights, "n_flights", "hexacopter")
    if not isinstance(n_days, (int, np.integer)) or n_days < 1:
        raise SimulationError(
            f"parameter 'n_days' of scenarios.hexacopter must be >= 1, got {n_days!r}"
        )
    if quick:
        counts = {"healthy": (1, 1), "front": (1, 1), "side": (1, 1), "back": (1, 1)}
        dur = 30.0
    else:
        counts = {"healthy": (2, 1), "front": (10, 5), "side": (10, 5), "back": (10, 5)}
        dur = 60.0
    if n_flights is not None:
        paper = {"healthy": (2, 3), "front": (10, 15), "side": (10, 15), "back": (10, 15)}
        counts = {k: split_counts(n_flights, *paper[k]) for k in paper}
    dur = dur if duration_s is None else float(duration_s)
    root = np.random.SeedSequence(seed)
    day_ss, flights_ss = root.spawn(2)
    rng = np.random.default_rng(day_ss)
    days = [
        Wind(
            mean_speed=float(rng.uniform(0.5, 4.0)),
            direction_deg=float(rng.uniform(0.0, 360.0)),
            turbulence=float(rng.uniform(0.3, 1.5)),
            gust_rate_per_min=2.0,
            gust_amplitude=float(rng.uniform(0.5, 2.0)),
        )
        for _ in range(n_days)
    ]
    plan = []
    for cls, (n_train, n_test) in counts.items():
        for i in range(n_train + n_test):
            plan.append((cls, "train" if i < n_train else "test", i + 1, i % n_days))
    seqs = flights_ss.spawn(len(plan))
    faults = [
        None
        if cls == HEALTHY
        else RotorFault(rotor=HEXA_FAULT_ROTORS[cls], onset_s=0.0, tip_loss=tip_loss)
        for cls, _, _, _ in plan
    ]
    flights = simulate_batch(
        "hexa680",
        dur,
        10.0,
        "hover",
        [days[d] for _, _, _, d in plan],
        faults,
        seqs,
        altitude_m=5.0,
        names=[f"hexa_{cls}_{i:02d}" for cls, _, i, _ in plan],
        labels=[cls for cls, _, _, _ in plan],
        metas=[
            {"split": sp, "severity": 0.0 if cls == HEALTHY else tip_loss, "day": d, "class": cls}
            for cls, sp, _, d in plan
        ],
        progress=progress,
    )
    return store(key, tag(flights, "hexacopter", seed))
