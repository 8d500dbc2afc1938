"""``fdi monitor MODEL.json LOG``: run a statistical detector window by window over a log."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["HELP", "EXAMPLE", "ALIASES", "add_arguments", "run", "build_detector", "choices"]

HELP = (
    "Monitor a flight log with a residual test of a saved healthy VARX, one decision per window."
)
EXAMPLE = """\
fdi monitor healthy.json ../shared/data/ardupilot-quad-props/hover/cut20mm_1.bin --window 2
fdi monitor healthy.json flight.bin --detector sprt --alpha 0.01 --beta 0.05 --out timeline.csv
fdi monitor healthy.json flight.bin --calibrate good_1.bin good_2.bin   # empirical threshold"""

#: Older spellings ``--detector`` still accepts, and the registry name each stands for.
ALIASES = {"chi2-mean": "chi2_mean"}


def choices() -> list[str]:
    """``--detector`` names: the statistical detectors of :mod:`detect.registry`, sorted,
    and the :data:`ALIASES`."""
    from detect import registry

    names = [n for n, e in registry.DETECTORS.items() if e.kind == "statistical"]
    return sorted([*names, *ALIASES])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``monitor`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("model", metavar="MODEL", help="healthy model file (fdi identify)")
    parser.add_argument("log", metavar="LOG", help="flight log to monitor")
    parser.add_argument(
        "--detector",
        default="chi2",
        choices=choices(),
        help="statistical detector of detect.registry (default chi2: normalised "
        "innovations squared per window)",
    )
    parser.add_argument("--alpha", type=float, default=0.05, help="false-alarm level (0.05)")
    parser.add_argument("--beta", type=float, default=0.05, help="SPRT missed-fault level")
    parser.add_argument(
        "--k", type=float, default=2.0, help="SPRT/CUSUM covariance inflation under H1 (2.0)"
    )
    parser.add_argument(
        "--arl0", type=float, default=1000.0, help="CUSUM in-control run length, samples"
    )
    parser.add_argument("--window", type=float, default=1.0, help="window length, s (1.0)")
    parser.add_argument("--step", type=float, default=1.0, help="window step, s (1.0)")
    parser.add_argument(
        "--calibrate",
        nargs="+",
        metavar="HEALTHY_LOG",
        help="healthy logs: use the empirical 1 - alpha threshold on their windows",
    )
    parser.add_argument("--label", help="ground-truth label of LOG (e.g. healthy, cut20mm)")
    parser.add_argument("--whole", action="store_true", help="no airborne trimming")
    parser.add_argument("--out", help="write the timeline as CSV (atomically)")
    parser.add_argument("--rows", action="store_true", help="print every window's row")


def build_detector(name: str, model: Any, args: argparse.Namespace, empirical: bool) -> Any:
    """The detector ``--detector NAME`` stands for, unfitted.

    The options the detector's constructor has (``--alpha``, ``--beta``, ``--k``,
    ``--arl0``, ``--window``, ``--step``) are passed to it; the others do not apply.

    Parameters
    ----------
    name : str
        A statistical name of :data:`detect.registry.DETECTORS` or an :data:`ALIASES` key.
    model : sysid.VARX
        The healthy model.
    args : argparse.Namespace
        Parsed options (``alpha``, ``beta``, ``k``, ``arl0``, ``window``, ``step``).
    empirical : bool
        Use ``threshold="empirical"``.

    Raises
    ------
    ConfigError
        If ``name`` is not a statistical detector of the registry.
    """
    import inspect

    from detect import registry
    from flightdata import ConfigError

    entry = registry.get(ALIASES.get(name, name))
    if entry.kind != "statistical":
        raise ConfigError(f"--detector must be one of {choices()}, got {name!r}")
    options = {
        "alpha": args.alpha,
        "beta": args.beta,
        "k": args.k,
        "arl0": args.arl0,
        "threshold": "empirical" if empirical else "theoretical",
        "window_s": args.window,
        "step_s": args.step,
    }
    accepted = inspect.signature(entry.cls.__init__).parameters
    params = {k: v for k, v in options.items() if k in accepted and k not in entry.fixed}
    return entry.build(model, **params)


def _match_channels(flight: Any, model: Any) -> Any:
    """Select the model's channels from the flight when it has them by name."""
    names = set(flight.y_names) | set(flight.u_names)
    if set(model.y_names_) | set(model.u_names_) <= names and (
        flight.y_names != model.y_names_ or flight.u_names != model.u_names_
    ):
        return flight.select(y=model.y_names_, u=model.u_names_)
    return flight


def run(args: argparse.Namespace) -> int:
    """Run ``fdi monitor``; returns 0 when the log was monitored."""
    import math

    from detect import monitor
    from detect.metrics import evaluate
    from sysid import VARX

    from .identify import load_flights

    model = VARX.load(args.model)
    fs = None if math.isnan(model.fs_) else model.fs_
    flight = load_flights([args.log], fs=fs, airborne=not args.whole)[0]
    flight = _match_channels(flight, model)
    if args.label:
        flight = flight.replace(label=args.label)
    calib = []
    if args.calibrate:
        calib = [
            _match_channels(f, model).replace(label="healthy")
            for f in load_flights(args.calibrate, fs=fs or flight.fs, airborne=not args.whole)
        ]
    det = build_detector(args.detector, model, args, empirical=bool(calib)).fit(calib)
    tl = monitor(det, flight, window_s=args.window, step_s=args.step)
    n = len(tl)
    k = int((tl.decision != "healthy").sum())
    kind = det.threshold_kind_
    print(f"{flight.name}: {n} windows of {args.window:g} s every {args.step:g} s, {det!r}")
    print(f"  threshold   {kind}" + (f" from {len(calib)} healthy log(s)" if calib else ""))
    print(f"  fault       {k} of {n} windows ({100.0 * k / n:.1f} %)")
    if k:
        first = tl[tl.decision != "healthy"].iloc[0]
        print(f"  first alarm window {first.t_start:.3f}..{first.t_end:.3f} s")
    print(
        f"  decision    {1e3 * tl.seconds.mean():.4f} ms per window in one batch, "
        f"{1e3 * tl.attrs['latency_s']:.4f} ms for a window alone (live)"
    )
    if flight.label is not None:
        print(evaluate(tl).summary())
    if args.rows:
        print(tl.to_string(index=False))
    if args.out:
        from flightdata._atomic import atomic_write

        out = atomic_write(Path(args.out), tl.to_csv(index=False))
        print(f"saved {out}")
    return 0
