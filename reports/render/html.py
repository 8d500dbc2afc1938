"""Render a :class:`~reports.render.document.Document` to one self-contained HTML file.

The template (``templates/report.html.j2``) is rendered by Jinja2 with autoescaping on,
because file names, labels and channel names come from user files and logs. Figures are
embedded as base64 PNG ``data:`` URIs at their natural size (drawn at ``Figure.dpi``,
shown at 96 CSS px per inch, never wider than the text); there are no scripts and no
external references, so the file reads offline and prints (each top-level section starts
a new page). Sections are numbered (1, 1.1, 1.1.1) in the headings and in the nested
contents list.
"""

from __future__ import annotations

import base64
import re
import struct
from pathlib import Path
from typing import Any

import jinja2

from .document import Document, Figure, Paragraph, Section, Table, Timing

__all__ = ["png_size", "render_html", "section_numbers", "split_interval"]

_TEMPLATES = Path(__file__).resolve().parent / "templates"
_NUMBER = re.compile(r"^[-+]?[0-9.,]+(e[-+]?[0-9]+)?\s*%?$|^–$|^[0-9]+ of [0-9]+$")
_INTERVAL = re.compile(r"^([-+]?[0-9.]+) (\[[-+0-9.]+, [-+0-9.]+\])(.*)$")


def split_interval(cell: str) -> tuple[str, str] | None:
    """``"91.7 [83.0, 96.1]"`` -> ``("91.7", "[83.0, 96.1]")``; None when not an interval.

    A suffix such as ``" (det.)"`` stays with the value. Both renderers show the interval
    in a smaller second line, so a rate column stays narrow.

    Examples
    --------
    >>> split_interval("91.7 [83.0, 96.1] (det.)")
    ('91.7 (det.)', '[83.0, 96.1]')
    >>> split_interval("tsnn") is None
    True
    """
    m = _INTERVAL.match(cell)
    if m is None:
        return None
    return m.group(1) + m.group(3), m.group(2)


def png_size(png: bytes) -> tuple[int, int]:
    """Width and height in pixels from a PNG's IHDR chunk."""
    w, h = struct.unpack(">II", png[16:24])
    return int(w), int(h)


def section_numbers(doc: Document, max_depth: int = 3) -> dict[str, str]:
    """Outline numbers by section key: ``{"summary": "1", "data-mambo": "2.1", ...}``."""
    out: dict[str, str] = {}

    def rec(secs: list[Section], prefix: str, depth: int) -> None:
        for k, s in enumerate(secs, start=1):
            num = f"{prefix}{k}"
            out[s.key] = num
            if depth < max_depth:
                rec([b for b in s.blocks if isinstance(b, Section)], num + ".", depth + 1)

    rec(doc.sections, "", 1)
    return out


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=False,
        lstrip_blocks=False,
        keep_trailing_newline=True,
    )


def _cell(text: str) -> dict[str, Any]:
    parts = split_interval(text)
    if parts is not None:
        return {"text": parts[0], "sub": parts[1], "num": True}
    return {"text": text, "sub": "", "num": bool(_NUMBER.match(text))}


def _block(b: Any, numbers: dict[str, str]) -> dict[str, Any]:
    if isinstance(b, Paragraph):
        return {"kind": "paragraph", "text": b.text}
    if isinstance(b, Timing):
        b = b.table()
    if isinstance(b, Table):
        rows = [[_cell(c) for c in r] for r in b.rows]
        num_cols = [
            bool(rows) and all(r[j]["num"] for r in rows if j < len(r))
            for j in range(len(b.header))
        ]
        return {
            "kind": "table",
            "caption": b.caption,
            "header": [{"text": h, "num": n} for h, n in zip(b.header, num_cols)],
            "rows": rows,
            "note": b.note,
        }
    if isinstance(b, Figure):
        w_px, _h = png_size(b.png)
        return {
            "kind": "figure",
            "caption": b.caption,
            "css_width": round(w_px * 96.0 / b.dpi * max(0.1, min(1.0, b.width))),
            "data": base64.b64encode(b.png).decode("ascii"),
        }
    return {"kind": "section", "section": _section(b, numbers)}


def _section(s: Section, numbers: dict[str, str]) -> dict[str, Any]:
    return {
        "key": s.key,
        "title": s.title,
        "number": numbers.get(s.key, ""),
        "blocks": [_block(b, numbers) for b in s.blocks],
    }


def _toc(doc: Document, numbers: dict[str, str], max_depth: int) -> list[dict[str, Any]]:
    def rec(secs: list[Section], depth: int) -> list[dict[str, Any]]:
        return [
            {
                "key": s.key,
                "title": s.title,
                "number": numbers[s.key],
                "children": rec([b for b in s.blocks if isinstance(b, Section)], depth + 1)
                if depth < max_depth
                else [],
            }
            for s in secs
        ]

    return rec(doc.sections, 1)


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
        The contents is one nested ``<ol>`` per level, numbered like the headings.
    """
    doc.check()
    numbers = section_numbers(doc, max_depth=6)
    template = _environment().get_template("report.html.j2")
    data = {
        "title": doc.title,
        "subtitle": doc.subtitle,
        "sections": [_section(s, numbers) for s in doc.sections],
    }
    return template.render(doc=data, toc=_toc(doc, numbers, max_depth=3))
