"""The studio's People folder on a real server and store: each person's F beside the
population figure, the selected person's arm in the 3D view, their cost map, adding and
removing people through the design's reader, and jobs and comparisons on the population."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from studio.app.people_form import NewPerson, add_person, remove_person
from studio.design.design import DesignError, load_design
from studio.evaluate.population import body_of, evaluate_population, score_population
from studio.sim.scene import person_scale

ROOT = Path(__file__).resolve().parents[1]
THREE_PEOPLE = load_design(ROOT / "docs" / "designs" / "three-people.toml")
LEFT, MIDDLE, LARGE = range(3)       # the design's people, in order

from apphelpers import start_studio, wait_for  # noqa: E402


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = start_studio(tmp_path_factory.mktemp("people-sessions"), design=THREE_PEOPLE,
                     design_source="three-people.toml")
    yield a
    a.stop()


@pytest.fixture
def people(app):
    """The module's studio on the three-people design, the first person selected."""
    if app.state.design != THREE_PEOPLE:
        app.tabs.design.open_design(THREE_PEOPLE, "three-people.toml")
    app.tabs.layout.people.select(LEFT)
    app.tabs.layout.people.set_objective("mean")
    assert app.wait_idle(120)
    return app


def toggle_costmap(app, on: bool) -> None:
    layout = app.tabs.layout
    layout.gui_costmap.value = on
    layout._on_costmap_toggle(type("Event", (), {"target": layout.gui_costmap})())


def drawn(app) -> dict[str, np.ndarray]:
    """The drawn skeleton: body name -> the position of its node in the viser scene."""
    return {h.name.rsplit("/", 1)[-1]: np.asarray(h.position) for h in app.view._frames
            if h.name.startswith("/studio/skeleton/")}


# -- pure ---------------------------------------------------------------------------------
def test_adding_and_removing_people_goes_through_the_designs_reader():
    d = add_person(THREE_PEOPLE, NewPerson("child", "left", "female", "1", 0.5, 2), "x")
    assert d.people[-1].name == "child" and d.people[-1].percentile == 1
    assert d.people[-1].strength == 0.5 and d.hash != THREE_PEOPLE.hash
    assert remove_person(d, 3, "x") == THREE_PEOPLE
    with pytest.raises(DesignError, match=r"people\[3\]\.percentile"):
        add_person(THREE_PEOPLE, NewPerson("x", "right", "male", "abc"), "x")
    with pytest.raises(DesignError, match="only person"):
        remove_person(load_design("method-three"), 0, "x")


# -- on the server ------------------------------------------------------------------------
def test_three_people_show_three_efforts_whose_worst_is_the_populations(people):
    app, st = people, people.state
    pop = evaluate_population(st.layout.cells, THREE_PEOPLE, trials=1, seed=st.seed)
    shown = st.population
    assert [p.evaluation.mean for p in shown.people] == [p.evaluation.mean for p in pop.people]
    assert shown.worst.person == pop.worst.person
    assert shown.worst.evaluation.mean == pop.worst.evaluation.mean
    assert shown.figure("mean") == pytest.approx(pop.mean, rel=1e-12)
    text = app.tabs.layout.people.gui_population.content
    rows = [line for line in text.splitlines() if line.startswith("| ") and "Person" not in line]
    assert len(rows) == 3
    for row, p in zip(rows, pop.people):
        assert f"| {p.evaluation.mean:.3f} |" in row
    worst_row = rows[[p.person for p in pop.people].index(pop.worst.person)]
    assert "(worst-off)" in worst_row and sum("worst-off" in r for r in rows) == 1
    assert f"Population F = {pop.mean:.3f}" in text
    # Under worst, the figure is the worst-off person's F.
    assert app.tabs.layout.people.set_objective("worst")
    assert f"Population F = {pop.worst.evaluation.mean:.3f}" in \
        app.tabs.layout.people.gui_population.content
    # The editor's F is the selected person's; choosing another shows theirs at once.
    assert st.evaluation.mean == pop.people[LEFT].evaluation.mean
    assert app.tabs.layout.people.select(LARGE) and app.wait_idle(120)
    assert st.evaluation.mean == pop.people[LARGE].evaluation.mean
    assert f"F = {pop.people[LARGE].evaluation.mean:.3f}" in app.tabs.layout.gui_effort.content
    assert st.replay.body == app.drawing.scene.body_hash


def test_the_left_handed_person_is_drawn_left_and_smaller(people):
    app = people
    assert app.drawing.scene.body.arm == "left"
    left = drawn(app)
    assert "humerus_l" in left and "humerus_r" not in left
    assert app.tabs.layout.people.select(LARGE) and app.wait_idle(120)
    assert app.drawing.scene.body.arm == "right"
    large = drawn(app)
    assert "humerus_r" in large and "humerus_l" not in large
    # The body faces -y and its right is -x: the left shoulder is on +x, the right on -x.
    assert left["humerus_l"][0] > 0.1 and large["humerus_r"][0] < -0.1
    # The upper arm (shoulder to elbow, at the same rest angles) by the people's scales.
    upper_left = np.linalg.norm(left["ulna_l"] - left["humerus_l"])
    upper_large = np.linalg.norm(large["ulna_r"] - large["humerus_r"])
    ratio = person_scale(THREE_PEOPLE.people[LEFT]) / person_scale(THREE_PEOPLE.people[LARGE])
    assert upper_left / upper_large == pytest.approx(ratio, rel=1e-6)
    assert ratio < 0.8
    # The canvas stays where it was: it is placed from the eyes, which no body moves.
    assert np.allclose(app.view.cell_world(0), app.scene.cell_world(0))


