"""``fdi simulate SCENARIO --out DIR``: write a simulated scenario as Parquet flights."""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from flightdata import Flight

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run", "manifest_rows", "MANIFEST_COLUMNS"]

HELP = "Simulate a paper protocol (mambo, hexacopter, ardrone): one Parquet file per flight."
EXAMPLE = """\
fdi simulate mambo --out sim/mambo
fdi simulate hexacopter --out sim/hexa --seed 3
fdi simulate ardrone --out sim/ardrone --quick
fdi simulate ardrone --out sim/ardrone-new-props --propellers per_flight"""

#: Columns of ``manifest.csv``, in order.
MANIFEST_COLUMNS = (
    "file",
    "name",
    "scenario",
    "label",
    "split",
    "severity",
    "fault_rotor",
    "fault_onset_s",
    "airframe",
    "fs_hz",
    "duration_s",
    "n_samples",
    "seed",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``simulate`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    from flightdata.sim import scenarios

    parser.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="one of "
        + ", ".join(f"{e.name} ({e.paper})" for _, e in sorted(scenarios.SCENARIOS.items())),
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="scenario seed (0)")
    parser.add_argument(
        "--quick", action="store_true", help="the small test version of the scenario"
    )
    parser.add_argument(
        "--propellers",
        choices=["per_class", "per_flight"],
        default=None,
        help="ardrone only: one propeller set per class, as the paper flew (default), or a "
        "new set every flight",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _fault_rotor(flight: Flight) -> Any:
    fault = flight.meta.get("fault")
    if isinstance(fault, dict):
        return fault.get("rotor")
    if isinstance(fault, list) and fault:
        return fault[0].get("rotor")
    return None


def manifest_rows(flights: list[Flight], files: list[str]) -> list[dict[str, Any]]:
    """One manifest row per flight (see :data:`MANIFEST_COLUMNS`).

    Parameters
    ----------
    flights : list of Flight
        Simulated flights.
    files : list of str
        File name of each flight, relative to the manifest.
    """
    rows = []
    for f, name in zip(flights, files):
        m = f.meta
        rows.append(
            {
                "file": name,
                "name": f.name,
                "scenario": m.get("scenario"),
                "label": f.label,
                "split": m.get("split"),
                "severity": m.get("severity"),
                "fault_rotor": _fault_rotor(f),
                "fault_onset_s": m.get("fault_onset_s"),
                "airframe": m.get("airframe"),
                "fs_hz": f.fs,
                "duration_s": round(f.n_samples / f.fs, 9),
                "n_samples": f.n_samples,
                "seed": m.get("scenario_seed"),
            }
        )
    return rows


def _write_manifest(path: Path, rows: list[dict[str, Any]]) -> None:
    from flightdata._atomic import atomic_write

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(MANIFEST_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: "" if r[k] is None else r[k] for k in MANIFEST_COLUMNS})
    atomic_write(path, buf.getvalue())


def run(args: argparse.Namespace) -> int:
    """Simulate the scenario and write ``<out>/<flight name>.parquet`` plus ``manifest.csv``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``scenario``, ``out``, ``seed``, ``quick``, ``propellers``, ``quiet``.

    Returns
    -------
    int
        0 on success.

    Raises
    ------
    SimulationError
        On an unknown scenario (the message lists the known ones), a negative seed, or
        ``--propellers`` for a scenario other than ardrone.
    """
    from flightdata import SimulationError, scenarios, write_parquet

    make = scenarios.get(args.scenario)
    if args.seed < 0:
        raise SimulationError(f"--seed must be an integer >= 0, got {args.seed}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise SimulationError(f"--out {str(out)!r} exists and is not a folder; pass a folder")
    show = not args.quiet
    extra = {}
    if getattr(args, "propellers", None) is not None:
        if args.scenario != "ardrone":
            raise SimulationError(
                f"--propellers applies to the ardrone scenario only, not {args.scenario!r}; "
                "drop it"
            )
        extra["propellers"] = args.propellers
    flights = make(seed=args.seed, quick=args.quick, progress=show, **extra)
    out.mkdir(parents=True, exist_ok=True)
    files = [f"{f.name}.parquet" for f in flights]
    items: Any = zip(flights, files)
    if show:
        from tqdm.auto import tqdm

        items = tqdm(list(items), desc=f"write {args.scenario}", unit="flight", leave=False)
    for f, name in items:
        write_parquet(f, out / name)
    _write_manifest(out / "manifest.csv", manifest_rows(flights, files))
    print(
        f"fdi simulate: wrote {len(flights)} {args.scenario} flights (seed {args.seed}) and "
        f"manifest.csv to {out}",
        file=sys.stdout,
    )
    return 0
