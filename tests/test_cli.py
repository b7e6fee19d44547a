"""The command line: JSON contracts and one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest


def studio(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_evaluate_json_presses_all_buttons_and_per_button_sums_to_mean():
    p = studio("evaluate", "--layout", "8,9,10", "--user", "planner", "--trials", "3", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["success_rate"] == 1.0 and out["layout"] == [8, 9, 10]
    assert sum(b["mean"] for b in out["per_button"]) == pytest.approx(out["effort"]["mean"])
    assert len(out["effort"]["per_trial"]) == 3
    for key in ("user", "task", "trials", "completion_time_s", "wall_s"):
        assert key in out
    again = json.loads(studio("evaluate", "--layout", "8,9,10", "--trials", "3", "--json").stdout)
    assert again["effort"] == out["effort"]          # same seed, same numbers


def test_costmap_json_covers_the_grid_and_writes_a_png(tmp_path):
    png = tmp_path / "map.png"
    p = studio("costmap", "--user", "planner", "--trials", "1", "--json", "--png", str(png))
    assert p.returncode == 0, p.stderr
    cells = json.loads(p.stdout)["cells"]
    assert [c["cell"] for c in cells] == list(range(18))
    assert all(c["success_rate"] == 1.0 for c in cells)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, fragment", [
    (["evaluate", "--layout", "8,8,10"], "used twice"),
    (["evaluate", "--layout", "8,9,18"], "outside the grid"),
    (["evaluate", "--layout", "8,9"], "expected 3"),
    (["evaluate", "--layout", "8,nine,10"], "'nine'"),
    (["evaluate", "--layout", "8,9,10", "--user", "robot"], "unknown user 'robot'"),
    (["evaluate", "--layout", "8,9,10", "--task", "seven"], "unknown task 'seven'"),
    (["evaluate", "--layout", "8,9,10", "--trials", "0"], "positive integer"),
    (["evaluate", "--layout", "8,9,10", "--trials", "many"], "'many'"),
    (["evaluate", "--layout", "8,9,10", "--seed", "x"], "'x'"),
    (["optimize", "--method", "magic"], "magic"),
    (["costmap", "--user", "robot"], "unknown user 'robot'"),
    (["frobnicate"], "frobnicate"),
])
def test_bad_input_is_one_line_and_exit_2(args, fragment):
    p = studio(*args, timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    assert fragment in lines[0]
    assert "Traceback" not in p.stderr
    assert p.stdout == ""


def test_bench_json_reports_ratios_against_raw_stepping():
    p = studio("bench", "--repeats", "2", "--json", timeout=600)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["physics_steps_per_s"] > 0
    assert out["planner_overhead_ratio"] == pytest.approx(
        out["planner_trial_s"] / (out["planner_trial_physics_steps"] / out["physics_steps_per_s"]))
