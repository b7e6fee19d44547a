"""The asking side of batches (studio.evaluate.batches) and the tasks workers run, without a cluster.

The same numbers whichever process runs a task: here, local worker processes; the store
read first and written by the asking process only; results handed back in a fixed order.
The Ray half is tests/test_cluster.py.
"""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from studio.design.design import Person, load_design
from studio.design.space import LayoutSpace
from studio.design.task import get_task
from studio.evaluate.batches import (
    LOCAL_MIN_PRESSES,
    run_trials,
    runs_here,
    stream_tree,
    stream_trials,
    tree_chunks,
)
from studio.evaluate.evaluate_bench import noop
from studio.evaluate.executors import ExecutorError, LocalExecutor, job_executor_settings
from studio.evaluate.prefix_tree import all_three_button_layouts, evaluate_tree, path_of
from studio.evaluate.tasks import TrialSpec, task_from_dict
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"
THREE = TrialSpec.of("three")


def test_a_spec_is_plain_data_that_gives_the_task_back():
    panel = get_task(load_design(PANEL))
    spec = TrialSpec.of(panel, "planner", Person("p", share=2.0))
    assert task_from_dict(spec.task) == panel and spec.build_task() == panel
    assert spec.build_person() == Person("p", share=2.0)
    assert spec.key == TrialSpec.of(panel, "planner", Person("p", share=2.0)).key
    assert spec.key != TrialSpec.of(panel).key != THREE.key
    assert TrialSpec.of("three").build_task() == get_task("three")


def test_three_button_chunks_are_the_layouts_that_share_their_first_two_cells():
    layouts = all_three_button_layouts()
    chunks = tree_chunks(layouts, get_task("three"), [0])
    assert len(chunks) == 18 * 17 and all(len(c) == 16 for c in chunks)
    assert all(len({lay[:2] for lay in c}) == 1 for c in chunks)
    assert [lay for c in chunks for lay in c] == layouts      # lexicographic: the tree's order


def test_chunks_of_a_design_cover_every_layout_once_and_share_a_prefix():
    design = load_design(PANEL)
    task = get_task(design)
    layouts = list(LayoutSpace(design).enumerate())[:400]
    chunks = tree_chunks(layouts, task, [0, 1])
    flat = [lay for c in chunks for lay in c]
    assert sorted(flat) == sorted(layouts) and len(flat) == len(set(flat))
    assert max(len(c) for c in chunks) <= 48 // task.presses_per_trial
    plan = task.plan(0)
    for c in chunks:      # the first press is shared within a chunk, for seed 0 at least
        assert len({path_of(lay, plan)[0] for lay in c}) == 1
    assert chunks == tree_chunks(list(reversed(layouts)), task, [0, 1])   # a fixed order


def test_the_tree_streams_layouts_in_chunk_order_with_the_numbers_of_the_tree():
    layouts = [(5, 4, 3), (0, 1, 2), (5, 4, 9), (0, 1, 3), (0, 2, 1)]
    got = list(stream_tree(THREE, layouts, [0, 1], max_layouts=2))
    assert [lay for lay, _ in got] == [(0, 1, 2), (0, 1, 3), (0, 2, 1), (5, 4, 3), (5, 4, 9)]
    ref = [evaluate_tree(layouts, "three", "planner", s) for s in (0, 1)]
    for lay, results in got:
        assert results == [ref[0][lay], ref[1][lay]]


def test_the_same_numbers_here_and_on_local_workers(tmp_path):
    requests = [((8, 9, 10), [0, 1, 2]), ((0, 1, 2), [0, 1, 2]), ((8, 9, 10), [3])]
    here = run_trials(THREE, requests)
    with LocalExecutor(2) as ex:
        # Small work stays here until the workers are started; then it goes to them.
        assert not runs_here(ex, LOCAL_MIN_PRESSES) and runs_here(ex, LOCAL_MIN_PRESSES - 1)
        assert sorted(ex.map(noop, range(2))) == [(0, 0), (1, 1)] and ex.warm
        assert not runs_here(ex, 1)
        there = run_trials(THREE, requests, ex)
        tree = list(stream_tree(THREE, [(8, 9, 10), (0, 1, 2)], [0], ex))
    assert there == here and not here.cancelled
    assert [r.seed for r in here.results[0]] == [0, 1, 2]
    assert here.results[2][0] != here.results[0][0]              # seed 3, not seed 0
    assert dict(tree) == {(8, 9, 10): here.results[0][:1], (0, 1, 2): here.results[1][:1]}


