"""classify: feature extractors and learned classifiers (scikit-learn compatible).

It never reads files.
"""

from flightdata._errors import ClassificationError, NotFittedError

from ._wpd import wpd_features

__all__ = ["ClassificationError", "NotFittedError", "wpd_features"]
