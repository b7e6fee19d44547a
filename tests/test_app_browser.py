"""The studio in a real browser: Debian's chromium driven by Playwright (conftest.py's
``browser``), a real viser server.

Each test opens a fresh page. Failing tests leave a screenshot in test-artifacts/.
Run alone (it starts one chromium): ``pytest tests/test_app_browser.py``.
"""

from __future__ import annotations

import contextlib
import re
import time
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import expect

from studio.app.editing import layout_for_design
from studio.app.screenshots import VIEWPORT
from studio.app.server import StudioApp
from studio.app.sessions import export_text
from studio.app.view import project
from studio.design.design import builtin_design
from studio.design.geometry import Layout

THREE, FIVE = builtin_design("method-three"), builtin_design("method-five")

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
LOAD_TIMEOUT_MS = 90_000


from apphelpers import (  # noqa: E402
    Served,
    alive,
    assert_clean_stop,
    job_processes,
    start_studio,
    wait_for,
)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = start_studio(tmp_path_factory.mktemp("browser-sessions"))
    yield a
    a.stop()


@pytest.fixture
def fresh(app):
    """The module's app back at the method's design and its baseline layout."""
    if app.state.design != THREE:
        app.tabs.design.open_design(THREE, "method-three")
    app.tabs.layout.load_layout((8, 9, 10), THREE)
    assert app.wait_idle()
    return app


@contextlib.contextmanager
def screenshot_on_failure(page, name: str):
    try:
        yield
    except BaseException:
        ARTIFACTS.mkdir(exist_ok=True)
        with contextlib.suppress(Exception):
            page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
        raise


class Studio:
    """One browser page on the studio, with the console it produced."""

    def __init__(self, browser, app: StudioApp):
        self.app = app
        known = set(app.server.get_clients())
        self.page = browser.new_page(viewport=VIEWPORT)
        self.console: list[tuple[str, str]] = []
        self.page.on("console", lambda m: self.console.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.console.append(("pageerror", str(e))))
        self.page.goto(app.url)
        self.effort_heading().wait_for(timeout=LOAD_TIMEOUT_MS)
        # This page's viser client, once its camera (the default view) is reported.
        self.client = wait_for(lambda: next((c for i, c in app.server.get_clients().items()
                                             if i not in known), None), 30, "the client")
        wait_for(lambda: self.client.camera.image_width == VIEWPORT["width"], 30, "the camera")

    def close(self) -> None:
        self.page.close()

    def watch_toasts(self) -> None:
        """Record the text of every notification (toast) the page shows from now on."""
        self.page.evaluate("""() => {
            window.__toasts = [];
            const seen = () => document.querySelectorAll(".mantine-Notification-root")
                .forEach((n) => { if (!window.__toasts.includes(n.innerText))
                                      window.__toasts.push(n.innerText); });
            new MutationObserver(seen).observe(document.body, {subtree: true, childList: true,
                                                               characterData: true});
        }""")

    def toasts(self) -> list[str]:
        return self.page.evaluate("window.__toasts")

    def visible_plots(self):
        return [p for p in self.page.locator(".js-plotly-plot").all() if p.is_visible()]

    def errors(self) -> list[tuple[str, str]]:
        return [m for m in self.console if m[0] in ("error", "pageerror")]

    def effort_heading(self):
        return self.page.locator("h3", has_text=re.compile(r"^F = \d"))

    def effort(self) -> str:
        return self.effort_heading().inner_text()

    def effort_block(self) -> str:
        return self.effort_heading().locator("xpath=..").inner_text()

    def tab(self, name: str) -> None:
        self.page.get_by_role("tab", name=name).click()

    def field(self, label: str):
        """The input next to a label (viser's text inputs do not tie label and input)."""
        return self.page.locator(f"xpath=//label[normalize-space(text())='{label}']"
                                 "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input")

    def select(self, label: str, option: str) -> None:
        self.page.get_by_label(label, exact=True).click()
        self.page.get_by_role("option", name=option, exact=True).click()

    def screen(self, world: np.ndarray) -> tuple[float, float]:
        box = self.page.locator("canvas").first.bounding_box()
        x, y = project(self.client.camera, world)
        return box["x"] + x * box["width"], box["y"] + y * box["height"]

    def drag(self, start_world: np.ndarray, end_world: np.ndarray, steps: int = 12) -> None:
        (ax, ay), (bx, by) = self.screen(start_world), self.screen(end_world)
        mouse = self.page.mouse
        mouse.move(ax, ay)
        mouse.down()
        for i in range(1, steps + 1):
            mouse.move(ax + (bx - ax) * i / steps, ay + (by - ay) * i / steps)
            time.sleep(0.03)
        mouse.up()


