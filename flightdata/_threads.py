"""The toolkit's one thread policy: numerical kernels single-threaded, parallelism from processes.

NumPy's and SciPy's OpenBLAS pools (and torch's intra-op pool) start as many threads as
there are cores. The toolkit's matrices are small (a 596 x 596 Cholesky in ``trainbr``,
a few hundred regressor columns in a VARX), so on a 2-core machine two pools fighting
over the cores, or over a core another process uses, cost far more than they give
(issue 18: 131 s of a 150 s assessment in oversubscribed ``_cholesky``). Hence one
rule: the ``fdi`` command line and :func:`reports.assess` run inside
:func:`thread_limits`, which limits every BLAS/OpenMP pool (``threadpoolctl``) and torch
to :func:`threads` threads (1 unless ``FDI_THREADS`` says otherwise), and the work is
spread over processes instead (``n_jobs`` of an assessment, each worker single-threaded).

One thread also makes the learned detectors' float reductions ordered, so the same seed
gives the same numbers on any machine.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["ENV", "resolve_jobs", "thread_limits", "threads"]

#: The environment variable that overrides the threads per process (default 1).
ENV = "FDI_THREADS"


def threads(n: int | None = None) -> int:
    """Threads per process for the numerical kernels.

    Parameters
    ----------
    n : int, optional
        An explicit count; default ``$FDI_THREADS``, else 1.

    Returns
    -------
    int
        At least 1.

    Raises
    ------
    ConfigError
        If ``n`` or ``$FDI_THREADS`` is not a positive integer.
    """
    from ._errors import ConfigError

    source = "threads"
    if n is None:
        raw = os.environ.get(ENV, "").strip()
        if not raw:
            return 1
        source = f"environment variable {ENV}"
        try:
            n = int(raw)
        except ValueError:
            raise ConfigError(
                f"{source} must be a positive integer (threads per process), got {raw!r}; "
                f"unset it for one thread"
            ) from None
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"{source} must be a positive integer, got {n!r}")
    return n


def resolve_jobs(n_jobs: int | None, key: str = "n_jobs") -> int:
    """Worker processes for ``n_jobs``: a positive count, or -1 for one per core.

    Parameters
    ----------
    n_jobs : int or None
        None or 1: no worker process (everything in this one); -1: ``os.cpu_count()``.
    key : str
        Name of the setting, for the error message.

    Raises
    ------
    ConfigError
        For 0, a count below -1, or a non-integer.
    """
    from ._errors import ConfigError

    if n_jobs is None:
        return 1
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0 or n_jobs < -1:
        raise ConfigError(
            f"{key} must be a positive number of worker processes or -1 (one per core), "
            f"got {n_jobs!r}"
        )
    return _cores() if n_jobs == -1 else n_jobs


def _cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


@contextmanager
def thread_limits(n: int | None = None, *, torch: bool = False) -> Iterator[int]:
    """Run the block with every BLAS/OpenMP pool and torch limited to ``n`` threads.

    Parameters
    ----------
    n : int, optional
        Threads per pool; default :func:`threads` (``$FDI_THREADS``, else 1).
    torch : bool, default=False
        Import torch if it is not imported yet (it is limited whenever it is).

    Yields
    ------
    int
        The thread count in force.

    Notes
    -----
    ``threadpoolctl`` limits the libraries loaded when the block starts; torch's own
    count is set and restored. Both are process-wide, so the block should enclose a
    whole job (a command, an assessment), not one small kernel.

    Examples
    --------
    >>> import numpy as np
    >>> with thread_limits() as n:
    ...     x = np.linalg.cholesky(np.eye(3))
    >>> n
    1
    """
    from threadpoolctl import threadpool_limits

    n = threads(n)
    if torch:
        import torch as _torch  # noqa: F401  (imported so its pool is limited too)
    mod = sys.modules.get("torch")
    before = mod.get_num_threads() if mod is not None else None
    with threadpool_limits(limits=n):
        if mod is not None:
            mod.set_num_threads(n)
        try:
            yield n
        finally:
            if mod is not None and before is not None:
                mod.set_num_threads(before)
