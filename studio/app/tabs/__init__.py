"""The tabs of the studio's page, one module each, over the shared ``StudioApp``.

- ``layout_tab``:   move buttons, F and each F_i, the people (``people_folder``: its
                    People folder; ``placement_folder``: where the panel floats), cost
                    map, candidates from jobs
- ``design_tab``:   edit the design (canvas, buttons, task, constraints), open and save files
- ``replay_tab``:   the simulated user on the current layout in 3D, heatmap and C_eff(t)
- ``jobs_tab``:     optimization jobs (and the comparisons' progress)
- ``compare_tab``:  saved layouts over paired trials, and the report to download
- ``sessions_tab``: save, load, rename, delete, export and import layouts

Every tab is a ``tab.Tab``. To add one: write ``tabs/<name>_tab.py`` with a ``Tab``
subclass (its ``title``, ``icon``, ``build(gui)`` and the hooks it needs) and add one
line to ``Tabs.__init__`` below, where it belongs in the page's order. A tab tells the
others what it did through ``app.events`` (``studio.app.events``) and asks only the editor
(``app.editor``, the Layout tab) and the player (``app.player``, the Replay tab) for
anything, through their Protocols in ``tab.py``; the server, which builds them, reaches
every tab as ``app.tabs.<name>``.
"""

from __future__ import annotations

from typing import Iterator

from studio.app import browser_fixes
from studio.app.tabs.compare_tab import CompareTab
from studio.app.tabs.design_tab import DesignTab
from studio.app.tabs.jobs_tab import JobsTab
from studio.app.tabs.layout_tab import LayoutTab
from studio.app.tabs.replay_tab import ReplayTab
from studio.app.tabs.sessions_tab import SessionsTab
from studio.app.tabs.tab import Tab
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
        app.editor, app.player = self.layout, self.replay   # what other tabs may ask of them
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
