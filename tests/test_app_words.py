"""Issue 21 in the studio, in a real browser (Debian's chromium, a real viser server):
every figure says its unit, which way is better and what it compares with; the glossary;
the user's-eye view with no cell hidden; and the studio defects found on the way, each
with a test that failed before its fix."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from apphelpers import wait_for
from test_app_browser import LOAD_TIMEOUT_MS, Studio, screenshot_on_failure  # noqa: F401

from studio.design.design import builtin_design, load_design

ROOT = Path(__file__).resolve().parents[1]
THREE = builtin_design("method-three")
PANEL = load_design(ROOT / "docs" / "designs" / "settings-panel.toml")


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from apphelpers import start_studio

    a = start_studio(tmp_path_factory.mktemp("words-sessions"))
    yield a
    a.stop()


@pytest.fixture
def studio(browser, app, request):
    """A page on the module's studio, on the method's design at 8,9,10; no console errors."""
    if app.state.design != THREE:
        app.tabs.design.open_design(THREE, "method-three")
    app.tabs.layout.load_layout((8, 9, 10), THREE)
    assert app.wait_idle(120)
    s = Studio(browser, app)
    with screenshot_on_failure(s.page, request.node.name):
        yield s
        s.page.wait_for_timeout(300)
        assert s.errors() == [], s.errors()
    s.close()


# -- item 1: every figure says what it is ---------------------------------------------------
def test_the_layout_tab_says_what_f_is_and_the_glossary_explains_every_term(studio):
    page, app = studio.page, studio.app
    block = studio.effort_block()
    assert "sum of C_eff, lower is better" in block
    assert "comparable only with other layouts' F scored by the same simulated user (planner)" \
        in block
    header = page.locator("th", has_text="F_i").first.inner_text()
    assert header == "F_i (lower is better)"
    assert page.locator("th", has_text="time").first.inner_text() == "time (s, lower is better)"
    # One person: nobody is "worst-off".
    assert "worst-off" not in app.tabs.layout.people.gui_population.content
    page.get_by_text("Population F =", exact=False).wait_for(timeout=30_000)
    assert page.get_by_text("(worst-off)").count() == 0
    # The glossary, under every tab: each term in a sentence, each muscle by plain name.
    for tab in ("Replay", "Layout"):
        studio.tab(tab)
        page.get_by_text("Glossary", exact=True).click()
        row = page.get_by_role("row", name=re.compile(r"DELT1\s+front of the shoulder "
                                                      r"\(anterior deltoid\)"))
        row.locator("visible=true").first.wait_for(timeout=30_000)
        for term in ("3CC-r", "MVC", "C_eff", "objective", "endurance", "strength left"):
            page.locator("li", has_text=f"{term}:").locator("visible=true").first.wait_for(
                timeout=30_000)
        page.get_by_text("Glossary", exact=True).click()        # closed again


def test_the_replay_and_compare_say_units_and_directions(studio):
    from studio.app.plots import heatmap_figure

    app = studio.app
    rp = app.state.replay
    assert "sum of C_eff over the trial, lower is better" in app.tabs.replay.gui_summary.content
    heat = heatmap_figure(rp, "activation", 0.0)
    assert "DELT1: front of the shoulder (anterior deltoid)" in heat.data[0].y
    assert list(heat.layout.yaxis.ticktext)[:2] == ["DELT1", "DELT2"]
    assert "lower is better" in app.tabs.replay.gui_effort.figure.layout.title.text


# -- item 3: the user's view ------------------------------------------------------------------
def first_view(s: Studio):
    """The page's camera once the view a new page gets (on connect) is in place, so that it
    cannot land after a view or a drag of the test."""
    from studio.app.view import DEFAULT_VIEW, view_of

    cam = s.client.camera
    start = view_of(DEFAULT_VIEW, s.app.scene)[0]
    wait_for(lambda: np.allclose(cam.position, start, atol=1e-4), 30, "the page's first view")
    return cam


def _front_hits(origin: np.ndarray, targets: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """For each ray origin -> target, whether a front-facing triangle (as the browser draws
    it: back faces are culled) lies strictly between them (Moller-Trumbore)."""
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    normal = np.cross(e1, e2)
    out = []
    for target in targets:
        d = target - origin
        facing = normal @ d < 0                     # the triangle's front faces the eye
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = facing & (np.abs(det) > 1e-12)
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin - v0
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6) & (t < 1 - 1e-3)
        out.append(bool(hit.any()))
    return np.array(out)


def _drawn_triangles(app) -> np.ndarray:
    """Every bone and controller triangle as drawn now, in world metres (T, 3, 3)."""
    from studio.app.arm import _quat_mat

    view, drawing = app.view, app.drawing
    out = []
    for bm, frame in zip(drawing.bodies, view._frames):
        R = _quat_mat(np.asarray(frame.wxyz))
        w = np.asarray(bm.vertices, float) @ R.T + np.asarray(frame.position)
        out.append(w[np.asarray(bm.faces)])
    ctrl = view._frames[-1]
    R = _quat_mat(np.asarray(ctrl.wxyz))
    for _, v, f, _ in drawing.controller_parts:
        w = np.asarray(v, float) @ R.T + np.asarray(ctrl.position)
        out.append(w[np.asarray(f)])
    return np.concatenate(out)


def _covered(s: Studio, cam, world: np.ndarray) -> list[int]:
    """The indices of the world points whose place on the page is covered by something
    other than the 3D view (the control panel, a toast): the page's elements at that
    point, above the view's <canvas>, that take the pointer (the scene's own labels do
    not: they are part of the view)."""
    from studio.app.view import project

    w, h = cam.image_width, cam.image_height
    pts = [(x * w, y * h) for x, y in (project(cam, p) for p in world)]
    return s.page.evaluate("""(pts) => pts.flatMap(([x, y], i) => {
        for (const el of document.elementsFromPoint(x, y)) {
            if (el.tagName === "CANVAS") return [];
            if (el.closest('[data-testid="floating-panel"], .mantine-Notification-root'))
                return [i];
        }
        return [i];
    })""", pts)


def test_the_users_view_sits_at_the_eyes_and_hides_no_cell(studio):
    from studio.app.server import EYES_LABEL
    from studio.app.view import EYES, eye_point, project

    app, page = studio.app, studio.page
    cam = first_view(studio)
    app.tabs.design.open_design(PANEL, "settings-panel.toml")
    assert app.wait_idle(120)
    page.get_by_role("button", name=EYES, exact=True).click()
    eye, centre = eye_point(app.drawing.scene), np.asarray(app.scene.canvas_centre)
    wait_for(lambda: np.allclose(cam.position, eye, atol=1e-4)
             and np.allclose(cam.look_at, centre, atol=1e-4), 30, "the camera at the eyes")
    # The eye point is the scene's own: the canvas is placed from it.
    assert np.allclose(centre - eye, [0.0, -PANEL.canvas.distance, PANEL.canvas.up], atol=1e-9)
    c = app.scene.canvas
    corners, points = [], []
    for cell in range(c.n_cells):
        u, v = c.cell_uv(cell)
        for du, dv in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            corners.append((u + du * c.cell_width * 0.45, v + dv * c.cell_height * 0.45))
        points.append((u, v))
    world = app.scene.uv_to_world(np.array(corners + points))
    # Every cell is on screen (as the page reports its camera once it has settled)...
    def on_screen() -> bool:
        return all(0.0 <= x <= 1.0 and 0.0 <= y <= 1.0
                   for x, y in (project(cam, p) for p in world))

    wait_for(on_screen, 30, f"every cell on screen ({[project(cam, p) for p in world[:4]]})")
    # ... no cell under viser's control panel (or anything else of the page): at every
    # cell's centre and corners the page shows the 3D view ...
    wait_for(lambda: not _covered(studio, cam, world), 30,
             f"no cell covered by the page ({_covered(studio, cam, world)})")
    # ... and nothing drawn (skull, arm, controller) stands between the eyes and any of it.
    hidden = _front_hits(eye, world, _drawn_triangles(app))
    assert not hidden.any(), [i // 4 if i < 4 * c.n_cells else i - 4 * c.n_cells
                              for i in np.flatnonzero(hidden)]
    # The panel is folded to a bar that says how to unfold it; unfolded, the views are there.
    page.get_by_text(EYES_LABEL, exact=True).wait_for(timeout=30_000)
    page.get_by_test_id("floating-panel-handle").click()
    # The over-the-shoulder view is what hid columns 0-1 behind the skull.
    page.get_by_role("button", name="Over the shoulder", exact=True).click()
    wait_for(lambda: not np.allclose(cam.position, eye, atol=1e-3), 30, "the camera back")
    behind = _front_hits(np.asarray(cam.position), world, _drawn_triangles(app))
    assert behind.any()


# -- item 5: the studio's defects ---------------------------------------------------------------
def save_in_page(s: Studio, name: str, notes: str | None = None) -> None:
    """Type a name (and notes) in the Sessions tab and press Save layout."""
    from test_app_browser import type_into

    app = s.app
    s.tab("Sessions")
    type_into(s, "Name", name, lambda: app.tabs.sessions.gui_name.value == name)
    if notes is not None:
        box = s.page.locator("xpath=//label[normalize-space(text())='Notes']"
                             "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//textarea")
        box.fill(notes)
        box.press("Tab")
        wait_for(lambda: app.tabs.sessions.gui_notes.value == notes, 10, "the notes")
    s.page.get_by_role("button", name="Save layout").click()


def test_compare_reads_a_replaced_layouts_new_cells(browser, studio):
    app, page = studio.app, studio.page
    save_in_page(studio, "baseline")
    page.get_by_text("Saved layout 'baseline'", exact=False).wait_for(timeout=30_000)
    studio.tab("Compare")
    page.get_by_text("baseline (8,9,10)").wait_for(timeout=30_000)
    # Save 2,9,10 over it: Replace.
    studio.tab("Layout")
    studio.select("Button 1 cell", "2")
    page.get_by_text("layout 2,9,10 ·").wait_for(timeout=30_000)
    save_in_page(studio, "baseline")
    page.get_by_role("button", name="Replace").click()
    page.get_by_text("Saved layout 'baseline' (layout 2,9,10", exact=False).wait_for(
        timeout=30_000)
    for s in (studio, Studio(browser, app)):          # this page and a new one
        s.tab("Compare")
        s.page.get_by_text("baseline (2,9,10)").wait_for(timeout=30_000)
        assert s.page.get_by_text("baseline (8,9,10)").count() == 0
        if s is not studio:
            s.close()
    app.store.delete_layout("baseline")
    app.tabs.sessions.refresh_layouts()


def test_notes_stay_with_the_layout_they_were_written_for(studio):
    app, page = studio.app, studio.page
    save_in_page(studio, "noted", notes="from job 1")
    page.get_by_text("Saved layout 'noted'", exact=False).wait_for(timeout=30_000)
    assert app.store.get_layout("noted").notes == "from job 1"
    save_in_page(studio, "next one")
    page.get_by_text("Saved layout 'next one'", exact=False).wait_for(timeout=30_000)
    assert app.store.get_layout("next one").notes == ""
    for name in ("noted", "next one"):
        app.store.delete_layout(name)
    app.tabs.sessions.refresh_layouts()


def test_restart_rewinds_the_replay_and_stays_paused(studio):
    app, page = studio.app, studio.page
    studio.tab("Replay")
    page.get_by_text(re.compile(r"planner user on layout 8,9,10")).wait_for(timeout=30_000)
    slider = page.get_by_role("slider").first
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: float(slider.get_attribute("aria-valuenow")) > 0.2, 30, "the playhead")
    page.get_by_role("button", name="Restart", exact=True).click()
    wait_for(lambda: float(slider.get_attribute("aria-valuenow")) == 0.0, 30, "the rewind")
    assert app.state.playing is False and app.state.play_t == 0.0
    # Paused: ticks of the player leave it at the start (wait for several of them).
    ticks = [0]
    tick = app.tabs.replay.tick

    def counting(dt):
        ticks[0] += 1
        tick(dt)

    app.tabs.replay.tick = counting
    try:
        wait_for(lambda: ticks[0] >= 10, 30, "ten ticks of the player")
    finally:
        app.tabs.replay.tick = tick
    assert app.state.play_t == 0.0 and float(slider.get_attribute("aria-valuenow")) == 0.0


def test_a_refused_rl_replay_says_one_line_and_prints_no_traceback(browser, tmp_path):
    from apphelpers import Served

    served = Served(tmp_path / "sessions", args=("--design", str(ROOT / "docs" / "designs"
                                                                 / "three-people.toml")))
    page = browser.new_page()
    try:
        with screenshot_on_failure(page, "rl-refused"):
            served.wait_serving()
            page.goto(served.url)
            page.locator("h3", has_text=re.compile(r"^F = \d")).wait_for(timeout=LOAD_TIMEOUT_MS)
            page.get_by_role("tab", name="Replay").click()
            page.get_by_label("Simulated user", exact=True).click()
            page.get_by_role("option", name="rl", exact=True).click()
            page.get_by_text("The rl user is not available", exact=False).wait_for(
                timeout=120_000)
            wait_for(lambda: "motion policy" in served.stderr, 30, "the line on stderr")
            assert "Traceback" not in served.stderr, served.stderr
            lines = [ln for ln in served.stderr.splitlines() if "motion policy" in ln]
            assert len(lines) == 1 and lines[0].startswith("studio: "), lines
    finally:
        page.close()
        served.close()


def test_dragging_a_pinned_button_says_where_it_is_pinned_and_moves_nothing(studio):
    app, page = studio.app, studio.page
    cam = first_view(studio)
    app.tabs.design.open_design(PANEL, "settings-panel.toml")
    assert app.wait_idle(120)
    page.get_by_text("layout 21,", exact=False).first.wait_for(timeout=30_000)
    cells = app.state.layout.cells
    assert cells[0] == 21
    before = np.asarray(cam.position).copy(), np.asarray(cam.wxyz).copy()
    studio.drag(app.view.button_world(0), app.view.cell_world(20))
    page.get_by_text("Refused: button 'ok' is pinned to cell 21 (constraints.pinned) and "
                     "cannot be moved", exact=False).wait_for(timeout=30_000)
    assert app.state.layout.cells == cells
    # The drag was the button's: the camera did not orbit.
    assert np.allclose(cam.position, before[0], atol=1e-6)
    assert np.allclose(cam.wxyz, before[1], atol=1e-6)


def test_cost_map_values_stand_clear_of_the_buttons_labels(studio):
    app, page = studio.app, studio.page
    first_view(studio)
    app.tabs.design.open_design(PANEL, "settings-panel.toml")
    assert app.wait_idle(120)
    page.get_by_label("Cost map overlay").check()
    view = app.view
    wait_for(lambda: app.state.costmap is not None and all(
        lab.visible and lab.text for lab in view._tile_labels), 300, "the cost map's values")

    def screen(local):
        return np.asarray(studio.screen(view.to_world(local)))

    for k, cell in enumerate(app.state.layout.cells):
        tile, value = view._tiles[cell], view._tile_labels[cell]
        button, size, name = view._buttons[k], view._size_labels[k], view._labels[k]
        at = screen(np.asarray(tile.position) + np.asarray(value.position))
        for label in (size, name):
            other = screen(np.asarray(button.position) + np.asarray(label.position))
            assert np.linalg.norm(at - other) > 24, (k, cell, at, other)


def test_a_bo_job_says_what_it_does_before_its_first_evaluation(studio):
    app, page = studio.app, studio.page
    studio.tab("Jobs")
    studio.select("Method", "bo")
    page.get_by_text("Bayesian optimization with Ax", exact=False).first.wait_for(
        timeout=30_000)
    page.get_by_text("the UI agent: a PPO policy learns", exact=False).first.wait_for(
        timeout=30_000)
    # Every line the page shows for a job at 0 %, from now on.
    page.evaluate("""() => {
        window.__zero = [];
        const seen = () => document.body.innerText.split("\\n")
            .filter((l) => l.includes("running · 0%"))
            .forEach((l) => { if (!window.__zero.includes(l)) window.__zero.push(l); });
        new MutationObserver(seen).observe(document.body, {subtree: true, childList: true,
                                                           characterData: true});
    }""")
    job = app.tabs.jobs.start_job("bo", 16)
    wait_for(lambda: app.store.get_job(job).status in ("done", "failed"), 600, "the BO job")
    j = app.store.get_job(job)
    assert j.status == "done", j.error
    stages = [t for t, _ in j.result["stages"]]
    assert any(t.startswith("starting Ax") for t in stages), stages
    zero = page.evaluate("window.__zero")
    assert zero, "the job was never shown at 0 %"
    assert all("... · " in line for line in zero), zero     # each says what it does
    assert any("starting Ax" in line for line in zero), zero


def test_an_empty_file_is_refused_without_the_uploaded_toast(studio, tmp_path):
    app, page = studio.app, studio.page
    empty = tmp_path / "empty.json"
    empty.write_bytes(b"")
    studio.tab("Sessions")
    studio.watch_toasts()
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Import layout JSON").click()
    chooser.value.set_files(str(empty))
    page.get_by_text("Import refused: the file is empty", exact=False).wait_for(timeout=30_000)
    assert app.state.layout.cells == (8, 9, 10)
    # The refusal came through the ordinary upload, whose toast it removes: a later,
    # accepted file's toast shows that the page would have shown one.
    from studio.app.sessions import export_text
    from studio.design.geometry import Layout

    good = tmp_path / "good.json"
    good.write_text(export_text(Layout((5, 11, 17)), THREE, "right column"))
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Import layout JSON").click()
    chooser.value.set_files(str(good))
    wait_for(lambda: any("good.json" in t and "File uploaded successfully" in t
                         for t in studio.toasts()), 30, "the accepted file's toast")
    assert not any("empty.json" in t and "File uploaded successfully" in t
                   for t in studio.toasts()), studio.toasts()
    assert not any("undefined" in t for t in studio.toasts()), studio.toasts()
    wait_for(lambda: app.state.layout.cells == (5, 11, 17), 30, "the good file's layout")


def test_a_design_error_shows_under_its_field_names_the_design_and_stops_the_check(studio):
    from test_app_browser import type_into

    app, page, st = studio.app, studio.page, studio.app.state
    app.tabs.design.open_design(PANEL, "docs/designs/settings-panel.toml")
    assert app.wait_idle(120)
    studio.tab("Design")
    page.get_by_text("is valid", exact=False).first.wait_for(timeout=60_000)
    type_into(studio, "Design name", "kiosk", lambda: st.design.name == "kiosk")
    studio.select("Sequence", "Sequence 2")
    wait_for(lambda: app.tabs.design.sequence == 1, 10, "the second sequence")
    box = studio.field("Presses")
    # Type only once the page's form shows that sequence (its redraw could land after).
    wait_for(lambda: box.input_value() == "menu, back, cancel", 30, "sequence 2 in the form")
    type_into(studio, "Presses", "menu, menu, cancel", lambda: st.design_error)
    line = st.design_error
    # The design by its current name; the sequence and press as the form numbers them.
    assert line.startswith("design 'kiosk', Sequence 2, press 2: "), line
    assert "settings-panel.toml" not in line
    # Under the field being edited, in red...
    err = page.get_by_text(line).locator("visible=true")
    wait_for(lambda: err.count() >= 2, 30, "the line at the top and under the field")

    def gaps() -> list[float]:
        """Pixels from the field's bottom to the top of each copy of the line (one read)."""
        return page.evaluate("([f, ...lines]) => lines.map((e) => e.getBoundingClientRect()"
                             ".top - f.getBoundingClientRect().bottom)",
                             [box.element_handle(), *(e.element_handle() for e in err.all())])

    wait_for(lambda: any(0 <= g < 60 for g in gaps()), 30, "the line right under the field")
    color = page.evaluate("(el) => getComputedStyle(el).color",
                          err.last.element_handle())
    assert color == "rgb(192, 57, 43)", color
    # ... and the Check folder says it is not valid (no "valid" while it is not).
    summary = app.tabs.design.gui_summary.content
    assert "is valid" not in summary and "Not valid" in summary
    page.get_by_text("Not valid:", exact=False).first.wait_for(timeout=30_000)
    assert page.get_by_text("is valid", exact=False).count() == 0
    # Fixed: the line goes from under the field, and the check comes back.
    type_into(studio, "Presses", "menu, back, cancel", lambda: not st.design_error)
    page.get_by_text("is valid", exact=False).first.wait_for(timeout=60_000)
    assert page.get_by_text(line).count() == 0


