"""Trade-offs (issue 18 item 4): the Pareto front of several measures, its hypervolume,
and one weighted objective for every single-objective method."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from studio.cli.main import main
from studio.design.design import parse_design
from studio.design.space import LayoutSpace
from studio.evaluate.dominance import dominates, non_dominated
from studio.evaluate.evaluation import evaluate
from studio.optimize import OptimizeConfig, OptimizeError, run_optimization
from studio.optimize.pareto import (
    ObjectivesError,
    hypervolume,
    parse_objectives,
    parse_weights,
    reference_point,
)
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]

# Two buttons on a 2 x 3 grid, one pinned: 5 feasible layouts, a second each.
SMALL = """
name = "small"
[canvas]
width = 0.45
height = 0.24
distance = 0.5
up = -0.1
rows = 2
cols = 3
[[buttons]]
name = "a"
size = 0.08
[[buttons]]
name = "b"
size = 0.08
[task]
sequences = [{ presses = ["a", "b"] }]
[constraints]
pinned = { a = 4 }
"""


@pytest.fixture(scope="module")
def small():
    return parse_design(SMALL, fmt="toml")


# -- pure functions, checked by hand -------------------------------------------------------

def test_hypervolume_by_hand():
    # Three staircase points under (4, 4): slabs 1 x 1 + 2 x 1 + 3 x 1 = 6.
    assert hypervolume([(1, 3), (2, 2), (3, 1)], (4, 4)) == pytest.approx(6.0)
    # A dominated point and a point beyond the reference add nothing.
    assert hypervolume([(1, 3), (2, 2), (3, 1), (3, 3), (5, 0)], (4, 4)) == pytest.approx(6.0)
    assert hypervolume([], (1, 1)) == 0.0
    assert hypervolume([(1, 1)], (1, 2)) == 0.0           # on the reference: no volume
    # One box in 3-d, then two overlapping boxes: 4 + 2 - 1 = 5.
    assert hypervolume([(1, 1, 1)], (2, 3, 4)) == pytest.approx(6.0)
    assert hypervolume([(0, 0, 1), (1, 1, 0)], (2, 2, 2)) == pytest.approx(5.0)
    # Order does not matter; equal points count once.
    assert hypervolume([(3, 1), (1, 3), (2, 2), (2, 2)], (4, 4)) == pytest.approx(6.0)


def test_non_dominated_keeps_ties_and_drops_dominated():
    pts = [(1, 3), (2, 2), (2, 2), (3, 1), (3, 3), (1, 4)]
    assert non_dominated(pts) == [0, 1, 2, 3]
    assert dominates((1, 1), (1, 2)) and not dominates((1, 2), (1, 2))
    assert not dominates((0, 3), (1, 2))


def test_reference_point_is_the_worst_plus_a_tenth_of_the_range():
    assert reference_point([(1, 3), (2, 2), (3, 1)]) == pytest.approx((3.2, 3.2))
    assert reference_point([(1, 0), (2, 0)]) == pytest.approx((2.1, 1.0))     # zero range at 0
    assert reference_point([(1, 5), (2, 5)]) == pytest.approx((2.1, 5.5))     # zero range


def test_parsing_objectives_and_weights():
    assert parse_objectives("effort,time,neck") == ("effort", "time", "neck")
    assert parse_objectives(["reach", "effort"]) == ("reach", "effort")
    for bad, needle in [("effort", "one measure"), ("effort,effort", "twice"),
                        ("effort,speed", "'speed'")]:
        with pytest.raises(ObjectivesError, match=needle):
            parse_objectives(bad)
    assert parse_weights("effort=1,time=0.5") == {"effort": 1.0, "time": 0.5}
    for bad, needle in [("effort", "MEASURE=WEIGHT"), ("speed=1", "'speed'"),
                        ("effort=x", "effort=x"), ("effort=-1", "effort=-1"),
                        ("effort=nan", "effort=nan"), ("effort=0", "no positive"),
                        ("effort=1,effort=2", "twice")]:
        with pytest.raises(ObjectivesError, match=needle):
            parse_weights(bad)


# -- the exhaustive front --------------------------------------------------------------------

def test_exhaustive_front_is_the_non_dominated_set_of_every_layout(small, tmp_path):
    store = Store(tmp_path / "s.sqlite")
    try:
        r = run_optimization(OptimizeConfig("exhaustive", design=small,
                                            objectives=("effort", "time", "neck")),
                             store=store)
        x = r.to_json()
        assert x["best_layout"] == list(r.best_layout) and x["evaluations"] == 5
        front = x["front"]
        assert x["objectives"] == ["effort", "time", "neck"] and front
        # Every feasible layout, scored again here by evaluate: the front is its
        # non-dominated set, with evaluate's effort and time.
        from studio.evaluate.comfort_measures import measures
        rows = {}
        for lay in LayoutSpace(small).enumerate():
            ev = evaluate(lay, small, trials=1, seed=0)
            m = measures(ev, small.canvas)
            rows[lay] = (ev.mean, m["time_s"], m["neck_excess_deg"])
        keep = {list(rows)[i] for i in non_dominated(list(rows.values()))}
        assert {tuple(p["layout"]) for p in front} == keep
        for p in front:
            e, t, n = rows[tuple(p["layout"])]
            assert p["measures"]["effort"] == pytest.approx(e, rel=1e-9)
            assert p["measures"]["time_s"] == pytest.approx(t, rel=1e-9)
            assert p["measures"]["neck_excess_deg"] == pytest.approx(n, abs=1e-9)
            assert p["placement"] == {}
        hv = x["hypervolume"]
        assert hv["reference"].startswith("this run's front")
        vecs = [tuple(p["objectives"][k] for k in x["objectives"]) for p in front]
        assert hv["value"] == pytest.approx(hypervolume(vecs, reference_point(vecs)))
        # A second run reads every trial from the store: nothing is simulated twice.
        again = run_optimization(OptimizeConfig("exhaustive", design=small,
                                                objectives=("effort", "time")), store=store)
        assert again.extra["simulated_layouts"] == 0 and again.extra["store_hits"] == 5
    finally:
        store.close()


def _check_one_line(code, out, err, needle):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, (code, out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert needle in lines[0], lines[0]
    assert out == ""


@pytest.mark.parametrize("argv, needle", [
    (["--method=exhaustive", "--objectives=effort"], "one measure"),
    (["--method=exhaustive", "--objectives=effort,speed"], "'speed'"),
    (["--method=exhaustive", "--objectives=effort,time,effort"], "twice"),
    (["--method=random", "--objectives=effort,time"], "--method exhaustive, bo or nsga2"),
    (["--method=exhaustive", "--objectives=effort,time", "--weights=effort=1"], "one:"),
    (["--method=exhaustive", "--buttons=5", "--objectives=effort,time"], "1,028,160"),
    (["--method=random", "--weights=effort=x"], "effort=x"),
    (["--method=random", "--weights=effort"], "MEASURE=WEIGHT"),
    (["--method=random", "--weights=speed=1"], "'speed'"),
    (["--method=random", "--weights=effort=-2"], "effort=-2"),
    (["--method=random", "--weights=effort=0,time=0"], "no positive"),
])
def test_bad_objectives_and_weights_exit_2_with_one_line(argv, needle, tmp_path, capsys,
                                                         monkeypatch):
    monkeypatch.setenv("STUDIO_SESSIONS", str(tmp_path / "sessions"))
    try:
        code = main(["optimize", *argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    _check_one_line(code, out, err, needle)
    assert not (tmp_path / "sessions").exists()            # refused before any work


def test_optimize_objectives_json_through_a_real_process(small, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    env = dict(os.environ, STUDIO_SESSIONS=str(tmp_path / "sessions"))
    p = subprocess.run([sys.executable, "-m", "studio", "optimize", "--method", "exhaustive",
                        "--design", str(path), "--objectives", "effort,time", "--json"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    x = json.loads(p.stdout)
    for key in ("method", "best_layout", "best_effort", "evaluations", "wall_s", "history",
                "front", "hypervolume", "objectives"):
        assert key in x
    assert all(set(f) >= {"layout", "placement", "measures"} for f in x["front"])
    t = subprocess.run([sys.executable, "-m", "studio", "optimize", "--method", "exhaustive",
                        "--design", str(path), "--objectives", "effort,time"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert t.returncode == 0 and "Pareto front of effort, time" in t.stdout
    assert f"{len(x['front'])} non-dominated layout" in t.stdout


# -- fronts of the search methods, measured against the exhaustive one -----------------------

@pytest.mark.parametrize("method", ["nsga2", "bo"])
def test_search_fronts_read_the_store_and_compare_with_the_exhaustive_front(small, method,
                                                                          tmp_path):
    store = Store(tmp_path / "s.sqlite")
    try:
        ex = run_optimization(OptimizeConfig("exhaustive", design=small,
                                             objectives=("effort", "time")), store=store)
        r = run_optimization(OptimizeConfig(method, design=small, budget=4,
                                            objectives=("effort", "time")), store=store)
        x = r.extra
        assert x["simulated_layouts"] == 0                     # every trial from the store
        assert x["exhaustive_front"] == ex.extra["front"]
        assert x["hypervolume"]["reference"] == "the exhaustive front, read from the store"
        assert (x["hypervolume"]["reference_point"]
                == ex.extra["hypervolume"]["reference_point"])
        assert x["exhaustive_hypervolume"] == pytest.approx(ex.extra["hypervolume"]["value"])
        assert 0.0 <= x["hypervolume_ratio"] <= 1.0 + 1e-12
        scored = {tuple(p["layout"]) for p in x["front"]}
        assert len(scored) == len(x["front"]) and len(scored) <= 4
    finally:
        store.close()


def test_nsga2_needs_objectives_and_repairs_repeated_cells(small):
    with pytest.raises(OptimizeError, match="--objectives"):
        run_optimization(OptimizeConfig("nsga2", design=small))
    from studio.design.design import builtin_design
    from studio.optimize.base import SearchSpace
    from studio.optimize.nsga import NSGA2
    d = builtin_design("method-three")
    opt = NSGA2(("effort", "time"))
    opt.configure(SearchSpace(design=d, layouts=LayoutSpace(d), task="three", user="planner",
                              trials=1, seed=0, frequencies=(1 / 3,) * 3), 24, 0)
    assert opt.repair((5, 5, 5)) == (5, 4, 6)
    assert opt.repair((0, 0, 1)) == (0, 1, 2)
    assert all(len(set(lay)) == 3 for lay in opt.suggest(24))


# -- one weighted objective for every single-objective method --------------------------------

def test_weights_give_one_weighted_objective(small, tmp_path):
    store = Store(tmp_path / "s.sqlite")
    w = {"effort": 1.0, "time": 0.5, "neck": 0.1}
    try:
        ex = run_optimization(OptimizeConfig("exhaustive", design=small,
                                             objectives=("effort", "time", "neck")), store=store)
        ms = {}
        from studio.optimize.objective import Objective
        obj = Objective(small, store=store)
        for s in obj.score_many(list(LayoutSpace(small).enumerate())):
            m = obj.measures(s)
            ms[s.layout] = sum(w[k] * m[k] for k in w)
        best = min(ms, key=lambda lay: (ms[lay], lay))
        for method in ("exhaustive", "random", "static", "bo", "heuristic"):
            r = run_optimization(OptimizeConfig(method, design=small, weights=w,
                                                budget=None if method != "bo" else 5),
                                 store=store)
            assert r.extra["weights"] == w
            assert r.best_effort == pytest.approx(ms[r.best_layout], rel=1e-12), method
            if method in ("exhaustive", "random", "bo"):
                assert r.best_layout == best, method
            assert all(h >= r.best_effort - 1e-12 for h in r.history)
        assert ex.extra["simulated_layouts"] == 5
    finally:
        store.close()


def test_weights_text_names_the_sum(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    env = dict(os.environ, STUDIO_SESSIONS=str(tmp_path / "sessions"))
    p = subprocess.run([sys.executable, "-m", "studio", "optimize", "--method", "exhaustive",
                        "--design", str(path), "--weights", "effort=1,time=0.5"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "weighted sum" in p.stdout and "minimized: 1 x effort + 0.5 x time" in p.stdout


# -- report: the front among the report's layouts ------------------------------------------

def test_report_marks_the_layouts_on_the_front(small, tmp_path):
    from studio.evaluate.report import build_report, render_html

    store = Store(tmp_path / "s.sqlite")
    try:
        rep = build_report([(4, 0), (4, 2), (4, 5)], design=small, trials=2, costmap_trials=1,
                           store=store)
    finally:
        store.close()
    rows = rep.tradeoffs()
    vecs = [(r["effort"], r["time_s"], r["neck_excess_deg"]) for r in rows]
    assert [r["on_front"] for r in rows] == [i in non_dominated(vecs) for i in range(3)]
    assert any(r["on_front"] for r in rows)
    j = rep.summary_json()
    assert j["front"]["names"] == [r["name"] for r in rows if r["on_front"]]
    assert [x["on_front"] for x in j["layouts"]] == [r["on_front"] for r in rows]
    html = render_html(rep)
    assert 'id="tradeoffs"' in html and html.count("&#9733; yes") == sum(r["on_front"] for r in rows)


def test_a_studio_job_config_carries_objectives_and_weights(small):
    from studio.app.jobs import design_config, optimize_config

    cfg = optimize_config({"method": "exhaustive", "objectives": ["effort", "time"],
                           **design_config(small)})
    assert cfg.objectives == ("effort", "time") and cfg.weights is None
    cfg = optimize_config({"method": "random", "weights": {"effort": 1, "time": 0.5},
                           **design_config(small)})
    assert cfg.weights == {"effort": 1, "time": 0.5} and cfg.objectives is None


# -- the studio's Jobs tab: a job's front, plotted, each point loads its layout -------------

def test_the_jobs_tab_plots_a_front_and_loads_a_point(tmp_path):
    sys.path.insert(0, str(ROOT / "tests"))
    from apphelpers import start_studio, wait_for

    from studio.app.jobs import design_config
    from studio.app.tabs.jobs_tab import front_figure
    from studio.design.design import builtin_design

    a = start_studio(tmp_path / "sessions")
    try:
        d = builtin_design("method-three")
        front = [{"layout": [17, 16, 15], "placement": {},
                  "measures": {"effort": 1.86, "time_s": 2.0, "neck_excess_deg": 1.6,
                               "reach_excess": 0.0}},
                 {"layout": [11, 10, 9], "placement": {},
                  "measures": {"effort": 2.03, "time_s": 2.05, "neck_excess_deg": 0.0,
                               "reach_excess": 0.0}}]
        job = a.store.create_job("optimize", {"method": "exhaustive",
                                              "objectives": ["effort", "neck"],
                                              **design_config(d)})
        a.store.update_job(job, status="done", progress=1.0, best_effort=1.86,
                           best_layout=(17, 16, 15),
                           result={"objectives": ["effort", "neck"], "front": front})
        a.tabs.jobs.refresh()
        row = a.tabs.jobs.rows[job]
        assert row["front"].options == ("1: 17,16,15", "2: 11,10,9")
        fig = front_figure({"objectives": ["effort", "neck"], "front": front})
        assert list(fig.data[0].x) == [1.86, 2.03] and list(fig.data[0].y) == [1.6, 0.0]
        assert a.tabs.jobs.load_front_point(job, 1) and a.wait_idle(60)
        assert a.state.layout.cells == (11, 10, 9)
        assert not a.tabs.jobs.load_front_point(job, 5)
        # A real job started from the tab with a front to find.
        assert a.tabs.jobs.start_job("random", objectives="effort,time") is None
        assert "--method exhaustive, bo or nsga2" in a.tabs.jobs.gui_message.content
        assert a.tabs.jobs.start_job("exhaustive", objectives="effort,speed") is None
        assert "'speed'" in a.tabs.jobs.gui_message.content
        small = parse_design(SMALL, fmt="toml")
        real = a.tabs.jobs.start_job("exhaustive", design=small, objectives="effort,time")
        assert real is not None
        wait_for(lambda: a.store.get_job(real).status in ("done", "failed"), 300, "the job")
        j = a.store.get_job(real)
        assert j.status == "done", j.error
        assert j.config["objectives"] == ["effort", "time"] and j.result["front"]
        a.tabs.jobs.refresh()
        assert "front" in a.tabs.jobs.rows[real]
        last = len(j.result["front"]) - 1
        assert a.tabs.jobs.load_front_point(real, last) and a.wait_idle(60)
        assert a.state.layout.cells == tuple(j.result["front"][last]["layout"])
        assert a.state.design.name == "small"
    finally:
        a.stop()


def test_the_ui_agent_minimizes_the_weighted_sum_and_scores_its_policy_by_it(small):
    from studio.optimize.objective import Objective

    w = {"effort": 1.0, "time": 0.5}
    r = run_optimization(OptimizeConfig("rl", design=small, budget=3, weights=w))
    judge = Objective(small, weights=w)
    assert r.best_effort == pytest.approx(judge.score(r.best_layout).effort, rel=1e-12)
    if r.extra.get("policy_effort") is not None:
        assert r.extra["policy_effort"] == pytest.approx(
            judge.score(tuple(r.extra["policy_layout"])).effort, rel=1e-12)


def test_a_populations_front_carries_the_population_measures_and_the_placement(tmp_path):
    from studio.design.design import load_design
    from studio.evaluate.comfort_measures import population_measures
    from studio.evaluate.population import evaluate_population

    d = load_design(ROOT / "docs" / "designs" / "panel-placement.toml").at({"up": -0.2})
    store = Store(tmp_path / "s.sqlite")
    try:
        r = run_optimization(OptimizeConfig("exhaustive", design=d, budget=1,
                                            objectives=("effort", "time", "reach")), store=store)
        (p,) = r.extra["front"]
        pop = evaluate_population(tuple(p["layout"]), d, "planner", 1, 0, store=store)
    finally:
        store.close()
    m, _ = population_measures(pop, d.canvas)
    assert p["placement"] == {"distance": 0.58, "up": -0.2}
    assert p["measures"]["effort"] == pytest.approx(pop.mean, rel=1e-9)
    assert p["measures"]["time_s"] == pytest.approx(m["time_s"], rel=1e-9)
    assert p["measures"]["reach_excess"] == pytest.approx(m["reach_excess"], abs=1e-12)
    assert p["measures"]["neck_excess_deg"] == pytest.approx(m["neck_excess_deg"], abs=1e-12)
