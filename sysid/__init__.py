"""sysid: VARX estimation, order selection, validation and persistence of the healthy model.

It never knows about faults.
"""

from flightdata import IdentificationError, ModelFileError, NotFittedError

from ._channels import check_flight
from ._order import OrderSelection, select_order
from ._persist import load_model, save_model
from ._validate import ValidationResult, validate
from ._varx import VARX, information_criteria, samples_per_parameter
from ._whiteness import (
    WhitenessTest,
    correlation_matrix_function,
    input_correlation_test,
    ljung_box,
    portmanteau,
)

__all__ = [
    "check_flight",
    "IdentificationError",
    "ModelFileError",
    "NotFittedError",
    "OrderSelection",
    "VARX",
    "ValidationResult",
    "WhitenessTest",
    "correlation_matrix_function",
    "information_criteria",
    "input_correlation_test",
    "ljung_box",
    "load_model",
    "portmanteau",
    "samples_per_parameter",
    "save_model",
    "select_order",
    "validate",
]
