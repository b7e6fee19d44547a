"""The asking side of a batch: read the store, submit what is missing, write, hand back in order.

Workers run ``studio.evaluate.tasks`` on plain data; this module is what the process
that asked does around them, so the numbers are the same whichever executor ran them:

1. ``stream_trials(spec, requests, executor, store)``: each request is a layout and its
   trial seeds. Trials the store holds are read first (one query); only the missing
   ones become tasks (``tasks.LayoutTrials``; a layout's seeds are split when there are
   fewer layouts than about twice the executor's CPUs). What comes back is written to
   the store here, in this process, and each request is handed back complete, in the
   order asked, with its TrialResults in seed order.
2. ``stream_tree(spec, layouts, seeds, executor)``: the exhaustive search's layouts cut
   into chunks that share a prefix (``tree_chunks``: sorted by their path through the
   prefix tree, never more than ``chunk_layouts(task)`` layouts), one task each
   (``tasks.TreeChunk``), handed back layout by layout in chunk order.

Either runs its tasks in this process (``tasks.inline``, the caller's cancel seen between
trials) when there is no executor, when the executor is local and runs in a daemonic
process (a studio job) or has one worker, or when the local workers are not started
yet and the work is smaller than starting them costs (``LOCAL_MIN_PRESSES``).
"""

from __future__ import annotations

import math
import multiprocessing as mp
from collections import Counter
from typing import Callable, Iterable, Iterator, NamedTuple, Sequence

from studio.design.geometry import Layout
from studio.design.task import Task
from studio.evaluate.fingerprint import trial_fingerprint
from studio.evaluate.prefix_tree import path_of
from studio.evaluate.tasks import (
    LayoutTrials,
    TaskCancelled,
    TreeChunk,
    TrialSpec,
    context,
    inline,
    layout_trials,
    tree_chunk,
)
from studio.evaluate.trial import TrialResult
from studio.sim.scene import Scene
from studio.sim.simulate import Controller
from studio.store import Store, TrialKey

#: Presses (button presses of all trials) below which starting local workers costs more
#: than it saves: the start-up of two workers (their scene and planner) over the cost of
#: one press, both measured by ``scripts/figures.py run cluster`` (docs/cluster.md shows
#: the break-even; it came out below this value, which was set from an earlier, slower
#: measurement and has not been tuned since).
LOCAL_MIN_PRESSES = 150
#: Presses per trial seed in one exhaustive-search chunk: 16 layouts of three buttons.
CHUNK_PRESSES = 16 * 3
#: TrialResults kept before they are written to the store in one transaction.
WRITE_EVERY = 256

Progress = Callable[[int, int], None]


class Request(NamedTuple):
    """One layout (cells in button order) and the trial seeds it needs."""

    layout: tuple[int, ...]
    seeds: tuple[int, ...]


class Done(NamedTuple):
    """A request handed back: its index, TrialResults in seed order, trials read from the store."""

    index: int
    results: list[TrialResult]
    store_hits: int


class Trials(NamedTuple):
    """``run_trials``: results[i] for request i (None where a cancel left it incomplete)."""

    results: list[list[TrialResult] | None]
    store_hits: list[int]
    cancelled: bool


# -- the store's keys -------------------------------------------------------------------

def trial_keys(layout: Layout, task: Task, controller: Controller, scene: Scene,
               seeds: Iterable[int], fingerprint: str | None = None) -> list[TrialKey]:
    """The store keys of trials ``seeds`` of ``layout`` (``fingerprint``: computed if None)."""
    fp = trial_fingerprint(scene, controller, task) if fingerprint is None else fingerprint
    return [TrialKey(fp, controller.name, task.name, tuple(int(c) for c in layout.cells), int(s))
            for s in seeds]


def stored_result(value: dict | None) -> TrialResult | None:
    """A stored row's TrialResult; None for no row or a row in another format (simulated
    again)."""
    if value is None:
        return None
    try:
        return TrialResult.from_json(value)
    except (KeyError, TypeError, ValueError):
        return None


def save_trials(store: Store, results: Iterable[TrialResult], task: Task, controller: Controller,
                scene: Scene, fingerprint: str | None = None) -> None:
    """Store TrialResults (any layouts, any seeds) in one transaction."""
    fp = trial_fingerprint(scene, controller, task) if fingerprint is None else fingerprint
    items = {}
    for r in results:
        (key,) = trial_keys(Layout(r.layout, task.canvas), task, controller, scene, [r.seed], fp)
        items[key] = r.to_json()
    if items:
        store.put_trials(items)


# -- where the tasks run ----------------------------------------------------------------

