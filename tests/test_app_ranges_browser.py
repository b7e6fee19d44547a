"""The Design tab's placement ranges in a real browser (Debian's chromium, a real viser
server): turning Up into a range and typing its max in the page makes the Layout tab's
Placement folder offer those heights, and choosing one there moves the canvas."""

from __future__ import annotations

import pytest
from apphelpers import start_studio, wait_for
from playwright.sync_api import expect
from test_app_browser import Studio, screenshot_on_failure, type_into  # noqa: F401


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = start_studio(tmp_path_factory.mktemp("ranges-browser-sessions"))
    yield a
    a.stop()


def test_a_range_typed_in_the_design_tab_is_offered_by_the_placement_folder(browser, app,
                                                                             request):
    st = app.state
    s = Studio(browser, app)
    try:
        with screenshot_on_failure(s.page, request.node.name):
            page = s.page
            s.tab("Design")
            s.select("Up is", "range")
            wait_for(lambda: st.ranged is not None
                     and st.ranged.placement_ranges == {"up": (-0.1, 0.0, 0.1)}, 30,
                     "up as a range around its value")
            expect(s.field("Up max (m)")).to_have_value("0.1", timeout=30_000)
            type_into(s, "Up max (m)", "0.2",
                      lambda: st.ranged is not None and st.ranged.placement_ranges.get("up")
                      == (-0.1, 0.0, 0.1, 0.2))
            page.get_by_text("4 placements of its canvas", exact=False).first.wait_for(
                timeout=30_000)
            assert app.wait_idle(120)
            s.tab("Layout")
            page.get_by_text("4 placements of design 'method-three'",
                             exact=False).first.wait_for(timeout=30_000)
            up = page.get_by_label("Up (m)", exact=True).locator("visible=true")
            expect(up).to_have_value("0", timeout=30_000)        # the range's middle
            up.click()
            options = page.get_by_role("option")
            expect(options).to_have_text(["-0.1", "0", "0.1", "0.2"], timeout=30_000)
            page.get_by_role("option", name="0.2", exact=True).click()
            wait_for(lambda: st.design.canvas.up == pytest.approx(0.2), 30, "the choice")
            assert app.wait_idle(120) and app.view.design.canvas.up == pytest.approx(0.2)
            page.get_by_text("Canvas placed at up +0.20 m",
                             exact=False).first.wait_for(timeout=30_000)
            page.wait_for_timeout(300)
            assert s.errors() == [], s.errors()
    finally:
        s.close()
