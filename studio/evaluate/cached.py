"""``evaluate`` with a per-trial cache in the store: repeated evaluations cost nothing.

Trial k of ``evaluate_cached(seed=S)`` is trial seed S + k, exactly as in
``evaluation.evaluate``; each is looked up by its TrialKey (the fingerprint of
everything that defines the trial, ``studio.evaluate.fingerprint``, plus layout and
trial seed), only missing trials are simulated (``studio.evaluate.batches``: in this
process or on an executor), and each is stored by this process as soon as it is
done (in this process) or in batches (on an executor). The store keeps each trial's ``TrialResult`` (``to_json``) with both effort
models, so the Evaluation is the same, number for number, whichever effort model
asks. ``lookup`` and ``save`` do the same for many layouts at once (the
optimizers' objective): a prefix-tree trial has exactly a full rollout's numbers,
so every path shares one cache.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from typing import Callable, Iterable

from studio.design.design import Design, Person
from studio.design.geometry import Layout
from studio.design.task import Task
from studio.evaluate.batches import (  # noqa: F401  (trial_keys re-exported)
    run_trials,
    save_trials,
    stored_result,
    trial_keys,
)
from studio.evaluate.evaluation import (
    Evaluation,
    check_request,
    design_ident,
    get_user,
    summarize_trials,
)
from studio.evaluate.fingerprint import trial_fingerprint
from studio.evaluate.tasks import TrialSpec
from studio.evaluate.trial import TrialResult
from studio.sim.scene import Scene, scene_for
from studio.store import Store, default_path

_DEFAULT_STORES: dict[tuple[str, int], Store] = {}


def default_store() -> Store:
    """One Store per process on ``default_path()``."""
    key = (str(default_path().resolve()), os.getpid())
    if key not in _DEFAULT_STORES:
        _DEFAULT_STORES[key] = Store(default_path())
    return _DEFAULT_STORES[key]


def lookup(store: Store, layouts: Iterable[tuple[int, ...]], task: Task, user: str,
           seeds: list[int], scene: Scene | None = None
           ) -> dict[tuple[int, ...], list[TrialResult]]:
    """The stored trials (one per seed, in order) of each layout that has all of them."""
    scene = scene or scene_for(task)
    controller = get_user(user, scene)
    fp = trial_fingerprint(scene, controller, task)
    keys = {tuple(lay): trial_keys(Layout(tuple(lay), task.canvas), task, controller, scene,
                                   seeds, fp)
            for lay in layouts}
    found = {k: stored_result(v) for k, v in
             store.get_trials([k for ks in keys.values() for k in ks]).items()}
    return {lay: [found[k] for k in ks] for lay, ks in keys.items()
            if all(found.get(k) is not None for k in ks)}


def save(store: Store, results: Iterable[TrialResult], task: Task, user: str,
         scene: Scene | None = None) -> None:
    """Store TrialResults (any layouts, any seeds) in one transaction."""
    scene = scene or scene_for(task)
    save_trials(store, results, task, get_user(user, scene), scene)


def evaluate_cached(layout: Layout | str | tuple, task: str | Task | Design = "three",
                    user: str = "planner", trials: int = 3, seed: int = 0,
                    effort_model: str = "3cc-r", store: Store | None = None,
                    progress: Callable[[int, int], None] | None = None, *,
                    executor=None, person: Person | None = None) -> Evaluation:
    """``evaluation.evaluate`` that simulates only the trials the store does not hold.

    progress(done, total) is called after the cache lookup and after each simulated
    trial (each task, on an executor). wall_s is this call's wall time (near zero when
    every trial was cached); store_hits counts the trials read from the store.
    executor: where the missing trials run (``studio.evaluate.executors``; None: this
    process); person: whose body (None: the model as built).
    """
    design = task if isinstance(task, Design) else None
    layout, task, trials = check_request(layout, task, trials, effort_model)
    store = store if store is not None else default_store()
    t0 = time.perf_counter()
    got = run_trials(TrialSpec.of(task, user, person),
                     [(layout.cells, [seed + k for k in range(trials)])], executor, store,
                     progress)
    ev = summarize_trials(layout, task, got.results[0], seed, effort_model,
                          time.perf_counter() - t0, design_ident(design),
                          design.button_names if design else ())
    return replace(ev, store_hits=got.store_hits[0])
