"""Placement ranges in design files, --placement, and `python -m studio placement` (issue 18)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studio.design.design import (
    DesignError,
    builtin_design,
    design_from_data,
    parse_design,
    resolve_design,
)

ROOT = Path(__file__).resolve().parents[1]

BUTTONS = '[[buttons]]\nname = "1"\n[[buttons]]\nname = "2"\n[[buttons]]\nname = "3"\n'


def design(canvas: str, name: str = "ranged") -> str:
    width = "" if canvas.startswith("width") else "width = 0.64\n"
    return (f'name = "{name}"\n[canvas]\n{width}height = 0.36\nrows = 3\ncols = 6\n'
            f"{canvas}\n{BUTTONS}")


UP_DIST = design("up = { min = -0.35, max = 0.05, step = 0.05 }\n"
                 "distance = { min = 0.45, max = 0.65, step = 0.10 }")


def write(tmp_path, text: str, name: str = "d.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# -- ranges in design files ------------------------------------------------------------------

def test_ranges_parse_into_grids_placements_and_a_default_canvas():
    d = parse_design(UP_DIST)
    assert d.placement_ranges == {
        "distance": (0.45, 0.55, 0.65),
        "up": (-0.35, -0.3, -0.25, -0.2, -0.15, -0.1, -0.05, 0.0, 0.05)}
    pls = d.placements()
    assert len(pls) == 3 * 9 and len({tuple(sorted(p.items())) for p in pls}) == 27
    assert all(set(p) == {"distance", "up"} for p in pls)
    # the default: each range's middle grid point; canvas is a concrete Canvas there
    assert d.default_placement == {"distance": 0.55, "up": -0.15}
    assert (d.canvas.distance, d.canvas.up) == (0.55, -0.15)
    assert d.at({}).canvas == d.canvas


def test_at_gives_a_concrete_design_keys_left_out_take_the_middle():
    d = parse_design(UP_DIST)
    a = d.at({"up": -0.2})
    assert a.ranges == () and a.placement_ranges == {}
    assert (a.canvas.up, a.canvas.distance) == (-0.2, 0.55)
    assert a.placement == {"distance": 0.55, "up": -0.2}
    assert a.buttons == d.buttons and a.people == d.people
    assert d.at({"distance": 0.45, "up": 0.05}).canvas.distance == 0.45


def test_an_even_count_takes_the_lower_of_the_two_middle_points():
    d = parse_design(design("tilt = { min = 0, max = 30, step = 10 }"))   # 0, 10, 20, 30
    assert d.placement_ranges == {"tilt": (0.0, 10.0, 20.0, 30.0)}
    assert d.default_placement == {"tilt": 10.0} and d.canvas.tilt == 10.0


def test_to_dict_round_trips_ranges_and_the_hash_covers_them():
    d = parse_design(UP_DIST)
    data = d.to_dict()
    assert data["canvas"]["up"] == {"min": -0.35, "max": 0.05, "step": 0.05}
    again = design_from_data(json.loads(json.dumps(data)))
    assert again == d and again.hash == d.hash
    other = parse_design(UP_DIST.replace("max = 0.05", "max = 0.10"))
    assert other.hash != d.hash
    assert d.at({}).hash != d.hash                     # ranges are part of the content
    fixed = parse_design(design("up = -0.15\ndistance = 0.55"))
    assert d.at({}).hash == fixed.hash                 # a placement is its concrete canvas


def test_a_design_without_ranges_keeps_its_hash():
    d = builtin_design("method-three")
    assert d.hash == "bb383f0e2378ac1c"
    assert d.ranges == () and d.placements() == [{}] and d.placement == {}
    assert d.at({}) is d


@pytest.mark.parametrize("canvas, words", [
    ("up = { min = 0.1, max = 0.1, step = 0.05 }", ["canvas.up", "min < max"]),
    ("up = { min = 0.2, max = 0.1, step = 0.05 }", ["canvas.up", "min < max"]),
    ("up = { min = 0, max = 0.1, step = 0 }", ["canvas.up.step", "positive"]),
    ("up = { min = 0, max = 0.1, step = -0.05 }", ["canvas.up.step", "positive"]),
    ("up = { min = 0, max = 0.1, step = 0.03 }", ["canvas.up", "whole number"]),
    ("up = { min = 0, max = 0.1 }", ["canvas.up.step", "missing"]),
    ("up = { min = 0, max = 0.1, step = 0.05, mid = 0 }", ["canvas.up.mid", "unknown key"]),
    ("up = { min = -3, max = 0.1, step = 0.1 }", ["canvas.up.min", "-2 to 2 metres"]),
    ("distance = { min = 0, max = 0.5, step = 0.1 }", ["canvas.distance.min", "> 0"]),
    ("tilt = { min = 0, max = 90, step = 10 }", ["canvas.tilt.max", "-80 to 80 degrees"]),
    ("up = { min = -1, max = 1, step = 0.01 }\nright = { min = -0.1, max = 0.1, step = 0.1 }",
     ["canvas.up x canvas.right", "603 placements", "at most 400"]),
    ("width = { min = 0.5, max = 0.6, step = 0.1 }", ["canvas.width", "a number > 0"]),
])
def test_every_bad_range_is_one_line_naming_the_key(canvas, words):
    with pytest.raises(DesignError) as err:
        parse_design(design(canvas))
    text = str(err.value)
    assert "\n" not in text
    for w in words:
        assert w in text, text


def test_at_refuses_off_grid_values_and_unranged_keys():
    d = parse_design(UP_DIST)
    with pytest.raises(DesignError, match="canvas.up's grid -0.35 to 0.05 step 0.05"):
        d.at({"up": -0.22})
    with pytest.raises(DesignError, match="'tilt' is not a ranged key"):
        d.at({"tilt": 0})
    with pytest.raises(DesignError, match="not a ranged key"):
        builtin_design("method-three").at({"up": 0})


def test_resolve_design_applies_placement_text(tmp_path):
    path = write(tmp_path, UP_DIST)
    d = resolve_design(path, placement="up=-0.20,distance=0.45")
    assert (d.canvas.up, d.canvas.distance) == (-0.2, 0.45) and d.ranges == ()
    assert resolve_design(path).canvas.up == -0.15


# -- the canvas really moves, and each placement is stored apart -----------------------------

def test_two_placements_move_the_canvas_and_give_different_stored_results(tmp_path):
    from studio.design.task import get_task
    from studio.evaluate.population import evaluate_population
    from studio.sim.scene import scene_for
    from studio.store import Store

    d = parse_design(design("up = { min = -0.1, max = 0.0, step = 0.1 }\ndistance = 0.58"))
    low, high = d.at({"up": -0.1}), d.at({"up": 0.0})
    c0 = np.asarray(scene_for(get_task(low)).canvas_centre)
    c1 = np.asarray(scene_for(get_task(high)).canvas_centre)
    assert np.linalg.norm(c1 - c0) == pytest.approx(0.1, abs=1e-6)
    assert abs(c1[2] - c0[2]) == pytest.approx(0.1, abs=1e-6)       # straight up
    store = Store(tmp_path / "s.sqlite")
    try:
        a = evaluate_population("8,9,10", low, trials=1, store=store).people[0].evaluation
        b = evaluate_population("8,9,10", high, trials=1, store=store).people[0].evaluation
        again = evaluate_population("8,9,10", low, trials=1, store=store).people[0].evaluation
    finally:
        store.close()
    assert a.store_hits == 0 and b.store_hits == 0      # the second placement is not served
    assert a.mean != b.mean                             # from the first one's trial
    assert again.store_hits == 1 and again.mean == a.mean


# -- the command line ------------------------------------------------------------------------

def studio(tmp_path, *args):
    env = dict(os.environ, STUDIO_SESSIONS=str(tmp_path / "sessions"))
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=300, env=env, cwd=ROOT)


@pytest.mark.parametrize("command", [
    ["evaluate", "--layout", "8,9,10"], ["costmap"], ["optimize", "--method", "static"],
    ["compare", "--layout", "8,9,10", "--layout", "2,3,4"], ["check", "--layout", "8,9,10"],
    ["report", "--layout", "8,9,10", "--out", "r.html"]])
def test_placement_flag_errors_exit_2_in_one_line(tmp_path, command):
    path = write(tmp_path, UP_DIST)
    cases = [([*command, "--design", path, "--placement", "up=-0.22"],
              "--placement up=-0.22 is not on canvas.up's grid -0.35 to 0.05 step 0.05"),
             ([*command, "--design", path, "--placement", "tilt=0"],
              "'tilt' is not a ranged key of design 'ranged'; expected one of distance, up"),
             ([*command, "--placement", "up=0"], "has no placement ranges")]
    if command[0] != "evaluate":
        cases = cases[:1]                               # every command: the same resolver
    for argv, words in cases:
        p = studio(tmp_path, *argv)
        assert p.returncode == 2, (argv, p.stderr[-500:])
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], p.stderr


def test_evaluate_json_carries_the_placement(tmp_path):
    path = write(tmp_path, UP_DIST)
    p = studio(tmp_path, "evaluate", "--layout", "8,9,10", "--design", path, "--trials", "1",
               "--placement", "up=-0.20,distance=0.45", "--json")
    assert p.returncode == 0, p.stderr[-1000:]
    out = json.loads(p.stdout)
    assert out["placement"] == {"distance": 0.45, "up": -0.2}
    p = studio(tmp_path, "evaluate", "--layout", "8,9,10", "--trials", "1", "--json")
    assert "placement" not in json.loads(p.stdout)      # a fixed canvas: as before


def test_placement_command_maps_every_placement_and_its_best_is_the_minimum(tmp_path):
    # 2 x 1 placements: up over 2 heights, distance fixed at the method's 0.58
    path = write(tmp_path, design("up = { min = -0.1, max = 0.0, step = 0.1 }\n"
                                  "distance = 0.58"), "tiny.toml")
    png = tmp_path / "map.png"
    p = studio(tmp_path, "placement", "--layout", "8,9,10", "--design", path, "--trials", "1",
               "--png", str(png), "--json")
    assert p.returncode == 0, p.stderr[-1000:]
    out = json.loads(p.stdout)
    rows = out["placements"]
    assert [r["placement"] for r in rows] == [{"up": -0.1}, {"up": 0.0}]
    assert all(r["success_rate"] == 1.0 for r in rows)
    f = [r["effort_mean"] for r in rows]
    assert f[0] != f[1]
    best = out["best"]["population"]
    assert best["effort_mean"] == min(f) and best["placement"] == rows[int(np.argmin(f))]["placement"]
    assert png.stat().st_size > 5000 and png.read_bytes()[:4] == b"\x89PNG"


def test_placement_command_refuses_a_design_without_ranges(tmp_path):
    p = studio(tmp_path, "placement", "--layout", "8,9,10", "--design", "method-three")
    assert p.returncode == 2
    assert p.stderr.strip() == ("studio placement: error: design method-three has no placement "
                                "ranges; expected [canvas] distance/up/right/tilt as "
                                "{ min, max, step }")