def test_an_upload_in_one_tab_shows_no_toast_in_another(browser, studio, tmp_path):
    from studio.app.sessions import export_text
    from studio.design.geometry import Layout

    app = studio.app
    other = Studio(browser, app)
    try:
        for s in (studio, other):
            s.tab("Sessions")
            s.watch_toasts()
        good = tmp_path / "good.json"
        good.write_text(export_text(Layout((5, 11, 17)), THREE, "right column"))
        with studio.page.expect_file_chooser() as chooser:
            studio.page.get_by_role("button", name="Import layout JSON").click()
        chooser.value.set_files(str(good))
        wait_for(lambda: any("good.json" in t and "File uploaded successfully" in t
                             for t in studio.toasts()), 30, "the uploading tab's toast")
        other.page.get_by_text("Imported 'right column'", exact=False).wait_for(timeout=30_000)
        assert not any("Uploading" in t for t in other.toasts()), other.toasts()
    finally:
        other.close()


def test_the_replays_button_colours_stay_in_the_replay_tab(studio):
    from studio.app.view import BUTTON_COLORS

    app, page = studio.app, studio.page
    buttons = app.view._buttons
    studio.tab("Replay")
    page.get_by_text(re.compile(r"planner user on layout 8,9,10")).wait_for(timeout=30_000)
    slider = page.get_by_role("slider").first
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: float(slider.get_attribute("aria-valuenow")) >= app.state.replay.duration
             - 1e-6, 60, "the replay's end")
    wait_for(lambda: all(b.color == BUTTON_COLORS["pressed"] for b in buttons), 30,
             "every button green")
    # Another tab: the editor's colours.
    studio.tab("Layout")
    wait_for(lambda: all(b.color == BUTTON_COLORS["idle"] for b in buttons), 30,
             "the editor's colours in the Layout tab")
    assert page.get_by_role("button", name="Replay tab left").is_visible() is False
    # Back in the Replay tab: the replay's colours at its playhead.
    studio.tab("Replay")
    wait_for(lambda: all(b.color == BUTTON_COLORS["pressed"] for b in buttons), 30,
             "the replay's colours again")