def test_a_bad_person_is_refused_with_one_line_and_changes_nothing(people):
    app, st = people, people.state
    folder = app.tabs.layout.people
    for new, words in [(NewPerson("kid", "left", "female", "0"), "people[3].percentile = 0"),
                       (NewPerson("kid", "left", "(none)", "50"), "people[3].sex is missing"),
                       (NewPerson("50th-percentile man"), "people[3].name"),
                       (NewPerson("kid", share=0.0), "people[3].share = 0.0"),
                       (NewPerson("kid", "right", "male", "x"), 'people[3].percentile = "x"')]:
        before = (st.design, st.layout, st.version, st.person, st.draft, st.evaluation,
                  app.drawing, len(st.history))
        assert folder.add(new) is False, words
        line = st.people_message
        assert words in line and len(line.splitlines()) == 1, (line, words)
        # The design by its name, the person as the People list numbers them (1-based).
        assert line.startswith(f"Not added: design '{THREE_PEOPLE.name}', person 4")
        assert line in folder.gui_message.content
        assert (st.design, st.layout, st.version, st.person, st.draft, st.evaluation,
                app.drawing, len(st.history)) == before
    # A good one is a new design (new hash, the form follows), selected and evaluated.
    assert folder.add(NewPerson("tall woman", "right", "female", "95", 1.2, 0.5))
    assert app.wait_idle(120)
    assert len(st.design.people) == 4 and st.design.hash != THREE_PEOPLE.hash
    assert st.person == 3 and st.selected.name == "tall woman"
    assert st.draft.people[-1]["percentile"] == 95 and len(st.population.people) == 4
    assert app.drawing.scene.body == app.scenes.of(st.design, st.selected).body
    # Removing it gives back the three people's design; the last person cannot go.
    assert folder.remove(3) and app.wait_idle(120)
    assert st.design == THREE_PEOPLE and st.person < 3
    app.tabs.layout.undo()                      # undo goes back through people edits too
    assert app.wait_idle(120) and len(st.design.people) == 4


def test_the_cost_map_is_the_selected_persons_with_cells_out_of_reach(people):
    app, st = people, people.state
    assert app.tabs.design.set_canvas("distance", 0.66) and app.wait_idle(120)
    assert len(st.design.people) == 3
    toggle_costmap(app, True)
    wait_for(lambda: st.costmap is not None and st.costmap_body == body_of(st.selected), 180,
             "the left-handed person's cost map")
    out = [c.cell for c in st.costmap if c.effort_mean is None]
    assert out, "at 0.66 m the 5th-percentile woman cannot reach the far cells"
    labels = app.view._tile_labels
    # The state holds the cost map before the view has drawn it: wait for the drawing.
    wait_for(lambda: all(labels[c].text == "out of reach" and labels[c].visible for c in out)
             and all(labels[c.cell].text == f"{c.effort_mean:.2f}" for c in st.costmap
                     if c.effort_mean is not None), 60, "the cost map's labels on the canvas")
    wait_for(lambda: "out of reach for 5th-percentile woman"
             in app.tabs.layout.gui_costmap_legend.content, 60, "the cost map's legend")
    # The 95th-percentile man reaches more of them.
    assert app.tabs.layout.people.select(LARGE)
    wait_for(lambda: st.costmap_body == body_of(st.selected), 180, "his cost map")
    assert len([c for c in st.costmap if c.effort_mean is None]) < len(out)
    toggle_costmap(app, False)


def test_a_job_with_objective_worst_optimizes_the_population(people):
    app = people
    assert app.tabs.layout.people.set_objective("worst")
    assert "objective worst" in app.tabs.jobs.gui_design.content
    job = app.tabs.jobs.start_job("random", 2)
    wait_for(lambda: app.store.get_job(job).status in ("done", "failed"), 300, "the job")
    j = app.store.get_job(job)
    assert j.status == "done", j.error
    assert j.config["objective"] == "worst" and j.config["design_hash"] == THREE_PEOPLE.hash
    worst = score_population(j.best_layout, THREE_PEOPLE, trials=1, seed=0, objective="worst")
    mean = score_population(j.best_layout, THREE_PEOPLE, trials=1, seed=0, objective="mean")
    assert j.best_effort == pytest.approx(worst.mean, rel=1e-9) and worst.mean > mean.mean


def test_compare_runs_on_the_sessions_people(people):
    app = people
    # Saved on the design without people: the same task, so Compare offers them.
    one = replace(THREE_PEOPLE, people=load_design("method-three").people)
    assert one.task_hash == THREE_PEOPLE.task_hash and one.hash != THREE_PEOPLE.hash
    app.store.save_layout("people a", (7, 8, 9), one)
    app.store.save_layout("people b", (1, 2, 3), one)
    app.tabs.sessions.refresh_layouts()
    assert {"people a", "people b"} <= set(app.tabs.compare.boxes)
    assert app.tabs.layout.people.set_objective("worst")
    job = app.tabs.compare.start_compare(["people a", "people b"], trials=2)
    assert job is not None, app.tabs.compare.gui_result.content
    wait_for(lambda: app.tabs.compare.shown == job, 300, "the comparison")
    j = app.store.get_job(job)
    assert j.config["design_hash"] == THREE_PEOPLE.hash and j.config["objective"] == "worst"
    assert j.result["objective"] == "worst"
    assert j.result["sample"]["people"] == [p.name for p in THREE_PEOPLE.people]
    assert j.result["sample"]["n"] == 2 * 3                 # person x seed blocks
    text = app.tabs.compare.gui_result.content
    assert "Worst-off" in text and "objective **worst**" in text
