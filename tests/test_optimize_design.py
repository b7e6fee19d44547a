"""Optimizers on designs: every method searches only the design's feasible layouts."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studio.design.design import builtin_design, load_design, parse_design
from studio.design.space import LayoutSpace
from studio.evaluate.evaluation import evaluate
from studio.optimize import METHODS, OptimizeConfig, OptimizeError, run_optimization
from studio.optimize.base import SearchSpace
from studio.optimize.objective import InfeasibleLayout, Objective, tree_map
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"

# A 3 x 3 grid with every kind of constraint: c pinned to 8, cell 0 forbidden, b only in
# 1-6; a sequence pressed twice, rests between sequences. 6 x 6 = 36 feasible layouts.
TINY = """
name = "tiny"
[canvas]
width = 0.45
height = 0.36
distance = 0.5
up = -0.1
rows = 3
cols = 3
[[buttons]]
name = "a"
size = 0.08
[[buttons]]
name = "b"
size = 0.08
[[buttons]]
name = "c"
size = 0.06
[task]
sequences = [{ presses = ["a", "b"], count = 2 }, { presses = ["c"] }]
rest_s = 0.5
[constraints]
forbidden = [0]
pinned = { c = 8 }
allowed = { b = [1, 2, 3, 4, 5, 6] }
"""

BUDGETS = {"static": None, "random": 4, "exhaustive": None, "bo": 17, "rl": 6, "heuristic": 5}


@pytest.fixture(scope="module")
def tiny():
    return parse_design(TINY, fmt="toml")


def _stored_layouts(path: Path) -> list[tuple[int, ...]]:
    """The layouts of every trial row in a store file (read with plain SQLite)."""
    con = sqlite3.connect(path)
    try:
        rows = con.execute("SELECT layout FROM trials").fetchall()
    finally:
        con.close()
    return [tuple(int(c) for c in text.split(",")) for (text,) in rows]


def _reported_layouts(result) -> list[tuple[int, ...]]:
    """Every layout a result names: the best, Ax's best, the policy's, the heuristic's."""
    x = result.extra
    out = [result.best_layout]
    for key in ("ax_best_layout", "policy_layout", "start_layout"):
        if x.get(key) is not None:
            out.append(x[key])
    out += [r["policy_layout"] for r in x.get("runs", [])]
    out += [lay for lay, _ in x.get("local_optima", [])]
    return [tuple(lay) for lay in out]


def test_the_tiny_space(tiny):
    space = LayoutSpace(tiny)
    assert space.count() == 36
    assert space.usable(2) == (8,) and space.usable(1) == (1, 2, 3, 4, 5, 6)
    assert space.usable(0) == (1, 2, 3, 4, 5, 6, 7)      # never 0 (forbidden) nor 8 (c's pin)


@pytest.mark.parametrize("method", METHODS + ("heuristic",))
def test_every_method_simulates_and_reports_only_feasible_layouts(method, tiny, tmp_path):
    space = LayoutSpace(tiny)
    path = tmp_path / "studio.sqlite"
    with Store(path) as store:
        res = run_optimization(OptimizeConfig(method, design=tiny, budget=BUDGETS[method]),
                               store=store)
    x = res.extra
    assert x["design"] == {"name": "tiny", "hash": tiny.hash} and x["feasible_layouts"] == 36
    for lay in _reported_layouts(res):
        assert space.is_feasible(lay), (lay, space.why_infeasible(lay))
    stored = _stored_layouts(path)
    assert stored and all(space.is_feasible(lay) for lay in stored)
    # every simulation is in the store: the objective's count, plus the RL policy's own
    # layout when it was scored after the run
    after = int(bool(x.get("policy_scored_after")))
    assert len(set(stored)) == len(stored) == x["simulated_layouts"] + after
    assert x["simulated_layouts"] == res.evaluations == len(res.history)
    if method == "exhaustive":
        assert res.evaluations == 36 and set(stored) == set(space.enumerate())
        assert res.best_effort == min(res.history)
        ev = evaluate(res.best_layout, tiny, trials=1, seed=0)      # tree == full rollouts
        assert ev.mean == pytest.approx(res.best_effort, rel=1e-12)
    if method == "static":
        assert res.best_layout == space.default_layout()
    if method == "bo":                 # a repeated cell is told the penalty, never simulated
        assert x["ax_trials"] >= res.evaluations
        assert x["repeated_cell_proposals"] == x["invalid_trials"]
    else:
        assert x["repeated_cell_proposals"] == 0


