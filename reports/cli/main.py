"""The ``fdi`` command line: one entry point, one sub-command per job.

Each command is a module of this package with ``HELP`` (one line), ``EXAMPLE`` (shown at
the end of ``--help``), ``add_arguments(parser)`` and ``run(args) -> int``; :data:`COMMANDS`
lists them, in the order ``fdi --help`` shows. This module only dispatches: it installs
the SIGINT/SIGTERM handlers first, checks every output destination (:data:`OUTPUTS`)
before the command starts, runs the command under the toolkit's thread policy
(:mod:`flightdata._threads`: one BLAS/torch thread per process unless ``FDI_THREADS``),
and turns every :class:`~flightdata.FDIError` into one line on stderr and exit code 2,
an interruption into ``fdi: interrupted`` and exit code 130 (SIGINT) or 143 (SIGTERM).

The command modules import only the standard library when loaded; the toolkit (numpy,
scipy, pandas, torch, the simulator) is imported by the command that runs. Only that
command's arguments are built (some list registry names), so ``fdi --help`` and
``fdi --version`` return at once.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Sequence
from types import ModuleType

from . import assess, demo, identify, info, monitor, replay, scan, simulate, validate, watch

__all__ = ["COMMANDS", "OUTPUTS", "build_parser", "main"]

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

#: Output options of each command, checked before it starts: ``(attribute, folder?)``.
OUTPUTS: dict[str, tuple[tuple[str, bool], ...]] = {
    "demo": (("out", True),),
    "simulate": (("out", True),),
    "identify": (("out", False), ("plot", False)),
    "monitor": (("out", False),),
    "assess": (("out", True),),
    "validate": (("plot", False),),
    "watch": (("out", False),),
    "scan": (("out", True),),
}

#: Exit codes of the signals ``fdi`` handles (128 + the signal number, as a shell reports).
_SIGNALS = {signal.SIGINT: 130, signal.SIGTERM: 143}


class _Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM: raised in the main thread, so every ``finally`` and every
    ``except BaseException`` clean-up (temporary files, progress bars) runs."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum: int, _frame) -> None:
    raise _Interrupted(signum)


def _install_handlers() -> dict[int, object]:
    """SIGINT and SIGTERM raise :class:`_Interrupted`; returns the handlers replaced."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.signal(s, _on_signal) for s in _SIGNALS}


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


#: Variables the BLAS/OpenMP libraries read once, when they load.
_THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _thread_env() -> None:
    """Before NumPy loads (importing :mod:`flightdata` loads it), give its BLAS, OpenMP and
    the worker processes the policy's thread count (``$FDI_THREADS``, else 1) where the
    user did not set these variables; :func:`flightdata._threads.thread_limits` then
    enforces it (and checks the value)."""
    n = os.environ.get("FDI_THREADS", "").strip() or "1"
    for name in _THREAD_ENV:
        os.environ.setdefault(name, n)


def _check_outputs(args: argparse.Namespace) -> None:
    """Every output destination of the command can be written (before any work)."""
    from flightdata._atomic import check_destination

    for attr, folder in OUTPUTS.get(args.command, ()):
        value = getattr(args, attr, None)
        if value:
            check_destination(value, folder=folder, option=f"--{attr}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fdi``; returns the exit code.

    0 ok; 2 on any FDIError or usage error; 130 on SIGINT and 143 on SIGTERM (one line
    ``fdi COMMAND: interrupted``, no traceback, no partial output: report files are written as
    a set, see :func:`flightdata._atomic.atomic_write_set`).
    """
    replaced = _install_handlers()
    try:
        return _main(argv)
    except KeyboardInterrupt as exc:
        args = list(sys.argv[1:] if argv is None else argv)
        name = _command(args)
        who = f"fdi {name}" if name in COMMANDS else "fdi"
        print(f"{who}: interrupted", file=sys.stderr)
        return _SIGNALS.get(getattr(exc, "signum", signal.SIGINT), 130)
    finally:
        for s, h in replaced.items():
            signal.signal(s, h)


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(only=_command(argv) or "")
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    _thread_env()
    from flightdata._errors import FDIError
    from flightdata._threads import thread_limits

    try:
        _check_outputs(args)
        with thread_limits():
            return int(args._run(args) or 0)
    except FDIError as exc:
        print(f"fdi {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader of our stdout went away (e.g. `fdi info LOG | head`): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
