r"""The SPRT's fault threshold for a false-alarm probability per *window*, from its
healthy increment distribution (a Markov chain on the log-likelihood ratio).

A restarting SPRT keeps its sum :math:`S` in the continuation region :math:`(b, a)`;
every sample adds an increment :math:`s_t` (i.i.d. under H0 with cdf :math:`F`); the sum
restarts from 0 when it leaves the region, at :math:`b` (a healthy decision) or at
:math:`a` (a fault decision). Discretising :math:`(b, a)` into ``M`` cells of width
:math:`w = (a - b) / M` centred at :math:`x_i` gives the transition matrix

.. math::

    T_{ij} = F(e_{j+1} - x_i) - F(e_j - x_i), \quad
    \ell_i = F(b - x_i), \quad h_i = 1 - F(a - x_i)

(``e_j`` the cell edges; ``ell`` restarts at the cell of 0, ``h`` is a fault decision,
which restarts there too). Between windows the test is in its long-run state, the
stationary distribution :math:`\pi` of :math:`P = T + (\ell + h) \mathbf 1_0^\top`; a
window adds ``n`` new samples, and its false-alarm probability is

.. math:: \alpha_w(a) = 1 - \pi^\top Q^n \mathbf 1, \qquad Q = T + \ell\, \mathbf 1_0^\top

(the probability that one of the ``n`` steps crosses ``a``). :func:`window_threshold`
solves :math:`\alpha_w(a) = \alpha` for ``a`` (Brent's method; :math:`\alpha_w` falls
as ``a`` grows).

References
----------
D. Brook, D. A. Evans, "An approach to the probability distribution of CUSUM run length",
*Biometrika* 59(3), 539-549, 1972 (the same discretisation for Page's test).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import optimize, special

from flightdata import DetectionError

__all__ = ["llr_cdf", "window_false_alarm", "window_threshold"]

#: Cells of the continuation region; the threshold moves by < 0.5 % between 256 and 1024.
N_STATES = 256


def llr_cdf(mode: str, m: int, k: float, delta2: float) -> Callable[[np.ndarray], np.ndarray]:
    r"""The cdf of one LLR increment under H0 (the increments of :func:`llr_increments`).

    ``mode="variance"``: :math:`s = -\frac{m}{2}\ln k + \frac{1}{2}(1 - \frac{1}{k}) q`,
    :math:`q \sim \chi^2(m)`; ``mode="mean"``: :math:`s \sim N(-\delta^2/2, \delta^2)`.

    Parameters
    ----------
    mode : {"mean", "variance"}
    m : int
        Residual channels.
    k : float
        Covariance inflation under H1 (variance mode).
    delta2 : float
        Squared whitened mean shift (mean mode).
    """
    if mode == "variance":
        off, c = -0.5 * m * math.log(k), 0.5 * (1.0 - 1.0 / k)
        return lambda z: special.chdtr(m, np.maximum((z - off) / c, 0.0))
    sd = math.sqrt(delta2)
    return lambda z: special.ndtr((z + 0.5 * delta2) / sd)


def window_false_alarm(
    a: float,
    b: float,
    n: int,
    cdf: Callable[[np.ndarray], np.ndarray],
    *,
    n_states: int = N_STATES,
) -> float:
    r"""Probability that a healthy window of ``n`` new samples holds a fault decision.

    Parameters
    ----------
    a, b : float
        Upper (fault) and lower (healthy) thresholds on the LLR, ``b < 0 < a``.
    n : int
        New increments per window (``L - p`` for windows that do not overlap).
    cdf : callable
        Cdf of one increment under H0 (:func:`llr_cdf`), vectorised.
    n_states : int, default=256
        Cells of ``(b, a)``.

    Returns
    -------
    float
        :math:`\alpha_w(a)` of the module docstring.
    """
    M = int(n_states)
    w = (a - b) / M
    x = b + (np.arange(M) + 0.5) * w
    # T_ij = F(e_{j+1} - x_i) - F(e_j - x_i): a function of j - i only (uniform grid)
    offsets = np.arange(-(M - 1), M + 1)
    Fd = cdf(offsets * w - 0.5 * w)  # F(e_j - x_i) with j - i = offset
    band = Fd[1:] - Fd[:-1]
    idx = np.arange(M)[None, :] - np.arange(M)[:, None] + (M - 1)
    T = band[idx]
    low = cdf(b - x)
    high = 1.0 - cdf(a - x)
    z = min(M - 1, int((0.0 - b) // w))  # the cell holding the restart value 0
    P = T.copy()
    P[:, z] += low + high
    # stationary distribution: pi' (P - I) = 0, sum(pi) = 1
    A = P.T - np.eye(M)
    A[-1] = 1.0
    rhs = np.zeros(M)
    rhs[-1] = 1.0
    pi = np.linalg.solve(A, rhs)
    Q = T
    Q[:, z] += low
    # pi' Q^n 1, as n matrix-vector products from the right
    v = np.ones(M)
    for _ in range(int(n)):
        v = Q @ v
    return float(1.0 - pi @ v)


def window_threshold(
    alpha: float,
    b: float,
    n: int,
    cdf: Callable[[np.ndarray], np.ndarray],
    *,
    owner: str = "SPRTDetector",
    n_states: int = N_STATES,
) -> float:
    r"""The fault threshold ``a`` giving a false-alarm probability ``alpha`` per window.

    Parameters
    ----------
    alpha : float
        Target probability that a healthy window holds a fault decision, in (0, 1).
    b : float
        Lower threshold, ``ln(beta / (1 - alpha))`` (< 0).
    n : int
        New increments per window (>= 1).
    cdf : callable
        Cdf of one increment under H0 (:func:`llr_cdf`).
    owner : str, default="SPRTDetector"
        For messages.
    n_states : int, default=256
        Cells of ``(b, a)``.

    Returns
    -------
    float
        ``a`` with :math:`\alpha_w(a) = \alpha` (to 1e-6 in ``a``).

    Raises
    ------
    DetectionError
        If ``n < 1``.
    """
    if n < 1:
        raise DetectionError(f"{owner}: a window holds no new residual sample (n = {n})")

    def gap(a: float) -> float:
        return math.log(max(window_false_alarm(a, b, n, cdf, n_states=n_states), 1e-300)) - (
            math.log(alpha)
        )

    lo = 1e-6
    if gap(lo) <= 0:
        return lo
    hi = 1.0
    while gap(hi) > 0:
        hi *= 2.0
    return float(optimize.brentq(gap, lo, hi, xtol=1e-6))
