"""Measures beside effort: neck angles and reach (pure geometry), evaluate --json, check budgets."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from studio.design import comfort
from studio.design.comfort import (
    PITCH_DOWN_DEG,
    YAW_DEG,
    button_point,
    cell_comfort,
    neck_angles,
    neck_excess,
    reach_excess,
    shoulder_and_reach,
)
from studio.design.geometry import CANVAS, Canvas

ROOT = Path(__file__).resolve().parents[1]


# -- neck: hand-computed cases -----------------------------------------------------------------

def test_a_button_straight_ahead_needs_no_head_turn():
    assert neck_angles((0.0, 0.6, 0.0)) == (0.0, 0.0)
    assert neck_excess(0.0, 0.0) == 0.0


def test_above_is_positive_pitch_and_right_is_positive_yaw():
    pitch, yaw = neck_angles((0.0, 0.5, 0.5))          # 45 degrees up
    assert pitch == pytest.approx(45.0) and yaw == pytest.approx(0.0)
    pitch, yaw = neck_angles((0.5, 0.5, 0.0))          # 45 degrees to the right
    assert pitch == pytest.approx(0.0) and yaw == pytest.approx(45.0)
    pitch, yaw = neck_angles((-0.3, 0.3 * math.sqrt(3), 0.0))   # 30 degrees to the left
    assert yaw == pytest.approx(-30.0)
    # up and to the right: pitch is the elevation over the horizontal distance
    pitch, yaw = neck_angles((0.3, 0.4, 0.5))
    assert pitch == pytest.approx(45.0) and yaw == pytest.approx(math.degrees(math.atan2(3, 4)))


def test_neck_excess_is_zero_inside_and_degrees_beyond_the_cited_ranges():
    assert neck_excess(-PITCH_DOWN_DEG, YAW_DEG) == 0.0             # on the edges: inside
    assert neck_excess(-5.0, -20.0) == 0.0
    assert neck_excess(12.0, 0.0) == pytest.approx(12.0)             # any look up (RULA)
    assert neck_excess(-25.0, 0.0) == pytest.approx(15.0)            # 15 beyond 10 down
    assert neck_excess(0.0, -50.0) == pytest.approx(15.0)            # 15 beyond 35 left
    assert neck_excess(-25.0, 60.0) == pytest.approx(25.0)           # the larger of the two


def test_the_method_canvas_cells_by_hand():
    # Canvas 0.64 x 0.36 m, 0.58 m ahead, 3 x 6 cells: cell 8 at u = -0.0533, v = 0.
    b = cell_comfort(CANVAS, 8)
    assert b.neck_pitch_deg == pytest.approx(0.0, abs=1e-12)
    assert b.neck_yaw_deg == pytest.approx(-math.degrees(math.atan2(0.32 / 6, 0.58)))
    assert b.neck_excess_deg == 0.0
    top = cell_comfort(CANVAS, 2)                      # top row, v = +0.12
    assert top.neck_pitch_deg == pytest.approx(math.degrees(math.atan2(0.12, math.hypot(0.32 / 6, 0.58))))
    assert top.neck_excess_deg == pytest.approx(top.neck_pitch_deg)


def test_a_higher_panel_needs_more_neck_pitch_up():
    pitches = [cell_comfort(replace(CANVAS, up=up), 8).neck_pitch_deg for up in (-0.2, 0.0, 0.2)]
    assert pitches[0] < pitches[1] < pitches[2] and pitches[0] < 0 < pitches[2]
    excess = [cell_comfort(replace(CANVAS, up=up), 8).neck_excess_deg for up in (0.0, 0.1, 0.2)]
    assert excess[0] < excess[1] < excess[2]


def test_tilt_moves_the_top_of_the_panel_away():
    flat, tilted = Canvas(), Canvas(tilt=30.0)
    p, q = button_point(flat, 0.0, 0.1), button_point(tilted, 0.0, 0.1)
    assert q[1] == pytest.approx(0.58 + 0.1 * math.sin(math.radians(30)))
    assert q[2] == pytest.approx(0.1 * math.cos(math.radians(30))) and p[2] == pytest.approx(0.1)


# -- reach ------------------------------------------------------------------------------------

def test_reach_is_zero_inside_and_grows_beyond_as_a_fraction_of_arm_length():
    shoulder, radius = shoulder_and_reach()
    assert radius > comfort.MODEL_ARM_LENGTH                # arm plus controller
    inside = shoulder + np.array([0.0, 0.5 * radius, 0.0])
    assert reach_excess(inside) == 0.0
    beyond = shoulder + np.array([0.0, radius + 0.1 * comfort.MODEL_ARM_LENGTH, 0.0])
    assert reach_excess(beyond) == pytest.approx(0.1)
    # a shorter arm reaches less: the same point lies further beyond it
    assert reach_excess(beyond, arm_length=0.555) > reach_excess(beyond)
    # the left arm's shoulder mirrors the right's
    left, r2 = shoulder_and_reach("left")
    assert left[0] == pytest.approx(-shoulder[0]) and r2 == pytest.approx(radius)
    with pytest.raises(ValueError):
        shoulder_and_reach("both")


def test_every_method_cell_is_within_the_models_reach_and_a_small_left_arm_misses_a_far_corner():
    assert all(cell_comfort(CANVAS, c).reach_excess == 0.0 for c in range(CANVAS.n_cells))
    small_left = [cell_comfort(CANVAS, c, "left", 0.555).reach_excess for c in range(18)]
    assert small_left[5] > 0 and small_left[0] == 0.0       # top right is the far corner


def test_the_constants_are_the_compiled_scenes():
    """The shoulder, grip and tip of the scene at ARM_FORWARD (three bodies) to 1 mm."""
    import mujoco

    from studio.design.design import Person
    from studio.design.task import get_task
    from studio.evaluate.comfort_measures import arm_length
    from studio.sim.scene import ARM_FORWARD, scene_for

    task = get_task("three")
    for person in (None, Person(sex="female", percentile=5), Person(arm="left")):
        sc = scene_for(task, person)
        d = sc.make_data()
        mujoco.mj_forward(sc.model, d)
        eye = sc.eye(d).copy()
        sc.set_posture(d, ARM_FORWARD)
        frame = lambda w: np.array([-w[0], -w[1], w[2]])     # world -> (right, forward, up)
        acr = frame(d.site_xpos[sc.acromion_site] - eye)
        tip = frame(d.site_xpos[sc.tip_site] - eye)
        length = sc.shoulder_grip_length()
        assert arm_length(person) == pytest.approx(length, abs=1e-4)
        shoulder, radius = shoulder_and_reach(person.arm if person else "right", length)
        assert np.allclose(shoulder, acr, atol=1e-3)
        assert radius == pytest.approx(np.linalg.norm(tip - acr), abs=1e-3)
        # and the canvas point is where the scene puts the button
        u, v = CANVAS.cell_uv(0)
        world = sc.frame.centre + u * sc.frame.right + v * sc.frame.up
        assert np.allclose(button_point(CANVAS, u, v), frame(world - eye), atol=1e-9)


# -- the command line ---------------------------------------------------------------------------

def _run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "studio", *args], cwd=ROOT, text=True,
                          capture_output=True, env=env, timeout=300)


@pytest.fixture
def env(tmp_path):
    return {**os.environ, "STUDIO_SESSIONS": str(tmp_path),
            "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def test_evaluate_json_and_text_carry_the_measures(env):
    r = _run("evaluate", "--layout", "0,9,10", "--trials", "2", "--json", env=env)
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    m = j["measures"]
    assert set(m) >= {"time_s", "time_sd_s", "neck_excess_deg", "reach_excess", "units",
                      "lower_is_better"}
    assert m["time_s"] == pytest.approx(j["completion_time_s"]) and m["time_sd_s"] >= 0
    assert m["units"]["neck_excess_deg"] == "degrees" and m["lower_is_better"] is True
    assert m["neck_excess_deg"] == pytest.approx(cell_comfort(CANVAS, 0).neck_excess_deg)
    assert m["reach_excess"] == 0.0
    b = j["per_button"][0]
    assert b["cell"] == 0 and b["neck_pitch_deg"] > 0 and b["neck_yaw_deg"] < 0
    assert j["per_button"][1]["neck_excess_deg"] == 0.0
    t = _run("evaluate", "--layout", "0,9,10", "--trials", "2", env=env)
    assert t.returncode == 0, t.stderr
    assert "neck excess 10.6 degrees" in t.stdout and "lower is better" in t.stdout
    assert "completion time" in t.stdout and "reach excess 0.000 of arm length" in t.stdout


def test_check_time_and_neck_budgets_exit_status(env):
    ok = _run("check", "--layout", "8,9,10", "--trials", "2", "--max-time", "10",
              "--max-neck-excess", "0", "--json", env=env)
    assert ok.returncode == 0, ok.stderr
    j = json.loads(ok.stdout)
    assert {b["name"] for b in j["budgets"]} == {"max_time", "max_neck_excess"}
    assert j["measures"]["neck_excess_deg"] == 0.0 and j["measures"]["time_s"] > 0
    neck = _run("check", "--layout", "0,1,2", "--trials", "2", "--max-neck-excess", "5", env=env)
    assert neck.returncode == 1 and "FAIL max_neck_excess" in neck.stdout
    slow = _run("check", "--layout", "8,9,10", "--trials", "2", "--max-time", "0.5", env=env)
    assert slow.returncode == 1 and "FAIL max_time" in slow.stdout
    for flag, value in (("--max-time", "nan"), ("--max-time", "-1"), ("--max-time", "inf"),
                        ("--max-neck-excess", "nan"), ("--max-neck-excess", "-0.5"),
                        ("--max-neck-excess", "inf")):
        bad = _run("check", "--layout", "8,9,10", flag, value, env=env)
        assert bad.returncode == 2, (flag, value, bad.stderr)
        lines = bad.stderr.strip().splitlines()
        assert len(lines) == 1 and flag in lines[0] and "Traceback" not in bad.stderr
