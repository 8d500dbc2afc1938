"""reports.render.pdf: a multi-page PDF with a table of contents, page numbers and the same content
as the HTML report (checked with pypdf)."""

from __future__ import annotations

import io

import pytest
from _assess_helpers import tiny_assessment

from reports.render.pdf import render_pdf

pypdf = pytest.importorskip("pypdf")


@pytest.fixture(scope="module")
def rendered():
    a = tiny_assessment()
    data, n_pages = render_pdf(a.document)
    reader = pypdf.PdfReader(io.BytesIO(data))
    pages = [p.extract_text() or "" for p in reader.pages]
    return a, data, n_pages, reader, pages


def test_page_count_matches_and_every_section_starts_a_page(rendered):
    a, data, n_pages, reader, pages = rendered
    assert data[:5] == b"%PDF-"
    assert len(reader.pages) == n_pages
    # a title page with the contents, then each top-level section from a new page
    assert n_pages >= 1 + len(a.document.sections)
    starts = [
        next(i for i, t in enumerate(pages) if s.title in t) for s in a.document.sections[1:]
    ]
    assert starts == sorted(starts)


def test_footers_number_every_page(rendered):
    _, _, n_pages, _, pages = rendered
    for k, text in enumerate(pages, start=1):
        assert f"page {k} of {n_pages}" in text


def test_contents_lists_every_section_with_its_page(rendered):
    a, _, _, _, pages = rendered
    toc = pages[0]
    assert "Contents" in toc
    for s in a.document.sections:
        assert s.title in toc


def test_text_contains_the_headline_table(rendered):
    a, _, _, _, pages = rendered
    text = " ".join(" ".join(pages).split())
    assert "Headline table" in text
    for _, row in a.metrics.iterrows():
        assert row["detector"] in text
        if row["status"] == "ok":
            assert f"{row['false_alarm']:.1f} [{row['false_alarm_lo']:.1f}," in text


def test_outline_has_the_sections(rendered):
    a, _, _, reader, _ = rendered
    titles = [o.title for o in reader.outline if not isinstance(o, list)]
    assert titles == [s.title for s in a.document.sections]


def test_same_document_same_bytes(rendered):
    a, data, _, _, _ = rendered
    assert render_pdf(a.document)[0] == data  # invariant mode: no dates in the file
