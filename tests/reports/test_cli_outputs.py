"""reports.cli.main: output destinations checked before any work (issue 15 item 4), SIGINT
and SIGTERM handled alike with nothing partial left (item 6)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import reports.assessment
from reports.cli.main import OUTPUTS, main

ROOT = Path(__file__).resolve().parents[2]
QUICK = str(ROOT / "docs" / "examples" / "assess_quick.toml")
_REPORT = ("report.html", "report.pdf", "report.json")


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if an assessment starts (or any model is fitted)."""
    calls = []

    def forbidden(*args, **kwargs):
        calls.append(args)
        raise AssertionError("the run started before the destination was checked")

    monkeypatch.setattr(reports.assessment, "assess", forbidden)
    monkeypatch.setattr("sysid.VARX.fit", forbidden)
    return calls


def _bad_folders(tmp_path: Path) -> list[tuple[str, str]]:
    (tmp_path / "existing_file").write_text("x")
    return [
        (str(tmp_path / "existing_file"), "exists and is not a folder"),
        (str(tmp_path / "existing_file" / "below"), "is a file, not a folder"),
        ("/proc/x", "cannot be written: the folder '/proc' refuses new files"),
    ]


@pytest.mark.parametrize("command", ["assess", "demo", "simulate"])
def test_bad_output_folder_fails_before_the_run(command, tmp_path, capsys, no_run):
    first = {"assess": [QUICK], "demo": ["--quick"], "simulate": ["mambo"]}[command]
    for out, why in _bad_folders(tmp_path):
        t0 = time.perf_counter()
        assert main([command, *first, "--out", out]) == 2
        assert time.perf_counter() - t0 < 1.0  # nothing simulated, read or fitted
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"fdi {command}: error: --out" in err and why in err
    assert not no_run


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["monitor", "no-model.json", "no-log.bin"], "--out"),
        (["identify", "no-log.bin"], "--out"),
        (["identify", "no-log.bin", "--out", "m.json"], "--plot"),
    ],
)
def test_bad_output_file_fails_before_reading_anything(argv, option, tmp_path, capsys, no_run):
    """The model and log do not even exist: the destination is what is checked first."""
    os.chdir(tmp_path)
    for out, why in [(str(tmp_path), "is a folder; pass a file name"), ("/proc/x/t.csv", "/proc")]:
        assert main([*argv, option, out]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"error: {option} " in err and why in err


def test_every_command_with_out_is_checked():
    from reports.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    with_out = {
        name
        for name, p in sub.choices.items()
        if any({"--out", "--plot"} & set(a.option_strings) for a in p._actions)
    }
    assert with_out == set(OUTPUTS)
    for name, outs in OUTPUTS.items():
        options = {o for a in sub.choices[name]._actions for o in a.option_strings}
        assert {f"--{attr}" for attr, _ in outs} <= options


# ---------------------------------------------------------------------- interruptions
def _caught(pid: int) -> int:
    """The signal mask a process catches (SigCgt of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return int(line.split()[1], 16)
    return 0


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_start_up_is_one_line(tmp_path, sig, code):
    """Sent as soon as fdi's handlers are installed (SIGTERM caught), while the heavy
    modules are still being imported: one line, no traceback, the shell's exit code."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", "import sys; from reports.cli.main import main; sys.exit(main())"]
    proc = subprocess.Popen(
        [*cmd, "demo", "--quick", "--quiet", "--out", str(tmp_path / "r")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not _caught(proc.pid) & (1 << (signal.SIGTERM - 1)):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.002)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code
    assert err == "fdi demo: interrupted\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("existing", [False, True])
def test_signal_at_the_rename_leaves_no_report(tmp_path, monkeypatch, capsys, sig, code, existing):
    """The report files appear together or not at all: a signal at the moment the set is
    moved into place leaves neither a report file nor a temporary one (an earlier report
    in the folder stays as it was)."""
    from _assess_helpers import tiny_assessment

    import flightdata._atomic as atomic

    result = tiny_assessment()
    monkeypatch.setattr(reports.assessment, "assess", lambda *a, **k: result)
    out = tmp_path / "out"
    if existing:
        out.mkdir()
        (out / "report.html").write_text("old")
    moves = {"rename": os.rename, "replace": os.replace}

    def at_move(name):
        def move(src, dst):
            moves[name](src, dst)
            os.kill(os.getpid(), sig)  # arrives as the move returns

        return move

    monkeypatch.setattr(atomic.os, "rename", at_move("rename"))
    monkeypatch.setattr(atomic.os, "replace", at_move("replace"))
    assert main(["assess", QUICK, "--quiet", "--out", str(out)]) == code
    assert capsys.readouterr().err == "fdi assess: interrupted\n"
    left = {p.name: p.read_text() for p in out.iterdir()} if out.exists() else {}
    assert left == ({"report.html": "old"} if existing else {})
    assert [p.name for p in tmp_path.iterdir()] == (["out"] if existing else [])


def test_assess_writes_the_three_together(tmp_path, monkeypatch, capsys):
    from _assess_helpers import tiny_assessment

    result = tiny_assessment()
    monkeypatch.setattr(reports.assessment, "assess", lambda *a, **k: result)
    assert main(["assess", QUICK, "--quiet", "--out", str(tmp_path / "r")]) == 0
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == sorted(_REPORT)
    assert [p.name for p in tmp_path.iterdir()] == ["r"]
