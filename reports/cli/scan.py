"""``fdi scan FOLDER_OR_GLOB --model DET.json --out results/``: a fleet's logs on Dask."""

from __future__ import annotations

import argparse

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run"]

HELP = "Assess every log of a fleet with a saved detector on Dask: health table + windows."
EXAMPLE = """\
fdi scan ../shared/data/ardupilot-sitl-motor --model det.json --out results/
fdi scan 'fleet/**/*.bin' --model det.json --out results/ --workers 2
fdi scan fleet/ --model det.json --out results/ --scheduler tcp://10.0.0.5:8786
python -c "import pandas as pd; print(pd.read_parquet('results/logs'))"   # the health table"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``scan`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument(
        "logs", metavar="FOLDER_OR_GLOB", help="folder (searched recursively) or glob of logs"
    )
    parser.add_argument("--model", required=True, metavar="DET.json", help="saved detector")
    parser.add_argument("--out", required=True, metavar="RESULTS", help="results folder")
    parser.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="a running Dask scheduler (default local)"
    )
    parser.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: one per core)"
    )
    parser.add_argument(
        "--min-run",
        type=int,
        default=3,
        metavar="K",
        help="consecutive fault windows that make a log a fault (3)",
    )
    parser.add_argument(
        "--retry-errors", action="store_true", help="assess again the logs that failed before"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress")


def run(args: argparse.Namespace) -> int:
    """Run ``fdi scan``; returns 0 when every log was assessed or recorded with its error."""
    from flightdata import ConfigError
    from reports.fleet import plain_progress, scan

    if args.min_run < 1 or (args.workers is not None and args.workers < 1):
        raise ConfigError("--min-run and --workers must be whole numbers >= 1")
    r = scan(
        args.logs,
        args.model,
        args.out,
        scheduler=args.scheduler,
        n_workers=args.workers,
        min_run=args.min_run,
        retry_errors=args.retry_errors,
        progress=None if args.quiet else plain_progress(),
    )
    logs = r.logs
    faults = logs[(logs.decision != "healthy") & logs.error.isna()] if len(logs) else logs
    print(
        f"scanned {r.found} logs in {r.seconds:.1f} s on {r.workers or 0} worker(s): "
        f"{len(logs) - r.errors} assessed, {r.errors} error(s), {r.skipped} skipped "
        f"(already in {r.out} for model {r.model}); {len(faults)} fault log(s)"
    )
    for _, row in faults.iterrows():
        print(
            f"  fault  {row.path}: {row.decision}, {int(row.alarms)} of {int(row.windows)} "
            f"windows, first at {row.first_alarm_s:.3f} s"
        )
    for _, row in logs[logs.error.notna()].iterrows() if len(logs) else []:
        print(f"  error  {row.path}: {row.error[:200]}")
    print(f"results: {r.out}/logs (health table), {r.out}/windows (per window)")
    return 0
