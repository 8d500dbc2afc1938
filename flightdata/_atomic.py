"""Atomic file writes: a temporary file in the destination folder, then ``os.replace``.

Every file multirotor-fdi writes (flights, models, reports, figures, tables) goes through
here, so a failed or interrupted run never leaves a half-written file behind, and the
file gets the permissions an ordinary ``open(path, "w")`` would give (``0o666 & ~umask``),
not the private 0600 of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write"]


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
