"""Argument checks of the classify package.

The shared rules (:mod:`flightdata._validation`) bound to
:class:`~flightdata.ClassificationError`, plus the checks only classify needs (window
batches, feature matrices, class labels). Each takes the argument's name so that its
message names the culprit, what was expected, what arrived and what to do.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import ClassificationError
from flightdata import _validation as _v
from flightdata._validation import bind_error

__all__ = [
    "check_windows_3d",
    "check_features_2d",
    "check_labels",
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


def check_features_2d(x: Any, name: str, *, n_features: int | None = None) -> np.ndarray:
    """Return ``x`` as a finite float64 array of shape (N, p)."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ClassificationError(
            f"{name} must be a numeric array of shape (n_samples, n_features), got "
            f"{type(x).__name__}: {exc}"
        ) from None
    if a.ndim != 2:
        raise ClassificationError(
            f"{name} must be 2-D (n_samples, n_features), got shape {a.shape}; use "
            "x.reshape(-1, 1) for one feature or x.reshape(1, -1) for one sample"
        )
    if a.shape[0] < 1 or a.shape[1] < 1:
        raise ClassificationError(f"{name} is empty (shape {a.shape}); pass at least one sample")
    if n_features is not None and a.shape[1] != n_features:
        raise ClassificationError(
            f"{name} has {a.shape[1]} features, but the model was fitted with {n_features}; "
            "compute features with the same channels and max_lag"
        )
    if not np.isfinite(a).all():
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise ClassificationError(
            f"{name} has a non-finite value at sample {i}, feature {j}; remove it first"
        )
    return a


def check_labels(
    y: Any, name: str, *, n_samples: int | None = None, min_per_class: int = 1
) -> np.ndarray:
    """Return ``y`` as a 1-D array of labels, checking length and class counts.

    Raises ``ClassificationError`` when ``y`` is not 1-D, its length differs from
    ``n_samples``, it holds fewer than two classes, or a class has fewer than
    ``min_per_class`` samples.
    """
    a = np.asarray(y)
    if a.ndim == 2 and a.shape[1] == 1:
        a = a.ravel()
    if a.ndim != 1:
        raise ClassificationError(
            f"{name} must be 1-D (one label per sample), got shape {a.shape}"
        )
    if n_samples is not None and a.shape[0] != n_samples:
        raise ClassificationError(
            f"{name} has {a.shape[0]} labels for {n_samples} samples; pass one label per sample"
        )
    classes, counts = np.unique(a, return_counts=True)
    if classes.size < 2:
        raise ClassificationError(
            f"{name} holds a single class {classes.tolist()}; a classifier needs at least two "
            "classes (e.g. healthy and faulty windows)"
        )
    few = [(str(c), int(k)) for c, k in zip(classes, counts) if k < min_per_class]
    if few:
        raise ClassificationError(
            f"{name}: class(es) {sorted(few)} have fewer than {min_per_class} samples "
            "(class, count); add windows of these classes or drop them"
        )
    return a


check_int = bind_error(_v.check_int, ClassificationError)
check_option = bind_error(_v.check_option, ClassificationError)
check_positive = bind_error(_v.check_positive, ClassificationError)