@pytest.fixture
def studio(browser, fresh, request):
    """A page on the module's studio. Any console error during the test fails it."""
    s = Studio(browser, fresh)
    with screenshot_on_failure(s.page, request.node.name):
        yield s
        s.page.wait_for_timeout(500)          # let late console messages arrive
        assert s.errors() == [], s.errors()
    s.close()


def test_page_loads_without_console_errors(studio):
    page = studio.page
    time.sleep(2.0)                                # let the scene and figures settle
    assert studio.errors() == []
    assert page.locator("canvas").count() >= 1
    assert studio.effort() == f"F = {studio.app.state.evaluation.mean:.3f}"
    assert page.get_by_role("tab").all_inner_texts() == ["Layout", "Design", "Replay", "Jobs",
                                                         "Compare", "Sessions"]
    expect(page.get_by_label("Button 1 cell", exact=True)).to_have_value("8", timeout=30_000)
def test_changing_a_buttons_cell_changes_the_effort(studio):
    app, page = studio.app, studio.page
    before = studio.effort()
    # Through the cell picker...
    studio.select("Button 1 cell", "2")
    page.get_by_text("layout 2,9,10 ·").wait_for(timeout=30_000)
    after_pick = studio.effort()
    assert after_pick != before
    assert after_pick == f"F = {app.state.evaluation.mean:.3f}"
    # ... and by dragging button 2 from cell 9 to cell 16 in the 3D view.
    studio.drag(app.view.button_world(1), app.scene.cell_world(16))
    page.get_by_text("layout 2,16,10 ·").wait_for(timeout=30_000)
    assert studio.effort() != after_pick
    expect(page.get_by_label("Button 2 cell", exact=True)).to_have_value("16", timeout=30_000)
    assert app.state.layout.cells == (2, 16, 10)
    # Undo brings the picked layout back, with its effort.
    page.get_by_role("button", name="Undo").click()
    page.get_by_text("layout 2,9,10 ·").wait_for(timeout=30_000)
    assert studio.effort() == after_pick
    # The five-button design keeps the first three cells and shows two more pickers.
    five = layout_for_design(Layout((2, 9, 10)), FIVE)
    studio.tab("Design")
    studio.select("Designs", "method-five (built-in)")
    page.get_by_role("button", name="Open design", exact=True).click()
    studio.tab("Layout")
    page.get_by_text(f"layout {five} ·").wait_for(timeout=30_000)
    expect(page.get_by_label("Button 5 cell", exact=True)).to_have_value(
        str(five.cells[4]), timeout=30_000)
    wait_for(lambda: page.locator("table tr").count() >= 6, 30, "the rows F_1 ... F_5")
    studio.tab("Design")
    studio.select("Designs", "method-three (built-in)")
    page.get_by_role("button", name="Open design", exact=True).click()
    studio.tab("Layout")
    page.get_by_text("layout 2,9,10 ·").wait_for(timeout=30_000)


