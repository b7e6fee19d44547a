"""Optimizers through the command line on tiny budgets, the API the studio uses, cancellation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

from studio.optimize import (
    METHODS,
    OptimizeConfig,
    OptimizeError,
    OptimizeResult,
    run_optimization,
)
from studio.optimize.objective import Objective, tree_map
from studio.optimize.simple import STATIC_LAYOUTS

KEYS = {"method", "best_layout", "best_effort", "evaluations", "wall_s", "history"}


def run_cli(args: list[str], sessions, timeout: int = 240) -> subprocess.CompletedProcess:
    env = dict(os.environ, STUDIO_SESSIONS=str(sessions))
    return subprocess.run([sys.executable, "-m", "studio", "optimize", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


def check_payload(out: dict, method: str, budget: int, n_buttons: int = 3) -> None:
    assert KEYS <= set(out)
    assert out["method"] == method
    assert len(out["best_layout"]) == n_buttons
    assert len(set(out["best_layout"])) == n_buttons
    assert all(0 <= c < 18 for c in out["best_layout"])
    assert 1 <= out["evaluations"] <= budget
    assert len(out["history"]) == out["evaluations"]
    assert all(b <= a for a, b in zip(out["history"], out["history"][1:]))   # best so far
    assert out["history"][-1] == out["best_effort"]
    assert out["best_effort"] > 0 and out["wall_s"] > 0


@pytest.mark.parametrize("method,budget", [("static", 1), ("random", 3), ("exhaustive", 40),
                                           ("bo", 17), ("rl", 6)])
def test_each_method_on_a_tiny_budget_through_the_cli(method, budget, tmp_path):
    r = run_cli(["--method", method, "--budget", str(budget), "--json"], tmp_path / "s")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)                     # one JSON object, nothing else on stdout
    check_payload(out, method, budget)
    assert "eval" in r.stderr                      # the progress bar went to stderr
    if method == "static":
        assert out["best_layout"] == [8, 9, 10]
    if method == "exhaustive":                     # the first 40 layouts in order, all scored
        assert out["evaluations"] == 40
    if method == "bo":                             # Ax ran: Sobol trials, then BO ones
        assert out["ax_trials"] >= out["evaluations"] and out["sobol_trials"] == 15
        assert out["trials"] == 1                   # trials per layout, not Ax's trial count
    if method == "rl":
        assert out["evaluations"] == budget and out["timesteps"] >= budget


def test_exhaustive_minimum_is_the_minimum_of_what_it_scored(tmp_path):
    r = run_cli(["--method", "exhaustive", "--budget", "40", "--json"], tmp_path / "s")
    out = json.loads(r.stdout)
    from studio.evaluate.evaluation import evaluate
    ev = evaluate(tuple(out["best_layout"]), "three", trials=1, seed=0)
    assert ev.mean == pytest.approx(out["best_effort"], rel=1e-12)   # tree == full rollout


def test_five_buttons_rl_returns_five_distinct_cells(tmp_path):
    r = run_cli(["--buttons", "5", "--method", "rl", "--budget", "3", "--json"], tmp_path / "s")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    check_payload(out, "rl", 3, n_buttons=5)
    assert out["task"] == "five" and len(out["frequencies"]) == 5
    assert 0 < out["weighted_effort"] < out["best_effort"]


@pytest.mark.parametrize("args,needle", [
    (["--method", "magic"], "magic"),
    (["--method", "random", "--buttons", "4"], "4"),
    (["--method", "random", "--user", "nobody"], "nobody"),
    (["--method", "exhaustive", "--buttons", "5"], "1,028,160"),
    (["--method", "random", "--budget", "0"], "0"),
])
def test_bad_input_is_exit_2_and_one_line(args, needle, tmp_path):
    r = run_cli(args, tmp_path / "s", timeout=60)
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr


def test_static_five_is_the_documented_block():
    res = run_optimization(OptimizeConfig("static", buttons=5))
    assert res.best_layout == STATIC_LAYOUTS[5] == (8, 9, 10, 14, 15)
    assert res.evaluations == 1


def test_heuristic_starts_from_the_cost_map_and_never_gets_worse():
    res = run_optimization(OptimizeConfig("heuristic", buttons=5, budget=4))
    start = tuple(res.extra["start_layout"])
    costs = res.extra["cell_costs"]
    freq = res.extra["frequencies"]
    # the most used button sits in the cheapest cell, the least used in the 5th cheapest
    order = sorted(range(18), key=lambda c: costs[c])
    assert start[max(range(5), key=lambda b: freq[b])] == order[0]
    assert res.evaluations == 4 and len(set(res.best_layout)) == 5
    from studio.evaluate.evaluation import evaluate
    assert res.history[0] == pytest.approx(evaluate(start, "five", trials=1, seed=0).mean,
                                           rel=1e-12)          # the first layout it scored
    assert res.best_effort <= res.history[0]


def test_random_is_seeded_and_never_repeats():
    a = run_optimization(OptimizeConfig("random", budget=4, seed=3))
    b = run_optimization(OptimizeConfig("random", budget=4, seed=3))
    assert a.history == b.history and a.best_layout == b.best_layout
    assert a.evaluations == 4


@pytest.mark.parametrize("method,budget,stop_at", [("random", 50, 3), ("exhaustive", 200, 5),
                                                   ("bo", 30, 4), ("rl", 50, 3)])
def test_cancel_from_the_progress_callback_stops_within_one_evaluation(method, budget, stop_at):
    cancel = threading.Event()
    seen = []

    def progress(done, total, best_effort, best_layout):
        seen.append(done)
        assert total == budget and len(best_layout) == 3
        if done == stop_at:
            cancel.set()

    res = run_optimization(OptimizeConfig(method, budget=budget), progress=progress,
                           cancel=cancel)
    assert isinstance(res, OptimizeResult) and res.cancelled
    assert res.evaluations == stop_at == seen[-1]          # nothing simulated after the cancel
    assert len(res.history) == stop_at and res.best_layout is not None
    json.dumps(res.to_json(), allow_nan=False)             # the studio stores it as is


def test_config_errors_are_studio_errors():
    with pytest.raises(OptimizeError, match="magic"):
        run_optimization(OptimizeConfig("magic"))
    with pytest.raises(OptimizeError, match="budget"):
        run_optimization(OptimizeConfig("random", budget=0))
    assert METHODS == ("static", "random", "exhaustive", "bo", "rl")


def test_objective_caches_and_counts_distinct_layouts():
    obj = Objective("three", budget=2)
    a = obj.score((0, 1, 2))
    assert obj.score((0, 1, 2)) is a and obj.evaluations == 1    # a repeat costs nothing
    bad = obj.score((3, 3, 4))
    assert not bad.valid and bad.effort >= 100 and obj.evaluations == 1
    obj.score((2, 1, 0))
    from studio.optimize.objective import BudgetExhausted
    with pytest.raises(BudgetExhausted):
        obj.score((5, 6, 7))
    assert obj.evaluations == 2 and obj.history == sorted(obj.history, reverse=True)


def test_the_store_makes_a_second_run_free(tmp_path):
    from studio.store import Store
    with Store(tmp_path / "studio.sqlite") as store:
        first = run_optimization(OptimizeConfig("exhaustive", budget=40), store=store)
        second = run_optimization(OptimizeConfig("exhaustive", budget=40), store=store)
    assert first.extra["store_hits"] == 0 and second.extra["store_hits"] == 40
    assert second.best_layout == first.best_layout
    assert second.best_effort == pytest.approx(first.best_effort, rel=1e-12)
    assert second.extra["simulation_s"] == 0.0
    # the optimizer's trials are the ones evaluate_cached reads
    from studio.evaluate.cached import evaluate_cached
    with Store(tmp_path / "studio.sqlite") as store:
        ev = evaluate_cached(first.best_layout, "three", "planner", trials=1, seed=0, store=store)
    assert ev.mean == pytest.approx(first.best_effort, rel=1e-12)


def test_tree_map_over_two_processes_matches_one():
    layouts = [(0, 1, 2), (0, 1, 3), (5, 4, 3), (5, 4, 9)]
    got: dict = {}
    tree_map(layouts, "three", "planner", [0, 1],
             lambda rs: got.setdefault(rs[0].layout, [r.effort for r in rs]), workers=2)
    from studio.evaluate.prefix_tree import evaluate_tree
    ref = [evaluate_tree(layouts, "three", "planner", s) for s in (0, 1)]
    assert set(got) == set(layouts)
    for lay in layouts:
        assert got[lay] == pytest.approx([ref[0][lay].effort, ref[1][lay].effort], rel=1e-12)
    assert got[(0, 1, 2)][0] != got[(0, 1, 2)][1]          # two seeds, two noise draws


def test_exhaustive_with_trials_streams_layouts_with_all_their_seeds():
    seen = []
    res = run_optimization(OptimizeConfig("exhaustive", budget=40, trials=2),
                           progress=lambda d, t, e, lay: seen.append(d))
    assert seen == list(range(1, 41))
    from studio.evaluate.evaluation import evaluate
    ev = evaluate(res.best_layout, "three", trials=2, seed=0)
    assert ev.mean == pytest.approx(res.best_effort, rel=1e-12)


# -- fresh seeds: the method's noisy setting ---------------------------------------------

def test_fresh_seeds_draw_new_trials_for_every_evaluation_and_judge_by_the_mean():
    from studio.evaluate.evaluation import evaluate
    from studio.optimize.objective import BudgetExhausted, fresh_trial_seeds
    obj = Objective("three", trials=2, seed=5, budget=3, fresh_seeds=True)
    lay = (8, 9, 10)
    first, second = obj.score(lay), obj.score(lay)
    assert obj.evaluations == 2 and len(obj.draws[lay]) == 4
    assert first.effort != second.effort                       # two draws, two numbers
    for i, s in enumerate((first, second)):                     # each is its evaluation's seeds
        seeds = fresh_trial_seeds(5, i, 2)
        assert s.effort == pytest.approx(np.mean([evaluate(lay, trials=1, seed=k).mean
                                                  for k in seeds]), rel=1e-12)
    mean = obj.peek(lay).effort                                 # the objective keeps the mean
    assert mean == pytest.approx((first.effort + second.effort) / 2, rel=1e-12)
    assert obj.best_effort == mean and obj.history == [first.effort, mean]
    obj.score((0, 1, 2))
    with pytest.raises(BudgetExhausted):                        # every draw costs budget
        obj.score(lay)
    assert Objective("three", trials=2, seed=5).score(lay).effort not in (first.effort,
                                                                          second.effort)


def test_fresh_seeds_runs_repeat_and_are_served_by_the_store(tmp_path):
    from studio.store import Store
    cfg = OptimizeConfig("random", budget=3, seed=2, fresh_seeds=True)
    with Store(tmp_path / "studio.sqlite") as store:
        a = run_optimization(cfg, store=store)
        b = run_optimization(cfg, store=store)
    assert a.history == b.history and a.best_layout == b.best_layout
    assert a.extra["fresh_seeds"] is True and a.extra["store_hits"] == 0
    assert b.extra["store_hits"] == 3 and b.extra["simulation_s"] == 0.0
    common = run_optimization(OptimizeConfig("random", budget=3, seed=2))
    assert common.extra["fresh_seeds"] is False
    assert [round(h, 9) for h in common.history] != [round(h, 9) for h in a.history]


@pytest.mark.parametrize("method,budget", [("bo", 16), ("rl", 6)])
def test_bo_and_the_ui_agent_run_with_fresh_seeds_through_the_cli(method, budget, tmp_path):
    r = run_cli(["--method", method, "--budget", str(budget), "--fresh-seeds", "--json"],
                tmp_path / "s")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    assert KEYS <= set(out) and out["fresh_seeds"] is True
    assert out["evaluations"] == budget == len(out["history"])   # repeats count under fresh seeds
    assert out["history"][-1] == out["best_effort"] and len(set(out["best_layout"])) == 3