def test_the_objective_never_simulates_an_infeasible_layout(tiny):
    obj = Objective(tiny)
    bad = obj.score((3, 3, 8))                           # a repeated cell: the penalty
    assert not bad.valid and bad.effort >= 100 and obj.evaluations == 0
    for lay in [(0, 1, 8), (7, 1, 2), (1, 7, 8)]:      # forbidden, not the pin, not allowed
        with pytest.raises(InfeasibleLayout):
            obj.score(lay)
    assert obj.simulated == [] and obj.evaluations == 0


def test_tree_map_takes_a_design_task_and_matches_full_rollouts(tiny):
    obj = Objective(tiny)
    layouts = [(1, 2, 8), (1, 3, 8), (4, 2, 8), (4, 6, 8)]
    got: dict = {}
    tree_map(layouts, obj.task, "planner", [0, 1],
             lambda rs: got.setdefault(rs[0].layout, [r.effort for r in rs]), workers=2)
    assert set(got) == set(layouts)
    for lay in layouts:
        ev = evaluate(lay, tiny, trials=2, seed=0)
        assert got[lay] == pytest.approx(list(ev.per_trial), rel=1e-12)


# -- exhaustive refuses above its limit ----------------------------------------------------

BIG = """
name = "big"
[canvas]
rows = 6
cols = 6
width = 0.6
height = 0.6
[[buttons]]
name = "a"
size = 0.05
[[buttons]]
name = "b"
size = 0.05
[[buttons]]
name = "c"
size = 0.05
[[buttons]]
name = "d"
size = 0.05
"""


