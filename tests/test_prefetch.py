"""The editor's idle-time work: the layouts of the designer's likely next drags are
simulated while they look at a result, so that a drop there is a cache hit with a fresh
trial's numbers, and the next edit stops that work before its next segment."""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest
from apphelpers import wait_for

from studio.app.editing import default_layout, nearby_layouts
from studio.app.service import (
    BlockCache,
    Worker,
    by_presses,
    compute_people,
    prefetch_jobs,
    prefetch_layouts,
)
from studio.app.studio_bench import drag_walk
from studio.design.design import builtin_design, load_design
from studio.design.space import LayoutSpace
from studio.design.task import get_task
from studio.evaluate.evaluation import get_user
from studio.sim.scene import scene_for
from studio.sim.simulate import Stopped, run_rollout

PANEL = load_design(Path(__file__).resolve().parents[1] / "docs" / "designs"
                    / "settings-panel.toml")


def _same(a, b) -> bool:
    """Two PeopleResults with the same numbers (wall times aside)."""
    return [replace(r.evaluation, wall_s=0.0) for r in a.results] == \
        [replace(r.evaluation, wall_s=0.0) for r in b.results]


def test_nearby_layouts_are_the_cells_beside_the_button_first_and_allowed_and_free():
    layout = default_layout(PANEL)
    space = LayoutSpace(PANEL)
    for button in range(PANEL.n_buttons):
        near = nearby_layouts(layout, button, PANEL, PANEL.n_cells)
        cols = PANEL.canvas.cols
        r0, c0 = divmod(layout.cells[button], cols)
        dist = [(divmod(x.cells[button], cols)[0] - r0) ** 2
                + (divmod(x.cells[button], cols)[1] - c0) ** 2 for x in near]
        assert dist == sorted(dist) and (not dist or dist[0] >= 1)
        for x in near:       # only this button moved, to a cell its design allows
            assert [c for k, c in enumerate(x.cells) if k != button] == \
                [c for k, c in enumerate(layout.cells) if k != button]
            assert space.is_feasible(x.cells)
        pinned = dict(PANEL.constraints.pinned)
        assert (near == []) == (button in pinned)


def test_prefetch_covers_the_last_moved_button_first_then_the_most_pressed():
    layout = default_layout(PANEL)
    order = by_presses(PANEL, 0)
    plan = get_task(PANEL).plan(0)
    counts = [sum(1 for s in plan if s.button == b) for b in order]
    assert counts == sorted(counts, reverse=True)
    last = order[-1]                      # the least pressed button was moved last
    targets = prefetch_layouts(PANEL, layout, last, 0)
    moved = [next(k for k in range(PANEL.n_buttons) if x.cells[k] != layout.cells[k])
             for x in targets]
    assert moved[0] == last and order[0] in moved[:8]
    assert len(set(x.cells for x in targets)) == len(targets)


def test_a_drop_on_a_prefetched_layout_simulates_nothing_and_gives_a_fresh_trials_numbers():
    layout = default_layout(PANEL)
    blocks = BlockCache()
    compute_people(PANEL, layout.cells, 0, blocks=blocks)
    menu = by_presses(PANEL, 0)[0]          # pressed in every block: a drag re-simulates all
    jobs = prefetch_jobs(PANEL, layout, menu, 0, blocks)
    for job in jobs[:2]:
        job(lambda: False)
    n = len(blocks)
    target = prefetch_layouts(PANEL, layout, menu, 0)[1]
    dropped = compute_people(PANEL, target.cells, 0, blocks=blocks)
    assert len(blocks) == n                  # every block was there already
    assert _same(dropped, compute_people(PANEL, target.cells, 0))


