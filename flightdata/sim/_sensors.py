"""IMU models for the simulator: white noise, bias random walk, rotor vibration, decimation.

Gyro (and accelerometer) samples are

.. math:: \\tilde\\omega_k = \\omega(t_k) + b(t_k) + n_k + \\omega_{vib}(t_k),
    \\qquad n_k \\sim N(0, N_g^2 f_{imu} / 2), \\qquad b_{k+1} = b_k + N_b \\sqrt{\\Delta t}\\, w_k

with the noise density :math:`N_g` and bias random-walk density :math:`N_b` of the
airframe (IEEE Std 952-1997 noise terms; the white noise band-limited to the Nyquist
frequency of the raw IMU rate :math:`f_{imu}`, 1 kHz). The gyro is calibrated at arming,
so the bias starts at 0.

Rotor vibration is not integrated (rotor frequencies are hundreds of Hz). Instead the
airframe's linear response to each rotor's static imbalance :math:`\\epsilon_i`
(kg m, a complex number carrying its angular position on the rotor) is superposed on the
continuous signal and sampled, so frequencies above Nyquist alias as a real gyro sees them.
A rotor turning at :math:`\\Omega_i` with angle :math:`\\alpha_i = -s_i \\psi_i` in the body
x-y plane (signed frequency :math:`\\nu_i = -s_i \\Omega_i`) pushes its hub at
:math:`(x_i, y_i, -h)` with the force :math:`\\mathrm{Re}\\{\\epsilon_i \\Omega_i^2
e^{j\\alpha_i}\\}(1, -j, 0)`; its moment is :math:`\\hat M_i = \\epsilon_i \\Omega_i^2
(-j h, -h, -j x_i - y_i)`. The rigid body answers with the rate
:math:`\\hat M_i / (J j \\nu_i)`, shaped by one structural mode at the IMU,
:math:`H(\\nu) = 1 / (1 - (\\nu/\\omega_s)^2 + 2 j \\zeta \\nu / \\omega_s)` (a base-excited
single-degree-of-freedom mount; Thomson, *Theory of Vibration with Applications*, ch. 3):

.. math:: \\omega_{vib}(t) = \\sum_i \\mathrm{Re}\\{ J^{-1} \\hat M_i H(\\nu_i)
    e^{j\\alpha_i(t)} / (j \\nu_i) \\}.
"""

from __future__ import annotations

import math

import numpy as np

from .._errors import SimulationError
from ._airframes import Airframe

__all__ = ["imu_noise", "imbalance", "vibration", "decimate"]


