"""Progress and timing of an assessment: the wall-time clock per stage, the progress the
CLI draws (a fixed-total bar on a terminal, plain lines elsewhere), and the
one-torch-thread rule that keeps learned detectors reproducible.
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
    """Wall time per stage, and progress reporting (a bar or plain lines in the CLI).

    Parameters
    ----------
    progress : callable, optional
        ``progress(stage, done, total)``, called by :meth:`tick`. When it also has a
        ``plan(n_stages)`` method, :meth:`plan` announces the number of stages up front,
        so a bar's total is fixed before work starts.

    Attributes
    ----------
    seconds : dict of str to float
        Wall seconds of each finished stage (summed over repeats).
    running : dict of str to float
        ``time.perf_counter()`` at the start of each stage still running (a report can
        show the stage writing it, up to the moment the table is drawn).
    """

    def __init__(self, progress: Progress | None = None) -> None:
        self.seconds: dict[str, float] = {}
        self.running: dict[str, float] = {}
        self.progress = progress

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Add the wall time of the ``with`` block to ``seconds[name]``."""
        t0 = time.perf_counter()
        self.running[name] = t0
        try:
            yield
        finally:
            self.running.pop(name, None)
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0

    def plan(self, n_stages: int) -> None:
        """Announce how many stages the run has (each stage ends with a tick done == total)."""
        plan = getattr(self.progress, "plan", None)
        if plan is not None:
            plan(int(n_stages))

    def tick(self, stage: str, done: int, total: int) -> None:
        """Report ``done`` of ``total`` steps of ``stage``."""
        if self.progress is not None:
            self.progress(stage, done, total)

    def snapshot(self) -> list[tuple[str, float]]:
        """(stage, seconds) of every finished stage, then every running stage up to now."""
        now = time.perf_counter()
        out = list(self.seconds.items())
        out += [(name, now - t0) for name, t0 in self.running.items() if name not in self.seconds]
        return out


class TqdmProgress:
    """A ``progress`` callback for :func:`assess`: a tqdm bar on a terminal, one plain line
    per finished stage otherwise.

    The run announces its stages up front (:meth:`plan`: one per dataset load, model
    identification and detector run, one for the report's figures and tables, plus
    ``extra`` stages of the caller such as writing the files), so the bar's total is fixed
    from the start; a detector's folds advance its stage in fractions. When ``file`` is not
    a terminal (a pipe, a log file), nothing is rewritten with ``\\r``: each finished
    stage prints ``[k/N] stage: s`` and the run's elapsed time.

    Parameters
    ----------
    disable : bool, default=False
        Draw nothing (for ``--quiet``).
    file : text stream, optional
        Where the bar or lines go; default ``sys.stderr``.
    extra : int, default=0
        Stages the caller adds after :func:`assess` returns (``fdi assess`` adds one:
        writing HTML, PDF and JSON).
    tty : bool, optional
        Force bar (True) or plain lines (False); default ``file.isatty()``.
    """

    def __init__(
        self, *, disable: bool = False, file: Any = None, extra: int = 0, tty: bool | None = None
    ) -> None:
        self.disable = disable
        self.file = file
        self.extra = int(extra)
        self._tty = tty
        self._bar: Any = None
        self._total = 0
        self._finished = 0
        self._current: tuple[str, float] | None = None
        self._t0 = time.perf_counter()

    def _stream(self) -> Any:
        import sys

        return self.file if self.file is not None else sys.stderr

    def _is_tty(self) -> bool:
        if self._tty is not None:
            return self._tty
        isatty = getattr(self._stream(), "isatty", None)
        return bool(isatty and isatty())

    def plan(self, n_stages: int) -> None:
        """Fix the total: ``n_stages`` of the run plus ``extra``."""
        self._total = int(n_stages) + self.extra
        if self._bar is not None:
            self._bar.total = self._total
            self._bar.refresh()

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self.disable:
            return
        now = time.perf_counter()
        if self._current is None or self._current[0] != stage:
            self._current = (stage, now)
        frac = min(1.0, done / total) if total > 0 else 1.0
        finished = frac >= 1.0
        if self._is_tty() and not finished:
            self._draw_bar(stage, self._finished + frac)
        if finished:
            self._finished += 1
            started = self._current[1]
            self._current = None
            if self._is_tty():
                self._draw_bar(stage, float(self._finished))
            else:
                n = max(self._total, self._finished)
                print(
                    f"[{self._finished}/{n}] {stage}: {now - started:.1f} s "
                    f"(elapsed {now - self._t0:.0f} s)",
                    file=self._stream(),
                    flush=True,
                )

    def _draw_bar(self, stage: str, n: float) -> None:
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(
                total=max(self._total, 1),
                file=self._stream(),
                dynamic_ncols=True,
                bar_format="{l_bar}{bar}| stage {postfix} [{elapsed}<{remaining}]",
            )
        bar = self._bar
        bar.total = max(self._total, self._finished, 1)
        bar.set_description_str(stage, refresh=False)
        bar.set_postfix_str(f"{min(self._finished + 1, bar.total)}/{bar.total}", refresh=False)
        bar.n = round(n, 3)
        bar.refresh()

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
