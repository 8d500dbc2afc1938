"""The report's figures as PNG bytes: drawn one after another, or over worker processes.

:func:`~.sections.build_document` lays the document out inside :func:`figure_batch`:
each figure a section asks for becomes a :class:`FigureJob` and a placeholder block;
when the layout is done, :func:`draw_all` draws every job (here, or over ``n_jobs``
worker processes of joblib's loky backend, single-threaded as the thread policy of
:mod:`flightdata._threads` says) and the placeholders are replaced by the figures, in
the document's order. The PNG bytes do not depend on where a figure was drawn: the same
function draws it with the same matplotlib settings (the parent's ``rcParams`` changes
are sent to the workers), and the PNG carries no date or software tag.
"""

from __future__ import annotations

import io
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

from .document import Figure, Paragraph, Section

__all__ = [
    "DPI",
    "FigureBatch",
    "FigureJob",
    "current_batch",
    "draw_all",
    "figure_batch",
    "to_png",
]

#: Resolution of the report's figures (pixels per inch of the figure's own size).
#:
#: Choice: 150 dpi. The PDF prints a figure at its natural width (7 in) shrunk to the
#: A4 text width (6.85 in), so 150 dpi gives 153 pixels per printed inch: a 6 pt legend
#: letter is 12-13 pixels high, a 0.7 pt line about 1.5 pixels wide, sharp at 100-200 %
#: zoom and on paper at arm's length (the density of the 150 dpi "ebook" class of PDF
#: output). The HTML shows the figures at 96 CSS px per inch, so 150 dpi is 1.56 device
#: pixels per CSS pixel: sharp on 1.5x screens. 200 dpi drew 1.78 times the pixels for
#: every figure and embedded 1.78 times the data into the PDF, in each of the PDF's
#: layout passes (issue 18: figures were the largest stage of a report).
DPI = 150

#: The figure batch the current :func:`figure_batch` block collects into, if any.
_BATCH: ContextVar[FigureBatch | None] = ContextVar("reports_figure_batch", default=None)


def to_png(fig: Any, dpi: float = DPI) -> bytes:
    """PNG bytes of a figure, drawn at ``dpi`` on an Agg canvas.

    The image is 8-bit RGB: report figures are opaque, and without the alpha channel the
    PDF embeds one image instead of an image and a soft mask. No software or date
    metadata, so identical figures give identical bytes. A pyplot-managed figure is
    closed.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (its own dpi is restored afterwards).
    dpi : float, default=DPI
        Pixels per inch of the figure size.

    Returns
    -------
    bytes
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    before = fig.dpi
    fig.dpi = dpi
    try:
        canvas.draw()
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
    finally:
        fig.dpi = before
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buf, format="png", dpi=(dpi, dpi))
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close(fig)
    return buf.getvalue()


@dataclass(frozen=True)
class FigureJob:
    """One figure to draw: ``plot(*args, **kwargs)`` returns a matplotlib Figure.

    ``plot`` is a module-level function (workers import it by name); the arguments are
    the results objects the figure shows (DataFrames, flights, validation results).
    """

    plot: Callable[..., Any]
    args: tuple = ()
    kwargs: dict[str, Any] = field(default_factory=dict)


def _draw(job: FigureJob, dpi: float) -> tuple[str, Any]:
    """``("png", bytes)``, or ``("error", "Type: message")`` when the plot raises."""
    try:
        return "png", to_png(job.plot(*job.args, **job.kwargs), dpi)
    except Exception as exc:  # one odd flight must not lose the report
        return "error", f"{type(exc).__name__}: {exc}"


def _rc_changes() -> dict[str, Any]:
    """The parent's matplotlib settings that differ from those a fresh process loads."""
    if "matplotlib" not in sys.modules:
        return {}
    import matplotlib as mpl

    skip = {"backend", "backend_fallback", "interactive"}
    out = {}
    for k, v in mpl.rcParams.items():
        if k in skip or k not in mpl.rcParamsOrig:
            continue
        try:
            same = bool(v == mpl.rcParamsOrig[k])
        except Exception:  # values without a truth value
            same = False
        if not same:
            out[k] = v
    return out


