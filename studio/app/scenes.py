"""The studio's scenes: ``scene_for`` of a design's task (for a person), only the last few kept.

``studio.sim.scene.scene_for`` caches one compiled scene per configuration for the life
of the process (tens of MB each), and ``studio.users.get_user`` one controller per
scene. A designer typing a canvas width makes a new configuration with every valid
keystroke, so the studio keeps the ``KEEP`` scenes it used last and lets go of the others
(``_forget``: they leave both caches and are rebuilt if asked for again).
A design with three people uses up to six (each person's task and cost-map scenes), so
``KEEP`` is eight; another person's body takes seconds to build the first time.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from studio.design.design import Design, Person
from studio.design.task import Task, get_task
from studio.evaluate.evaluation import costmap_task
from studio.sim.scene import Scene, scene_for

KEEP = 8


class Scenes:
    """Scenes of tasks, least recently used forgotten beyond ``keep``. Thread-safe."""

    def __init__(self, keep: int = KEEP):
        self.keep = keep
        self._used: OrderedDict[str, Scene] = OrderedDict()     # scene hash -> scene
        self._lock = threading.Lock()

    def of_task(self, task: Task, person: Person | None = None) -> Scene:
        scene = scene_for(task, person)
        with self._lock:
            self._used[scene.hash] = scene
            self._used.move_to_end(scene.hash)
            old = [self._used.popitem(last=False)[1] for _ in range(len(self._used) - self.keep)]
        for s in old:
            _forget(s)
        return scene

    def of(self, design: Design, person: Person | None = None) -> Scene:
        """The scene of the design's task (its canvas and buttons) for ``person``'s body
        (None: the model as built)."""
        return self.of_task(get_task(design), person)

    def of_costmap(self, design: Design, person: Person | None = None) -> Scene:
        """The scene of the design's cost map (one button pressed from rest) for ``person``."""
        return self.of_task(costmap_task(design), person)

    def __len__(self) -> int:
        with self._lock:
            return len(self._used)


def _forget(scene: Scene) -> None:
    """Drop a scene from the process-wide caches of ``studio.sim.scene``,
    ``studio.users`` and the executor layer's tasks run in this process
    (``studio.evaluate.tasks``; whatever still holds it keeps it until done)."""
    import studio.users
    from studio.evaluate import tasks
    from studio.sim import scene as scene_module

    scenes = getattr(scene_module, "_SCENES", None)       # configuration -> Scene
    for key, value in list(scenes.items() if isinstance(scenes, dict) else ()):
        if value is scene:
            scenes.pop(key, None)
    controllers = getattr(studio.users, "_USERS", None)          # (user, scene hash, thread) -> controller
    for key in list(controllers if isinstance(controllers, dict) else ()):
        if isinstance(key, tuple) and scene.hash in key:
            controllers.pop(key, None)
    for key, (_task, held, _user) in list(tasks._CONTEXTS.items()):   # (spec key, thread) -> context
        if held is scene:
            tasks._CONTEXTS.pop(key, None)


def cached_scenes() -> int:
    """How many compiled scenes the process holds (for tests)."""
    from studio.sim import scene as scene_module
    return len(getattr(scene_module, "_SCENES", {}))
