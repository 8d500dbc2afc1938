"""The TSNN quad protocol (Dutta et al.): a Parrot Mambo class hover, front-rotor speed loss.

200 Hz, hover at 1.1 m, rotor 1 (front-right) losing 10 % or 20 % of its commanded speed
at t = 20 s; 16 healthy flights (3 for training), 8 with 10 % loss (3 for training), 8
with 20 % loss (all for testing). See :mod:`flightdata.sim.scenarios`.
"""

from __future__ import annotations

import numpy as np

from .._flight import HEALTHY, Flight
from ._faults import RotorFault
from ._scenario_base import cache_key, cached, check_count, check_seed, split_counts, store, tag
from ._segments import MAMBO_FAULT_SEGMENT_S, MAMBO_HEALTHY_SEGMENT_S
from ._simulate import simulate_batch
from ._wind import Wind

__all__ = ["mambo"]


def mambo(
    seed: int = 0,
    *,
    duration_s: float | None = None,
    n_flights: int | None = None,
    quick: bool = False,
    onset_s: float | None = None,
    progress: bool = False,
    cache: bool = True,
) -> list[Flight]:
    """The TSNN quad protocol: Parrot Mambo class hover, front-rotor speed loss at 20 s.

    Parameters
    ----------
    seed : int, default=0
        Scenario seed; flight ``i`` uses child ``i`` of ``SeedSequence(seed)``.
    duration_s : float, optional
        Flight duration, s; default 46 (the 30-45 s segment plus a margin), 24 when
        ``quick``.
    n_flights : int, optional
        Flights per class (healthy, 10 %, 20 %) instead of the paper's 16 / 8 / 8; training
        flights are scaled down with at least one per trained class.
    quick : bool, default=False
        A small version for tests: 2 / 2 / 1 flights of 24 s, fault at 10 s, healthy
        segment 3-8 s, fault segment 14-22 s.
    onset_s : float, optional
        Fault onset, s; default 20 (10 when ``quick``).
    progress : bool, default=False
        Show a progress bar.
    cache : bool, default=True
        Reuse the flights of an identical earlier call in this process (copies are
        returned, so callers may edit ``meta``); ``False`` always simulates.

    Returns
    -------
    list of Flight
        Labels ``"healthy"`` and ``"front"``; ``meta["severity"]`` is the thrust loss
        (0.1 or 0.2, 0 for healthy), ``meta["split"]`` the train/test split,
        ``meta["fault_onset_s"]`` the onset (None for healthy flights).

    Examples
    --------
    >>> from flightdata import scenarios
    >>> fl = scenarios.mambo(seed=0, quick=True)
    >>> sorted({f.label for f in fl}), fl[0].fs
    (['front', 'healthy'], 200.0)
    """
    seed = check_seed(seed, "mambo")
    key = cache_key("mambo", seed, duration_s, n_flights, quick, onset_s)
    if cache and (hit := cached(key)) is not None:
        return hit
    n_flights = check_count(n_flights, "n_flights", "mambo")
    if quick:
        counts = {"healthy": (1, 1), "front10": (1, 1), "front20": (0, 1)}
        dur, onset, hseg, fseg = 24.0, 10.0, (3.0, 8.0), (14.0, 22.0)
    else:
        counts = {"healthy": (3, 13), "front10": (3, 5), "front20": (0, 8)}
        dur, onset = 46.0, 20.0
        hseg, fseg = MAMBO_HEALTHY_SEGMENT_S, MAMBO_FAULT_SEGMENT_S
    if n_flights is not None:
        paper = {"healthy": (3, 16), "front10": (3, 8), "front20": (0, 8)}
        counts = {k: split_counts(n_flights, *paper[k]) for k in paper}
    dur = dur if duration_s is None else float(duration_s)
    onset = onset if onset_s is None else float(onset_s)
    plan = []
    for cls, (n_train, n_test) in counts.items():
        loss = {"healthy": 0.0, "front10": 0.1, "front20": 0.2}[cls]
        for i in range(n_train + n_test):
            plan.append((cls, loss, "train" if i < n_train else "test", i + 1))
    seqs = np.random.SeedSequence(seed).spawn(len(plan))
    faults = [
        None if loss == 0 else RotorFault(rotor=1, onset_s=onset, thrust_loss=loss)
        for _, loss, _, _ in plan
    ]
    metas = [
        {
            "split": sp,
            "severity": loss,
            "healthy_segment_s": list(hseg),
            "fault_segment_s": list(fseg),
            "class": cls,
        }
        for cls, loss, sp, _ in plan
    ]
    flights = simulate_batch(
        "mambo",
        dur,
        200.0,
        "hover",
        Wind(mean_speed=0.5, turbulence=0.3),
        faults,
        seqs,
        altitude_m=1.1,
        names=[f"mambo_{cls}_{i:02d}" for cls, _, _, i in plan],
        labels=[HEALTHY if loss == 0 else "front" for _, loss, _, _ in plan],
        metas=metas,
        progress=progress,
    )
    return store(key, tag(flights, "mambo", seed))
