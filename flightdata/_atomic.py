"""Atomic file writes: a temporary file in the destination folder, then ``os.replace``.

Every file multirotor-fdi writes (flights, models, reports, figures, tables) goes through
here, so a failed or interrupted run never leaves a half-written file behind, and the
file gets the permissions an ordinary ``open(path, "w")`` would give (``0o666 & ~umask``),
not the private 0600 of :func:`tempfile.mkstemp`. :func:`atomic_write_set` writes several
files (a report's HTML, PDF and JSON) that appear together or not at all, and
:func:`check_destination` tells, before any work, whether a destination can be written.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write", "atomic_write_set", "check_destination"]


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    Parameters
    ----------
    path : str or Path
        Destination file; missing parent folders are created.

    Yields
    ------
    Path
        Where to write (keeps ``path``'s suffix, so writers that look at it still work).
        If the ``with`` block raises, the temporary file is removed and ``path`` is left
        as it was.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> dest = pathlib.Path(tempfile.mkdtemp()) / "x.npy"
    >>> with atomic_path(dest) as tmp:
    ...     np.save(tmp, np.arange(3))
    >>> np.load(dest).tolist()
    [0, 1, 2]
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _default_mode())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write(path: str | Path, data: bytes | str, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` (bytes, or text in ``encoding``) to ``path`` atomically.

    Returns
    -------
    Path
        The destination path.
    """
    payload = data.encode(encoding) if isinstance(data, str) else data
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


# ---------------------------------------------------------------------- destinations
def _nearest_existing(path: Path) -> Path:
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def check_destination(path: str | Path, *, folder: bool, option: str = "--out") -> Path:
    """Check, before any work, that ``path`` can be written as a folder or a file.

    The nearest existing folder on the way to ``path`` must accept a new entry: a
    temporary folder is created in it and removed at once (so a read-only folder,
    ``/proc``, or a full or read-only file system are found whoever runs the check).

    Parameters
    ----------
    path : str or Path
        The destination.
    folder : bool
        True for an output folder (it may exist: files are written into it), False for
        an output file (it may exist and is replaced, but must not be a folder).
    option : str, default="--out"
        How the user gave it, for the message.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ConfigError
        Naming the option, the path and what to do.
    """
    from ._errors import ConfigError

    p = Path(path)
    if folder and p.exists() and not p.is_dir():
        raise ConfigError(
            f"{option} {str(p)!r} exists and is not a folder; pass a folder name (the "
            "report files are written into it)"
        )
    if not folder and p.is_dir():
        raise ConfigError(f"{option} {str(p)!r} is a folder; pass a file name")
    base = p if folder and p.is_dir() else _nearest_existing(p.parent if not folder else p)
    if not base.is_dir():
        raise ConfigError(
            f"{option} {str(p)!r} cannot be created: {str(base)!r} is a file, not a folder; "
            "pass a path under a folder"
        )
    try:
        probe = tempfile.mkdtemp(prefix=".fdi-probe.", dir=base)
        os.rmdir(probe)
    except OSError as exc:
        raise ConfigError(
            f"{option} {str(p)!r} cannot be written: the folder {str(base)!r} refuses new "
            f"files ({exc.strerror or exc}); pass a folder you can write to"
        ) from None
    return p


# ---------------------------------------------------------------------- sets of files
@contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM that arrive inside the block are delivered when it ends.

    For the few steps that must not be cut short (undoing a half-made move, removing a
    temporary folder). Only the main thread can change signal handlers; elsewhere the
    block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    sigs = (signal.SIGINT, signal.SIGTERM)
    before = {s: signal.signal(s, lambda n, _f: pending.append(n)) for s in sigs}
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)
        for n in dict.fromkeys(pending):
            signal.raise_signal(n)


def atomic_write_set(folder: str | Path, files: Mapping[str, bytes]) -> dict[str, Path]:
    """Write several files into ``folder`` so that they appear together or not at all.

    All files are written to a temporary folder first. A new ``folder`` is then the
    temporary folder renamed (one atomic step); into an existing folder the files are
    moved one by one, and if anything (an error, SIGINT, SIGTERM) stops the moves, those
    made are undone and the files they replaced put back.

    Parameters
    ----------
    folder : str or Path
        Destination folder (created with its missing parents).
    files : mapping of str to bytes
        File names and their contents: plain names, or ``"sub/name"`` for a file in a
        subfolder one level down (created when missing, removed again on failure).

    Returns
    -------
    dict of str to Path
        Each name's destination path.

    Notes
    -----
    When this function raises, no file of the set is left in ``folder``, the files it
    would have replaced are as they were, and no temporary file or folder remains.
    """
    dest = Path(folder)
    for name in files:
        parts = name.split("/") if name else [""]
        if len(parts) > 2 or any(
            not part or os.path.basename(part) != part or part in (".", "..") for part in parts
        ):
            raise ValueError(
                f"file names of a set must be plain names or 'sub/name', got {name!r}"
            )
    created = [p for p in reversed(dest.parents) if not p.exists()]
    tmp: Path | None = None
    fresh = False
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        fresh = not dest.exists()
        tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
        mode = _default_mode()
        for name, data in files.items():
            if "/" in name:
                (tmp / name).parent.mkdir(exist_ok=True)
            with open(tmp / name, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp / name, mode)
        if fresh:
            os.chmod(tmp, _dir_mode())
            os.rename(tmp, dest)
        else:
            for name in files:
                sub = (dest / name).parent
                if sub != dest and not sub.exists():
                    sub.mkdir()
                    created.append(sub)  # removed again by _undo (when empty)
                if (dest / name).exists():
                    os.replace(dest / name, _old(tmp, name))
                os.replace(tmp / name, dest / name)
    except BaseException:
        with _signals_deferred():
            _undo(dest, tmp, files, fresh, created)
        raise
    else:
        if tmp is not None and not fresh:
            with _signals_deferred():
                shutil.rmtree(tmp, ignore_errors=True)
    return {name: dest / name for name in files}


def _old(tmp: Path, name: str) -> Path:
    """Where a replaced file waits while a set is moved into place."""
    return tmp / (".old." + name.replace("/", "%"))


def _dir_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o777 & ~umask


def _undo(dest: Path, tmp: Path | None, files, fresh: bool, created: list[Path]) -> None:
    """Put ``dest`` back as it was before :func:`atomic_write_set` (state read from disk)."""
    if tmp is not None:
        if fresh:
            if not tmp.exists() and dest.is_dir():  # the folder was renamed into place
                shutil.rmtree(dest, ignore_errors=True)
        else:
            for name in files:
                new, old = tmp / name, _old(tmp, name)
                if not new.exists() and (dest / name).exists():
                    os.replace(dest / name, new)  # a moved file goes back
                if old.exists():
                    os.replace(old, dest / name)  # the file it replaced returns
        shutil.rmtree(tmp, ignore_errors=True)
    for p in reversed(created):
        try:
            p.rmdir()
        except OSError:
            pass
