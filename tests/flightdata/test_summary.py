"""flightdata.Summary: a str that prints as text and renders as escaped HTML."""

from __future__ import annotations

from flightdata import Summary


def test_summary_is_the_text_it_was_given():
    text = "VARX(na=2)\n  a <b> & c"
    s = Summary(text, title="VARX")
    assert s == text and str(s) == text and repr(s) == text
    assert type(str(s)) is str and s.as_text() == text
    assert s.splitlines() == text.splitlines()


def test_html_is_escaped_and_preformatted():
    s = Summary("x < y & z", title="<t>")
    html = s._repr_html_()
    assert "x &lt; y &amp; z" in html and "<b>&lt;t&gt;</b>" in html
    assert "<pre" in html and "x < y" not in html
