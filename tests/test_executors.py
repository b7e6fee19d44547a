"""Executors on real processes and a real local Ray cluster (``ray start --head --block``).

The cluster is started once for the module (conftest.py's ``cluster``:
studio.evaluate.ray_cluster.LocalCluster, 2 CPUs, loopback only, token auth off) and
stopped by SIGTERM to its ``--block`` process; its teardown fails if any process of it is
left. Tasks that must be caught
mid-run wait for a ``go`` file and leave a marker ``<index>.<pid>`` when they start, so
the tests count and kill real running tasks without relying on timing.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from apphelpers import alive, wait_for

from studio.errors import StudioError
from studio.evaluate.evaluate_bench import noop, planner_trial
from studio.evaluate.executors import (
    ClusterUnreachable,
    Executor,
    ExecutorError,
    LocalExecutor,
    RayExecutor,
    make_executor,
)

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
DEADLINE_S = 90.0          # generous: CI is a loaded 2-core machine
GATE_S = 120.0             # a gated task gives up waiting after this (never in a passing run)


# -- task functions (module level: workers import this module) --------------------------

def gated(args):
    """Leave ``<i>.<pid>`` in ``d``, wait for ``d/go``, return ``i``."""
    i, d = args
    Path(d, f"{i}.{os.getpid()}").write_text("")
    deadline = time.monotonic() + GATE_S
    while not Path(d, "go").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    return i


def gated_trial(args):
    """``gated``, then one planner trial with trial seed ``i``."""
    return planner_trial(gated(args))


def pid_of(_):
    return os.getpid()


def _map_in_a_daemon(out):
    out.put(sorted(LocalExecutor(2).map(pid_of, range(3))) + [os.getpid()])


def fails_on_two(i):
    if i == 2:
        raise StudioError("item 2 is bad")
    return i


# -- helpers ----------------------------------------------------------------------------


def markers(d: Path) -> list[tuple[int, int]]:
    """(task index, pid) of every task start recorded in ``d``."""
    out = []
    for p in Path(d).iterdir():
        i, _, pid = p.name.partition(".")
        if i.isdigit() and pid.isdigit():
            out.append((int(i), int(pid)))
    return sorted(out)


_EXPECTED: dict[int, tuple[float, ...]] = {}


def expected(n: int) -> dict[int, tuple[float, ...]]:
    """Planner trials of 8,9,10 with seeds 0..n-1, computed in this process."""
    for s in range(n):
        if s not in _EXPECTED:
            _EXPECTED[s] = planner_trial(s)
    return {s: _EXPECTED[s] for s in range(n)}


# -- fixtures ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def local_ex():
    with LocalExecutor(workers=2) as ex:
        yield ex


@pytest.fixture(params=["local", "ray"])
def executor(request):
    return request.getfixturevalue(f"{request.param}_ex")


# -- tests ------------------------------------------------------------------------------

@pytest.mark.parametrize("kind, address, workers, says", [
    ("dask", None, None, "'dask' is not one of local, ray"),
    ("local", "127.0.0.1:6379", None, "--ray-address 127.0.0.1:6379 needs --executor ray"),
    ("ray", None, None, "--executor ray needs --ray-address HOST:PORT"),
    ("ray", "127.0.0.1:6379", 2, "--workers 2 is for --executor local"),
    ("ray", "localhost", None, "'localhost' is not HOST:PORT"),
    ("ray", "127.0.0.1:99999", None, "'127.0.0.1:99999' is not HOST:PORT"),
    ("ray", "ray://127.0.0.1:10001", None, "names a protocol"),
    ("local", None, 0, "workers 0 is not a positive integer"),
])
def test_bad_executor_requests_give_one_line(kind, address, workers, says):
    with pytest.raises(ExecutorError) as err:
        make_executor(kind, address, workers)
    assert says in str(err.value) and "\n" not in str(err.value)


def test_executor_flags_parse_and_refuse_with_one_line(capsys):
    from studio.cli.args import Parser
    from studio.cli.executor_args import add_executor_arguments, executor_from_args

    parser = Parser(prog="studio optimize")
    add_executor_arguments(parser)
    with executor_from_args(parser.parse_args([]), workers=1) as ex:
        assert ex.kind == "local"
    with pytest.raises(ExecutorError, match="--executor ray needs --ray-address"):
        executor_from_args(parser.parse_args(["--executor", "ray"]))
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(["--executor", "spark"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "invalid choice: 'spark'" in err and err.count("\n") == 1


def test_importing_studio_never_imports_ray():
    code = ("import sys, studio.cli.main, studio.cli.executor_args, studio.evaluate.executors, "
            "studio.evaluate.evaluate_bench, studio.evaluate.ray_cluster; "
            "print('ray' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_a_task_must_be_a_module_level_function():
    with pytest.raises(ExecutorError, match="expected a module-level function") as err:
        LocalExecutor(1).map(lambda x: x, [1])
    assert "\n" not in str(err.value)


def test_an_address_where_nothing_listens_is_refused_with_one_line():
    with socket.socket() as s:        # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ClusterUnreachable) as err:
        RayExecutor(f"127.0.0.1:{port}")
    msg = str(err.value)
    assert f"no Ray cluster answers at 127.0.0.1:{port}" in msg and "\n" not in msg


def test_missing_ray_names_the_extra(monkeypatch):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        monkeypatch.setitem(sys.modules, "ray", None)    # `import ray` now fails
        with pytest.raises(ExecutorError) as err:
            RayExecutor(f"127.0.0.1:{s.getsockname()[1]}")
    assert "pip install -e '.[cluster]'" in str(err.value) and "\n" not in str(err.value)


def test_a_port_that_is_not_a_ray_cluster_is_refused_without_hanging(cluster):
    # Something accepts connections, but no Ray node of that address runs here: ray.init
    # would retry for a minute and then abort this process; the executor refuses at once.
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        with pytest.raises(ClusterUnreachable) as err:
            RayExecutor(f"127.0.0.1:{s.getsockname()[1]}")
    assert "no node of a Ray cluster" in str(err.value) and "\n" not in str(err.value)


def test_the_cluster_reports_its_cpus(ray_ex, cluster):
    assert isinstance(ray_ex, Executor) and isinstance(LocalExecutor(1), Executor)
    assert ray_ex.cpus == 2
    assert ray_ex.describe() == f"Ray cluster at {cluster.address}, 2 CPUs on 1 node(s)"


def test_same_numbers_from_this_process_local_workers_and_ray(local_ex, ray_ex):
    want = expected(4)
    for ex in (local_ex, ray_ex):
        calls = []
        got = dict(ex.map(planner_trial, range(4), progress=lambda d, t: calls.append((d, t))))
        assert got == want, ex.kind
        assert calls == [(k, 4) for k in range(5)], ex.kind      # streamed: one per result


def test_a_task_error_is_raised_as_it_was_raised(executor):
    with pytest.raises(StudioError, match="item 2 is bad"):
        list(executor.map(fails_on_two, range(4)))
    assert sorted(executor.map(noop, range(3))) == [(0, 0), (1, 1), (2, 2)]   # still usable


def test_cancel_stops_running_and_pending_tasks(executor, tmp_path):
    cancel = threading.Event()
    n = 40

    def cancel_once_one_runs():
        wait_for(lambda: markers(tmp_path), what="a task started")
        cancel.set()

    watcher = threading.Thread(target=cancel_once_one_runs, daemon=True)
    watcher.start()
    got = list(executor.map(gated, [(i, str(tmp_path)) for i in range(n)], cancel=cancel))
    watcher.join()
    assert got == []                          # every task was still waiting for `go`
    for _, pid in markers(tmp_path):          # running tasks were stopped, not left waiting
        wait_for(lambda: not alive(pid), what=f"the process {pid} of a cancelled task ended")
    # The executor works on, and whatever it was going to start has been started by now.
    assert sorted(executor.map(noop, range(8))) == [(i, i) for i in range(8)]
    started = markers(tmp_path)
    assert 1 <= len(started) <= 10, started   # of 40: only those running when cancelled


def test_a_killed_ray_worker_is_retried_and_the_results_are_the_same(ray_ex, tmp_path,
                                                                     caplog, capfd):
    caplog.set_level(logging.INFO, logger="studio.evaluate.executors")
    killed = {}

    def kill_one_running_task():
        i, pid = wait_for(lambda: markers(tmp_path), what="a task started")[0]
        killed.update(i=i, pid=pid)
        os.kill(pid, signal.SIGKILL)
        wait_for(lambda: not alive(pid), what="the killed worker is gone")
        (tmp_path / "go").touch()

    killer = threading.Thread(target=kill_one_running_task, daemon=True)
    killer.start()
    got = dict(ray_ex.map(gated_trial, [(i, str(tmp_path)) for i in range(4)]))
    killer.join()
    assert got == expected(4)
    runs = [pid for i, pid in markers(tmp_path) if i == killed["i"]]
    assert killed["pid"] in runs and len(runs) == 2     # the killed run and its retry
    # The cluster's notice of the death reaches the log, never stdout (``--json``).
    wait_for(lambda: any("worker died" in r.getMessage() for r in caplog.records),
             what="the cluster's notice of the killed worker reached the log")
    assert "(raylet)" not in capfd.readouterr().out


def test_local_workers_die_with_a_killed_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(
        "import sys\n"
        "from studio.evaluate.executors import LocalExecutor\n"
        "from test_executors import gated\n"
        "if __name__ == '__main__':\n"
        "    ex = LocalExecutor(2)\n"
        "    for _ in ex.map(gated, [(i, sys.argv[1]) for i in range(2)]):\n"
        "        pass\n")
    marks = tmp_path / "marks"
    marks.mkdir()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(TESTS)]))
    parent = subprocess.Popen([sys.executable, str(script), str(marks)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        workers = wait_for(lambda: len(markers(marks)) == 2 and markers(marks),
                           what="both workers are running a task")
    finally:
        parent.kill()                              # SIGKILL: no chance to clean up
        parent.wait()
    for _, pid in workers:
        wait_for(lambda: not alive(pid), what=f"worker {pid} ended after its parent's kill -9")


def test_in_a_daemonic_process_tasks_run_in_that_process():
    # A studio job is a daemonic process, which may not have children of its own.
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    job = ctx.Process(target=_map_in_a_daemon, args=(out,), daemon=True)
    job.start()
    job.join(timeout=DEADLINE_S)
    assert job.exitcode == 0, "the job process failed"
    *got, job_pid = out.get(timeout=DEADLINE_S)
    assert got == [(i, job_pid) for i in range(3)]


def test_a_cluster_that_wants_a_token_refuses_a_driver_without_it_with_one_line():
    # Ray 2.60's token authentication: this driver has none (RAY_AUTH_MODE=disabled).
    from studio.evaluate.ray_cluster import LocalCluster

    with LocalCluster(num_cpus=1, startup_timeout_s=DEADLINE_S, token="0123456789abcdef" * 2) as c:
        code = ("from studio.evaluate.executors import RayExecutor\n"
                "try:\n"
                f"    RayExecutor({c.address!r})\n"
                "except Exception as exc:\n"
                "    raise SystemExit(f'{type(exc).__name__}: {exc}')\n")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             cwd=ROOT, timeout=DEADLINE_S)
    assert out.returncode == 1 and out.stdout == ""
    assert out.stderr.startswith("ClusterUnreachable: cannot join the Ray cluster at")
    assert "RAY_AUTH_TOKEN" in out.stderr and out.stderr.count("\n") == 1, out.stderr