def imu_noise(
    density: float,
    walk: float,
    n_samples: int,
    fs: float,
    rng: np.random.Generator,
    *,
    oversample: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """White noise plus bias random walk on three axes, as logged and as averaged.

    The IMU samples at ``oversample * fs``; the logger keeps the last raw sample of each
    period ``1 / fs`` and the controller the mean of the ``oversample`` raw samples (the
    IMU FIFO averaging of ArduPilot and PX4). Both share the bias.

    Parameters
    ----------
    density : float
        White-noise density, units/sqrt(Hz) (rad/s/sqrt(Hz) for a gyro).
    walk : float
        Bias random-walk density, units/s/sqrt(Hz).
    n_samples : int
        Number of periods.
    fs : float
        Rate of the periods (controller rate), Hz.
    rng : numpy.random.Generator
        Random source.
    oversample : int, default=1
        Raw IMU samples per period.

    Returns
    -------
    logged, averaged : ndarray of shape (n_samples, 3)
        Noise of the logged raw sample and of the controller's averaged sample.
    """
    m = max(1, int(oversample))
    sigma = density * math.sqrt(m * fs / 2.0)
    last = rng.standard_normal((n_samples, 3)) * sigma
    others = rng.standard_normal((n_samples, 3)) * (sigma * math.sqrt(m - 1))
    steps = rng.standard_normal((n_samples, 3)) * (walk / math.sqrt(fs))
    steps[0] = 0.0
    bias = np.cumsum(steps, axis=0)
    return last + bias, (last + others) / m + bias


def imbalance(
    airframe: Airframe,
    mass_loss: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Complex static imbalances of the rotors of one flight, kg m.

    Parameters
    ----------
    airframe : Airframe
        Blade mass, propeller radius and the radius of the lost mass.
    mass_loss : ndarray of shape (n,)
        Blade mass-loss fraction per rotor (0 for an intact propeller).
    rng : numpy.random.Generator
        Draws the angular positions of the residual and the broken blade.

    Returns
    -------
    baseline, fault : ndarray of complex, shape (n,)
        The healthy residual imbalance (``airframe.baseline_imbalance`` of the blade
        mass, random angle) and the broken blade's imbalance (random angle).

    Notes
    -----
    Choice: the lost mass sat at ``loss_radius`` (0.85) of the blade radius, the centre
    of mass of a broken-off tip.
    """
    n = airframe.n_rotors
    r = airframe.loss_radius * airframe.prop_diameter_m / 2.0
    ang = rng.uniform(0.0, 2.0 * np.pi, (2, n))
    base = airframe.baseline_imbalance * airframe.blade_mass_kg * r * np.exp(1j * ang[0])
    fault = np.asarray(mass_loss, float) * airframe.blade_mass_kg * r * np.exp(1j * ang[1])
    return base, fault


def vibration(
    airframe: Airframe,
    w: np.ndarray,
    angle: np.ndarray,
    eps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Gyro and accelerometer vibration of rotor imbalances at the sample instants.

    Parameters
    ----------
    airframe : Airframe
        Layout, inertia, mass and structural mode.
    w : ndarray of shape (N, n)
        Rotor speeds at the sample instants, rad/s.
    angle : ndarray of shape (N, n)
        Rotor angles (integrated speed) at the sample instants, rad.
    eps : ndarray of complex, shape (N, n) or (n,)
        Static imbalance of each rotor, kg m (may switch on at a fault onset).

    Returns
    -------
    rates : ndarray of shape (N, 3)
        Body-rate vibration, rad/s.
    accel : ndarray of shape (N, 3)
        Specific-force vibration, m/s^2.
    """
    xy = airframe.rotor_xy
    h = airframe.rotor_height_m
    s = np.asarray(airframe.spin, float)
    nu = -s * np.maximum(w, 1.0)
    ws = 2.0 * np.pi * airframe.mode_hz
    H = 1.0 / (1.0 - (nu / ws) ** 2 + 2j * airframe.mode_damping * nu / ws)
    F = eps * w**2 * H * np.exp(1j * (-s * angle))
    # moment directions per unit complex force: (-j h, -h, -j x - y)
    n = xy.shape[0]
    dirs = np.stack(
        [
            np.full(n, -1j * h, dtype=complex),
            np.full(n, -h, dtype=complex),
            -1j * xy[:, 0] - xy[:, 1],
        ]
    )  # (3, n)
    rate_c = (F / (1j * nu))[:, None, :] * dirs[None, :, :] / airframe.J[None, :, None]
    rates = rate_c.sum(-1).real
    acc = np.stack([F.sum(-1).real, (-1j * F).sum(-1).real, np.zeros(w.shape[0])], -1)
    return rates, acc / airframe.mass_kg


def decimate(x: np.ndarray, factor: int, method: str = "snapshot") -> np.ndarray:
    """Reduce a signal sampled at the controller rate to the log rate.

    Parameters
    ----------
    x : ndarray of shape (N, ...)
        Signal, first axis time.
    factor : int
        Keep one sample in ``factor``.
    method : {"mean", "snapshot"}, default="snapshot"
        ``"snapshot"`` keeps every ``factor``-th sample, as ArduPilot and Parrot loggers
        record the current value (no anti-alias filter); ``"mean"`` averages each block
        of ``factor`` samples (a boxcar anti-alias filter), its time stamp at the block's
        first sample.

    Raises
    ------
    SimulationError
        If ``method`` is unknown; the message lists the options.
    """
    if factor == 1:
        return x
    if method == "snapshot":
        return x[::factor]
    if method == "mean":
        N = (x.shape[0] // factor) * factor
        return x[:N].reshape(N // factor, factor, *x.shape[1:]).mean(1)
    raise SimulationError(
        f"parameter 'decimation' of simulate must be one of ['mean', 'snapshot'], got {method!r}"
    )
