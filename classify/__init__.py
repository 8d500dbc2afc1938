"""classify: feature extractors and learned classifiers (scikit-learn compatible).

It never reads files.
"""

from flightdata._errors import ClassificationError, NotFittedError

from ._bp import BPNet
from ._lstm import WaveletLSTM
from ._wpd import wpd_features

__all__ = ["ClassificationError", "NotFittedError", "wpd_features", "BPNet", "WaveletLSTM"]
