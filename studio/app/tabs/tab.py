"""What every tab of the studio's page is (a title, an icon, its GUI and three hooks), and
what one tab may ask of another: ``Editor`` (the Layout tab) and ``Player`` (the Replay tab);
what a tab tells the others goes through ``studio.app.events``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from studio.app.server import StudioApp
    from studio.design.design import Design


ERROR_COLOR = "#c0392b"


def error_markdown(text: str) -> str:
    """Markdown for a refusal or failure, in every tab: bold, in red."""
    return f"<span style='color:{ERROR_COLOR}'>**{text}**</span>"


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


class Editor(Protocol):
    """What other tabs may ask of the Layout tab (``app.editor``)."""

    def load_layout(self, cells, design: "Design | None" = None, message: str = "") -> None: ...

    def set_design(self, design: "Design", cells=None, source: str | None = None,
                   message: str = "", from_form: bool = False, push: bool = True,
                   keep_placement: bool = False) -> None: ...

    def request_evaluation(self) -> None: ...


class Player(Protocol):
    """What other tabs may ask of the Replay tab (``app.player``)."""

    def button_states(self) -> list[str]: ...

    def set_replay(self, replay) -> None: ...

    def request_replay(self, user: str) -> None: ...
