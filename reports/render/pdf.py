"""Render a :class:`~reports.render.document.Document` to a multi-page PDF with reportlab platypus.

The same content model as the HTML report: a title page with the table of contents, then
every top-level section on a new page, headings numbered into the PDF outline, tables and
figures in order, and "page k of N" in every footer. Fonts are the DejaVu TrueType files
that matplotlib ships, so any Unicode text from a log prints, and no system package is
needed. ``invariant`` mode keeps the file free of creation dates.
"""

from __future__ import annotations

import io
import os
import re
from xml.sax.saxutils import escape

from reportlab.lib import colors
from reportlab.lib.enums import TA_LEFT
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.lib.utils import ImageReader
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.pdfmetrics import stringWidth
from reportlab.pdfbase.ttfonts import TTFont
from reportlab.pdfgen import canvas as rl_canvas
from reportlab.platypus import (
    BaseDocTemplate,
    CondPageBreak,
    Frame,
    Image,
    KeepTogether,
    PageBreak,
    PageTemplate,
    Paragraph,
    Spacer,
    TableStyle,
)
from reportlab.platypus import Table as RLTable
from reportlab.platypus.tableofcontents import TableOfContents

from .document import Document, Figure, Section, Table
from .document import Paragraph as TextBlock

__all__ = ["render_pdf"]

_FONT, _BOLD = "DejaVuSans", "DejaVuSans-Bold"


def _register_fonts() -> tuple[str, str]:
    """Register DejaVu Sans from matplotlib's data folder; fall back to Helvetica."""
    if _FONT in pdfmetrics.getRegisteredFontNames():
        return _FONT, _BOLD
    try:
        import matplotlib

        folder = os.path.join(matplotlib.get_data_path(), "fonts", "ttf")
        pdfmetrics.registerFont(TTFont(_FONT, os.path.join(folder, "DejaVuSans.ttf")))
        pdfmetrics.registerFont(TTFont(_BOLD, os.path.join(folder, "DejaVuSans-Bold.ttf")))
    except (OSError, ImportError):
        return "Helvetica", "Helvetica-Bold"
    return _FONT, _BOLD


def _styles(font: str, bold: str) -> dict[str, ParagraphStyle]:
    base = ParagraphStyle("body", fontName=font, fontSize=9.5, leading=12.5, alignment=TA_LEFT)
    return {
        "title": ParagraphStyle("title", parent=base, fontName=bold, fontSize=20, leading=26),
        "subtitle": ParagraphStyle("subtitle", parent=base, fontSize=11, leading=15),
        "h1": ParagraphStyle(
            "h1", parent=base, fontName=bold, fontSize=15, leading=19, spaceAfter=6
        ),
        "h2": ParagraphStyle(
            "h2",
            parent=base,
            fontName=bold,
            fontSize=12,
            leading=15,
            spaceBefore=8,
            spaceAfter=4,
        ),
        "h3": ParagraphStyle(
            "h3",
            parent=base,
            fontName=bold,
            fontSize=10.5,
            leading=13,
            spaceBefore=6,
            spaceAfter=3,
        ),
        "body": ParagraphStyle("body2", parent=base, spaceAfter=5),
        "caption": ParagraphStyle(
            "caption", parent=base, fontName=bold, fontSize=8.5, leading=11, spaceAfter=2
        ),
        "note": ParagraphStyle(
            "note", parent=base, fontSize=7.5, leading=9.5, textColor=colors.HexColor("#444444")
        ),
        "cell": ParagraphStyle("cell", parent=base, fontSize=7, leading=8.5),
        "head": ParagraphStyle("head", parent=base, fontName=bold, fontSize=7, leading=8.5),
        "toc1": ParagraphStyle("toc1", parent=base, fontSize=10, leading=14),
        "toc2": ParagraphStyle("toc2", parent=base, fontSize=9, leading=12, leftIndent=14),
        "toc3": ParagraphStyle("toc3", parent=base, fontSize=8, leading=10, leftIndent=28),
    }