def _canvas_pixels(studio, design) -> np.ndarray:
    """The page's pixels (RGB) over the bounding box of the canvas as the camera sees it."""
    import io

    from PIL import Image

    scene = studio.app.drawing.scene
    c = design.canvas
    corners = scene.uv_to_world([(su * c.width / 2, sv * c.height / 2)
                                 for su in (-1, 1) for sv in (-1, 1)])
    xy = np.array([studio.screen(p) for p in corners])
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    png = studio.page.screenshot(clip={"x": float(x0), "y": float(y0),
                                       "width": float(x1 - x0), "height": float(y1 - y0)})
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _blue(studio) -> float:
    """The share of the canvas's place that is button blue (both the studio's buttons and
    the exported file's are blue; the canvas and the room are grey and white)."""
    px = _canvas_pixels(studio, THREE)
    r, b = px[..., 0], px[..., 2]
    return float(np.mean((b > 150) & (b - r > 40)))


def test_export_glb_writes_the_file_and_the_studio_draws_that_file_on_the_canvas(studio):
    """Sessions -> Export .glb: the file trimesh reads back (named meshes), drawn by viser
    itself (add_glb) at the eye point in place of the studio's canvas: its buttons are what
    is seen there, and Hide brings the studio's canvas back."""
    import trimesh

    app, page = studio.app, studio.page
    assert app.tabs.sessions.save_layout("glb export", "")
    app.tabs.sessions.refresh_layouts(select="glb export")
    studio.tab("Sessions")
    studio.select("Saved layouts", "glb export")
    page.get_by_role("button", name="Export .glb", exact=True).click()
    page.get_by_text("Exported saved layout 'glb export'", exact=False).wait_for(timeout=30_000)
    path = app.store.path.parent / "exports" / "glb_export.glb"
    scene = trimesh.load(path)
    assert {"canvas", "1", "2", "3"} <= set(scene.geometry)
    try:
        handle = app.tabs.sessions.export_preview
        assert handle is not None and not app.view._canvas_nodes[0].visible
        # The file's buttons are the only blue over the canvas's place: the studio's own
        # canvas and buttons are hidden while the file is shown.
        wait_for(lambda: _blue(studio) > 0.05, 60, "the exported file's buttons drawn")
        handle.visible = False
        wait_for(lambda: _blue(studio) < 0.01, 60, "nothing blue once the file is hidden")
    finally:
        app.tabs.sessions.hide_export()
        app.store.delete_layout("glb export")
        app.tabs.sessions.refresh_layouts()
    assert app.tabs.sessions.export_preview is None and app.view._canvas_nodes[0].visible
    wait_for(lambda: _blue(studio) > 0.05, 60, "the studio's own buttons drawn again")


