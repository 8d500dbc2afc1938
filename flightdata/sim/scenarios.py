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
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .._errors import SimulationError
from .._flight import HEALTHY, Flight
from ._airframes import Airframe, get_airframe
from ._faults import RotorFault
from ._simulate import AIRBORNE_TRIM_S, simulate_batch
from ._wind import Wind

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

#: The healthy steady segment of the Mambo protocol, s (half-open, 1000 samples at 200 Hz).
MAMBO_HEALTHY_SEGMENT_S = (5.0, 10.0)
#: The fault-compensated steady segment of the Mambo protocol, s.
MAMBO_FAULT_SEGMENT_S = (30.0, 45.0)
#: One-second windows per class and split of the AR.Drone protocol.
ARDRONE_WINDOWS = {
    "train": {"healthy": 277, "broken5": 91, "broken15": 77},
    "test": {"healthy": 200, "broken5": 50, "broken15": 50},
}


def _check_seed(seed: Any, owner: str) -> int:
    if not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise SimulationError(
            f"parameter 'seed' of scenarios.{owner} must be an int >= 0, got {seed!r}"
        )
    return int(seed)


def _check_count(value: Any, name: str, owner: str) -> int | None:
    if value is None:
        return None
    if not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise SimulationError(
            f"parameter {name!r} of scenarios.{owner} must be an int >= 1 or None, got {value!r}"
        )
    return int(value)


