"""Executor speeds for ``python -m studio bench`` (measured, never asserted).

- ``executor_overhead(kind, n)``: seconds per task of ``n`` no-op tasks on 2 workers
  (local processes, or a throwaway 2-CPU Ray cluster on loopback), after a warm-up map.
- ``executor_throughput(kind, workers, n)``: real tasks per second, one planner trial
  of 8,9,10 on the default scene per task (trial seeds 0..n-1), after every worker has
  built its scene and planner.

Each returns a dict with the inputs, the wall time and the figure; ``repeats`` runs give
median, min and max so the reader sees the noise. No figure includes the start of the
workers or of the cluster (``start_s``: the cluster's start and the connection, for Ray).
"""

from __future__ import annotations

import statistics
import time
from contextlib import ExitStack

from studio.evaluate.executors import LocalExecutor, RayExecutor

TASK_LAYOUT = "8,9,10"


def noop(item):
    """The cheapest task: returns its item."""
    return item


def planner_trial(seed: int) -> tuple[float, ...]:
    """One planner trial of 8,9,10 with trial seed ``seed``: its F (per_trial)."""
    from studio.evaluate.evaluation import evaluate
    return evaluate(TASK_LAYOUT, trials=1, seed=seed).per_trial


def warm_planner(_) -> int:
    """Build this worker's scene and planner (cached per process); returns its pid."""
    import os

    from studio.evaluate.evaluation import get_user
    from studio.sim.scene import get_scene
    get_user("planner", get_scene())
    return os.getpid()


def _warm(ex, workers: int, rounds: int = 10) -> int:
    """Map ``warm_planner`` until ``workers`` distinct processes ran it; returns how many did."""
    pids: set[int] = set()
    for _ in range(rounds):
        pids |= {pid for _, pid in ex.map(warm_planner, range(2 * workers))}
        if len(pids) >= workers:
            break
    return len(pids)


def _spread(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "repeats": len(values)}


def _executor(stack: ExitStack, kind: str, workers: int) -> tuple[object, float]:
    """An executor of ``kind`` with ``workers`` slots, and the seconds its start took."""
    t0 = time.perf_counter()
    if kind == "local":
        ex = stack.enter_context(LocalExecutor(workers))
    elif kind == "ray":
        from studio.evaluate.ray_cluster import LocalCluster
        cluster = stack.enter_context(LocalCluster(num_cpus=workers))
        ex = stack.enter_context(RayExecutor(cluster.address))
    else:
        raise ValueError(f"executor kind {kind!r} is not local or ray")
    return ex, time.perf_counter() - t0


def _timed(ex, fn, items) -> float:
    t0 = time.perf_counter()
    for _ in ex.map(fn, items):
        pass
    return time.perf_counter() - t0


def executor_overhead(kind: str = "local", n: int = 2000, workers: int = 2,
                      repeats: int = 3) -> dict:
    """Wall seconds per no-op task, ``n`` tasks over ``workers`` slots."""
    with ExitStack() as stack:
        ex, start_s = _executor(stack, kind, workers)
        _timed(ex, noop, range(4 * workers))      # start the workers
        walls = [_timed(ex, noop, range(n)) for _ in range(repeats)]
    per_task = _spread([w / n * 1e3 for w in walls])
    return {"kind": kind, "tasks": n, "workers": workers, "start_s": start_s,
            "per_task_ms": per_task["median"], "per_task_ms_spread": per_task}


def executor_throughput(kind: str = "local", workers: int = 2, n: int = 40,
                        repeats: int = 3) -> dict:
    """Planner trials per second, ``n`` one-trial tasks over ``workers`` slots."""
    with ExitStack() as stack:
        ex, start_s = _executor(stack, kind, workers)
        warmed = _warm(ex, workers)                       # every worker builds its scene
        walls = [_timed(ex, planner_trial, range(n)) for _ in range(repeats)]
    rate = _spread([n / w for w in walls])
    return {"kind": kind, "tasks": n, "workers": workers, "warm_workers": warmed,
            "start_s": start_s,
            "tasks_per_s": rate["median"], "tasks_per_s_spread": rate}
