"""flightdata: the Flight record, log readers, resampling, windows and the simulator.

The bottom layer of multirotor-fdi: it never fits models.
"""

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
from ._flight import HEALTHY, Flight, Windows
from ._readers import read_log
from ._tabular import write_csv, write_parquet

__all__ = [
    "HEALTHY",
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
