"""What workers run: trials of layouts, from plain data, the same on every executor.

A batch of evaluations is many independent tasks ``fn(item)`` (``studio.evaluate.executors``).
The item is plain data, never a MuJoCo object, so any process that has the package can
run it, on this machine or on a Ray cluster:

- ``TrialSpec``: what every trial of a batch shares. ``task``: the Task as a dict (the
  canvas, the buttons' sizes, the sequences, the rests: what the design asks of a
  trial; a cost map's one-button task and the method's named tasks are Tasks, not
  design files, so the Task is what travels), ``user`` (a simulated user's name),
  ``person`` (a ``studio.design.design.Person`` as a dict, or None for the model as
  built), and ``key``, a hash of the three.
- ``TreeChunk(spec, layouts, seeds)`` -> ``tree_chunk``: every seed of layouts that
  share a prefix, through the prefix tree (exhaustive search).
- ``LayoutTrials(spec, layout, seeds)`` -> ``layout_trials``: the trials of one layout
  (random and BO batches, compare, check, report); a cost map's cell is the layout
  ``(cell,)`` of its one-button task.

Each returns ``TrialResult``s (one per seed, per layout), the numbers of full rollouts
whichever process ran them. A worker builds the task, the scene (``scene_for(task,
person)``) and the user once per ``spec.key`` and keeps them (``context``). The process
that asked reads the store, submits only what is missing, writes what comes back and
reduces in a fixed order (``studio.evaluate.batches``).

In this process (``inline``) the caller's cancel is seen between layouts and between
trials (``TaskCancelled``); in a worker, cancel stops the worker itself.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import threading
from dataclasses import asdict, dataclass
from typing import NamedTuple

from studio.design.design import Person
from studio.design.geometry import Canvas, Layout
from studio.design.task import Task, get_task
from studio.evaluate.prefix_tree import evaluate_tree
from studio.evaluate.trial import TrialResult, trial_of
from studio.sim.scene import Scene, scene_for
from studio.sim.simulate import Controller, run_rollout
from studio.users import get_user


class TaskCancelled(Exception):
    """Raised inside a task run in this process when the caller's cancel is set."""


def task_to_dict(task: Task) -> dict:
    """A Task as plain data (``task_from_dict`` gives it back, equal)."""
    return asdict(task)


def task_from_dict(d: dict) -> Task:
    return Task(**{**d, "canvas": Canvas(**d["canvas"]),
                   "button_sizes": tuple(float(s) for s in d["button_sizes"]),
                   "sequences": tuple(tuple(int(b) for b in s) for s in d["sequences"]),
                   "counts": tuple(int(c) for c in d["counts"])})


@dataclass(frozen=True)
class TrialSpec:
    """What the trials of a batch share: task (a Task as a dict), user, person (or None)."""

    task: dict
    user: str
    person: dict | None = None

    @classmethod
    def of(cls, task: str | Task, user: str = "planner",
           person: Person | dict | None = None) -> "TrialSpec":
        t = get_task(task)
        if isinstance(person, Person):
            person = asdict(person)
        return cls(task_to_dict(t), str(user), dict(person) if person is not None else None)

    @property
    def key(self) -> str:
        """16 hex digits over task, user and person: a worker's cache key."""
        text = json.dumps([self.task, self.user, self.person], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def build_task(self) -> Task:
        return task_from_dict(self.task)

    def build_person(self) -> Person | None:
        return Person(**self.person) if self.person is not None else None


_CONTEXTS: dict[tuple[str, int], tuple[Task, Scene, Controller]] = {}


def context(spec: TrialSpec) -> tuple[Task, Scene, Controller]:
    """(task, scene, user) of ``spec``, built once per process and thread (``get_user``)
    and kept."""
    key = (spec.key, threading.get_ident())
    if key not in _CONTEXTS:
        task = spec.build_task()
        scene = scene_for(task, spec.build_person())
        _CONTEXTS[key] = (task, scene, get_user(spec.user, scene))
    return _CONTEXTS[key]


class TreeChunk(NamedTuple):
    """Layouts that share a simulated prefix, and the trial seeds to run for each."""

    spec: TrialSpec
    layouts: tuple[tuple[int, ...], ...]
    seeds: tuple[int, ...]


class LayoutTrials(NamedTuple):
    """One layout (cells in button order) and the trial seeds to run."""

    spec: TrialSpec
    layout: tuple[int, ...]
    seeds: tuple[int, ...]


_cancel = None      # the caller's cancel while a task runs in this process (``inline``)


def _check_cancel() -> None:
    if _cancel is not None and _cancel.is_set():
        raise TaskCancelled()


@contextlib.contextmanager
def inline(cancel):
    """Run tasks in this process with ``cancel`` (anything with ``is_set()``) seen inside."""
    global _cancel
    before, _cancel = _cancel, cancel
    try:
        yield
    finally:
        _cancel = before


class _Flag:
    """``evaluate_tree``'s cancel: this process's cancel while inline, never in a worker."""

    def is_set(self) -> bool:
        return _cancel is not None and _cancel.is_set()


def tree_chunk(item: TreeChunk) -> list[list[TrialResult]]:
    """[[TrialResult per seed] per layout], in the chunk's order, via the prefix tree."""
    task, scene, _ = context(item.spec)
    per_seed = []
    for s in item.seeds:
        per_seed.append(evaluate_tree(item.layouts, task, item.spec.user, s, cancel=_Flag(),
                                      scene=scene))
        _check_cancel()
    return [[r[lay] for r in per_seed] for lay in item.layouts]


def layout_trials(item: LayoutTrials) -> list[TrialResult]:
    """[TrialResult per seed] of one layout: full rollouts."""
    task, scene, controller = context(item.spec)
    layout = Layout.of(item.layout, task.canvas)
    out = []
    for s in item.seeds:
        _check_cancel()
        out.append(trial_of(run_rollout(scene, controller, layout, task, int(s))))
    return out
