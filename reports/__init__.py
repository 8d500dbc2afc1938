"""reports: the assessment runner, tables, figures, HTML/PDF reports and the ``fdi`` CLI.

It never estimates anything itself.
"""

from flightdata._errors import ConfigError

__all__ = ["ConfigError"]
