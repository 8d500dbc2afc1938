"""reports.assessment: run an assessment and hold its results.

The configuration (:mod:`.config` reads a TOML file or dict and validates it before heavy
work into the frozen specs of :mod:`.specs`), the
train/test splits and training-class checks (:mod:`.splits`), the healthy-model stage
(:mod:`.healthy`, a frozen :class:`HealthyModel`), the runner (:mod:`.runner`,
:func:`assess`), the results (:mod:`.results`) and progress/timing (:mod:`.progress`).
"""

from .config import load_config
from .healthy import HealthyModel, identify
from .progress import Clock, TqdmProgress, one_torch_thread
from .results import Assessment, DatasetResult, DetectorRun
from .runner import assess
from .specs import AssessConfig, DatasetSpec, DetectorSpec, LogSpec, ModelSpec, WindowSpec
from .splits import check_training, make_folds, resolve_split

__all__ = [
    "AssessConfig",
    "Assessment",
    "Clock",
    "DatasetResult",
    "DatasetSpec",
    "DetectorRun",
    "DetectorSpec",
    "HealthyModel",
    "LogSpec",
    "ModelSpec",
    "TqdmProgress",
    "WindowSpec",
    "assess",
    "check_training",
    "identify",
    "load_config",
    "make_folds",
    "one_torch_thread",
    "resolve_split",
]
