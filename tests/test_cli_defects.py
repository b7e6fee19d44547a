"""The command-line defects of issue 21 (item 5), each with a test that failed before its fix.

Real runs, real files; no mocks. Times are never asserted, only compared with each other
(a wall time printed by a command must fit inside the process that printed it).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"
TWO_PEOPLE = """name = "two people"
[[buttons]]
name = "1"
[[buttons]]
name = "2"
[[buttons]]
name = "3"
[task]
sequences = [{ presses = ["1", "2", "3"] }]
[[people]]
name = "default"
[[people]]
name = "tall"
sex = "male"
percentile = 95
"""

def studio(*args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT,
                          env={**os.environ, **(env or {})})


@pytest.fixture()
def sessions(tmp_path) -> dict:
    return {"STUDIO_SESSIONS": str(tmp_path / "sessions")}


# -- evaluate on a population: the real wall time, and progress --------------------------

def test_a_population_reports_its_batch_wall_time_not_the_sum_over_people(tmp_path):
    """Every person's evaluation runs in one batch and carries that batch's wall time; the
    population's figure is that time, not the sum over the distinct bodies."""
    from studio.design.design import load_design
    from studio.evaluate.population import evaluate_population

    path = tmp_path / "two.toml"
    path.write_text(TWO_PEOPLE)
    pop = evaluate_population("8,9,10", load_design(path), trials=1)
    walls = [p.evaluation.wall_s for p in pop.people]
    assert len(set(walls)) == 1                     # one batch
    assert pop.reduced("mean").wall_s == pytest.approx(walls[0])
    assert pop.reduced("worst").wall_s == pytest.approx(walls[0])


def test_evaluate_on_a_population_prints_a_wall_time_within_the_run(tmp_path, sessions):
    path = tmp_path / "two.toml"
    path.write_text(TWO_PEOPLE)
    t0 = time.perf_counter()
    p = studio("evaluate", "--design", str(path), "--layout", "8,9,10", "--trials", "2",
               env=sessions)
    outer = time.perf_counter() - t0
    assert p.returncode == 0, p.stderr
    wall = float(re.search(r"wall (\d+\.\d+) s", p.stdout)[1])
    assert wall <= outer, (wall, outer)
    assert "evaluate" in p.stderr                   # a progress bar on stderr


# -- costmap: the PNG's title, the text grid, forbidden cells ----------------------------

def _png(path: Path) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(path).convert("L"), dtype=float)


@pytest.mark.parametrize("design", [None, str(PANEL)])
def test_costmap_png_keeps_its_title_inside_the_picture(design, tmp_path, sessions):
    png = tmp_path / "map.png"
    args = ["costmap", "--trials", "1", "--png", str(png)] + (["--design", design] if design
                                                              else [])
    p = studio(*args, env=sessions)
    assert p.returncode == 0, p.stderr
    img = _png(png)
    edges = np.concatenate([img[:, :3], img[:, -3:], img[:3, :], img[-3:, :]], axis=None)
    assert edges.min() > 250, "something is drawn on the picture's edge (a cut title?)"


def test_costmap_figure_title_clears_the_colour_bar():
    from studio.design.design import load_design
    from studio.evaluate.evaluation import CellCost, costmap_figure

    for design in (load_design("method-three"), load_design(str(PANEL))):
        c = design.canvas
        cells = [CellCost(k, 1.0 + k / 10, 1.0, 0.5) for k in range(c.n_cells)]
        fig = costmap_figure(cells, title="Effort per cell, planner user, 0.10 m button, "
                             "population (mean over 3 people; unreachable where anyone cannot "
                             "reach)", trials=3, seed=0, canvas=c,
                             forbidden=design.constraints.forbidden)
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        titles = [t for t in fig.texts if t.get_text()] + [a.title for a in fig.axes
                                                           if a.get_title()]
        box = fig.bbox
        for t in titles:
            tb = t.get_window_extent(r)
            assert box.x0 <= tb.x0 and tb.x1 <= box.x1 and tb.y1 <= box.y1, t.get_text()
            for ax in fig.axes:
                assert not tb.overlaps(ax.get_window_extent(r)), (t.get_text(), ax)


def test_costmap_text_numbers_cells_labels_rows_and_marks_forbidden_cells(sessions):
    p = studio("costmap", "--trials", "1", "--design", str(PANEL), env=sessions)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    header = next(ln for ln in lines if "col 0" in ln)
    assert "col 7" in header
    rows = [ln for ln in lines if re.match(r"row [0-3] ", ln)]
    assert len(rows) == 4
    for r, line in enumerate(rows):
        for k in range(8):
            assert re.search(rf"(^|\s){r * 8 + k}[: ]", line[6:]), (r * 8 + k, line)
    forbidden = re.findall(r"\b(\d+): \[\d+\.\d{3}\]", p.stdout)
    assert sorted(map(int, forbidden)) == [0, 7, 24, 31]
    assert "[...]: forbidden" in p.stdout


