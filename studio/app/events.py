"""How the studio's tabs tell each other what happened: named events and their listeners.

A tab says what it did (``app.events.emit(LAYOUTS_SAVED)``); the tabs that show it
listen (``app.events.on(LAYOUTS_SAVED, ...)``, in their ``__init__``); no tab reaches into
another's handles. What a tab may ask of the editor (the Layout tab) and of the player
(the Replay tab) is their Protocols in ``studio.app.tabs.tab``, served as ``app.editor``
and ``app.player``. Listeners run at once, in the order they subscribed, in the emitting
thread (under the lock where the emitter holds it).
"""

from __future__ import annotations

from typing import Callable

#: The editor works on a new or edited design; ``from_form``: the edit came from the
#: Design tab's form (which keeps what is typed).
DESIGN_SHOWN = "design shown"
#: The session's design is another one than before (not only another placement of it).
DESIGN_REPLACED = "design replaced"
#: Saved layouts or designs were written, renamed or deleted; ``select``: a layout's name
#: to show (or None).
LAYOUTS_SAVED = "layouts saved"
#: The population objective of new jobs and comparisons changed.
OBJECTIVE_CHANGED = "objective changed"
#: A job was started: the list of jobs is out of date.
JOB_STARTED = "job started"
#: A job's row changed (``job``: the ``studio.store.Job`` as the Jobs tab shows it now).
JOB_SHOWN = "job shown"

NAMES = (DESIGN_SHOWN, DESIGN_REPLACED, LAYOUTS_SAVED, OBJECTIVE_CHANGED, JOB_STARTED, JOB_SHOWN)


class Events:
    """Listeners of the named events (``NAMES``); ``emit(name, **facts)`` calls each one
    with the facts as keywords."""

    def __init__(self) -> None:
        self._listeners: dict[str, list[Callable[..., object]]] = {n: [] for n in NAMES}

    def _check(self, name: str) -> None:
        if name not in self._listeners:
            raise ValueError(f"unknown studio event {name!r}; expected one of {', '.join(NAMES)}")

    def on(self, name: str, listener: Callable[..., object]) -> None:
        self._check(name)
        self._listeners[name].append(listener)

    def emit(self, name: str, **facts) -> None:
        self._check(name)
        for listener in list(self._listeners[name]):
            listener(**facts)
