"""The multirotor-fdi error and warning hierarchy.

Every error the toolkit raises on purpose derives from :class:`FDIError`, and
also from the builtin exception it stands for, so ``except ValueError`` keeps
working. The command line turns any :class:`FDIError` into one line on stderr
and exit code 2.

This module sits in the bottom layer (``flightdata``) so that every package
may import it; each package re-exports the classes it raises.
"""

from __future__ import annotations

from sklearn.exceptions import NotFittedError as _SklearnNotFittedError

__all__ = [
    "FDIError",
    "FlightDataError",
    "SimulationError",
    "IdentificationError",
    "DetectionError",
    "ClassificationError",
    "ConfigError",
    "ModelFileError",
    "NotFittedError",
    "FDIWarning",
    "CRCMismatchWarning",
    "PhysicalRangeWarning",
    "MotorNaNWarning",
    "ConvergenceWarning",
    "CalibrationWarning",
]


class FDIError(Exception):
    """Base class of every error raised on purpose by multirotor-fdi."""


class FlightDataError(FDIError, ValueError):
    """A flight log or a :class:`~flightdata.Flight` is malformed or unusable."""


class SimulationError(FDIError, ValueError):
    """The simulator or a scenario was given an invalid parameter."""


class IdentificationError(FDIError, ValueError):
    """A model cannot be identified from the data given (orders, rank, length)."""


class DetectionError(FDIError, ValueError):
    """A detector was given an invalid parameter or an incompatible window."""


class ClassificationError(FDIError, ValueError):
    """A feature extractor or learned classifier got invalid input."""


class ConfigError(FDIError, ValueError):
    """An assessment configuration is invalid (the message names the key)."""


class ModelFileError(FDIError, ValueError):
    """A saved model file is missing, tampered with or of another schema version."""


class NotFittedError(FDIError, _SklearnNotFittedError):
    """An estimator was used before ``fit`` was called.

    Also scikit-learn's ``NotFittedError`` (itself a ``ValueError`` and an
    ``AttributeError``), so scikit-learn's estimator checks recognise it; the one class
    every package raises (through :func:`flightdata._validation.check_is_fitted`).
    """


class FDIWarning(UserWarning):
    """Base class of multirotor-fdi warnings."""


class CRCMismatchWarning(FDIWarning):
    """A log's checksum does not match; the records that decoded are kept."""


class PhysicalRangeWarning(FDIWarning):
    """A channel holds values no sensor or actuator gives (see :mod:`flightdata._limits`).

    Attributes
    ----------
    channel : str
        The channel.
    index : int
        Its first sample beyond the limits.
    value : float
        That sample's value.
    limits : (float, float)
        The limits of the channel's unit.
    count : int
        Samples beyond the limits.
    """

    def __init__(
        self,
        message: str,
        *,
        channel: str = "",
        index: int = -1,
        value: float = float("nan"),
        limits: tuple[float, float] = (float("nan"), float("nan")),
        count: int = 0,
    ) -> None:
        super().__init__(message)
        self.channel, self.index, self.value = channel, index, value
        self.limits, self.count = limits, count


class MotorNaNWarning(FDIWarning):
    """A default motor input holds NaN samples, read as 0 (motor stopped).

    Attributes
    ----------
    channel : str
        The channel.
    count : int
        Its NaN samples (after the hold onto the output times).
    """

    def __init__(self, message: str, *, channel: str = "", count: int = 0) -> None:
        super().__init__(message)
        self.channel, self.count = channel, count


class ConvergenceWarning(FDIWarning):
    """An iterative fit stopped before meeting its convergence criterion."""


class CalibrationWarning(FDIWarning):
    """A theoretical threshold is used where its assumptions are doubtful."""
