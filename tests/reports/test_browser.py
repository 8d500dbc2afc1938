"""The HTML report in a browser: its contents links resolve (pure Python, always runs),
and headless Chromium renders it without console errors (skipped without Chromium)."""

from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser

import pytest
from _assess_helpers import tiny_assessment

CHROMIUM = next((p for p in ("/usr/bin/chromium", shutil.which("chromium") or "",
                             shutil.which("chromium-browser") or "") if p and
                 shutil.os.path.exists(p)), None)  # fmt: skip
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


class _Anchors(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.hrefs: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and "href" in a:
            self.hrefs.append(a["href"])


@pytest.fixture(scope="module")
def report_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("browser") / "report.html"
    path.write_text(tiny_assessment().render_html(), encoding="utf-8")
    return path


def test_every_contents_link_has_its_target(report_file):
    p = _Anchors()
    p.feed(report_file.read_text(encoding="utf-8"))
    internal = [h for h in p.hrefs if h.startswith("#")]
    assert len(internal) >= 7  # at least the seven top-level sections
    missing = [h for h in internal if h[1:] not in p.ids]
    assert missing == []
    assert all(h.startswith("#") for h in p.hrefs)  # no link leaves the file


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium not installed (apt-get install chromium)")
def test_renders_in_headless_chromium_without_console_errors(report_file, tmp_path):
    cmd = [
        CHROMIUM,
        *FLAGS,
        f"--user-data-dir={tmp_path / 'profile'}",
        "--enable-logging=stderr",
        "--v=0",
        "--dump-dom",
        report_file.as_uri(),
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    dom = out.stdout
    # the browser parsed the whole document: every section and figure is in its DOM
    for key in ("summary", "data", "model", "detectors", "config"):
        assert f'id="{key}"' in dom
    assert dom.count("<img") == report_file.read_text(encoding="utf-8").count("<img")
    console = [ln for ln in out.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    errors = [ln for ln in console if re.search(r"error|uncaught|failed", ln, re.I)]
    assert errors == []
    bad_load = [ln for ln in out.stderr.splitlines() if "Not allowed to load" in ln]
    assert bad_load == []
