"""`python -m studio report`: one self-contained HTML file, opened in Debian's chromium.

The report is made once per module from the CLI (real planner trials, few of them) and
opened through Playwright with ``executable_path`` (never a downloaded browser); every
request the page makes is recorded, so a script or style fetched from the network fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

from studio.design.geometry import Layout
from studio.evaluate.report import SECTIONS, build_report, render_html
from studio.store import Store

CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[1]
LAYOUTS = ("8,9,10", "3,9,17", "15,16,17")
TRIALS = 5


def studio(sessions: Path, *args, timeout=600):
    env = dict(os.environ, STUDIO_SESSIONS=str(sessions))
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return tmp_path_factory.mktemp("report-sessions")


@pytest.fixture(scope="module")
def report(sessions, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "report.html"
    args = ["report", "--trials", str(TRIALS), "--costmap-trials", "1", "--out", str(out),
            "--json"]
    for x in LAYOUTS:
        args += ["--layout", x]
    p = studio(sessions, *args)
    assert p.returncode == 0, p.stderr
    return out, json.loads(p.stdout)


class _Refs(HTMLParser):
    """Every src/href attribute and every <h2>/<h3> heading text of a page."""

    def __init__(self):
        super().__init__()
        self.refs: list[str] = []
        self.ids: list[str] = []
        self.headings: list[str] = []
        self._in_heading = False

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("src", "href", "xlink:href", "action", "data") and v:
                self.refs.append(v)
            if k == "id":
                self.ids.append(v)
        self._in_heading = tag in ("h2", "h3")

    def handle_data(self, data):
        if self._in_heading and data.strip():
            self.headings.append(data.strip())

    def handle_endtag(self, tag):
        if tag in ("h2", "h3"):
            self._in_heading = False


def test_the_report_is_one_small_file_that_loads_nothing_from_a_url(report):
    out, payload = report
    text = out.read_text(encoding="utf-8")
    size = out.stat().st_size
    assert size == payload["bytes"] and size < 5_000_000
    refs = _Refs()
    refs.feed(text)
    assert refs.refs and all(r.startswith("#") for r in refs.refs), refs.refs
    for s in SECTIONS:
        assert s in refs.ids
    from plotly.offline import get_plotlyjs

    assert text.count(get_plotlyjs()[:2000]) == 1          # plotly's script, embedded once
    assert payload["design"]["name"] == "method-three" and payload["trials"] == TRIALS
    assert [x["layout"] for x in payload["layouts"]] == [[8, 9, 10], [3, 9, 17], [15, 16, 17]]
    assert payload["comparison"]["friedman"]["p"] is not None
    assert len(payload["comparison"]["wilcoxon"]) == 3


def test_every_layout_card_shows_time_neck_and_reach(report):
    out, payload = report
    text = out.read_text(encoding="utf-8")
    assert text.count('<p class="measures">') == len(LAYOUTS)
    assert "neck pitch / yaw (degrees)" in text and "reach excess (of arm length)" in text
    neck = [x["measures"]["neck_excess_deg"] for x in payload["layouts"]]
    assert neck[0] == 0.0 and neck[2] > 0          # 15,16,17: the bottom row bends the neck
    for x in payload["layouts"]:
        assert f"neck excess <b>{x['measures']['neck_excess_deg']:.1f}</b> degrees" in text


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="Debian's chromium is not installed")
def test_the_report_opens_in_chromium_without_errors_and_shows_every_section(browser, report):
    out, _payload = report
    errors: list[str] = []
    requests: list[str] = []
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(out.resolve().as_uri())
        page.wait_for_selector("#boxplot-figure .main-svg", timeout=60_000)
        page.wait_for_selector("#costmap-figure .main-svg", timeout=60_000)
        headings = page.locator("section > h2").all_inner_texts()
        assert headings == ["Summary", "Layouts", "Comparison", "Box plots", "Cost map",
                            "Design", "People", "How it was computed"]
        for s in SECTIONS:
            assert page.locator(f"section#{s}").is_visible()
        # Each layout drawn on the canvas: a grid of 18 cells and its three buttons.
        assert page.locator("#layouts svg.canvas").count() == len(LAYOUTS)
        first = page.locator("#layout-1 svg.canvas")
        assert first.locator("rect.button").count() == 3
        assert first.locator("text.cellno").count() == 18
        labels = first.locator("text.bf").all_text_contents()
        assert len(labels) == 3 and all(t.startswith("F ") for t in labels)
        # One box per layout, one heatmap cell per grid cell (plotly drew them).
        assert page.locator("#boxplot-figure g.trace.boxes").count() == len(LAYOUTS)
        assert page.locator("#costmap-figure .hm").count() == 1 or \
            page.locator("#costmap-figure image").count() == 1
        table = page.locator("#comparison table.pairs").inner_text()
        assert "3,9,17" in table and "15,16,17" in table
        assert "Friedman" in page.locator("#comparison").inner_text()
        prov = page.locator("#provenance").inner_text()
        for word in ("planner", f"{TRIALS} (trial seeds 0-{TRIALS - 1})", "mujoco", "cores"):
            assert word in prov
        assert "method-three" in page.locator("#design").inner_text()
        assert "the model as built" in page.locator("#people").inner_text()
        page.wait_for_timeout(300)      # let any late script error surface
    finally:
        page.close()
    assert errors == []
    assert requests and all(u.startswith(("file:", "data:", "blob:", "about:")) for u in requests), \
        [u for u in requests if not u.startswith(("file:", "data:", "blob:", "about:"))]


def test_a_single_layout_report_says_there_is_nothing_to_compare(sessions):
    store = Store(sessions / "studio.sqlite")
    try:
        rep = build_report([Layout.parse("8,9,10")], trials=TRIALS, costmap_trials=1,
                           store=store)
    finally:
        store.close()
    assert rep.comparison is None and len(rep.evaluations) == 1
    page = render_html(rep)
    assert "nothing to compare" in page and 'id="boxplot-figure"' in page


@pytest.mark.parametrize("args, fragment", [
    (["--layout", "8,9,10", "--out", "report.txt"], "does not end in .html"),
    (["--layout", "8,9,10", "--out", "no/such/folder/r.html"], "does not exist"),
    (["--layout", "8,9,10", "--layout", "8,9,10", "--out", "r.html"], "given twice"),
    (["--layout", "8,9,19", "--out", "r.html"], "outside the grid"),
    (["--layout", "8,9,10", "--user", "robot", "--out", "r.html"], "'robot' is not a simulated user; expected planner or rl"),
    (["--layout", "8,9,10", "--trials", "0", "--out", "r.html"], "out of range"),
    (["--layout", "1,2,3,4", "--design", "docs/designs/settings-panel.toml", "--out", "r.html"],
     "pinned to cell 21"),
    (["--layout", "21,2,3,4", "--layout", "21,2,3,4", "--design",
      "docs/designs/settings-panel.toml", "--out", "r.html"], "given twice"),
    (["--layout", "8,9,10"], "--out"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, fragment):
    sessions = tmp_path / "sessions"
    sessions.mkdir()
    p = studio(sessions, "report", *args, timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0], p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""
    assert not (sessions / "studio.sqlite").exists()
    assert not (ROOT / "r.html").exists()
