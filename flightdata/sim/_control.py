"""Cascaded PID flight controller and mixer, vectorised across flights.

Position (P) -> velocity (PI) -> acceleration set-point -> collective thrust and roll /
pitch set-points -> attitude (P) -> body-rate set-points -> body rate (PI) -> moments ->
mixer -> rotor-speed commands. This is the loop structure of ArduPilot's ``AC_PosControl``
/ ``AC_AttitudeControl`` and of the Parrot Minidrone Simulink controller, reduced to its
linear core (Beard & McLain, *Small Unmanned Aircraft*, ch. 6; Mahony, Kumar & Corke,
IEEE RAM 19(3), 2012, sec. "Control").
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from ._airframes import Airframe, G
from ._dynamics import rotation_matrices

__all__ = ["CascadedPID", "Mixer"]


def _product_tensor() -> np.ndarray:
    """Constant (4, 16) T with ``p (x) q = T vec(p q^T)`` (Hamilton product, w first)."""
    T = np.zeros((4, 16))
    # (p (x) q)_w = pw qw - px qx - py qy - pz qz, and so on
    table = {
        0: [(1, 0, 0), (-1, 1, 1), (-1, 2, 2), (-1, 3, 3)],
        1: [(1, 0, 1), (1, 1, 0), (1, 2, 3), (-1, 3, 2)],
        2: [(1, 0, 2), (-1, 1, 3), (1, 2, 0), (1, 3, 1)],
        3: [(1, 0, 3), (1, 1, 2), (-1, 2, 1), (1, 3, 0)],
    }
    for a, terms in table.items():
        for c, i, j in terms:
            T[a, 4 * i + j] = c
    return T


_QP = _product_tensor()


class Mixer:
    r"""Maps collective thrust and body moments to rotor-speed commands.

    .. math::
        T = A^{+} [F, M_x, M_y, M_z]^T, \qquad
        \Omega_c = \mathrm{clip}(\sqrt{T / k_T}, \Omega_{min}, \Omega_{max})

    with :math:`A^{+}` the Moore-Penrose pseudo-inverse of the nominal allocation matrix
    (:meth:`Airframe.allocation`); for a hexa-x it spreads the load over the six rotors
    with the least sum of squared thrusts. The mixer knows the nominal rotors only: a
    faulty rotor is compensated by the controller's integrators, not by the mixer.

    Parameters
    ----------
    airframe : Airframe
        The airframe.
    """

    def __init__(self, airframe: Airframe) -> None:
        self.pinv = np.linalg.pinv(airframe.allocation())
        self.kT = airframe.k_thrust
        self.T_min = airframe.k_thrust * airframe.w_min**2
        self.w_min, self.w_max = airframe.w_min, airframe.w_max

    def __call__(self, FM: np.ndarray) -> np.ndarray:
        """Rotor-speed commands (n, B), rad/s, from ``FM`` = [F, Mx, My, Mz] of shape (4, B)."""
        T = self.pinv @ FM
        w = np.sqrt(np.maximum(T, self.T_min) / self.kT)
        return np.clip(w, self.w_min, self.w_max)


class CascadedPID:
    """Cascaded position / attitude / rate controller for ``n_flights`` flights at once.

    Parameters
    ----------
    airframe : Airframe
        Gains (``airframe.gains``), mass, inertia and gyro filter cut-off.
    n_flights : int
        Number of flights B controlled in parallel.
    dt : float
        Control (rate-loop) period, s.
    outer_every : int, default=1
        Run the position / velocity loop once every ``outer_every`` ticks (ArduPilot runs
        its position controller at 50-100 Hz, below the rate loop).

    Notes
    -----
    Choice: the attitude and position come from a perfect estimator (the true state).
    The rate loop uses the measured gyro (white noise and bias) after a second-order
    Butterworth low-pass at ``airframe.gyro_lpf_hz`` (ArduPilot's ``INS_GYRO_FILTER``),
    so gyro noise below the cut-off enters the rotor commands while the raw logged gyro
    keeps its full-band noise and rotor vibration. Roll and pitch set-points come from the
    small-angle inversion of the horizontal acceleration set-point at the current yaw,
    limited to ``gains.max_tilt_rad``; the attitude error is the vector part of the error
    quaternion :math:`q_e = q_{sp}^{-1} \\otimes q`, :math:`e = -2\\,\\mathrm{sign}(q_{e,w})
    \\vec q_e` (as PX4's attitude controller; no Euler-angle singularity, shortest way
    round); integrators are clamped (anti-windup).
    """

    def __init__(
        self, airframe: Airframe, n_flights: int, dt: float, *, outer_every: int = 1
    ) -> None:
        g = airframe.gains
        c = lambda v: np.asarray(v, dtype=np.float64)[:, None]  # noqa: E731
        self.rate_kp, self.rate_ki, self.att_kp = c(g.rate_kp), c(g.rate_ki), c(g.att_kp)
        self.pos_kp, self.vel_kp, self.vel_ki = c(g.pos_kp), c(g.vel_kp), c(g.vel_ki)
        self.max_tilt = g.max_tilt_rad
        self.mass = airframe.mass_kg
        self.J = airframe.J[:, None]
        self.dt = dt
        self.outer_every = max(1, int(outer_every))
        self.mixer = Mixer(airframe)
        B = n_flights
        self.i_rate = np.zeros((3, B))
        self.i_vel = np.zeros((3, B))
        # integrator limits: the rate integrator may command up to half the moment of
        # the weight on one arm; the velocity integrator up to 0.3 g
        m_max = 0.5 * airframe.arm_m * airframe.mass_kg * G / airframe.J
        self.i_rate_max = (m_max / np.asarray(g.rate_ki))[:, None]
        self.i_vel_max = (0.3 * G / np.asarray(g.vel_ki))[:, None]
        # gyro low-pass, direct form II transposed
        b, a = signal.butter(2, airframe.gyro_lpf_hz, fs=1.0 / dt)
        self.b, self.a = b, a
        self.z1 = np.zeros((3, B))
        self.z2 = np.zeros((3, B))
        self.F = np.full((1, B), airframe.mass_kg * G)
        self.q_sp_conj = np.zeros((4, B))
        self.q_sp_conj[0] = 1.0
        self.tick = 0

    def _outer(self, X: np.ndarray, yaw_ref: float) -> None:
        dt = self.dt * self.outer_every
        R = rotation_matrices(X[6:10])
        yaw = np.arctan2(R[1, 0], R[0, 0])
        # velocity set-point from the position error, then PI on velocity
        e_v = self._vel_ff + self.pos_kp * (self._pos_ref - X[0:3]) - X[3:6]
        self.i_vel = np.minimum(np.maximum(self.i_vel + e_v * dt, -self.i_vel_max), self.i_vel_max)
        a_sp = self.vel_kp * e_v + self.vel_ki * self.i_vel
        # tilt set-points: phi = (-s a_x + c a_y) / g, theta = -(c a_x + s a_y) / g
        cy, sy = np.cos(yaw), np.sin(yaw)
        tilt = np.stack([-sy * a_sp[0] + cy * a_sp[1], -(cy * a_sp[0] + sy * a_sp[1])]) / G
        tilt = np.clip(tilt, -self.max_tilt, self.max_tilt)
        # collective thrust F = m (g - a_z) / cos(tilt)
        self.F = (self.mass * (G - a_sp[2]) / np.maximum(R[2, 2], 0.5))[None, :]
        # set-point attitude (ZYX Euler -> quaternion), stored conjugated
        hr, hp, hy = 0.5 * tilt[0], 0.5 * tilt[1], 0.5 * yaw_ref
        cr, sr, cp, sp = np.cos(hr), np.sin(hr), np.cos(hp), np.sin(hp)
        cyw, syw = np.cos(hy), np.sin(hy)
        self.q_sp_conj = np.stack(
            [
                cr * cp * cyw + sr * sp * syw,
                -(sr * cp * cyw - cr * sp * syw),
                -(cr * sp * cyw + sr * cp * syw),
                -(cr * cp * syw - sr * sp * cyw),
            ]
        )

    def step(
        self,
        X: np.ndarray,
        gyro: np.ndarray,
        pos_ref: np.ndarray,
        vel_ff: np.ndarray,
        yaw_ref: float,
        yaw_rate_ff: float,
    ) -> np.ndarray:
        """One control tick: rotor-speed commands (n, B) in rad/s.

        Parameters
        ----------
        X : ndarray of shape (13, B)
            True rigid-body states (position, velocity and attitude are used).
        gyro : ndarray of shape (3, B)
            Measured body rates, rad/s (filtered here before use).
        pos_ref : ndarray of shape (3, 1) or (3, B)
            Position set-point, world NED, m.
        vel_ff : ndarray of shape (3, 1) or (3, B)
            Velocity feed-forward, m/s.
        yaw_ref, yaw_rate_ff : float
            Heading set-point (rad) and its rate (rad/s).
        """
        b, a = self.b, self.a
        gf = b[0] * gyro + self.z1
        self.z1 = b[1] * gyro - a[1] * gf + self.z2
        self.z2 = b[2] * gyro - a[2] * gf
        if self.tick % self.outer_every == 0:
            self._pos_ref, self._vel_ff = pos_ref, vel_ff
            self._outer(X, yaw_ref)
        self.tick += 1
        # attitude error q_e = q_sp^-1 (x) q; e = -2 sign(w_e) (x_e, y_e, z_e), the body-axis
        # rotation vector to the set-point for small errors (shortest way round)
        B = X.shape[1]
        qe = _QP @ (self.q_sp_conj[:, None, :] * X[6:10][None, :, :]).reshape(16, B)
        rate_sp = self.att_kp * (qe[1:] * (-2.0 * np.sign(qe[0])))
        rate_sp[2] += yaw_rate_ff
        # rate PI: M = J (kp e + ki int e)
        e_r = rate_sp - gf
        self.i_rate = np.minimum(
            np.maximum(self.i_rate + e_r * self.dt, -self.i_rate_max), self.i_rate_max
        )
        M = self.J * (self.rate_kp * e_r + self.rate_ki * self.i_rate)
        return self.mixer(np.concatenate([self.F, M]))
