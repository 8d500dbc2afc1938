"""detect: one Detector interface over statistical tests and learned classifiers,
online monitoring of a flight, and decision metrics.

It never draws.
"""

from flightdata._errors import DetectionError, NotFittedError

from ._base import Decision, Detector
from ._chi2 import ChiSquareDetector
from ._wavelet import BPDetector, WaveletLSTMDetector

__all__ = [
    "BPDetector",
    "WaveletLSTMDetector",
    "ChiSquareDetector",
    "Decision",
    "DetectionError",
    "Detector",
    "NotFittedError",
]
