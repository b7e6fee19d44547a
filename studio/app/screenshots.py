"""The README's screenshots of the studio (``python -m studio.cli.app_screenshots``).

Starts a studio on a free loopback port with a throw-away sessions folder, drives
Debian's chromium with Playwright (never a downloaded browser) through a designer's
walkthrough and writes PNGs to ``static/screenshots/``:

1. ``layout.png``    the scene and the layout editor with F and each F_i
2. ``costmap.png``   the cost-map overlay on the canvas
3. ``refused.png``   a drop on an occupied cell, refused with a message
4. ``replay.png``    a replay mid-way, muscles coloured by activation, the figures
5. ``jobs.png``      an optimization job finished, ready to load
6. ``compare.png``   two saved layouts compared: table and box plot
7. ``sessions.png``  the sessions tab after saving and exporting
8. ``design.png``    the Design tab on the 4 x 8 settings panel
                     (``docs/designs/settings-panel.toml``): its form and check, the
                     canvas with the forbidden cells shaded and the pinned button locked
9. ``people.png``    the People folder on ``docs/designs/three-people.toml``: each
                     person's F beside the population figure, the worst-off person in
                     red, the left-handed woman's arm drawn (``--only people`` takes
                     just this one)
10. ``eyes.png``     the user's view on the settings panel with the cost map: the camera
                     at the person's eye point looking at the canvas centre, every cell
                     in sight, the control panel folded by the studio to a bar above the
                     canvas (``--only eyes`` takes just this one)
11. ``export.png``   Sessions -> Export .glb: the exported file drawn by viser over the
                     canvas it was made from (``--only export`` takes just this one)
"""

from __future__ import annotations

import socket
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-gl=swiftshader",
                 "--disable-background-networking", "--disable-component-update",
                 "--no-first-run"]
VIEWPORT = {"width": 1400, "height": 900}
ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "static" / "screenshots"
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"
THREE_PEOPLE = ROOT / "docs" / "designs" / "three-people.toml"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = predicate()
        if v:
            return v
        time.sleep(0.05)
    raise TimeoutError(f"timed out waiting for {what}")


def _shrink(path: Path) -> None:
    """Re-save a screenshot with a 256-colour palette (about a third of the size)."""
    from PIL import Image

    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def _open_page(app, browser):
    """A page on the studio once its F is shown, and its viser client (camera reported)."""
    known = set(app.server.get_clients())
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(app.url)
    page.locator("h3", has_text="F = ").wait_for(timeout=90_000)
    client = _wait(lambda: next((c for i, c in app.server.get_clients().items()
                                 if i not in known), None), 30, "the client")
    _wait(lambda: client.camera.image_width == VIEWPORT["width"], 30, "the camera")
    # Close viser's software-rendering notice so it does not cover the scene.
    for b in page.locator(".mantine-Notification-root button").all():
        b.click()
    return page, client


def _shot(page, path: Path, settle: float = 1.5) -> Path:
    page.mouse.move(5, VIEWPORT["height"] - 5)     # no hover tooltips
    time.sleep(settle)
    page.screenshot(path=str(path))
    _shrink(path)
    print(f"wrote {path}", file=sys.stderr)
    return path


@contextmanager
def _studio_page(design_file: Path | None = None):
    """A studio on a free port with a throw-away sessions folder (on ``design_file``, or
    the method's design), and one chromium page on it: yields (app, page, client)."""
    from playwright.sync_api import sync_playwright

    from studio.app.server import StudioApp
    from studio.design.design import load_design

    with tempfile.TemporaryDirectory() as tmp:
        extra = ({"design": load_design(design_file), "design_source": design_file.name}
                 if design_file is not None else {})
        app = StudioApp(port=_free_port(), sessions_dir=tmp, **extra)
        try:
            app.scene_ready.wait(120)
            app.wait_idle(120)
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page, client = _open_page(app, browser)
                yield app, page, client
                browser.close()
        finally:
            app.stop()


def take_people(out: Path = OUT) -> list[Path]:
    """9. The People folder on the three people's design, the left-handed woman chosen."""
    out.mkdir(parents=True, exist_ok=True)
    with _studio_page(THREE_PEOPLE) as (app, page, client):
        app.set_view(client, "Front")          # both shoulders in view
        page.get_by_text("Population F =", exact=False).wait_for(timeout=30_000)
        return [_shot(page, out / "people.png", 2.5)]


def take_eyes(out: Path = OUT) -> list[Path]:
    """10. The user's view of the 4 x 8 settings panel, the cost map on."""
    from studio.app.view import EYES

    out.mkdir(parents=True, exist_ok=True)
    from studio.app.server import EYES_LABEL

    with _studio_page(PANEL) as (app, page, client):
        page.get_by_label("Cost map overlay").check()
        _wait(lambda: app.state.costmap is not None, 300, "the cost map")
        # The studio folds its control panel to a bar in this view (it would cover the
        # canvas's right columns) and frames the canvas below that bar.
        page.get_by_role("button", name=EYES, exact=True).click()
        page.get_by_text(EYES_LABEL, exact=True).wait_for(timeout=30_000)
        return [_shot(page, out / "eyes.png", 2.5)]