def test_exports_and_saved_designs_arrive_as_downloads_and_say_where(studio):
    """Export (JSON), Export .glb and Save design start a download in the browser at once
    (viser's save_immediately; before, the file came only through a link in a toast), the
    downloaded bytes are the file written on disk, and the message says where that is."""
    from studio.app.tabs.design_tab import SAVE_FORMATS

    app, page = studio.app, studio.page
    assert app.tabs.sessions.save_layout("download me", "")
    app.tabs.sessions.refresh_layouts(select="download me")
    folder = app.store.path.parent
    try:
        studio.tab("Sessions")
        studio.select("Saved layouts", "download me")
        for button, name in (("Export", "download_me.layout.json"),
                             ("Export .glb", "download_me.glb")):
            with page.expect_download(timeout=30_000) as got:
                page.get_by_role("button", name=button, exact=True).click()
            path = folder / "exports" / name
            assert got.value.suggested_filename == name
            assert Path(got.value.path()).read_bytes() == path.read_bytes()
            message = app.tabs.sessions.gui_message.content
            assert f"written to {path} on the studio's machine" in message, message
            assert f"downloaded by your browser as {name}" in message, message
            page.get_by_text(f"downloaded by your browser as {name}", exact=False).wait_for(
                timeout=30_000)
        studio.tab("Design")
        with page.expect_download(timeout=30_000) as got:
            page.get_by_role("button", name=SAVE_FORMATS[0], exact=True).click()
        name = got.value.suggested_filename
        path = folder / "designs" / name
        assert name.endswith(".toml") and Path(got.value.path()).read_bytes() == path.read_bytes()
        assert f"written to {path}" in app.tabs.design.gui_file_message.content
    finally:
        app.tabs.sessions.hide_export()
        app.store.delete_layout("download me")
        app.tabs.sessions.refresh_layouts()
