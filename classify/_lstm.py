"""The LSTM classifier of method B: an LSTM over consecutive windows' feature vectors.

PyTorch on the CPU, seeded and deterministic, with early stopping on a validation split
drawn from the training data, scikit-learn's classifier API and pickle-free persistence
(the ``state_dict`` as float64 arrays in the model file's ``.npz``, plus JSON).
torch is imported on first use, so ``import classify`` stays fast.

This module holds the estimator (parameters, checks, predict, the model file); the
sequences of windows are cut in :mod:`classify._sequences`, the network is built in
:mod:`classify._lstm_net` and trained in :mod:`classify._lstm_train`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from flightdata import ClassificationError
from flightdata._modelfile import Bool, Int, Labels, Real, read_model, write_model
from flightdata._validation import check_is_fitted

from ._lstm_net import build_net, torch_context, torch_module
from ._lstm_train import train_lstm, validation_split
from ._sequences import make_sequences, sequence_steps
from ._validation import check_int, check_positive, check_X, check_y

__all__ = ["WaveletLSTM", "make_sequences"]

#: The schema id of a WaveletLSTM model file (its version: ``flightdata._modelfile.SCHEMAS``).
SCHEMA = "multirotor-fdi/wavelet-lstm"
#: The training history, one value per epoch each.
_HISTORY = ("train_loss", "val_loss", "val_accuracy")
_SPEC = {
    "params": {
        "seq_len": Int(1),
        "hidden_size": Int(1),
        "num_layers": Int(1),
        "dropout": Real(),
        "lr": Real(positive=True),
        "weight_decay": Real(),
        "batch_size": Int(1),
        "max_epochs": Int(1),
        "patience": Int(1),
        "tol": Real(),
        "validation_fraction": Real(),
        "standardize": Bool(),
        "seed": Int(0),
        "n_threads": Int(1),
        "verbose": Bool(),
    },
    "classes": Labels(),
    "n_features_in": Int(1),
    "best_epoch": Int(0),
}


class WaveletLSTM(ClassifierMixin, BaseEstimator):
    r"""LSTM classifier over sequences of consecutive windows' feature vectors.

    For a sequence :math:`z_{t-T+1}, \dots, z_t` of standardised feature vectors (e.g. 24
    wavelet-packet standard deviations per 1 s window) the LSTM runs

    .. math::

        (h_\tau, c_\tau) = \mathrm{LSTM}(z_\tau, h_{\tau-1}, c_{\tau-1}), \qquad
        p(\cdot \mid z) = \mathrm{softmax}(W h_t + b),

    and is trained on the mean cross-entropy with Adam, keeping the weights of the epoch
    with the lowest validation loss (early stopping).

    Parameters
    ----------
    seq_len : int, default=1
        Windows per sequence ``T``; 1 classifies each window on its own.
    hidden_size : int, default=32
        LSTM hidden units.
    num_layers : int, default=1
        Stacked LSTM layers.
    dropout : float, default=0.0
        Dropout between stacked layers (unused with one layer).
    lr : float, default=0.01
        Adam learning rate.
    weight_decay : float, default=0.0
        L2 penalty of Adam.
    batch_size : int, default=64
        Sequences per mini-batch.
    max_epochs : int, default=300
        Epochs at most.
    patience : int, default=30
        Stop after this many epochs without the validation loss falling by more than
        ``tol`` below its best.
    tol : float, default=1e-4
        Smallest fall of the validation loss (nats) that counts as an improvement.
    validation_fraction : float, default=0.2
        Share of the training rows (stratified by class; whole flights of ``groups`` where
        a class spans two flights or more) held out for early stopping. 0 disables early
        stopping (all ``max_epochs`` run on all rows).
    standardize : bool, default=True
        Scale each feature to zero mean, unit variance (statistics of the training rows).
    seed : int, default=0
        Seed of the weight initialisation, the validation split and the batch order.
    n_threads : int, default=1
        torch CPU threads during ``fit`` and ``predict`` (restored afterwards).
    verbose : bool, default=False
        Show a tqdm progress bar over the epochs.

    Attributes
    ----------
    classes_ : ndarray
        Class labels, sorted.
    n_features_in_ : int
        Features per window.
    mean_, scale_ : ndarray
        Feature standardisation.
    history_ : dict
        Per epoch: ``train_loss``, ``val_loss``, ``val_accuracy`` (NaN without a
        validation split).
    best_epoch_ : int
        Epoch (0-based) whose weights were kept.
    n_epochs_ : int
        Epochs run.
    net_ : torch.nn.Module
        The trained network.

    Notes
    -----
    The paper gives an LSTM followed by a softmax layer over the wavelet-packet
    features, not its size or training.
    Choice: one layer of 32 units, Adam at 0.01, mini-batches of 64, early stopping with
    patience 30 on a stratified 20 % validation split of the training rows (whole flights
    when ``groups`` is given and a class spans several flights), standardised inputs.
    Choice: sequences of consecutive windows of one flight (``groups``); each of the first
    ``T - 1`` windows of a flight is read with the shorter history it has (a packed
    sequence: the LSTM runs over the windows that exist, never over padding), so every
    window gets a decision.

    Examples
    --------
    >>> import numpy as np
    >>> from classify import WaveletLSTM
    >>> rng = np.random.default_rng(0)
    >>> X = np.r_[rng.normal(0, 0.1, (30, 4)), rng.normal(1, 0.1, (30, 4))]
    >>> y = np.r_[np.zeros(30), np.ones(30)]
    >>> WaveletLSTM(hidden_size=4, max_epochs=50).fit(X, y).score(X, y)
    1.0
    """

    def __init__(
        self,
        *,
        seq_len: int = 1,
        hidden_size: int = 32,
        num_layers: int = 1,
        dropout: float = 0.0,
        lr: float = 0.01,
        weight_decay: float = 0.0,
        batch_size: int = 64,
        max_epochs: int = 300,
        patience: int = 30,
        tol: float = 1e-4,
        validation_fraction: float = 0.2,
        standardize: bool = True,
        seed: int = 0,
        n_threads: int = 1,
        verbose: bool = False,
    ) -> None:
        self.seq_len = seq_len
        self.hidden_size = hidden_size
        self.num_layers = num_layers
        self.dropout = dropout
        self.lr = lr
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.tol = tol
        self.validation_fraction = validation_fraction
        self.standardize = standardize
        self.seed = seed
        self.n_threads = n_threads
        self.verbose = verbose

    # ------------------------------------------------------------------ checks
    def _check_params(self) -> None:
        owner = type(self).__name__
        for name, minimum in (
            ("seq_len", 1),
            ("hidden_size", 1),
            ("num_layers", 1),
            ("batch_size", 1),
            ("max_epochs", 1),
            ("patience", 1),
            ("n_threads", 1),
            ("seed", 0),
        ):
            check_int(getattr(self, name), name, owner=owner, minimum=minimum)
        check_positive(self.lr, "lr", owner=owner)
        for name, hi in (("dropout", 1.0), ("validation_fraction", 0.9)):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not (0.0 <= float(v) < hi):
                raise ClassificationError(
                    f"parameter {name!r} of {owner} must be a number in [0, {hi}), got {v!r}"
                )
        if not isinstance(self.tol, int | float) or not (self.tol >= 0):
            raise ClassificationError(
                f"parameter 'tol' of {owner} must be a number >= 0, got {self.tol!r}"
            )
        if not isinstance(self.weight_decay, int | float) or self.weight_decay < 0:
            raise ClassificationError(
                f"parameter 'weight_decay' of {owner} must be a number >= 0, "
                f"got {self.weight_decay!r}"
            )

    def _sequences(
        self, X: Any, groups: Any, n_features: int | None, lengths: Any = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Validate ``X``; float64 sequences of shape (N, T, p) and their lengths."""
        a = check_X(X, type(self).__name__, n_features=n_features, allow_nd=True)
        if a.ndim == 3:
            if groups is not None:
                raise ClassificationError(
                    "groups only applies to 2-D X (rows of consecutive windows); X is already "
                    f"a batch of sequences of shape {a.shape}"
                )
            if lengths is None:
                return a, np.full(a.shape[0], a.shape[1], dtype=np.int64)
            n = np.asarray(lengths)
            if (
                n.shape != (a.shape[0],)
                or n.dtype.kind not in "iu"
                or (n.size and (n.min() < 1 or n.max() > a.shape[1]))
            ):
                raise ClassificationError(
                    f"lengths must be {a.shape[0]} integers in [1, {a.shape[1]}] (windows in "
                    f"each sequence of X), got {lengths!r:.80}"
                )
            return a, n.astype(np.int64)
        if lengths is not None:
            raise ClassificationError(
                "lengths only applies to 3-D X (ready sequences); a 2-D X is cut into "
                "sequences by groups"
            )
        return make_sequences(a, int(self.seq_len), groups)

    def _scaled(self, S: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """Standardised sequences; the padding after each sequence's length stays 0."""
        keep = sequence_steps(lengths, S.shape[1])[:, :, None]
        return np.where(keep, (S - self.mean_) / self.scale_, 0.0)

    # ------------------------------------------------------------------ fit
    def fit(self, X: Any, y: Any, groups: Any = None) -> WaveletLSTM:
        """Train on feature rows (or ready sequences) and their labels.

        Parameters
        ----------
        X : array_like of shape (N, p) or (N, T, p)
            Feature vectors of consecutive windows in time order (2-D; sequences of
            ``seq_len`` are formed within each group) or ready sequences (3-D).
        y : array_like of shape (N,)
            Label of each row (of the last window of each sequence).
        groups : array_like of shape (N,), optional
            Flight of each row of a 2-D ``X``; sequences never cross flights.

        Returns
        -------
        WaveletLSTM
            ``self``, fitted.

        Raises
        ------
        ClassificationError
            On a bad parameter, non-finite features, fewer than two classes, or a flight
            with fewer windows than ``seq_len``.
        """
        self._check_params()
        S, lengths = self._sequences(X, groups, None)
        y = check_y(y, S.shape[0], type(self).__name__)
        self.classes_, yi = np.unique(y, return_inverse=True)
        N, _, p = S.shape
        self.n_features_in_ = p
        rng = np.random.default_rng(self.seed)

        val = validation_split(yi, groups, float(self.validation_fraction), rng)
        tr = ~val
        flat = S[tr][sequence_steps(lengths[tr], S.shape[1])]
        if self.standardize:
            self.mean_ = flat.mean(axis=0)
            sd = flat.std(axis=0)
            self.scale_ = np.where(sd > 0, sd, 1.0)
        else:
            self.mean_, self.scale_ = np.zeros(p), np.ones(p)
        Z = self._scaled(S, lengths)

        run = train_lstm(
            Z,
            yi,
            lengths,
            val,
            n_classes=self.classes_.size,
            hidden_size=self.hidden_size,
            num_layers=self.num_layers,
            dropout=self.dropout,
            lr=self.lr,
            weight_decay=self.weight_decay,
            batch_size=self.batch_size,
            max_epochs=self.max_epochs,
            patience=self.patience,
            tol=self.tol,
            seed=self.seed,
            n_threads=self.n_threads,
            verbose=self.verbose,
        )
        self.best_epoch_ = run.best_epoch
        self.net_ = run.net
        self.history_ = run.history
        self.n_epochs_ = len(run.history["train_loss"])
        return self

    # ------------------------------------------------------------------ predict
    def predict_proba(self, X: Any, groups: Any = None, lengths: Any = None) -> np.ndarray:
        """Class probabilities of each row (or sequence), columns as ``classes_``.

        Parameters
        ----------
        X : array_like of shape (N, p) or (N, T, p)
            As in :meth:`fit`.
        groups : array_like of shape (N,), optional
            Flight of each row of a 2-D ``X``.
        lengths : array_like of int, shape (N,), optional
            For a 3-D ``X``: windows in each sequence, oldest first; the steps after them
            are padding and are not read. Default: all ``T`` steps.

        Returns
        -------
        ndarray of shape (N, n_classes)
            Rows sum to 1.
        """
        check_is_fitted(self, "net_")
        S, lengths = self._sequences(X, groups, self.n_features_in_, lengths)
        Z = self._scaled(S, lengths)
        with torch_context(int(self.seed), int(self.n_threads)) as torch:
            with torch.no_grad():
                logits = self.net_(torch.from_numpy(Z), torch.from_numpy(lengths))
                P = torch.softmax(logits, dim=1).numpy()
        return P

    def predict(self, X: Any, groups: Any = None) -> np.ndarray:
        """Most probable class of each row (or sequence).

        Parameters
        ----------
        X : array_like of shape (N, p) or (N, T, p)
            As in :meth:`fit`.
        groups : array_like of shape (N,), optional
            Flight of each row of a 2-D ``X``.

        Returns
        -------
        ndarray of shape (N,)
            Labels from ``classes_``.
        """
        P = self.predict_proba(X, groups)
        return self.classes_[np.argmax(P, axis=1)]

    # ------------------------------------------------------------------ persistence
    def save(self, path: Any) -> Path:
        """Write the model as a model file: ``path`` (JSON) and ``.npz``. No pickle.

        The format of :mod:`flightdata._modelfile` (schema
        ``"multirotor-fdi/wavelet-lstm"``): parameters and classes in the JSON; the
        network's ``state_dict`` (as float64 arrays ``net.<name>``), the standardisation
        and the training history in the ``.npz``, read back with
        ``np.load(allow_pickle=False)``; written atomically, the JSON last.

        Parameters
        ----------
        path : str or Path
            JSON file to write, conventionally ``*.json``.

        Returns
        -------
        Path
            The JSON file written.
        """
        check_is_fitted(self, "net_")
        body = {
            "params": self.get_params(),
            "classes": self.classes_.tolist(),
            "n_features_in": int(self.n_features_in_),
            "best_epoch": int(self.best_epoch_),
        }
        arrays = {f"net.{k}": v.detach().numpy() for k, v in self.net_.state_dict().items()}
        arrays.update(mean=self.mean_, scale=self.scale_)
        arrays.update({f"history.{k}": np.asarray(self.history_[k]) for k in _HISTORY})
        return write_model(path, SCHEMA, body, arrays=arrays)

    @classmethod
    def load(cls, path: Any) -> WaveletLSTM:
        """Read a model written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If a file is missing, of another schema or version, edited after saving, or
            its content does not fit together (parameters, a class list that is not sorted
            and distinct, weights other than the network the parameters describe,
            non-finite weights or standardisation).
        """
        torch = torch_module()
        mf = read_model(path, SCHEMA, arrays=True)
        doc = mf.fields(_SPEC)
        est = cls(**doc["params"])
        try:
            est._check_params()
        except ClassificationError as exc:
            raise mf.error(str(exc)) from None
        p, K = doc["n_features_in"], len(doc["classes"])
        net = build_net(
            p, int(est.hidden_size), int(est.num_layers), float(est.dropout), K
        ).double()
        shapes: dict[str, tuple[int | None, ...]] = {
            f"net.{k}": tuple(v.shape) for k, v in net.state_dict().items()
        }
        shapes.update(mean=(p,), scale=(p,))
        shapes.update({f"history.{k}": (None,) for k in _HISTORY})
        a = mf.arrays(
            shapes,
            nonfinite=tuple(f"history.{k}" for k in _HISTORY),
            why=f"n_features_in={p}, hidden_size={est.hidden_size}, "
            f"num_layers={est.num_layers}, {K} classes",
        )
        if not (a["scale"] > 0).all():
            raise mf.error("array 'scale' has a value <= 0; feature scales must be positive")
        n_epochs = a["history.train_loss"].shape[0]
        if any(a[f"history.{k}"].shape[0] != n_epochs for k in _HISTORY):
            raise mf.error("the history arrays differ in length; one value per epoch each")
        if not 0 <= doc["best_epoch"] < max(n_epochs, 1):
            raise mf.error(f"field 'best_epoch' {doc['best_epoch']} is not an epoch of the run")
        net.load_state_dict({k[4:]: torch.from_numpy(v) for k, v in a.items() if k[:4] == "net."})
        net.eval()
        est.classes_, est.n_features_in_ = np.asarray(doc["classes"]), p
        est.mean_, est.scale_ = a["mean"], a["scale"]
        est.best_epoch_ = doc["best_epoch"]
        est.history_ = {k: a[f"history.{k}"].tolist() for k in _HISTORY}
        est.n_epochs_ = n_epochs
        est.net_ = net
        return est
