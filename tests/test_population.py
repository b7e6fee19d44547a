"""Populations: every person of a design on the same seeds, the mean|worst figure, people in
the JSON of evaluate/compare/costmap/optimize/check/report, person x seed pairing.

The people here differ only in name and share (the default body), so every test runs on
today's body; where a test needs bodies that press differently, real evaluations of other
layouts or canvases stand in for them (said at each). One throw-away store per module keeps
repeated trials free; trials are few.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from studio.design.design import DEFAULT_PERSON, builtin_design, parse_design
from studio.evaluate.budget import Budgets, check_layout
from studio.evaluate.cached import evaluate_cached
from studio.evaluate.compare import compare_layouts, comparison_of
from studio.evaluate.evaluation import costmap, evaluate
from studio.evaluate.population import (
    PersonCostmap,
    PersonEvaluation,
    Population,
    PopulationCostmap,
    check_objective,
    distinct_bodies,
    evaluate_population,
    score_population,
)
from studio.evaluate.report import build_report, render_html
from studio.evaluate.stats import friedman, wilcoxon_pairs
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
METHOD_THREE = (ROOT / "studio" / "design" / "builtin" / "method-three.toml").read_text()
PEOPLE = """
[[people]]
name = "light user"
share = 1
[[people]]
name = "heavy user"
share = 3
"""
TWO = METHOD_THREE.replace('name = "method-three"', 'name = "two people"') + PEOPLE
TRIALS = 3


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return tmp_path_factory.mktemp("population-sessions")


@pytest.fixture(scope="module")
def store(sessions):
    s = Store(sessions / "studio.sqlite")
    yield s
    s.close()


@pytest.fixture(scope="module")
def two():
    return parse_design(TWO, source="two.toml")


@pytest.fixture(scope="module")
def two_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("designs") / "two.toml"
    path.write_text(TWO)
    return path


def studio(sessions: Path, *args, timeout=300):
    env = dict(os.environ, STUDIO_SESSIONS=str(sessions))
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)


def _other_body(person, name):
    """A person with another body (for the arithmetic of populations; never simulated)."""
    return replace(person, name=name, strength=1.2)


# -- arithmetic ------------------------------------------------------------------------------

def test_same_body_people_press_the_method_task_and_weigh_by_share(two, store):
    """Two people with the default body and shares 1 : 3 on layout 8,9,10, by hand."""
    pop = evaluate_population("8,9,10", two, trials=TRIALS, seed=0, store=store)
    alone = evaluate_cached("8,9,10", builtin_design("method-three"), trials=TRIALS, seed=0,
                            store=store)
    light, heavy = pop.people
    assert (light.person.name, heavy.person.name) == ("light user", "heavy user")
    assert (light.share, heavy.share) == (0.25, 0.75)
    # People do not change the task: each person's trials are the method's, number for number.
    assert light.evaluation.task == heavy.evaluation.task == "three"
    assert light.evaluation.per_trial == heavy.evaluation.per_trial == alone.per_trial
    f_light, f_heavy = light.evaluation.mean, heavy.evaluation.mean
    assert pop.mean == pytest.approx(0.25 * f_light + 0.75 * f_heavy)
    assert pop.figure("mean") == pytest.approx(alone.mean)
    assert pop.figure("worst") == max(f_light, f_heavy) == pytest.approx(alone.mean)
    assert pop.per_trial == pytest.approx([0.25 * a + 0.75 * b for a, b in
                                           zip(light.evaluation.per_trial,
                                               heavy.evaluation.per_trial)])
    assert pop.success_rate == pytest.approx(0.25 * light.evaluation.success_rate
                                             + 0.75 * heavy.evaluation.success_rate)
    assert distinct_bodies(two) == [0]              # one body: simulated once, shared
    assert light.evaluation is heavy.evaluation
    # Without a store the same numbers (evaluate): the cache changes nothing.
    direct = evaluate_population("8,9,10", two, trials=TRIALS, seed=0)
    assert direct.people[0].evaluation.per_trial == alone.per_trial
    assert evaluate("8,9,10", two, trials=TRIALS).per_trial == alone.per_trial


def test_mean_and_worst_reduce_real_evaluations_by_hand(store):
    """Two bodies that press differently: real evaluations of two layouts stand in for them."""
    a = evaluate_cached("8,9,10", trials=TRIALS, seed=0, store=store)
    b = evaluate_cached("3,9,17", trials=TRIALS, seed=0, store=store)
    assert b.mean > a.mean
    p = DEFAULT_PERSON
    pop = Population((8, 9, 10), (PersonEvaluation(replace(p, name="A"), 0.25, a),
                                  PersonEvaluation(_other_body(p, "B"), 0.75, b)))
    mean = pop.reduced("mean")
    assert mean.mean == pytest.approx(0.25 * a.mean + 0.75 * b.mean) == pytest.approx(pop.mean)
    assert mean.per_trial == pytest.approx([0.25 * x + 0.75 * y
                                            for x, y in zip(a.per_trial, b.per_trial)])
    for i in range(3):
        assert mean.per_button[i].mean == pytest.approx(0.25 * a.per_button[i].mean
                                                        + 0.75 * b.per_button[i].mean)
        assert mean.per_button[i].time_s == pytest.approx(0.25 * a.per_button[i].time_s
                                                          + 0.75 * b.per_button[i].time_s)
    assert mean.completion_time_s == pytest.approx(0.25 * a.completion_time_s
                                                   + 0.75 * b.completion_time_s)
    worst = pop.reduced("worst")
    assert worst.per_trial == b.per_trial and worst.mean == pytest.approx(b.mean)
    assert pop.figure("worst") == pytest.approx(b.mean) and pop.worst.person.name == "B"
    out = pop.to_json("worst")
    assert out["effort"]["mean"] == pytest.approx(b.mean)
    assert out["population"] == {"mean": pytest.approx(pop.mean), "worst": pytest.approx(b.mean),
                                 "worst_person": "B", "success_rate": 1.0,
                                 "figure": pytest.approx(b.mean)}
    # Paired sample: one block per (body, seed), person-major.
    assert pop.paired_sample == a.per_trial + b.per_trial
    with pytest.raises(Exception, match="--objective 'best' is not allowed; expected mean or worst"):
        check_objective("best")


def test_score_population_is_what_an_optimizer_minimizes(two, store):
    ev = score_population((8, 9, 10), two, trials=TRIALS, seed=0, objective="worst",
                          store=store)
    pop = evaluate_population("8,9,10", two, trials=TRIALS, seed=0, store=store)
    assert ev.mean == pytest.approx(pop.figure("worst"))
    assert [b.mean for b in ev.per_button] == [b.mean for b in pop.worst.evaluation.per_button]


# -- compare: pairs across person x seed ------------------------------------------------------

def test_compare_pairs_person_x_seed_blocks(store):
    """Two bodies (real evaluations of seeds 0-4 and 10-14 stand in for them) and two layouts:
    block k of one layout is block k of the other, and the tests run on those blocks."""
    p = DEFAULT_PERSON
    people = (replace(p, name="A"), _other_body(p, "B"))
    pops = []
    for lay in ("8,9,10", "3,9,17"):
        a = evaluate_cached(lay, trials=5, seed=0, store=store)
        b = evaluate_cached(lay, trials=5, seed=10, store=store)
        pops.append(Population(a.layout, (PersonEvaluation(people[0], 0.5, a),
                                          PersonEvaluation(people[1], 0.5, b))))
    cmp = comparison_of(pops)
    samples = cmp.samples
    assert [len(x) for x in samples] == [10, 10]
    for j, pop in enumerate(pops):                    # person-major: A's 5 seeds, then B's
        assert samples[j] == pop.people[0].evaluation.per_trial + pop.people[1].evaluation.per_trial
    (pair,) = cmp.pairs
    (expected,) = wilcoxon_pairs(samples)
    assert (pair.statistic, pair.p) == (expected.statistic, expected.p)
    assert pair.mean_diff == pytest.approx(sum(x - y for x, y in zip(*samples)) / 10)
    assert cmp.friedman == friedman(samples)
    out = cmp.to_json()
    assert out["sample"]["n"] == 10 and out["sample"]["people"] == ["A", "B"]
    assert out["layouts"][0]["sample"] == list(samples[0])
    assert [q["name"] for q in out["layouts"][1]["people"]] == ["A", "B"]


def test_compare_over_same_body_people_counts_each_trial_once(two, store):
    cmp = compare_layouts(["8,9,10", "3,9,17"], task=two, trials=5, store=store)
    alone = compare_layouts(["8,9,10", "3,9,17"], task=builtin_design("method-three"),
                            trials=5, store=store)
    assert cmp.several_people and not alone.several_people
    assert cmp.samples == alone.samples                # not each trial twice
    assert cmp.pairs == alone.pairs
    assert [e.mean for e in cmp.evaluations] == pytest.approx([e.mean for e in alone.evaluations])
    assert "light user" in cmp.table() and "person x seed" in cmp.table()


# -- check ------------------------------------------------------------------------------------

def test_check_max_worst_judges_the_worst_off_person(two, store):
    r = check_layout("3,9,17", Budgets(max_effort=50.0, max_worst=50.0), design=two,
                     trials=TRIALS, store=store)
    worst = r.layout.worst
    assert r.passed and r.results[1].value == pytest.approx(worst.evaluation.mean)
    limit = worst.evaluation.mean * 0.99
    r = check_layout("3,9,17", Budgets(max_effort=50.0, max_worst=limit), design=two,
                     trials=TRIALS, store=store)
    assert [x.name for x in r.failed] == ["max_worst"]
    assert f"person {worst.person.name!r}" in r.results[1].message
    out = r.to_json()
    assert [q["name"] for q in out["people"]] == ["light user", "heavy user"]
    assert [q["share"] for q in out["people"]] == [0.25, 0.75]


def test_check_max_worst_on_the_command_line(sessions, two_file, tmp_path):
    xml = tmp_path / "fatigue.xml"
    p = studio(sessions, "check", "--design", str(two_file), "--layout", "3,9,17", "--trials",
               str(TRIALS), "--max-worst", "0.5", "--junit", str(xml), "--json")
    assert p.returncode == 1, p.stderr
    out = json.loads(p.stdout)
    assert out["failed"] == ["max_worst"] and out["budgets"][0]["margin"] > 0
    assert "worst-off person" in out["budgets"][0]["message"]
    assert {q["name"] for q in out["people"]} == {"light user", "heavy user"}
    import xml.etree.ElementTree as ET

    props = {q.get("name"): q.get("value") for q in ET.parse(xml).getroot().iter("property")}
    assert props["people"] == "light user (0.25), heavy user (0.75)"


# -- the JSON of every command --------------------------------------------------------------

def _people_entries(entries, names=("light user", "heavy user")):
    assert [q["name"] for q in entries] == list(names)
    for q in entries:
        assert set(q) >= {"name", "effort", "success_rate"} and set(q["effort"]) >= {"mean", "std"}


def test_evaluate_json_carries_people_beside_the_population(sessions, two_file, two):
    p = studio(sessions, "evaluate", "--design", str(two_file), "--layout", "8,9,10", "--trials",
               "2", "--objective", "worst", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["design"] == two.ident() and out["objective"] == "worst"
    _people_entries(out["people"])
    assert out["effort"]["mean"] == pytest.approx(out["population"]["worst"])
    assert out["population"]["worst_person"] in ("light user", "heavy user")
    assert len(out["per_button"]) == 3 and out["success_rate"] == 1.0
    one = studio(sessions, "evaluate", "--layout", "8,9,10", "--trials", "2", "--json")
    assert "people" not in json.loads(one.stdout)             # one person: as before
    assert json.loads(one.stdout)["effort"]["per_trial"] == out["effort"]["per_trial"]


def test_compare_and_optimize_json_carry_people(sessions, two_file, two):
    p = studio(sessions, "compare", "--design", str(two_file), "--layout", "8,9,10", "--layout",
               "3,9,17", "--trials", "3", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["objective"] == "mean" and out["sample"]["blocks"] == "person x seed"
    for x in out["layouts"]:
        _people_entries(x["people"])
        assert x["effort"]["mean"] == pytest.approx(x["population"]["mean"])
    p = studio(sessions, "optimize", "--design", str(two_file), "--method", "static", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["design"] == two.ident() and out["best_layout"] == [8, 9, 10]
    _people_entries(out["people"])
    assert out["population"]["mean"] == pytest.approx(out["best_effort"])


def test_costmap_json_has_each_person_and_the_population(sessions, two_file):
    p = studio(sessions, "costmap", "--design", str(two_file), "--trials", "1", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert len(out["cells"]) == 18 and out["objective"] == "mean"
    _people_entries(out["people"])
    for q in out["people"]:
        assert [c["cell"] for c in q["cells"]] == list(range(18)) and q["unreachable"] == []
        assert [c["effort_mean"] for c in q["cells"]] == pytest.approx(
            [c["effort_mean"] for c in out["cells"]])
    assert out["unreachable_for"] == {}


def test_a_cell_anyone_cannot_reach_is_unreachable_for_the_population():
    """Two bodies: real cost maps of the method's canvas and of one 0.66 m away (its top-left
    cell out of reach) stand in for a person who reaches everything and one who does not."""
    near = costmap(trials=1)
    far_design = parse_design(METHOD_THREE.replace("distance = 0.58", "distance = 0.66"))
    far = costmap(trials=1, design=far_design)
    assert far[0].effort_mean is None and all(c.effort_mean is not None for c in near)
    p = DEFAULT_PERSON
    people = (PersonCostmap(replace(p, name="tall"), 0.25, tuple(near)),
              PersonCostmap(_other_body(p, "short"), 0.75, tuple(far)))
    for objective in ("mean", "worst"):
        maps = PopulationCostmap(people, objective)
        cells = maps.cells
        assert cells[0].effort_mean is None and maps.unreachable_for(0) == ("short",)
        assert cells[0].success_rate == pytest.approx(0.25 * near[0].success_rate)
        for k in range(18):
            if far[k].effort_mean is None:
                assert cells[k].effort_mean is None
                continue
            pair = (near[k].effort_mean, far[k].effort_mean)
            want = 0.25 * pair[0] + 0.75 * pair[1] if objective == "mean" else max(pair)
            assert cells[k].effort_mean == pytest.approx(want)
        out = maps.summary_json()
        assert out["unreachable_for"]["0"] == ["short"]
        assert out["people"][1]["unreachable"] == [c.cell for c in far if c.effort_mean is None]


@pytest.mark.parametrize("command, args", [
    ("evaluate", ["--layout", "8,9,10"]),
    ("compare", ["--layout", "8,9,10", "--layout", "3,9,17"]),
    ("costmap", []),
    ("optimize", ["--method", "static"]),
    ("report", ["--layout", "8,9,10", "--out", "r.html"]),
])
def test_a_bad_objective_is_one_line_and_exit_2(tmp_path, command, args):
    p = studio(tmp_path, command, *args, "--objective", "best", timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "'best' is not an objective; expected mean or worst" in lines[0]
    assert p.stdout == "" and not (tmp_path / "studio.sqlite").exists()


# -- the report ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def people_report(two, store):
    rep = build_report(["8,9,10", "3,9,17"], design=two, trials=TRIALS, costmap_trials=1,
                       store=store, objective="worst")
    return rep, render_html(rep)


def test_the_report_breaks_the_population_down(people_report):
    rep, page = people_report
    assert rep.objective == "worst" and len(rep.populations) == 2
    people = page[page.index('<section id="people">'):page.index('<section id="provenance">')]
    for text in ("light user", "heavy user", "0.25", "0.75", "worst-off person",
                 "population", "<code>worst</code>", "person x seed"):
        assert text in people, text
    for j, pop in enumerate(rep.populations):
        assert f"{pop.people[0].evaluation.mean:.3f}" in people
        assert rep.evaluations[j].mean == pytest.approx(pop.figure("worst"))
    assert 'id="costmap-person-0"' in page and 'id="costmap-person-1"' in page
    provenance = page[page.index('<section id="provenance">'):]
    assert "light user: share 0.25" in provenance and "worst:" in provenance
    summary = rep.summary_json()
    assert summary["objective"] == "worst" and summary["people"] == ["light user", "heavy user"]
    _people_entries(summary["layouts"][0]["people"])
    assert summary["comparison"]["sample"]["n"] == TRIALS


def test_the_report_draws_any_design(store):
    design = parse_design((ROOT / "docs" / "designs" / "settings-panel.toml").read_text(),
                          source="settings-panel.toml")
    rep = build_report(["21,2,3,4"], design=design, trials=1, costmap_trials=1, store=store)
    page = render_html(rep)
    section = page[page.index('<section id="design">'):page.index('<section id="people">')]
    assert section.count('class="cellno"') == 32 and section.count('class="forbidden"') == 4
    assert section.count('class="legend"') == 4 and "ok (pinned)" in section
    for text in ("menu &rarr; ok &times; 3", "menu &rarr; back &rarr; cancel &times; 1",
                 "0.04 m", "0.08 m", "cells 0, 7, 24, 31 forbidden", "ok pinned to cell 21",
                 "the model as built"):
        assert text in section, text
    assert len(rep.costmap) == 32 and rep.evaluations[0].layout == (21, 2, 3, 4)
    assert [b.name for b in rep.evaluations[0].per_button] == ["ok", "cancel", "menu", "back"]


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="Debian's chromium is not installed")
def test_the_people_report_opens_in_chromium_without_errors(browser, people_report, tmp_path):
    out = tmp_path / "people.html"
    out.write_text(people_report[1], encoding="utf-8")
    errors: list[str] = []
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(out.resolve().as_uri())
        for fig in ("costmap-figure", "costmap-person-0", "costmap-person-1",
                    "boxplot-figure"):
            page.wait_for_selector(f"#{fig} .main-svg", timeout=60_000)
        people = page.locator("#people").inner_text()
        assert "light user" in people and "heavy user" in people
        assert "worst-off person" in people
        assert page.locator("#design svg.canvas.design text.cellno").count() == 18
        page.wait_for_timeout(300)      # let any late script error surface
    finally:
        page.close()
    assert errors == []


# -- optimizers on a population ----------------------------------------------------------------

BODIES = METHOD_THREE.replace('name = "method-three"', 'name = "two bodies"') + """
[[people]]
name = "small left"
arm = "left"
sex = "female"
percentile = 5
[[people]]
name = "tall right"
sex = "male"
percentile = 95
"""


@pytest.mark.parametrize("objective", ["mean", "worst"])
def test_optimizers_minimize_the_population_figure(objective, store):
    """Every layout an optimizer scores on a design with two bodies is scored by the
    population objective; the best it reports is that figure for every person's trials."""
    from studio.optimize import OptimizeConfig, run_optimization

    bodies = parse_design(BODIES, source="bodies.toml")
    result = run_optimization(OptimizeConfig("random", design=bodies, budget=3, seed=2,
                                             objective=objective), store=store)
    assert result.evaluations == 3
    pop = evaluate_population(result.best_layout, bodies, trials=1, seed=2, store=store)
    small, tall = (p.evaluation.mean for p in pop.people)
    assert small != tall                        # two bodies, two different efforts
    assert result.best_effort == pytest.approx(pop.figure(objective))
    with pytest.raises(Exception, match="fresh seeds over a population"):
        run_optimization(OptimizeConfig("random", design=bodies, budget=2, fresh_seeds=True))
