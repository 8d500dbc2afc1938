"""Render a :class:`~reports.render.document.Document` to one self-contained HTML file.

The template (``templates/report.html.j2``) is rendered by Jinja2 with autoescaping on,
because file names, labels and channel names come from user files and logs. Figures are
embedded as base64 PNG ``data:`` URIs; there are no scripts and no external references,
so the file reads offline and prints (each top-level section starts a new page).
"""

from __future__ import annotations

import base64
import re
from pathlib import Path
from typing import Any

import jinja2

from .document import Document, Figure, Paragraph, Section, Table

__all__ = ["render_html"]

_TEMPLATES = Path(__file__).resolve().parent / "templates"
_NUMBER = re.compile(r"^[-+]?[0-9.,]+(e[-+]?[0-9]+)?\s*%?$|^–$")


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=False,
        lstrip_blocks=False,
        keep_trailing_newline=True,
    )


def _block(b: Any) -> dict[str, Any]:
    if isinstance(b, Paragraph):
        return {"kind": "paragraph", "text": b.text}
    if isinstance(b, Table):
        rows = [[{"text": c, "num": bool(_NUMBER.match(c))} for c in r] for r in b.rows]
        return {
            "kind": "table",
            "caption": b.caption,
            "header": list(b.header),
            "rows": rows,
            "note": b.note,
        }
    if isinstance(b, Figure):
        return {
            "kind": "figure",
            "caption": b.caption,
            "width": max(0.1, min(1.0, b.width)),
            "data": base64.b64encode(b.png).decode("ascii"),
        }
    return {"kind": "section", "section": _section(b)}


def _section(s: Section) -> dict[str, Any]:
    return {"key": s.key, "title": s.title, "blocks": [_block(b) for b in s.blocks]}


def render_html(doc: Document) -> str:
    """Render the document to an HTML string.

    Parameters
    ----------
    doc : Document
        The report content.

    Returns
    -------
    str
        A complete HTML5 document, self-contained (figures as ``data:`` URIs, no scripts,
        no external references); every text from the content model is HTML-escaped.
    """
    doc.check()
    template = _environment().get_template("report.html.j2")
    data = {
        "title": doc.title,
        "subtitle": doc.subtitle,
        "sections": [_section(s) for s in doc.sections],
    }
    return template.render(doc=data, toc=doc.toc(max_depth=3))