class _Heading(Paragraph):
    """A heading paragraph that knows its TOC level and anchor key."""

    def __init__(self, text: str, style: ParagraphStyle, level: int, key: str) -> None:
        super().__init__(escape(text), style)
        self.toc_level, self.toc_key, self.toc_text = level, key, text


class _Doc(BaseDocTemplate):
    def __init__(self, buf: io.BytesIO, **kw) -> None:
        super().__init__(buf, **kw)
        frame = Frame(self.leftMargin, self.bottomMargin, self.width, self.height, id="body")
        self.addPageTemplates([PageTemplate(id="page", frames=[frame])])

    def afterFlowable(self, flowable) -> None:
        if isinstance(flowable, _Heading):
            key = flowable.toc_key
            self.canv.bookmarkPage(key)
            self.canv.addOutlineEntry(flowable.toc_text, key, level=flowable.toc_level)
            if flowable.toc_level <= 1:
                self.notify(
                    "TOCEntry", (flowable.toc_level, escape(flowable.toc_text), self.page, key)
                )


def _numbered_canvas(font: str, footer: str):
    class NumberedCanvas(rl_canvas.Canvas):
        """Draws "page k of N" once the total is known (pages are buffered)."""

        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self._pages: list[dict] = []

        def showPage(self) -> None:
            self._pages.append(dict(self.__dict__))
            self._startPage()

        def save(self) -> None:
            total = len(self._pages)
            for state in self._pages:
                self.__dict__.update(state)
                self.setFont(font, 7.5)
                self.setFillColor(colors.HexColor("#555555"))
                self.drawString(18 * mm, 10 * mm, footer)
                self.drawRightString(
                    A4[0] - 18 * mm, 10 * mm, f"page {self._pageNumber} of {total}"
                )
                super().showPage()
            super().save()

    return NumberedCanvas


def _column_widths(tb: Table, width: float, font: str, size: float) -> list[float]:
    """Column widths (points) that never break a word when the page allows it.

    Each column first gets its longest word (header or cell), measured in ``font`` at
    ``size``; what is left of ``width`` goes to the columns whose longest cell (capped at
    40 characters) needs more.
    """
    ncol = max(1, len(tb.header))
    cells = [[tb.header[j], *(r[j] for r in tb.rows if j < len(r))] for j in range(ncol)]
    pad = 6.0

    def w(text: str) -> float:
        return stringWidth(text, font, size) + pad

    least = [max((w(x) for c in col for x in str(c).split()), default=pad) for col in cells]
    want = [max(max(w(str(c)[:40]) for c in col), lo) for col, lo in zip(cells, least)]
    if sum(least) >= width:
        return [width * lo / sum(least) for lo in least]
    spare = width - sum(least)
    extra = [x - lo for x, lo in zip(want, least)]
    if sum(extra) <= spare:
        grow = [e + (spare - sum(extra)) * x / sum(want) for e, x in zip(extra, want)]
    else:
        grow = [spare * e / sum(extra) for e in extra]
    return [lo + g for lo, g in zip(least, grow)]


def _fitting_size(tb: Table, width: float, font: str, size: float) -> float:
    """The largest font size down to 5.5 pt at which no word of the table must break."""
    while size > 5.5:
        cols = range(max(1, len(tb.header)))
        need = sum(
            max(
                stringWidth(x, font, size) + 6.0
                for c in [tb.header[j], *(r[j] for r in tb.rows if j < len(r))]
                for x in (str(c).split() or [""])
            )
            for j in cols
        )
        if need <= width:
            break
        size -= 0.5
    return size


