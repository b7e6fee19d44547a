"""Rests and blocks: a rest's hold leaves the arm in the trial's start state, so the steps
after it (a block) are shared by every layout that asks the same cells, whatever came
before, and every way of reusing them gives exactly the numbers of a fresh trial."""

import numpy as np
import pytest

from studio.app.service import BlockCache, compute
from studio.design.design import load_design
from studio.design.geometry import Layout
from studio.design.space import LayoutSpace
from studio.design.task import CONTROL_DT, get_task
from studio.evaluate import prefix_tree
from studio.evaluate.prefix_tree import evaluate_tree
from studio.evaluate.trial import trial_of
from studio.sim.scene import scene_for
from studio.sim.simulate import blocks_of, home_of, run_rollout
from studio.users import get_user

PANEL = load_design("docs/designs/settings-panel-edges.toml")
TASK = get_task(PANEL)


@pytest.fixture(scope="module")
def scene():
    return scene_for(TASK)


@pytest.fixture(scope="module")
def planner(scene):
    return get_user("planner", scene)


def test_a_rest_lowers_the_arm_then_holds_it_still_while_3ccr_recovers(scene, planner):
    rollout = run_rollout(scene, planner, Layout((21, 15, 1, 23), TASK.canvas), TASK, 0)
    assert rollout.success
    home = home_of(scene, planner)
    rests = [s for s in rollout.segments if s.is_rest]
    assert len(rests) == 3
    n_hold = int(round(TASK.rest_s / CONTROL_DT))
    for rest in rests:
        lower, hold = slice(0, rest.steps - n_hold), slice(rest.steps - n_hold, rest.steps)
        assert rest.steps > n_hold                          # the arm was lowered first
        assert np.ptp(rest.qpos[lower], axis=0).max() > 0.1   # ... by moving (radians)
        np.testing.assert_array_equal(rest.qpos[hold], np.broadcast_to(
            home.state.data.qpos, rest.qpos[hold].shape))   # then held at the start posture
        idle = (rest.activation[hold][0] < 1e-3) & (rest.MF[hold][0] > 1e-4)
        assert idle.sum() >= 5               # muscles the presses fatigued, idle at rest ...
        mf = rest.MF[hold][:, idle]          # ... recover once their active units relaxed
        assert np.all(np.diff(mf[10:], axis=0) < 0) and np.all(mf[-1] < mf[:10].max(axis=0))


def test_the_prefix_tree_gives_the_numbers_of_full_rollouts_on_a_design_with_rests(
        scene, planner, monkeypatch):
    layouts = list(LayoutSpace(PANEL).enumerate())[::97][:12]
    plan = TASK.plan(3)
    assert len(blocks_of(plan)) == 4
    monkeypatch.setattr(prefix_tree, "FATIGUE_BATCH", 5)    # batches of 5, 5 and 2 layouts
    tree = evaluate_tree(layouts, TASK, "planner", 3)
    for lay in layouts:
        assert tree[lay] == trial_of(run_rollout(scene, planner, Layout(lay, TASK.canvas),
                                                 TASK, 3))


def test_reusing_blocks_gives_the_numbers_of_a_fresh_trial_and_simulates_only_new_blocks(
        scene, planner):
    plan = TASK.plan(0)
    first = Layout((21, 15, 1, 23), TASK.canvas)
    # move "back", pressed only in the block before the first rest
    assert [s.button for s in plan].count(PANEL.button_names.index("back")) == 1
    moved = Layout((21, 15, 1, 25), TASK.canvas)
    blocks: dict = {}
    run_rollout(scene, planner, first, TASK, 0, blocks)
    assert len(blocks) == len(blocks_of(plan))
    before = dict(blocks)
    again = run_rollout(scene, planner, moved, TASK, 0, blocks)
    assert len(blocks) == len(before) + 1                   # only the block with "back"
    assert all(blocks[k] is v for k, v in before.items())
    assert trial_of(again) == trial_of(run_rollout(scene, planner, moved, TASK, 0))


def test_the_studio_block_cache_keeps_the_numbers_and_its_size_bound(scene):
    cache = BlockCache(max_blocks=3)
    cells = (21, 15, 1, 23)
    shown = compute(PANEL, cells, 0, scene=scene, blocks=cache)
    assert len(cache) == 3                                  # four blocks, three kept
    again = compute(PANEL, cells, 0, scene=scene, blocks=cache)
    fresh = compute(PANEL, cells, 0, scene=scene)
    assert shown.evaluation.mean == again.evaluation.mean == fresh.evaluation.mean
    np.testing.assert_array_equal(again.replay.c_eff, fresh.replay.c_eff)
    other_seed = compute(PANEL, cells, 1, scene=scene, blocks=cache)
    assert other_seed.evaluation.mean != fresh.evaluation.mean   # seeds never share blocks
