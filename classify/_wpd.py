"""Wavelet-packet vibration features (method B): one statistic per terminal node.

A window of gyro samples per axis is split by a level-``j`` wavelet packet decomposition
into ``2**j`` sub-bands of equal width; the feature of a sub-band is the standard
deviation (or the energy) of its coefficients. At level 3 that is 8 features per axis,
24 for the three gyro axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pywt

from flightdata import ClassificationError

from ._validation import check_int, check_option

__all__ = ["wpd_features", "wpd_min_length", "wpd_node_paths", "WPD_STATS"]

#: Statistics of a node's coefficients that :func:`wpd_features` can return.
WPD_STATS = ("energy", "rms", "std")


def _as_wavelet(wavelet: Any) -> pywt.Wavelet:
    if isinstance(wavelet, pywt.Wavelet):
        return wavelet
    try:
        return pywt.Wavelet(wavelet)
    except (TypeError, ValueError):
        raise ClassificationError(
            f"parameter 'wavelet' of wpd_features must name a discrete wavelet known to "
            f"PyWavelets (e.g. 'db4', 'sym5', 'coif2'; list them with "
            f"pywt.wavelist(kind='discrete')), got {wavelet!r}"
        ) from None


def wpd_min_length(wavelet: Any = "db4", level: int = 3) -> int:
    r"""Shortest window that supports a ``level``-deep decomposition with ``wavelet``.

    .. math:: L_{min} = (F - 1)\, 2^{j}

    with ``F`` the filter length (8 for ``db4``) and ``j`` the level: the length at which
    :func:`pywt.dwt_max_level` reaches ``j``, so every node still holds at least one
    filter length of signal. For ``db4`` at level 3 that is 56 samples.

    Parameters
    ----------
    wavelet : str or pywt.Wavelet, default="db4"
        Discrete wavelet.
    level : int, default=3
        Decomposition level ``j``.

    Returns
    -------
    int
        Minimum window length in samples.
    """
    w = _as_wavelet(wavelet)
    level = check_int(level, "level", owner="wpd_features", minimum=1)
    return (w.dec_len - 1) * 2**level


def wpd_node_paths(level: int = 3) -> list[str]:
    """Node paths (``"a"``/``"d"`` strings, as in :class:`pywt.WaveletPacket`) in frequency order.

    Parameters
    ----------
    level : int, default=3
        Decomposition level.

    Returns
    -------
    list of str
        ``2**level`` paths, lowest band first: ``['aaa', 'aad', 'add', 'ada', 'dda', 'ddd',
        'dad', 'daa']`` at level 3.
    """
    level = check_int(level, "level", owner="wpd_node_paths", minimum=1)
    paths = [""]
    for _ in range(level):
        nxt = []
        for k, p in enumerate(paths):
            # a high-pass branch mirrors the spectrum, so children of an odd band swap
            nxt.extend([p + "a", p + "d"] if k % 2 == 0 else [p + "d", p + "a"])
        paths = nxt
    return paths


def wpd_features(
    x: Any,
    wavelet: Any = "db4",
    level: int = 3,
    stat: str = "std",
    mode: str = "symmetric",
) -> np.ndarray:
    r"""Wavelet-packet node statistics of every window and axis, in frequency order.

    Each window of each axis is decomposed to ``level`` by the wavelet packet transform
    (PyWavelets' ``dwt`` applied to every node, as :class:`pywt.WaveletPacket` does). For
    terminal node :math:`k` with coefficients :math:`c_{k,1..n_k}` the feature is

    .. math::

        \sigma_k = \sqrt{\frac{1}{n_k - 1} \sum_{i=1}^{n_k} (c_{k,i} - \bar c_k)^2}
        \quad (\text{stat}="std"), \qquad
        E_k = \sum_{i=1}^{n_k} c_{k,i}^2 \quad (\text{stat}="energy"),

    or :math:`\sqrt{E_k / n_k}` (``stat="rms"``). Node ``k = 0`` is the lowest band
    ``[0, fs / 2^{j+1}]``, node ``k`` covers ``[k, k + 1] fs / 2^{j+1}``.

    The whole batch is decomposed at once, level by level (one ``pywt.dwt`` call per level
    over all windows, nodes and axes), so there is no Python loop over windows.

    Parameters
    ----------
    x : array_like of shape (W, L, a), (L, a) or (L,)
        ``W`` windows of ``L`` samples of ``a`` axes (e.g. gyro rates in rad/s; the
        features carry the unit of ``x``, squared for ``"energy"``). A 2-D input is one
        window, a 1-D input one window of one axis.
    wavelet : str or pywt.Wavelet, default="db4"
        Discrete mother wavelet.
    level : int, default=3
        Decomposition level ``j``; ``2**j`` features per axis.
    stat : {"energy", "rms", "std"}, default="std"
        Statistic of each terminal node's coefficients.
    mode : str, default="symmetric"
        Signal extension mode of :func:`pywt.dwt` (see ``pywt.Modes.modes``).

    Returns
    -------
    ndarray of shape (W, a * 2**level), (a * 2**level,) or (2**level,)
        Features, axis-major: all nodes of axis 0 (lowest band first), then axis 1, ...
        The leading dimensions follow the input's.

    Raises
    ------
    ClassificationError
        If the windows are shorter than :func:`wpd_min_length` (56 samples for ``db4`` at
        level 3; the message gives the minimum), hold a NaN or infinity (the message names
        window, sample and axis), the wavelet, mode or statistic is unknown, or ``level``
        is not a positive integer.

    See Also
    --------
    wpd_node_paths : the node paths in the order of the features.
    pywt.WaveletPacket : the per-window reference implementation.

    Notes
    -----
    The paper (airframe-vibration FDI of a quadcopter) fixes a level-3 decomposition of
    1 s windows per gyro axis and the standard deviation of each of the 8 terminal nodes.
    It leaves open:

    - Choice: the mother wavelet. We use Daubechies-4 (``"db4"``), the usual choice for
      vibration analysis and short enough (8 taps) for 200-sample windows.
    - Choice: the boundary extension. We use ``"symmetric"``, the default of PyWavelets
      and of MATLAB's ``dwtmode``.
    - Choice: the node order. We use frequency (Paley/Gray-code) order, so feature ``k``
      is the ``k``-th lowest band; natural order would interleave bands because each
      high-pass step mirrors the spectrum.
    - Choice: the normalisation of the standard deviation. We use ``N - 1`` (sample
      standard deviation, as MATLAB's ``std``).

    Examples
    --------
    >>> import numpy as np
    >>> from classify import wpd_features
    >>> x = np.random.default_rng(0).standard_normal((5, 200, 3))
    >>> wpd_features(x).shape
    (5, 24)
    """
    w = _as_wavelet(wavelet)
    level = check_int(level, "level", owner="wpd_features", minimum=1)
    stat = check_option(stat, "stat", WPD_STATS, owner="wpd_features")
    if mode not in pywt.Modes.modes:
        raise ClassificationError(
            f"parameter 'mode' of wpd_features must be one of {sorted(pywt.Modes.modes)}, "
            f"got {mode!r}"
        )
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ClassificationError(
            f"x must be a numeric array of shape (W, L, a) (windows, samples, axes), got "
            f"{type(x).__name__}: {exc}"
        ) from None
    ndim = a.ndim
    if ndim == 1:
        a = a[None, :, None]
    elif ndim == 2:
        a = a[None]
    elif ndim != 3:
        raise ClassificationError(
            f"x must have shape (W, L, a) (windows, samples, axes), (L, a) or (L,), got "
            f"shape {a.shape}"
        )
    W, L, n_axes = a.shape
    L_min = wpd_min_length(w, level)
    if L < L_min:
        raise ClassificationError(
            f"x windows have {L} samples, but a level-{level} wavelet packet decomposition "
            f"with {w.name!r} ({w.dec_len} taps) needs at least {L_min} samples "
            f"((taps - 1) * 2**level); use longer windows or a lower level"
        )
    if n_axes < 1 or W < 1:
        raise ClassificationError(f"x is empty (shape {a.shape}); pass at least one window")
    if not np.isfinite(a).all():
        i, t, c = np.argwhere(~np.isfinite(a))[0]
        raise ClassificationError(
            f"x has a non-finite value ({a[i, t, c]}) at window {i}, sample {t}, axis {c}; "
            "drop or interpolate such samples before computing wavelet features"
        )

    # nodes: (W, axes, n_nodes, samples), samples contiguous, frequency order at each level
    nodes = np.ascontiguousarray(a.transpose(0, 2, 1))[:, :, None, :]
    for _ in range(level):
        cA, cD = pywt.dwt(nodes, w, mode=mode, axis=-1)
        pair = np.stack([cA, cD], axis=3)  # (W, a, n, 2, L')
        # children of an odd band come out mirrored: (d, a) is the low-to-high order there
        pair[:, :, 1::2] = pair[:, :, 1::2, ::-1]
        nodes = pair.reshape(W, n_axes, -1, pair.shape[-1])

    c = nodes
    if stat == "std":
        feats = c.std(axis=3, ddof=1)
    elif stat == "energy":
        feats = np.sum(c * c, axis=3)
    else:
        feats = np.sqrt(np.mean(c * c, axis=3))
    # (W, a, n) -> (W, a * n): axis-major
    out = feats.reshape(W, -1)
    if ndim == 3:
        return out
    return out[0]
