"""reports: the assessment runner, tables, figures, HTML/PDF reports and the ``fdi`` CLI.

It never estimates anything itself.
"""

from flightdata import ConfigError

from ._assess import Assessment, assess
from ._config import AssessConfig, load_config

__all__ = ["AssessConfig", "Assessment", "ConfigError", "assess", "load_config"]
