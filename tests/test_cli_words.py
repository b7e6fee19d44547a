"""Issue 21 item 1 on the command line: every figure says what it is, wherever it appears.

`evaluate` prints F with its unit, "lower is better" and what it is comparable with; every
other command that prints or draws F says it in the same words (one wording,
``studio.glossary.measure_words``), each test failing before the other commands did.
Real runs of the command line, no mocks.
"""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The method's canvas with two placements (distance 0.48 and 0.58 m): a cheap placement map.
TWO_PLACEMENTS = """name = "two placements"
[canvas]
width = 0.64
height = 0.36
distance = { min = 0.48, max = 0.58, step = 0.10 }
rows = 3
cols = 6
[[buttons]]
name = "1"
[[buttons]]
name = "2"
[[buttons]]
name = "3"
[task]
sequences = [{ presses = ["1", "2", "3"] }]
"""


def studio(*args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT,
                          env={**os.environ, **(env or {})})


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> dict:
    return {"STUDIO_SESSIONS": str(tmp_path_factory.mktemp("sessions"))}


@pytest.fixture(scope="module")
def words(sessions) -> str:
    """What `evaluate` says F is: its unit, its direction and what it compares with."""
    p = studio("evaluate", "--layout", "8,9,10", "--trials", "1", env=sessions)
    assert p.returncode == 0, p.stderr
    m = re.search(r"effort F = \d+\.\d+ ± \d+\.\d+ \(([^)]*)\)", p.stdout)
    assert m, p.stdout
    said = m[1]
    assert "sum of C_eff" in said and "lower is better" in said and "comparable" in said
    return said


def test_costmap_text_says_what_f_is_as_evaluate_does(words, sessions):
    p = studio("costmap", "--trials", "1", env=sessions)
    assert p.returncode == 0, p.stderr
    assert words in p.stdout.splitlines()[0], p.stdout


def test_costmap_png_title_and_colour_bar_say_what_f_is(words):
    from studio.evaluate.evaluation import CellCost, costmap_figure

    fig = costmap_figure([CellCost(k, 1.0 + k / 10, 1.0, 0.5) for k in range(18)],
                         title="Effort per cell", trials=1, seed=0)
    title = " ".join(t.get_text().replace("\n", " ") for t in fig.texts if t.get_text())
    assert words in title, title
    bar = " ".join(a.get_ylabel().replace("\n", " ") for a in fig.axes[1:])
    assert "sum of C_eff" in bar and "lower is better" in bar, bar


def test_optimize_text_says_what_the_best_f_is(words, sessions):
    p = studio("optimize", "--method", "static", env=sessions)
    assert p.returncode == 0, p.stderr
    best = next(ln for ln in p.stdout.splitlines() if ln.startswith("best layout"))
    assert words in best, best


def test_compare_text_says_what_f_and_success_are(words, sessions):
    p = studio("compare", "--layout", "8,9,10", "--layout", "15,16,17", "--trials", "2",
               env=sessions)
    assert p.returncode == 0, p.stderr
    head = "\n".join(p.stdout.splitlines()[:3])
    assert words in head, p.stdout
    assert "success: % of trials, higher is better" in head, p.stdout


def test_compare_box_plot_axis_says_what_f_is(sessions, monkeypatch):
    import matplotlib.pyplot as plt

    from studio.evaluate.compare import compare_layouts
    from studio.evaluate.result_plots import (
        box_plot,
        comparison_box_figure,
        comparison_box_matplotlib,
    )
    from studio.store import Store

    monkeypatch.setenv("STUDIO_SESSIONS", sessions["STUDIO_SESSIONS"])
    store = Store()
    try:
        cmp = compare_layouts(["8,9,10", "15,16,17"], trials=2, store=store)
    finally:
        store.close()
    payload = cmp.to_json()
    fig = comparison_box_matplotlib(payload)
    label = fig.axes[0].get_ylabel().replace("\n", " ")
    title, x_label = fig.axes[0].get_title(), fig.axes[0].get_xlabel()
    plt.close(fig)
    # The PNG of ``compare --png`` and the report's plotly figure are one box plot.
    bp = box_plot(payload)
    assert label == bp.y_label and title.startswith(bp.title) and x_label == bp.x_label
    plotly = comparison_box_figure(payload)
    assert plotly.layout.yaxis.title.text == bp.y_label
    assert plotly.layout.title.text.startswith(bp.title)
    assert plotly.layout.xaxis.title.text == bp.x_label == "layout (cells in button order)"
    assert [list(b.y) for b in plotly.data if b.type == "box"] == bp.samples
    assert "sum of C_eff over the control steps" in label and "lower is better" in label, label


def test_the_reports_box_plot_axis_says_what_f_is():
    from studio.evaluate.result_plots import comparison_box_figure

    payload = {"layouts": [{"layout": [8, 9, 10], "effort": {"per_trial": [3.0, 3.2]}},
                           {"layout": [15, 16, 17], "effort": {"per_trial": [2.4, 2.5]}}],
               "trials": 2, "user": "planner", "effort_model": "3cc-r", "friedman": {}}
    text = comparison_box_figure(payload).layout.yaxis.title.text
    assert "sum of C_eff over the control steps" in text and "lower is better" in text, text


def test_check_text_says_what_f_and_success_are(words, sessions):
    p = studio("check", "--layout", "15,16,17", "--max-effort", "9", "--min-success", "0.5",
               "--trials", "1", env=sessions)
    assert p.returncode == 0, p.stdout + p.stderr
    assert words in p.stdout, p.stdout
    assert "success: % of trials, higher is better" in p.stdout, p.stdout


def test_report_text_and_page_say_what_f_is(words, sessions, tmp_path):
    out = tmp_path / "report.html"
    p = studio("report", "--layout", "8,9,10", "--layout", "15,16,17", "--trials", "2",
               "--out", str(out), env=sessions)
    assert p.returncode == 0, p.stderr
    assert words in p.stdout, p.stdout
    page = html.unescape(out.read_text())
    summary = page[page.index('id="summary"'):]
    assert words in summary[:summary.index("</section>")], "the summary does not say what F is"
    assert "success: % of trials, higher is better" in page


def test_placement_text_says_what_f_is(words, sessions, tmp_path):
    design = tmp_path / "two.toml"
    design.write_text(TWO_PLACEMENTS)
    p = studio("placement", "--layout", "8,9,10", "--design", str(design), env=sessions)
    assert p.returncode == 0, p.stderr
    assert words in p.stdout.splitlines()[0], p.stdout


def test_a_measure_says_its_direction_once():
    """`evaluate --effort endurance` printed "(higher is better); higher is better"."""
    from studio.cli.evaluate_cmd import _effort_label
    from studio.design.measures import MEASURES

    for model in MEASURES:
        said = _effort_label(model)
        assert said.count("is better") == 1, said
    assert "higher is better" in _effort_label("endurance")
    assert "lower is better" in _effort_label("ce")
