r"""Persistence of a fault over consecutive windows: a causal moving mean of class scores.

A rotor fault (a cut or chipped propeller, a weak motor) does not come and go within a
flight, while the evidence of one window does: a climb, a descent or the acceleration
into a straight leg hides the motor trim for a few seconds. Deciding on the mean class
probability of the last ``k`` windows keeps a fault that one manoeuvre hides and drops
a false alarm that lasts fewer than about ``k / 2`` windows, at the price of a delay
(:func:`added_delay_windows`). Used by :class:`detect.TSNNImprovedDetector`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import DetectionError

__all__ = ["added_delay_windows", "moving_mean_scores", "persistence_windows"]


def persistence_windows(value: Any, window_s: float, step_s: float, *, owner: str = "") -> int:
    r"""The number of windows ``k`` a decision averages over.

    Parameters
    ----------
    value : int or "auto"
        ``k >= 1`` (1: every window on its own), or ``"auto"``:
        :math:`k = \max(1, \mathrm{round}(T_w / T_s))`, the windows that start within
        one window length of the newest one.
    window_s, step_s : float
        Window length :math:`T_w` and step :math:`T_s`, in seconds.
    owner : str, optional
        Class name for messages.

    Returns
    -------
    int

    Notes
    -----
    Choice: ``"auto"`` is fixed from the window geometry, not tuned on any log. With
    10 s windows stepped 1 s it gives k = 10: the decision rests on the last 19 s of
    flight, so a manoeuvre shorter than one window length cannot hide a fault on its
    own, and the added delay is 5 windows (5 s). Windows that do not overlap
    (``step_s >= window_s``, e.g. CrazyPAD's 1 s windows) give k = 1: each window
    decides alone, as before.

    Raises
    ------
    DetectionError
        If ``value`` is neither ``"auto"`` nor a whole number >= 1.
    """
    where = f" of {owner}" if owner else ""
    if isinstance(value, str) and value == "auto":
        return max(1, int(round(float(window_s) / float(step_s))))
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise DetectionError(
            f"parameter 'persist_windows'{where} must be 'auto' or a whole number >= 1 "
            f"(1 decides every window alone), got {value!r}"
        )
    return int(value)


def moving_mean_scores(
    scores: np.ndarray, k: int, history: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    r"""Causal moving mean of per-window class scores over the last ``k`` windows.

    With :math:`p_j` the score vector of window :math:`j = 1, 2, \dots` since the start of
    the flight (``history`` first, then ``scores``), the smoothed score of window
    :math:`t` is

    .. math::

        \bar p_t = \frac{1}{n_t} \sum_{j = t - n_t + 1}^{t} p_j, \qquad n_t = \min(k, t),

    so the first windows of a flight average what there is (no wait for a full history).

    Parameters
    ----------
    scores : ndarray of shape (W, C)
        Scores of the new windows, in flight order (e.g. class probabilities).
    k : int
        Windows averaged, >= 1.
    history : ndarray of shape (h, C), optional
        Scores of the previous windows of the same flight (at most the last ``k - 1``
        are used); None at the start of a flight.

    Returns
    -------
    smoothed : ndarray of shape (W, C)
        :math:`\bar p_t` of the new windows.
    history : ndarray of shape (min(k - 1, h + W), C)
        The last ``k - 1`` scores, to pass with the next batch: deciding a flight in one
        batch or window by window gives the same numbers, bit for bit.
    """
    P = np.asarray(scores, dtype=np.float64)
    if P.ndim != 2:
        raise DetectionError(f"moving_mean_scores needs a (W, C) score array, got {P.shape}")
    k = int(k)
    if history is None or k == 1:
        H = np.empty((0, P.shape[1]))
    else:
        H = np.asarray(history, dtype=np.float64)[-(k - 1) :]
    full = np.concatenate([H, P])
    # each mean sums the same k rows in the same order however the flight is batched
    padded = np.concatenate([np.zeros((k - 1, P.shape[1])), full])
    sums = np.lib.stride_tricks.sliding_window_view(padded, k, axis=0).sum(axis=-1)
    t = np.arange(1, full.shape[0] + 1)
    S = sums / np.minimum(t, k)[:, None]
    keep = full[full.shape[0] - min(k - 1, full.shape[0]) :] if k > 1 else full[:0]
    return S[H.shape[0] :], keep


def added_delay_windows(k: int) -> int:
    r"""Windows a k-window mean adds before it follows a clear change of class.

    For scores that jump from one class (score 1) to the other at window :math:`t_0`,
    :math:`\bar p_t` of the new class is :math:`(t - t_0 + 1) / k` once the history is
    full, and the new class wins when that exceeds 1/2 (a tie keeps the first class of
    the detector, ``"healthy"``): after :math:`\lfloor k/2 \rfloor` more windows.
    Multiply by the step (s) for the delay in seconds.
    """
    return int(k) // 2
