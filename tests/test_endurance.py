"""Long tasks and fatigue acting on the arm: it tires over minutes, sheds load to fresher
muscles, gives out, and the method's setting keeps its numbers."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from studio.design.design import DesignError, builtin_design, parse_design
from studio.design.geometry import Layout
from studio.design.task import get_task
from studio.evaluate.trial import TrialResult, trial_of
from studio.sim.scene import scene_for
from studio.sim.simulate import run_rollout
from studio.users import get_user
from studio.users.planner import box_qp

THREE = get_task("three")


def long_task(minutes=0.5, fatigue="acting", rest_s=1.0, **kw):
    return replace(THREE, minutes=minutes, fatigue=fatigue, rest_s=rest_s, **kw)


def rollout(cells, task, seed=0, person=None):
    scene = scene_for(task, person)
    return run_rollout(scene, get_user("planner", scene), Layout(cells, task.canvas), task, seed)


LONG = """
name = "long"
[[buttons]]
name = "a"
[[buttons]]
name = "b"
[task]
sequences = [{ presses = ["a", "b"] }]
"""


def test_a_design_may_last_minutes_with_breaks():
    d = parse_design(LONG + "minutes = 10\nbreaks = { every_min = 3, rest_s = 30 }\n",
                     "x.toml", "toml")
    t = get_task(d)
    assert (t.minutes, t.break_every_s, t.break_s, t.fatigue) == (10, 180, 30, "acting")
    assert d.with_fatigue("method").task.fatigue_model == "method"
    assert get_task(parse_design(LONG, "y.toml", "toml")).fatigue == "method"   # one trial: method


@pytest.mark.parametrize("extra,key", [
    ("breaks = { every_min = 3, rest_s = 30 }\n", "task.breaks"),          # no minutes
    ("minutes = -1\n", "task.minutes"),
    ("minutes = 5\nbreaks = { every_min = 0, rest_s = 30 }\n", "task.breaks.every_min"),
    ("minutes = 5\nbreaks = { every = 3 }\n", "task.breaks.every"),
    ("fatigue = \"tired\"\n", "task.fatigue"),
])
def test_a_bad_long_task_is_one_line_naming_the_key(extra, key):
    with pytest.raises(DesignError) as exc:
        parse_design(LONG + extra, "bad.toml", "toml")
    assert key in str(exc.value) and "\n" not in str(exc.value)


def test_designs_without_the_new_keys_keep_their_hash():
    # The hash the shipped policy card recorded for the method's design before this change.
    assert builtin_design("method-three").hash == "bb383f0e2378ac1c"
    assert get_task(builtin_design("method-three").with_fatigue("acting")).show_all is False


def test_inline_3ccr_without_bounds_is_the_methods_trial_number_for_number():
    """A long task under the method's fatigue, cut after one sequence, steps 3CC-r with the
    physics: the same numbers as the method's trial, which runs it afterwards."""
    short = trial_of(rollout((8, 9, 10), THREE, seed=3))
    one_pass = trial_of(rollout((8, 9, 10), long_task(minutes=1e-6, fatigue="method",
                                                      rest_s=0.0), seed=3))
    assert one_pass.efforts == pytest.approx(short.efforts, rel=1e-12)
    assert one_pass.endurance["endurance_s"] is None


@pytest.mark.parametrize("scheme", ["coupled", "fast"])
def test_fatigue_accumulates_and_acts_within_each_muscles_capacity(scheme):
    r = rollout((0, 1, 2), long_task(minutes=0.5, scheme=scheme))
    e = r.endurance
    assert e.duration_s >= 30.0 and len(r.presses) > 20
    shoulder = [c[1] for c in e.course]
    assert shoulder[0] == 1.0 and shoulder[-1] < 0.95       # it tires ...
    assert e.strength_left.shoulder < e.strength_left.elbow  # ... most at the shoulder
    act = r.series("activation")
    capacity = 1.0 - r.series("MF")
    # Never past what is left, within the activation dynamics' lag (a replayed movement is
    # clipped to what is left at the start of each of its segments).
    assert np.max(act - capacity) < 0.01


def test_a_dearer_layout_leaves_less_strength():
    """The top row (arm raised to eye height) against the bottom row (below the chin)."""
    top = rollout((0, 1, 2), long_task(minutes=0.5)).endurance.strength_left
    bottom = rollout((15, 16, 17), long_task(minutes=0.5)).endurance.strength_left
    assert top.shoulder < bottom.shoulder and top.weakest < bottom.weakest


