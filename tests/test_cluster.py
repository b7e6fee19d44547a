"""Everything that runs many evaluations, on a real local Ray cluster: the same numbers as here.

One cluster for the module (conftest.py's ``cluster``, a ``LocalCluster``: 2 CPUs on
loopback, started by ``ray start --head --block`` in a temporary directory and stopped
by its process id). Exhaustive search, trials, cost maps of a population, comparisons,
a killed worker, the command line and a studio job run on it; each result is compared
with local processes or this process. Nothing here depends on timing: conditions are
polled with generous deadlines.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import subprocess
import sys
import threading
from dataclasses import replace
from pathlib import Path

import pytest
from apphelpers import wait_for

from studio.design.design import Person, load_design
from studio.evaluate.executors import LocalExecutor

ROOT = Path(__file__).resolve().parents[1]
DEADLINE_S = 120.0          # generous: CI is a loaded 2-core machine
BUDGET = 160                # exhaustive search's first 160 layouts: 10 chunks of 16
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"


def busy_workers(cluster) -> list[int]:
    """The cluster's worker processes running a task (Ray titles them ``ray::_run_task``;
    an idle one is ``ray::IDLE``)."""
    out = []
    for pid in cluster.pids():
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if cmd.startswith(b"ray::_run_task"):
            out.append(pid)
    return out


@pytest.fixture(scope="module")
def local_search():
    """The exhaustive search's first BUDGET layouts on two local worker processes."""
    from studio.optimize import OptimizeConfig, run_optimization

    with LocalExecutor(2) as ex:
        return run_optimization(OptimizeConfig("exhaustive", budget=BUDGET), executor=ex)


def idle(ray_ex) -> bool:
    import ray
    return ray.available_resources().get("CPU", 0) == ray_ex.cpus


# -- the same numbers -------------------------------------------------------------------

def test_exhaustive_search_on_ray_gives_what_local_processes_give(ray_ex, local_search):
    from studio.optimize import OptimizeConfig, run_optimization

    res = run_optimization(OptimizeConfig("exhaustive", budget=BUDGET), executor=ray_ex)
    assert res.evaluations == local_search.evaluations == BUDGET
    assert res.best_layout == local_search.best_layout
    assert res.best_effort == local_search.best_effort            # exactly
    assert res.history == local_search.history                    # and in the same order


def test_trials_population_cost_maps_and_comparisons_are_the_same_on_ray(ray_ex, tmp_path):
    from studio.evaluate.compare import compare_layouts
    from studio.evaluate.evaluation import costmap, costmap_people, evaluate
    from studio.store import Store

    panel = load_design(PANEL)
    there = evaluate("21,1,2,3", panel, trials=2, executor=ray_ex)
    here = evaluate("21,1,2,3", panel, trials=2)
    assert replace(there, wall_s=0.0) == replace(here, wall_s=0.0)
    people = [Person("a"), None, Person("c", share=2.0)]
    here = costmap_people(people, trials=1, design=panel)
    there = costmap_people(people, trials=1, design=panel, executor=ray_ex)
    assert there == here and len(here) == 3 and all(len(m) == 32 for m in here)
    assert here[0] == costmap(trials=1, design=panel)          # one batch = one map each
    stores = [Store(tmp_path / f"{k}.sqlite") for k in ("here", "ray")]
    a = compare_layouts(["8,9,10", "0,1,2"], trials=4, store=stores[0])
    b = compare_layouts(["8,9,10", "0,1,2"], trials=4, store=stores[1], executor=ray_ex)
    assert [e.per_trial for e in a.evaluations] == [e.per_trial for e in b.evaluations]
    assert a.pairs == b.pairs and b.store_hits == 0
    again = compare_layouts(["8,9,10", "0,1,2"], trials=4, store=stores[1], executor=ray_ex)
    assert again.store_hits == 8           # the asking process stored every trial
    for s in stores:
        s.close()


