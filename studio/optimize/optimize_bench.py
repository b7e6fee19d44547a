"""Optimizer speeds for ``python -m studio bench`` (measured, never asserted).

- ``exhaustive_layouts_per_s(n)``: three-button layouts per second through the
  objective's parallel prefix tree (the exhaustive method's path), n layouts.
- ``bo_seconds_per_iteration(iterations)``: Ax's wall time per BO iteration
  (``get_next_trials``) after the 15 Sobol layouts, with real evaluations.
- ``exhaustive_population_ratio(n)``: the exhaustive search's first ``n`` layouts for
  the model as built and for the three people of ``docs/designs/three-people.toml``
  (one prefix tree per body), alternating on the same warm workers, and the ratio of
  their wall times against the number of people.
- ``ui_agent_time_to_gap(gap)``: seconds (and evaluations) for the UI agent to reach
  a layout within ``gap`` of the exhaustive optimum; the optimum comes from an
  exhaustive run in the same process (``table`` may pass a precomputed one).
"""

from __future__ import annotations

import os
import time

from studio.evaluate.prefix_tree import all_three_button_layouts
from studio.optimize.objective import Objective


def exhaustive_layouts_per_s(n: int = 200, seed: int = 0, workers: int | None = None) -> dict:
    """Score ``n`` three-button layouts via the tree, as the exhaustive run does.

    The sample is two contiguous blocks of the lexicographic order (first button 0 and
    first button 17, n/2 each), so prefixes are shared as in the full run and both
    workers are busy; the rest -> first-button segment is amortized over n/2 layouts
    instead of 272, so this slightly underestimates the full run's rate.
    """
    layouts = all_three_button_layouts()
    half = max(1, n // 2)
    sample = [lay for lay in layouts if lay[0] == 0][:half] + \
        [lay for lay in layouts if lay[0] == 17][:n - half]
    obj = Objective("three", seed=seed, workers=workers)
    t0 = time.perf_counter()
    obj.score_many(sample)
    wall = time.perf_counter() - t0
    return {"layouts": len(sample), "wall_s": wall, "layouts_per_s": len(sample) / wall}


#: The method's canvas for three people (docs/designs); the population bench times it.
THREE_PEOPLE = "three-people.toml"


def _three_people():
    from pathlib import Path

    from studio.design.design import load_design
    root = Path(__file__).resolve().parents[2]
    return load_design(str(root / "docs" / "designs" / THREE_PEOPLE))


def _cpu_s() -> float:
    """CPU seconds of this process and its live children so far (Linux ``/proc``; this
    process alone elsewhere): what a search costs, whatever else loads the machine."""
    from pathlib import Path

    total, me, tick = time.process_time(), os.getpid(), os.sysconf("SC_CLK_TCK")
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == me:                   # ppid; utime and stime follow at 11, 12
            total += (int(fields[11]) + int(fields[12])) / tick
    return total


def _search_s(design, layouts, executor) -> tuple[float, float, tuple]:
    """(wall seconds, CPU seconds, (best layout, best effort)) of one fresh objective (no
    store) scoring ``layouts`` on ``executor``, as the exhaustive method does (the tree)."""
    obj = Objective(design, executor=executor)
    t0, c0 = time.perf_counter(), _cpu_s()
    obj.score_many(layouts)
    return time.perf_counter() - t0, _cpu_s() - c0, (obj.best_layout, obj.best_effort)


def _batch_s(design, layouts, executor) -> float:
    """Wall seconds of ``layouts`` for every person as full rollouts, one trial each
    (``population.stream_populations``: a population's path before its tree)."""
    from studio.evaluate.population import stream_populations

    t0 = time.perf_counter()
    for _ in stream_populations(layouts, design, executor=executor):
        pass
    return time.perf_counter() - t0


def exhaustive_population_ratio(n: int = 288, repeats: int = 2, workers: int = 2,
                                batch_layouts: int = 32) -> dict:
    """The exhaustive search's first ``n`` of the method's 4,896 layouts (lexicographic)
    for the model as built (``method-three``) and for the three people of
    ``three-people.toml``, one trial each, on the same ``workers`` local workers.

    A first round of each (``cold_s``: the workers start and build their scenes) is
    followed by ``repeats`` rounds alternating one body, three people; ``ratio`` is the
    median three-people wall time over the median one-body one, ``ratio_per_person``
    that over the number of distinct bodies (the target: at most 1.2); ``cpu_ratio`` and
    ``cpu_ratio_per_person`` the same of the CPU seconds of this process and its workers
    (which other work on a loaded machine does not inflate). ``batch_layouts_per_s``:
    the first ``batch_layouts`` layouts for the three people as full rollouts (one
    round), the path populations took before.
    """
    import statistics

    from studio.design.design import builtin_design
    from studio.design.space import LayoutSpace
    from studio.evaluate.executors import LocalExecutor
    from studio.evaluate.population import distinct_bodies

    one, three = builtin_design("method-three"), _three_people()
    layouts = list(LayoutSpace(one).enumerate())[:n]
    assert layouts == list(LayoutSpace(three).enumerate())[:n]
    bodies = len(distinct_bodies(three))
    walls: dict[str, list[float]] = {"one": [], "three": []}
    cpus: dict[str, list[float]] = {"one": [], "three": []}
    load_before = os.getloadavg()[0]
    with LocalExecutor(workers) as ex:
        cold = {"one": _search_s(one, layouts, ex)[0], "three": _search_s(three, layouts, ex)[0]}
        for _ in range(repeats):
            for key, design in (("one", one), ("three", three)):
                wall, cpu, found = _search_s(design, layouts, ex)
                walls[key].append(wall)
                cpus[key].append(cpu)
        batch_s = _batch_s(three, layouts[:batch_layouts], ex) if batch_layouts else None
    one_s, three_s = statistics.median(walls["one"]), statistics.median(walls["three"])
    cpu_ratio = statistics.median(cpus["three"]) / statistics.median(cpus["one"])
    return {"layouts": len(layouts), "people": len(three.people), "bodies": bodies,
            "workers": workers, "repeats": repeats, "walls": walls, "cpu_s": cpus,
            "cold_s": cold, "one_body_s": one_s, "three_people_s": three_s,
            "one_body_layouts_per_s": len(layouts) / one_s,
            "three_people_layouts_per_s": len(layouts) / three_s,
            "ratio": three_s / one_s, "ratio_per_person": three_s / one_s / bodies,
            "cpu_ratio": cpu_ratio, "cpu_ratio_per_person": cpu_ratio / bodies,
            "batch_layouts": batch_layouts,
            "batch_layouts_per_s": batch_layouts / batch_s if batch_s else None,
            "best_layout": list(found[0]), "best_effort": found[1],
            "load_average": {"before": load_before, "after": os.getloadavg()[0]}}


def bo_seconds_per_iteration(iterations: int = 5, seed: int = 0) -> dict:
    """Mean Ax time per BO iteration over ``iterations`` BO steps after 15 Sobol ones."""
    from studio.optimize import OptimizeConfig, run_optimization
    from studio.optimize.bo import SOBOL_TRIALS
    res = run_optimization(OptimizeConfig("bo", budget=SOBOL_TRIALS + iterations, seed=seed))
    x = res.extra
    return {"iterations": iterations, "seconds_per_iteration": x["ax_seconds_per_bo_iteration"],
            "sobol_seconds_per_iteration": x["ax_seconds_per_sobol_iteration"],
            "wall_s": res.wall_s}


def exhaustive_table(seed: int = 0) -> dict[tuple[int, ...], float]:
    """Mean effort of every three-button layout (one trial, ``seed``)."""
    obj = Objective("three", seed=seed)
    obj.score_many(all_three_button_layouts())
    return {lay: s.effort for lay, s in obj.cache.items()}


def ui_agent_time_to_gap(gap: float = 0.02, seed: int = 0, budget: int | None = None,
                         table: dict | None = None) -> dict:
    """Seconds until the UI agent first scores a layout within ``gap`` of the optimum."""
    from studio.optimize import OptimizeConfig, run_optimization
    t_table = 0.0
    if table is None:
        t0 = time.perf_counter()
        table = exhaustive_table(seed)
        t_table = time.perf_counter() - t0
    optimum = min(table.values())
    reached: dict = {}
    t0 = time.perf_counter()

    class _Reached:
        def is_set(self) -> bool:
            return bool(reached)

    def progress(done, total, best_effort, best_layout):
        if not reached and best_effort <= optimum * (1 + gap):
            reached.update(seconds=time.perf_counter() - t0, evaluations=done,
                           layout=list(best_layout), effort=best_effort)

    res = run_optimization(OptimizeConfig("rl", budget=budget, seed=seed), progress=progress,
                           cancel=_Reached())
    return {"gap": gap, "optimum": optimum, "reached": bool(reached),
            "seconds": reached.get("seconds"), "evaluations": reached.get("evaluations"),
            "layout": reached.get("layout"), "run_wall_s": res.wall_s,
            "exhaustive_table_s": t_table}


def exhaustive_cluster(budget: int = 816, workers: int = 2, repeats: int = 1) -> dict:
    """The exhaustive search's first ``budget`` layouts (lexicographic: 816 = first button
    in cells 0-2) with local worker processes and with Ray, ``workers`` of each.

    Ray runs on a throwaway cluster of ``workers`` CPUs on loopback
    (``studio.evaluate.ray_cluster.LocalCluster``, started before and stopped after, not
    timed). Each wall time covers what a user waits for: building the executor (the
    connection, for Ray), starting the workers and the search itself. Runs alternate
    local, Ray, local, ... (``repeats`` of each, medians compared). ``ratio`` is Ray's
    wall time over the local one; ``same`` says whether both found the same best layout
    and F. Without Ray installed: ``{"skipped": why}``.
    """
    import statistics

    from studio.evaluate.executors import INSTALL_HINT, LocalExecutor, RayExecutor, ray_installed

    if not ray_installed():
        return {"skipped": f"ray is not installed: {INSTALL_HINT}"}
    from studio.evaluate.ray_cluster import LocalCluster
    from studio.optimize import OptimizeConfig, run_optimization

    config = OptimizeConfig("exhaustive", budget=budget)
    walls: dict[str, list[float]] = {"local": [], "ray": []}
    best: dict[str, tuple] = {}
    with LocalCluster(num_cpus=workers) as cluster:
        for _ in range(repeats):
            for kind in ("local", "ray"):
                t0 = time.perf_counter()
                with (LocalExecutor(workers) if kind == "local"
                      else RayExecutor(cluster.address)) as ex:
                    res = run_optimization(config, executor=ex)
                walls[kind].append(time.perf_counter() - t0)
                found = (tuple(res.best_layout), res.best_effort, res.evaluations)
                if best.setdefault(kind, found) != found:
                    raise AssertionError(f"{kind} found {found}, then {best[kind]}")
    local, ray = statistics.median(walls["local"]), statistics.median(walls["ray"])
    return {"layouts": budget, "workers": workers, "repeats": repeats,
            "local_wall_s": local, "ray_wall_s": ray, "ratio": ray / local,
            "walls": walls, "same": best["local"] == best["ray"],
            "best_layout": list(best["local"][0]), "best_effort": best["local"][1],
            "ray_best_layout": list(best["ray"][0]), "ray_best_effort": best["ray"][1]}
