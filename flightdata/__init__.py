"""flightdata: the Flight record (resampling, airborne trimming, windows), the errors of
the whole toolkit, log readers (:mod:`flightdata.logs`) and the simulator
(:mod:`flightdata.sim`).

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
    MotorNaNWarning,
    NotFittedError,
    PhysicalRangeWarning,
    SimulationError,
)
from ._events import EVENT_COLUMNS, EVENT_KINDS
from ._flight import FAULT, HEALTHY, Flight, Windows
from ._limits import check_limits
from ._normalise import NORMALISATION_SCHEMA
from ._onset import Onset, find_onset, label_from_filename, rotors_from_filename
from ._summary import Summary
from .logs import read_log, unique_names, write_csv, write_parquet
from .sim import RotorFault, Wind, scenarios, simulate, simulate_batch

__all__ = [
    "EVENT_COLUMNS",
    "EVENT_KINDS",
    "NORMALISATION_SCHEMA",
    "Onset",
    "find_onset",
    "label_from_filename",
    "rotors_from_filename",
    "FAULT",
    "HEALTHY",
    "RotorFault",
    "Wind",
    "scenarios",
    "Summary",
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
    "MotorNaNWarning",
    "Flight",
    "FlightDataError",
    "IdentificationError",
    "ModelFileError",
    "NotFittedError",
    "PhysicalRangeWarning",
    "SimulationError",
    "Windows",
    "check_limits",
    "read_log",
    "unique_names",
    "write_csv",
    "write_parquet",
]