def test_random_bo_and_ui_agent_batches_on_ray_give_the_runs_of_this_process(ray_ex):
    from studio.optimize import OptimizeConfig, run_optimization

    for config in (OptimizeConfig("random", budget=6, batch=3, seed=1),
                   OptimizeConfig("bo", budget=4, batch=2, seed=1),
                   OptimizeConfig("rl", budget=12, seed=1),        # a batch per PPO step
                   OptimizeConfig("random", budget=4, seed=1, fresh_seeds=True, batch=2)):
        here = run_optimization(config)
        there = run_optimization(config, executor=ray_ex)
        assert (there.best_layout, there.best_effort, there.history) == \
            (here.best_layout, here.best_effort, here.history), config.method


def test_a_population_optimizes_checks_and_maps_the_same_on_ray(ray_ex, tmp_path):
    """Three people (a left arm among them): the objective's population batches, check's
    two layouts and the population's cost maps give this process's numbers on Ray."""
    from studio.evaluate.budget import Budgets, check_layout
    from studio.evaluate.population import costmap_population, score_population
    from studio.optimize import OptimizeConfig, run_optimization
    from studio.store import Store

    people = load_design(ROOT / "docs" / "designs" / "three-people.toml")
    config = OptimizeConfig("random", design=people, budget=4, batch=2, seed=1,
                            objective="worst")
    here = run_optimization(config)
    store = Store(tmp_path / "ray.sqlite")
    there = run_optimization(config, executor=ray_ex, store=store)
    assert (there.best_layout, there.best_effort, there.history) == \
        (here.best_layout, here.best_effort, here.history)
    assert here.best_effort == score_population(here.best_layout, people, seed=1,
                                                objective="worst").mean
    budgets = Budgets(max_effort=9.0)
    a = check_layout("8,9,10", budgets, baseline="0,1,2", trials=2, design=people)
    b = check_layout("8,9,10", budgets, baseline="0,1,2", trials=2, design=people,
                     store=store, executor=ray_ex)
    assert [p.evaluation.per_trial for p in a.layout.people] == \
        [p.evaluation.per_trial for p in b.layout.people]
    assert a.results == b.results
    store.close()
    assert costmap_population(people, trials=1, executor=ray_ex) == \
        costmap_population(people, trials=1)


def test_a_killed_ray_worker_is_retried_and_the_search_ends_the_same(
        cluster, ray_ex, local_search, caplog):
    from studio.optimize import OptimizeConfig, run_optimization

    caplog.set_level(logging.INFO, logger="studio.evaluate.executors")
    first = threading.Event()
    killed: list[int] = []

    def kill_a_running_worker():
        first.wait(DEADLINE_S)
        pid = wait_for(lambda: busy_workers(cluster), what="a Ray worker runs a task")[0]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    killer = threading.Thread(target=kill_a_running_worker, daemon=True)
    killer.start()
    res = run_optimization(OptimizeConfig("exhaustive", budget=BUDGET), executor=ray_ex,
                           progress=lambda *a: first.set())
    killer.join(DEADLINE_S)
    assert killed, "no worker was killed"
    assert (res.best_layout, res.best_effort, res.history) == \
        (local_search.best_layout, local_search.best_effort, local_search.history)
    wait_for(lambda: any("worker died" in r.getMessage().lower() for r in caplog.records),
             what="the cluster's notice that a worker running a task died")


# -- the command line and the studio ----------------------------------------------------

def studio(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "studio", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600, env=env)


def first_layouts_search(local_search, n: int) -> tuple[tuple[int, ...], float, tuple]:
    """(best layout, best F, history) of an exhaustive search with budget ``n`` <= BUDGET,
    read off the module's local search: a budget below the count scores the first layouts
    in lexicographic order (``Exhaustive``), so those are the local search's first ``n``;
    the best one is where its best-so-far history first reaches its value after ``n``.
    (The tests used to run a local search of their own for this.)"""
    from itertools import islice

    from studio.design.design import builtin_design
    from studio.design.space import LayoutSpace

    assert n <= BUDGET
    history = local_search.history[:n]
    first = list(islice(LayoutSpace(builtin_design("method-three")).enumerate(), n))
    return first[history.index(history[-1])], history[-1], history


