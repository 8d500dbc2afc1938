"""The BP-network baseline of method B: one hidden layer trained by back-propagation.

Plain full-batch gradient descent with momentum on a feed-forward network with one
sigmoid (or tanh) hidden layer and a softmax output layer, in NumPy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from flightdata import (
    ClassificationError,
    ConvergenceWarning,
)
from flightdata._modelfile import Bool, Int, Labels, Real, Str, read_model, write_model
from flightdata._validation import check_is_fitted

from ._validation import check_int, check_option, check_positive, check_X, check_y

__all__ = ["BPNet"]

#: The schema id of a BPNet model file (its version: ``flightdata._modelfile.SCHEMAS``).
SCHEMA = "multirotor-fdi/bpnet"
_ACTIVATIONS = ("sigmoid", "tanh")
_WEIGHTS = ("W1_", "b1_", "W2_", "b2_", "mean_", "scale_")
_SPEC = {
    "params": {
        "hidden": Int(1),
        "activation": Str(_ACTIVATIONS),
        "lr": Real(positive=True),
        "momentum": Real(),
        "max_epochs": Int(1),
        "tol": Real(),
        "standardize": Bool(),
        "seed": Int(0),
    },
    "classes": Labels(),
    "n_features_in": Int(1),
    "n_epochs": Int(1),
}


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def _softmax(z: np.ndarray) -> np.ndarray:
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


class BPNet(ClassifierMixin, BaseEstimator):
    r"""Back-propagation network: one hidden layer, softmax output, GD with momentum.

    The baseline of the airframe-vibration paper, fed with the same wavelet-packet
    features as :class:`WaveletLSTM`:

    .. math::

        p(x) = \mathrm{softmax}(W_2^\top g(W_1^\top z + b_1) + b_2),
        \qquad z = (x - \mu) / s,

    with :math:`g` the sigmoid or tanh, trained on the mean cross-entropy
    :math:`J = -\frac{1}{N}\sum_i \log p_{y_i}(x_i)` by full-batch gradient descent with
    momentum: :math:`v \leftarrow \beta v - \eta \nabla J`, :math:`\theta \leftarrow \theta + v`.

    Parameters
    ----------
    hidden : int, default=10
        Hidden units.
    activation : {"sigmoid", "tanh"}, default="sigmoid"
        Hidden-layer activation.
    lr : float, default=0.5
        Learning rate :math:`\eta`.
    momentum : float, default=0.9
        Momentum :math:`\beta`, in [0, 1).
    max_epochs : int, default=2000
        Full-batch gradient steps at most.
    tol : float, default=1e-5
        Stop when the loss improves by less than ``tol`` over 10 epochs.
    standardize : bool, default=True
        Scale each feature to zero mean and unit variance on the training data.
    seed : int, default=0
        Seed of the weight initialisation.

    Attributes
    ----------
    classes_ : ndarray
        Class labels, sorted.
    n_features_in_ : int
        Number of features.
    W1_, b1_, W2_, b2_ : ndarray
        Weights and biases.
    mean_, scale_ : ndarray
        Feature standardisation.
    history_ : dict
        ``{"loss": [...], "accuracy": [...]}`` per epoch on the training data.
    n_epochs_ : int
        Epochs run.

    Notes
    -----
    The paper names a BP network but not its training details.
    Choice: a softmax output layer with cross-entropy (so ``predict_proba`` is a
    distribution), full-batch steps, initial weights and biases uniform in
    :math:`\pm 1/\sqrt{\text{fan-in}}`, and standardised inputs.

    Examples
    --------
    >>> import numpy as np
    >>> from classify import BPNet
    >>> rng = np.random.default_rng(0)
    >>> X = np.r_[rng.normal(0, 0.1, (20, 2)), rng.normal(1, 0.1, (20, 2))]
    >>> y = np.r_[np.zeros(20), np.ones(20)]
    >>> BPNet(hidden=3, max_epochs=300).fit(X, y).score(X, y)
    1.0
    """

    def __init__(
        self,
        *,
        hidden: int = 10,
        activation: str = "sigmoid",
        lr: float = 0.5,
        momentum: float = 0.9,
        max_epochs: int = 2000,
        tol: float = 1e-5,
        standardize: bool = True,
        seed: int = 0,
    ) -> None:
        self.hidden = hidden
        self.activation = activation
        self.lr = lr
        self.momentum = momentum
        self.max_epochs = max_epochs
        self.tol = tol
        self.standardize = standardize
        self.seed = seed

    # ------------------------------------------------------------------ helpers
    def _check_params(self) -> None:
        owner = type(self).__name__
        check_int(self.hidden, "hidden", owner=owner, minimum=1)
        check_option(self.activation, "activation", _ACTIVATIONS, owner=owner)
        check_positive(self.lr, "lr", owner=owner)
        if not (0.0 <= float(self.momentum) < 1.0):
            raise ClassificationError(
                f"parameter 'momentum' of {owner} must lie in [0, 1), got {self.momentum!r}"
            )
        check_int(self.max_epochs, "max_epochs", owner=owner, minimum=1)
        if not (float(self.tol) >= 0.0):
            raise ClassificationError(
                f"parameter 'tol' of {owner} must be a number >= 0, got {self.tol!r}"
            )

    def _g(self, z: np.ndarray) -> np.ndarray:
        return _sigmoid(z) if self.activation == "sigmoid" else np.tanh(z)

    def _forward(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        H = self._g(Z @ self.W1_ + self.b1_)
        return H, _softmax(H @ self.W2_ + self.b2_)

    def _loss_grads(
        self, Z: np.ndarray, T: np.ndarray
    ) -> tuple[float, float, tuple[np.ndarray, ...]]:
        """Cross-entropy, accuracy and its gradients (W1, b1, W2, b2) by back-propagation."""
        N = Z.shape[0]
        H, P = self._forward(Z)
        loss = -float(np.sum(T * np.log(P + 1e-300)) / N)
        acc = float(np.mean(P.argmax(axis=1) == T.argmax(axis=1)))
        # dJ/d(output logits) = (P - T) / N
        dO = (P - T) / N
        gW2 = H.T @ dO
        gb2 = dO.sum(axis=0)
        dH = dO @ self.W2_.T
        # g'(a) = g (1 - g) for the sigmoid, 1 - g^2 for tanh
        dA = dH * (H * (1.0 - H) if self.activation == "sigmoid" else 1.0 - H * H)
        gW1 = Z.T @ dA
        gb1 = dA.sum(axis=0)
        return loss, acc, (gW1, gb1, gW2, gb2)

    def _scale(self, X: np.ndarray) -> np.ndarray:
        return (X - self.mean_) / self.scale_

    # ------------------------------------------------------------------ API
    def fit(self, X: Any, y: Any) -> BPNet:
        """Train on features ``X`` (n_samples, n_features) and labels ``y``.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Features (e.g. :func:`wpd_features` output).
        y : array_like of shape (n_samples,)
            Class labels (at least two classes).

        Returns
        -------
        BPNet
            ``self``, fitted.
        """
        import warnings

        self._check_params()
        X = check_X(X, "BPNet")
        y = check_y(y, X.shape[0], "BPNet")
        self.classes_, yi = np.unique(y, return_inverse=True)
        N, p = X.shape
        K = self.classes_.size
        self.n_features_in_ = p
        if self.standardize:
            self.mean_ = X.mean(axis=0)
            sd = X.std(axis=0)
            self.scale_ = np.where(sd > 0, sd, 1.0)
        else:
            self.mean_, self.scale_ = np.zeros(p), np.ones(p)
        Z = self._scale(X)
        T = np.eye(K)[yi]
        rng = np.random.default_rng(self.seed)
        h = int(self.hidden)
        self.W1_ = rng.uniform(-1, 1, (p, h)) / np.sqrt(p)
        # random hidden biases break the odd symmetry of tanh on centred inputs
        self.b1_ = rng.uniform(-1, 1, h) / np.sqrt(p)
        self.W2_ = rng.uniform(-1, 1, (h, K)) / np.sqrt(h)
        self.b2_ = rng.uniform(-1, 1, K) / np.sqrt(h)
        params = [self.W1_, self.b1_, self.W2_, self.b2_]
        vel = [np.zeros_like(a) for a in params]
        lr, beta = float(self.lr), float(self.momentum)
        hist: dict[str, list[float]] = {"loss": [], "accuracy": []}
        converged = False
        for _epoch in range(int(self.max_epochs)):
            loss, acc, grads = self._loss_grads(Z, T)
            hist["loss"].append(loss)
            hist["accuracy"].append(acc)
            for a, v, g in zip(params, vel, grads):
                # v <- beta v - eta grad;  theta <- theta + v
                v *= beta
                v -= lr * g
                a += v
            if len(hist["loss"]) > 10 and hist["loss"][-11] - loss < float(self.tol):
                converged = True
                break
        self.n_epochs_ = len(hist["loss"])
        self.history_ = hist
        if not converged and float(self.tol) > 0 and self.n_epochs_ == int(self.max_epochs):
            warnings.warn(
                f"BPNet stopped after max_epochs={self.max_epochs} with the loss still "
                f"falling (last {hist['loss'][-1]:.4g}); raise max_epochs or lr",
                ConvergenceWarning,
                stacklevel=2,
            )
        return self

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities, shape (n_samples, n_classes), columns as ``classes_``.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Features.

        Returns
        -------
        ndarray of shape (n_samples, n_classes)
            Rows sum to 1.
        """
        check_is_fitted(self, "classes_")
        X = check_X(X, "BPNet", n_features=self.n_features_in_)
        return self._forward(self._scale(X))[1]

    def predict(self, X: Any) -> np.ndarray:
        """Most probable class of each sample.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Features.

        Returns
        -------
        ndarray of shape (n_samples,)
            Labels from ``classes_``.
        """
        P = self.predict_proba(X)
        return self.classes_[np.argmax(P, axis=1)]

    # ------------------------------------------------------------------ persistence
    def save(self, path: Any) -> Path:
        """Write the fitted network as a model file: ``path`` (JSON) and ``.npz``. No pickle.

        The format of :mod:`flightdata._modelfile` (schema ``"multirotor-fdi/bpnet"``):
        parameters and classes in the JSON, weights, standardisation and training history
        in the ``.npz``; written atomically, the JSON last.

        Parameters
        ----------
        path : str or Path
            Target file, conventionally ``*.json``.

        Returns
        -------
        Path
            The file written.
        """
        check_is_fitted(self, "classes_")
        body = {
            "params": self.get_params(),
            "classes": self.classes_.tolist(),
            "n_features_in": int(self.n_features_in_),
            "n_epochs": int(self.n_epochs_),
        }
        arrays = {k: getattr(self, k) for k in _WEIGHTS}
        arrays.update({f"history_{k}": np.asarray(v) for k, v in self.history_.items()})
        return write_model(path, SCHEMA, body, arrays=arrays)

    @classmethod
    def load(cls, path: Any) -> BPNet:
        """Read a network written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If a file is missing, of another schema or version, edited after saving, or
            its content does not fit together (parameters, a class list that is not sorted
            and distinct, weight shapes other than the features, hidden units and classes
            give, non-finite weights).
        """
        mf = read_model(path, SCHEMA, arrays=True)
        doc = mf.fields(_SPEC)
        est = cls(**doc["params"])
        try:
            est._check_params()
        except ClassificationError as exc:
            raise mf.error(str(exc)) from None
        p, h, K, E = doc["n_features_in"], int(est.hidden), len(doc["classes"]), doc["n_epochs"]
        a = mf.arrays(
            {
                "W1_": (p, h),
                "b1_": (h,),
                "W2_": (h, K),
                "b2_": (K,),
                "mean_": (p,),
                "scale_": (p,),
                "history_loss": (E,),
                "history_accuracy": (E,),
            },
            nonfinite=("history_loss", "history_accuracy"),
            why=f"n_features_in={p}, hidden={h}, {K} classes, n_epochs={E}",
        )
        if not (a["scale_"] > 0).all():
            raise mf.error("array 'scale_' has a value <= 0; feature scales must be positive")
        est.classes_ = np.asarray(doc["classes"])
        est.n_features_in_ = p
        est.n_epochs_ = E
        for k in _WEIGHTS:
            setattr(est, k, a[k])
        est.history_ = {k: a[f"history_{k}"].tolist() for k in ("loss", "accuracy")}
        return est
