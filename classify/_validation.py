"""Argument checks of the classify package.

The shared rules (:mod:`flightdata._validation`) bound to
:class:`~flightdata.ClassificationError`, plus the checks only classify needs: window
batches, and the feature matrix ``X`` and class labels ``y`` every classifier takes. Each
takes the argument's name (or owner) so that its message names the culprit, what was
expected, what arrived and what to do.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.utils import check_array, column_or_1d
from sklearn.utils.multiclass import check_classification_targets

from flightdata import ClassificationError
from flightdata import _validation as _v
from flightdata._validation import bind_error

__all__ = [
    "check_X",
    "check_y",
    "check_windows_3d",
    "check_int",
    "check_option",
    "check_positive",
]


def check_windows_3d(
    x: Any, name: str, *, n_channels: int | None = None, min_length: int = 1
) -> np.ndarray:
    """Return ``x`` as a float64 array of shape (W, L, c).

    A 2-D array (L, c) is taken as one window. Raises ``ClassificationError`` when the
    windows are ragged (mixed lengths), not 3-D, not finite, have another channel count
    than ``n_channels`` or are shorter than ``min_length`` samples.
    """
    if isinstance(x, list | tuple) and x and all(hasattr(w, "shape") for w in x):
        lengths = sorted({np.shape(w)[0] for w in x})
        if len(lengths) > 1:
            raise ClassificationError(
                f"{name} holds windows of mixed lengths {lengths} samples; cut every window "
                "with the same length (e.g. Flight.window_array(length_s))"
            )
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ClassificationError(
            f"{name} must be a numeric array of shape (W, L, c) with equal-length windows, "
            f"got {type(x).__name__}: {exc}"
        ) from None
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3:
        raise ClassificationError(
            f"{name} must have shape (W, L, c) (windows, samples, channels), got shape "
            f"{a.shape}; pass a 3-D array or one (L, c) window"
        )
    if n_channels is not None and a.shape[2] != n_channels:
        raise ClassificationError(
            f"{name} has {a.shape[2]} channels per window, expected {n_channels}; pass "
            "windows with the channels the model was fitted on"
        )
    if a.shape[1] < min_length:
        raise ClassificationError(
            f"{name} windows have {a.shape[1]} samples, need at least {min_length}; use "
            "longer windows or a smaller max_lag"
        )
    if not np.isfinite(a).all():
        w, t, c = np.argwhere(~np.isfinite(a))[0]
        raise ClassificationError(
            f"{name} has a non-finite value at window {w}, sample {t}, channel {c}; drop or "
            "interpolate such samples first"
        )
    return a


class _ClassificationTypeError(ClassificationError, TypeError):
    """A ClassificationError for inputs of the wrong type (also a TypeError)."""


def check_X(
    X: Any, owner: str, *, n_features: int | None = None, allow_nd: bool = False
) -> np.ndarray:
    """``X`` as a finite float64 array (2-D, or 3-D when ``allow_nd``), else raise.

    scikit-learn's ``check_array`` does the conversion (so sparse, complex, object and
    empty inputs get its messages), re-raised as :class:`ClassificationError`.
    """
    try:
        a = check_array(
            X, dtype=np.float64, ensure_all_finite=False, allow_nd=allow_nd, input_name="X"
        )
    except TypeError as exc:
        raise _ClassificationTypeError(f"X passed to {owner}: {exc}") from None
    except ValueError as exc:
        raise ClassificationError(f"X passed to {owner}: {exc}") from None
    if allow_nd and a.ndim > 3:
        raise ClassificationError(
            f"X passed to {owner} must be 2-D (n_samples, n_features) or 3-D (n_samples, "
            f"seq_len, n_features), got shape {a.shape}"
        )
    if n_features is not None and a.shape[-1] != n_features:
        raise ClassificationError(
            f"X has {a.shape[-1]} features, but {owner} is expecting {n_features} features "
            "as input; compute the features of new data exactly as for fit (same channels, "
            "lags, axes, wavelet and level)"
        )
    bad = ~np.isfinite(a)
    if bad.any():
        pos = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f"sample {pos[0]}, feature {pos[-1]}" if a.ndim == 2 else f"index {pos}"
        raise ClassificationError(
            f"X passed to {owner} has a non-finite value ({a[pos]}; NaN or inf) at {where}; "
            "drop or repair that window first"
        )
    return a


def check_y(y: Any, n_samples: int, owner: str) -> np.ndarray:
    """``y`` as 1-D class labels of ``n_samples`` samples with two classes at least."""
    if y is None:
        raise ClassificationError(
            f"{owner} requires y to be passed, but the target y is None; pass one class "
            "label per sample"
        )
    try:
        a = column_or_1d(y, warn=True)
        check_classification_targets(a)
    except ValueError as exc:
        raise ClassificationError(f"y passed to {owner}: {exc}") from None
    if a.shape[0] != n_samples:
        raise ClassificationError(
            f"y passed to {owner} has {a.shape[0]} labels for {n_samples} samples; pass one "
            "label per sample"
        )
    classes = np.unique(a)
    if classes.size < 2:
        raise ClassificationError(
            f"y passed to {owner} holds one class only ({classes.tolist()}, n_samples = "
            f"{n_samples}); a classifier needs at least two classes (e.g. healthy and faulty "
            "windows)"
        )
    return a


check_int = bind_error(_v.check_int, ClassificationError)
check_option = bind_error(_v.check_option, ClassificationError)
check_positive = bind_error(_v.check_positive, ClassificationError)
