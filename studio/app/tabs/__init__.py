"""The tabs of the studio's page, one module each, over the shared ``StudioApp``.

- ``layout``:   move buttons, F and each F_i, the people (``people``: its People
                folder), cost map, candidates from jobs
- ``design``:   edit the design (canvas, buttons, task, constraints), open and save files
- ``replay``:   the simulated user on the current layout in 3D, heatmap and C_eff(t)
- ``jobs``:     optimization jobs (and the comparisons' progress)
- ``compare``:  saved layouts over paired trials, and the report to download
- ``sessions``: save, load, rename, delete, export and import layouts

Every tab is a ``base.Tab``. To add one: write ``tabs/<name>.py`` with a ``Tab``
subclass (its ``title``, ``icon``, ``build(gui)`` and the hooks it needs) and add one
line to ``Tabs.__init__`` below, where it belongs in the page's order. Tabs reach each
other as ``app.tabs.<name>``.
"""

from __future__ import annotations

from typing import Iterator

from studio.app import browser_fixes
from studio.app.tabs.base import Tab
from studio.app.tabs.compare import CompareTab
from studio.app.tabs.design import DesignTab
from studio.app.tabs.jobs import JobsTab
from studio.app.tabs.layout import LayoutTab
from studio.app.tabs.replay import ReplayTab
from studio.app.tabs.sessions import SessionsTab
from studio.glossary import glossary_markdown


class Tabs:
    """The page's tabs, in page order, built into one viser tab group."""

    def __init__(self, app):
        app.tabs = self             # the tabs reach each other through it while they build
        self.layout = LayoutTab(app)
        self.design = DesignTab(app)
        self.replay = ReplayTab(app)
        self.jobs = JobsTab(app)
        self.compare = CompareTab(app)
        self.sessions = SessionsTab(app)
        gui = app.server.gui
        group = gui.add_tab_group()
        for tab in self:
            with group.add_tab(tab.title, tab.icon):
                tab.build(gui)
        # Under every tab: what each term and muscle code means (closed until asked).
        with gui.add_folder("Glossary", expand_by_default=False):
            self._glossary = gui.add_markdown(glossary_markdown())
        self.replay.watch_tabs(gui)
        browser_fixes.tab_watch(app.server, "Replay", self.replay.gui_left,
                                self.replay.gui_shown)
        for tab in self:
            tab.ready()

    def __iter__(self) -> Iterator[Tab]:
        return iter([t for t in vars(self).values() if isinstance(t, Tab)])
