"""reports.cli.main: every command has --help, FDIErrors become one line and exit 2,
--help and --version do not import the toolkit."""

from __future__ import annotations

import subprocess
import sys

import pytest

from reports.cli.main import COMMANDS, build_parser, main


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert command in capsys.readouterr().out


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_parser_lists_all_commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)
    assert list(COMMANDS) == [
        "demo", "info", "simulate", "identify", "validate", "monitor", "assess",
        "watch", "replay", "scan",
    ]  # fmt: skip


def test_version_prints_the_distribution_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"fdi {version('multirotor-fdi')}\n"


@pytest.mark.parametrize("argv", [["--help"], ["--version"]])
def test_help_and_version_import_no_heavy_module(argv):
    """A fresh interpreter: after ``fdi --help``/``--version`` none of the heavy modules
    (nor the toolkit's own packages) is in ``sys.modules``."""
    code = (
        "import sys\n"
        "from reports.cli.main import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = ('numpy', 'scipy', 'pandas', 'torch', 'matplotlib', 'flightdata', 'detect')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "[]"
