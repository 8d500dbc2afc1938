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
