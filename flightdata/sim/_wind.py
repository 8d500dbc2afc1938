"""Wind for the simulator: mean wind, Dryden turbulence and discrete "1 - cosine" gusts.

Turbulence follows the continuous Dryden forming filters of MIL-F-8785C (as in MATLAB's
*Dryden Wind Turbulence Model (Continuous)* block), low-altitude form, frozen turbulence
convected past the aircraft at the mean wind speed:

.. math::

    H_u(s) = \\sigma_u \\sqrt{\\frac{2 L_u}{\\pi V}} \\frac{1}{1 + \\frac{L_u}{V} s}, \\quad
    H_{v,w}(s) = \\sigma \\sqrt{\\frac{L}{\\pi V}}
        \\frac{1 + \\frac{\\sqrt3 L}{V} s}{(1 + \\frac{L}{V} s)^2}, \\\\
    H_p(s) = \\sigma_w \\sqrt{\\frac{0.8}{V}}
        \\frac{(\\pi / 4b)^{1/6}}{L_w^{1/3} (1 + \\frac{4b}{\\pi V} s)}, \\quad
    H_q(s) = \\frac{s / V}{1 + \\frac{4b}{\\pi V} s} H_w(s), \\quad
    H_r(s) = \\frac{-s / V}{1 + \\frac{3b}{\\pi V} s} H_v(s),

with :math:`L_w = h`, :math:`L_u = L_v = h / (0.177 + 0.000823 h)^{1.2}` and
:math:`\\sigma_w = \\sigma_u (0.177 + 0.000823 h)^{0.4}` (h in feet, at least 10 ft), and
``b`` the rotor span. The filters are discretised by the bilinear transform and driven by
white noise of variance :math:`\\pi / \\Delta t` (unit one-sided spectral density).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import signal

from .._errors import SimulationError

__all__ = ["Wind", "wind_field", "dryden_scales"]

_FT = 0.3048


@dataclass(frozen=True)
class Wind:
    """Wind at the flight altitude: mean, Dryden turbulence and discrete gusts.

    Parameters
    ----------
    mean_speed : float, default=0.0
        Mean wind speed, m/s.
    direction_deg : float, default=0.0
        Direction the wind blows from, degrees clockwise from north.
    turbulence : float, default=0.0
        Standard deviation of the horizontal turbulence :math:`\\sigma_u = \\sigma_v`, m/s;
        the vertical one follows the MIL-F-8785C low-altitude ratio.
    gust_rate_per_min : float, default=0.0
        Mean number of discrete gusts per minute (Poisson arrivals).
    gust_amplitude : float, default=0.0
        Peak speed of a "1 - cosine" gust, m/s, in a random horizontal direction.
    gust_duration_s : float, default=2.0
        Duration of one gust, s.

    Examples
    --------
    >>> from flightdata import Wind
    >>> Wind(mean_speed=3.0, turbulence=0.8).to_dict()["turbulence"]
    0.8
    """

    mean_speed: float = 0.0
    direction_deg: float = 0.0
    turbulence: float = 0.0
    gust_rate_per_min: float = 0.0
    gust_amplitude: float = 0.0
    gust_duration_s: float = 2.0

    def validate(self) -> Wind:
        """Raise :class:`SimulationError` when a speed, rate or duration is negative."""
        for name in ("mean_speed", "turbulence", "gust_rate_per_min", "gust_amplitude"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0:
                raise SimulationError(
                    f"Wind.{name} must be a finite number >= 0, got {getattr(self, name)!r}"
                )
        if not self.gust_duration_s > 0:
            raise SimulationError(
                f"Wind.gust_duration_s must be > 0 s, got {self.gust_duration_s!r}"
            )
        return self

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict."""
        return asdict(self)


def dryden_scales(altitude_m: float, sigma_u: float) -> tuple[float, float, float, float]:
    """Low-altitude Dryden length scales and vertical intensity (MIL-F-8785C).

    Parameters
    ----------
    altitude_m : float
        Height above ground, m (clamped to at least 10 ft, 3.048 m).
    sigma_u : float
        Horizontal turbulence intensity, m/s.

    Returns
    -------
    (L_u, L_v, L_w, sigma_w)
        Length scales in m and the vertical intensity in m/s.
    """
    h = max(altitude_m / _FT, 10.0)
    base = 0.177 + 0.000823 * h
    L_u = h / base**1.2 * _FT
    L_w = h * _FT
    return L_u, L_u, L_w, sigma_u * base**0.4


