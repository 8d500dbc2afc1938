"""The LSTM classifier of method B: an LSTM over consecutive windows' feature vectors.

PyTorch on the CPU, seeded and deterministic, with early stopping on a validation split
drawn from the training data, scikit-learn's classifier API and pickle-free persistence
(the ``state_dict`` as float64 arrays in the model file's ``.npz``, plus JSON).
torch is imported on first use, so ``import classify`` stays fast.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from flightdata import ClassificationError
from flightdata._modelfile import Bool, Int, Labels, Real, read_model, write_model
from flightdata._validation import check_is_fitted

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


def _steps(lengths: np.ndarray, T: int) -> np.ndarray:
    """Boolean mask (N, T) of the steps each sequence holds (the rest is padding)."""
    return np.arange(T)[None, :] < lengths[:, None]


def _validation_split(yi: np.ndarray, groups: Any, fraction: float, rng) -> np.ndarray:
    """Boolean mask of validation rows: ``fraction`` of each class, whole flights if possible.

    With ``groups``, the rows of one (flight, class) pair go to validation together, so
    overlapping windows of one flight never sit on both sides; a class found in a single
    flight falls back to a random share of its rows.
    """
    N = yi.shape[0]
    val = np.zeros(N, dtype=bool)
    if fraction <= 0:
        return val
    g = None if groups is None else np.asarray(groups)
    for k in np.unique(yi):
        rows = np.flatnonzero(yi == k)
        n_val = int(round(fraction * rows.size))
        if n_val < 1 or rows.size - n_val < 1:
            continue
        units = [] if g is None else [rows[g[rows] == u] for u in np.unique(g[rows])]
        if len(units) >= 2:
            taken = 0
            for j in rng.permutation(len(units)):
                if taken >= n_val or rows.size - taken - units[j].size < 1:
                    continue
                val[units[j]] = True
                taken += units[j].size
        else:
            val[rng.choice(rows, n_val, replace=False)] = True
    return val


def _torch() -> Any:
    import torch

    return torch


_NET_CLASS: Any = None


def _net_class() -> Any:
    """The torch module class (built on first use so that torch loads lazily)."""
    global _NET_CLASS
    if _NET_CLASS is None:
        nn = _torch().nn

        class _Net(nn.Module):
            def __init__(
                self, n_features: int, hidden: int, layers: int, dropout: float, n_classes: int
            ) -> None:
                super().__init__()
                self.lstm = nn.LSTM(
                    n_features,
                    hidden,
                    num_layers=layers,
                    batch_first=True,
                    dropout=dropout if layers > 1 else 0.0,
                )
                self.out = nn.Linear(hidden, n_classes)

            def forward(self, x, lengths=None):
                if lengths is None or bool((lengths == x.shape[1]).all()):
                    h, _ = self.lstm(x)
                    return self.out(h[:, -1, :])
                # shorter sequences (a flight's first windows) end before the padding
                packed = nn.utils.rnn.pack_padded_sequence(
                    x, lengths, batch_first=True, enforce_sorted=False
                )
                _, (h_n, _) = self.lstm(packed)
                return self.out(h_n[-1])

        _Net.__module__ = __name__
        _Net.__qualname__ = "_Net"
        _NET_CLASS = _Net
    return _NET_CLASS


def __getattr__(name: str) -> Any:
    # lets pickle (e.g. joblib workers) find the lazily built module class
    if name == "_Net":
        return _net_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _build_net(n_features: int, hidden: int, layers: int, dropout: float, n_classes: int):
    return _net_class()(n_features, hidden, layers, dropout, n_classes)


@contextlib.contextmanager
def _torch_context(seed: int, n_threads: int) -> Iterator[Any]:
    """Seeded, deterministic, ``n_threads``-thread torch; global state restored after."""
    torch = _torch()
    threads = torch.get_num_threads()
    det = torch.are_deterministic_algorithms_enabled()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        torch.set_num_threads(n_threads)
        torch.use_deterministic_algorithms(True)
        try:
            yield torch
        finally:
            torch.use_deterministic_algorithms(det)
            torch.set_num_threads(threads)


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
        keep = _steps(lengths, S.shape[1])[:, :, None]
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
        from tqdm.auto import tqdm

        self._check_params()
        S, lengths = self._sequences(X, groups, None)
        y = check_y(y, S.shape[0], type(self).__name__)
        self.classes_, yi = np.unique(y, return_inverse=True)
        N, _, p = S.shape
        self.n_features_in_ = p
        rng = np.random.default_rng(self.seed)

        val = _validation_split(yi, groups, float(self.validation_fraction), rng)
        tr = ~val
        flat = S[tr][_steps(lengths[tr], S.shape[1])]
        if self.standardize:
            self.mean_ = flat.mean(axis=0)
            sd = flat.std(axis=0)
            self.scale_ = np.where(sd > 0, sd, 1.0)
        else:
            self.mean_, self.scale_ = np.zeros(p), np.ones(p)
        Z = self._scaled(S, lengths)

        hist: dict[str, list[float]] = {"train_loss": [], "val_loss": [], "val_accuracy": []}
        with _torch_context(int(self.seed), int(self.n_threads)) as torch:
            net = _build_net(
                p,
                int(self.hidden_size),
                int(self.num_layers),
                float(self.dropout),
                self.classes_.size,
            ).double()
            opt = torch.optim.Adam(
                net.parameters(), lr=float(self.lr), weight_decay=float(self.weight_decay)
            )
            loss_fn = torch.nn.CrossEntropyLoss()
            Xtr = torch.from_numpy(Z[tr])
            ytr = torch.from_numpy(yi[tr].astype(np.int64))
            Ltr = torch.from_numpy(lengths[tr])
            Xva = torch.from_numpy(Z[val])
            yva = torch.from_numpy(yi[val].astype(np.int64))
            Lva = torch.from_numpy(lengths[val])
            gen = torch.Generator().manual_seed(int(self.seed))
            bs = int(self.batch_size)
            best = (np.inf, 0, copy.deepcopy(net.state_dict()))
            bar = tqdm(
                range(int(self.max_epochs)),
                disable=not self.verbose,
                desc="WaveletLSTM",
                unit="epoch",
            )
            for epoch in bar:
                net.train()
                order = torch.randperm(Xtr.shape[0], generator=gen)
                total = 0.0
                for i0 in range(0, Xtr.shape[0], bs):
                    b = order[i0 : i0 + bs]
                    opt.zero_grad()
                    loss = loss_fn(net(Xtr[b], Ltr[b]), ytr[b])
                    loss.backward()
                    opt.step()
                    total += float(loss.detach()) * b.numel()
                hist["train_loss"].append(total / Xtr.shape[0])
                if Xva.shape[0]:
                    net.eval()
                    with torch.no_grad():
                        out = net(Xva, Lva)
                        vl = float(loss_fn(out, yva))
                        va = float((out.argmax(dim=1) == yva).double().mean())
                else:
                    vl, va = hist["train_loss"][-1], float("nan")
                hist["val_loss"].append(vl if Xva.shape[0] else float("nan"))
                hist["val_accuracy"].append(va)
                if vl < best[0] - float(self.tol):
                    best = (vl, epoch, copy.deepcopy(net.state_dict()))
                bar.set_postfix(train=f"{hist['train_loss'][-1]:.3f}", val=f"{vl:.3f}")
                if Xva.shape[0] and epoch - best[1] >= int(self.patience):
                    break
            bar.close()
            if Xva.shape[0]:
                net.load_state_dict(best[2])
                self.best_epoch_ = int(best[1])
            else:
                self.best_epoch_ = len(hist["train_loss"]) - 1
            net.eval()
        self.net_ = net
        self.history_ = hist
        self.n_epochs_ = len(hist["train_loss"])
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
        with _torch_context(int(self.seed), int(self.n_threads)) as torch:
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
        torch = _torch()
        mf = read_model(path, SCHEMA, arrays=True)
        doc = mf.fields(_SPEC)
        est = cls(**doc["params"])
        try:
            est._check_params()
        except ClassificationError as exc:
            raise mf.error(str(exc)) from None
        p, K = doc["n_features_in"], len(doc["classes"])
        net = _build_net(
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
