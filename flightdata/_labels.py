"""The two labels every package shares: a healthy flight, and a fault a detector cannot name.

Every other label names a fault class (``"rotor1"``, ``"broken5"``, ...).
"""

__all__ = ["FAULT", "HEALTHY"]

#: The label of a healthy flight. Every other label names a fault class.
HEALTHY = "healthy"

#: The label a detection-only (two-class) detector gives a window it does not call healthy.
FAULT = "fault"