def test_an_invalid_drop_is_refused(studio):
    app, page = studio.app, studio.page
    before = studio.effort()
    # Onto the cell that button 2 holds.
    studio.drag(app.view.button_world(0), app.scene.cell_world(9))
    page.get_by_text("Refused: cell 9 is taken by button 2; button 1 stays in cell 8.").wait_for(
        timeout=30_000)
    # Off the canvas, above its top edge.
    above = app.scene.uv_to_world([0.0, app.scene.canvas.height * 0.9])[0]
    studio.drag(app.view.button_world(2), above)
    page.get_by_text("Refused: button 3 was dropped off the canvas; it stays in cell 10.").wait_for(
        timeout=30_000)
    assert app.state.layout.cells == (8, 9, 10)
    assert studio.effort() == before
    expect(page.get_by_label("Button 1 cell", exact=True)).to_have_value("8", timeout=30_000)
    # The buttons went back to their cells.
    for k, cell in enumerate((8, 9, 10)):
        u, v = app.scene.canvas.cell_uv(cell)
        local = np.asarray(app.view._buttons[k].position)
        assert np.dot(local, app.scene.canvas_right) == pytest.approx(u, abs=1e-9)
        assert np.dot(local, app.scene.canvas_up) == pytest.approx(v, abs=1e-9)
    # Picking an occupied cell in the picker is refused the same way.
    studio.select("Button 3 cell", "8")
    page.get_by_text("Refused: cell 8 is taken by button 1; button 3 stays in cell 10.").wait_for(
        timeout=30_000)
    wait_for(lambda: page.get_by_label("Button 3 cell", exact=True).input_value() == "10", 10,
             "the picker to go back")


def test_a_replay_plays(studio):
    app, page = studio.app, studio.page
    studio.tab("Replay")
    page.get_by_text(re.compile(r"planner user on layout 8,9,10")).wait_for(timeout=30_000)
    wait_for(lambda: page.locator(".js-plotly-plot").count() >= 2, 30, "the replay's figures")
    slider = page.get_by_role("slider").first
    duration = app.state.replay.duration
    wait_for(lambda: float(slider.get_attribute("aria-valuemax")) == pytest.approx(duration,
                                                                                   abs=0.01),
             30, f"the slider to span the replay's {duration:.2f} s")
    wait_for(lambda: float(slider.get_attribute("aria-valuenow")) == 0.0, 30, "the playhead at 0")
    start = [tuple(f.position) for f in app.view._frames]
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: float(slider.get_attribute("aria-valuenow")) > 0.0, 30, "the playhead to move")
    wait_for(lambda: float(slider.get_attribute("aria-valuenow")) >= duration - 1e-6, 60,
             "the replay to reach its end")
    assert [tuple(f.position) for f in app.view._frames] != start
    assert app.tabs.replay.gui_heat.figure.layout.shapes[0].x0 == pytest.approx(duration, abs=0.051)
    # Mid-way, the two playheads stand one above the other, and no toolbar covers a title.
    app.tabs.replay.seek(duration / 2)
    plots = wait_for(lambda: (lambda ps: ps if len(ps) == 2 else None)(studio.visible_plots()),
                     30, "the two figures")

    def playhead_x(plot):
        box = plot.locator(".shapelayer path").first.bounding_box()
        return box["x"] + box["width"] / 2

    wait_for(lambda: abs(playhead_x(plots[0]) - playhead_x(plots[1])) < 2.0, 30,
             "the playheads to line up")
    for plot in plots:
        plot.hover()
        bar = plot.locator(".modebar").first.bounding_box()
        title = plot.locator(".gtitle").first.bounding_box()
        assert bar is not None and title is not None
        apart = (bar["x"] >= title["x"] + title["width"] or title["x"] >= bar["x"] + bar["width"]
                 or bar["y"] >= title["y"] + title["height"] or title["y"] >= bar["y"] + bar["height"])
        assert apart, (bar, title)
    # Colouring by fatigue redraws the heatmap for MF.
    studio.select("Colour muscles by", "MF")
    wait_for(lambda: "MF per muscle" in app.tabs.replay.gui_heat.figure.layout.title.text, 30, "the MF heatmap")
    page.get_by_text("Muscles coloured by MF", exact=False).wait_for(timeout=30_000)