def test_the_arm_gives_out_and_says_which_muscles():
    """Without a rest between sequences the top row wears the shoulder out within a minute;
    the press that failed is made by the same arm unbounded, so fatigue stopped it."""
    r = rollout((0, 1, 2), long_task(minutes=1.0, rest_s=0.0, scheme="coupled"), seed=0)
    e = r.endurance
    assert e.endurance_s is not None and 0 < e.endurance_s < 60
    assert not r.success and not r.presses[-1].pressed
    assert {"DELT1", "DELT2"} & set(e.gave_out)
    assert e.strength_left.weakest_muscle.startswith("DELT")


def test_same_seed_same_long_trial_and_the_record_round_trips():
    a = trial_of(rollout((8, 9, 10), long_task(minutes=0.2), seed=5))
    b = trial_of(rollout((8, 9, 10), long_task(minutes=0.2), seed=5))
    assert a == b
    assert TrialResult.from_json(json.loads(json.dumps(a.to_json()))) == a


def test_the_planner_moves_load_to_fresher_muscles():
    """The static optimization's bound per muscle: a capped muscle stays under its cap and
    the others make up for it."""
    rng = np.random.default_rng(0)
    A = rng.normal(size=(7, 32))
    x_free = np.clip(rng.uniform(0.2, 0.6, 32), 0, 1)
    rhs = A @ x_free
    H, g = A.T @ A + 1e-3 * np.eye(32), A.T @ rhs
    free = box_qp(H, g, np.zeros(32))
    cap = np.ones(32)
    cap[np.argmax(free)] = 0.5 * free.max()
    bounded = box_qp(H, g, np.zeros(32), hi=cap)
    k = np.argmax(free)
    assert bounded[k] <= cap[k] + 1e-12 and np.all(bounded <= cap + 1e-12)
    assert np.linalg.norm(A @ bounded - rhs) < 0.1 * np.linalg.norm(rhs)