def _table(tb: Table, styles: dict[str, ParagraphStyle], width: float) -> list:
    cell, head = styles["cell"], styles["head"]
    size = _fitting_size(tb, width, head.fontName, cell.fontSize)
    if size != cell.fontSize:
        cell = ParagraphStyle("cell_small", parent=cell, fontSize=size, leading=size * 1.2)
        head = ParagraphStyle("head_small", parent=head, fontSize=size, leading=size * 1.2)
    header = [Paragraph(escape(h), head) for h in tb.header]
    body = [[Paragraph(escape(c), cell) for c in row] for row in tb.rows]
    widths = _column_widths(tb, width, head.fontName, size)
    t = RLTable([header, *body], colWidths=widths, repeatRows=1, hAlign="LEFT")
    t.setStyle(
        TableStyle(
            [
                ("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#AAAAAA")),
                ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#EEEEEE")),
                ("VALIGN", (0, 0), (-1, -1), "TOP"),
                ("LEFTPADDING", (0, 0), (-1, -1), 2.5),
                ("RIGHTPADDING", (0, 0), (-1, -1), 2.5),
                ("TOPPADDING", (0, 0), (-1, -1), 1.2),
                ("BOTTOMPADDING", (0, 0), (-1, -1), 1.2),
            ]
        )
    )
    out = [Paragraph(escape(tb.caption), styles["caption"]), t]
    if tb.note:
        out.append(Paragraph(escape(tb.note), styles["note"]))
    out.append(Spacer(1, 6))
    return out


def _figure(fig: Figure, styles: dict[str, ParagraphStyle], width: float, height: float):
    reader = ImageReader(io.BytesIO(fig.png))
    w_px, h_px = reader.getSize()
    w = width * max(0.1, min(1.0, fig.width))
    h = w * h_px / w_px
    if h > 0.7 * height:
        h = 0.7 * height
        w = h * w_px / h_px
    img = Image(io.BytesIO(fig.png), width=w, height=h, hAlign="LEFT")
    return KeepTogether([img, Paragraph(escape(fig.caption), styles["note"]), Spacer(1, 6)])


def _section(s: Section, depth: int, styles, width: float, height: float) -> list:
    style = styles["h1" if depth == 1 else "h2" if depth == 2 else "h3"]
    story: list = [PageBreak()] if depth == 1 else [CondPageBreak(40 * mm)]
    story.append(_Heading(s.title, style, depth - 1, s.key))
    for b in s.blocks:
        if isinstance(b, TextBlock):
            story.append(Paragraph(escape(b.text), styles["body"]))
        elif isinstance(b, Table):
            story.extend(_table(b, styles, width))
        elif isinstance(b, Figure):
            story.append(_figure(b, styles, width, height))
        elif isinstance(b, Section):
            story.extend(_section(b, depth + 1, styles, width, height))
    return story


def render_pdf(doc: Document) -> tuple[bytes, int]:
    """Render the document to PDF bytes.

    Parameters
    ----------
    doc : Document
        The report content.

    Returns
    -------
    pdf : bytes
        The PDF file: title page with the table of contents, each top-level section from
        a new page, "page k of N" footers, an outline (bookmarks) of the headings.
    n_pages : int
        Number of pages.
    """
    doc.check()
    font, bold = _register_fonts()
    styles = _styles(font, bold)
    buf = io.BytesIO()
    rl = _Doc(
        buf,
        pagesize=A4,
        leftMargin=18 * mm,
        rightMargin=18 * mm,
        topMargin=16 * mm,
        bottomMargin=18 * mm,
        title=doc.title,
        author="multirotor-fdi",
        creator="multirotor-fdi",
        invariant=1,
    )
    toc = TableOfContents()
    toc.levelStyles = [styles["toc1"], styles["toc2"], styles["toc3"]]
    toc.dotsMinLevel = 0
    story: list = [
        Paragraph(escape(doc.title), styles["title"]),
        Paragraph(escape(doc.subtitle), styles["subtitle"]),
        Spacer(1, 10 * mm),
        Paragraph("Contents", styles["h1"]),
        toc,
    ]
    for s in doc.sections:
        story.extend(_section(s, 1, styles, rl.width, rl.height))
    rl.multiBuild(story, canvasmaker=_numbered_canvas(font, doc.title[:90]))
    data = buf.getvalue()
    return data, len(re.findall(rb"/Type\s*/Page(?![s\w])", data))