def test_a_small_job_completes_and_its_result_loads(studio):
    app, page = studio.app, studio.page
    studio.tab("Jobs")
    studio.select("Method", "random")
    budget = studio.field("Budget (0 = default)")
    budget.fill("5")
    budget.press("Tab")
    wait_for(lambda: app.tabs.jobs.gui_budget.value == 5, 10, "the budget")
    page.get_by_role("button", name="Start job").click()
    jid = wait_for(lambda: max(app.tabs.jobs.rows, default=None), 30, "the job row")
    title = page.get_by_text(re.compile(rf"^#{jid} random · "))
    title.first.wait_for(timeout=30_000)
    seen = set()

    def status():
        text = title.first.inner_text()
        seen.add(text.rsplit("· ", 1)[-1])
        return text.endswith("· done") or text.endswith("· failed")

    wait_for(status, 180, "the job to finish")
    assert title.first.inner_text() == f"#{jid} random · done", app.store.get_job(jid).error
    assert seen & {"queued", "running"}, "the job was never shown in progress"
    bar = page.get_by_role("progressbar").first
    wait_for(lambda: float(bar.get_attribute("aria-valuenow")) == 100.0, 30, "a full progress bar")
    job = app.store.get_job(jid)
    page.get_by_text(f"best F = {job.best_effort:.3f} at "
                     f"{','.join(map(str, job.best_layout))}").wait_for(timeout=30_000)
    page.get_by_role("button", name="Load best").first.click()
    layout_text = ",".join(map(str, job.best_layout))
    studio.tab("Layout")
    page.get_by_text(f"layout {layout_text} ·").wait_for(timeout=30_000)
    assert app.state.layout.cells == tuple(job.best_layout)


def test_save_asks_before_replacing_and_a_delete_can_be_undone(studio):
    app, page = studio.app, studio.page
    studio.tab("Sessions")
    name = studio.field("Name")
    name.fill("twice")
    name.press("Tab")
    wait_for(lambda: app.tabs.sessions.gui_name.value == "twice", 10, "the name")
    page.get_by_role("button", name="Save layout").click()
    page.get_by_text("Saved layout 'twice'").wait_for(timeout=30_000)
    page.get_by_role("button", name="Save layout").click()
    page.get_by_text("A saved layout named 'twice' already exists", exact=False).wait_for(
        timeout=30_000)
    page.get_by_role("button", name="Keep both").click()
    page.get_by_text("Saved layout 'twice 2'").wait_for(timeout=30_000)
    created = app.store.get_layout("twice")
    studio.select("Saved layouts", "twice")
    page.get_by_role("button", name="Delete", exact=True).click()
    page.get_by_text("Delete saved layout 'twice'", exact=False).wait_for(timeout=30_000)
    assert app.store.get_layout("twice") == created         # only asked
    page.get_by_role("button", name="Yes, delete").click()
    page.get_by_text("Deleted saved layout 'twice'", exact=False).wait_for(timeout=30_000)
    assert "twice" not in [d.name for d in app.store.list_layouts()]
    page.get_by_role("button", name="Undo delete").click()
    page.get_by_text("Restored saved layout 'twice'", exact=False).wait_for(timeout=30_000)
    assert app.store.get_layout("twice") == created
    for d in ("twice", "twice 2"):
        app.store.delete_layout(d)
    app.tabs.sessions.refresh_layouts()


