"""Progress and timing of an assessment: the wall-time clock per stage, the tqdm bar the
CLI draws, and the one-torch-thread rule that keeps learned detectors reproducible.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["Clock", "Progress", "TqdmProgress", "one_torch_thread"]

#: Progress callback: ``progress(stage, done, total)``.
Progress = Callable[[str, int, int], None]


class Clock:
    """Wall time per stage, and progress reporting (tqdm bars in the CLI).

    Parameters
    ----------
    progress : callable, optional
        ``progress(stage, done, total)``, called by :meth:`tick`.
    """

    def __init__(self, progress: Progress | None = None) -> None:
        self.seconds: dict[str, float] = {}
        self.progress = progress

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Add the wall time of the ``with`` block to ``seconds[name]``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0

    def tick(self, stage: str, done: int, total: int) -> None:
        """Report ``done`` of ``total`` steps of ``stage``."""
        if self.progress is not None:
            self.progress(stage, done, total)


class TqdmProgress:
    """A ``progress`` callback for :func:`assess` that draws one tqdm bar for the run.

    Every stage (loading, identification, each detector's folds) adds its steps to the
    bar's total when it starts; the bar's label names the stage running now, and tqdm
    shows elapsed and remaining time.

    Parameters
    ----------
    disable : bool, default=False
        Draw nothing (for ``--quiet``).
    file : text stream, optional
        Where the bar goes; default ``sys.stderr``.
    """

    def __init__(self, *, disable: bool = False, file: Any = None) -> None:
        self.disable = disable
        self.file = file
        self._bar: Any = None
        self._done: dict[str, int] = {}

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self.disable:
            return
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(
                total=0,
                file=self.file,
                dynamic_ncols=True,
                bar_format="{desc} | {n_fmt}/{total_fmt} steps done [{elapsed}]",
            )
        bar = self._bar
        if stage not in self._done:
            self._done[stage] = 0
            bar.total += total
        bar.set_description_str(stage, refresh=False)
        bar.update(max(0, done - self._done[stage]))
        self._done[stage] = max(done, self._done[stage])

    def close(self) -> None:
        """Close the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def one_torch_thread() -> None:
    """One torch thread: the learned detectors' numbers then do not depend on the core
    count (float reductions are ordered), so the same seed gives the same report on any
    machine; the networks are small, so little speed is lost."""
    import torch

    torch.set_num_threads(1)
