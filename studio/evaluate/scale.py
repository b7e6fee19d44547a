"""Scale on paper: what a batch costs here, per task, projected to clusters of 8 to 512 CPUs.

``measure(design)`` measures on this machine, on throwaway loopback Ray clusters of one
and of two CPUs (``ray_cluster.LocalCluster``) side by side, in alternating rounds
(medians kept), every worker warmed first (its scene and planner built):

- ``overhead_ms``: wall milliseconds per no-op task, Ray and local processes, 2 workers;
- ``exhaustive``: a sample of the design's exhaustive-search chunks (``batches.tree_chunks``,
  spread evenly over the search, one trial each), one ``tasks.tree_chunk`` task per chunk:
  seconds per layout on one CPU, layouts per second on one and on two;
- ``costmap``: every cell of one person's cost map (``tasks.layout_trials`` of ``(cell,)``,
  ``costmap_trials`` trials per task): seconds per trial on one CPU, trials per second
  on one and on two.

``project(measured)`` turns them into wall times for the design's exhaustive search, for
the same grid and buttons without constraints (``perm(cells, buttons)`` layouts), and
for a three-person population's cost maps, on ``CPUS``:

    T(P) = ceil(N / P) * (t / e + o)

N tasks of t seconds each on one CPU (a chunk's layouts times seconds per layout; a
cell's trials times seconds per trial), e the parallel efficiency measured on two
CPUs (throughput on two over twice that on one), o the per-task overhead on Ray.
Every CPU is assumed as fast as this machine's, e to hold on P CPUs and the people's
bodies to cost what the model as built costs; start-up (the connection, each worker's
scene) is left out, ``warmup_s`` says what it was here.
"""

from __future__ import annotations

import math
import os
import statistics
import time

from studio.design.design import load_design
from studio.design.space import LayoutSpace
from studio.design.task import get_task
from studio.evaluate.batches import tree_chunks
from studio.evaluate.evaluation import costmap_task
from studio.evaluate.tasks import (
    LayoutTrials,
    TreeChunk,
    TrialSpec,
    context,
    layout_trials,
    tree_chunk,
)

CPUS = (8, 64, 512)
PEOPLE = 3


def warm(spec: TrialSpec) -> int:
    """Build this worker's task, scene and user for ``spec``; returns its pid."""
    context(spec)
    return os.getpid()


def _warm(ex, specs: list[TrialSpec], workers: int, rounds: int = 20) -> float:
    """Map ``warm`` until ``workers`` distinct processes built every spec; seconds taken."""
    t0 = time.perf_counter()
    for spec in specs:
        pids: set[int] = set()
        for _ in range(rounds):
            pids |= {pid for _, pid in ex.map(warm, [spec] * (2 * workers))}
            if len(pids) >= workers:
                break
    return time.perf_counter() - t0


def _wall(ex, fn, items) -> float:
    t0 = time.perf_counter()
    for _ in ex.map(fn, items):
        pass
    return time.perf_counter() - t0