def test_a_saved_session_survives_a_server_restart(browser, tmp_path):
    sessions = tmp_path / "sessions"
    app = start_studio(sessions)
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, "restart-before"):
            s.select("Button 1 cell", "0")
            s.page.get_by_text("layout 0,9,10 ·").wait_for(timeout=30_000)
            s.tab("Sessions")
            name = s.field("Name")
            name.fill("restart check")
            name.press("Tab")
            wait_for(lambda: app.tabs.sessions.gui_name.value == "restart check", 10, "the name")
            s.page.get_by_role("button", name="Save layout").click()
            s.page.get_by_text("Saved layout 'restart check'").wait_for(timeout=30_000)
    finally:
        s.close()
        app.stop()
    app = start_studio(sessions)
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, "restart-after"):
            assert app.state.layout.cells == (8, 9, 10)       # a fresh session...
            s.tab("Sessions")
            expect(s.page.get_by_label("Saved layouts", exact=True)).to_have_value(
                "restart check", timeout=30_000)
            s.page.get_by_role("button", name="Load", exact=True).click()
            s.page.get_by_text("Loaded layout 'restart check' (layout 0,9,10 on design "
                               "'method-three').").wait_for(timeout=30_000)
            s.tab("Layout")
            s.page.get_by_text("layout 0,9,10 ·").wait_for(timeout=30_000)
            expect(s.page.get_by_label("Button 1 cell", exact=True)).to_have_value(
                "0", timeout=30_000)
            # Import through the file picker: a malformed file is refused, a good one loads.
            s.tab("Sessions")
            bad, good = tmp_path / "bad.json", tmp_path / "good.json"
            bad.write_text('{"format": "fatigue-studio-layout", "version": 1, "cells": [1, 1, 2]}')
            good.write_text(export_text(Layout((5, 11, 17)), THREE, "right column"))
            s.watch_toasts()
            for path in (bad, good):
                with s.page.expect_file_chooser() as chooser:
                    s.page.get_by_role("button", name="Import layout JSON").click()
                chooser.value.set_files(str(path))
                if path is bad:
                    s.page.get_by_text("Import refused: cell 1 is used twice", exact=False).wait_for(
                        timeout=30_000)
                    assert app.state.layout.cells == (0, 9, 10)
            s.page.get_by_text("Imported 'right column'", exact=False).wait_for(timeout=30_000)
            # viser's "uploaded" toast is shown for the accepted file only.
            wait_for(lambda: any("good.json" in t and "File uploaded successfully" in t
                                 for t in s.toasts()), 30, "the accepted file's toast")
            assert not any("bad.json" in t and "File uploaded successfully" in t
                           for t in s.toasts()), s.toasts()
            assert [d.name for d in app.store.list_layouts()] == ["restart check"]
            s.tab("Layout")
            s.page.get_by_text("layout 5,11,17 ·").wait_for(timeout=30_000)
            assert s.errors() == [], s.errors()
    finally:
        s.close()
        app.stop()


def test_two_tabs_share_one_session(browser, fresh):
    a, b = Studio(browser, fresh), Studio(browser, fresh)
    try:
        with screenshot_on_failure(a.page, "two-tabs"):
            a.select("Button 2 cell", "3")
            for s in (a, b):
                s.page.get_by_text("layout 8,3,10 ·").wait_for(timeout=30_000)
                expect(s.page.get_by_label("Button 2 cell", exact=True)).to_have_value(
                    "3", timeout=30_000)
            b.select("Button 3 cell", "4")
            for s in (a, b):
                s.page.get_by_text("layout 8,3,4 ·").wait_for(timeout=30_000)
            assert fresh.state.layout.cells == (8, 3, 4)
            assert a.errors() == [] and b.errors() == [], (a.errors(), b.errors())
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("stop", ["SIGTERM", "Ctrl+C"])
def test_a_stop_while_a_job_runs_interrupts_it_cleanly(browser, tmp_path, stop):
    """`python -m studio serve`, a job started in the page, then SIGTERM or Ctrl+C."""
    import signal

    from studio.store import Store

    served = Served(tmp_path / "sessions")
    page = browser.new_page(viewport=VIEWPORT)
    try:
        with screenshot_on_failure(page, f"stop-while-job-{stop}"):
            served.wait_serving()
            page.goto(served.url)
            page.locator("h3", has_text=re.compile(r"^F = \d")).wait_for(timeout=LOAD_TIMEOUT_MS)
            page.get_by_role("tab", name="Jobs").click()
            budget = page.locator("xpath=//label[normalize-space(text())='Budget (0 = default)']"
                                  "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input")
            budget.fill("4000")
            budget.press("Tab")
            page.get_by_role("button", name="Start job").click()
            page.get_by_text(re.compile(r"^#1 random · running")).wait_for(timeout=60_000)
            store = Store(served.sessions / "studio.sqlite")
            wait_for(lambda: store.get_job(1).progress > 0, 120, "the job's progress")
            workers = job_processes(served.pid)
            assert len(workers) == 1
            if stop == "SIGTERM":
                served.send(signal.SIGTERM)
            else:
                served.ctrl_c()
            assert_clean_stop(served)
            assert not alive(workers[0])
            job = store.get_job(1)
            assert job.status == "interrupted", (job.status, job.error)
            store.close()
    finally:
        page.close()
        served.close()


