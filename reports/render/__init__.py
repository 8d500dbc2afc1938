"""reports.render: an assessment as a report.

The content model (:mod:`.document`: ``Document``, ``Section``, ``Table``, ``Figure``,
``Paragraph``), what each section shows (:mod:`.sections`, one function per section), the
numbers and verdict printed on the terminal too (:mod:`.summary`), the papers' figures
(:mod:`.paper`), and the two renderers that walk the document (:mod:`.html` with the
Jinja2 template in ``templates/``, :mod:`.pdf` with reportlab). The plots themselves live
in :mod:`reports.figures`.
"""

from .document import Document, Figure, Paragraph, Section, Table, format_cell
from .html import render_html
from .paper import paper_figure
from .pdf import render_pdf
from .sections import build_document
from .summary import headline_table, summary_lines

__all__ = [
    "Document",
    "Figure",
    "Paragraph",
    "Section",
    "Table",
    "build_document",
    "format_cell",
    "headline_table",
    "paper_figure",
    "render_html",
    "render_pdf",
    "summary_lines",
]
