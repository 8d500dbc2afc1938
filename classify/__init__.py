"""classify: feature extractors and learned classifiers (scikit-learn compatible).

It never reads files.
"""

from flightdata import ClassificationError, NotFittedError

from ._bp import BPNet
from ._ccf import ccf_batch, ccf_feature_names, residual_ccf_features, signal_ccf_features
from ._evidence import trainbr
from ._lstm import WaveletLSTM
from ._tsnn_net import TSNN
from ._wpd import wpd_features

__all__ = [
    "ClassificationError",
    "NotFittedError",
    "wpd_features",
    "BPNet",
    "WaveletLSTM",
    "TSNN",
    "trainbr",
    "ccf_batch",
    "ccf_feature_names",
    "residual_ccf_features",
    "signal_ccf_features",
]