def test_evaluate_reports_endurance_with_units_and_direction(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(LONG + "minutes = 0.2\nrest_s = 1.0\n")
    base = [sys.executable, "-m", "studio", "evaluate", "--layout", "1,2", "--design",
            str(path), "--trials", "1"]
    r = subprocess.run(base + ["--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    e = json.loads(r.stdout)["endurance"]
    assert e["minutes"] == 0.2 and e["fatigue"] == "acting"
    assert set(e["strength_left"]) == {"shoulder", "elbow", "wrist", "weakest",
                                       "weakest_muscle"}
    assert e["endurance_s"] is None or e["endurance_s"] > 0
    text = subprocess.run(base, capture_output=True, text=True, timeout=300).stdout
    assert "endurance (min, higher is better):" in text
    assert "strength left at the end (% of maximum, higher is better):" in text
    bad = subprocess.run(base + ["--fatigue", "tired"], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "tired" in bad.stderr


@pytest.mark.parametrize("cells,person", [((8, 9, 10), None), ((0, 1, 2), "woman")])
def test_the_fast_scheme_holds_the_coupled_simulation(cells, person):
    """The issue's band, stated before the run: strength left within 1 percentage point of
    the fully coupled simulation (every press simulated, bounds at every step), and the same
    verdict on endurance (scripts/fast_vs_coupled.py runs the whole set of cases)."""
    from studio.design.design import Person

    who = Person(sex="female", percentile=5, arm="left") if person == "woman" else None
    coupled = rollout(cells, long_task(minutes=1.0, scheme="coupled"), person=who)
    fast = rollout(cells, long_task(minutes=1.0, scheme="fast"), person=who)
    for k in ("shoulder", "elbow", "wrist", "weakest"):
        assert abs(getattr(fast.endurance.strength_left, k)
                   - getattr(coupled.endurance.strength_left, k)) <= 0.01, k
    assert (fast.endurance.endurance_s is None) == (coupled.endurance.endurance_s is None)


def test_the_fast_scheme_finds_endurance_where_the_coupled_simulation_does():
    """The top row without rests gives out within a minute. The failed press comes after
    its sequence was played again, so the fast scheme goes back and simulates every press
    from there: the issue's band, within 2 % or one cycle (one pass of the sequence)."""
    task = long_task(minutes=1.0, rest_s=0.0)
    both = rollout((0, 1, 2), replace(task, scheme="coupled"))
    coupled = both.endurance
    fast = rollout((0, 1, 2), replace(task, scheme="fast")).endurance
    assert coupled.endurance_s is not None and fast.endurance_s is not None
    cycle_s = coupled.duration_s * len(THREE.sequences[0]) / len(both.presses)
    assert abs(fast.endurance_s - coupled.endurance_s) <= max(0.02 * coupled.endurance_s,
                                                              cycle_s)
    assert {"DELT1", "DELT2"} & set(fast.gave_out)


HALF_MINUTE = LONG + "minutes = 0.3\nrest_s = 1.0\n"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=300)


def test_check_budgets_endurance_and_strength_left(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(HALF_MINUTE)
    base = ["check", "--layout", "1,2", "--design", str(path), "--trials", "1", "--json"]
    ok = _cli(*base, "--min-endurance", "0.2", "--min-strength-left", "0.5")
    assert ok.returncode == 0, ok.stderr
    results = {r["name"]: r for r in json.loads(ok.stdout)["budgets"]}
    assert results["min_endurance"]["value"] >= 0.3 - 1e-9        # lasted: the task's length
    assert 0.5 < results["min_strength_left"]["value"] < 1.0
    strict = _cli(*base, "--min-strength-left", "0.999")
    assert strict.returncode == 1
    short = _cli("check", "--layout", "8,9,10", "--trials", "1", "--min-endurance", "1")
    assert short.returncode == 2 and len(short.stderr.strip().splitlines()) == 1
    assert "task.minutes" in short.stderr
    bad = _cli(*base, "--min-strength-left", "1.5")
    assert bad.returncode == 2 and "--min-strength-left 1.5" in bad.stderr


def test_optimizers_maximize_endurance_and_strength_left(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(HALF_MINUTE)
    r = _cli("optimize", "--method", "random", "--budget", "3", "--design", str(path),
             "--effort", "strength-left", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    h = out["history"]
    assert out["effort"] == "strength-left" and 0.5 < out["best_effort"] < 1.0
    assert all(b >= a for a, b in zip(h, h[1:])) and out["best_effort"] == h[-1]
    none = _cli("evaluate", "--layout", "8,9,10", "--effort", "endurance", "--trials", "1")
    assert none.returncode == 2 and "--effort endurance" in none.stderr


def test_compare_carries_each_layouts_endurance(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(HALF_MINUTE)
    r = _cli("compare", "--layout", "0,1", "--layout", "16,17", "--design", str(path),
             "--trials", "1", "--effort", "strength-left", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["effort_model"] == "strength-left"
    for row in out["layouts"]:
        weakest_region = min(row["endurance"]["strength_left"][k]
                             for k in ("shoulder", "elbow", "wrist"))
        assert row["effort"]["mean"] == pytest.approx(weakest_region, rel=1e-9)


@pytest.mark.parametrize("scheme", ["coupled", "fast"])
def test_a_long_task_repeats_its_sequences_in_the_seeded_order(scheme):
    task = replace(THREE, sequences=((0, 1), (2, 1), (1, 0)), counts=(1, 1, 1), minutes=0.4,
                   fatigue="acting", rest_s=0.5, break_every_s=12.0, break_s=3.0,
                   scheme=scheme)
    r = rollout((8, 9, 10), task, seed=4)
    order = [b for seq in task.ordered(4) for b in seq]
    asked = list(r.sequence)
    assert len(asked) >= 2 * len(order)
    assert asked == (order * (len(asked) // len(order) + 1))[:len(asked)]
    course = [c[0] for c in r.endurance.course]
    assert course[:3] == [0.0, 10.0, 20.0]
    rests = [s.steps * 0.05 for s in r.segments if s.is_rest]
    assert any(x >= 3.0 for x in rests) and any(x < 3.0 for x in rests)   # breaks and rests


def test_the_report_says_how_long_the_arm_lasts(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(HALF_MINUTE)
    out = tmp_path / "r.html"
    r = _cli("report", "--layout", "0,1", "--layout", "16,17", "--design", str(path),
             "--trials", "1", "--costmap-trials", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    html = out.read_text()
    assert html.count("endurance (min, higher is better): more than the 0.3-minute task") >= 2
    assert "strength left at the end (% of maximum, higher is better)" in html

