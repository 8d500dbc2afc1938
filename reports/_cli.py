"""The ``fdi`` command line: one entry point, one sub-command per job.

Each sub-command lives in ``reports/_commands/<name>.py`` and defines
``HELP`` (one line), ``EXAMPLE`` (shown at the end of ``--help``),
``add_arguments(parser)`` and ``run(args) -> int``. This module only dispatches and
turns every :class:`~flightdata.FDIError` into one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from flightdata import FDIError

__all__ = ["main", "build_parser"]

#: Sub-commands in the order ``fdi --help`` lists them.
COMMANDS = ("demo", "info", "simulate", "identify", "validate", "monitor", "assess")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command that is installed."""
    parser = argparse.ArgumentParser(
        prog="fdi",
        description="Rotor fault detection and identification for multicopters from flight logs.",
        epilog=(
            "example:\n  fdi demo --quick\n  fdi info ../shared/data/crazypad/normal/E8_log00.bin"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"reports._commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"reports._commands.{name}":
                raise
            p = sub.add_parser(name, help="(not yet available)")
            p.set_defaults(_run=_not_available(name))
            continue
        p = sub.add_parser(
            name,
            help=mod.HELP,
            description=mod.HELP,
            epilog="example:\n  " + mod.EXAMPLE.strip().replace("\n", "\n  "),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _not_available(name: str):
    def run(args: argparse.Namespace) -> int:
        print(f"fdi {name}: not yet available in this version of multirotor-fdi.")
        return 0

    return run


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fdi``; returns the exit code (0 ok, 2 on any FDIError or usage error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except FDIError as exc:
        print(f"fdi {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fdi {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our stdout went away (e.g. `fdi info LOG | head`): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
