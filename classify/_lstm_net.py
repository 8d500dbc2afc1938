"""The network of :class:`~classify.WaveletLSTM`: an LSTM and a linear softmax layer, in torch.

torch is imported on first use (:func:`torch_module`), so ``import classify`` stays fast;
the ``nn.Module`` class is therefore built on first use too (:func:`build_net`).
:func:`torch_context` runs torch seeded, deterministic and with a fixed thread count,
restoring the global state afterwards.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

__all__ = ["build_net", "torch_context", "torch_module"]


def torch_module() -> Any:
    """The torch module, imported on first use."""
    import torch

    return torch


_NET_CLASS: Any = None


def _net_class() -> Any:
    """The torch module class (built on first use so that torch loads lazily)."""
    global _NET_CLASS
    if _NET_CLASS is None:
        nn = torch_module().nn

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


def build_net(n_features: int, hidden: int, layers: int, dropout: float, n_classes: int):
    r"""An LSTM of ``layers`` layers of ``hidden`` units, then a linear layer to the logits.

    .. math::

        (h_\tau, c_\tau) = \mathrm{LSTM}(z_\tau, h_{\tau-1}, c_{\tau-1}), \qquad
        \mathrm{logits} = W h_t + b

    Its forward pass takes ``(x, lengths)``: a batch of shape (B, T, n_features) and the
    steps each sequence holds; shorter sequences are packed, so the LSTM never reads
    the padding after them. ``dropout`` acts between stacked layers only.
    """
    return _net_class()(n_features, hidden, layers, dropout, n_classes)


@contextlib.contextmanager
def torch_context(seed: int, n_threads: int) -> Iterator[Any]:
    """Seeded, deterministic, ``n_threads``-thread torch; global state restored after."""
    torch = torch_module()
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
