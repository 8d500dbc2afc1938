"""Training of :class:`~classify.WaveletLSTM`: a validation split, then Adam with early stopping.

:func:`validation_split` holds out a stratified share of the training rows (whole flights
where it can); :func:`train_lstm` runs mini-batch Adam on the mean cross-entropy and keeps
the weights of the epoch with the lowest validation loss.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._lstm_net import build_net, torch_context

__all__ = ["TrainedLSTM", "train_lstm", "validation_split"]


def validation_split(yi: np.ndarray, groups: Any, fraction: float, rng) -> np.ndarray:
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


@dataclass(frozen=True)
class TrainedLSTM:
    """What :func:`train_lstm` returns.

    Attributes
    ----------
    net : torch.nn.Module
        The network with the kept weights, in eval mode.
    history : dict
        Per epoch: ``train_loss``, ``val_loss``, ``val_accuracy`` (NaN without validation
        rows).
    best_epoch : int
        Epoch (0-based) whose weights were kept: the lowest validation loss, else the last.
    """

    net: Any
    history: dict[str, list[float]]
    best_epoch: int


def train_lstm(
    Z: np.ndarray,
    yi: np.ndarray,
    lengths: np.ndarray,
    val: np.ndarray,
    *,
    n_classes: int,
    hidden_size: int,
    num_layers: int,
    dropout: float,
    lr: float,
    weight_decay: float,
    batch_size: int,
    max_epochs: int,
    patience: int,
    tol: float,
    seed: int,
    n_threads: int,
    verbose: bool,
) -> TrainedLSTM:
    """Train the network of :func:`~._lstm_net.build_net` on standardised sequences.

    Parameters
    ----------
    Z : ndarray of shape (N, T, p)
        Standardised sequences (padding 0).
    yi : ndarray of int, shape (N,)
        Class index of each sequence.
    lengths : ndarray of int, shape (N,)
        Steps each sequence holds.
    val : ndarray of bool, shape (N,)
        Validation rows (:func:`validation_split`); the others train.
    n_classes, hidden_size, num_layers, dropout, lr, weight_decay, batch_size, max_epochs,
    patience, tol, seed, n_threads, verbose
        As in :class:`~classify.WaveletLSTM`.

    Returns
    -------
    TrainedLSTM

    Notes
    -----
    Each epoch visits the training rows in an order drawn from a torch generator seeded
    with ``seed``; training stops after ``patience`` epochs without the validation loss
    falling more than ``tol`` below its best. Without validation rows every epoch runs and
    the last weights are kept.
    """
    from tqdm.auto import tqdm

    tr = ~val
    p = Z.shape[2]
    hist: dict[str, list[float]] = {"train_loss": [], "val_loss": [], "val_accuracy": []}
    with torch_context(int(seed), int(n_threads)) as torch:
        net = build_net(
            p,
            int(hidden_size),
            int(num_layers),
            float(dropout),
            n_classes,
        ).double()
        opt = torch.optim.Adam(net.parameters(), lr=float(lr), weight_decay=float(weight_decay))
        loss_fn = torch.nn.CrossEntropyLoss()
        Xtr = torch.from_numpy(Z[tr])
        ytr = torch.from_numpy(yi[tr].astype(np.int64))
        Ltr = torch.from_numpy(lengths[tr])
        Xva = torch.from_numpy(Z[val])
        yva = torch.from_numpy(yi[val].astype(np.int64))
        Lva = torch.from_numpy(lengths[val])
        gen = torch.Generator().manual_seed(int(seed))
        bs = int(batch_size)
        best = (np.inf, 0, copy.deepcopy(net.state_dict()))
        bar = tqdm(
            range(int(max_epochs)),
            disable=not verbose,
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
            if vl < best[0] - float(tol):
                best = (vl, epoch, copy.deepcopy(net.state_dict()))
            bar.set_postfix(train=f"{hist['train_loss'][-1]:.3f}", val=f"{vl:.3f}")
            if Xva.shape[0] and epoch - best[1] >= int(patience):
                break
        bar.close()
        if Xva.shape[0]:
            net.load_state_dict(best[2])
            best_epoch = int(best[1])
        else:
            best_epoch = len(hist["train_loss"]) - 1
        net.eval()
    return TrainedLSTM(net=net, history=hist, best_epoch=best_epoch)
