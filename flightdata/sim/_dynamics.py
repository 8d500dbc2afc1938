"""6-DoF rigid-body multirotor dynamics with first-order motors, vectorised across flights.

The rigid-body state of ``B`` flights is one array ``X`` of shape ``(13, B)``: rows 0:3
position (world NED, m), 3:6 velocity (NED, m/s), 6:10 attitude quaternion (w, x, y, z),
body FRD to world NED, 10:13 body rates (p, q, r), rad/s. Rotor speeds ``w`` (rad/s)
and rotor angles (rad) are arrays of shape ``(n, B)``.

Equations (Beard & McLain, *Small Unmanned Aircraft*, ch. 3; rotor drag after Faessler,
Franchi & Scaramuzza, IEEE RA-L 3(2), 2018, eq. 4):

.. math::

    \\dot p = v, \\qquad
    m \\dot v = m g e_3 + R\\,(-F e_3 - D R^T (v - v_w)), \\\\
    J \\dot\\omega = M_{rot} - \\omega \\times J\\omega + h \\times F_{drag}
                     - C_\\omega (\\omega - \\omega_w), \\\\
    \\dot q = \\tfrac12\\, q \\otimes (0, \\omega), \\qquad
    \\tau_m \\dot\\Omega_i = \\Omega_{c,i} - \\Omega_i, \\qquad \\dot\\psi_i = \\Omega_i

with rotor thrust :math:`T_i = k_{T,i} \\Omega_i^2` and torque :math:`Q_i = k_{Q,i}
\\Omega_i^2`. Integration is classical fourth-order Runge-Kutta at a fixed step with the
rotor commands and the wind held over the control period (zero-order hold); the motors
are integrated exactly (:meth:`Plant.advance`); the quaternion is renormalised after
each control period. Rotor gyroscopic moments and blade flapping are neglected.
"""

from __future__ import annotations

import numpy as np

from ._airframes import Airframe, G

__all__ = ["Plant", "hover_state", "rotation_matrices", "euler_angles"]

# Index of q_a q_b in the flattened outer product q q^T (a, b over w, x, y, z).
_W, _X, _Y, _Z = 0, 1, 2, 3


def _qq(a: int, b: int) -> int:
    return a * 4 + b


def _rotation_coefficients() -> np.ndarray:
    """Constant (9, 16) matrix C with ``vec(R) = C vec(q q^T)`` for a unit quaternion q."""
    C = np.zeros((9, 16))
    rows = {
        0: [(-2, _Y, _Y), (-2, _Z, _Z)],
        1: [(2, _X, _Y), (-2, _W, _Z)],
        2: [(2, _X, _Z), (2, _W, _Y)],
        3: [(2, _X, _Y), (2, _W, _Z)],
        4: [(-2, _X, _X), (-2, _Z, _Z)],
        5: [(2, _Y, _Z), (-2, _W, _X)],
        6: [(2, _X, _Z), (-2, _W, _Y)],
        7: [(2, _Y, _Z), (2, _W, _X)],
        8: [(-2, _X, _X), (-2, _Y, _Y)],
    }
    for r, terms in rows.items():
        for c, a, b in terms:
            C[r, _qq(a, b)] += c
    # identity written as (w^2 + x^2 + y^2 + z^2) I, exact for a unit quaternion
    for r in (0, 4, 8):
        for a in range(4):
            C[r, _qq(a, a)] += 1.0
    return C


def _quaternion_rate_matrix() -> np.ndarray:
    r"""Constant (4, 12) matrix E with :math:`\dot q = E\,\mathrm{vec}(q \omega^T)`."""
    E = np.zeros((4, 12))
    # q_dot = 0.5 * q (x) (0, w):  index (c, d) -> 3 c + d, c over q, d over (p, q, r)
    terms = {
        0: [(-1, _X, 0), (-1, _Y, 1), (-1, _Z, 2)],
        1: [(1, _W, 0), (1, _Y, 2), (-1, _Z, 1)],
        2: [(1, _W, 1), (-1, _X, 2), (1, _Z, 0)],
        3: [(1, _W, 2), (1, _X, 1), (-1, _Y, 0)],
    }
    for r, tt in terms.items():
        for c, a, d in tt:
            E[r, 3 * a + d] += 0.5 * c
    return E