def test_run_rollout_stops_when_asked_and_keeps_the_blocks_it_finished():
    task = get_task(PANEL)
    scene = scene_for(task)
    user = get_user("planner", scene)
    layout = default_layout(PANEL)
    asked = []

    def stop() -> bool:
        asked.append(1)
        return len(asked) > 5            # after five segments: the first block of four done

    blocks: dict = {}
    with pytest.raises(Stopped):
        run_rollout(scene, user, layout, task, 0, blocks, stop)
    assert len(blocks) == 1 and len(next(iter(blocks.values()))) == 4
    again = run_rollout(scene, user, layout, task, 0, blocks)
    fresh = run_rollout(scene, user, layout, task, 0)
    assert [s.activation.tolist() for s in again.segments] == \
        [s.activation.tolist() for s in fresh.segments]


def test_an_edit_stops_the_background_work_and_drops_what_had_not_begun():
    worker = Worker("test-prefetch")
    started, seen_stop = threading.Event(), []
    try:
        def long_job(should_stop):
            started.set()
            while not should_stop():
                time.sleep(0.002)
            seen_stop.append(1)
            raise Stopped("asked to stop")

        ran_second = []
        worker.submit_idle([long_job, lambda should_stop: ran_second.append(1)])
        assert started.wait(30)
        done = threading.Event()
        out = []
        worker.submit(lambda: "the edit's result", lambda r: (out.append(r), done.set()))
        assert done.wait(30) and out == ["the edit's result"]
        wait_for(worker.background_idle, 60, "the background work to end")
        assert seen_stop == [1] and ran_second == [] and worker.background_done == 0
    finally:
        worker.stop()


def test_background_work_does_not_run_beside_other_work():
    layout = default_layout(PANEL)
    blocks = BlockCache()
    worker = Worker("test-busy")
    try:
        worker.submit_idle(prefetch_jobs(PANEL, layout, None, 0, blocks, busy=lambda: True))
        wait_for(worker.background_idle, 60, "the background jobs to give up")
        assert len(blocks) == 0 and worker.background_done == 0
    finally:
        worker.stop()


def test_the_benchs_drags_move_one_button_to_a_cell_beside_it_never_to_a_seen_layout():
    design = builtin_design("method-three")
    walk = drag_walk(PANEL, 12, seed=3)
    assert drag_walk(PANEL, 12, seed=3) == walk
    previous, seen = default_layout(PANEL), {default_layout(PANEL).cells}
    cols = PANEL.canvas.cols
    for button, layout in walk:
        a, b = divmod(previous.cells[button], cols), divmod(layout.cells[button], cols)
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) >= 1
        assert layout.cells not in seen
        seen.add(layout.cells)
        previous = layout
    assert len(drag_walk(design, 5)) == 5


def test_the_studio_has_the_next_drags_blocks_before_the_designer_drops(tmp_path):
    from apphelpers import start_studio

    from studio.sim.simulate import blocks_of, path_of

    design = builtin_design("method-three")
    app = start_studio(tmp_path / "sessions")
    try:
        assert app.tabs.layout.move(0, 2) and app.wait_idle()      # button 1: cell 8 -> 2
        wait_for(app.eval_worker.background_idle, 120, "the idle-time simulation")
        plan = get_task(design).plan(0)
        ahead = prefetch_layouts(design, app.state.layout, 0, 0)
        assert ahead and {x.cells[0] for x in ahead[:3]} <= {1, 3, 8}   # beside cell 2
        kept = {key for _, key in list(app.blocks._lru)}
        for x in ahead:                   # every block of every likely next drag is there
            path = path_of(x.cells, plan)
            assert {(a, path[a:b]) for a, b in blocks_of(plan)} <= kept
        assert app.tabs.layout.move(0, ahead[0].cells[0]) and app.wait_idle()
        # (the studio's planner is not shared across threads: wait for its idle-time work)
        wait_for(app.eval_worker.background_idle, 120, "the idle-time simulation")
        fresh = compute_people(design, ahead[0].cells, 0)
        assert replace(app.state.evaluation, wall_s=0.0) == \
            replace(fresh.results[0].evaluation, wall_s=0.0)
    finally:
        app.stop()
