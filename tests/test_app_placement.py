"""The Layout tab's Placement folder: a design with canvas ranges is worked on at one
placement at a time; choosing another moves the canvas in the 3D view and evaluates the
layout there (the studio server, no browser)."""

from __future__ import annotations

from pathlib import Path

import pytest
from apphelpers import start_studio, wait_for

from studio.app.service import compute_people
from studio.design.design import builtin_design, load_design

ROOT = Path(__file__).resolve().parents[1]
RANGED = load_design(ROOT / "docs" / "designs" / "panel-placement.toml")


@pytest.fixture
def app(tmp_path):
    a = start_studio(tmp_path / "sessions", design=RANGED)
    yield a
    a.stop()


def means(results) -> list[float]:
    return [r.evaluation.mean for r in results]


def test_the_placement_folder_moves_the_canvas_and_evaluates_the_layout_there(app):
    folder = app.tabs.layout.placement
    st = app.state
    assert folder.gui_folder.visible and st.ranged == RANGED
    assert [k for k, dd in folder.gui_keys.items() if dd.visible] == ["distance", "up"]
    assert folder.gui_keys["up"].options == ("-0.3", "-0.2", "-0.1", "0", "0.1")
    assert st.design.placement == RANGED.default_placement        # the ranges' middle
    assert not st.design.ranges                                   # worked on at one placement
    cells = st.layout.cells

    folder.choose({"up": 0.1})
    assert app.wait_idle(120)
    assert st.design.canvas.up == pytest.approx(0.1)
    assert st.design.canvas.distance == pytest.approx(RANGED.default_placement["distance"])
    assert app.view.design.canvas.up == pytest.approx(0.1)       # the 3D view draws it there
    assert folder.gui_keys["up"].value == "0.1"
    assert "Canvas placed at distance 0.58 m, up +0.10 m" in app.tabs.layout.gui_message.content
    assert st.layout.cells == cells
    # (the studio's planner is not shared across threads: wait for its idle-time work)
    wait_for(app.eval_worker.background_idle, 120, "the idle-time simulation")
    want = compute_people(RANGED.at({"up": 0.1}), cells, 0)
    assert means(st.results) == means(want.results)
    assert means(st.results) != means(compute_people(RANGED.at({}), cells, 0).results)

    folder.choose({"up": 0.05})                                   # off the grid: refused
    assert "not on canvas.up's grid -0.3 to 0.1 step 0.1" in app.tabs.layout.gui_message.content
    assert st.design.canvas.up == pytest.approx(0.1)

    app.tabs.layout.undo()                                        # back to the middle
    assert app.wait_idle(120)
    assert st.design.placement == RANGED.default_placement and folder.gui_folder.visible

    app.tabs.layout.set_design(builtin_design("method-three"))    # a fixed canvas
    assert app.wait_idle(120)
    assert st.ranged is None and not folder.gui_folder.visible
    folder.choose({"up": 0.1})
    assert "this design's canvas is fixed" in app.tabs.layout.gui_message.content


def test_the_placement_map_overlay_marks_every_placement_with_the_layouts_f(app):
    from studio.evaluate.placement import placement_map

    folder, st = app.tabs.layout.placement, app.state
    event = type("Event", (), {"target": folder.gui_map})()
    folder.gui_map.value = True
    folder._on_map_toggle(event)
    wait_for(lambda: st.placement_map is not None and len(app.view._placement_marks) == 30,
             300, "the placement map's 15 spheres and their labels")
    assert app.wait_idle(120)
    wait_for(app.eval_worker.background_idle, 120, "the idle-time simulation")
    want = placement_map(st.layout.cells, RANGED, "planner", trials=1, seed=0)
    person = st.person
    f = [p.people[person].evaluation for p in want.pops]
    labels = [node.text for node in app.view._placement_marks[1::2]]
    assert labels == [f"{e.mean:.2f}" if e.success_rate >= 1 else "failed" for e in f]
    lowest = min((e.mean, k) for k, e in enumerate(f) if e.success_rate >= 1)[1]
    assert f"lowest {f[lowest].mean:.2f}" in folder.gui_map_legend.content
    # A sphere sits at each placement's canvas centre: higher placements higher up.
    z = {tuple(pl.items()): node.position[2]
         for pl, node in zip(want.placements, app.view._placement_marks[0::2])}
    assert z[(("distance", 0.58), ("up", 0.1))] - z[(("distance", 0.58), ("up", -0.3))] \
        == pytest.approx(0.4, abs=1e-6)
    # Another layout is mapped again; hiding the overlay removes the spheres.
    assert app.tabs.layout.move(0, 1) and app.wait_idle(120)
    wait_for(lambda: st.placement_map_key == (RANGED.hash, st.layout.cells, 0)
             and len(app.view._placement_marks) == 30, 300, "the new layout's map")
    folder.gui_map.value = False
    folder._on_map_toggle(event)
    assert app.view._placement_marks == [] and folder.gui_map_legend.content == ""


def test_a_job_on_a_ranged_design_searches_its_placements_and_loads_the_best_one(tmp_path):
    """*Search placements too* (ticked by default): the job optimizes the ranged design
    over placements x layouts, and *Load best* moves the canvas to the best placement;
    unticked, the job searches the placement in use only."""
    design = load_design(ROOT / "docs" / "designs" / "placement-tradeoff.toml")
    app = start_studio(tmp_path / "sessions", design=design)
    try:
        jobs = app.tabs.jobs
        wait_for(lambda: jobs.gui_placements.visible, 60, "the placements checkbox")
        assert "over its 6 placements" in jobs.gui_design.content
        job = jobs.start_job("random", 8)
        assert job is not None
        wait_for(lambda: app.store.get_job(job).status == "done", 300, "the joint job")
        res = app.store.get_job(job).result
        assert res["placements"] == 6 and res["placement"] in design.placements()
        assert jobs.load_job_result(job)
        st = app.state
        assert st.ranged is not None and st.design.placement == res["placement"]
        assert st.layout.cells == tuple(res["best_layout"])
        jobs.gui_placements.value = False
        jobs.redraw_methods()
        assert "placements" not in jobs.gui_design.content
        one = jobs.start_job("random", 2)
        wait_for(lambda: app.store.get_job(one).status == "done", 300, "the one-placement job")
        assert "placements" not in app.store.get_job(one).result
    finally:
        app.stop()