def test_the_store_is_read_first_and_written_by_the_asking_process(tmp_path):
    with Store(tmp_path / "studio.sqlite") as store:
        first = run_trials(THREE, [((8, 9, 10), [0, 1])], store=store)
        assert first.store_hits == [0]
        calls = []
        both = run_trials(THREE, [((8, 9, 10), [0, 1, 2]), ((0, 1, 2), [1])], store=store,
                          progress=lambda d, t: calls.append((d, t)))
        assert both.store_hits == [2, 0]
        assert both.results[0][:2] == first.results[0]
        assert calls[0] == (2, 4) and calls[-1] == (4, 4)          # hits count at once
        again = run_trials(THREE, [((8, 9, 10), [0, 1, 2]), ((0, 1, 2), [1])], store=store)
        assert again.store_hits == [3, 1] and again.results == both.results


def test_requests_with_their_own_specs_come_back_in_the_order_asked():
    from studio.evaluate.evaluation import costmap_task
    cm = TrialSpec.of(costmap_task(load_design(PANEL)))
    out = list(stream_trials(None, [((5,), [0], cm), ((8, 9, 10), [0], THREE), ((6,), [0], cm)]))
    assert [d.index for d in out] == [0, 1, 2]
    assert [d.results[0].layout for d in out] == [(5,), (8, 9, 10), (6,)]
    with pytest.raises(ValueError, match="without a TrialSpec"):
        list(stream_trials(None, [((5,), [0])]))


def test_a_cancel_in_this_process_stops_between_trials():
    cancel = threading.Event()
    seen = []

    def progress(done, total):
        seen.append(done)
        if done == 2:
            cancel.set()

    got = run_trials(THREE, [((8, 9, 10), [0, 1, 2, 3, 4, 5])], progress=progress, cancel=cancel)
    assert got.cancelled and got.results == [None] and seen == [0, 1, 2]


def test_a_population_is_scored_in_one_batch_with_the_numbers_of_score_population(tmp_path):
    from studio.design.design import parse_design
    from studio.evaluate.population import score_population
    from studio.optimize.objective import Objective

    text = (Path(__file__).resolve().parents[1] / "studio" / "design" / "builtin"
            / "method-three.toml").read_text()
    two = parse_design(text + '[[people]]\nname = "a"\n[[people]]\nname = "b"\n'
                       'strength = 0.7\nshare = 2\n', source="two.toml")
    layouts = [(8, 9, 10), (0, 1, 2), (3, 9, 17)]
    want = [score_population(lay, two, trials=2, objective="worst").mean for lay in layouts]
    with Store(tmp_path / "studio.sqlite") as store:
        here = Objective(two, trials=2, objective="worst", store=store)
        assert [s.effort for s in here.score_many(layouts)] == want
        assert here.simulated == layouts and here.evaluations == 3
        with LocalExecutor(2) as ex:
            assert sorted(ex.map(noop, range(2))) == [(0, 0), (1, 1)]     # warm: on workers
            there = Objective(two, trials=2, objective="worst", executor=ex)
            assert [s.effort for s in there.score_many(layouts)] == want
        assert there.history == here.history and there.best_layout == here.best_layout
        # Everything was written by this process: a second objective reads it all back.
        again = run_trials(None, [(lay, [0, 1], TrialSpec.of(get_task(two), "planner", p))
                                  for lay in layouts for p in two.people], store=store)
        assert all(h == 2 for h in again.store_hits)


def test_random_search_proposes_the_same_layouts_whatever_the_batch():
    from studio.optimize import OptimizeConfig, OptimizeError, run_optimization

    one = run_optimization(OptimizeConfig("random", budget=7, seed=4))
    five = run_optimization(OptimizeConfig("random", budget=7, seed=4, batch=5))
    assert five.history == one.history and five.best_layout == one.best_layout
    assert five.extra["batch"] == 5
    with pytest.raises(OptimizeError, match="batch 0 is not a positive integer"):
        run_optimization(OptimizeConfig("random", batch=0))


@pytest.mark.parametrize("config, says", [
    ({"executor": "dask"}, "'dask' is not one of local, ray"),
    ({"executor": "ray"}, "needs its address"),
    ({"executor": "ray", "ray_address": "head"}, "'head' is not HOST:PORT"),
])
def test_a_jobs_executor_settings_are_checked_without_joining(config, says):
    with pytest.raises(ExecutorError, match=says):
        job_executor_settings(config)
    assert job_executor_settings({}) == ("local", None)
    assert job_executor_settings({"executor": "ray", "ray_address": " 10.0.0.5:6379 "}) == \
        ("ray", "10.0.0.5:6379")


def test_the_bench_cluster_section_skips_with_one_line_without_ray(monkeypatch):
    import sys

    from studio.cli.bench import run_bench

    monkeypatch.setitem(sys.modules, "ray", None)          # `import ray` now fails
    out, text, status = run_bench(only=("cluster",))
    assert status == 0 and out["failed_sections"] == []      # skipped is not failed
    assert out["cluster"] == {"skipped": "ray is not installed: pip install -e '.[cluster]'"}
    assert text == "cluster: skipped (ray is not installed: pip install -e '.[cluster]')"
