"""Sequences of consecutive windows for the LSTM of method B, cut within each flight.

:func:`make_sequences` stacks each window's feature vector with the ones before it in the
same flight (shorter at a flight's start, zero-padded); :func:`sequence_steps` says which
steps of a padded batch are real.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import ClassificationError

from ._validation import check_int

__all__ = ["make_sequences", "sequence_steps"]


def make_sequences(X: Any, seq_len: int, groups: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Stack each row with the (at most) ``seq_len - 1`` rows before it in the same group.

    Parameters
    ----------
    X : array_like of shape (N, p)
        Feature vectors of consecutive windows, in time order within each group.
    seq_len : int
        Sequence length ``T`` (1 gives ``X[:, None, :]``).
    groups : array_like of shape (N,), optional
        Group (flight) of each row; sequences never cross a group boundary. Default: all
        rows form one group.

    Returns
    -------
    sequences : ndarray of shape (N, T, p)
        Row ``i`` holds ``lengths[i]`` windows ending with ``X[i]``, oldest first; the
        steps after them are zeros (padding the LSTM does not read).
    lengths : ndarray of int, shape (N,)
        Windows in each sequence: ``T``, or fewer for the first ``T - 1`` rows of a group,
        which have only that much history.

    Raises
    ------
    ClassificationError
        If a group has fewer than ``seq_len`` rows (a sequence longer than the flight).
    """
    X = np.asarray(X, dtype=np.float64)
    T = check_int(seq_len, "seq_len", owner="make_sequences", minimum=1)
    N = X.shape[0]
    g = np.zeros(N, dtype=np.int64) if groups is None else np.asarray(groups)
    if g.shape != (N,):
        raise ClassificationError(
            f"groups has shape {g.shape}, expected ({N},): one group id per row of X"
        )
    uniq, inverse, counts = np.unique(g, return_inverse=True, return_counts=True)
    short = [(str(u), int(c)) for u, c in zip(uniq, counts) if c < T]
    if short:
        raise ClassificationError(
            f"seq_len={T} windows is longer than {len(short)} group(s) (group, windows): "
            f"{sorted(short)[:5]}; use a smaller seq_len or longer flights"
        )
    # position of each row inside its group (rows of a group keep their order)
    order = np.argsort(inverse, kind="stable")
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    pos = np.empty(N, dtype=np.int64)
    pos[order] = np.arange(N) - np.repeat(starts, counts)
    lengths = np.minimum(pos + 1, T)
    # step k of row i is the row k - lengths[i] + 1 places before it in its group
    back = lengths[:, None] - 1 - np.arange(T)[None, :]
    valid = back >= 0
    rank = np.empty(N, dtype=np.int64)
    rank[order] = np.arange(N)  # row index -> place in the group-sorted order
    src = order[np.where(valid, rank[:, None] - back, 0)]
    S = np.where(valid[:, :, None], X[src], 0.0)
    return S, lengths


def sequence_steps(lengths: np.ndarray, T: int) -> np.ndarray:
    """Boolean mask (N, T) of the steps each sequence holds (the rest is padding)."""
    return np.arange(T)[None, :] < lengths[:, None]
