"""bench's front-step section: one NSGA-II step (suggest and report of a generation) with
every trial read from the store, beside one evaluation in the same run."""

from __future__ import annotations

import pytest

from studio.cli.args import OPT_IN_SECTIONS
from studio.cli.bench import _SECTION_FUNCS, SECTIONS, front_step_cost


def test_the_section_is_listed_and_runs_by_default():
    assert "front-step" in SECTIONS and "front-step" in _SECTION_FUNCS
    assert "front-step" not in OPT_IN_SECTIONS


def test_one_step_is_timed_on_trials_read_from_the_store():
    r = front_step_cost(repeats=1, generations=1)
    assert r["method"] == "nsga2" and r["objectives"] == ["effort", "time"]
    assert r["generations"] == 1 and r["pop_size"] == 24
    assert r["cold_simulated_layouts"] == 24                # the first run fills the store
    assert r["warm_simulated_layouts"] == 0 and r["warm_store_hits"] == 24   # no simulation
    assert r["ratio"] == pytest.approx(r["step_s"]["median"] / r["evaluation_s"]["median"])
    assert 0 < r["step_s"]["median"] and 0 < r["evaluation_s"]["median"]
    assert "not timed" in r["mobo"] and "minutes" in r["mobo"]
