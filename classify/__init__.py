"""classify: feature extractors and learned classifiers (scikit-learn compatible).

It never reads files.
"""

from flightdata._errors import ClassificationError, NotFittedError

__all__ = ["ClassificationError", "NotFittedError"]
