"""The multirotor flight simulator: :func:`simulate` one flight, :func:`simulate_batch` many.

A batch of B flights of one airframe runs as one set of arrays of shape ``(..., B)``:
the rigid body (:mod:`._dynamics`), the controller (:mod:`._control`), the wind
(:mod:`._wind`), the IMU (:mod:`._sensors`) and the faults (:mod:`._faults`) are all
vectorised across flights, so a batch costs little more than one flight.

Timing: the controller and the gyro run at ``ctrl_hz`` (the airframe's rate, adjusted
to a whole multiple of the log rate ``fs``); the rigid body is integrated by RK4 with
``ceil(integration_hz / ctrl_hz)`` sub-steps per control period (600 Hz for the 200 Hz
quads, 500 Hz for the hexa); the log keeps one control tick in ``ctrl_hz / fs``.
"""

from __future__ import annotations

import difflib
import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._errors import SimulationError
from .._flight import HEALTHY, Flight
from ._airframes import Airframe, get_airframe
from ._control import CascadedPID
from ._dynamics import Plant, hover_state, rotation_matrices
from ._faults import RotorFault, check_onsets, fault_arrays, fault_meta, fault_onset
from ._sensors import decimate, imbalance, imu_noise, vibration
from ._wind import Wind, wind_field

__all__ = ["simulate", "simulate_batch", "MANEUVERS", "SIMULATE_OPTIONS"]

#: Manoeuvres the reference generator knows.
MANEUVERS = ("forward", "hover", "turn")

#: Seconds of start-up (filters and integrators settling) left out by Flight.airborne().
AIRBORNE_TRIM_S = 1.0

FaultSpec = RotorFault | Sequence[RotorFault] | None


