"""A population's many layouts through the prefix tree: one tree per distinct body, the same seeds.

The prefix tree (``studio.evaluate.prefix_tree``) simulates one body; a design's people
are several. Each distinct body (``population.distinct_bodies``) gets its own tree over
the same layouts and the same trial seeds: the task's plan depends on the seed only, so
every body's tree has the same chunks (``batches.tree_chunks``), and each body's trials
are exactly those of its full rollouts (``run_rollout``), as for one body. The numbers are
those of ``population.stream_populations``, the batch path.

``stream_population_tree`` is the asking side, as ``batches.stream_trials`` is for
single layouts: it reads every body's stored trials first (one query per body), sends
each body's chunks of the layouts it still lacks as tasks (``tasks.TreeChunk``, chunk by
chunk, the bodies of a chunk side by side, so a layout is complete soon after its chunk
is back), writes what comes back to the store here, in this process, and hands back
each layout's ``Population`` in the tree's order (the sorted paths of ``tree_chunks``;
the order of ``enumerate`` for one sequence pressed once), whichever executor ran it.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Iterator, NamedTuple, Sequence

from studio.design.design import Design
from studio.design.geometry import Layout
from studio.design.task import Task, get_task
from studio.evaluate.batches import (
    WRITE_EVERY,
    map_tasks,
    runs_here,
    save_trials,
    stored_result,
    tree_chunks,
    trial_keys,
)
from studio.evaluate.evaluation import design_ident, summarize_trials
from studio.evaluate.fingerprint import trial_fingerprint
from studio.evaluate.population import Population, body_of, distinct_bodies
from studio.evaluate.tasks import TreeChunk, TrialSpec, context, tree_chunk
from studio.evaluate.trial import TrialResult
from studio.store import Store

Layouts = list[tuple[int, ...]]
Have = dict[tuple[int, ...], list[TrialResult]]


class PopulationDone(NamedTuple):
    """One layout's population. store_hits: its trials read from the store, over the
    distinct bodies; simulated: whether any of its trials was simulated."""

    layout: tuple[int, ...]
    population: Population
    store_hits: int
    simulated: bool


def _stored(store: Store | None, spec: TrialSpec, layouts: Layouts, seeds: list[int]) -> Have:
    """The layouts of ``layouts`` whose every trial of ``seeds`` the store holds for the
    body of ``spec``, with those trials in seed order."""
    if store is None or not layouts:
        return {}
    task, scene, controller = context(spec)
    fp = trial_fingerprint(scene, controller, task)
    keys = {lay: trial_keys(Layout(lay, task.canvas), task, controller, scene, seeds, fp)
            for lay in layouts}
    found = store.get_trials([k for ks in keys.values() for k in ks])
    out: Have = {}
    for lay, ks in keys.items():
        results = [stored_result(found.get(k)) for k in ks]
        if all(r is not None for r in results):
            out[lay] = results
    return out


def _items(specs: list[TrialSpec], have: list[Have], order: Layouts, task: Task,
           seeds: tuple[int, ...], max_layouts: int | None) -> list[tuple[int, TreeChunk]]:
    """(body, chunk) of every layout a body lacks: each body's ``tree_chunks``, chunk-major
    over the bodies (by the tree rank of a chunk's first layout, then the body)."""
    rank = {lay: i for i, lay in enumerate(order)}
    items = []
    for b, spec in enumerate(specs):
        missing = [lay for lay in order if lay not in have[b]]
        for chunk in tree_chunks(missing, task, seeds, max_layouts) if missing else []:
            items.append((rank[chunk[0]], b, TreeChunk(spec, tuple(chunk), seeds)))
    items.sort(key=lambda x: x[:2])
    return [(b, item) for _, b, item in items]


def _population(design: Design, task: Task, bodies: list[int], lay: tuple[int, ...],
                results: list[list[TrialResult]], hits: list[int], seed: int,
                effort_model: str, wall_s: float) -> Population:
    """The population of one layout from each distinct body's TrialResults (seed order)."""
    ident, names, layout = design_ident(design), design.button_names, Layout.of(lay, task.canvas)
    by_body = {body_of(design.people[i]): replace(
        summarize_trials(layout, task, rs, seed, effort_model, wall_s, ident, names),
        store_hits=h) for i, rs, h in zip(bodies, results, hits)}
    return Population.of(design, [by_body[body_of(p)] for p in design.people])


def stream_population_tree(layouts: Sequence[Sequence[int]], design: Design,
                           user: str = "planner", trials: int = 1, seed: int = 0,
                           effort_model: str = "3cc-r", store: Store | None = None, *,
                           executor=None, cancel=None, max_layouts: int | None = None
                           ) -> Iterator[PopulationDone]:
    """Every distinct layout's Population (trial seeds seed, seed + 1, ...) through one
    prefix tree per distinct body, in the tree's order (see the module).

    ``layouts``: cells, already checked against the design. executor: where the chunks
    run (None: this process; see ``batches.runs_here``). A cancel ends the stream early
    (no error; what came back is in the store). max_layouts: layouts per chunk (default
    ``batches.chunk_layouts``).
    """
    task = get_task(design)
    seeds = tuple(seed + k for k in range(trials))
    bodies = distinct_bodies(design)
    specs = [TrialSpec.of(task, user, design.people[i]) for i in bodies]
    order = [lay for chunk in tree_chunks(layouts, task, seeds, max_layouts) for lay in chunk]
    have = [_stored(store, spec, order, list(seeds)) for spec in specs]
    hits = [{lay: trials for lay in h} for h in have]
    items = _items(specs, have, order, task, seeds, max_layouts)
    presses = sum(len(item.layouts) for _, item in items) * trials * task.presses_per_trial
    unsaved: list[list[TrialResult]] = [[] for _ in specs]

    def flush() -> None:
        for spec, results in zip(specs, unsaved):
            if store is not None and results:
                t, scene, controller = context(spec)
                save_trials(store, results, t, controller, scene)
            results.clear()

    nxt, t0 = 0, time.perf_counter()

    def ready() -> Iterator[PopulationDone]:
        nonlocal nxt, t0
        while nxt < len(order) and all(order[nxt] in h for h in have):
            lay = order[nxt]
            got = [h[lay] for h in have]
            got_hits = [h.get(lay, 0) for h in hits]
            pop = _population(design, task, bodies, lay, got, got_hits, seed, effort_model,
                              time.perf_counter() - t0)
            yield PopulationDone(lay, pop, sum(got_hits), sum(got_hits) < trials * len(have))
            nxt, t0 = nxt + 1, time.perf_counter()

    here = runs_here(executor, presses)
    try:
        yield from ready()
        chunks = [item for _, item in items]
        for i, results in map_tasks(executor, tree_chunk, chunks, here, cancel):
            b, item = items[i]
            for lay, rs in zip(item.layouts, results):
                have[b][lay] = rs
                unsaved[b].extend(rs)
            if here or sum(map(len, unsaved)) >= WRITE_EVERY:
                flush()
            if cancel is not None and cancel.is_set():
                return
            yield from ready()
    finally:
        flush()
