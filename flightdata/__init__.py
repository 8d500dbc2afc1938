"""flightdata: the Flight record, log readers, resampling, windows and the simulator.

The bottom layer of multirotor-fdi: it never fits models.
"""

from . import scenarios
from ._errors import (
    CalibrationWarning,
    ClassificationError,
    ConfigError,
    ConvergenceWarning,
    CRCMismatchWarning,
    DetectionError,
    FDIError,
    FDIWarning,
    FlightDataError,
    IdentificationError,
    ModelFileError,
    NotFittedError,
    SimulationError,
)
from ._faults import RotorFault
from ._flight import HEALTHY, Flight, Windows
from ._readers import read_log
from ._simulate import simulate, simulate_batch
from ._tabular import write_csv, write_parquet
from ._wind import Wind

__all__ = [
    "HEALTHY",
    "RotorFault",
    "Wind",
    "scenarios",
    "simulate",
    "simulate_batch",
    "CalibrationWarning",
    "ClassificationError",
    "ConfigError",
    "ConvergenceWarning",
    "CRCMismatchWarning",
    "DetectionError",
    "FDIError",
    "FDIWarning",
    "Flight",
    "FlightDataError",
    "IdentificationError",
    "ModelFileError",
    "NotFittedError",
    "SimulationError",
    "Windows",
    "read_log",
    "write_csv",
    "write_parquet",
]
