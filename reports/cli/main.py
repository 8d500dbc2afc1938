"""The ``fdi`` command line: one entry point, one sub-command per job.

Each command is a module of this package with ``HELP`` (one line), ``EXAMPLE`` (shown at
the end of ``--help``), ``add_arguments(parser)`` and ``run(args) -> int``; :data:`COMMANDS`
lists them, in the order ``fdi --help`` shows. This module only dispatches, and turns
every :class:`~flightdata.FDIError` into one line on stderr and exit code 2.

The command modules import only the standard library when loaded; the toolkit (numpy,
scipy, pandas, torch, the simulator) is imported by the command that runs. Only that
command's arguments are built (some list registry names), so ``fdi --help`` and
``fdi --version`` return at once.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from . import assess, demo, identify, info, monitor, replay, scan, simulate, validate, watch

__all__ = ["COMMANDS", "build_parser", "main"]

#: The sub-commands, in the order ``fdi --help`` lists them.
COMMANDS: dict[str, ModuleType] = {
    "demo": demo,
    "info": info,
    "simulate": simulate,
    "identify": identify,
    "validate": validate,
    "monitor": monitor,
    "assess": assess,
    "watch": watch,
    "replay": replay,
    "scan": scan,
}


class _Version(argparse.Action):
    """``--version``: the installed distribution's version, looked up only when asked
    (``importlib.metadata`` alone costs 0.1 s)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kw) -> None:
        kw.setdefault("help", "show the version and exit")
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from importlib.metadata import PackageNotFoundError, version

        try:
            text = version("multirotor-fdi")
        except PackageNotFoundError:  # a source tree that is not installed
            text = "unknown (not installed)"
        print(f"fdi {text}")
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``fdi``.

    Parameters
    ----------
    only : str, optional
        Build the arguments of this command only (the one about to run; ``""`` for
        none); the others get their one-line help. Default: every command's arguments.
    """
    parser = argparse.ArgumentParser(
        prog="fdi",
        description="Rotor fault detection and identification for multicopters from flight logs.",
        epilog=(
            "example:\n  fdi demo --quick\n  fdi info ../shared/data/crazypad/normal/E8_log00.bin"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, mod in COMMANDS.items():
        p = sub.add_parser(
            name,
            help=mod.HELP,
            description=mod.HELP,
            epilog="example:\n  " + mod.EXAMPLE.strip().replace("\n", "\n  "),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        if only is None or only == name:
            mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _command(argv: Sequence[str]) -> str | None:
    """The command named in ``argv`` (the first argument that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fdi``; returns the exit code (0 ok, 2 on any FDIError or usage error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(only=_command(argv) or "")
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    from flightdata import FDIError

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
