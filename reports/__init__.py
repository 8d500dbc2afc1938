"""reports: the assessment, its rendering, and the ``fdi`` command line.

Three subpackages, one job each:

- :mod:`reports.assessment`: configuration, splits, healthy-model stage, runner, results;
- :mod:`reports.render`: the document model, one function per report section, HTML, PDF;
- :mod:`reports.cli`: the ``fdi`` entry point, one module per command;

and :mod:`reports.figures`, the plots (the only module that draws). It never estimates
anything itself.

The public names (``assess``, ``Assessment``, ``AssessConfig``, ``load_config``,
``ConfigError``) are imported on first use, by :func:`__getattr__` below: ``fdi --help``
imports this package, and must not pay for scipy, pandas and torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from flightdata import ConfigError

    from .assessment import AssessConfig, Assessment, assess, load_config

__all__ = ["AssessConfig", "Assessment", "ConfigError", "assess", "load_config"]


def __getattr__(name: str) -> Any:
    """The public names, imported on first use (PEP 562)."""
    if name == "ConfigError":
        from flightdata import ConfigError

        return ConfigError
    if name in ("AssessConfig", "Assessment", "assess", "load_config"):
        from . import assessment

        return getattr(assessment, name)
    raise AttributeError(f"module 'reports' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*__all__, "assessment", "cli", "figures", "render"])
