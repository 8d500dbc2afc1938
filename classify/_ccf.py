"""Cross-correlation features of residuals (or outputs) and inputs, by FFT.

The features of method A (Dutta et al.): for a window, stack the m residual channels
(``residual_ccf_features``) or the m measured outputs (``signal_ccf_features``, the
ablation) with the n input channels, and take the normalised cross-correlation function
of every ordered pair of the ``c = m + n`` channels at lags ``0..L``. That gives
``c**2 (L + 1)`` features: 1029 for m = 3, n = 4, L = 20 and 486 for m = 3, n = 6, L = 5.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import fft as sfft

from flightdata import ClassificationError

from ._validation import check_int, check_option, check_windows_3d

__all__ = [
    "ccf_batch",
    "ccf_direct",
    "ccf_feature_names",
    "residual_ccf_features",
    "signal_ccf_features",
]

_EXTRAS = ("moments", "moments_all", "none")
# Windows processed per FFT block (bounds the (W, F, c, c) cross-spectrum memory).
_BLOCK = 256


def ccf_batch(x: Any, max_lag: int, *, two_sided: bool = False) -> np.ndarray:
    r"""Normalised cross-correlation functions of all channel pairs, for a batch of windows.

    For each window of N samples with mean-removed channels :math:`\tilde x_i`,

    .. math::

        \hat\gamma_{ij}[k] = \frac{\frac1N \sum_{t=k}^{N-1} \tilde x_i[t]\,
        \tilde x_j[t-k]}{\hat\sigma_i \hat\sigma_j},\qquad
        \hat\sigma_i^2 = \frac1N \sum_{t=0}^{N-1} \tilde x_i[t]^2,

    so :math:`\hat\gamma_{ij}[k]` correlates channel i with channel j delayed by k
    samples, and :math:`\hat\gamma_{ij}[-k] = \hat\gamma_{ji}[k]`.

    Parameters
    ----------
    x : array_like of shape (W, N, c) or (N, c)
        W windows of N samples and c channels (a 2-D array is one window).
    max_lag : int
        Largest lag L in samples, ``0 <= L < N``.
    two_sided : bool, default=False
        Also return negative lags.

    Returns
    -------
    ndarray of shape (W, c, c, L + 1), or (W, c, c, 2 L + 1) when ``two_sided``
        ``out[w, i, j, k]`` is :math:`\hat\gamma_{ij}[k]`; with ``two_sided`` the last
        axis runs over lags ``-L..L``.

    Raises
    ------
    ClassificationError
        If the windows are not a 3-D numeric array (e.g. mixed lengths) or
        ``max_lag >= N``.

    Notes
    -----
    The estimator is the *biased* one (divided by N, not N - k), mean-removed and
    normalised by the biased standard deviations. The biased form is the one whose
    matrix of lags is positive semi-definite, has a lower mean-squared error than the
    unbiased form at large lags, and is the one the 95 % whiteness band
    :math:`\pm 1.96/\sqrt{N}` refers to; normalisation makes the features independent of
    channel units, as the paper's network inputs are. Choice: a channel that is constant
    over a window (zero variance) gets correlations of 0.

    The sums are computed by FFT, zero-padded to at least N + L points so that the
    circular correlation equals the linear one for lags up to L; cost O(W c^2 N log N).
    """
    xa = check_windows_3d(x, "x")
    W, N, c = xa.shape
    L = check_int(max_lag, "max_lag", owner="ccf_batch", minimum=0)
    if L >= N:
        raise ClassificationError(
            f"max_lag = {L} needs windows longer than {L} samples, got N = {N}; "
            "use longer windows or a smaller max_lag"
        )
    xc = xa - xa.mean(axis=1, keepdims=True)
    sd = np.sqrt(np.mean(xc * xc, axis=1))  # (W, c)
    scale = np.max(np.abs(xa), axis=1)  # (W, c)
    flat = sd <= 1e-12 * np.maximum(scale, 1e-300)
    inv = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, sd))
    # normalise first: then the FFT sums are already correlations times N; FFT axis last
    z = (xc * inv[:, None, :]).transpose(0, 2, 1)  # (W, c, N)
    nfft = sfft.next_fast_len(N + L, real=True)
    # gamma_ji[k] = gamma_ij[-k]: transform only the pairs i <= j, read both signs of lag
    I, J = np.triu_indices(c)
    lags = 2 * L + 1 if two_sided else L + 1
    out = np.empty((W, c, c, lags))
    for a in range(0, W, _BLOCK):
        b = min(W, a + _BLOCK)
        Z = sfft.rfft(z[a:b], n=nfft, axis=-1)  # (w, c, F)
        # cross-spectrum S_ij = Z_i conj(Z_j) -> r_ij[k] = sum_t z_i[t + k] z_j[t]
        r = sfft.irfft(Z[:, I] * np.conj(Z[:, J]), n=nfft, axis=-1) / N  # (w, pairs, nfft)
        # index nfft - k holds lag -k (no wrap for k <= L thanks to the padding)
        neg = r[..., nfft - 1 : nfft - L - 1 : -1] if L > 0 else r[..., :0]  # lags -1..-L
        if two_sided:
            out[a:b, I, J, L:] = r[..., : L + 1]
            out[a:b, I, J, :L] = neg[..., ::-1]
            out[a:b, J, I, L] = r[..., 0]
            out[a:b, J, I, L + 1 :] = neg
            out[a:b, J, I, :L] = r[..., L:0:-1]
        else:
            out[a:b, I, J] = r[..., : L + 1]
            out[a:b, J, I, 0] = r[..., 0]
            out[a:b, J, I, 1:] = neg
    return out


def ccf_direct(x: Any, max_lag: int) -> np.ndarray:
    """Reference implementation of :func:`ccf_batch` (one-sided) with ``numpy.correlate``.

    A Python loop over windows and channel pairs; used by the tests and the benchmark as
    the baseline the FFT path is compared with.

    Parameters
    ----------
    x : array_like of shape (W, N, c)
        Windows.
    max_lag : int
        Largest lag L in samples.

    Returns
    -------
    ndarray of shape (W, c, c, L + 1)
    """
    xa = check_windows_3d(x, "x")
    W, N, c = xa.shape
    L = int(max_lag)
    out = np.zeros((W, c, c, L + 1))
    for w in range(W):
        xc = xa[w] - xa[w].mean(axis=0)
        sd = np.sqrt(np.mean(xc**2, axis=0))
        for i in range(c):
            for j in range(c):
                if sd[i] == 0 or sd[j] == 0:
                    continue
                # np.correlate(a, v, "full")[N - 1 + k] = sum_t a[t + k] v[t]
                full = np.correlate(xc[:, i], xc[:, j], mode="full")
                out[w, i, j] = full[N - 1 : N + L] / (N * sd[i] * sd[j])
    return out


def _moments(x: np.ndarray) -> np.ndarray:
    """Per-channel window mean and log-variance, (W, 2 c)."""
    mean = x.mean(axis=1)
    var = x.var(axis=1)
    return np.concatenate([mean, np.log(var + 1e-12)], axis=1)


def _features(first: Any, u: Any, max_lag: int, extra: str, owner: str, what: str) -> np.ndarray:
    check_option(extra, "extra", _EXTRAS, owner=owner)
    a = check_windows_3d(first, what)
    if u is None:
        b = np.zeros(a.shape[:2] + (0,))
    else:
        b = check_windows_3d(u, "u")
        if b.shape[0] != a.shape[0]:
            raise ClassificationError(
                f"{what} has {a.shape[0]} windows but u has {b.shape[0]}; pass the same windows"
            )
        if b.shape[1] < a.shape[1]:
            raise ClassificationError(
                f"u windows have {b.shape[1]} samples, fewer than the {a.shape[1]} of {what}; "
                "pass the input windows the residuals were computed from"
            )
        # residuals lose the model's first p samples: align u to the end of each window
        b = b[:, b.shape[1] - a.shape[1] :]
    x = np.concatenate([a, b], axis=2)
    W = x.shape[0]
    feats = ccf_batch(x, max_lag).reshape(W, -1)
    if extra == "moments":
        feats = np.concatenate([feats, _moments(a)], axis=1)
    elif extra == "moments_all":
        feats = np.concatenate([feats, _moments(x)], axis=1)
    return feats


def residual_ccf_features(e: Any, u: Any, max_lag: int, *, extra: str = "none") -> np.ndarray:
    r"""Residual-input cross-correlation features (the TSNN input layer).

    Channels are the m residuals of the healthy model followed by the n inputs; the
    features are :math:`\hat\gamma_{ij}[k]` (see :func:`ccf_batch`) for every ordered
    pair (i, j) and lag k = 0..L, flattened in C order (i, then j, then k):
    :math:`(m+n)^2 (L+1)` values per window.

    Parameters
    ----------
    e : array_like of shape (W, N_e, m) or (N_e, m)
        Residual windows (e.g. ``VARX.residuals_batch``), unitless or in output units.
    u : array_like of shape (W, N_u, n) or None
        Input windows with ``N_u >= N_e``; when longer, the last ``N_e`` samples are used
        (a VARX of start-up p drops the first p samples of each window).
    max_lag : int
        Largest lag L in samples (20 for the quad at 200 Hz, 5 for the hexa at 10 Hz).
    extra : {"moments", "moments_all", "none"}, default="none"
        ``"none"``: the paper's features only. ``"moments"``: append the window mean and
        log-variance of each residual channel (2 m values), which the normalisation
        otherwise throws away. ``"moments_all"``: the same for the inputs too (2 (m+n)).

    Returns
    -------
    ndarray of shape (W, (m+n)^2 (L+1) [+ extras])

    Raises
    ------
    ClassificationError
        On windows of mixed lengths, non-finite values, mismatched window counts or
        ``max_lag`` not below the window length.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> residual_ccf_features(rng.normal(size=(5, 200, 3)), rng.normal(size=(5, 200, 4)), 20).shape
    (5, 1029)
    """
    return _features(e, u, max_lag, extra, "residual_ccf_features", "e")


def signal_ccf_features(y: Any, u: Any, max_lag: int, *, extra: str = "none") -> np.ndarray:
    """Output-input cross-correlation features (the ablation of the TSNN).

    The same features as :func:`residual_ccf_features`, computed from the measured
    outputs ``y`` instead of the healthy-model residuals.

    Parameters
    ----------
    y : array_like of shape (W, N, m) or (N, m)
        Output windows.
    u : array_like of shape (W, N_u, n) or None
        Input windows, ``N_u >= N`` (aligned to the end).
    max_lag : int
        Largest lag L in samples.
    extra : {"moments", "moments_all", "none"}, default="none"
        As in :func:`residual_ccf_features`, with the outputs in place of the residuals.

    Returns
    -------
    ndarray of shape (W, (m+n)^2 (L+1) [+ extras])

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> signal_ccf_features(rng.normal(size=(2, 100, 3)), rng.normal(size=(2, 100, 6)), 5).shape
    (2, 486)
    """
    return _features(y, u, max_lag, extra, "signal_ccf_features", "y")


def ccf_feature_names(
    first: Sequence[str], inputs: Sequence[str], max_lag: int, *, extra: str = "none"
) -> list[str]:
    """Names of the features, in the order the extractors return them.

    Parameters
    ----------
    first : sequence of str
        Residual (or output) channel names.
    inputs : sequence of str
        Input channel names.
    max_lag : int
        Largest lag L.
    extra : {"moments", "moments_all", "none"}, default="none"
        As in :func:`residual_ccf_features`.

    Returns
    -------
    list of str
        ``"ccf(a,b)[k]"`` names, then ``"mean(a)"``/``"logvar(a)"`` for the extras.
    """
    check_option(extra, "extra", _EXTRAS, owner="ccf_feature_names")
    ch = [*first, *inputs]
    names = [f"ccf({a},{b})[{k}]" for a in ch for b in ch for k in range(int(max_lag) + 1)]
    mom = list(first) if extra == "moments" else ch if extra == "moments_all" else []
    names += [f"mean({a})" for a in mom] + [f"logvar({a})" for a in mom]
    return names