# -- designs -------------------------------------------------------------------------------
def type_into(s: Studio, label: str, text: str, done) -> None:
    """Type into a field of the page and wait until the server has what was typed.

    A redraw that the previous edit sent (another field's value, a renamed option) can reach
    the page just after the text is typed and replace it; the server then never sees the
    text. The field is typed again then, as a designer would: up to three times."""
    box = s.field(label)
    for _ in range(3):
        box.fill(text)
        box.press("Tab")
        try:
            wait_for(done, 10, f"the server to take {label} = {text!r}")
            return
        except AssertionError:
            continue
    wait_for(done, 10, f"the server to take {label} = {text!r} (typed three times)")


def test_a_design_built_in_the_page_refuses_a_forbidden_drop_and_comes_back_after_a_restart(
        browser, tmp_path):
    """Must show (issue 9): build a design in the Design tab, drop a button onto a forbidden
    cell (refused, naming the constraint), save, reload, restart: the design and its layout
    come back."""
    sessions = tmp_path / "sessions"
    app = start_studio(sessions)
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, "design-build"):
            page, st = s.page, app.state
            s.tab("Design")
            type_into(s, "Design name", "kiosk", lambda: st.design.name == "kiosk")
            type_into(s, "Rows", "2", lambda: st.design.canvas.rows == 2)
            type_into(s, "Cols", "4", lambda: st.design.canvas.cols == 4)
            type_into(s, "Button name", "ok", lambda: st.design.button_names[0] == "ok")
            type_into(s, "Size (m)", "0.08", lambda: st.design.buttons[0].size == 0.08)
            page.get_by_role("button", name="Add button").click()
            # The server's design changes first and the form's redraw reaches the page after
            # it: type the new button's name only once the page's form shows that button.
            wait_for(lambda: st.design.n_buttons == 4 and s.field("Button name").input_value()
                     == st.design.button_names[3], 30, "the new button in the page's form")
            type_into(s, "Button name", "menu", lambda: st.design.button_names[3] == "menu")
            type_into(s, "Presses", "ok, 2, 3, menu",
                      lambda: st.design.task.sequences[0].presses == (0, 1, 2, 3))
            type_into(s, "Forbidden cells", "0", lambda: st.design.constraints.forbidden == (0,))
            page.get_by_text("design 'kiosk' (hash", exact=False).wait_for(timeout=30_000)
            built = st.design
            assert [b.size for b in built.buttons] == [0.08, 0.10, 0.10, 0.06]
            assert app.scene.canvas.rows == 2 and sorted(app.view._forbidden) == [0]
            # The scene follows: four buttons, drawn at their sizes, on the 2 x 4 grid.
            assert app.wait_idle(60) and app.state.evaluation.design == built.ident()
            # A drop onto the forbidden cell is refused, naming the constraint.
            s.tab("Layout")
            cells = st.layout.cells
            s.drag(app.view.button_world(3), app.view.cell_world(0))
            page.get_by_text(f"Refused: cell 0 is forbidden (constraints.forbidden); button "
                             f"'menu' cannot use it; it stays in cell {cells[3]}.").wait_for(
                timeout=30_000)
            assert st.layout.cells == cells
            free = next(c for c in range(8) if c not in cells and c != 0)
            s.drag(app.view.button_world(3), app.view.cell_world(free))
            wait_for(lambda: st.layout.cells[3] == free, 30, "the move")
            layout = st.layout.cells
            page.get_by_text(f"layout {','.join(map(str, layout))} ·").wait_for(timeout=30_000)
            # Save the layout (its design is kept with it) and the design file.
            s.tab("Sessions")
            type_into(s, "Name", "kiosk v1", lambda: app.tabs.sessions.gui_name.value == "kiosk v1")
            page.get_by_role("button", name="Save layout").click()
            page.get_by_text("Saved layout 'kiosk v1'", exact=False).wait_for(timeout=30_000)
            s.tab("Design")
            page.get_by_role("button", name="Save TOML").click()
            page.get_by_text("Saved design 'kiosk'", exact=False).wait_for(timeout=30_000)
            # Reload: the session (design and layout) is still there.
            page.reload()
            s.effort_heading().wait_for(timeout=LOAD_TIMEOUT_MS)
            s.tab("Design")
            expect(s.field("Rows")).to_have_value("2", timeout=30_000)
            expect(s.field("Design name")).to_have_value("kiosk", timeout=30_000)
            s.tab("Layout")
            page.get_by_text(f"layout {','.join(map(str, layout))} ·").wait_for(timeout=30_000)
            expect(page.get_by_label("menu cell", exact=True)).to_have_value(
                str(layout[3]), timeout=30_000)
            assert s.errors() == [], s.errors()
    finally:
        s.close()
        app.stop()
    # Restart the server: load the saved layout, and its design comes back with it.
    app = start_studio(sessions)
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, "design-restart"):
            page = s.page
            assert app.state.design == THREE                    # a fresh session...
            s.tab("Sessions")
            s.select("Saved layouts", "kiosk v1")
            page.get_by_role("button", name="Load", exact=True).click()
            page.get_by_text(f"Loaded layout 'kiosk v1' (layout {','.join(map(str, layout))} "
                             "on design 'kiosk').").wait_for(timeout=30_000)
            assert app.state.design == built and app.state.layout.cells == layout
            s.tab("Design")
            expect(s.field("Rows")).to_have_value("2", timeout=30_000)
            expect(s.field("Cols")).to_have_value("4", timeout=30_000)
            page.get_by_text("design 'kiosk' (hash", exact=False).wait_for(timeout=30_000)
            s.tab("Layout")
            page.get_by_text(f"layout {','.join(map(str, layout))} ·").wait_for(timeout=30_000)
            assert sorted(app.view._forbidden) == [0] and app.scene.canvas.cols == 4
            assert s.errors() == [], s.errors()
    finally:
        s.close()
        app.stop()


