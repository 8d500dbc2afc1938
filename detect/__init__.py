"""detect: one Detector interface over statistical tests and learned classifiers,
online monitoring of a flight, and decision metrics.

It never draws.
"""

from flightdata import DetectionError, NotFittedError

from ._base import Decision, Detector
from ._chi2 import ChiSquareDetector
from ._cusum import CUSUMDetector
from ._delay import FLIGHT_SUMMARY_COLUMNS, flight_summary
from ._kalman import KalmanInnovationDetector
from ._monitor import monitor
from ._motor_balance import MotorBalanceDetector
from ._multiple_model import MultipleModelDetector
from ._persist import load_detector, save_detector
from ._plots import Timeline
from ._sprt import SPRTDetector
from ._tsnn import TSNNDetector
from ._tsnn_improved import TSNNImprovedDetector
from ._wavelet import BPDetector, WaveletLSTMDetector
from ._window_features import WindowFeaturesDetector
from ._window_stats import WindowStatsDetector

__all__ = [
    "Timeline",
    "BPDetector",
    "WaveletLSTMDetector",
    "ChiSquareDetector",
    "CUSUMDetector",
    "KalmanInnovationDetector",
    "monitor",
    "FLIGHT_SUMMARY_COLUMNS",
    "flight_summary",
    "load_detector",
    "save_detector",
    "MotorBalanceDetector",
    "MultipleModelDetector",
    "SPRTDetector",
    "TSNNDetector",
    "TSNNImprovedDetector",
    "WindowFeaturesDetector",
    "WindowStatsDetector",
    "Decision",
    "DetectionError",
    "Detector",
    "NotFittedError",
]
