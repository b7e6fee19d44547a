"""``evaluate`` with a per-trial cache in the store: repeated evaluations cost nothing.

Trial k of ``evaluate_cached(seed=S)`` is trial seed S + k, exactly as in
``evaluation.evaluate``; each is looked up by its TrialKey (scene hash, user and
its configuration hash, task, layout, trial seed, effort model), only missing
trials are simulated, and each is stored as soon as it is done. The stored value
holds what ``summarize`` needs, so the Evaluation is the same, number for number.
"""

from __future__ import annotations

import hashlib
import os
import time
from typing import Callable

import numpy as np

from .errors import StudioError
from .evaluation import (EFFORT_MODELS, ButtonEffort, Evaluation, check_trials, get_user,
                         rollout_effort)
from .geometry import Layout, LayoutError
from .scene import Scene, get_scene
from .simulate import Controller, Rollout, run_rollout
from .store import Store, TrialKey, default_path
from .task import Task, get_task

VALUE_FIELDS = ("user", "buttons", "cells", "efforts", "pressed", "required", "completion_time")


def user_hash(controller: Controller) -> str:
    """A stable hash of what makes this controller behave as it does.

    ``cache_id`` (e.g. the RL policy file's hash) when the controller has one, else
    a hash of ``repr(controller.config)`` (the planner's frozen PlannerConfig).
    """
    cache_id = getattr(controller, "cache_id", None)
    if cache_id is not None:
        return str(cache_id)
    config = getattr(controller, "config", None)
    if config is None:
        raise StudioError(f"user {getattr(controller, 'name', controller)!r} has neither a "
                          "cache_id nor a config; expected one of them to cache its trials")
    return hashlib.sha256(repr(config).encode()).hexdigest()[:16]


def task_key(task: Task) -> str:
    """The task's name, plus a hash of its parameters when it is not the standard task."""
    try:
        standard = get_task(task.name) == task
    except LayoutError:
        standard = False
    return task.name if standard else f"{task.name}@{hashlib.sha256(repr(task).encode()).hexdigest()[:12]}"


def trial_value(rollout: Rollout, effort_model: str) -> dict:
    """What one trial contributes to an Evaluation (JSON-ready)."""
    f = rollout_effort(rollout, effort_model)
    return {
        "user": rollout.user,
        "buttons": [int(s.button) for s in rollout.segments],
        "cells": [int(s.cell) for s in rollout.segments],
        "efforts": [float(x) for x in f],         # F_i per transition, with failure penalty
        "pressed": [bool(s.pressed) for s in rollout.segments],
        "required": len(rollout.sequence),        # presses the task asked for
        "completion_time": float(rollout.completion_time),
    }


def summarize_trials(layout: Layout, task: Task, values: list[dict], seed: int,
                     effort_model: str, wall_s: float) -> Evaluation:
    """Reduce stored trial values to an Evaluation (the same arithmetic as ``summarize``)."""
    n = len(layout)
    per_trial, per_button, presses, required = [], np.zeros(n), 0, 0
    for v in values:
        f = np.asarray(v["efforts"], dtype=float)
        per_trial.append(float(f.sum()))
        for button, fi in zip(v["buttons"], f):
            per_button[button] += fi
        presses += sum(v["pressed"])
        required += v["required"]
    per_button /= len(values)
    success = [len(v["pressed"]) == v["required"] and all(v["pressed"]) for v in values]
    return Evaluation(
        layout=layout.cells, user=values[0]["user"], task=task.name, trials=len(values),
        seed=seed, effort_model=effort_model, per_trial=tuple(per_trial),
        per_button=tuple(ButtonEffort(i, layout.cells[i], float(per_button[i])) for i in range(n)),
        success_rate=float(np.mean(success)),
        press_rate=presses / required,
        completion_time_s=float(np.mean([v["completion_time"] for v in values])),
        wall_s=wall_s)


_DEFAULT_STORES: dict[tuple[str, int], Store] = {}


def default_store() -> Store:
    """One Store per process on ``default_path()``."""
    key = (str(default_path().resolve()), os.getpid())
    if key not in _DEFAULT_STORES:
        _DEFAULT_STORES[key] = Store(default_path())
    return _DEFAULT_STORES[key]


def trial_keys(layout: Layout, task: Task, controller: Controller, scene: Scene,
               seeds: list[int], effort_model: str) -> list[TrialKey]:
    uh, tk = user_hash(controller), task_key(task)
    return [TrialKey(scene.hash, controller.name, uh, tk, layout.cells, int(s), effort_model)
            for s in seeds]


def evaluate_cached(layout: Layout | str | tuple, task: str | Task = "three",
                    user: str = "planner", trials: int = 3, seed: int = 0,
                    effort_model: str = "3cc-r", store: Store | None = None,
                    scene: Scene | None = None,
                    progress: Callable[[int, int], None] | None = None) -> Evaluation:
    """``evaluation.evaluate`` that simulates only the trials the store does not hold.

    progress(done, total) is called after the cache lookup and after each simulated trial.
    wall_s is this call's wall time (near zero when every trial was cached).
    """
    task = get_task(task) if isinstance(task, str) else task
    if isinstance(layout, str):
        layout = Layout.parse(layout, task.n_buttons)
    elif not isinstance(layout, Layout):
        layout = Layout.of(layout)
    task.check(layout)
    trials = check_trials(trials)
    if effort_model not in EFFORT_MODELS:
        raise LayoutError(f"unknown effort model {effort_model!r}; "
                          f"expected one of {', '.join(EFFORT_MODELS)}")
    scene = scene or get_scene()
    controller = get_user(user, scene)
    store = store if store is not None else default_store()
    t0 = time.perf_counter()
    seeds = [seed + k for k in range(trials)]
    keys = trial_keys(layout, task, controller, scene, seeds, effort_model)
    found = store.get_trials(keys)
    missing = [k for k in keys if k not in found]
    done = trials - len(missing)
    if progress:
        progress(done, trials)
    new: dict[TrialKey, dict] = {}
    for key in missing:
        rollout = run_rollout(scene, controller, layout, task, key.seed)
        new[key] = trial_value(rollout, effort_model)
        store.put_trials({key: new[key]})   # per trial: an interrupted call keeps its work
        done += 1
        if progress:
            progress(done, trials)
    values = [found[k] if k in found else new[k] for k in keys]
    return summarize_trials(layout, task, values, seed, effort_model, time.perf_counter() - t0)