def test_optimize_on_the_cluster_from_the_command_line(cluster, local_search, tmp_path):
    env = dict(os.environ, STUDIO_SESSIONS=str(tmp_path))
    p = studio("optimize", "--method", "exhaustive", "--budget", "32", "--executor", "ray",
               "--ray-address", cluster.address, "--json", env=env)
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)
    assert (tuple(got["best_layout"]), got["best_effort"], tuple(got["history"])) == \
        first_layouts_search(local_search, 32)


def test_an_unreachable_cluster_is_one_line_on_every_command(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, STUDIO_SESSIONS=str(tmp_path))
    flags = ["--executor", "ray", "--ray-address", f"127.0.0.1:{port}"]
    commands = (["evaluate", "--layout", "8,9,10"], ["optimize", "--method", "random"],
                ["compare", "--layout", "8,9,10", "--layout", "0,1,2"], ["costmap"],
                ["check", "--layout", "8,9,10", "--max-effort", "9"],
                ["report", "--layout", "8,9,10", "--out", str(tmp_path / "r.html")])
    running = [subprocess.Popen([sys.executable, "-m", "studio", *cmd, *flags], cwd=ROOT,
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True) for cmd in commands]
    for cmd, proc in zip(commands, running):
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 2 and out == "", (cmd, err)
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert f"no Ray cluster answers at 127.0.0.1:{port}" in err, err


def test_the_jobs_tab_probe_asks_a_subprocess(cluster):
    from studio.evaluate.cluster_probe import probe_cluster

    ok = probe_cluster(cluster.address)
    assert ok.ok and ok.cpus == 2 and ok.nodes == 1
    assert ok.message == f"Ray cluster at {cluster.address}, 2 CPUs on 1 node(s)"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    refused = probe_cluster(f"127.0.0.1:{port}")
    assert not refused.ok and refused.cpus is None and "\n" not in refused.message
    assert refused.message.startswith(f"no Ray cluster answers at 127.0.0.1:{port}")
    bad = probe_cluster("head-node")
    assert not bad.ok and "is not HOST:PORT" in bad.message


def test_a_studio_job_on_the_cluster_shows_progress_completes_and_can_be_cancelled(
        cluster, ray_ex, local_search, tmp_path):
    from studio.app.jobs import JobManager
    from studio.evaluate.executors import ExecutorError
    from studio.store import Store

    store = Store(tmp_path / "studio.sqlite")
    jobs = JobManager(store)
    on_ray = {"executor": "ray", "ray_address": cluster.address}
    try:
        with pytest.raises(ExecutorError, match="is not HOST:PORT"):    # checked, not joined
            jobs.start("optimize", {"method": "exhaustive", "executor": "ray",
                                    "ray_address": "head-node"})
        # A whole exhaustive search: it shows progress, its tasks run on the cluster, and
        # cancel stops them.
        long = jobs.start("optimize", {"method": "exhaustive", **on_ray})
        wait_for(lambda: (store.get_job(long).progress or 0) > 0, what="the job shows progress")
        assert store.get_job(long).status == "running"
        wait_for(lambda: not idle(ray_ex), what="the job's tasks run on the cluster")
        assert jobs.cancel(long)
        wait_for(lambda: store.get_job(long).status == "cancelled", what="the job is cancelled")
        wait_for(lambda: idle(ray_ex), what="the cluster's CPUs are free again")
        assert store.get_job(long).progress < 1
        # A short one (two chunks of 16) completes with the numbers of local processes.
        short = jobs.start("optimize", {"method": "exhaustive", "budget": 32, **on_ray})
        job = wait_for(lambda: (j := store.get_job(short)).status in ("done", "failed") and j,
                       what="the job ends")
        assert job.status == "done", job.error
        assert job.progress == 1.0
        assert (tuple(job.result["best_layout"]), job.result["best_effort"],
                tuple(job.result["history"])) == first_layouts_search(local_search, 32)
    finally:
        jobs.shutdown()
        store.close()
