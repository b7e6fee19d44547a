"""A population's layouts through the prefix tree, one tree per distinct body: the numbers of
the full rollouts that scored them before (every person, layout and trial seed).

The reference is the path a population's batch took before the tree served it
(``evaluate_populations``: one full rollout per person, layout and seed, on two local
workers). Every per-person figure must agree to the bit or within 1e-12 relative
(DESIGN.md: machines of this kind differ in the last bits). The people are the three of
``docs/designs/three-people.toml`` (a 5th-percentile left-handed woman, a 50th- and a
95th-percentile man): three bodies, two arms.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from studio.design.design import load_design
from studio.design.task import get_task
from studio.evaluate.batches import run_trials
from studio.evaluate.executors import LocalExecutor
from studio.evaluate.population import evaluate_populations
from studio.evaluate.population_tree import stream_population_tree
from studio.evaluate.prefix_tree import all_three_button_layouts
from studio.evaluate.tasks import TrialSpec
from studio.optimize.objective import TREE_MIN_BATCH, Objective
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]
THREE_PEOPLE = load_design(str(ROOT / "docs" / "designs" / "three-people.toml"))
#: Two prefix groups of 16 (first two cells 0,1: the top-left corner; 13,8), so the
#: objective's batch is large enough for the tree.
LAYOUTS = [lay for lay in all_three_button_layouts() if lay[:2] in ((0, 1), (13, 8))]
TRIALS, SEED = 2, 1
REL = 1e-12


def same(a: float, b: float) -> bool:
    """Equal to the bit, or within ``REL`` relative (another processor's last bits)."""
    return a == b or abs(a - b) <= REL * max(abs(a), abs(b))


def same_all(xs, ys) -> bool:
    xs, ys = list(xs), list(ys)
    return len(xs) == len(ys) and all(same(x, y) for x, y in zip(xs, ys))


@pytest.fixture(scope="module")
def ex():
    """Two local workers for the module (their scenes stay built between tests)."""
    with LocalExecutor(2) as executor:
        yield executor


@pytest.fixture(scope="module")
def full(ex):
    """Every person's full rollouts of LAYOUTS: the numbers the batch path gives."""
    assert len(LAYOUTS) == TREE_MIN_BATCH
    pops = evaluate_populations(LAYOUTS, THREE_PEOPLE, trials=TRIALS, seed=SEED, executor=ex)
    return {pop.layout: pop for pop in pops}


def assert_same_people(got, want) -> None:
    """Every person's per-trial F, per-button F_i and times, success and completion time."""
    assert [p.person for p in got.people] == [p.person for p in want.people]
    for g, w in zip(got.people, want.people):
        ge, we = g.evaluation, w.evaluation
        assert same_all(ge.per_trial, we.per_trial), (got.layout, g.person.name)
        assert same_all([b.mean for b in ge.per_button], [b.mean for b in we.per_button])
        assert same_all([b.time_s for b in ge.per_button], [b.time_s for b in we.per_button])
        assert [b.cell for b in ge.per_button] == [b.cell for b in we.per_button]
        assert ge.success_rate == we.success_rate and ge.seed == we.seed == SEED
        assert same(ge.completion_time_s, we.completion_time_s)
        assert g.share == w.share


def test_each_persons_tree_gives_the_numbers_of_full_rollouts(full, ex):
    got = list(stream_population_tree(LAYOUTS, THREE_PEOPLE, trials=TRIALS, seed=SEED,
                                      executor=ex))
    assert sorted(d.layout for d in got) == sorted(LAYOUTS)
    assert [d.layout for d in got] == LAYOUTS              # the tree's order: lexicographic
    for d in got:
        assert_same_people(d.population, full[d.layout])
        assert d.store_hits == 0
    a, b, c = (p.evaluation.mean for p in got[0].population.people)
    assert len({a, b, c}) == 3                               # three bodies, three efforts


def test_the_objective_scores_a_population_batch_through_the_tree(full, ex, tmp_path):
    """The objective's scores of a batch of TREE_MIN_BATCH layouts are the population
    figures of the full rollouts under ``mean``; the trials go to the store under each
    person's keys, and an objective under ``worst`` reads them all back without
    simulating and scores the worst-off person's figures."""
    asked = random.Random(5).sample(LAYOUTS, len(LAYOUTS))
    with Store(tmp_path / "studio.sqlite") as store:
        for objective in ("mean", "worst"):
            obj = Objective(THREE_PEOPLE, trials=TRIALS, seed=SEED, objective=objective,
                            store=store, executor=ex)
            for lay, s in zip(asked, obj.score_many(asked)):
                want = full[lay].reduced(objective)
                assert same(s.effort, want.mean), (objective, lay)
                assert same_all(s.per_button, [b.mean for b in want.per_button])
                assert s.success_rate == want.success_rate
            best = min(LAYOUTS, key=lambda lay: (full[lay].figure(objective), lay))
            assert obj.best_layout == best and same(obj.best_effort, full[best].figure(objective))
            assert obj.evaluations == len(LAYOUTS)
            assert sorted(obj.simulated) == (sorted(LAYOUTS) if objective == "mean" else [])
        task = get_task(THREE_PEOPLE)
        back = run_trials(None, [(lay, [SEED + k for k in range(TRIALS)],
                                  TrialSpec.of(task, "planner", p))
                                 for lay in LAYOUTS for p in THREE_PEOPLE.people], store=store)
        assert all(h == TRIALS for h in back.store_hits)
