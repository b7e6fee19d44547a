"""What every tab of the studio's page is: a title, an icon, its GUI and three hooks."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from studio.app.server import StudioApp


class Tab:
    """One tab of the page over the shared ``StudioApp`` (state, lock, store, scene, workers).

    ``build(gui)`` adds the tab's GUI handles (inside its page tab, grouped in folders);
    ``ready()`` runs once every tab is built (first content from the store);
    ``on_scene_ready()`` runs once the MuJoCo scene is drawn. Every change of the shared
    state happens under ``app.lock``.
    """

    title = ""
    icon = None                # a viser.Icon

    def __init__(self, app: "StudioApp"):
        self.app = app

    def build(self, gui) -> None:
        raise NotImplementedError

    def ready(self) -> None:
        pass

    def on_scene_ready(self) -> None:
        pass
