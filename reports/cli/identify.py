"""``fdi identify LOG... --out healthy.json``: choose a VARX order, fit and save the model."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .info import add_time_range

if TYPE_CHECKING:
    from flightdata import Flight

__all__ = [
    "HELP",
    "EXAMPLE",
    "add_arguments",
    "run",
    "parse_orders",
    "load_flights",
    "scenario_flights",
    "save_figure",
]

HELP = "Select the VARX order by BIC over a grid, fit the healthy model and save it."
EXAMPLE = """\
fdi identify ../shared/data/ardupilot-quad-props/hover/good_1.bin --na 1:12 --nb 1:12 \\
    --nk 0:1 --out healthy.json
fdi identify --scenario mambo --quick --na 1:10 --nb 1:10 --out mambo.json
fdi identify a.bin b.bin --order 4,4,0 --fs 10 --out healthy.json
fdi identify ../shared/data/ardupilot-sitl-motor/hexa-plus/m3.bin --start 66 --end 76 \\
    --order 1,1,0 --normalise --out sitl.json"""


def parse_orders(text: str, name: str) -> list[int]:
    """Parse ``"1:20"`` (inclusive), ``"3"`` or ``"1,2,5"`` into a list of ints.

    Parameters
    ----------
    text : str
        The option value.
    name : str
        The option, named in the error.

    Raises
    ------
    ConfigError
        If the text is not of one of those forms.
    """
    from flightdata import ConfigError

    try:
        if ":" in text:
            lo, hi = (int(v) for v in text.split(":"))
            values = list(range(lo, hi + 1))
        else:
            values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 0:
        raise ConfigError(
            f"option {name} must be LO:HI (inclusive), N or N,N,... with ints >= 0, got {text!r}"
        )
    return values


def load_flights(
    paths: list[str],
    *,
    fs: float | None = None,
    airborne: bool = True,
    time_range: tuple[float | None, float | None] | None = None,
    normalise: bool = False,
) -> list[Flight]:
    """Read logs with :func:`flightdata.read_log`, trim them and put them on one rate.

    Parameters
    ----------
    paths : list of str
        Log files. Flights are named by :func:`flightdata.unique_names` (the file stems,
        or trailing paths such as ``hexa-plus/m1.bin`` when stems repeat).
    fs : float, optional
        Common sample rate in Hz; default the first log's rate when a log is not
        uniformly sampled or the rates differ.
    airborne : bool, default=True
        Keep only the longest steady airborne segment of each log.
    time_range : (float or None, float or None), optional
        ``--start``/``--end``: keep the samples in this range, seconds on the log clock
        (:meth:`Flight.between`), instead of the airborne segment.
    normalise : bool, default=False
        Inputs on 0..1 from their actuator ranges (:meth:`Flight.normalised`).

    Returns
    -------
    list of Flight
    """
    from flightdata import read_log, unique_names

    flights = []
    for p, name in zip(paths, unique_names(paths)):
        f = read_log(p, name=name)
        if time_range is not None:
            f = f.between(*time_range)
        elif airborne:
            f = f.airborne()
        if normalise:
            f = f.normalised()
        flights.append(f)
    rate = fs
    if rate is None and (
        any(not f.is_uniform for f in flights)
        or any(abs(f.fs - flights[0].fs) > 1e-6 * flights[0].fs for f in flights)
    ):
        rate = flights[0].fs
    if rate is not None:
        flights = [f.resample(rate) for f in flights]
    return flights


def scenario_flights(name: str, seed: int, quick: bool, which: str) -> list[Flight]:
    """Steady segments of a simulated scenario's flights (``flightdata.sim.scenarios``).

    Parameters
    ----------
    name : str
        Scenario, e.g. ``"mambo"``.
    seed : int
        Scenario seed.
    quick : bool
        The scenario's small version.
    which : {"train", "test"}
        ``"train"``: healthy training flights; ``"test"``: every test flight.
    """
    from flightdata import HEALTHY, FlightDataError, scenarios

    fn = scenarios.get(name)
    kwargs: dict[str, Any] = {"seed": seed}
    if quick:
        kwargs["quick"] = True
    flights = fn(**kwargs)
    if which == "train":
        picked = [f for f in flights if f.label == HEALTHY and f.meta.get("split") == "train"]
    else:
        picked = [f for f in flights if f.meta.get("split") == "test"]
    if not picked:
        raise FlightDataError(f"scenario {name!r} has no {which} flights for identification")
    out = []
    for f in picked:
        has_segments = "healthy_segment_s" in f.meta or "fault_segment_s" in f.meta
        out.append(scenarios.steady_segment(f) if has_segments else f)
    return out


def save_figure(fig: Any, path: Path) -> Path:
    """Save a matplotlib figure atomically (temporary file, then rename)."""
    from flightdata._atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``identify`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("logs", nargs="*", metavar="LOG", help="healthy flight log(s)")
    parser.add_argument("--scenario", help="use a simulated scenario instead, e.g. mambo")
    parser.add_argument("--seed", type=int, default=0, help="scenario seed (default 0)")
    parser.add_argument("--quick", action="store_true", help="the scenario's small version")
    parser.add_argument("--na", default="1:20", help="output orders, LO:HI (default 1:20)")
    parser.add_argument("--nb", default="1:20", help="input lag counts (default 1:20)")
    parser.add_argument("--nk", default="0:1", help="input delays, samples (default 0:1)")
    parser.add_argument("--order", help="skip the sweep and fit NA,NB,NK")
    parser.add_argument(
        "--criterion",
        default="bic",
        choices=["aic", "bic", "bic_det", "rss_sss"],
        help="criterion to minimise (default bic, the paper's ln-trace form)",
    )
    parser.add_argument("--min-spp", type=float, default=15.0, help="SPP floor (default 15)")
    parser.add_argument("--fs", type=float, help="resample every log to this rate, Hz")
    parser.add_argument(
        "--whole", action="store_true", help="keep the whole log (no airborne trimming)"
    )
    add_time_range(parser)
    parser.add_argument(
        "--normalise",
        action="store_true",
        help="fit on inputs mapped to 0..1 from their actuator ranges (Flight.normalised); "
        "the model records it and refuses raw inputs",
    )
    parser.add_argument("--method", default="ols", choices=["ols", "wls"], help="estimator")
    parser.add_argument("--out", required=True, help="model file to write (JSON + .npz)")
    parser.add_argument("--plot", help="order-selection figure (default OUT_orders.png)")
    parser.add_argument("--top", type=int, default=10, help="rows of the order table shown")


def run(args: argparse.Namespace) -> int:
    """Run ``fdi identify``; returns the exit code."""
    from flightdata import ConfigError
    from sysid import VARX, select_order

    from ..figures import plot_order_selection
    from .info import time_range

    if bool(args.logs) == bool(args.scenario):
        raise ConfigError("fdi identify needs either LOG files or --scenario NAME (not both)")
    if args.scenario:
        flights = scenario_flights(args.scenario, args.seed, args.quick, "train")
        if args.fs:
            flights = [f.resample(args.fs) for f in flights]
        if args.normalise:
            flights = [f.normalised() for f in flights]
    else:
        flights = load_flights(
            args.logs,
            fs=args.fs,
            airborne=not args.whole,
            time_range=time_range(args),
            normalise=args.normalise,
        )
    out = Path(args.out)
    if args.order:
        order = parse_orders(args.order, "--order")
        if len(order) != 3:
            raise ConfigError(f"option --order must be NA,NB,NK, got {args.order!r}")
        na, nb, nk = order
        sel = None
    else:
        sel = select_order(
            flights,
            na=parse_orders(args.na, "--na"),
            nb=parse_orders(args.nb, "--nb"),
            nk=parse_orders(args.nk, "--nk"),
            criterion=args.criterion,
            min_spp=args.min_spp,
        )
        print(sel.summary(top=args.top))
        na, nb, nk = sel.order
    model = VARX(na, nb, nk).fit(flights, method=args.method)
    path = model.save(out)
    print(
        f"model VARX({na}, {nb}, {nk}) on {len(flights)} flight(s), N = {model.n_samples_}, "
        f"d = {model.n_params_}, SPP = {model.spp_:.2f}, BIC = {model.bic_:.5f}, "
        f"RSS/SSS = {model.rss_sss_:.4f} %"
    )
    if sel is not None and f"{sel.best['rss_sss']:.4f}" != f"{model.rss_sss_:.4f}":
        print(
            f"  the sweep's RSS/SSS of this order ({sel.best['rss_sss']:.4f} %) differs: the "
            f"sweep scores every candidate on the same N_eff = {sel.n_obs} rows (the first "
            f"samples dropped for the largest order); the final fit uses this order's own "
            f"N_eff = {model.n_obs_} rows"
        )
    print(f"saved {path} and {path.with_suffix('.npz').name}")
    if sel is not None:
        plot = Path(args.plot) if args.plot else out.with_name(out.stem + "_orders.png")
        save_figure(plot_order_selection(sel), plot)
        print(f"saved {plot}")
    return 0