def take_export(out: Path = OUT) -> list[Path]:
    """11. A saved layout exported as .glb and that file drawn in the 3D view."""
    out.mkdir(parents=True, exist_ok=True)
    with _studio_page() as (app, page, client):
        assert app.tabs.sessions.save_layout("centre row", "")
        app.tabs.sessions.refresh_layouts(select="centre row")
        page.get_by_role("tab", name="Sessions").click()
        page.get_by_role("button", name="Export .glb", exact=True).click()
        page.get_by_text("Exported saved layout 'centre row'", exact=False).wait_for(
            timeout=30_000)
        return [_shot(page, out / "export.png", 2.5)]


def take(out: Path = OUT, job_budget: int = 30) -> list[Path]:
    from playwright.sync_api import sync_playwright

    from studio.app.server import StudioApp
    from studio.app.view import project
    from studio.design.design import builtin_design

    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with tempfile.TemporaryDirectory() as tmp:
        app = StudioApp(port=_free_port(), sessions_dir=tmp)
        try:
            app.scene_ready.wait(60)
            app.wait_idle(60)
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page, client = _open_page(app, browser)

                def shot(name: str, settle: float = 1.5) -> None:
                    written.append(_shot(page, out / name, settle))

                def screen(world):
                    box = page.locator("canvas").first.bounding_box()
                    x, y = project(client.camera, world)
                    return box["x"] + x * box["width"], box["y"] + y * box["height"]

                def drag(a, b, hold: bool = False):
                    (ax, ay), (bx, by) = screen(a), screen(b)
                    page.mouse.move(ax, ay)
                    page.mouse.down()
                    for i in range(1, 13):
                        page.mouse.move(ax + (bx - ax) * i / 12, ay + (by - ay) * i / 12)
                        time.sleep(0.03)
                    page.mouse.up()

                def field(label: str):
                    return page.locator(f"xpath=//label[normalize-space(text())='{label}']/ancestor"
                                        "::div[contains(@class, 'mantine-Flex-root')][1]//input")

                def select(label: str, option: str) -> None:
                    page.get_by_label(label, exact=True).click()
                    page.get_by_role("option", name=option, exact=True).click()

                # 1. Layout: move button 1 up-left by dragging it, see F change.
                drag(app.view.button_world(0), app.scene.cell_world(7))
                page.get_by_text("layout 7,9,10 ·").wait_for(timeout=30_000)
                shot("layout.png")
                # 2. Cost map overlay.
                page.get_by_label("Cost map overlay").check()
                _wait(lambda: app.state.costmap is not None, 120, "the cost map")
                shot("costmap.png", 2.5)
                page.get_by_label("Cost map overlay").uncheck()
                # 3. A refused drop.
                drag(app.view.button_world(2), app.scene.cell_world(9))
                page.get_by_text("Refused:", exact=False).wait_for(timeout=30_000)
                shot("refused.png")
                # 4. Replay, paused mid-way.
                page.get_by_role("tab", name="Replay").click()
                page.get_by_role("button", name="Play", exact=True).click()
                _wait(lambda: app.state.frame > 0, 30, "the replay to play")
                app.tabs.replay.seek(app.state.replay.duration * 0.55)   # paused mid-way
                shot("replay.png", 2.5)
                # 5. A job.
                page.get_by_role("tab", name="Jobs").click()
                select("Method", "random")
                budget = field("Budget (0 = default)")
                budget.fill(str(job_budget))
                budget.press("Tab")
                _wait(lambda: app.tabs.jobs.gui_budget.value == job_budget, 10, "the budget")
                page.get_by_role("button", name="Start job").click()
                jid = _wait(lambda: max(app.tabs.jobs.rows, default=None), 30, "the job")
                _wait(lambda: app.store.get_job(jid).status in ("done", "failed", "cancelled"),
                      600, "the job")
                _wait(lambda: app.tabs.jobs.shown.get(jid, ("",))[0] == app.store.get_job(jid).status,
                      10, "the job row")
                shot("jobs.png")
                # 6. Compare: save the job's layout and the baseline, compare them.
                app.tabs.jobs.save_job_result(jid)
                app.tabs.layout.load_layout((8, 9, 10), builtin_design("method-three"))
                app.wait_idle()
                assert app.tabs.sessions.save_layout("static baseline", "cells 8, 9, 10")
                page.get_by_role("tab", name="Compare").click()
                for box in app.tabs.compare.boxes.values():
                    box.value = True
                app.tabs.compare.gui_trials.value = 10
                page.get_by_role("button", name="Compare", exact=True).click()
                _wait(lambda: app.tabs.compare.shown is not None and
                      app.tabs.compare.shown == app.state.compare_job, 600, "the comparison")
                shot("compare.png", 2.5)
                # 7. Sessions.
                page.get_by_role("tab", name="Sessions").click()
                name = field("Name")
                name.fill("centre row")
                name.press("Tab")
                page.get_by_role("button", name="Save layout").click()
                page.get_by_text("Saved layout 'centre row'", exact=False).wait_for(timeout=30_000)
                page.get_by_role("button", name="Export", exact=True).click()
                page.get_by_text("Exported saved layout 'centre row'", exact=False).wait_for(
                    timeout=30_000)
                shot("sessions.png")
                # 8. The Design tab on the 4 x 8 settings panel.
                assert app.tabs.design.open_file(PANEL.read_bytes(), PANEL.name)
                app.wait_idle(60)
                page.get_by_role("tab", name="Design").click()
                page.get_by_text("Design settings panel (hash", exact=False).wait_for(
                    timeout=30_000)
                app.set_view(client, "Over the shoulder")          # the preset follows the canvas
                select("Button", "3: menu")
                shot("design.png", 2.5)
                browser.close()
        finally:
            app.stop()
    return written
