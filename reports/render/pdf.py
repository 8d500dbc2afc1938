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

from reportlab import rl_config
from reportlab.lib import colors
from reportlab.lib.enums import TA_LEFT, TA_RIGHT
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.pdfmetrics import stringWidth
from reportlab.pdfbase.ttfonts import TTFont
from reportlab.pdfgen import canvas as rl_canvas
from reportlab.platypus import (
    BaseDocTemplate,
    CondPageBreak,
    Flowable,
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

from .document import Document, Figure, Section, Table, Timing
from .document import Paragraph as TextBlock
from .html import _NUMBER, png_size, split_interval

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
        "num": ParagraphStyle("num", parent=base, fontSize=7, leading=8.5, alignment=TA_RIGHT),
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


#: Size of an interval's bounds relative to the cell's text (its smaller second line).
_SMALL = 0.82


def _pieces(cell: str) -> list[tuple[list[str], float]]:
    """The lines of a cell as drawn, each as (words, relative size): an interval cell's
    value, then its bounds as one unbreakable word (no-break spaces) at ``_SMALL``."""
    parts = split_interval(cell)
    if parts is None:
        return [(cell.split() or [""], 1.0)]
    return [(parts[0].split() or [""], 1.0), ([parts[1].replace(" ", "\u00a0")], _SMALL)]


def _least(cell: str, font: str, size: float) -> float:
    """Width (points, no padding) of the cell's longest unbreakable word."""
    return max(stringWidth(w, font, size) * k for ws, k in _pieces(cell) for w in ws)


def _want(cell: str, font: str, size: float) -> float:
    """Width (points, no padding) of the cell's longest line, capped at 40 characters."""
    return max(stringWidth(" ".join(ws)[:40], font, size) * k for ws, k in _pieces(cell))


def _columns(tb: Table) -> list[list[str]]:
    ncol = max(1, len(tb.header))
    return [[tb.header[j], *(r[j] for r in tb.rows if j < len(r))] for j in range(ncol)]


def _column_widths(tb: Table, width: float, font: str, size: float) -> list[float]:
    """Column widths (points) that never break a word when the page allows it.

    Each column first gets its longest word (header or cell; an interval's bounds count
    as one word at their smaller size), measured in ``font`` at ``size``; what is left of
    ``width`` goes to the columns whose longest line (capped at 40 characters) needs more.
    """
    pad = 6.0
    cells = _columns(tb)
    least = [max(_least(str(c), font, size) for c in col) + pad for col in cells]
    want = [
        max(max(_want(str(c), font, size) for c in col) + pad, lo) for col, lo in zip(cells, least)
    ]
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
    """The largest font size down to 5 pt at which no word of the table must break."""
    cells = _columns(tb)
    while size > 5.0:
        need = sum(max(_least(str(c), font, size) for c in col) + 6.0 for col in cells)
        if need <= width:
            break
        size -= 0.25
    return size


def _cell_flowable(text: str, num: bool, cell: ParagraphStyle, numst: ParagraphStyle):
    parts = split_interval(text)
    style = numst if num else cell
    if parts is None:
        return Paragraph(escape(text), style)
    small = style.fontSize * _SMALL
    value, bounds = escape(parts[0]), escape(parts[1]).replace(" ", "&nbsp;")
    return Paragraph(
        f'{value}<br/><font size="{small:.2f}" color="#555555">{bounds}</font>', style
    )


def _table(tb: Table, styles: dict[str, ParagraphStyle], width: float) -> list:
    """Caption, table and note: numeric columns right-aligned, intervals on a second,
    smaller line, the header row repeated on every page the table spans; a table of up
    to 25 rows is kept on one page with its caption."""
    cell, head, numst = styles["cell"], styles["head"], styles["num"]
    size = _fitting_size(tb, width, head.fontName, cell.fontSize)
    if size != cell.fontSize:
        cell = ParagraphStyle("cell_small", parent=cell, fontSize=size, leading=size * 1.2)
        head = ParagraphStyle("head_small", parent=head, fontSize=size, leading=size * 1.2)
        numst = ParagraphStyle("num_small", parent=numst, fontSize=size, leading=size * 1.2)
    ncol = len(tb.header)
    num = [
        bool(tb.rows)
        and all(
            split_interval(r[j]) is not None or bool(_NUMBER.match(r[j]))
            for r in tb.rows
            if j < len(r)
        )
        for j in range(ncol)
    ]
    headst = ParagraphStyle("head_num", parent=head, alignment=TA_RIGHT)
    header = [Paragraph(escape(h), headst if n else head) for h, n in zip(tb.header, num)]
    body = [
        [_cell_flowable(c, num[j] if j < ncol else False, cell, numst) for j, c in enumerate(row)]
        for row in tb.rows
    ]
    widths = _column_widths(tb, width, head.fontName, size)
    t = RLTable([header, *body], colWidths=widths, repeatRows=1, hAlign="LEFT")
    t.setStyle(
        TableStyle(
            [
                ("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#AAAAAA")),
                ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#EEEEEE")),
                ("VALIGN", (0, 0), (-1, -1), "TOP"),
                ("VALIGN", (0, 0), (-1, 0), "BOTTOM"),
                ("LEFTPADDING", (0, 0), (-1, -1), 2.5),
                ("RIGHTPADDING", (0, 0), (-1, -1), 2.5),
                ("TOPPADDING", (0, 0), (-1, -1), 1.2),
                ("BOTTOMPADDING", (0, 0), (-1, -1), 1.2),
            ]
        )
    )
    caption = Paragraph(escape(tb.caption), styles["caption"])
    tail = [Paragraph(escape(tb.note), styles["note"])] if tb.note else []
    if len(tb.rows) <= 25:
        return [KeepTogether([caption, t, *tail]), Spacer(1, 6)]
    return [CondPageBreak(30 * mm), caption, t, *tail, Spacer(1, 6)]