def _draw_chunk(jobs: Sequence[FigureJob], dpi: float, rc: dict[str, Any]) -> list:
    """Worker side: draw ``jobs`` with the parent's settings ``rc``."""
    import matplotlib as mpl

    with mpl.rc_context(rc):
        return [_draw(j, dpi) for j in jobs]


def draw_all(jobs: Sequence[FigureJob], *, dpi: float = DPI, n_jobs: int = 1) -> list:
    """Draw every job; the results in job order, the same bytes for any ``n_jobs``.

    Parameters
    ----------
    jobs : sequence of FigureJob
        The figures.
    dpi : float, default=DPI
        Resolution.
    n_jobs : int, default=1
        Worker processes (already resolved, see :func:`flightdata._threads.resolve_jobs`);
        1 draws here.

    Returns
    -------
    list of (str, object)
        Per job ``("png", bytes)`` or ``("error", "Type: message")``.

    Notes
    -----
    Choice: jobs are dealt round-robin into ``3 n_jobs`` chunks (one task per chunk, so
    the settings and the worker call are paid per chunk, not per figure; round-robin,
    because the report lists figures of one kind together and their costs differ).
    """
    jobs = list(jobs)
    if n_jobs <= 1 or len(jobs) <= 1:
        return [_draw(j, dpi) for j in jobs]
    from joblib import Parallel, delayed, parallel_config

    from flightdata._threads import threads

    k = min(len(jobs), 3 * n_jobs)
    chunks = [jobs[i::k] for i in range(k)]
    rc = _rc_changes()
    try:
        with parallel_config(backend="loky", inner_max_num_threads=threads()):
            run = Parallel(n_jobs=min(n_jobs, k))
            drawn = run(delayed(_draw_chunk)(c, dpi, rc) for c in chunks)
    except Exception as exc:  # a worker that died or arguments that do not pickle
        warnings.warn(
            f"drawing the report's figures in {n_jobs} worker processes failed "
            f"({type(exc).__name__}: {exc}); drawing them in this process",
            RuntimeWarning,
            stacklevel=2,
        )
        return [_draw(j, dpi) for j in jobs]
    out: list = [None] * len(jobs)
    for i, part in enumerate(drawn):
        out[i::k] = part
    return out


@dataclass
class FigureBatch:
    """Figures requested while a document is laid out, drawn together by :meth:`run`."""

    n_jobs: int = 1
    dpi: float = DPI
    _pending: list[tuple[Section, int, str, FigureJob]] = field(default_factory=list)

    def request(self, section: Section, caption: str, job: FigureJob) -> None:
        """Reserve the figure's place in ``section`` (a placeholder, replaced by :meth:`run`)."""
        section.add(Paragraph(f"(Figure being drawn: {caption})"))
        self._pending.append((section, len(section.blocks) - 1, caption, job))

    def run(self) -> int:
        """Draw every requested figure into its place; returns how many were requested."""
        pending, self._pending = self._pending, []
        drawn = draw_all([job for *_, job in pending], dpi=self.dpi, n_jobs=self.n_jobs)
        for (section, index, caption, _job), (kind, value) in zip(pending, drawn):
            if kind == "png":
                section.blocks[index] = Figure(value, caption, dpi=self.dpi)
            else:
                section.blocks[index] = Paragraph(f"(Figure not available: {caption}: {value})")
        return len(pending)


def current_batch() -> FigureBatch | None:
    """The batch of the enclosing :func:`figure_batch` block, or None (draw at once)."""
    return _BATCH.get()


@contextmanager
def figure_batch(n_jobs: int = 1, *, dpi: float = DPI) -> Iterator[FigureBatch]:
    """Collect the figures requested inside the block and draw them all when it ends.

    Parameters
    ----------
    n_jobs : int, default=1
        Worker processes for the drawing (1: in this process).
    dpi : float, default=DPI
        Resolution of the PNGs.

    Yields
    ------
    FigureBatch
    """
    batch = FigureBatch(n_jobs=n_jobs, dpi=dpi)
    token = _BATCH.set(batch)
    try:
        yield batch
    finally:
        _BATCH.reset(token)
    batch.run()
