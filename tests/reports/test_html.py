"""reports.render.html: one self-contained HTML file with every section, no external references,
and every text from user files and logs escaped."""

from __future__ import annotations

import base64
import re
from html.parser import HTMLParser

import pandas as pd
import pytest
from _assess_helpers import synth_flight, tiny_assessment

from reports import assess
from reports.render.document import Document, Section
from reports.render.figjobs import DPI
from reports.render.html import render_html

#: The sections of the tiny (chi2 + cusum) report: no paper-comparison sections, because
#: no dataset runs tsnn/tsnn_signal or wavelet_lstm/bp (see test_paper_sections_...).
SECTIONS = ("summary", "caveats", "data", "model", "detectors", "delay", "config")
EVIL_CHANNEL = '<script>alert("x")</script>'
EVIL_FILE = "good_<script>'q\"x"


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


@pytest.fixture(scope="module")
def html() -> str:
    return tiny_assessment().render_html()


def test_every_section_in_order(html):
    ids = re.findall(r'<section id="([a-z]+)">', html)
    assert tuple(ids) == SECTIONS
    p = _Collect()
    p.feed(html)
    h2 = [t for t, _ in p.tags if t == "h2"]
    assert len(h2) == len(SECTIONS) + 1  # + the table of contents
    # the table of contents links to every section
    hrefs = {a.get("href") for t, a in p.tags if t == "a"}
    assert {f"#{s}" for s in SECTIONS} <= hrefs


def test_no_external_references_and_no_scripts(html):
    low = html.lower()
    assert "http:" not in low and "https:" not in low
    assert "<script" not in low
    assert "<link" not in low and "@import" not in low and "url(" not in low
    p = _Collect()
    p.feed(html)
    srcs = [a["src"] for t, a in p.tags if "src" in a]
    assert srcs, "figures are embedded"
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1])
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(not a.get("href", "#").lstrip("#").count(":") for t, a in p.tags if t == "a")


def test_headline_numbers_appear(html):
    a = tiny_assessment()
    row = a.metrics.set_index("detector").loc["chi2"]
    shown = f"{row['false_alarm']:.1f} [{row['false_alarm_lo']:.1f}, {row['false_alarm_hi']:.1f}]"
    assert shown in html


def test_text_is_escaped_by_the_renderer():
    doc = Document('T <b>"x"</b>', "s & t")
    doc.sections.append(
        Section("one", "<i>h</i>")
        .text("<script>alert(1)</script> & co")
        .table(pd.DataFrame({"<th>": ['"q"']}), "<cap>")
    )
    out = render_html(doc)
    assert "<script>" not in out and "<i>h</i>" not in out and '<th>"' not in out
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in out
    assert "&lt;i&gt;h&lt;/i&gt;" in out
    assert "&#34;q&#34;" in out


def test_log_with_script_in_channel_and_file_name_is_escaped(tmp_path):
    from flightdata.logs._tabular import write_csv

    names = ("p", EVIL_CHANNEL, "r")
    folder = tmp_path / "logs"
    write_csv(synth_flight(0, duration_s=6, y_names=names), folder / f"{EVIL_FILE}.csv")
    write_csv(synth_flight(1, duration_s=6, y_names=names), folder / "good_1.csv")
    for i in (0, 1):
        f = synth_flight(10 + i, "cut", duration_s=6, y_names=names)
        write_csv(f, folder / f"cut_{i}.csv")
    cfg = {
        "report": {"figures": False},
        "datasets": {
            "evil": {
                "source": "logs",
                "split": "loo",
                "airborne": False,
                "logs": [
                    {"glob": str(folder / "good_*.csv"), "label": "healthy"},
                    {"glob": str(folder / "cut_*.csv"), "label": "cut"},
                ],
                "windows": {"length_s": 1.0},
                "model": {"na": 1, "nb": 1},
                "detectors": {"chi2": {}},
            }
        },
    }
    out = assess(cfg).render_html()
    assert "<script" not in out.lower()
    assert "&lt;script&gt;alert(&#34;x&#34;)&lt;/script&gt;" in out
    assert "good_&lt;script&gt;&#39;q&#34;x.csv" in out
    assert str(tmp_path) not in out  # no absolute paths