class _LiveTable(Flowable):
    """A :class:`Timing` table built when it is laid out, so it includes the time spent
    rendering this PDF up to its page."""

    def __init__(self, timing: Timing, styles, width: float) -> None:
        super().__init__()
        self.timing, self.styles, self.avail = timing, styles, width
        self._parts: list[tuple[Flowable, float]] = []

    def wrap(self, aw: float, ah: float):
        parts = [f for f in _table(self.timing.table(), self.styles, self.avail)]
        flat: list[Flowable] = []
        for f in parts:
            flat.extend(f._content if isinstance(f, KeepTogether) else [f])
        self._parts = [(f, f.wrapOn(self.canv, aw, ah)[1]) for f in flat]
        return aw, sum(h for _f, h in self._parts)

    def draw(self) -> None:
        y = sum(h for _f, h in self._parts)
        for f, h in self._parts:
            y -= h
            f.drawOn(self.canv, 0, y)


def _figure(fig: Figure, styles: dict[str, ParagraphStyle], width: float, height: float):
    """The figure at its natural size (pixels / dpi inches), shrunk to the text width
    and to 70 % of the page height, kept with its caption."""
    w_px, h_px = png_size(fig.png)
    w = min(w_px / fig.dpi * 72.0, width * max(0.1, min(1.0, fig.width)))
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
        elif isinstance(b, Timing):
            story.append(_LiveTable(b, styles, width))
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
    # Streams as binary Flate, without the ASCII85 pass (in pure Python unless reportlab's
    # rl_accel is installed): 0.54 -> 0.32 s CPU on a small report, 18 % smaller file
    a85, rl_config.useA85 = rl_config.useA85, 0
    try:
        rl.multiBuild(story, canvasmaker=_numbered_canvas(font, doc.title[:90]))
    finally:
        rl_config.useA85 = a85
    data = buf.getvalue()
    return data, len(re.findall(rb"/Type\s*/Page(?![s\w])", data))