def runs_here(executor, presses: int) -> bool:
    """Whether a batch of ``presses`` presses runs in this process (see the module)."""
    if executor is None:
        return True
    if executor.kind != "local":
        return False
    if mp.current_process().daemon or executor.cpus <= 1:
        return True
    return not getattr(executor, "warm", False) and presses < LOCAL_MIN_PRESSES


def _here(fn, items, cancel) -> Iterator[tuple[int, object]]:
    with inline(cancel):
        for i, item in enumerate(items):
            if cancel is not None and cancel.is_set():
                return
            try:
                result = fn(item)
            except TaskCancelled:
                return
            yield i, result


def map_tasks(executor, fn, items: list, here: bool, cancel) -> Iterator[tuple[int, object]]:
    """``(index, fn(item))`` as tasks finish: in this process (``here``) or on ``executor``."""
    if here:
        yield from _here(fn, items, cancel)
        return
    it = executor.map(fn, items, cancel=cancel)
    try:
        yield from it
    finally:
        it.close()          # stops the executor's remaining tasks when the caller stops


def _report(progress: Progress | None, done: int, total: int) -> None:
    if progress is not None:
        progress(done, total)


def _split(seeds: list[int], pieces: int) -> list[tuple[int, ...]]:
    size = max(1, math.ceil(len(seeds) / pieces))
    return [tuple(seeds[k:k + size]) for k in range(0, len(seeds), size)]


# -- trials of layouts ------------------------------------------------------------------

def stream_trials(spec: TrialSpec | None, requests: Sequence[tuple], executor=None,
                  store: Store | None = None, progress: Progress | None = None,
                  cancel=None) -> Iterator[Done]:
    """Every request's trials, handed back complete and in order (see the module).

    A request is ``(layout, seeds)`` for ``spec``, or ``(layout, seeds, spec)`` with its
    own (e.g. one person of a population). progress(done, total) counts trials: once
    after the store lookup, then after each task. A cancel ends the stream early (no
    error); what came back is in the store.
    """
    reqs = [Request(tuple(int(c) for c in r[0]), tuple(int(s) for s in r[1]))
            for r in requests]
    specs = [r[2] if len(r) > 2 and r[2] is not None else spec for r in requests]
    if any(s is None for s in specs):
        raise ValueError("a request without a TrialSpec, and no spec for the batch")
    total = sum(len(r.seeds) for r in reqs)
    have: list[dict[int, TrialResult]] = [{} for _ in reqs]
    hits = [0] * len(reqs)
    stores: dict[str, tuple] = {}          # spec key -> (task, scene, controller, fingerprint)
    if store is not None:
        for sp in specs:
            if sp.key not in stores:
                task, scene, controller = context(sp)
                stores[sp.key] = (task, scene, controller,
                                  trial_fingerprint(scene, controller, task))
        keys = []
        for r, sp in zip(reqs, specs):
            task, scene, controller, fp = stores[sp.key]
            keys.append(trial_keys(Layout(r.layout, task.canvas), task, controller, scene,
                                   r.seeds, fp))
        found = store.get_trials([k for ks in keys for k in ks]) if keys else {}
        for j, ks in enumerate(keys):
            for k in ks:
                value = stored_result(found.get(k))
                if value is not None:
                    have[j][k.seed] = value
                    hits[j] += 1
    done = sum(hits)
    _report(progress, done, total)

    missing = [[s for s in dict.fromkeys(r.seeds) if s not in have[j]] for j, r in enumerate(reqs)]
    presses = sum(len(m) * _presses(sp) for m, sp in zip(missing, specs))
    here = runs_here(executor, presses)
    open_requests = sum(1 for m in missing if m)
    if here:                    # one trial per task: progress and cancel between trials
        pieces = max((len(m) for m in missing), default=1)
    else:
        pieces = max(1, math.ceil(2 * executor.cpus / max(1, open_requests)))
    items, owner = [], []
    for j, m in enumerate(missing):
        for piece in _split(m, pieces) if m else []:
            items.append(LayoutTrials(specs[j], reqs[j].layout, piece))
            owner.append(j)
    left = Counter(owner)

    nxt = 0
    unsaved: dict[str, list[TrialResult]] = {}

    def flush() -> None:
        for key, results in unsaved.items():
            if store is not None and results:
                task, scene, controller, fp = stores[key]
                save_trials(store, results, task, controller, scene, fp)
        unsaved.clear()

    def ready() -> Iterator[Done]:
        nonlocal nxt
        while nxt < len(reqs) and not left[nxt]:
            r = reqs[nxt]
            yield Done(nxt, [have[nxt][s] for s in r.seeds], hits[nxt])
            nxt += 1

    try:
        yield from ready()
        for i, results in map_tasks(executor, layout_trials, items, here, cancel):
            j = owner[i]
            for r in results:
                have[j][r.seed] = r
            unsaved.setdefault(specs[j].key, []).extend(results)
            left[j] -= 1
            done += len(results)
            _report(progress, done, total)
            if here or sum(map(len, unsaved.values())) >= WRITE_EVERY:   # here: at once
                flush()
            if cancel is not None and cancel.is_set():
                return
            yield from ready()
    finally:
        flush()


