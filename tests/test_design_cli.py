"""Design files through the command line: design check/new, --design on the commands."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PANEL = str(ROOT / "docs" / "designs" / "settings-panel.toml")


def studio(tmp_path, *args):
    env = {**os.environ, "STUDIO_SESSIONS": str(tmp_path / "sessions")}
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=600)


def test_design_new_writes_a_valid_commented_template_and_check_describes_it(tmp_path):
    f = tmp_path / "panel.toml"
    r = studio(tmp_path, "design", "new", str(f))
    assert r.returncode == 0 and f.read_text().startswith("# A Fatigue Studio design")
    again = studio(tmp_path, "design", "new", str(f))            # never overwrites by accident
    assert again.returncode == 2 and "--force" in again.stderr
    c = studio(tmp_path, "design", "check", str(f), "--json")
    assert c.returncode == 0, c.stderr
    out = json.loads(c.stdout)
    assert out["feasible_layouts"] == 18 * 17 * 16 and out["presses_per_trial"] == 8
    assert [b["name"] for b in out["buttons"]] == ["ok", "cancel", "menu"]


def test_design_check_of_the_example_panel_names_its_grid_buttons_and_layouts(tmp_path):
    r = studio(tmp_path, "design", "check", PANEL)
    assert r.returncode == 0, r.stderr
    for words in ("grid 4 x 8 = 32 cells", "'menu': 0.040 m, pressed 4 times per trial",
                  "ok pinned to 21", "17,550 layouts satisfy the constraints"):
        assert words in r.stdout


@pytest.mark.parametrize("edit, words", [
    ("colour = 1\n", "unknown key 'colour'"),
    ("[canvas]\nwidth = 0\n", "canvas.width = 0"),
    ('[[buttons]]\nname = "a"\nsize = 0.5\n', "fits inside"),
    ('[[buttons]]\nname = "a"\n[task]\nsequences = [{ presses = ["b"] }]\n', "presses[0]"),
    ('[[buttons]]\nname = "a"\n[[people]]\nsex = "male"\npercentile = 0\n', "percentile"),
])
def test_a_malformed_design_exits_2_with_one_line_on_every_command(tmp_path, edit, words):
    f = tmp_path / "bad.toml"
    f.write_text(edit)
    for args in (("design", "check", str(f)), ("evaluate", "--design", str(f), "--layout", "1"),
                 ("costmap", "--design", str(f))):
        r = studio(tmp_path, *args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and words in lines[0], (args, r.stderr)
        assert "Traceback" not in r.stderr and r.stdout == ""


def test_evaluate_and_costmap_on_the_example_panel(tmp_path):
    e = studio(tmp_path, "evaluate", "--design", PANEL, "--layout", "21,11,12,13", "--trials",
               "1", "--json")
    assert e.returncode == 0, e.stderr
    out = json.loads(e.stdout)
    assert out["design"]["name"] == "settings panel" and out["success_rate"] == 1.0
    assert [b["name"] for b in out["per_button"]] == ["ok", "cancel", "menu", "back"]
    assert all(b["time_s"] > 0 for b in out["per_button"]) and out["rest_effort"] > 0
    bad = studio(tmp_path, "evaluate", "--design", PANEL, "--layout", "20,11,12,13")
    assert bad.returncode == 2 and "pinned to cell 21" in bad.stderr
    png = tmp_path / "map.png"
    m = studio(tmp_path, "costmap", "--design", PANEL, "--trials", "1", "--png", str(png),
               "--json")
    assert m.returncode == 0, m.stderr
    cells = json.loads(m.stdout)["cells"]
    assert len(cells) == 32 and png.stat().st_size > 10_000


def test_design_and_task_together_is_one_line_of_bad_input(tmp_path):
    r = studio(tmp_path, "evaluate", "--design", PANEL, "--task", "five", "--layout", "1,2,3")
    assert r.returncode == 2 and "expected one of them" in r.stderr
