"""The wavelet-packet + LSTM protocol: an AR.Drone class hover with broken blades.

200 Hz gyro, hover; healthy, 5 % blade mass loss on the propellers of rotors 1 and 2
(``"broken5"``) and 15 % on rotors 2 and 4 (``"broken15"``), in flights whose steady parts
give exactly the paper's one-second window counts. See :mod:`flightdata.sim.scenarios`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._errors import SimulationError
from .._flight import HEALTHY, Flight
from ._airframes import Airframe, get_airframe
from ._faults import RotorFault
from ._scenario_base import cache_key, cached, check_count, check_seed, store, tag
from ._simulate import AIRBORNE_TRIM_S, simulate_batch
from ._wind import Wind

__all__ = ["ARDRONE_FAULTS", "ARDRONE_VIBRATION", "ARDRONE_WINDOWS", "ardrone"]

#: One-second windows per class and split of the AR.Drone protocol.
ARDRONE_WINDOWS = {
    "train": {"healthy": 277, "broken5": 91, "broken15": 77},
    "test": {"healthy": 200, "broken5": 50, "broken15": 50},
}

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
    seed = check_seed(seed, "ardrone")
    if propellers not in ("per_class", "per_flight"):
        raise SimulationError(
            "parameter 'propellers' of scenarios.ardrone must be one of ['per_class', "
            f"'per_flight'], got {propellers!r}"
        )
    key = cache_key("ardrone", seed, windows, windows_per_flight, propellers, quick)
    if cache and (hit := cached(key)) is not None:
        return hit
    wpf = check_count(windows_per_flight, "windows_per_flight", "ardrone")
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
    return store(key, tag(flights, "ardrone", seed))
