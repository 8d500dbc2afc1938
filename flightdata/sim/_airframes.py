"""Airframe data for the simulator: mass, inertia, rotor layout, rotor and motor constants.

An :class:`Airframe` is plain data; the dynamics, controller and sensor models read it.
Three presets reproduce the aircraft of the two methods in DESIGN.md:

``"mambo"``
    Parrot Mambo class quad-x, 63 g (inertia and arm length of MATLAB's Parrot
    Minidrone model), 66 mm propellers, controller at 200 Hz.
``"ardrone"``
    Parrot AR.Drone class quad-x, 420 g (inertia from the AR.Drone 2.0 identification
    literature), 200 mm propellers, controller at 200 Hz.
``"hexa680"``
    8.65 kg hexa-x on a 695 mm frame with 300 mm propellers, ArduPilot motor numbering.

Rotor constants follow propeller momentum theory, :math:`T = C_T \\rho n^2 D^4` and
:math:`Q = C_Q \\rho n^2 D^5` with ``n`` in rev/s (Leishman, *Principles of Helicopter
Aerodynamics*, 2nd ed., ch. 2); in rad/s this is :math:`T = k_T \\omega^2`,
:math:`k_T = C_T \\rho D^4 / (4 \\pi^2)`, and likewise :math:`k_Q = C_Q \\rho D^5 / (4\\pi^2)`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .._errors import SimulationError

__all__ = ["Airframe", "Gains", "AIRFRAMES", "get_airframe", "rotor_constants"]

#: Air density at sea level, ISA, kg/m^3.
RHO = 1.225
#: Gravitational acceleration, m/s^2.
G = 9.80665


def rotor_constants(c_t: float, c_q: float, diameter_m: float) -> tuple[float, float]:
    r"""Thrust and torque coefficients per (rad/s)^2 from the propeller coefficients.

    .. math:: k_T = C_T \rho D^4 / (4\pi^2), \qquad k_Q = C_Q \rho D^5 / (4\pi^2)

    Parameters
    ----------
    c_t, c_q : float
        Dimensionless thrust and torque coefficients (rev/s convention).
    diameter_m : float
        Propeller diameter in metres.

    Returns
    -------
    (float, float)
        ``k_T`` in N/(rad/s)^2 and ``k_Q`` in N m/(rad/s)^2.
    """
    scale = RHO / (4.0 * math.pi**2)
    return c_t * scale * diameter_m**4, c_q * scale * diameter_m**5


@dataclass(frozen=True)
class Gains:
    """Cascaded PID gains, normalised so that they carry over between airframes.

    Moments are commanded as ``J * (rate_kp * e + rate_ki * integral(e))``, so the rate
    gains are in 1/s and 1/s^2 whatever the inertia; the attitude gain maps an angle
    error (rad) to a rate set-point (rad/s); the velocity loop maps m/s to m/s^2.

    Attributes
    ----------
    rate_kp, rate_ki : tuple of 3 float
        Body-rate PI gains (roll, pitch, yaw), 1/s and 1/s^2.
    att_kp : tuple of 3 float
        Attitude P gains (roll, pitch, yaw), 1/s.
    pos_kp : tuple of 3 float
        Position P gains (north, east, down), 1/s.
    vel_kp, vel_ki : tuple of 3 float
        Velocity PI gains, 1/s and 1/s^2.
    max_tilt_rad : float
        Largest roll or pitch set-point, rad.
    """

    rate_kp: tuple[float, float, float]
    rate_ki: tuple[float, float, float]
    att_kp: tuple[float, float, float]
    pos_kp: tuple[float, float, float]
    vel_kp: tuple[float, float, float]
    vel_ki: tuple[float, float, float]
    max_tilt_rad: float = 0.35


def _gains_for(tau_s: float, *, yaw_scale: float = 0.5) -> Gains:
    """Gains for a motor time constant ``tau_s``: rate-loop damping ratio about 0.7.

    With a first-order motor, the rate loop is ``tau s^2 + s + kp = 0``; ``kp = 0.4 / tau``
    gives a damping ratio of 0.79. Each outer loop is 3-4 times slower than the one inside.
    """
    kp = 0.4 / tau_s
    att = kp / 4.0
    vel = att / 3.0
    return Gains(
        rate_kp=(kp, kp, kp * yaw_scale),
        rate_ki=(kp, kp, kp * yaw_scale),
        att_kp=(att, att, att * yaw_scale),
        pos_kp=(vel / 3.0, vel / 3.0, vel / 2.0),
        vel_kp=(vel, vel, 1.5 * vel),
        vel_ki=(vel / 4.0, vel / 4.0, vel / 2.0),
    )


@dataclass(frozen=True)
class Airframe:
    """A multirotor airframe as data.

    Body axes are front-right-down (FRD), world axes north-east-down (NED). Rotor ``i``
    (1-based in names, 0-based in arrays) sits at angle ``rotor_angles_deg[i]`` measured
    clockwise from the nose, at distance ``arm_m`` from the centre of gravity, its disc
    ``rotor_height_m`` above it.

    Attributes
    ----------
    name : str
        Preset name.
    frame : {"quad-x", "hexa-x"}
        Frame class.
    mass_kg : float
        Take-off mass, kg.
    inertia : tuple of 3 float
        Principal moments of inertia Ixx, Iyy, Izz, kg m^2 (products neglected).
    arm_m : float
        Centre of gravity to rotor axis, m.
    rotor_angles_deg : tuple of float
        Rotor azimuths, degrees clockwise from the nose.
    spin : tuple of int
        +1 for a rotor turning counter-clockwise seen from above (its reaction yaws the
        body nose-right, positive r), -1 for clockwise.
    prop_diameter_m : float
        Propeller diameter, m.
    k_thrust, k_torque : float
        Rotor thrust and torque per squared rotor speed, N/(rad/s)^2 and N m/(rad/s)^2.
    motor_tau_s : float
        First-order motor time constant, s.
    w_min, w_max : float
        Rotor-speed limits (idle and full throttle), rad/s.
    drag : tuple of 3 float
        Linear (rotor-induced) drag coefficients along body x, y, z, N/(m/s).
    rot_damping : tuple of 3 float
        Aerodynamic rotational damping, N m/(rad/s).
    rotor_height_m : float
        Height of the rotor plane above the centre of gravity, m.
    blade_mass_kg : float
        Mass of one propeller blade, kg.
    n_blades : int
        Blades per propeller.
    loss_radius : float
        Radius, as a fraction of the blade radius, at which mass lost from a broken
        blade tip sat (its centre of mass).
    baseline_imbalance : float
        Residual imbalance of a healthy rotor, as an equivalent fraction of blade mass.
    mode_hz, mode_damping : float
        Frequency and damping ratio of the airframe's first structural mode seen by the
        IMU; it shapes the vibration the gyro records.
    ctrl_hz : float
        Controller (and gyro sampling) rate, Hz.
    outer_hz : float
        Rate of the position / velocity loop, Hz.
    gyro_lpf_hz : float
        Cut-off of the controller's second-order gyro low-pass, Hz.
    u_kind : {"rotor_speed", "pwm"}
        What the log records as inputs: commanded rotor speed in rad/s, or PWM in
        microseconds through ``pwm_range``.
    pwm_range : tuple of 2 float
        PWM at ``w_min`` and at ``w_max``, us (linear map).
    imu_hz : float
        Raw IMU sample rate, Hz; the controller averages the raw samples of each tick.
    gyro_noise_density : float
        In-flight gyro white-noise density (sensor plus broadband vibration),
        rad/s/sqrt(Hz).
    gyro_bias_walk : float
        Gyro bias random-walk density, rad/s^2/sqrt(Hz).
    accel_noise_density : float
        Accelerometer white-noise density, m/s^2/sqrt(Hz).
    accel_bias_walk : float
        Accelerometer bias random-walk density, m/s^3/sqrt(Hz).
    gains : Gains
        Controller gains.
    """

    name: str
    frame: str
    mass_kg: float
    inertia: tuple[float, float, float]
    arm_m: float
    rotor_angles_deg: tuple[float, ...]
    spin: tuple[int, ...]
    prop_diameter_m: float
    k_thrust: float
    k_torque: float
    motor_tau_s: float
    w_min: float
    w_max: float
    drag: tuple[float, float, float]
    rot_damping: tuple[float, float, float]
    rotor_height_m: float
    blade_mass_kg: float
    n_blades: int = 2
    loss_radius: float = 0.85
    baseline_imbalance: float = 0.003
    mode_hz: float = 150.0
    mode_damping: float = 0.05
    ctrl_hz: float = 200.0
    outer_hz: float = 50.0
    gyro_lpf_hz: float = 40.0
    u_kind: str = "rotor_speed"
    pwm_range: tuple[float, float] = (1100.0, 1900.0)
    imu_hz: float = 1000.0
    gyro_noise_density: float = 1.0e-3
    gyro_bias_walk: float = 1.0e-5
    accel_noise_density: float = 4.0e-3
    accel_bias_walk: float = 1.0e-4
    gains: Gains = field(default_factory=lambda: _gains_for(0.03))

    # ------------------------------------------------------------------ derived
    @property
    def n_rotors(self) -> int:
        """Number of rotors n."""
        return len(self.rotor_angles_deg)

    @property
    def J(self) -> np.ndarray:
        """Diagonal of the inertia matrix, kg m^2, shape (3,)."""
        return np.asarray(self.inertia, dtype=np.float64)

    @property
    def rotor_xy(self) -> np.ndarray:
        """Rotor positions in body x (forward) and y (right), m, shape (n, 2)."""
        a = np.deg2rad(np.asarray(self.rotor_angles_deg, dtype=np.float64))
        return self.arm_m * np.column_stack([np.cos(a), np.sin(a)])

    @property
    def hover_speed(self) -> float:
        r"""Rotor speed at which the rotors carry the weight, rad/s.

        .. math:: \omega_h = \sqrt{m g / (n k_T)}
        """
        return math.sqrt(self.mass_kg * G / (self.n_rotors * self.k_thrust))

    def allocation(self) -> np.ndarray:
        r"""The matrix from rotor thrusts to collective thrust and body moments, (4, n).

        .. math::
            [F, M_x, M_y, M_z]^T = A\,T, \quad A = [1;\ -y_i;\ x_i;\ s_i k_Q / k_T]

        Thrust acts along -z (FRD), so a rotor at ``(x_i, y_i)`` adds ``-y_i T_i`` to the
        roll moment and ``x_i T_i`` to the pitch moment; a counter-clockwise rotor
        (``s_i = +1``) adds ``k_Q / k_T`` times its thrust to the yaw moment.
        """
        xy = self.rotor_xy
        kappa = self.k_torque / self.k_thrust
        return np.vstack(
            [np.ones(self.n_rotors), -xy[:, 1], xy[:, 0], kappa * np.asarray(self.spin, float)]
        )

    def speed_to_u(self, w: np.ndarray) -> np.ndarray:
        """Commanded rotor speed (rad/s) to the logged input (rad/s, or PWM in us).

        For ``u_kind="pwm"`` the map is linear: ``w_min -> pwm_range[0]`` and
        ``w_max -> pwm_range[1]`` (1100..1900 us for the hexa, as ArduPilot's
        ``MOT_PWM_MIN/MAX``).
        """
        if self.u_kind == "pwm":
            lo, hi = self.pwm_range
            return lo + (hi - lo) * (w - self.w_min) / (self.w_max - self.w_min)
        return w

    def u_names(self) -> list[str]:
        """Input channel names: ``w1..wn`` for rotor speeds, ``C1..Cn`` for PWM."""
        prefix = "C" if self.u_kind == "pwm" else "w"
        return [f"{prefix}{i + 1}" for i in range(self.n_rotors)]

    def u_units(self) -> list[str]:
        """Input channel units: ``rad/s`` or ``us``."""
        return ["us" if self.u_kind == "pwm" else "rad/s"] * self.n_rotors

    def validate(self) -> Airframe:
        """Check the airframe's data for consistency; returns ``self``.

        Raises
        ------
        SimulationError
            If the rotor lists differ in length, a physical constant is not positive, the
            speed limits are inverted or the rotors cannot lift the aircraft.
        """
        n = len(self.rotor_angles_deg)
        if n < 3 or len(self.spin) != n or any(s not in (-1, 1) for s in self.spin):
            raise SimulationError(
                f"airframe {self.name!r} needs at least 3 rotors with one spin (+1 or -1) "
                f"each; got {n} rotor angles and spins {list(self.spin)}"
            )
        for name in (
            "mass_kg",
            "arm_m",
            "prop_diameter_m",
            "k_thrust",
            "k_torque",
            "motor_tau_s",
            "w_max",
            "ctrl_hz",
            "imu_hz",
            "gyro_lpf_hz",
            "outer_hz",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise SimulationError(
                    f"airframe {self.name!r}: {name} must be a positive number, got {v!r}"
                )
        if len(self.inertia) != 3 or min(self.inertia) <= 0:
            raise SimulationError(
                f"airframe {self.name!r}: inertia must be three positive moments (kg m^2), "
                f"got {self.inertia!r}"
            )
        if not 0 <= self.w_min < self.w_max:
            raise SimulationError(
                f"airframe {self.name!r}: need 0 <= w_min < w_max, got w_min = {self.w_min}, "
                f"w_max = {self.w_max} rad/s"
            )
        if self.hover_speed >= self.w_max:
            raise SimulationError(
                f"airframe {self.name!r} cannot hover: it needs {self.hover_speed:.1f} rad/s "
                f"per rotor but w_max = {self.w_max} rad/s; raise w_max or k_thrust"
            )
        if self.u_kind not in ("pwm", "rotor_speed"):
            raise SimulationError(
                f"airframe {self.name!r}: u_kind must be 'pwm' or 'rotor_speed', "
                f"got {self.u_kind!r}"
            )
        if self.gyro_lpf_hz >= self.ctrl_hz / 2:
            raise SimulationError(
                f"airframe {self.name!r}: gyro_lpf_hz = {self.gyro_lpf_hz} Hz must lie below "
                f"half the controller rate ({self.ctrl_hz / 2} Hz)"
            )
        return self

    def with_changes(self, **changes: Any) -> Airframe:
        """A copy with some fields replaced (e.g. ``mass_kg=0.07``)."""
        return replace(self, **changes)


def _mambo() -> Airframe:
    # Propeller coefficients of small fixed-pitch propellers (C_T ~ 0.1, C_Q ~ 0.008).
    kt, kq = rotor_constants(0.10, 0.008, 0.066)
    tau = 0.02
    m = 0.063
    J = (5.82857e-5, 7.16914e-5, 1.0e-4)
    return Airframe(
        name="mambo",
        frame="quad-x",
        mass_kg=m,
        inertia=J,
        arm_m=0.0624,
        # ArduPilot QUAD/X numbering: 1 front-right, 2 rear-left, 3 front-left, 4 rear-right.
        rotor_angles_deg=(45.0, -135.0, -45.0, 135.0),
        spin=(1, 1, -1, -1),
        prop_diameter_m=0.066,
        k_thrust=kt,
        k_torque=kq,
        motor_tau_s=tau,
        w_min=300.0,
        w_max=2500.0,
        drag=(0.3 * m, 0.3 * m, 0.1 * m),
        rot_damping=tuple(j / 0.5 for j in J),
        rotor_height_m=0.01,
        blade_mass_kg=0.0004,
        mode_hz=180.0,
        ctrl_hz=200.0,
        gyro_noise_density=4.0e-4,
        gains=_gains_for(tau),
    )


def _ardrone() -> Airframe:
    kt, kq = rotor_constants(0.10, 0.008, 0.20)
    tau = 0.03
    m = 0.42
    J = (2.237e-3, 2.985e-3, 4.803e-3)
    return Airframe(
        name="ardrone",
        frame="quad-x",
        mass_kg=m,
        inertia=J,
        arm_m=0.1785,
        rotor_angles_deg=(45.0, -135.0, -45.0, 135.0),
        spin=(1, 1, -1, -1),
        prop_diameter_m=0.20,
        k_thrust=kt,
        k_torque=kq,
        motor_tau_s=tau,
        w_min=100.0,
        w_max=730.0,
        drag=(0.3 * m, 0.3 * m, 0.1 * m),
        rot_damping=tuple(j / 0.5 for j in J),
        rotor_height_m=0.02,
        blade_mass_kg=0.0025,
        # Choice: the AR.Drone navigation board sits on foam; its isolation mode (30 Hz)
        # lies below the rotor frequency and attenuates the 1P vibration.
        mode_hz=30.0,
        mode_damping=0.1,
        ctrl_hz=200.0,
        gyro_noise_density=4.0e-4,
        gains=_gains_for(tau),
    )


def _hexa680() -> Airframe:
    kt, kq = rotor_constants(0.11, 0.008, 0.30)
    tau = 0.06
    m = 8.65
    J = (0.27, 0.27, 0.48)
    return Airframe(
        name="hexa680",
        frame="hexa-x",
        mass_kg=m,
        inertia=J,
        arm_m=0.695 / 2.0,
        # ArduPilot HEXA/X (AP_MotorsMatrix): motor 1 at 90 deg CW, 2 at -90 CCW,
        # 3 at -30 CW, 4 at 150 CCW, 5 at 30 CCW, 6 at -150 CW.
        rotor_angles_deg=(90.0, -90.0, -30.0, 150.0, 30.0, -150.0),
        spin=(-1, 1, -1, 1, 1, -1),
        prop_diameter_m=0.30,
        k_thrust=kt,
        k_torque=kq,
        motor_tau_s=tau,
        w_min=150.0,
        w_max=1150.0,
        drag=(0.3 * m, 0.3 * m, 0.1 * m),
        rot_damping=tuple(j / 0.5 for j in J),
        rotor_height_m=0.08,
        blade_mass_kg=0.012,
        mode_hz=60.0,
        # Choice: 250 Hz (ArduPilot runs 400 Hz) so that a 500 Hz integration grid holds
        # whole control periods; the log is decimated to 10 Hz anyway.
        ctrl_hz=250.0,
        gyro_lpf_hz=20.0,
        u_kind="pwm",
        gyro_noise_density=6.0e-4,
        gains=_gains_for(tau),
    )


#: The airframe presets by name.
AIRFRAMES: dict[str, Airframe] = {"ardrone": _ardrone(), "hexa680": _hexa680(), "mambo": _mambo()}


def get_airframe(airframe: str | Airframe) -> Airframe:
    """Normalise an airframe name or object to an :class:`Airframe`.

    Parameters
    ----------
    airframe : str or Airframe
        A preset name (``"ardrone"``, ``"hexa680"``, ``"mambo"``) or an airframe.

    Raises
    ------
    SimulationError
        If the name is not a preset (the message lists the presets) or a custom airframe
        is inconsistent (:meth:`Airframe.validate`).
    """
    if isinstance(airframe, Airframe):
        return airframe.validate()
    try:
        return AIRFRAMES[str(airframe)]
    except KeyError:
        raise SimulationError(
            f"parameter 'airframe' of simulate must be one of {sorted(AIRFRAMES)} or an "
            f"Airframe object, got {airframe!r}; build a custom one with "
            "flightdata.sim._airframes.Airframe(...) or AIRFRAMES['mambo'].with_changes(...)"
        ) from None