def _split_counts(total: int, paper_train: int, paper_total: int) -> tuple[int, int]:
    """Training and test flights when a class is scaled from ``paper_total`` to ``total``."""
    if total == paper_total:
        return paper_train, paper_total - paper_train
    if paper_train == 0:
        return 0, total
    if paper_train == paper_total:
        return total, 0
    train = min(paper_train, max(1, total // 2))
    return train, total - train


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


#: Flights of earlier calls, by call arguments (most recent last).
_CACHE: OrderedDict[str, list[Flight]] = OrderedDict()
_CACHE_SIZE = 8


def _key(*args: Any) -> str:
    return json.dumps(args, sort_keys=True, default=repr)


def _copies(flights: list[Flight]) -> list[Flight]:
    # arrays are read-only and shared; meta is deep-copied by Flight.replace
    return [f.replace() for f in flights]


def _store(key: str, flights: list[Flight]) -> list[Flight]:
    _CACHE[key] = flights
    _CACHE.move_to_end(key)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return _copies(flights)


def clear_cache() -> None:
    """Forget the flights kept from earlier scenario calls."""
    _CACHE.clear()


def _tag(flights: list[Flight], scenario: str, seed: int) -> list[Flight]:
    for f in flights:
        f.meta["scenario"] = scenario
        f.meta["scenario_seed"] = seed
        f.meta["seed"] = seed
    return flights


# --------------------------------------------------------------------------- mambo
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
    seed = _check_seed(seed, "mambo")
    key = _key("mambo", seed, duration_s, n_flights, quick, onset_s)
    if cache and key in _CACHE:
        return _copies(_CACHE[key])
    n_flights = _check_count(n_flights, "n_flights", "mambo")
    if quick:
        counts = {"healthy": (1, 1), "front10": (1, 1), "front20": (0, 1)}
        dur, onset, hseg, fseg = 24.0, 10.0, (3.0, 8.0), (14.0, 22.0)
    else:
        counts = {"healthy": (3, 13), "front10": (3, 5), "front20": (0, 8)}
        dur, onset = 46.0, 20.0
        hseg, fseg = MAMBO_HEALTHY_SEGMENT_S, MAMBO_FAULT_SEGMENT_S
    if n_flights is not None:
        paper = {"healthy": (3, 16), "front10": (3, 8), "front20": (0, 8)}
        counts = {k: _split_counts(n_flights, *paper[k]) for k in paper}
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
    return _store(key, _tag(flights, "mambo", seed))


# --------------------------------------------------------------------------- hexacopter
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
    seed = _check_seed(seed, "hexacopter")
    key = _key("hexacopter", seed, duration_s, n_flights, quick, n_days, tip_loss)
    if cache and key in _CACHE:
        return _copies(_CACHE[key])
    n_flights = _check_count(n_flights, "n_flights", "hexacopter")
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
        counts = {k: _split_counts(n_flights, *paper[k]) for k in paper}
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
    return _store(key, _tag(flights, "hexacopter", seed))


# --------------------------------------------------------------------------- ardrone
#: Fault of each AR.Drone class: mass-loss fraction and the rotors with a broken blade.
ARDRONE_FAULTS = {"broken5": (0.05, (1, 2)), "broken15": (0.15, (2, 4))}

#: In-flight vibration environment of the AR.Drone protocol (overrides of the preset).
#: ``gyro_noise_density`` (rad/s/sqrt(Hz)): the broadband in-flight floor. An MPU-6050
#: class MEMS gyro alone has 0.005 deg/s/sqrt(Hz) = 8.7e-5 rad/s/sqrt(Hz) (InvenSense
#: MPU-6000/6050 datasheet, PS-MPU-6000A-00 rev. 3.4); in flight, frame and motor
#: vibration raise the floor by one to two orders of magnitude (ArduPilot "Measuring
#: Vibration" and PX4 "Vibration Isolation" guides: raw gyro noise of a few deg/s RMS on
#: small quads). Choice: 1.5e-3 rad/s/sqrt(Hz), 17 times the datasheet, 0.034 rad/s
#: (1.9 deg/s) RMS over the 500 Hz band of the 1 kHz raw IMU.
#: ``baseline_imbalance`` (fraction of blade mass): stock moulded propellers are not
#: balanced; a tip-mass difference of about 0.05 g between the two 2.5 g blades of an
#: AR.Drone propeller is 2 % of a blade, a residual imbalance of the same order as the
#: 5 % fault (at a random angle to it), so that healthy and 5 % rotors overlap in part.
ARDRONE_VIBRATION = {"gyro_noise_density": 1.5e-3, "baseline_imbalance": 0.02}


def _ardrone_airframe() -> Airframe:
    """The ``"ardrone"`` preset with the protocol's vibration environment."""
    return dataclasses.replace(get_airframe("ardrone"), **ARDRONE_VIBRATION).validate()


def _spread(total: int, per_flight: int) -> list[int]:
    """Split ``total`` windows over ``ceil(total / per_flight)`` flights, as evenly as possible."""
    k = max(1, math.ceil(total / per_flight))
    base, extra = divmod(total, k)
    return [base + (1 if i < extra else 0) for i in range(k)]


def ardrone(
    seed: int = 0,
    *,
    windows: dict[str, dict[str, int]] | None = None,
    windows_per_flight: int = 20,
    propellers: str = "per_class",
    quick: bool = False,
    progress: bool = False,
    cache: bool = True,
) -> list[Flight]:
    """The wavelet-packet + LSTM protocol: AR.Drone class hover, broken blades.

    Parameters
    ----------
    seed : int, default=0
        Scenario seed.
    windows : dict, optional
        One-second windows per split and class, default :data:`ARDRONE_WINDOWS`
        (train 277 / 91 / 77, test 200 / 50 / 50).
    windows_per_flight : int, default=20
        Largest number of windows one flight gives; a class's windows are spread over
        ``ceil(W / windows_per_flight)`` flights of ``1 + k`` seconds each.
    propellers : {"per_class", "per_flight"}, default="per_class"
        Which propellers the flights fly. ``"per_class"``, the paper's experiment: one
        propeller set per class (healthy, 5 % broken, 15 % broken), flown in every
        flight of that class, train and test alike, so a class's residual and
        broken-blade imbalances are the same in all its flights. ``"per_flight"``: every
        flight a new propeller set (new imbalance angles), a harder study of how the
        classifier carries over to propellers it has not seen.
    quick : bool, default=False
        A small version for tests: a tenth of the windows (at least 2 per class and
        split), at most 10 per flight.
    progress : bool, default=False
        Show a progress bar.
    cache : bool, default=True
        Reuse the flights of an identical earlier call in this process (copies are
        returned, so callers may edit ``meta``); ``False`` always simulates.

    Returns
    -------
    list of Flight
        Labels ``"healthy"``, ``"broken5"``, ``"broken15"``; each flight's
        ``airborne()`` part (the first second dropped) holds exactly
        ``meta["n_windows"]`` one-second windows.

    Notes
    -----
    The ``"ardrone"`` preset flies with the in-flight vibration environment of
    :data:`ARDRONE_VIBRATION` (gyro floor 1.5e-3 rad/s/sqrt(Hz), healthy propellers with a
    residual imbalance of 2 % of a blade's mass at a random angle), chosen from sensor and
    propeller figures before any classifier was run, so that the 5 % class overlaps the
    healthy one in part.

    With ``propellers="per_class"`` the three propeller sets are drawn from
    ``SeedSequence([seed, 1])``, apart from the flights' own random inputs (wind, noise,
    rotor phases), and ``meta["imbalance_pct"]`` gives each rotor's total imbalance in
    % of a blade's mass: a 5 % break adds to the residual 2 % at a random angle, so a
    broken5 rotor lies between 3 % and 7 %. Choice: ``"per_class"`` by default because
    the paper flew one aircraft with one healthy and two broken propeller sets; before
    this option the scenario drew a new set for every flight (now ``"per_flight"``).
    """
    seed = _check_seed(seed, "ardrone")
    if propellers not in ("per_class", "per_flight"):
        raise SimulationError(
            "parameter 'propellers' of scenarios.ardrone must be one of ['per_class', "
            f"'per_flight'], got {propellers!r}"
        )
    key = _key("ardrone", seed, windows, windows_per_flight, propellers, quick)
    if cache and key in _CACHE:
        return _copies(_CACHE[key])
    wpf = _check_count(windows_per_flight, "windows_per_flight", "ardrone")
    spec = ARDRONE_WINDOWS if windows is None else windows
    if not isinstance(spec, dict) or not set(spec) <= {"test", "train"}:
        raise SimulationError(
            "parameter 'windows' of scenarios.ardrone must be a dict with keys 'train' "
            "and/or 'test', each a dict of class -> window count (classes "
            f"['broken15', 'broken5', 'healthy']), got {windows!r}"
        )
    for sp, d in spec.items():
        unknown = sorted(set(d) - {"broken15", "broken5", "healthy"})
        if unknown:
            raise SimulationError(
                f"scenarios.ardrone windows[{sp!r}] names unknown classes {unknown}; the "
                "classes are ['broken15', 'broken5', 'healthy']"
            )
    if quick and windows is None:
        spec = {sp: {c: max(2, v // 10) for c, v in d.items()} for sp, d in spec.items()}
        wpf = min(wpf, 10)
    plan = []
    for sp in ("train", "test"):
        for cls in ("healthy", "broken5", "broken15"):
            total = int(spec.get(sp, {}).get(cls, 0))
            if total < 0:
                raise SimulationError(
                    f"ardrone windows[{sp!r}][{cls!r}] must be >= 0, got {total}"
                )
            if total == 0:
                continue
            for i, k in enumerate(_spread(total, wpf)):
                plan.append((cls, sp, i + 1, k))
    if not plan:
        raise SimulationError(
            "scenarios.ardrone got no windows to simulate; pass windows with counts >= 1"
        )
    seqs = np.random.SeedSequence(seed).spawn(len(plan))
    prop_sets = dict(
        zip(("healthy", "broken5", "broken15"), np.random.SeedSequence([seed, 1]).spawn(3))
    )
    props = [prop_sets[cls] for cls, _, _, _ in plan] if propellers == "per_class" else None
    faults = []
    for cls, _, _, _ in plan:
        if cls == HEALTHY:
            faults.append(None)
        else:
            loss, blades = ARDRONE_FAULTS[cls]
            faults.append(RotorFault(rotor=blades[0], onset_s=0.0, mass_loss=loss, blades=blades))
    durations = [AIRBORNE_TRIM_S + k for _, _, _, k in plan]
    flights = simulate_batch(
        _ardrone_airframe(),
        max(durations),
        200.0,
        "hover",
        Wind(mean_speed=0.5, turbulence=0.3),
        faults,
        seqs,
        durations_s=durations,
        altitude_m=1.0,
        propeller_seeds=props,
        names=[f"ardrone_{cls}_{sp}_{i:02d}" for cls, sp, i, _ in plan],
        labels=[cls for cls, _, _, _ in plan],
        metas=[
            {
                "split": sp,
                "severity": 0.0 if cls == HEALTHY else ARDRONE_FAULTS[cls][0],
                "n_windows": k,
                "class": cls,
                "propellers": f"{cls} set" if propellers == "per_class" else "own set",
            }
            for cls, sp, _, k in plan
        ],
        progress=progress,
    )
    return _store(key, _tag(flights, "ardrone", seed))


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