@functools.lru_cache(maxsize=256)
def _bilinear(
    b: tuple[float, ...], a: tuple[float, ...], fs: float
) -> tuple[np.ndarray, np.ndarray]:
    return signal.bilinear(b, a, fs)


def _filter(b: list[float], a: list[float], fs: float, x: np.ndarray) -> np.ndarray:
    bz, az = _bilinear(tuple(b), tuple(a), fs)
    return signal.lfilter(bz, az, x)


def wind_field(
    wind: Wind,
    n_samples: int,
    fs: float,
    altitude_m: float,
    span_m: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """One realisation of the wind at ``fs`` Hz.

    Parameters
    ----------
    wind : Wind
        Mean, turbulence and gust parameters.
    n_samples : int
        Number of samples.
    fs : float
        Sample rate, Hz.
    altitude_m : float
        Flight height, m (sets the Dryden scales).
    span_m : float
        Rotor span b (tip to tip), m.
    rng : numpy.random.Generator
        Random source of this flight.

    Returns
    -------
    velocity : ndarray of shape (n_samples, 3)
        Wind velocity, world NED, m/s.
    angular : ndarray of shape (n_samples, 3)
        Turbulence angular rates (p_g, q_g, r_g), rad/s (applied in body axes; the
        aircraft hovers near zero heading).

    Notes
    -----
    Choice: the convection speed is ``max(mean_speed, 1 m/s)``, so turbulence still
    evolves in calm air. The filters start from rest, so the first ``L_u / V`` seconds
    are calmer; the scenarios discard a warm-up when they can.
    """
    wind.validate()
    dt = 1.0 / fs
    sig = float(wind.turbulence)
    chi = math.radians(wind.direction_deg)
    # wind blowing from chi travels towards chi + pi
    along = np.array([-math.cos(chi), -math.sin(chi), 0.0])
    cross = np.array([-along[1], along[0], 0.0])
    vel = np.tile(wind.mean_speed * along, (n_samples, 1))
    ang = np.zeros((n_samples, 3))
    noise = rng.standard_normal((4, n_samples)) * math.sqrt(math.pi / dt)
    if sig > 0:
        V = max(float(wind.mean_speed), 1.0)
        L_u, L_v, L_w, sig_w = dryden_scales(altitude_m, sig)
        b = span_m
        u = _filter([sig * math.sqrt(2 * L_u / (math.pi * V))], [L_u / V, 1.0], fs, noise[0])
        kv = sig * math.sqrt(L_v / (math.pi * V))
        v = _filter(
            [kv * math.sqrt(3) * L_v / V, kv], [(L_v / V) ** 2, 2 * L_v / V, 1.0], fs, noise[1]
        )
        kw = sig_w * math.sqrt(L_w / (math.pi * V))
        w = _filter(
            [kw * math.sqrt(3) * L_w / V, kw], [(L_w / V) ** 2, 2 * L_w / V, 1.0], fs, noise[2]
        )
        kp = sig_w * math.sqrt(0.8 / V) * (math.pi / (4 * b)) ** (1 / 6) / L_w ** (1 / 3)
        p = _filter([kp], [4 * b / (math.pi * V), 1.0], fs, noise[3])
        q = _filter([1.0 / V, 0.0], [4 * b / (math.pi * V), 1.0], fs, w)
        r = _filter([-1.0 / V, 0.0], [3 * b / (math.pi * V), 1.0], fs, v)
        vel += u[:, None] * along + v[:, None] * cross
        vel[:, 2] += w
        ang = np.column_stack([p, q, r])
    if wind.gust_rate_per_min > 0 and wind.gust_amplitude > 0:
        duration = n_samples * dt
        n_gusts = rng.poisson(wind.gust_rate_per_min * duration / 60.0)
        t = np.arange(n_samples) * dt
        for t0, heading in zip(
            rng.uniform(0, duration, n_gusts), rng.uniform(0, 2 * np.pi, n_gusts)
        ):
            tau = (t - t0) / wind.gust_duration_s
            on = (tau >= 0) & (tau <= 1)
            shape = np.where(on, 0.5 * wind.gust_amplitude * (1 - np.cos(2 * np.pi * tau)), 0.0)
            vel[:, 0] += shape * math.cos(heading)
            vel[:, 1] += shape * math.sin(heading)
    return vel, ang