def test_a_malformed_edit_shows_its_one_line_inline_and_keeps_the_design(studio):
    app, page = studio.app, studio.page
    before = app.state.design
    studio.tab("Design")
    for label, text, words in [("Width (m)", "0", "canvas.width = 0.0 is not allowed"),
                               ("Presses", "1, 2, 9", "task.sequences[0].presses[2]")]:
        box = studio.field(label)
        box.fill(text)
        box.press("Tab")
        wait_for(lambda: words in app.state.design_error, 30,
                 f"the inline message ({app.state.design_error!r}, {app.state.draft.data()})")
        line = app.state.design_error
        assert line.startswith("design 'method-three'") and len(line.splitlines()) == 1
        # At the top, under the field and in the Check folder (issue 21).
        page.get_by_text(line).first.wait_for(timeout=30_000)
        assert app.state.design == before and app.state.evaluation.design == before.ident()
        app.tabs.design.open_design(THREE, "method-three")          # put the form back
        wait_for(lambda: page.get_by_text(line).count() == 0, 30, "the line to go")


def test_the_people_controls_render_and_choosing_a_person_changes_the_view(browser, fresh,
                                                                          request):
    """The People folder (issue 10): three people's F beside the population figure, the
    worst-off person marked; choosing a person shows their F and draws their arm."""
    from studio.design.design import load_design

    app = fresh
    design = load_design(Path(__file__).resolve().parents[1] / "docs" / "designs"
                         / "three-people.toml")
    app.tabs.design.open_design(design, "three-people.toml")
    assert app.wait_idle(120)
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, request.node.name):
            page, st = s.page, app.state
            pop = st.population
            page.get_by_text(f"Population F = {pop.mean:.3f}", exact=False).wait_for(
                timeout=30_000)
            expect(page.get_by_label("Person", exact=True)).to_have_value(
                "1: 5th-percentile woman, left-handed", timeout=30_000)
            expect(page.get_by_label("Objective", exact=True)).to_have_value("mean", timeout=30_000)
            page.get_by_role("button", name="Add person").wait_for(timeout=30_000)
            page.get_by_text("(worst-off)").wait_for(timeout=30_000)
            assert s.effort() == f"F = {pop.people[0].evaluation.mean:.3f}"
            assert app.drawing.scene.body.arm == "left"
            s.select("Person", "3: 95th-percentile man")
            wait_for(lambda: st.person == 2, 30, "the choice")
            want = f"F = {pop.people[2].evaluation.mean:.3f}"
            wait_for(lambda: s.effort() == want, 30, "the person's F")
            assert app.wait_idle(120) and app.drawing.scene.body.arm == "right"
            page.get_by_text("right arm, male 95th percentile", exact=False).wait_for(
                timeout=30_000)
            s.select("Objective", "worst")
            page.get_by_text(f"Population F = {pop.worst.evaluation.mean:.3f}",
                             exact=False).wait_for(timeout=30_000)
            page.wait_for_timeout(500)
            assert s.errors() == [], s.errors()
    finally:
        s.close()
        app.tabs.layout.people.set_objective("mean")