def _cross_matrix() -> np.ndarray:
    r"""Constant (3, 9) matrix L with :math:`a \times b = L\,\mathrm{vec}(a b^T)`."""
    L = np.zeros((3, 9))
    for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
        L[i, 3 * j + k] = 1.0
        L[i, 3 * k + j] = -1.0
    return L


_CR = _rotation_coefficients()
_EQ = _quaternion_rate_matrix()
_LC = _cross_matrix()


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (body to world) of unit quaternions ``q`` of shape (4, B).

    Returns
    -------
    ndarray of shape (3, 3, B)
    """
    B = q.shape[1]
    return (_CR @ (q[:, None, :] * q[None, :, :]).reshape(16, B)).reshape(3, 3, B)


def euler_angles(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (ZYX convention, rad) from rotation matrices of shape (3, 3, B)."""
    roll = np.arctan2(R[2, 1], R[2, 2])
    pitch = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.stack([roll, pitch, yaw])


class Plant:
    """The rigid-body and motor model of one airframe, for B flights at once.

    Parameters
    ----------
    airframe : Airframe
        The airframe (mass, inertia, rotor layout, drag, motor time constant).

    Notes
    -----
    The motors are linear with the command held over a control period, so they are
    integrated exactly: :math:`\\Omega(t) = \\Omega_c + (\\Omega_0 - \\Omega_c)
    e^{-t/\\tau_m}`, and the rotor angle is its exact integral. The rigid body is
    integrated by RK4, its rotor thrusts and moments evaluated at the exact rotor speeds
    of each RK4 stage time.
    """

    def __init__(self, airframe: Airframe) -> None:
        af = airframe
        n = af.n_rotors
        xy = af.rotor_xy
        self.n = n
        self.mass = af.mass_kg
        self.tau = af.motor_tau_s
        J = af.J
        scale = np.concatenate([[1.0 / af.mass_kg], 1.0 / J])[:, None]
        # [F/m, Mx/Jx, My/Jy, Mz/Jz] = AT (kT w^2) + AQ (kQ w^2); thrust along -z (FRD)
        self.AT = scale * np.vstack([np.ones(n), -xy[:, 1], xy[:, 0], np.zeros(n)])
        # yaw reaction torque: counter-clockwise rotors (spin +1) yaw the body nose-right
        self.AQ = scale * np.vstack([np.zeros((3, n)), np.asarray(af.spin, float)])
        self.Dm = -np.asarray(af.drag, float)[:, None] / af.mass_kg
        self.J = J[:, None]
        h = af.rotor_height_m
        # moment of the drag force applied at the rotor plane r = (0, 0, -h): r x F
        H = np.array([[0.0, h, 0.0], [-h, 0.0, 0.0], [0.0, 0.0, 0.0]])
        # J^-1 [ -L vec(om Jom^T) + m H f_d - C_w (om - om_w) ] in one matrix
        self.Lz = np.hstack([-_LC, af.mass_kg * H, -np.diag(af.rot_damping)]) / J[:, None]
        self.g = np.array([[0.0], [0.0], [G]])

    def forces(self, w: np.ndarray, kT: np.ndarray, kQ: np.ndarray) -> np.ndarray:
        """Collective thrust per mass and moments per inertia from rotor speeds.

        Parameters
        ----------
        w : ndarray of shape (..., n, B)
            Rotor speeds, rad/s.
        kT, kQ : ndarray of shape (n, B)
            Thrust and torque coefficients, N/(rad/s)^2 and N m/(rad/s)^2.

        Returns
        -------
        ndarray of shape (..., 4, B)
            ``[F/m, Mx/Jx, My/Jy, Mz/Jz]`` in m/s^2 and rad/s^2.
        """
        w2 = w * w
        return self.AT @ (kT * w2) + self.AQ @ (kQ * w2)

    def derivative(
        self, X: np.ndarray, FM: np.ndarray, wind_v: np.ndarray, wind_w: np.ndarray
    ) -> np.ndarray:
        """Time derivative of the rigid-body state ``X`` (13, B), see the module docstring.

        Parameters
        ----------
        X : ndarray of shape (13, B)
            Position, velocity, quaternion, body rates of B flights.
        FM : ndarray of shape (4, B)
            Rotor thrust per mass and moments per inertia (:meth:`forces`).
        wind_v : ndarray of shape (3, B)
            Wind velocity, world NED, m/s.
        wind_w : ndarray of shape (3, B)
            Turbulence angular rates in body axes, rad/s.
        """
        B = X.shape[1]
        v = X[3:6]
        q = X[6:10]
        om = X[10:13]
        R = (_CR @ (q[:, None, :] * q[None, :, :]).reshape(16, B)).reshape(3, 3, B)
        # rotor drag per unit mass in body axes: f_d = -(D/m) R^T (v - v_w)
        f = np.einsum("ijb,ib->jb", R, v - wind_v)
        f *= self.Dm
        # om_dot = M/J + J^-1 (-om x J om + m h x f_d - C_w (om - om_w)); h x f uses f_x, f_y
        z = np.concatenate(
            [(om[:, None, :] * (self.J * om)[None, :, :]).reshape(9, B), f, om - wind_w]
        )
        om_dot = self.Lz @ z
        om_dot += FM[1:4]
        # v_dot = g e3 + R (f_d - (F/m) e3)
        f[2] -= FM[0]
        a = np.einsum("ijb,jb->ib", R, f)
        a += self.g
        # q_dot = 0.5 q (x) (0, om)
        q_dot = _EQ @ (q[:, None, :] * om[None, :, :]).reshape(12, B)
        return np.concatenate([v, a, q_dot, om_dot])

    def advance(
        self,
        X: np.ndarray,
        w: np.ndarray,
        angle: np.ndarray,
        w_cmd: np.ndarray,
        kT: np.ndarray,
        kQ: np.ndarray,
        wind_v: np.ndarray,
        wind_w: np.ndarray,
        dt: float,
        n_steps: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""Integrate one control period ``dt`` with the command ``w_cmd`` held.

        The rigid body takes ``n_steps`` classical RK4 steps of ``h = dt / n_steps``,

        .. math:: X_{k+1} = X_k + \tfrac{h}{6}(k_1 + 2 k_2 + 2 k_3 + k_4),

        the motors and rotor angles are integrated exactly, and the quaternion is
        renormalised at the end of the period.

        Parameters
        ----------
        X : ndarray of shape (13, B)
            Rigid-body states.
        w, angle : ndarray of shape (n, B)
            Rotor speeds (rad/s) and angles (rad) at the start of the period.
        w_cmd : ndarray of shape (n, B)
            Speed commands reaching the motors, rad/s.
        kT, kQ : ndarray of shape (n, B)
            Rotor coefficients during the period.
        wind_v, wind_w : ndarray of shape (3, B)
            Wind velocity (NED, m/s) and turbulence rates (body, rad/s), held.
        dt : float
            Control period, s.
        n_steps : int
            RK4 steps per period.

        Returns
        -------
        (X, w, angle)
            States at the end of the period.
        """
        h = dt / n_steps
        decay = np.exp(-(np.arange(2 * n_steps + 1) * (0.5 * h)) / self.tau)[:, None, None]
        d = w - w_cmd
        FM = self.forces(w_cmd + d * decay, kT, kQ)
        hh, h6 = 0.5 * h, h / 6.0
        f = self.derivative
        for s in range(n_steps):
            F0, Fh, F1 = FM[2 * s], FM[2 * s + 1], FM[2 * s + 2]
            k1 = f(X, F0, wind_v, wind_w)
            k2 = f(X + hh * k1, Fh, wind_v, wind_w)
            k3 = f(X + hh * k2, Fh, wind_v, wind_w)
            k4 = f(X + h * k3, F1, wind_v, wind_w)
            X = X + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        q = X[6:10]
        q /= np.sqrt((q * q).sum(0))
        e = decay[-1, 0, 0]
        angle = angle + w_cmd * dt + d * (self.tau * (1.0 - e))
        return X, w_cmd + d * e, angle


def hover_state(
    airframe: Airframe, n_flights: int, altitude_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States of ``n_flights`` flights in trimmed hover at ``altitude_m`` above ground.

    Returns
    -------
    (X, w, angle)
        Rigid-body states (13, B) with level attitude and zero velocity and rates; rotor
        speeds (n, B) at the hover speed :math:`\\sqrt{m g / (n k_T)}`; rotor angles 0.
    """
    n = airframe.n_rotors
    X = np.zeros((13, n_flights))
    X[2] = -altitude_m
    X[6] = 1.0
    w = np.full((n, n_flights), airframe.hover_speed)
    return X, w, np.zeros((n, n_flights))