def sample_chunks(design, n: int) -> tuple[list[list[tuple[int, ...]]], int, int]:
    """``n`` chunks spread evenly over the design's exhaustive search (trial seed 0), the
    number of chunks in all and the number of layouts."""
    space = LayoutSpace(design)
    task = get_task(design)
    chunks = tree_chunks(space.enumerate(), task, [0])
    step = max(1, len(chunks) // n)
    return chunks[::step][:n], len(chunks), sum(len(c) for c in chunks)


def measure(design_path: str = "docs/designs/settings-panel.toml", chunks: int = 6,
            costmap_trials: int = 3, overhead_tasks: int = 2000, rounds: int = 3) -> dict:
    """The measured inputs of ``project`` (see the module), with the machine's load.

    Both clusters (one CPU, two CPUs) run side by side; ``rounds`` rounds alternate
    between them (one, two, one, two, ...), each on freshly connected and warmed
    workers, and the medians are kept, so load that comes and goes on this shared
    machine weighs on both alike.
    """
    from studio.evaluate.evaluate_bench import executor_overhead
    from studio.evaluate.executors import RayExecutor
    from studio.evaluate.ray_cluster import LocalCluster

    design = load_design(design_path)
    task = get_task(design)
    sample, n_chunks, n_layouts = sample_chunks(design, chunks)
    tree_spec = TrialSpec.of(task)
    cm_task = costmap_task(design)
    cm_spec = TrialSpec.of(cm_task)
    tree_items = [TreeChunk(tree_spec, tuple(c), (0,)) for c in sample]
    cm_items = [LayoutTrials(cm_spec, (cell,), tuple(range(costmap_trials)))
                for cell in range(cm_task.canvas.n_cells)]
    out: dict = {"design": design.name, "design_hash": design.hash, "cells": design.n_cells,
                 "buttons": design.n_buttons, "presses_per_trial": task.presses_per_trial,
                 "layouts": n_layouts, "chunks": n_chunks,
                 "sample_chunks": len(sample), "sample_layouts": sum(len(c) for c in sample),
                 "costmap_cells": len(cm_items), "costmap_trials": costmap_trials,
                 "rounds": rounds, "load_before": list(os.getloadavg())}
    runs: dict[int, list[dict]] = {1: [], 2: []}
    noop: list[float] = []
    with LocalCluster(num_cpus=1) as one, LocalCluster(num_cpus=2) as two:
        for _ in range(rounds):
            for cpus, cluster in ((1, one), (2, two)):
                with RayExecutor(cluster.address) as ex:
                    warmup = _warm(ex, [tree_spec, cm_spec], cpus)
                    runs[cpus].append({"warmup_s": warmup,
                                       "tree_wall_s": _wall(ex, tree_chunk, tree_items),
                                       "costmap_wall_s": _wall(ex, layout_trials, cm_items)})
                    if cpus == 2:
                        noop.append(_wall(ex, _noop, range(overhead_tasks)) / overhead_tasks)
    local = executor_overhead("local", n=overhead_tasks, workers=2)
    med = {c: {k: statistics.median(r[k] for r in runs[c]) for k in runs[c][0]} for c in runs}
    layouts, trials = out["sample_layouts"], len(cm_items) * costmap_trials
    out["runs"] = {str(c): runs[c] for c in runs}
    out["overhead_ms"] = {"ray": statistics.median(noop) * 1e3, "local": local["per_task_ms"]}
    out["warmup_s"] = med[2]["warmup_s"]
    out["exhaustive"] = {
        "s_per_layout": med[1]["tree_wall_s"] / layouts,
        "layouts_per_s": {str(c): layouts / med[c]["tree_wall_s"] for c in (1, 2)},
        "layouts_per_chunk": layouts / len(sample)}
    out["costmap"] = {
        "s_per_trial": med[1]["costmap_wall_s"] / trials,
        "trials_per_s": {str(c): trials / med[c]["costmap_wall_s"] for c in (1, 2)}}
    for k in ("exhaustive", "costmap"):
        rate = out[k]["layouts_per_s" if k == "exhaustive" else "trials_per_s"]
        out[k]["efficiency"] = rate["2"] / (2 * rate["1"])
    out["load_after"] = list(os.getloadavg())
    return out


def _noop(item):
    return item


def wall_s(n_tasks: int, task_s: float, cpus: int, efficiency: float, overhead_s: float) -> float:
    """T(P) = ceil(N / P) * (t / e + o): N tasks of t seconds (one CPU) on P CPUs."""
    return math.ceil(n_tasks / cpus) * (task_s / efficiency + overhead_s)


def costmap_tasks(cells: int, people: int, trials: int, cpus: int) -> tuple[int, int]:
    """(tasks, trials per task) of a population's cost maps on ``cpus`` CPUs, split as
    ``batches.stream_trials`` splits them: a request's seeds are cut into
    ceil(2 P / requests) pieces when there are fewer requests than 2 P."""
    requests = cells * people
    pieces = min(trials, max(1, math.ceil(2 * cpus / requests)))
    per_task = math.ceil(trials / pieces)
    return requests * math.ceil(trials / per_task), per_task


def project(m: dict, cpus: tuple[int, ...] = CPUS) -> list[dict]:
    """Projected wall seconds of each job on each CPU count (see the module's formula):
    ``wall_s`` with the measured e, ``wall_s_e1`` with e = 1 (CPUs that do not slow each
    other down)."""
    o = m["overhead_ms"]["ray"] / 1e3
    ex, cm = m["exhaustive"], m["costmap"]
    chunk = ex["layouts_per_chunk"]
    unconstrained = math.perm(m["cells"], m["buttons"])
    rows = []
    t = chunk * ex["s_per_layout"]
    for name, n in ((f"exhaustive search, {m['layouts']:,} layouts (the design's constraints)",
                     m["chunks"]),
                    (f"exhaustive search, {unconstrained:,} layouts (no constraints)",
                     math.ceil(unconstrained / chunk))):
        rows.append({"job": name, "tasks": n, "task_s": t,
                     "wall_s": {str(p): wall_s(n, t, p, ex["efficiency"], o) for p in cpus},
                     "wall_s_e1": {str(p): wall_s(n, t, p, 1.0, o) for p in cpus}})
    row: dict = {"job": f"cost maps of a {PEOPLE}-person population, {m['costmap_cells']} "
                        f"cells x {m['costmap_trials']} trials each",
                 "tasks": {}, "task_s": None, "wall_s": {}, "wall_s_e1": {}}
    for p in cpus:
        n, per_task = costmap_tasks(m["costmap_cells"], PEOPLE, m["costmap_trials"], p)
        row["tasks"][str(p)] = n
        row["wall_s"][str(p)] = wall_s(n, per_task * cm["s_per_trial"], p, cm["efficiency"], o)
        row["wall_s_e1"][str(p)] = wall_s(n, per_task * cm["s_per_trial"], p, 1.0, o)
    rows.append(row)
    return rows
