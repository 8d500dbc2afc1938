r"""Sums with restarts (Wald's SPRT, Page's CUSUM) over many windows of one flight at once.

Both tests run one recursion over a flight's residual samples, restarting from 0 each
time the sum leaves its continuation region:

.. math::

    \text{SPRT:}\quad S_t = S_{t-1} + s_t, \quad \text{stop when } S_t \ge a
    \text{ or } S_t \le b; \qquad
    \text{CUSUM:}\quad g_t = \max(0, g_{t-1} + s_t), \quad \text{stop when } g_t \ge h

The windows of a flight are chained (a window starts from the state the previous one
left), which makes the recursion look sequential. :func:`scan_windows` runs it in
lockstep across windows instead: one vectorised step per sample position for every
window at once, each window starting from a guessed entry state. A window's guess is
then replaced by the final state of the window before it and only the windows whose
entry changed are run again, until no entry changes. This is a fixed point: the first
wrong window becomes right at every pass, and a window whose run restarts (or, for the
CUSUM, hits 0) at the same sample from both entries forgets the wrong one. Measured on
2000 one-second windows of healthy variance LLRs, each pass leaves a third of the
windows still to fix for the SPRT and almost none for the CUSUM. When fewer than
:data:`LOCKSTEP_MIN` windows are left, or after :data:`MAX_PASSES` passes, a plain loop
finishes in flight order.

Every state is computed by the same floating-point operations, in the same order, as a
sample-by-sample loop, so the result does not depend on the path taken.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["scan_windows"]

#: Below this many windows (or windows left to fix) the plain loop is faster.
LOCKSTEP_MIN = 24

#: Lockstep passes before the plain loop takes over whatever is left.
MAX_PASSES = 8


def scan_windows(
    X: np.ndarray,
    entry: float = 0.0,
    fresh: np.ndarray | None = None,
    *,
    upper: float,
    lower: float = -math.inf,
    clamp: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the SPRT (``clamp=False``) or CUSUM (``clamp=True``) recursion over windows.

    Parameters
    ----------
    X : ndarray of shape (W, N)
        Increments of each window, in order. A sample a window must skip (already
        seen by an overlapping window) holds 0.0, which leaves every state unchanged.
    entry : float, default=0.0
        State before the first sample of window 0.
    fresh : ndarray of bool of shape (W,), optional
        Windows that start a new flight: their state starts at 0 (``entry`` for
        window 0 is then ignored).
    upper : float
        The sum stops (records a hit and restarts from 0) at ``>= upper``; may be inf.
    lower : float, default=-inf
        It also stops at ``<= lower`` (SPRT only; ignored when ``clamp``).
    clamp : bool, default=False
        ``True`` for Page's recursion ``g = max(0, g + s)``.

    Returns
    -------
    V : ndarray of shape (W, N)
        The state after each sample, before a restart (the value that stopped the sum
        at a hit).
    hits : ndarray of bool of shape (W, N)
        Where the sum stopped.
    final : ndarray of shape (W,)
        The state after each window's last sample.
    """
    X = np.asarray(X, dtype=np.float64)
    W, N = X.shape
    lower = -math.inf if clamp else float(lower)
    fresh = np.zeros(W, bool) if fresh is None else np.asarray(fresh, bool)
    VT = np.empty((N, W))
    HT = np.zeros((N, W), bool)
    final = np.zeros(W)
    used = np.full(W, np.nan)  # the entry each window was last run from
    XT = np.ascontiguousarray(X.T)
    if W >= LOCKSTEP_MIN:
        guess = np.zeros(W)
        guess[0] = 0.0 if fresh[0] else entry
        idx = np.arange(W)
        for _ in range(MAX_PASSES):
            if 2 * idx.size > W:  # rerunning all windows is cheaper than gathering most
                idx = np.arange(W)
            _lockstep(XT, idx, guess[idx], VT, HT, final, upper, lower, clamp)
            used[idx] = guess[idx]
            guess = _entries(final, entry, fresh)
            idx = np.flatnonzero(guess != used)
            if idx.size < LOCKSTEP_MIN:
                break
    _finish_in_order(XT, VT, HT, final, used, entry, fresh, upper, lower, clamp)
    return VT.T, HT.T, final


def _entries(final: np.ndarray, entry: float, fresh: np.ndarray) -> np.ndarray:
    """The entry state each window gets from the one before it."""
    out = np.empty_like(final)
    out[0] = entry
    out[1:] = final[:-1]
    out[fresh] = 0.0
    return out


def _lockstep(
    XT: np.ndarray,
    idx: np.ndarray,
    S: np.ndarray,
    VT: np.ndarray,
    HT: np.ndarray,
    final: np.ndarray,
    upper: float,
    lower: float,
    clamp: bool,
) -> None:
    """Windows ``idx`` from entry states ``S``, one vectorised step per sample."""
    S = np.array(S, dtype=np.float64)
    full = idx.size == XT.shape[1]
    Xs = XT if full else np.take(XT, idx, axis=1)
    V = VT if full else np.empty((XT.shape[0], idx.size))
    H = HT if full else np.empty((XT.shape[0], idx.size), bool)
    two_sided = lower > -math.inf
    hit_low = np.empty(idx.size, bool)
    for t in range(XT.shape[0]):
        # S_t = S_{t-1} + s_t  (CUSUM: g_t = max(0, g_{t-1} + s_t))
        np.add(S, Xs[t], out=S)
        if clamp:
            np.maximum(S, 0.0, out=S)
        V[t] = S
        h = H[t]
        np.greater_equal(S, upper, out=h)
        if two_sided:
            np.less_equal(S, lower, out=hit_low)
            h |= hit_low
        # restart from 0 after a stop
        np.copyto(S, 0.0, where=h)
    if not full:
        VT[:, idx] = V
        HT[:, idx] = H
    final[idx] = S


def _finish_in_order(
    XT: np.ndarray,
    VT: np.ndarray,
    HT: np.ndarray,
    final: np.ndarray,
    used: np.ndarray,
    entry: float,
    fresh: np.ndarray,
    upper: float,
    lower: float,
    clamp: bool,
) -> None:
    """Walk the windows in order and rerun, one sample at a time, every window whose
    entry state differs from the one it was run from."""
    state = float(entry)
    for i in range(XT.shape[1]):
        if fresh[i]:
            state = 0.0
        if state != used[i]:
            vals, hits, state = _plain_loop(XT[:, i].tolist(), state, upper, lower, clamp)
            VT[:, i] = vals
            HT[:, i] = False
            HT[hits, i] = True
            final[i] = state
        state = float(final[i])


def _plain_loop(
    x: list[float], S: float, upper: float, lower: float, clamp: bool
) -> tuple[list[float], list[int], float]:
    """The recursion sample by sample (Python floats: the same IEEE operations)."""
    vals = [0.0] * len(x)
    hits = []
    for t, v in enumerate(x):
        S += v
        if clamp and S < 0.0:
            S = 0.0
        vals[t] = S
        if S >= upper or S <= lower:
            hits.append(t)
            S = 0.0
    return vals, hits, S