def _positive(value: Any, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SimulationError(
            f"parameter {name!r} of simulate must be a positive number, got {value!r}"
        ) from None
    if not math.isfinite(v) or v <= 0:
        raise SimulationError(
            f"parameter {name!r} of simulate must be a positive number, got {value!r}"
        )
    return v


def _reference(
    maneuver: str,
    t: np.ndarray,
    altitude_m: float,
    speed_mps: float,
    radius_m: float,
    start_s: float,
    ramp_s: float = 3.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Position (K, 3), velocity feed-forward (K, 3), yaw (K,) and yaw rate (K,) set-points.

    ``"hover"`` holds the start point; ``"forward"`` accelerates north to ``speed_mps``
    (smooth ramp over ``ramp_s`` from ``start_s``); ``"turn"`` flies a coordinated turn
    of radius ``radius_m`` at ``speed_mps``, the nose along the path.
    """
    if maneuver not in MANEUVERS:
        raise SimulationError(
            f"parameter 'maneuver' of simulate must be one of {sorted(MANEUVERS)}, "
            f"got {maneuver!r}"
        )
    K = t.shape[0]
    pos = np.zeros((K, 3))
    pos[:, 2] = -altitude_m
    vel = np.zeros((K, 3))
    yaw = np.zeros(K)
    yaw_rate = np.zeros(K)
    if maneuver == "hover":
        return pos, vel, yaw, yaw_rate
    x = np.clip((t - start_s) / ramp_s, 0.0, 1.0)
    speed = speed_mps * x * x * (3.0 - 2.0 * x)
    dt = t[1] - t[0] if K > 1 else 0.0
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dt)])
    if maneuver == "forward":
        pos[:, 0] = s
        vel[:, 0] = speed
        return pos, vel, yaw, yaw_rate
    heading = s / radius_m
    pos[:, 0] = radius_m * np.sin(heading)
    pos[:, 1] = radius_m * (1.0 - np.cos(heading))
    vel[:, 0] = speed * np.cos(heading)
    vel[:, 1] = speed * np.sin(heading)
    return pos, vel, heading, speed / radius_m


def _seed_sequences(seeds: Any, B: int) -> list[np.random.SeedSequence]:
    if isinstance(seeds, (int, np.integer)) or seeds is None:
        root = np.random.SeedSequence(0 if seeds is None else int(seeds))
        return _children(root, B)
    items = list(seeds)
    if len(items) != B:
        raise SimulationError(f"simulate_batch got {len(items)} seeds for {B} flights")
    out = []
    for s in items:
        if isinstance(s, np.random.SeedSequence):
            out.append(s)
        elif isinstance(s, (int, np.integer)) and int(s) >= 0:
            out.append(np.random.SeedSequence(int(s)))
        else:
            raise SimulationError(
                f"each seed of simulate_batch must be an int >= 0 or a SeedSequence, got {s!r}"
            )
    return out


def _children(ss: np.random.SeedSequence, k: int) -> list[np.random.SeedSequence]:
    """``k`` independent children of ``ss`` without mutating it (pure ``spawn``)."""
    return [
        np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, i), pool_size=ss.pool_size)
        for i in range(k)
    ]


def _per_flight(value: Any, B: int, name: str, kind: type | tuple[type, ...]) -> list[Any]:
    if value is None or isinstance(value, kind):
        return [value] * B
    items = list(value)
    if len(items) != B:
        raise SimulationError(
            f"parameter {name!r} of simulate_batch has {len(items)} entries for {B} flights; "
            "pass one per flight or a single value for all"
        )
    return items


def simulate_batch(
    airframe: str | Airframe = "mambo",
    duration_s: float = 60.0,
    fs: float = 200.0,
    maneuver: str = "hover",
    wind: Wind | Sequence[Wind | None] | None = None,
    faults: Sequence[FaultSpec] | None = None,
    seeds: int | Sequence[int | np.random.SeedSequence] | None = 0,
    *,
    n_flights: int | None = None,
    durations_s: Sequence[float] | None = None,
    altitude_m: float = 1.1,
    speed_mps: float = 2.0,
    radius_m: float = 5.0,
    maneuver_start_s: float = 2.0,
    decimation: str = "snapshot",
    integration_hz: float = 500.0,
    names: Sequence[str] | None = None,
    labels: Sequence[str | None] | None = None,
    metas: Sequence[Mapping[str, Any]] | None = None,
    accel: bool = False,
    propeller_seeds: Sequence[int | np.random.SeedSequence] | None = None,
    progress: bool = False,
) -> list[Flight]:
    """Simulate B flights of one airframe at once, vectorised across flights.

    Parameters
    ----------
    airframe : str or Airframe, default="mambo"
        ``"ardrone"``, ``"hexa680"``, ``"mambo"`` or an :class:`Airframe`.
    duration_s : float, default=60.0
        Flight duration, s (the longest, when ``durations_s`` is given).
    fs : float, default=200.0
        Log rate of ``y`` and ``u``, Hz.
    maneuver : {"forward", "hover", "turn"}, default="hover"
        Reference trajectory (see :func:`simulate`).
    wind : Wind or sequence of Wind, optional
        One wind for all flights or one per flight; each flight draws its own realisation.
        Default calm air.
    faults : sequence, optional
        Per flight a :class:`RotorFault`, a sequence of them, or None (healthy).
    seeds : int or sequence, default=0
        One int (children of ``SeedSequence(seed)`` are spawned, one per flight) or one
        int / ``SeedSequence`` per flight.
    n_flights : int, optional
        Number of flights when neither ``faults`` nor a seed list fixes it.
    durations_s : sequence of float, optional
        Per-flight durations (each at most ``duration_s``); flights are cut after the run.
    altitude_m : float, default=1.1
        Hover height above ground, m.
    speed_mps, radius_m, maneuver_start_s : float
        Manoeuvre speed (m/s), turn radius (m) and start time (s).
    decimation : {"mean", "snapshot"}, default="snapshot"
        How the controller-rate signals are reduced to ``fs`` (see
        :func:`flightdata.sim._sensors.decimate`).
    integration_hz : float, default=500.0
        Lowest RK4 integration rate, Hz.
    names, labels, metas : sequence, optional
        Per-flight ``meta["name"]``, label and extra meta entries.
    accel : bool, default=False
        Also log the accelerometer (specific force in body axes, ``ax, ay, az`` in m/s^2:
        rotor drag and thrust per mass, white noise, bias random walk and imbalance
        vibration) after the gyro, so ``y`` has six channels.
    propeller_seeds : sequence of int or SeedSequence, optional
        Per flight, the seed of its propeller set: the angles of each rotor's residual
        imbalance and broken-blade imbalance. Flights given the same seed fly the same
        propellers (the same hardware flown again). Default: each flight's own seed, a
        new propeller set every flight.
    progress : bool, default=False
        Show a tqdm progress bar over the control ticks.

    Returns
    -------
    list of Flight
        ``y`` = gyro p, q, r (rad/s); ``u`` = commanded rotor speeds ``w1..wn`` (rad/s) or
        PWM ``C1..Cn`` (us) for a PWM airframe.

    Raises
    ------
    SimulationError
        On an unknown airframe or manoeuvre, a non-positive duration or rate, a rotor
        index out of range, per-flight lists of different lengths, or a fault whose onset
        comes after its flight's last sample (the flight would be labelled faulty with no
        fault in it).
    """
    af = get_airframe(airframe)
    duration_s = _positive(duration_s, "duration_s")
    fs = _positive(fs, "fs")
    integration_hz = _positive(integration_hz, "integration_hz")
    altitude_m = _positive(altitude_m, "altitude_m")
    if maneuver not in MANEUVERS:
        raise SimulationError(
            f"parameter 'maneuver' of simulate must be one of {sorted(MANEUVERS)}, "
            f"got {maneuver!r}"
        )
    if decimation not in ("mean", "snapshot"):
        raise SimulationError(
            "parameter 'decimation' of simulate must be one of ['mean', 'snapshot'], "
            f"got {decimation!r}"
        )
    # ---- batch size
    if faults is not None:
        B = len(faults)
    elif seeds is not None and not isinstance(seeds, (int, np.integer)):
        B = len(list(seeds))
    else:
        B = 1 if n_flights is None else int(n_flights)
    if n_flights is not None and int(n_flights) != B:
        raise SimulationError(f"n_flights = {n_flights} but {B} faults or seeds were given")
    if B < 1:
        raise SimulationError("simulate_batch needs at least one flight; got 0")
    faults = [None] * B if faults is None else list(faults)
    winds = [w if w is not None else Wind() for w in _per_flight(wind, B, "wind", Wind)]
    for w in winds:
        if not isinstance(w, Wind):
            raise SimulationError(
                f"parameter 'wind' of simulate must be a Wind or None, got {type(w).__name__}"
            )
        w.validate()
    seqs = _seed_sequences(seeds, B)
    props = None if propeller_seeds is None else _seed_sequences(propeller_seeds, B)
    durs = [duration_s] * B if durations_s is None else [float(d) for d in durations_s]
    if len(durs) != B:
        raise SimulationError(f"durations_s has {len(durs)} entries for {B} flights")
    for d in durs:
        _positive(d, "durations_s")
        if d > duration_s + 1e-9:
            raise SimulationError(
                f"durations_s entry {d} s exceeds duration_s = {duration_s} s; "
                "pass duration_s = max(durations_s)"
            )
    n = af.n_rotors
    fa = fault_arrays(faults, n)
    check_onsets(faults, [(int(round(d * fs)) - 1) / fs for d in durs], names)

    # ---- time bases
    dec = max(1, int(round(af.ctrl_hz / fs)))
    ctrl_hz = dec * fs
    sub = max(1, int(math.ceil(integration_hz / ctrl_hz - 1e-9)))
    dtc = 1.0 / ctrl_hz
    N = int(round(duration_s * fs))
    if N < 2:
        raise SimulationError(
            f"duration_s = {duration_s} s at fs = {fs} Hz gives {N} samples; "
            "simulate at least two samples"
        )
    K = N * dec
    t_ctrl = np.arange(K) * dtc

    # ---- per-flight random inputs (wind, gyro noise, imbalance angles)
    span = 2.0 * af.arm_m + af.prop_diameter_m
    wind_v = np.empty((K, 3, B))
    wind_w = np.empty((K, 3, B))
    gnoise = np.empty((K, 3, B))
    gctrl = np.empty((K, 3, B))
    over = max(1, int(round(af.imu_hz / ctrl_hz)))
    eps_base = np.empty((n, B), complex)
    eps_fault = np.empty((n, B), complex)
    anoise = np.empty((K, 3, B)) if accel else None
    for b, ss in enumerate(seqs):
        r_wind, r_gyro, r_vib, r_acc = (np.random.default_rng(c) for c in _children(ss, 4))
        v, om = wind_field(winds[b], K, ctrl_hz, altitude_m, span, r_wind)
        wind_v[:, :, b], wind_w[:, :, b] = v, om
        gnoise[:, :, b], gctrl[:, :, b] = imu_noise(
            af.gyro_noise_density, af.gyro_bias_walk, K, ctrl_hz, r_gyro, oversample=over
        )
        if props is not None:
            r_vib = np.random.default_rng(props[b])
        eps_base[:, b], eps_fault[:, b] = imbalance(af, fa.mass_loss[:, b], r_vib)
        if accel:
            anoise[:, :, b] = imu_noise(
                af.accel_noise_density, af.accel_bias_walk, K, ctrl_hz, r_acc, oversample=over
            )[0]

    pos_ref, vel_ff, yaw_ref, yaw_rate = _reference(
        maneuver, t_ctrl, altitude_m, float(speed_mps), float(radius_m), float(maneuver_start_s)
    )

    # ---- closed loop
    plant = Plant(af)
    ctrl = CascadedPID(af, B, dtc, outer_every=max(1, int(round(ctrl_hz / af.outer_hz))))
    X, w, angle = hover_state(af, B, altitude_m)
    kT0 = np.full((n, B), af.k_thrust)
    kQ0 = np.full((n, B), af.k_torque)
    sf, kT, kQ = np.ones((n, B)), kT0, kQ0
    events = sorted({float(x) for x in fa.onset.ravel() if np.isfinite(x)})
    Y = np.empty((K, 3, B))
    S = np.empty((K, 8, B)) if accel else None  # velocity, quaternion, thrust per mass
    U = np.empty((K, n, B))
    W = np.empty((K, n, B))
    A = np.empty((K, n, B))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=K, unit="tick", desc=f"simulate {af.name} x{B}", leave=False)
    for k in range(K):
        t = t_ctrl[k]
        while events and t >= events[0] - 1e-12:
            events.pop(0)
            active = fa.onset <= t + 1e-12
            sf = np.where(active, fa.speed_factor, 1.0)
            kT = kT0 * np.where(active, fa.kt_factor, 1.0)
            kQ = kQ0 * np.where(active, fa.kq_factor, 1.0)
        om = X[10:13]
        wc = ctrl.step(
            X, om + gctrl[k], pos_ref[k][:, None], vel_ff[k][:, None], yaw_ref[k], yaw_rate[k]
        )
        Y[k] = om + gnoise[k]
        U[k] = wc
        W[k] = w
        A[k] = angle
        if S is not None:
            S[k, :7] = X[3:10]
            S[k, 7] = plant.forces(w, kT, kQ)[0]
        X, w, angle = plant.advance(X, w, angle, wc * sf, kT, kQ, wind_v[k], wind_w[k], dtc, sub)
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1000)
    if bar is not None:
        bar.update(K - bar.n)
        bar.close()
    if not np.isfinite(X).all():
        raise SimulationError(
            f"the {af.name} simulation diverged (non-finite state); the controller cannot "
            "hold this airframe under the given wind or fault; lower the turbulence or "
            "the fault severity"
        )

    # ---- sensors: vibration superposed on the sampled gyro, then decimation
    keep = slice(None) if decimation == "mean" else slice(None, None, dec)
    tk = t_ctrl[keep]
    flights = []
    names = list(names) if names is not None else [None] * B
    labels = list(labels) if labels is not None else [None] * B
    metas = list(metas) if metas is not None else [{}] * B
    u_names = af.u_names()
    # total imbalance of each rotor in % of a blade's mass at the loss radius
    pct = 100.0 / (af.blade_mass_kg * af.loss_radius * af.prop_diameter_m / 2.0)
    for b in range(B):
        on = (tk[:, None] >= fa.mass_onset[:, b][None, :]).astype(float)
        eps = eps_base[None, :, b] + eps_fault[None, :, b] * on
        vib, acc_vib = vibration(af, W[keep, :, b], A[keep, :, b], eps)
        y = Y[keep, :, b] + vib
        if S is not None:
            f_sp = _specific_force(plant, S[keep, :, b], wind_v[keep, :, b])
            y = np.hstack([y, f_sp + anoise[keep, :, b] + acc_vib])
        y = decimate(y, dec if decimation == "mean" else 1, decimation)
        u = af.speed_to_u(decimate(U[keep, :, b], dec if decimation == "mean" else 1, decimation))
        Nb = int(round(durs[b] * fs))
        y, u = y[:Nb], u[:Nb]
        fault = faults[b]
        label = labels[b]
        if label is None:
            label = HEALTHY if fault is None else f"rotor{_first_rotor(fault)}"
        onset = fault_onset(fault)
        meta = {
            "name": names[b] or f"{af.name}_{b:02d}",
            "source": "simulate",
            "format": "simulated",
            "airframe": af.name,
            "frame": af.frame,
            "scenario": None,
            "seed": _seed_repr(seqs[b]),
            "spawn_key": [int(k) for k in seqs[b].spawn_key],
            "split": None,
            "fault": fault_meta(fault),
            "fault_onset_s": onset,
            "severity": 0.0,
            "maneuver": maneuver,
            "wind": winds[b].to_dict(),
            "altitude_m": altitude_m,
            "ctrl_hz": ctrl_hz,
            "integration_hz": ctrl_hz * sub,
            "decimation": decimation,
            "motor_channels": list(u_names),
            "airborne_threshold": float(af.speed_to_u(np.array(0.5 * af.hover_speed))),
            "airborne_trim_s": [AIRBORNE_TRIM_S, 0.0],
            "propeller_seed": None if props is None else _seed_repr(props[b]),
            "imbalance_pct": [float(x) for x in np.abs(eps_base[:, b] + eps_fault[:, b]) * pct],
        }
        meta.update(dict(metas[b]))
        flights.append(
            Flight(
                np.arange(Nb) / fs,
                y,
                u,
                y_names=["p", "q", "r", "ax", "ay", "az"][: y.shape[1]],
                u_names=u_names,
                y_units=(["rad/s"] * 3 + ["m/s^2"] * 3)[: y.shape[1]],
                u_units=af.u_units(),
                label=label,
                meta=meta,
                fs=fs,
            )
        )
    return flights


def _specific_force(plant: Plant, S: np.ndarray, wind_v: np.ndarray) -> np.ndarray:
    """Specific force in body axes, (N, 3): :math:`-(D/m) R^T (v - v_w) - (F/m) e_3`."""
    q = S[:, 3:7].T
    R = rotation_matrices(q)
    f = np.einsum("ijb,bi->jb", R, S[:, 0:3] - wind_v) * plant.Dm
    f[2] -= S[:, 7]
    return f.T


def _first_rotor(fault: FaultSpec) -> int:
    if isinstance(fault, RotorFault):
        return int(fault.rotor)
    return int(next(iter(fault)).rotor)  # type: ignore[arg-type]


def _seed_repr(ss: np.random.SeedSequence) -> Any:
    """The root seed (an int when the entropy came from one); ``spawn_key`` says which child."""
    e = ss.entropy
    return int(e) if isinstance(e, (int, np.integer)) else [int(x) for x in e]


#: Keyword options :func:`simulate` takes (those of :func:`simulate_batch` for one flight).
SIMULATE_OPTIONS = tuple(
    sorted(
        {
            p.name
            for p in inspect.signature(simulate_batch).parameters.values()
            if p.kind is inspect.Parameter.KEYWORD_ONLY
        }
        - {"n_flights", "durations_s", "names", "labels"}
        | {"label", "name"}
    )
)


def simulate(
    airframe: str | Airframe = "mambo",
    duration_s: float = 60.0,
    fs: float = 200.0,
    maneuver: str = "hover",
    wind: Wind | None = None,
    fault: FaultSpec = None,
    seed: int = 0,
    **kwargs: Any,
) -> Flight:
    """Simulate one multirotor flight: body rates and rotor commands at ``fs`` Hz.

    Parameters
    ----------
    airframe : str or Airframe, default="mambo"
        Preset ``"ardrone"``, ``"hexa680"`` or ``"mambo"``, or an :class:`Airframe`.
    duration_s : float, default=60.0
        Duration, s. The flight starts in trimmed hover (no take-off).
    fs : float, default=200.0
        Log rate, Hz.
    maneuver : {"forward", "hover", "turn"}, default="hover"
        ``"hover"`` holds position at ``altitude_m``; ``"forward"`` accelerates north to
        ``speed_mps``; ``"turn"`` flies a coordinated turn of radius ``radius_m``.
    wind : Wind, optional
        Mean wind, Dryden turbulence and gusts; default calm.
    fault : RotorFault or sequence of RotorFault, optional
        Rotor faults; default healthy.
    seed : int, default=0
        Seed of every random input (wind, gyro noise, imbalance angles); the same seed
        gives a bit-identical flight.
    **kwargs
        Keyword options of :func:`simulate_batch` (``altitude_m``, ``speed_mps``,
        ``radius_m``, ``decimation``, ``integration_hz``, ``label``, ``name``, ...).

    Returns
    -------
    Flight
        ``y`` = gyro p, q, r in rad/s; ``u`` = commanded rotor speeds (rad/s) or PWM (us);
        ``meta`` with ``airframe``, ``fault``, ``fault_onset_s``, ``wind``, ``seed`` and
        ``imbalance_pct``, each rotor's total static imbalance (residual plus any broken
        blade, after the fault onset) in % of a blade's mass at ``loss_radius``.

    Raises
    ------
    SimulationError
        On an unknown airframe (the message lists the presets), an unknown keyword option
        (the message lists :data:`SIMULATE_OPTIONS`, sorted), a non-positive duration or
        rate, a rotor index out of range, or a fault onset after the flight's last sample.

    Examples
    --------
    >>> from flightdata import RotorFault, simulate
    >>> f = simulate("mambo", duration_s=2.0, fs=200, seed=0)
    >>> f.y.shape, f.u_names, f.label
    ((400, 3), ['w1', 'w2', 'w3', 'w4'], 'healthy')
    """
    unknown = sorted(set(kwargs) - set(SIMULATE_OPTIONS))
    if unknown:
        close = {k: difflib.get_close_matches(k, SIMULATE_OPTIONS, n=1) for k in unknown}
        hint = "; ".join(f"{k!r}: did you mean {v[0]!r}?" for k, v in close.items() if v)
        raise SimulationError(
            f"simulate got unknown parameter(s) {unknown}"
            + (f" ({hint})" if hint else "")
            + "; it takes airframe, duration_s, fs, maneuver, wind, fault, seed and the "
            f"keyword options {sorted(SIMULATE_OPTIONS)}"
        )
    label = kwargs.pop("label", None)
    name = kwargs.pop("name", None)
    if not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise SimulationError(f"parameter 'seed' of simulate must be an int >= 0, got {seed!r}")
    if wind is not None and not isinstance(wind, Wind):
        raise SimulationError(
            f"parameter 'wind' of simulate must be a Wind or None, got {type(wind).__name__}"
        )
    return simulate_batch(
        airframe,
        duration_s,
        fs,
        maneuver,
        wind,
        [fault],
        [int(seed)],
        labels=[label],
        names=[name],
        **kwargs,
    )[0]
