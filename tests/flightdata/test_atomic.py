"""flightdata._atomic: all-or-nothing writes with ordinary permissions."""

from __future__ import annotations

import os
import stat

import pytest

from flightdata._atomic import atomic_path, atomic_write


def test_write_creates_folders_and_has_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        out = atomic_write(tmp_path / "a" / "b.txt", "héllo")
    finally:
        os.umask(old)
    assert out.read_text(encoding="utf-8") == "héllo"
    assert stat.S_IMODE(out.stat().st_mode) == 0o644
    assert [p.name for p in out.parent.iterdir()] == ["b.txt"]


def test_failure_leaves_the_old_file_and_no_temporary(tmp_path):
    dest = tmp_path / "report.html"
    dest.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(dest) as tmp:
        tmp.write_text("half")
        raise RuntimeError("renderer failed")
    assert dest.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]


def test_temporary_keeps_the_suffix(tmp_path):
    with atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"x")
    assert (tmp_path / "fig.png").read_bytes() == b"x"


# ---------------------------------------------------------------------- sets of files
from flightdata import ConfigError  # noqa: E402
from flightdata._atomic import atomic_write_set, check_destination  # noqa: E402

_SET = {"report.html": b"<html>new", "report.pdf": b"%PDF new", "report.json": b"{}"}


def test_set_into_a_new_folder_is_one_rename(tmp_path):
    out = tmp_path / "a" / "report"
    paths = atomic_write_set(out, _SET)
    assert {p.name: p.read_bytes() for p in paths.values()} == _SET
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]  # no temporary left
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["report"]


@pytest.mark.parametrize("fail_at", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("exc", [KeyboardInterrupt, OSError])
def test_set_interrupted_at_any_move_leaves_the_old_files(tmp_path, monkeypatch, fail_at, exc):
    """Into an existing folder the moves are undone: the old three files, exactly, and
    nothing else (no new file, no temporary) whichever of the six renames is cut."""
    import flightdata._atomic as atomic

    out = tmp_path / "out"
    out.mkdir()
    old = {k: b"old " + k.encode() for k in _SET}
    for k, v in old.items():
        (out / k).write_bytes(v)
    (out / "notes.txt").write_bytes(b"mine")
    real, calls = os.replace, []

    def cut(src, dst):
        calls.append(dst)
        if len(calls) == fail_at:  # the signal arrives just after this rename is done
            real(src, dst)
            raise exc("at the rename")
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", cut)
    with pytest.raises(exc):
        atomic_write_set(out, _SET)
    monkeypatch.setattr(atomic.os, "replace", real)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == {**old, "notes.txt": b"mine"}
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


@pytest.mark.parametrize("after", [False, True])
def test_new_folder_interrupted_at_the_rename_leaves_nothing(tmp_path, monkeypatch, after):
    import flightdata._atomic as atomic

    real = os.rename

    def cut(src, dst):
        if after:
            real(src, dst)
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "rename", cut)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_set(tmp_path / "new" / "out", _SET)
    assert list(tmp_path.iterdir()) == []  # not even the parent folder it created


def test_signal_during_the_undo_is_delivered_after_it(tmp_path, monkeypatch):
    """A SIGINT that arrives while a half-made move is undone waits until the folder is
    back as it was, then raises."""
    import signal

    import flightdata._atomic as atomic

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_bytes(b"old")
    real_replace, real_rmtree, calls = os.replace, atomic.shutil.rmtree, []

    def cut(src, dst):
        calls.append(dst)
        real_replace(src, dst)
        if len(calls) == 2:
            raise OSError("disk full")

    def rmtree(path, **kw):
        os.kill(os.getpid(), signal.SIGINT)  # a second interruption, during the clean-up
        real_rmtree(path, **kw)

    monkeypatch.setattr(atomic.os, "replace", cut)
    monkeypatch.setattr(atomic.shutil, "rmtree", rmtree)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_set(out, _SET)
    assert [(p.name, p.read_bytes()) for p in out.iterdir()] == [("report.html", b"old")]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_set_names_must_be_plain(tmp_path):
    for bad in ("../x", "a/b/c", "/x", "a/", "a/.."):
        with pytest.raises(ValueError, match="plain names or 'sub/name'"):
            atomic_write_set(tmp_path, {bad: b""})


_SUB = {**_SET, "detectors/d.json": b"{}", "detectors/d.npz": b"npz"}


def test_set_with_a_subfolder_new_and_existing(tmp_path):
    """'sub/name' files land in the subfolder, in a new folder and in an existing one."""
    for out in (tmp_path / "new", tmp_path / "old"):
        if out.name == "old":
            out.mkdir()
            (out / "report.html").write_bytes(b"old")
        paths = atomic_write_set(out, _SUB)
        assert {n: p.read_bytes() for n, p in paths.items()} == _SUB
        assert paths["detectors/d.npz"] == out / "detectors" / "d.npz"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new", "old"]


@pytest.mark.parametrize("fail_at", [1, 3, 5, 6])
def test_set_with_a_subfolder_interrupted_leaves_the_old_files(tmp_path, monkeypatch, fail_at):
    """The subfolder the set created goes again; a file it replaced in an existing
    subfolder comes back."""
    import flightdata._atomic as atomic

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_bytes(b"old")
    real, calls = os.replace, []

    def cut(src, dst):
        calls.append(dst)
        real(src, dst)
        if len(calls) == fail_at:
            raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", cut)
    with pytest.raises(OSError):
        atomic_write_set(out, _SUB)
    assert [(p.name, p.read_bytes()) for p in out.iterdir()] == [("report.html", b"old")]
    (out / "detectors").mkdir()
    (out / "detectors" / "d.json").write_bytes(b"old d")
    calls.clear()
    with pytest.raises(OSError):
        atomic_write_set(out, _SUB)
    monkeypatch.setattr(atomic.os, "replace", real)
    assert (out / "detectors" / "d.json").read_bytes() == b"old d"
    assert sorted(p.name for p in (out / "detectors").iterdir()) == ["d.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_destination_checks(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError, match=r"--out '.*file' exists and is not a folder"):
        check_destination(tmp_path / "file", folder=True)
    with pytest.raises(ConfigError, match=r"is a file, not a folder"):
        check_destination(tmp_path / "file" / "sub", folder=True)
    with pytest.raises(ConfigError, match=r"--out '.*' is a folder; pass a file name"):
        check_destination(tmp_path, folder=False)
    with pytest.raises(ConfigError, match=r"'/proc/x' cannot be written: the folder '/proc'"):
        check_destination("/proc/x", folder=True)
    assert check_destination(tmp_path / "new" / "deeper", folder=True)
    assert check_destination(tmp_path / "new" / "t.csv", folder=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # the probe left nothing


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_destination_in_a_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ConfigError, match="refuses new files"):
            check_destination(ro / "out", folder=True)
    finally:
        ro.chmod(0o755)
