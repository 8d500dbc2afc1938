"""``fdi validate MODEL.json LOG...``: residual whiteness and input-correlation checks."""

from __future__ import annotations

import argparse
from pathlib import Path

from .identify import load_flights, save_figure, scenario_flights
from .info import add_time_range, time_range

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run"]

HELP = (
    "Validate a saved VARX model on flights not used for estimation "
    "(exit 0: all pass, 1: a flight fails)."
)
EXAMPLE = """\
fdi validate healthy.json ../shared/data/ardupilot-quad-props/hover/good_2.bin
fdi validate mambo.json --scenario mambo --quick
fdi validate healthy.json flight.bin --strict --max-lag 20 --plot corr.png"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``validate`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("model", metavar="MODEL", help="model file written by fdi identify")
    parser.add_argument("logs", nargs="*", metavar="LOG", help="validation flight log(s)")
    parser.add_argument("--scenario", help="validate on a simulated scenario's test flights")
    parser.add_argument("--seed", type=int, default=1, help="scenario seed (default 1)")
    parser.add_argument("--quick", action="store_true", help="the scenario's small version")
    parser.add_argument("--max-lag", type=int, default=20, help="lags L (default 20)")
    parser.add_argument("--alpha", type=float, default=0.05, help="significance (default 0.05)")
    parser.add_argument(
        "--require",
        default="variance",
        help="comma-separated checks deciding the verdict among band, input_band, "
        "input_test, ljung_box, portmanteau, variance (default variance)",
    )
    parser.add_argument(
        "--strict", action="store_true", help="the paper's criterion: --require band,input_band"
    )
    parser.add_argument(
        "--max-variance-ratio",
        type=float,
        default=3.0,
        help="limit of the variance check (default 3)",
    )
    parser.add_argument("--pool", action="store_true", help="one verdict over all flights")
    parser.add_argument("--whole", action="store_true", help="no airborne trimming")
    add_time_range(parser)
    parser.add_argument(
        "--normalise",
        action="store_true",
        help="inputs on 0..1 from their actuator ranges (for a model fitted with --normalise)",
    )
    parser.add_argument("--plot", help="correlation figure (default MODEL_correlation.png)")


def run(args: argparse.Namespace) -> int:
    """Run ``fdi validate``; returns 0 when every verdict passes, 1 otherwise."""
    import math

    from flightdata import ConfigError
    from sysid import VARX, validate

    from ..figures import plot_correlation_matrix

    if bool(args.logs) == bool(args.scenario):
        raise ConfigError("fdi validate needs either LOG files or --scenario NAME (not both)")
    model = VARX.load(args.model)
    fs = None if math.isnan(model.fs_) else model.fs_
    if args.scenario:
        flights = scenario_flights(args.scenario, args.seed, args.quick, "test")
        if fs is not None and any(abs(f.fs - fs) > 1e-6 * fs for f in flights):
            flights = [f.resample(fs) for f in flights]
        if args.normalise:
            flights = [f.normalised() for f in flights]
    else:
        flights = load_flights(
            args.logs,
            fs=fs,
            airborne=not args.whole,
            time_range=time_range(args),
            normalise=args.normalise,
        )
    require = (
        ("band", "input_band")
        if args.strict
        else tuple(r.strip() for r in args.require.split(",") if r.strip())
    )
    groups = [flights] if args.pool else [[f] for f in flights]
    results = []
    for g in groups:
        r = validate(
            model,
            g,
            max_lag=args.max_lag,
            alpha=args.alpha,
            require=require,
            max_variance_ratio=args.max_variance_ratio,
        )
        name = "pooled" if args.pool else g[0].name
        label = "" if args.pool or g[0].label is None else f" [{g[0].label}]"
        print(f"== {name}{label}")
        print(r.summary())
        results.append(r)
    n_pass = sum(r.passed for r in results)
    n_warn = sum(r.verdict == "PASS-WITH-WARNINGS" for r in results)
    warn = f" ({n_warn} with warnings: a criterion that does not decide failed)" if n_warn else ""
    print(f"verdict: {n_pass} of {len(results)} pass{warn}")
    plot = (
        Path(args.plot)
        if args.plot
        else Path(args.model).with_name(Path(args.model).stem + "_correlation.png")
    )
    save_figure(plot_correlation_matrix(results[0]), plot)
    print(f"saved {plot} ({'pooled' if args.pool else groups[0][0].name})")
    return 0 if n_pass == len(results) else 1
