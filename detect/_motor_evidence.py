r"""Evidence over a flight for the motor-balance test: the Hotelling T² of the mean trim
pattern of the flight so far, against the healthy reference.

A rotor fault persists, while the healthy trim wanders with manoeuvres, wind and drift
over seconds. With :math:`\bar x_k` the mean of the first ``k`` window features of a
flight (since :meth:`detect.MotorBalanceDetector.reset`), :math:`n_k` the number of
independent windows they hold and :math:`N` the effective number of healthy windows, the
two-sample Hotelling statistic (Hotelling 1931; Mason, Tracy & Young 1995 for estimated
parameters)

.. math::

    T^2_k = \frac{n_k N}{n_k + N} (\bar x_k - \mu)^\top S^{-1} (\bar x_k - \mu)

has the null distribution of the one-window statistic (``n_k = 1``), so the detector's
threshold and p-values apply unchanged; scaled by :math:`1 + 1/N`, it is returned on the
one-window statistic's scale, :math:`(\bar x_k - \mu)^\top S^{-1} (\bar x_k - \mu)\,
n_k (1 + 1/N) / (1 + n_k / N)`.

Choice: :math:`n_k = \min(k, ((k - 1) s + T) / T)` for windows of ``T`` seconds stepped
``s``: the seconds covered in window lengths (overlapping windows repeat samples). Drift
within a flight is not counted (the healthy reference counts it through
:func:`detect._motor_covariance.effective_sample_size`), so over a long flight the test
grows sensitive to any lasting offset from the healthy mean, a session's as well as a
rotor's: reference the aircraft to its own healthy flights (``reference="aircraft"``)
when sessions differ.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["EVIDENCE", "flight_t2", "independent_windows", "new_flight"]

#: What a decision weighs: the window alone, or the flight so far.
EVIDENCE = ("flight", "window")


def independent_windows(k: np.ndarray, window_s: float, step_s: float) -> np.ndarray:
    """:math:`n_k = \\min(k, ((k - 1) s + T) / T)` for ``k`` consecutive windows.

    Parameters
    ----------
    k : ndarray of int
        Windows in the run (>= 1).
    window_s, step_s : float
        Window length and step, s.

    Returns
    -------
    ndarray of float
    """
    k = np.asarray(k, dtype=np.float64)
    return np.minimum(k, ((k - 1.0) * step_s + window_s) / window_s)


def new_flight(t_start: np.ndarray, last_start: float | None) -> np.ndarray:
    """Windows that start a new flight: they begin before the window before them
    (``last_start``: the previous batch's last window; None after a reset).

    Parameters
    ----------
    t_start : ndarray of shape (W,)
        Window start times, s, in arrival order.
    last_start : float or None

    Returns
    -------
    ndarray of bool, shape (W,)
    """
    prev = np.empty_like(t_start)
    prev[1:] = t_start[:-1]
    prev[0] = np.inf if last_start is None else last_start
    return t_start < prev


def flight_t2(
    X: np.ndarray,
    mu: np.ndarray,
    white: Any,
    N: float,
    window_s: float,
    step_s: float,
    *,
    fresh: np.ndarray | None = None,
    state: tuple[int, np.ndarray] | None = None,
) -> tuple[np.ndarray, tuple[int, np.ndarray]]:
    """Flight-so-far T² of consecutive windows, on the one-window statistic's scale.

    Parameters
    ----------
    X : ndarray of shape (W, p)
        Window features in flight order.
    mu : ndarray of shape (p,)
        Healthy reference mean.
    white : Whitener
        Of the healthy covariance (:class:`detect._motor_covariance.Whitener`).
    N : float
        Effective number of healthy windows of the reference.
    window_s, step_s : float
        Window length and step, s (:func:`independent_windows`).
    fresh : ndarray of bool, shape (W,), optional
        Windows that start a new flight (the run restarts there).
    state : (int, ndarray), optional
        Windows counted and their feature sum before ``X`` (the same flight).

    Returns
    -------
    q : ndarray of shape (W,)
    state : (int, ndarray)
        After the last window.
    """
    W, p = X.shape
    k0, s0 = state if state is not None else (0, np.zeros(p))
    q = np.empty(W)
    if not W:
        return q, (k0, s0)
    # runs split at the fresh windows; the first continues the state
    starts = [0] + [int(i) for i in np.flatnonzero(fresh)] if fresh is not None else [0]
    bounds = sorted(set(starts)) + [W]
    for a, b in zip(bounds[:-1], bounds[1:]):
        if a > 0 or (fresh is not None and W and fresh[0]):
            k0, s0 = 0, np.zeros(p)
        k = k0 + np.arange(1, b - a + 1)
        sums = s0 + np.cumsum(X[a:b], axis=0)
        n = independent_windows(k, window_s, step_s)
        # T2 of the run mean, times n (1 + 1/N) / (1 + n/N)
        q[a:b] = white.quad(sums / k[:, None] - mu) * n * (1.0 + 1.0 / N) / (1.0 + n / N)
        k0, s0 = int(k[-1]), sums[-1]
    return q, (k0, s0)
