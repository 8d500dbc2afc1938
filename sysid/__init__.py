"""sysid: VARX estimation, order selection, validation and persistence of the healthy model.

It never knows about faults.
"""

from flightdata._errors import IdentificationError, ModelFileError, NotFittedError

from ._order import OrderSelection, select_order
from ._persist import load_model, save_model
from ._varx import VARX, information_criteria, samples_per_parameter

__all__ = [
    "IdentificationError",
    "ModelFileError",
    "NotFittedError",
    "OrderSelection",
    "VARX",
    "information_criteria",
    "load_model",
    "samples_per_parameter",
    "save_model",
    "select_order",
]