# ---------------------------------------------------------------- look (issue 19)
class _Toc(HTMLParser):
    """The contents as a tree of (number, href) built from the nesting of <ol>/<li>."""

    def __init__(self) -> None:
        super().__init__()
        self.in_nav = False
        self.stack: list[list] = []
        self.root: list = []
        self.item: dict | None = None
        self.grab = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "nav":
            self.in_nav = True
        if not self.in_nav:
            return
        if tag == "ol":
            kids: list = []
            if self.stack:
                self.stack[-1][-1]["kids"] = kids
            else:
                self.root = kids
            self.stack.append(kids)
        elif tag == "li":
            self.stack[-1].append({"num": "", "href": "", "kids": []})
        elif tag == "a":
            self.stack[-1][-1]["href"] = a["href"]
        elif tag == "span":
            self.grab = True

    def handle_endtag(self, tag):
        if tag == "nav":
            self.in_nav = False
        elif tag == "ol" and self.in_nav:
            self.stack.pop()
        elif tag == "span":
            self.grab = False

    def handle_data(self, data):
        if self.grab and self.stack:
            self.stack[-1][-1]["num"] += data


def _check_numbers(items: list, prefix: str) -> int:
    n = 0
    for k, it in enumerate(items, start=1):
        assert it["num"] == f"{prefix}{k}", (it, prefix, k)
        n += 1 + _check_numbers(it["kids"], f"{prefix}{k}.")
    return n


def test_contents_is_nested_and_numbered_like_the_document(html):
    p = _Toc()
    p.feed(html)
    assert [it["href"] for it in p.root] == [f"#{s}" for s in SECTIONS]
    # 1, 2, 2.1, ... numbered by position in their own list, never by a shared counter
    n = _check_numbers(p.root, "")
    doc = tiny_assessment().document
    assert n == len(doc.toc(max_depth=3))
    # the headings carry the same numbers
    from reports.render.html import section_numbers

    nums = section_numbers(doc)
    for key in ("data", "detectors"):
        assert f'<section id="{key}">\n<h2><span class="num">{nums[key]}</span>' in html


def test_interval_cells_are_right_aligned_with_the_bounds_on_a_second_line(html):
    m = re.search(r'<td class="num">([0-9.]+)<small>(\[[0-9.]+, [0-9.]+\])</small></td>', html)
    assert m is not None
    a = tiny_assessment()
    row = a.metrics.iloc[0]
    key = "accuracy" if row["accuracy"] == row["accuracy"] else "detection"
    cell = f'<td class="num">{row[key]:.1f}'
    assert cell in html
    assert '<th class="num">windows</th>' in html  # numeric header aligned with its column


def test_confusion_matrix_appears_once_as_a_figure(html):
    a = tiny_assessment()
    run = a.datasets[0].runs[0]
    assert f"Confusion matrix of {run.name}" in html
    assert html.count(f"Confusion matrix of {run.name} on") == 2  # alt text + caption
    assert "<caption>Confusion matrix" not in html  # never also as a table


def test_timing_table_lists_the_report_stage():
    a = tiny_assessment()
    out = a.render_html()
    assert "report: figures and tables" in out
    assert a.timing["report: figures and tables"] > 0


def test_figures_are_shown_at_their_natural_size(html):
    from reports.render.html import png_size

    for m in re.finditer(r'style="width: ([0-9]+)px;" src="data:image/png;base64,([^"]+)"', html):
        w_px, _ = png_size(base64.b64decode(m.group(2)))
        assert int(m.group(1)) == round(w_px * 96 / DPI)


def test_paper_sections_appear_only_when_their_detectors_ran():
    """The ablation section is in the document exactly when tsnn and tsnn_signal ran,
    and shows both rows; the wavelet section (no wavelet_lstm/bp here) stays out."""
    from _assess_helpers import tiny_config

    net = {"hidden": 2, "max_lag": 2, "cross_fit": False, "n_restarts": 1, "max_iter": 5}
    a = assess(tiny_config(0, tsnn=net, tsnn_signal=net))
    ids = [s.key for s in a.document.sections]
    assert "ablation" in ids and "wavelet" not in ids
    assert set(a.tables["ablation/tiny"]["network"]) == {"tsnn", "tsnn_signal"}
    assert "ablation" not in [s.key for s in tiny_assessment().document.sections]