def test_exhaustive_refuses_a_design_above_its_limit_with_one_line(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(BIG)
    assert LayoutSpace(load_design(path)).count() == 36 * 35 * 34 * 33
    r = run_cli(["--design", str(path), "--method", "exhaustive"], tmp_path / "s")
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "1,413,720" in lines[0] and "250,000" in lines[0]
    assert "bo" in lines[0] and "random" in lines[0] and "Traceback" not in r.stderr
    with pytest.raises(OptimizeError, match="1,413,720"):
        run_optimization(OptimizeConfig("exhaustive", design=load_design(path)))


# -- random is uniform over the feasible layouts, without repeats ---------------------------

def _space(design) -> SearchSpace:
    layouts = LayoutSpace(design)
    return SearchSpace(design=design, layouts=layouts, task=design.name, user="planner",
                       trials=1, seed=0, frequencies=(1 / 3,) * 3)


@pytest.mark.parametrize("shuffle_limit", [None, 0])     # 0: the sampling path
def test_random_is_uniform_over_feasible_layouts_and_never_repeats(tiny, shuffle_limit,
                                                                   monkeypatch):
    from scipy import stats

    from studio.optimize import simple
    if shuffle_limit is not None:
        monkeypatch.setattr(simple, "SHUFFLE_LIMIT", shuffle_limit)
    space = _space(tiny)
    feasible = list(space.layouts.enumerate())
    counts = dict.fromkeys(feasible, 0)
    for seed in range(40 * len(feasible)):               # the first draw of many seeds
        opt = simple.RandomSearch()
        opt.configure(space, 1, seed)
        counts[opt.suggest()[0]] += 1                    # KeyError if it were infeasible
    assert stats.chisquare(list(counts.values())).pvalue > 1e-3
    opt = simple.RandomSearch()
    opt.configure(space, 1000, 7)
    drawn = []
    while batch := opt.suggest():
        drawn += batch
    assert sorted(drawn) == feasible                     # every one once, then it stops


# -- BO and the UI agent choose among the allowed cells -------------------------------------

def test_bo_parameters_range_over_each_buttons_allowed_cells(tiny):
    from studio.optimize.bo import AxBO
    opt = AxBO()
    opt.configure(_space(tiny), 20, 0)
    params = opt.client._experiment.search_space.parameters
    assert set(params) == {"button_1", "button_2"}          # c is pinned: no parameter
    assert (params["button_1"].lower, params["button_1"].upper) == (0, 6)    # 7 cells
    assert (params["button_2"].lower, params["button_2"].upper) == (0, 5)    # 6 cells
    assert opt.layout_of({"button_1": 0, "button_2": 5}) == (1, 6, 8)
    for _ in range(5):                                       # Sobol suggestions
        (lay,) = opt.suggest()
        assert lay[2] == 8 and lay[0] in range(1, 8) and lay[1] in range(1, 7)


def test_bo_on_the_methods_design_keeps_one_parameter_per_cell():
    from studio.optimize.bo import AxBO
    d = builtin_design("method-three")
    opt = AxBO()
    opt.configure(_space(d), 20, 0)
    params = opt.client._experiment.search_space.parameters
    assert [(p.lower, p.upper) for p in params.values()] == [(0, 17)] * 3
    assert opt.layout_of({"button_1": 8, "button_2": 9, "button_3": 10}) == (8, 9, 10)


def test_ui_env_actions_are_the_allowed_cells_and_observations_the_designs_grid(tiny):
    import warnings

    from gymnasium.utils.env_checker import check_env

    from studio.optimize.ui_env import UILayoutEnv
    obj = Objective(tiny)
    env = UILayoutEnv(obj.score, design=tiny)
    assert list(env.action_space.nvec) == [7, 6, 1]
    assert env.frequency_weighted and env.observation_space.shape == (9,)   # 0.4, 0.4, 0.2
    obs, _ = env.reset(seed=0)
    start = LayoutSpace(tiny).default_layout()
    assert env.initial_layout == start
    assert np.allclose(obs[3:], np.ravel([tiny.canvas.cell_normalized(c) for c in start]))
    obs, reward, done, _, info = env.step(np.array([6, 0, 0]))      # a in 7, b in 1, c in 8
    assert info["layout"] == (7, 1, 8) and done and info["valid"]
    assert np.allclose(obs[3:5], (0.5, 5 / 6))      # cell 7: row 2, column 1 of 3 x 3
    before = obj.evaluations
    _, reward, *_ = env.step(np.array([0, 0, 0]))                   # a and b both in cell 1
    assert reward == -1.0 and obj.evaluations == before
    with pytest.raises(ValueError):
        env.step(np.array([7, 0, 0]))                                 # no 8th cell for a
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(UILayoutEnv(obj.score, design=tiny), skip_render_check=True)


# -- the command line ---------------------------------------------------------------------

def run_cli(args: list[str], sessions, timeout: int = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, STUDIO_SESSIONS=str(sessions))
    return subprocess.run([sys.executable, "-m", "studio", "optimize", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("method,budget", [("static", None), ("random", 2), ("exhaustive", 2),
                                           ("bo", 16), ("rl", 4), ("heuristic", 2)])
def test_every_method_runs_on_the_settings_panel(method, budget, tmp_path):
    args = ["--design", str(PANEL), "--method", method, "--json"]
    r = run_cli(args + (["--budget", str(budget)] if budget else []), tmp_path / "s")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    panel = load_design(PANEL)
    assert out["design"] == {"name": "settings panel", "hash": panel.hash}
    assert out["feasible_layouts"] == 17_550 and out["buttons"] == 4
    space = LayoutSpace(panel)
    assert space.is_feasible(out["best_layout"]) and out["best_layout"][0] == 21   # ok pinned
    if method == "static":
        assert out["best_layout"] == list(space.default_layout())
    if method == "exhaustive":                            # the first layouts in order
        assert out["evaluations"] == 2 and out["best_layout"][:3] == [21, 1, 2]
    if "policy_layout" in out:
        assert space.is_feasible(out["policy_layout"])


def test_design_and_buttons_together_are_refused(tmp_path):
    r = run_cli(["--design", str(PANEL), "--buttons", "3", "--method", "static"], tmp_path / "s")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    with pytest.raises(OptimizeError, match="has 4"):
        run_optimization(OptimizeConfig("static", design=load_design(PANEL), buttons=3))
