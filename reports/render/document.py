"""The one content model of a report, which both the HTML and the PDF renderer consume.

A :class:`Document` is an ordered list of :class:`Section` objects; each section holds
blocks in order: :class:`Paragraph`, :class:`Table` (from a pandas DataFrame, cells
formatted once here), :class:`Figure` (PNG bytes) and sub-sections. Renderers only walk
this tree; no section is written twice, because its content exists in one place only.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from flightdata import ConfigError

__all__ = ["Document", "Figure", "Paragraph", "Section", "Table", "Timing", "format_cell"]


def format_cell(value: object, digits: int = 4) -> str:
    """Format one table cell: numbers to ``digits`` significant figures, NaN as an en dash."""
    if value is None:
        return "–"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return "–"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
            return f"{v:.{digits - 1}e}"
        return f"{v:.{digits}g}"
    return str(value)


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of plain text (renderers escape it)."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table with a caption; cells are strings, formatted once.

    Attributes
    ----------
    caption : str
        Shown above the table.
    header : tuple of str
        Column headings.
    rows : tuple of tuple of str
        Formatted cells, row by row.
    note : str
        Optional text below the table.
    """

    caption: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""

    @classmethod
    def from_frame(
        cls, frame: pd.DataFrame, caption: str, *, note: str = "", index: bool = False
    ) -> Table:
        """Build a table from a DataFrame (the index becomes the first column if ``index``)."""
        df = frame.reset_index() if index else frame
        header = tuple(str(c) for c in df.columns)
        rows = tuple(tuple(format_cell(v) for v in row) for row in df.itertuples(index=False))
        return cls(caption, header, rows, note)


@dataclass(frozen=True)
class Figure:
    """A figure as PNG bytes with a caption.

    ``width`` caps the share of the text width; ``dpi`` is the resolution the PNG was
    drawn at, so renderers show it at its natural size (pixels / dpi inches), never
    wider than the text.
    """

    png: bytes
    caption: str
    width: float = 1.0
    dpi: float = 200.0


@dataclass(frozen=True)
class Timing:
    """The wall time per stage, read when the table is drawn (not when it is laid out).

    ``clock`` is an object with ``snapshot() -> [(stage, seconds), ...]`` (the
    assessment's :class:`~reports.assessment.progress.Clock`): the stages that finished,
    then those still running up to the moment of drawing, so the last page includes the
    report's own figures and the writing of the file being drawn.
    """

    caption: str
    clock: object

    def table(self) -> Table:
        """The table as it stands now."""
        rows = self.clock.snapshot()  # type: ignore[attr-defined]
        frame = pd.DataFrame(
            [{"stage": k, "seconds": round(float(v), 3)} for k, v in rows],
            columns=["stage", "seconds"],
        )
        return Table.from_frame(frame, self.caption)


Block = Paragraph | Table | Figure | Timing


@dataclass
class Section:
    """A titled part of the report.

    Attributes
    ----------
    key : str
        Unique identifier (HTML anchor), letters, digits and hyphens.
    title : str
        Heading text.
    blocks : list
        Paragraphs, tables, figures and sub-sections, in order.
    """

    key: str
    title: str
    blocks: list[Block | Section] = field(default_factory=list)

    def add(self, *blocks: Block | Section) -> Section:
        """Append blocks; returns ``self``."""
        self.blocks.extend(blocks)
        return self

    def text(self, text: str) -> Section:
        """Append a paragraph."""
        return self.add(Paragraph(text))

    def table(self, frame: pd.DataFrame, caption: str, *, note: str = "", index: bool = False):
        """Append a DataFrame as a table."""
        return self.add(Table.from_frame(frame, caption, note=note, index=index))

    def figure(
        self, png: bytes | None, caption: str, width: float = 1.0, dpi: float = 200.0
    ) -> Section:
        """Append a figure (a ``None`` png is skipped, with a paragraph saying so)."""
        if png is None:
            return self.text(f"(Figure not available: {caption})")
        return self.add(Figure(png, caption, width, dpi))

    def subsection(self, key: str, title: str) -> Section:
        """Create, append and return a sub-section."""
        sub = Section(f"{self.key}-{key}", title)
        self.blocks.append(sub)
        return sub


@dataclass
class Document:
    """The whole report: title, subtitle and ordered top-level sections."""

    title: str
    subtitle: str
    sections: list[Section] = field(default_factory=list)

    def walk(self) -> Iterator[tuple[int, Section]]:
        """Every section with its depth (1 for top level), in reading order."""

        def rec(secs: Sequence[Section], depth: int) -> Iterator[tuple[int, Section]]:
            for s in secs:
                yield depth, s
                yield from rec([b for b in s.blocks if isinstance(b, Section)], depth + 1)

        yield from rec(self.sections, 1)

    def check(self) -> Document:
        """Raise if two sections share a key (a section written twice)."""
        seen: set[str] = set()
        for _, s in self.walk():
            if s.key in seen:
                raise ConfigError(
                    f"report section key {s.key!r} appears twice; dataset and detector "
                    "names must be unique"
                )
            seen.add(s.key)
        return self

    def toc(self, max_depth: int = 2) -> list[tuple[int, str, str]]:
        """Table of contents: (depth, title, key) for sections down to ``max_depth``."""
        return [(d, s.title, s.key) for d, s in self.walk() if d <= max_depth]

    def plain_text(self) -> str:
        """All headings, paragraphs and table cells as text (for checks and search)."""
        out = [self.title, self.subtitle]
        for _, s in self.walk():
            out.append(s.title)
            for b in s.blocks:
                if isinstance(b, Paragraph):
                    out.append(b.text)
                elif isinstance(b, Table):
                    out.append(b.caption)
                    out.append(" | ".join(b.header))
                    out.extend(" | ".join(r) for r in b.rows)
                elif isinstance(b, Figure | Timing):
                    out.append(b.caption)
        return "\n".join(out)
