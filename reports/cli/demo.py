"""``fdi demo``: the main job, end to end on the built-in simulated scenarios.

It simulates the three protocols of the papers (the Parrot Mambo quad and the ArduPilot
hexacopter of the TSNN paper, the AR.Drone of the wavelet-LSTM paper), identifies each
healthy model, runs every detector on the same flights, and
writes one HTML + PDF + JSON report comparing them, the papers' numbers beside ours.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .assess import add_jobs

HELP = "run the whole assessment on the built-in simulated scenarios and write a report"
EXAMPLE = """fdi demo --quick
fdi demo --out demo-report --seed 1"""

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run", "demo_config"]

_STATISTICAL = ("chi2", "sprt", "cusum", "kalman", "multiple_model")


def demo_config(*, quick: bool = False, seed: int = 0) -> dict[str, Any]:
    """The configuration ``fdi demo`` runs.

    Parameters
    ----------
    quick : bool, default=False
        Fewer and shorter flights, fixed model orders and quicker training, so the whole
        run takes well under 90 s on a 2-core machine (the full run under 5 minutes).
    seed : int, default=0
        Seed of the simulations and of every learned detector.

    Returns
    -------
    dict
        An assessment configuration for :func:`reports.assess`.
    """
    # Choice: empirical thresholds (healthy calibration windows) for the residual tests,
    # since a VARX fitted to simulated nonlinear flight is not the true model
    stat = {name: {"threshold": "empirical"} for name in _STATISTICAL}
    # the SPRT's alpha then bounds each window's decision, like the other tests
    stat["sprt"]["alpha_scope"] = "window"
    if quick:
        mambo_opts: dict[str, Any] = {"quick": True}
        hexa_opts: dict[str, Any] = {"quick": True}
        ardrone_opts: dict[str, Any] = {"quick": True}
        mambo_model = {"na": 4, "nb": 4, "nk": 0}
        hexa_model = {"na": 3, "nb": 3, "nk": 0}
        # quick ardrone flights hold 7 one-second windows, fewer than the LSTM's default
        # sequence of 8: one window per decision, as before that default
        lstm: dict[str, Any] = {"axes_study": True, "seq_len": 1}
        # one healthy training flight per quick scenario: no cross-fitting; short training
        tsnn: dict[str, Any] = {"cross_fit": False, "n_restarts": 1, "max_iter": 15}
    else:
        mambo_opts, hexa_opts, ardrone_opts = {}, {}, {}
        mambo_model = {"na": [4, 8, 12], "nb": [4, 8, 12], "nk": 0}
        hexa_model = {"na": [1, 2, 3, 4], "nb": [1, 2, 3, 4], "nk": 0}
        # Choice: sequences of 8 one-second windows, the length that grouped
        # cross-validation on the training flights picks (studies/wavelet_axis_fusion.py, seed 0)
        lstm = {"axes_study": True, "seq_len": 8}
        # Choice: one network start and at most 20 Levenberg-Marquardt iterations, so the
        # full demo stays within 5 minutes on 2 cores (a 1029-input network is costly)
        tsnn = {"n_restarts": 1, "max_iter": 20}
    return {
        "title": "multirotor-fdi demo" + (" (quick)" if quick else ""),
        "seed": seed,
        "datasets": {
            "mambo": {
                "source": "scenario",
                "scenario": "mambo",
                "options": mambo_opts,
                "windows": {"length_s": 1.0, "step_s": 1.0},
                "model": mambo_model,
                "detectors": {
                    **stat,
                    "tsnn": {"hidden": 8, "max_lag": 20, **tsnn},
                    "tsnn_signal": {"hidden": 8, "max_lag": 20, **tsnn},
                },
            },
            "hexacopter": {
                "source": "scenario",
                "scenario": "hexacopter",
                "options": hexa_opts,
                "windows": {"length_s": 10.0, "step_s": 1.0},
                "model": hexa_model,
                "detectors": {
                    **stat,
                    "tsnn": {"hidden": 2, "max_lag": 5, **tsnn},
                    "tsnn_signal": {"hidden": 2, "max_lag": 5, **tsnn},
                },
            },
            "ardrone": {
                "source": "scenario",
                "scenario": "ardrone",
                "options": ardrone_opts,
                "windows": {"length_s": 1.0, "step_s": 1.0},
                "model": {"na": 2, "nb": 0, "nk": 0},
                "detectors": {"wavelet_lstm": lstm, "bp": {}},
            },
        },
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--quick``, ``--out``, ``--seed``, ``--jobs`` and ``--quiet``."""
    parser.add_argument(
        "--quick", action="store_true", help="smaller scenarios, fixed orders (< 90 s)"
    )
    parser.add_argument(
        "--out", default="demo-report", help="output folder (default: demo-report)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of every random step")
    add_jobs(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    """Run the demo; prints the report path. Returns 0."""
    from .assess import assess_and_write

    config = demo_config(quick=args.quick, seed=args.seed)
    return assess_and_write(config, Path(args.out), quiet=args.quiet, jobs=args.jobs)