# -- --effort ce: why F_i = 0.000 ----------------------------------------------------------

def test_ce_zero_says_the_load_stayed_below_the_threshold(sessions):
    p = studio("evaluate", "--layout", "8,9,10", "--trials", "1", "--effort", "ce", env=sessions)
    assert p.returncode == 0, p.stderr
    zero = [ln for ln in p.stdout.splitlines() if re.search(r"F_\d = 0\.000", ln)]
    assert zero, p.stdout                      # the method's first transition costs no CE
    assert all("below Consumed Endurance's 15 % threshold" in ln for ln in zero), zero


# -- bench: a failed only section is a failure ---------------------------------------------

def test_bench_exits_nonzero_when_its_only_section_failed(tmp_path):
    empty = tmp_path / "no-models"
    empty.mkdir()
    p = studio("bench", "--only", "rl-trial", "--json",
               env={"FATIGUE_STUDIO_MODELS": str(empty)})
    assert p.returncode == 1, (p.returncode, p.stderr[-1000:])
    out = json.loads(p.stdout)                          # still the JSON of what ran
    assert "error" in out["rl_trial_s"] and out["failed_sections"] == ["rl-trial"]
    assert "bench: section rl-trial failed" in p.stderr


# -- train-motion --design validates without rewriting the tracked card --------------------

TINY = """name = "tiny"
[canvas]
rows = 1
cols = 2
width = 0.30
height = 0.15
[[buttons]]
name = "a"
size = 0.10
"""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_train_motion_design_does_not_rewrite_the_models_card(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    for name in ("motion_policy.zip", "motion_policy.json"):
        shutil.copy(ROOT / "models" / name, models / name)
    design = tmp_path / "tiny.toml"
    design.write_text(TINY)
    before = _sha(models / "motion_policy.json")
    tracked = _sha(ROOT / "models" / "motion_policy.json")
    p = studio("train-motion", "--design", str(design),
               env={"FATIGUE_STUDIO_MODELS": str(models)})
    assert p.returncode == 0, p.stderr[-2000:]
    assert _sha(models / "motion_policy.json") == before
    assert _sha(ROOT / "models" / "motion_policy.json") == tracked
    assert "not written" in p.stdout and "--out" in p.stdout
    # --out DIR records the validation in DIR's card, and says so.
    p = studio("train-motion", "--design", str(design), "--out", str(models),
               env={"FATIGUE_STUDIO_MODELS": str(models)})
    assert p.returncode == 0, p.stderr[-2000:]
    card = json.loads((models / "motion_policy.json").read_text())
    assert any(v["design"]["name"] == "tiny" for v in card["validated_bodies"])
    assert f"recorded in {models / 'motion_policy.json'}" in p.stdout
    assert _sha(ROOT / "models" / "motion_policy.json") == tracked


# -- design check: cells a pinned button holds are not allowed for another -----------------

def test_design_check_does_not_count_a_pinned_cell_as_allowed_for_another_button():
    p = studio("design", "check", str(PANEL), "--json")
    assert p.returncode == 0, p.stderr
    allowed = {b["name"]: b["cells_allowed"] for b in json.loads(p.stdout)["buttons"]}
    # 32 cells, 4 forbidden, 1 (cell 21) pinned to ok: 27 for each other button.
    assert allowed == {"ok": 1, "cancel": 27, "menu": 27, "back": 27}
    text = studio("design", "check", str(PANEL)).stdout
    assert "'menu': 0.040 m, pressed 4 times per trial, 27 allowed cells" in text
    assert "'ok': 0.060 m, pressed 3 times per trial, 1 allowed cell" in text


# -- README ---------------------------------------------------------------------------------

def _section(title: str) -> str:
    start = README.index(f"## {title}")
    return README[start:README.index("\n## ", start + 1)]


def test_readme_documents_the_allowed_constraint_in_the_design_file_section():
    text = _section("Design files")
    assert re.search(r"^allowed = \{", text, re.M), "no allowed = {...} in the example"
    assert "`allowed`" in text


def test_readme_says_where_the_studio_prints_its_address(tmp_path):
    """The README quotes the line the server prints; the server prints it."""
    assert "printed on the first line" not in README
    m = re.search(r"`(Fatigue Studio: http://127\.0\.0\.1:)8080`", README)
    assert m, "the README does not quote the address line"
    env = {**os.environ, "STUDIO_SESSIONS": str(tmp_path), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "studio", "serve", "--no-browser",
                             "--port", "0"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        seen = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            seen.append(line)
            if line.startswith(m[1]):
                break
        assert any(ln.startswith(m[1]) for ln in seen), seen
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
