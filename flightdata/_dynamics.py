"""6-DoF rigid-body multirotor dynamics with first-order motors, vectorised across flights.

The state of ``B`` flights is one array ``X`` of shape ``(13 + 2 n, B)``:

=========  ==========================================================
rows       quantity
=========  ==========================================================
0:3        position, world NED, m
3:6        velocity, world NED, m/s
6:10       attitude quaternion (w, x, y, z), body FRD to world NED
10:13      body angular rate (p, q, r), rad/s
13:13+n    rotor speeds, rad/s
13+n:      rotor angles (integrated rotor speed), rad
=========  ==========================================================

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
rotor commands and the wind held over the step (zero-order hold); the quaternion is
renormalised after each step. Rotor gyroscopic moments and blade flapping are neglected.
"""

from __future__ import annotations

import numpy as np

from ._airframes import Airframe, G

__all__ = ["Plant", "hover_state", "rk4_step", "rotation_matrices", "euler_angles"]

# Index of q_a q_b in the flattened outer product q q^T (a, b over w, x, y, z).
_W, _X, _Y, _Z = 0, 1, 2, 3


def _qq(a: int, b: int) -> int:
    return a * 4 + b


def _rotation_coefficients() -> tuple[np.ndarray, np.ndarray]:
    """Constant (9, 16) matrix C and (9, 1) offset so that ``vec(R) = C vec(q q^T) + I``."""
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
    offset = np.eye(3).reshape(9, 1)
    return C, offset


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


_CR, _CR0 = _rotation_coefficients()
_EQ = _quaternion_rate_matrix()
_LC = _cross_matrix()


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (body to world) of unit quaternions ``q`` of shape (4, B).

    Returns
    -------
    ndarray of shape (3, 3, B)
    """
    B = q.shape[1]
    qq = (q[:, None, :] * q[None, :, :]).reshape(16, B)
    return (_CR @ qq + _CR0).reshape(3, 3, B)


def euler_angles(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (ZYX convention, rad) from rotation matrices of shape (3, 3, B)."""
    roll = np.arctan2(R[2, 1], R[2, 2])
    pitch = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.stack([roll, pitch, yaw])


class Plant:
    """Constant matrices of the rigid-body model of one airframe.

    Parameters
    ----------
    airframe : Airframe
        The airframe (mass, inertia, rotor layout, drag, motor time constant).
    """

    def __init__(self, airframe: Airframe) -> None:
        af = airframe
        n = af.n_rotors
        xy = af.rotor_xy
        self.n = n
        self.mass = af.mass_kg
        self.J = af.J[:, None]
        self.Jinv = 1.0 / self.J
        # Rows F, Mx, My, Mz of the thrust map (moment arm of thrust along -z in FRD).
        self.AT = np.vstack([np.ones(n), -xy[:, 1], xy[:, 0], np.zeros(n)])
        # Yaw reaction torque: counter-clockwise rotors (spin +1) yaw the body nose-right.
        self.AQ = np.vstack([np.zeros((3, n)), np.asarray(af.spin, float)])
        self.D = np.asarray(af.drag, float)[:, None]
        self.Cw = np.asarray(af.rot_damping, float)[:, None]
        h = af.rotor_height_m
        # Moment of a body-frame force applied at the rotor plane r = (0, 0, -h): r x F.
        self.H = np.array([[0.0, h, 0.0], [-h, 0.0, 0.0], [0.0, 0.0, 0.0]])
        self.inv_tau = 1.0 / af.motor_tau_s
        self.g = np.array([[0.0], [0.0], [G]])
        self.ez = np.array([[0.0], [0.0], [1.0]])

    def derivative(
        self,
        X: np.ndarray,
        w_cmd: np.ndarray,
        kT: np.ndarray,
        kQ: np.ndarray,
        wind_v: np.ndarray,
        wind_w: np.ndarray,
    ) -> np.ndarray:
        """Time derivative of the state ``X`` (see the module docstring).

        Parameters
        ----------
        X : ndarray of shape (13 + 2 n, B)
            States of B flights.
        w_cmd : ndarray of shape (n, B)
            Rotor-speed commands reaching the motors, rad/s.
        kT, kQ : ndarray of shape (n, B)
            Thrust and torque coefficients per rotor and flight, N/(rad/s)^2, N m/(rad/s)^2.
        wind_v : ndarray of shape (3, B)
            Wind velocity, world NED, m/s.
        wind_w : ndarray of shape (3, B)
            Turbulence angular rates in body axes, rad/s.
        """
        n = self.n
        B = X.shape[1]
        v = X[3:6]
        q = X[6:10]
        om = X[10:13]
        w = X[13 : 13 + n]
        w2 = w * w
        # [F, Mx, My, Mz] = A_T (k_T w^2) + A_Q (k_Q w^2)
        FM = self.AT @ (kT * w2) + self.AQ @ (kQ * w2)
        R = rotation_matrices(q)
        # rotor drag in body axes: F_d = -D R^T (v - v_w)
        vb = (R * (v - wind_v)[:, None, :]).sum(0)
        Fd = -self.D * vb
        Fb = Fd - self.ez * FM[0]
        # m v_dot = m g e3 + R F_b
        a = (R * Fb[None, :, :]).sum(1) / self.mass + self.g
        # J om_dot = M - om x J om + h x F_d - C_w (om - om_w)
        gyro = _LC @ (om[:, None, :] * (self.J * om)[None, :, :]).reshape(9, B)
        M = FM[1:4] - gyro + self.H @ Fd - self.Cw * (om - wind_w)
        om_dot = M * self.Jinv
        q_dot = _EQ @ (q[:, None, :] * om[None, :, :]).reshape(12, B)
        w_dot = (w_cmd - w) * self.inv_tau
        return np.concatenate([v, a, q_dot, om_dot, w_dot, w])


def rk4_step(
    plant: Plant,
    X: np.ndarray,
    h: float,
    w_cmd: np.ndarray,
    kT: np.ndarray,
    kQ: np.ndarray,
    wind_v: np.ndarray,
    wind_w: np.ndarray,
) -> np.ndarray:
    r"""One classical Runge-Kutta step of length ``h`` seconds, inputs held.

    .. math::
        X_{k+1} = X_k + \tfrac{h}{6}(k_1 + 2 k_2 + 2 k_3 + k_4)

    The quaternion rows are renormalised afterwards.
    """
    f = plant.derivative
    k1 = f(X, w_cmd, kT, kQ, wind_v, wind_w)
    k2 = f(X + (0.5 * h) * k1, w_cmd, kT, kQ, wind_v, wind_w)
    k3 = f(X + (0.5 * h) * k2, w_cmd, kT, kQ, wind_v, wind_w)
    k4 = f(X + h * k3, w_cmd, kT, kQ, wind_v, wind_w)
    Xn = X + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    q = Xn[6:10]
    q /= np.sqrt((q * q).sum(0))
    return Xn


def hover_state(airframe: Airframe, n_flights: int, altitude_m: float) -> np.ndarray:
    """States of ``n_flights`` flights in trimmed hover at ``altitude_m`` above ground.

    Level attitude, zero velocity and rates, every rotor at the hover speed
    :math:`\\sqrt{m g / (n k_T)}`, rotor angles zero.
    """
    n = airframe.n_rotors
    X = np.zeros((13 + 2 * n, n_flights))
    X[2] = -altitude_m
    X[6] = 1.0
    X[13 : 13 + n] = airframe.hover_speed
    return X