def test_a_long_tasks_replay_shows_its_endurance_and_plays_as_a_time_lapse(browser, fresh,
                                                                          request):
    """A long task (issue 17 item 7): the Replay tab's Endurance folder says when the arm
    gave out and how much strength is left, beside the strength-left plot; 60x plays it."""
    from apphelpers import short_long_design

    from studio.evaluate.endurance_words import endurance_phrase

    app = fresh
    design = short_long_design(0.5)
    with app.lock:
        app.state.colour_chosen = False        # an earlier test's page chose MF
        app.tabs.replay.set_speed("1x")
    app.tabs.design.open_design(design, "ten-minutes.toml (0.5 min)")
    assert app.wait_idle(300)
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, request.node.name):
            page, st = s.page, app.state
            rp = st.replay
            assert rp.is_long and rp.endurance_s is not None      # the weak person's
            s.tab("Replay")
            # The Layout tab says it too; the Replay tab's readout is the one on screen.
            page.get_by_text(f"Endurance (min, higher is better): {endurance_phrase(rp.endurance)}",
                             exact=False).locator("visible=true").wait_for(timeout=30_000)
            page.get_by_text("Strength left at the end (% of maximum, higher is better)",
                             exact=False).locator("visible=true").wait_for(timeout=30_000)
            expect(page.get_by_label("Colour muscles by", exact=True)).to_have_value(
                "capacity", timeout=30_000)
            # The heatmap, C_eff(t) and the strength left per region.
            wait_for(lambda: len(s.visible_plots()) == 3, 30, "three figures")
            page.get_by_text("Strength left per region", exact=False).wait_for(timeout=30_000)
            s.select("Speed", "60x")
            wait_for(lambda: st.speed == 60.0, 30, "the speed")
            page.get_by_role("button", name="Play", exact=True).click()
            slider = page.get_by_role("slider").first
            wait_for(lambda: float(slider.get_attribute("aria-valuenow")) >= rp.duration - 0.01,
                     60, "the time-lapse to reach its end")
            page.wait_for_timeout(500)
            assert s.errors() == [], s.errors()
    finally:
        s.close()
        with app.lock:
            app.tabs.replay.set_speed("1x")
