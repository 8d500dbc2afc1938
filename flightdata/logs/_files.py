"""Reading a log file's bytes, with every operating-system failure as a FlightDataError."""

from __future__ import annotations

import errno
from pathlib import Path

from .._errors import FlightDataError

__all__ = ["read_bytes", "unreadable"]

_WHAT_TO_DO = {
    errno.ENOENT: "it does not exist; check the path",
    errno.EACCES: "permission denied; check the file's permissions (or run as its owner)",
    errno.EPERM: "operation not permitted; check the file's permissions",
    errno.EISDIR: "it is a folder, not a file; name a log file inside it",
    errno.ENOTDIR: "a part of the path is not a folder; check the path",
}


def unreadable(path: str | Path, exc: OSError, what: str = "flight log") -> FlightDataError:
    """The project error for an ``OSError`` met while reading ``path``.

    Parameters
    ----------
    path : str or Path
        The file.
    exc : OSError
        What the operating system said.
    what : str, default="flight log"
        How the message names the file (``"CSV file"``, ...).
    """
    hint = _WHAT_TO_DO.get(exc.errno or -1, f"{exc.strerror or exc}; check the file")
    return FlightDataError(f"{what} {str(path)!r} cannot be read: {hint}")


def read_bytes(path: str | Path, what: str = "flight log") -> bytes:
    """The whole file, or :class:`FlightDataError` naming it (missing, folder, no permission)."""
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise unreadable(path, exc, what) from None
