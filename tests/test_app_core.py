"""The studio's pure parts: editing, export/import, arm drawing, replay data, evaluation path.

(The Design tab's form and design files: ``test_app_design.py``.)"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from studio.app.arm import get_drawing
from studio.app.editing import (
    DropRefused,
    History,
    cell_at,
    default_layout,
    layout_for_design,
    move_button,
    ray_canvas_uv,
)
from studio.app.plots import effort_figure, heatmap_figure
from studio.app.service import compute
from studio.app.sessions import ImportRefused, export_layout, export_text, parse_layout
from studio.app.trial_replay import QUANTITIES, Replay, colormap
from studio.design.design import builtin_design, load_design
from studio.design.geometry import CANVAS, Layout, LayoutError
from studio.design.task import get_task
from studio.errors import StudioError
from studio.evaluate.evaluation import evaluate, get_user
from studio.sim.scene import MUSCLES, get_scene
from studio.sim.simulate import run_rollout

ROOT = Path(__file__).resolve().parents[1]
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"
THREE, FIVE = builtin_design("method-three"), builtin_design("method-five")


@pytest.fixture(scope="module")
def scene():
    return get_scene()


@pytest.fixture(scope="module")
def rollout(scene):
    return run_rollout(scene, get_user("planner", scene), Layout((8, 9, 10)), get_task("three"), 0)


# -- editing ---------------------------------------------------------------------------------
def test_move_button_moves_and_refuses():
    lay = Layout((8, 9, 10))
    assert move_button(lay, 0, 2).cells == (2, 9, 10)
    assert move_button(lay, 1, 9).cells == (8, 9, 10)      # back onto its own cell: no change
    with pytest.raises(DropRefused, match="cell 9 is taken by button 2; button 1 stays in cell 8"):
        move_button(lay, 0, 9)
    with pytest.raises(DropRefused, match="off the canvas; it stays in cell 10"):
        move_button(lay, 2, None)
    with pytest.raises(DropRefused, match="not on the canvas"):
        move_button(lay, 2, 18)
    with pytest.raises(DropRefused, match="no button 4"):
        move_button(lay, 3, 0)


def test_ray_through_a_cell_lands_in_that_cell(scene):
    camera = np.array([-0.35, 0.62, 1.86])
    centre, right, up, normal = (scene.canvas_centre, scene.canvas_right, scene.canvas_up,
                                 scene.canvas_normal)
    for cell in range(CANVAS.n_cells):
        target = scene.cell_world(cell)
        # A point on the camera ray beyond the canvas: the intersection is still the cell centre.
        through = camera + 1.7 * (target - camera)
        uv = ray_canvas_uv(camera, through, centre, right, up, normal)
        assert np.allclose(uv, CANVAS.cell_uv(cell), atol=1e-9)
        assert cell_at(CANVAS, uv) == cell
    # Off the canvas (above it) and a ray pointing away from the canvas.
    above = scene.uv_to_world([0.0, CANVAS.height])[0]
    assert cell_at(CANVAS, ray_canvas_uv(camera, above, centre, right, up, normal)) is None
    assert ray_canvas_uv(camera, camera + normal, centre, right, up, normal) is None


def test_a_design_switch_keeps_cells_and_history_undoes():
    five = layout_for_design(Layout((2, 9, 10)), FIVE)
    assert five.cells == (2, 9, 10, 7, 11)                   # new buttons where five starts them
    assert layout_for_design(five, THREE).cells == (2, 9, 10)
    assert default_layout(THREE).cells == (8, 9, 10) and default_layout(FIVE).cells == (8, 9, 10, 7, 11)
    h = History()
    h.push(THREE, (8, 9, 10))
    h.push(THREE, (8, 9, 10))               # repeated state is stored once
    h.push(FIVE, five.cells)
    assert len(h) == 2
    assert h.pop() == (FIVE, five.cells)
    assert h.pop() == (THREE, (8, 9, 10))
    assert h.pop() is None


def test_a_layout_carried_to_another_grid_keeps_rows_and_columns_and_the_constraints():
    panel = load_design(PANEL)                    # 4 x 8, ok pinned to 21, 0, 7, 24, 31 forbidden
    moved = layout_for_design(Layout((0, 9, 10)), panel)
    # ok is pinned; cancel and menu keep row 1 col 3 and row 1 col 4; back is new.
    assert moved.cells[0] == 21 and moved.cells[1:3] == (11, 12)
    assert len(set(moved.cells)) == 4 and moved.canvas == panel.canvas
    assert all(c not in panel.constraints.forbidden for c in moved.cells)
    # Back to the method's grid: each button at its row and column, clamped to the grid.
    back = layout_for_design(moved, FIVE)
    assert back.cells[:3] == (2 * 6 + 5, 9, 10) and len(set(back.cells)) == 5


def test_a_drop_the_constraints_forbid_is_refused_with_the_constraints_name():
    panel = load_design(PANEL)
    lay = default_layout(panel)
    assert lay.cells == (21, 11, 12, 13)
    with pytest.raises(DropRefused, match=r"^cell 0 is forbidden \(constraints.forbidden\); "
                                          r"button 'menu' cannot use it; it stays in cell 12$"):
        move_button(lay, 2, 0, panel)
    with pytest.raises(DropRefused, match=r"button 'ok' is pinned to cell 21 \(constraints.pinned\)"):
        move_button(lay, 0, 5, panel)
    with pytest.raises(DropRefused, match="cell 11 is taken by button 'cancel'; button 'back' "
                                          "stays in cell 13"):
        move_button(lay, 3, 11, panel)
    assert move_button(lay, 2, 1, panel).cells == (21, 11, 1, 13)
    # The method's designs name their buttons by number, as before.
    with pytest.raises(DropRefused, match="cell 9 is taken by button 2; button 1 stays in cell 8"):
        move_button(Layout((8, 9, 10)), 0, 9, THREE)


# -- export / import -------------------------------------------------------------------------
# A version 1 file as the studio wrote it before designs (the method's tasks only).
V1_FILE = {
    "format": "fatigue-studio-layout", "version": 1, "name": "base", "task": "three", "notes": "",
    "frame": "metres from the canvas centre on the canvas plane; x to the user's right, y up; "
             "buttons in task order",
    "canvas": {"width_m": 0.64, "height_m": 0.36, "distance_m": 0.58, "rows": 3, "cols": 6,
               "button_size_m": 0.1},
    "cells": [8, 9, 10],
    "buttons": [{"button": 1, "cell": 8, "row": 1, "col": 2, "x_m": -0.053333, "y_m": 0.0,
                 "width_m": 0.1, "height_m": 0.1},
                {"button": 2, "cell": 9, "row": 1, "col": 3, "x_m": 0.053333, "y_m": 0.0,
                 "width_m": 0.1, "height_m": 0.1},
                {"button": 3, "cell": 10, "row": 1, "col": 4, "x_m": 0.16, "y_m": 0.0,
                 "width_m": 0.1, "height_m": 0.1}]}


def test_export_positions_are_metres_from_canvas_centre():
    doc = export_layout(Layout((0, 5, 17)), THREE, "corners")
    b = {x["cell"]: x for x in doc["buttons"]}
    # Cell 0: top-left (user's left is negative x), cell 5: top-right, cell 17: bottom-right.
    assert b[0]["x_m"] == pytest.approx(-0.32 + 0.64 / 12, abs=1e-6) and b[0]["y_m"] == pytest.approx(0.12)
    assert b[5]["x_m"] == pytest.approx(0.32 - 0.64 / 12, abs=1e-6) and b[5]["y_m"] == pytest.approx(0.12)
    assert b[17]["y_m"] == pytest.approx(-0.12)
    assert [x["button"] for x in doc["buttons"]] == [1, 2, 3]
    assert doc["canvas"]["width_m"] == 0.64 and b[0]["size_m"] == 0.10
    assert doc["version"] == 2 and doc["design_hash"] == THREE.hash


def test_export_carries_the_design_with_button_names_sizes_and_centres():
    panel = load_design(PANEL)
    doc = export_layout(Layout((21, 1, 2, 30), panel.canvas), panel, "panel", "first try")
    assert doc["design"] == panel.to_dict() and doc["design_hash"] == panel.hash
    assert [(b["name"], b["size_m"], b["cell"]) for b in doc["buttons"]] == [
        ("ok", 0.06, 21), ("cancel", 0.06, 1), ("menu", 0.04, 2), ("back", 0.08, 30)]
    ok = doc["buttons"][0]                    # cell 21: row 2, col 5 of a 0.8 x 0.4 m canvas
    assert (ok["row"], ok["col"]) == (2, 5)
    assert ok["x_m"] == pytest.approx(-0.4 + 5.5 * 0.1) and ok["y_m"] == pytest.approx(0.2 - 2.5 * 0.1)
    assert doc["canvas"]["up_m"] == -0.15 and doc["canvas"]["rows"] == 4
    imp = parse_layout(json.dumps(doc).encode())
    assert imp.design == panel and imp.layout.cells == (21, 1, 2, 30) and imp.notes == "first try"
    with pytest.raises(LayoutError, match="constraints.forbidden"):
        export_layout(Layout((21, 1, 2, 0), panel.canvas), panel)


def test_import_round_trip_and_positions_only():
    text = export_text(Layout((3, 14, 7, 0, 16)), FIVE, "five good", "notes here")
    assert parse_layout(text.encode()) == ("five good", FIVE, "notes here",
                                           Layout((3, 14, 7, 0, 16)))
    doc = json.loads(text)
    del doc["cells"]                       # a VR app may hand back only positions
    imp = parse_layout(json.dumps(doc))
    assert imp.layout.cells == (3, 14, 7, 0, 16) and imp.design == FIVE


def test_a_version_1_file_still_imports():
    imp = parse_layout(json.dumps(V1_FILE).encode())
    assert imp == ("base", THREE, "", Layout((8, 9, 10)))
    five = {**V1_FILE, "task": "five", "cells": [0, 1, 2, 3, 4]}
    del five["buttons"]
    assert parse_layout(json.dumps(five)).design == FIVE


@pytest.mark.parametrize("version", [1, 2])
@pytest.mark.parametrize("mutate, message", [
    (lambda d: "not json {", "not valid JSON"),
    (lambda d: json.dumps([1, 2]), "expected an object"),
    (lambda d: {**d, "format": "other"}, "format is 'other'"),
    (lambda d: {**d, "version": 7}, "version is 7"),
    (lambda d: {**d, "name": "../../etc/passwd"}, "not allowed"),
    (lambda d: {**d, "cells": [8, 8, 10]}, "disagree|used twice"),
    (lambda d: {**d, "buttons": d["buttons"][:2], "cells": [8, 9]}, "expected 3"),
    (lambda d: {**d, "cells": [8, 9, 11]}, "disagree with the button positions"),
    (lambda d: {**d, "buttons": [{**d["buttons"][0], "x_m": 2.0}] + d["buttons"][1:]},
     "off the canvas"),
    (lambda d: {**d, "buttons": [{**d["buttons"][0], "x_m": d["buttons"][0]["x_m"] + 0.03}]
                + d["buttons"][1:]}, "not at a cell centre"),
    (lambda d: {**d, "buttons": [{**d["buttons"][0], "x_m": "left"}] + d["buttons"][1:]},
     "expected a number"),
    (lambda d: {k: v for k, v in d.items() if k not in ("cells", "buttons")}, "neither cells"),
])
def test_import_refuses_malformed_files(mutate, message, version):
    doc = V1_FILE if version == 1 else export_layout(Layout((8, 9, 10)), THREE, "base")
    bad = mutate(json.loads(json.dumps(doc)))
    content = bad if isinstance(bad, str) else json.dumps(bad)
    with pytest.raises(ImportRefused, match=message):
        parse_layout(content.encode())


@pytest.mark.parametrize("mutate, message", [
    (lambda d: {**d, "task": "seven"}, "task is 'seven'"),
    (lambda d: {**d, "canvas": {**d["canvas"], "width_m": 1.0}}, "canvas width_m is 1.0"),
])
def test_import_refuses_malformed_version_1_files(mutate, message):
    with pytest.raises(ImportRefused, match=message):
        parse_layout(json.dumps(mutate(json.loads(json.dumps(V1_FILE)))).encode())


def test_import_refuses_a_malformed_design_with_its_one_line_and_a_forbidden_layout():
    panel = load_design(PANEL)
    doc = export_layout(Layout((21, 1, 2, 30), panel.canvas), panel, "panel")
    bad = json.loads(json.dumps(doc))
    bad["design"]["buttons"][2]["size"] = 0.2                 # larger than its 0.1 m cell
    with pytest.raises(ImportRefused) as e:
        parse_layout(json.dumps(bad))
    assert str(e.value) == ("design 'layout file': buttons[2].size = 0.2 is not allowed; "
                            "expected a button that fits inside its 0.100 x 0.100 m cell "
                            "(size <= 0.100 m)")
    forbidden = {**doc, "cells": [21, 1, 2, 31]}
    del forbidden["buttons"]
    with pytest.raises(ImportRefused, match=r"cell 31 is forbidden \(constraints.forbidden\)"):
        parse_layout(json.dumps(forbidden))
    nodesign = {k: v for k, v in doc.items() if k != "design"}
    with pytest.raises(ImportRefused, match="has no design"):
        parse_layout(json.dumps(nodesign))


def test_import_refuses_binary_and_huge_files():
    with pytest.raises(ImportRefused, match="not UTF-8"):
        parse_layout(b"\xff\xfe\x00bad")
    with pytest.raises(ImportRefused, match="at most"):
        parse_layout(b" " * (300 * 1024))


# -- drawing ---------------------------------------------------------------------------------
def test_arm_pose_matches_the_simulation(scene):
    drawing = get_drawing(scene)
    assert len(drawing.bodies) > 30 and drawing.n_vertices > 10_000
    names = {b.name for b in drawing.bodies}
    assert {"humerus_r", "ulna_r", "radius_r", "head", "thirdmc_r"} <= names
    data = scene.make_data()
    z = scene.rest_z + np.array([0.5, 0.6, 0.2, -0.3, 0.1, 0.0, 0.1])
    scene.set_posture(data, z)
    pose = drawing.pose(data.qpos.copy())
    assert np.allclose(pose.positions, data.xpos[drawing.posed_ids], atol=1e-12)
    assert np.allclose(pose.quats, data.xquat[drawing.posed_ids], atol=1e-12)
    # Every muscle is drawn, and each path starts at its tendon's first site.
    assert set(pose.segment_muscle) == set(range(len(MUSCLES)))
    m = scene.model
    for k in (0, 15, 22):
        t = drawing.muscle_tendons[k]
        first_site = m.wrap_objid[m.tendon_adr[t]]
        assert m.wrap_type[m.tendon_adr[t]] == mujoco.mjtWrap.mjWRAP_SITE
        seg = pose.segments[pose.segment_muscle == k][0]
        assert np.allclose(seg[0], data.site_xpos[first_site], atol=1e-9)
    # The controller tip drawn on the controller body is the scene's tip site.
    ctrl_pos, ctrl_quat = pose.positions[-1], pose.quats[-1]
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, ctrl_quat)
    assert np.allclose(ctrl_pos + rot.reshape(3, 3) @ drawing.tip_local, scene.tip(data), atol=1e-9)


def test_replay_series_and_quantities(scene, rollout):
    user = get_user("planner", scene)
    rp = Replay.from_rollout(scene, user, rollout)
    assert rp.n == sum(s.steps for s in rollout.segments)
    assert rp.press_steps == tuple(rollout.press_steps) and rp.success
    # The C_eff shares come from the same 3CC-r state as the effort: they sum to one.
    assert np.allclose(rp.share[rp.c_eff > 1e-9].sum(axis=1), 1.0)
    assert rp.frame_at(0.0) == 0 and rp.frame_at(1e6) == rp.n - 1
    assert rp.frame_at(3 * rp.dt) == 2
    for name in QUANTITIES:
        cols = rp.muscle_colors(rp.n // 2, name)
        assert cols.shape == (32, 3) and cols.dtype == np.uint8
    assert not np.array_equal(rp.muscle_colors(0, "activation"), rp.muscle_colors(rp.n - 1, "activation"))
    assert tuple(colormap(np.array([0.0]))[0]) == (68, 1, 84)
    heat = heatmap_figure(rp, "MF", 0.5)
    assert heat.data[0].z.shape == (32, rp.n) and heat.layout.shapes[0].x0 == 0.5
    eff = effort_figure(rp, 0.5)
    assert len(eff.data[1].x) == len(rp.press_steps)


def test_editor_effort_is_the_evaluate_number(scene):
    """The F the editor shows equals `evaluate --design D --trials 1` for the same layout and seed."""
    for cells in ((8, 9, 10), (2, 9, 16)):
        out = compute(THREE, cells, 0, scene=scene)
        ev = evaluate(Layout(cells), THREE, "planner", trials=1, seed=0)
        assert out.evaluation == replace(ev, wall_s=out.evaluation.wall_s)
        assert out.replay.effort == pytest.approx(ev.mean, abs=1e-12)
    assert compute(THREE, (8, 9, 10), 0).evaluation.mean != \
        compute(THREE, (2, 9, 16), 0).evaluation.mean


def test_editor_effort_on_a_design_with_rests_is_the_evaluate_number():
    panel = load_design(PANEL)
    out = compute(panel, (21, 1, 2, 30), 0)
    ev = evaluate((21, 1, 2, 30), panel, "planner", trials=1, seed=0)
    assert out.evaluation == replace(ev, wall_s=out.evaluation.wall_s)
    assert ev.rest_effort > 0 and [b.name for b in ev.per_button] == list(panel.button_names)
    rp = out.replay
    assert rp.names == panel.button_names and len(rp.sequence) == panel.task.presses_per_trial
    assert (rp.step_button == -1).any()                       # the rests are in the replay


def test_bench_hooks_report_median_and_spread():
    from studio.app.studio_bench import (
        drag_to_effort_latency,
        drag_to_effort_latency_4x8,
        replay_frame_time,
    )

    lat = drag_to_effort_latency(repeats=3)
    panel = drag_to_effort_latency_4x8(repeats=2)
    frame = replay_frame_time(repeats=5)
    for d, n in ((lat, 3), (panel, 2), (frame, 5)):
        assert d["repeats"] == n and d["min"] <= d["median"] <= d["max"]
    assert frame["compute_median"] <= frame["max"]
    assert lat["design"] == THREE.ident() and panel["design"] == load_design(PANEL).ident()


def test_serve_refuses_a_network_host_without_the_flag():
    from studio.app.server import is_loopback, serve

    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.4")
    with pytest.raises(StudioError, match="--allow-remote"):
        serve(host="0.0.0.0", port=8080, open_browser=False)


# -- names -------------------------------------------------------------------------------------
def test_design_names_allow_unicode_letters_and_refuse_what_is_unsafe():
    from studio.store.names import NameRefused, design_name, second_name

    assert design_name("  Büro 2 ") == "Büro 2"
    assert design_name("Bu\u0308ro") == "Büro"                # one name, however it was typed
    assert design_name("日本語 layout_v1.2-a") == "日本語 layout_v1.2-a"
    assert design_name("x" * 64) == "x" * 64
    for bad, why in [("x" * 65, "is too long: 65 characters; at most 64"),
                     ("a/b", "contains '/'"), ("a\\b", "contains '\\\\'"),
                     (".env", "starts with '.'"), ("a\x00b", "contains '\\x00'"),
                     ("line\nbreak", "contains '\\n'"), ("", "is empty"), (5, "is not text")]:
        with pytest.raises(NameRefused, match=re.escape(why)):
            design_name(bad)
    assert second_name("centre", {"centre", "centre 2"}) == "centre 3"
    assert len(second_name("y" * 64, {"y" * 64})) == 64


def test_an_imported_file_may_carry_a_unicode_name():
    doc = export_layout(Layout((8, 9, 10)), THREE, "Büro")
    assert parse_layout(json.dumps(doc).encode())[0] == "Büro"


# -- figures -----------------------------------------------------------------------------------
def test_replay_figures_share_their_time_axis_and_say_their_units(scene, rollout):
    from studio.app.plots import C_EFF_LABEL, MUSCLE_FONT_PX

    rp = Replay.from_rollout(scene, get_user("planner", scene), rollout)
    heat, eff = heatmap_figure(rp, "activation", 0.5), effort_figure(rp, 0.5)
    # The same x range and margins: the two playheads stand one above the other.
    assert list(heat.layout.xaxis.range) == list(eff.layout.xaxis.range) == [0.0, rp.duration]
    assert heat.layout.margin == eff.layout.margin and heat.layout.margin.autoexpand is False
    # Each heatmap cell spans its control step [k dt, (k + 1) dt].
    x = np.asarray(heat.data[0].x)
    assert x[0] - rp.dt / 2 == pytest.approx(0.0) and x[-1] + rp.dt / 2 == pytest.approx(rp.duration)
    assert eff.layout.yaxis.title.text == C_EFF_LABEL and "MVC" in C_EFF_LABEL
    for name in QUANTITIES:
        title = heatmap_figure(rp, name, 0.0).data[0].colorbar.title.text
        assert name in title.replace("<br>", " ") or "C_eff" in title
    assert heat.layout.yaxis.tickfont.size == MUSCLE_FONT_PX >= 10 and heat.layout.yaxis.dtick == 1


def test_costmap_png_names_its_trials_and_seed(tmp_path):
    from PIL import Image

    from studio.evaluate.evaluation import CellCost, costmap_png

    cells = [CellCost(c, 1.0 + c / 10, 1.0, 0.8) for c in range(18)]
    path = tmp_path / "map.png"
    costmap_png(cells, str(path), title="Effort per cell, planner user", trials=3, seed=7)
    with Image.open(path) as im:
        assert im.text["Title"] == "Effort per cell, planner user, 3 trials per cell, seed 7"
