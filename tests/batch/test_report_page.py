"""The batch report's page at scale and with hostile names, in a real headless Chromium:
a synthetic report of 10,000 runs (phong_tools.batch.synthetic) draws one page of 100 table rows
and ten scene sections; ?scene=NAME shows one scene alone; names are text, never markup."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from phong_tools.batch import synthetic
from phong_tools.batch.report import write_all

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _dom(page, tmp_path, query=""):
    assert CHROMIUM is not None, "chromium is not installed: apt-get install chromium (make test does, as root)"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0", "--virtual-time-budget=3000",
           "--dump-dom", page.resolve().as_uri() + query]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    console = [line for line in p.stderr.splitlines() if ":CONSOLE" in line]
    assert not console, "console messages: " + "\n".join(console)
    return p.stdout


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    return synthetic.write(tmp_path_factory.mktemp("big"), 10000)


def test_ten_thousand_runs_draw_one_page_of_each(big, tmp_path):
    dom = _dom(big, tmp_path)
    assert re.search(r'data-drawn-ms="\d+"', dom), "the page did not finish drawing"
    body = dom.split('id="runs-table"')[1].split("</table>")[0]
    notes = body.count('<tr class="note')  # a run's error or note: a row of its own under the run's
    assert body.count("<tr") - notes == 1 + 100  # the header and one page of rows
    report = synthetic.make_report(10000)
    rows = sum(max(1, len(sc["runs"])) for sc in report["scenes"])  # a failed file is one row
    assert f"page 1 of {-(-rows // 100)} ({rows} runs)" in dom
    assert dom.count('class="scene"') == 10
    assert 'loading="lazy"' in dom


def test_one_scene_alone(big, tmp_path):
    dom = _dom(big, tmp_path, "?scene=scene_00003")
    assert dom.count('class="scene"') == 1 and 'id="scene_00003"' in dom
    assert 'id="runs-table"' not in dom  # the overview is not drawn
    missing = _dom(big, tmp_path, "?scene=nope")
    assert "no scene named nope in this report" in missing


def test_names_are_text_not_markup(tmp_path):
    report = synthetic.make_report(24)
    hostile = '</script><img src=x onerror="console.log(1)">&amp;'
    report["scenes"][0]["scene"] = hostile
    report["scenes"][0]["skipped"] = [["<b>bold</b>", "</script>"]]
    (tmp_path / "img").mkdir()
    synthetic.write(tmp_path, 1)  # the placeholder images
    write_all(tmp_path, report)
    dom = _dom(tmp_path / "index.html", tmp_path)
    assert re.search(r'data-drawn-ms="\d+"', dom), "the hostile name broke the page"
    assert "&lt;/script&gt;&lt;img src=x" in dom  # shown as text
    assert "<b>bold</b>" not in dom and "&lt;b&gt;bold&lt;/b&gt;" in dom
