"""``fdi assess CONFIG.toml --out DIR``: the assessment on the user's own logs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

HELP = "assess detectors on your own logs, as described by a TOML configuration"
EXAMPLE = """fdi assess docs/examples/assess_real.toml --out hover-report
fdi assess docs/examples/assess_quick.toml --out quick-report --quiet
fdi assess docs/examples/assess_real.toml --out hover-report --jobs 2   # two processes"""

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``CONFIG``, ``--out``, ``--jobs`` and ``--quiet``."""
    parser.add_argument("config", metavar="CONFIG.toml", help="assessment configuration")
    parser.add_argument(
        "--out", default="assess-report", help="output folder (default: assess-report)"
    )
    add_jobs(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def add_jobs(parser: argparse.ArgumentParser) -> None:
    """Add ``--jobs N`` (shared by ``fdi assess`` and ``fdi demo``)."""
    parser.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="worker processes for the folds and detectors, -1 for one per core "
        "(default: the configuration's n_jobs, else 1); each runs on one BLAS/torch "
        "thread (FDI_THREADS to change); the numbers do not depend on it",
    )


def run(args: argparse.Namespace) -> int:
    """Validate the configuration, run the assessment, write the report; returns 0."""
    from ..assessment import load_config

    config = load_config(Path(args.config))
    return assess_and_write(config, Path(args.out), quiet=args.quiet, jobs=args.jobs)


def assess_and_write(
    config: Any, out: Path, *, quiet: bool = False, jobs: int | None = None
) -> int:
    """Run :func:`reports.assess` with a progress bar, write HTML/PDF/JSON into ``out``
    and print the summary and the report paths (shared by ``fdi assess`` and ``fdi demo``).

    ``jobs`` overrides the configuration's ``n_jobs``. The report files appear together
    or not at all (:meth:`~reports.assessment.Assessment.write`).

    Returns
    -------
    int
        0 (errors are raised as :class:`~flightdata.FDIError`).
    """
    from ..assessment import TqdmProgress, assess

    progress = TqdmProgress(disable=quiet, extra=1)
    writing = "report: writing HTML, PDF and JSON"
    try:
        result = assess(config, progress=progress, n_jobs=jobs)
        progress(writing, 0, 1)
        paths = result.write(out)
        progress(writing, 1, 1)
    finally:
        progress.close()
    print(result.summary())
    print(f"report: {paths['html']}")
    print(f"pdf:    {paths['pdf']}")
    print(f"json:   {paths['json']}")
    return 0