def _presses(spec: TrialSpec) -> int:
    """Presses per trial of ``spec``'s task."""
    return sum(len(q) * c for q, c in zip(spec.task["sequences"], spec.task["counts"]))


def run_trials(spec: TrialSpec | None, requests, executor=None, store: Store | None = None,
               progress: Progress | None = None, cancel=None) -> Trials:
    """``stream_trials`` collected: every request's TrialResults (None where cancelled)."""
    requests = list(requests)
    results: list[list[TrialResult] | None] = [None] * len(requests)
    hits = [0] * len(requests)
    for d in stream_trials(spec, requests, executor, store, progress, cancel):
        results[d.index], hits[d.index] = d.results, d.store_hits
    return Trials(results, hits, any(r is None for r in results))


# -- the exhaustive search: chunks of the prefix tree -----------------------------------

def chunk_layouts(task: Task) -> int:
    """Layouts per exhaustive-search chunk: about ``CHUNK_PRESSES`` presses per seed."""
    return max(1, CHUNK_PRESSES // max(1, task.presses_per_trial))


def tree_chunks(layouts: Iterable[Sequence[int]], task: Task, seeds: Sequence[int],
                max_layouts: int | None = None) -> list[list[tuple[int, ...]]]:
    """Distinct layouts cut into chunks that share a simulated prefix, in a fixed order.

    Layouts are sorted by their paths through the prefix tree (the cells of each step
    of each seed's plan), grouped by the shortest path prefix that leaves no group
    larger than ``max_layouts`` (default ``chunk_layouts(task)``), and consecutive
    groups are packed into chunks of at most ``max_layouts``. Three buttons: the 16
    layouts that share their first two cells.
    """
    limit = max_layouts or chunk_layouts(task)
    plans = [task.plan(int(s)) for s in seeds]
    paths = {}
    for lay in layouts:
        lay = tuple(int(c) for c in lay)
        if lay not in paths:
            paths[lay] = tuple(path_of(lay, p) for p in plans)
    order = sorted(paths, key=paths.__getitem__)
    depth_max = max((len(p) for p in plans), default=0)

    def key(lay, d):
        return tuple(p[:d] for p in paths[lay])

    depth = depth_max
    for d in range(1, depth_max + 1):
        if max(Counter(key(lay, d) for lay in order).values(), default=0) <= limit:
            depth = d
            break
    groups: list[list[tuple[int, ...]]] = []
    for lay in order:
        if groups and key(groups[-1][0], depth) == key(lay, depth):
            groups[-1].append(lay)
        else:
            groups.append([lay])
    chunks: list[list[tuple[int, ...]]] = []
    current: list[tuple[int, ...]] = []
    for g in groups:
        if len(current) + len(g) > limit and current:
            chunks.append(current)
            current = []
        while len(g) > limit:            # layouts whose whole paths coincide
            chunks.append(g[:limit])
            g = g[limit:]
        current.extend(g)
    if current:
        chunks.append(current)
    return chunks


def stream_tree(spec: TrialSpec, layouts: Iterable[Sequence[int]], seeds: Sequence[int],
                executor=None, cancel=None, max_layouts: int | None = None
                ) -> Iterator[tuple[tuple[int, ...], list[TrialResult]]]:
    """(layout, [TrialResult per seed]) for every distinct layout, in ``tree_chunks`` order.

    One task per chunk; chunks are handed back in their order whatever order they
    finish in. A cancel ends the stream early (no error). Nothing is stored here.
    """
    task = spec.build_task()
    seeds = tuple(int(s) for s in seeds)
    chunks = tree_chunks(layouts, task, seeds, max_layouts)
    items = [TreeChunk(spec, tuple(c), seeds) for c in chunks]
    presses = sum(len(c) for c in chunks) * len(seeds) * task.presses_per_trial
    waiting: dict[int, list] = {}
    nxt = 0
    for i, results in map_tasks(executor, tree_chunk, items, runs_here(executor, presses), cancel):
        waiting[i] = results
        while nxt in waiting:
            for lay, rs in zip(chunks[nxt], waiting.pop(nxt)):
                if cancel is not None and cancel.is_set():
                    return
                yield lay, rs
            nxt += 1
