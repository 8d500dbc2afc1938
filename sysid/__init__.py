"""sysid: VARX estimation, order selection, validation and persistence of the healthy model.

It never knows about faults.
"""

from flightdata._errors import IdentificationError, ModelFileError, NotFittedError

__all__ = ["IdentificationError", "ModelFileError", "NotFittedError"]
