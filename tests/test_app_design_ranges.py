"""The Design tab edits placement ranges: each of [canvas] distance, up, right and tilt is
fixed or a range {min, max, step}; a malformed range gives the design file's one line and
changes nothing; the ranges are saved and reopened with the design, and the Layout tab's
Placement folder offers their placements (the studio server, no browser)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from apphelpers import start_studio

from studio.app.designform import Draft, form_words
from studio.design.design import (
    MAX_PLACEMENTS,
    DesignError,
    builtin_design,
    load_design,
    parse_design,
)

ROOT = Path(__file__).resolve().parents[1]
RANGED = load_design(ROOT / "docs" / "designs" / "panel-placement.toml")
THREE = builtin_design("method-three")


# -- the draft -----------------------------------------------------------------------------
def test_a_ranged_designs_draft_is_that_design_and_its_file():
    draft = Draft.of(RANGED)
    assert draft.is_range("up") and draft.is_range("distance") and not draft.is_range("tilt")
    assert draft.check("form") == RANGED and draft.check("form").hash == RANGED.hash
    assert parse_design(json.dumps(draft.data()), source="form", fmt="json") == RANGED


def test_a_fixed_value_turns_into_a_range_around_it_and_back():
    draft = Draft.of(THREE)
    draft.make_range("up")
    assert draft.canvas["up"] == {"min": -0.1, "max": 0.1, "step": 0.1}
    draft.make_range("distance")                  # 0.58 m: 0.48 to 0.68
    draft.make_range("tilt")
    d = draft.check("form")
    assert d.placement_ranges == {"distance": (0.48, 0.58, 0.68), "up": (-0.1, 0.0, 0.1),
                                  "tilt": (-10.0, 0.0, 10.0)}
    assert d.at({}).canvas == THREE.canvas        # the middle: where the canvas was
    draft.set_range("up", "max", "0.3")           # as typed: text that is a number
    assert draft.check("form").placement_ranges["up"] == (-0.1, 0.0, 0.1, 0.2, 0.3)
    again = draft.copy()
    again.make_fixed("up")                        # the middle of -0.1 ... 0.3
    assert again.canvas["up"] == pytest.approx(0.1)
    draft.make_fixed("up", 0.0)                   # the value given (where the canvas is)
    draft.make_fixed("up", 0.2)                   # a fixed value stays
    draft.make_fixed("distance")
    draft.make_fixed("tilt")
    assert draft.check("form") == THREE and draft.check("form").hash == THREE.hash
    small = Draft.of(THREE)
    small.canvas["distance"] = 0.05               # no room below it: the range goes up
    small.make_range("distance")
    assert small.canvas["distance"] == {"min": 0.05, "max": 0.25, "step": 0.1}
    with pytest.raises(ValueError):
        small.make_range("width")


# -- the Design tab on a running studio ----------------------------------------------------
@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = start_studio(tmp_path_factory.mktemp("ranges-sessions"))
    yield a
    a.stop()


def fresh(app) -> None:
    app.tabs.design.open_design(THREE, "method-three")
    assert app.wait_idle(120) and app.state.ranged is None


def shown_placements(app) -> dict[str, tuple[str, ...]]:
    folder = app.tabs.layout.placement
    if not folder.gui_folder.visible:
        return {}
    return {k: dd.options for k, dd in folder.gui_keys.items() if dd.visible}


# (what the designer does in the form, the words of the design file's line)
MALFORMED = [
    (lambda t: t.set_canvas_range("up", "min", "low"), 'canvas.up.min = "low" is not allowed; '
                                                       "expected a number -2 to 2 metres"),
    (lambda t: t.set_canvas_range("up", "min", 0.2), "expected a range with min < max (metres)"),
    (lambda t: t.set_canvas_range("up", "step", 0.03), "a step that divides max - min = 0.2 "
                                                        "metres into a whole number of steps"),
    (lambda t: t.set_canvas_range("up", "step", 0.0), "canvas.up.step = 0.0 is not allowed; "
                                                       "expected a positive number metres"),
    (lambda t: t.set_canvas_range("distance", "min", 0.0), "canvas.distance.min = 0.0 is not "
                                                           "allowed; expected a number > 0"),
    (lambda t: t.set_canvas_range("tilt", "max", 90.0), "canvas.tilt.max = 90.0 is not allowed; "
                                                         "expected a number -80 to 80 degrees"),
    (lambda t: t.set_canvas_range("tilt", "step", 0.1),               # 3 x 201 placements
     f'canvas.up x canvas.tilt = "603 placements" is not allowed; expected at most '
     f"{MAX_PLACEMENTS} placements in all"),
]


@pytest.mark.parametrize("edit, words", MALFORMED,
                         ids=["not a number", "min not below max", "step off the grid",
                              "step zero", "distance zero", "tilt too far", "too many"])
def test_a_malformed_range_shows_the_files_one_line_and_keeps_what_is_saved(
        app, tmp_path, monkeypatch, edit, words):
    tab, st = app.tabs.design, app.state
    monkeypatch.chdir(tmp_path)
    fresh(app)
    for key in ("up", "tilt"):
        assert tab.set_canvas_mode(key, "range")
    assert app.wait_idle(120) and st.ranged is not None
    assert tab.save_design() is not None
    before = (st.design, st.ranged, st.layout, app.store.list_designs(), shown_placements(app))
    assert edit(tab) is False
    message = st.design_error
    Path("form.json").write_text(json.dumps(st.draft.data()))   # the same data as a file
    with pytest.raises(DesignError) as file_error:
        load_design("form.json")
    assert message == form_words(str(file_error.value), st.draft.name)
    assert words in message and len(message.splitlines()) == 1, (message, words)
    assert message.startswith("design 'method-three': canvas.")
    assert message in tab.gui_error.content
    assert (st.design, st.ranged, st.layout, app.store.list_designs(),
            shown_placements(app)) == before
    assert tab.save_design() is None and "Not saved" in tab.gui_file_message.content


def test_a_range_typed_in_the_form_is_offered_saved_and_reopened(app, tmp_path):
    tab, st, folder = app.tabs.design, app.state, app.tabs.layout.placement
    fresh(app)
    assert not folder.gui_folder.visible and tab.gui_modes["up"].value == "fixed"
    # Up becomes a range around its value; the Placement folder offers its three heights.
    assert tab.set_canvas_mode("up", "range") and app.wait_idle(120)
    assert tab.gui_modes["up"].value == "range" and not tab.gui_canvas["up"].visible
    assert [tab.gui_ranges["up"][p].value for p in ("min", "max", "step")] == [-0.1, 0.1, 0.1]
    assert shown_placements(app) == {"up": ("-0.1", "0", "0.1")}
    assert st.ranged.placement_ranges == {"up": (-0.1, 0.0, 0.1)}
    assert st.design.canvas == THREE.canvas and st.design.placement == {"up": 0.0}
    assert "3 placements of its canvas" in tab.gui_status.content
    # A wider range and a distance range: every placement is offered.
    assert tab.set_canvas_range("up", "min", -0.3) and tab.set_canvas_mode("distance", "range")
    assert app.wait_idle(120)
    assert shown_placements(app) == {"distance": ("0.48", "0.58", "0.68"),
                                     "up": ("-0.3", "-0.2", "-0.1", "0", "0.1")}
    # The Layout tab puts the canvas at one; an edit of the form keeps that placement.
    folder.choose({"up": -0.2, "distance": 0.48})
    assert app.wait_idle(120) and st.design.canvas.up == pytest.approx(-0.2)
    assert app.view.design.canvas.distance == pytest.approx(0.48)
    assert tab.set_canvas_range("up", "max", 0.2) and app.wait_idle(120)
    assert st.design.placement == {"distance": 0.48, "up": -0.2}
    assert shown_placements(app)["up"] == ("-0.3", "-0.2", "-0.1", "0", "0.1", "0.2")
    assert folder.gui_keys["up"].value == "-0.2"
    # Saved (the store keeps the ranges) and reopened from the Designs list.
    assert tab.set_name("ranged three") and app.wait_idle(120)
    ranged = st.ranged
    path = tab.save_design()
    assert parse_design(path.read_text(), fmt="toml") == ranged
    kept = app.store.get_design(ranged.hash).design()
    assert kept == ranged and kept.placement_ranges == ranged.placement_ranges
    label = tab.label_of(ranged)
    fresh(app)
    assert not folder.gui_folder.visible and tab.gui_modes["up"].value == "fixed"
    assert tab.open_listed(label) and app.wait_idle(120)
    assert st.ranged == ranged and st.design.placement == ranged.default_placement
    assert tab.gui_modes["up"].value == tab.gui_modes["distance"].value == "range"
    assert tab.gui_modes["tilt"].value == "fixed" and tab.gui_canvas["tilt"].visible
    assert [tab.gui_ranges["up"][p].value for p in ("min", "max", "step")] == [-0.3, 0.2, 0.1]
    assert shown_placements(app)["distance"] == ("0.48", "0.58", "0.68")
    # Back to fixed: each key keeps the value where the canvas floats; the folder hides.
    folder.choose({"up": 0.1})
    assert app.wait_idle(120)
    assert tab.set_canvas_mode("up", "fixed") and app.wait_idle(120)
    assert st.design.canvas.up == pytest.approx(0.1) and list(st.ranged.placement_ranges) == [
        "distance"]
    assert tab.gui_canvas["up"].visible and tab.gui_canvas["up"].value == pytest.approx(0.1)
    assert tab.set_canvas_mode("distance", "fixed") and app.wait_idle(120)
    assert st.ranged is None and not folder.gui_folder.visible
    assert st.design.canvas.distance == pytest.approx(0.58) and not st.design.ranges
    # Undo in the Layout tab brings the last range back.
    app.tabs.layout.undo()
    assert app.wait_idle(120)
    assert st.ranged is not None and list(st.ranged.placement_ranges) == ["distance"]
    assert shown_placements(app) == {"distance": ("0.48", "0.58", "0.68")}
    assert tab.gui_modes["distance"].value == "range"


def test_a_studio_opened_on_a_ranged_design_shows_its_ranges_in_the_form(tmp_path):
    app = start_studio(tmp_path / "sessions", design=RANGED)
    try:
        tab = app.tabs.design
        assert app.state.draft.check("form") == RANGED
        assert tab.gui_modes["up"].value == "range" and tab.gui_modes["right"].value == "fixed"
        assert [tab.gui_ranges["distance"][p].value for p in ("min", "max", "step")] == [
            0.48, 0.68, 0.1]
        assert tab.gui_ranges["up"]["min"].visible and not tab.gui_ranges["tilt"]["min"].visible
        # An edit that is not of the ranges keeps them (and the placement).
        assert tab.set_canvas("width", 0.7) and app.wait_idle(120)
        assert app.state.ranged.placement_ranges == RANGED.placement_ranges
        assert app.state.design.canvas.width == 0.7
    finally:
        app.stop()


def test_adding_or_removing_a_person_keeps_the_ranges_and_the_placement(tmp_path):
    from studio.app.people_form import NewPerson

    app = start_studio(tmp_path / "sessions", design=RANGED)
    try:
        layout = app.tabs.layout
        layout.placement.choose({"up": -0.3, "distance": 0.48})
        assert app.wait_idle(120)
        assert layout.people.add(NewPerson("tall woman", "right", "female", "95", 1.0, 1.0))
        assert app.wait_idle(120)
        st = app.state
        assert st.ranged is not None and st.ranged.placement_ranges == RANGED.placement_ranges
        assert len(st.ranged.people) == len(RANGED.people) + 1
        assert st.design.placement == {"distance": 0.48, "up": -0.3}
        assert layout.people.remove(0) and app.wait_idle(120)
        assert st.ranged.placement_ranges == RANGED.placement_ranges
        assert [p.name for p in st.design.people] == [p.name for p in RANGED.people[1:]] + [
            "tall woman"]
        assert st.design.placement == {"distance": 0.48, "up": -0.3}
    finally:
        app.stop()
