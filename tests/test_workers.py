"""Worker processes die with their parent, and a signal stops a command and its workers.

Processes are found through /proc (children by parent pid), so these tests need Linux.
Every wait polls with a generous deadline; nothing here depends on timing between
processes (a worker that has not even started when its parent dies must exit too).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading

import pytest
from apphelpers import alive, children, cpu_s, wait_for, workers_of

GONE_WITHIN_S = 15.0          # generous: the watchdog polls every 0.5 s


def _env(tmp_path) -> dict:
    return dict(os.environ, STUDIO_SESSIONS=str(tmp_path / "sessions"), PYTHONUNBUFFERED="1")


class Stderr:
    """Reads a process's stderr in a thread, so the test can wait for a text in it."""

    def __init__(self, proc: subprocess.Popen):
        self.text = ""
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc) -> None:
        for chunk in iter(lambda: proc.stderr.read1(4096), b""):
            self.text += chunk.decode(errors="replace")

    def finish(self) -> str:
        self._thread.join(timeout=60)
        return self.text


def _assert_all_gone(pids: list[int], what: str) -> None:
    try:
        wait_for(lambda: not any(alive(p) for p in pids), GONE_WITHIN_S, what)
    finally:
        for p in pids:                 # never leave a computing orphan behind a failed test
            if alive(p):
                os.kill(p, signal.SIGKILL)


def _kill_parent_and_check(proc: subprocess.Popen, expected_workers: int,
                           busy_cpu_s: float = 0.0) -> None:
    """kill -9 the parent once it has ``expected_workers`` workers, each of which has used
    ``busy_cpu_s`` CPU seconds (past its imports, computing); then all must exit."""
    pids = wait_for(lambda: (w := workers_of(proc.pid)) and len(w) >= expected_workers
                    and all(cpu_s(p) >= busy_cpu_s for p in w) and w,
                    180, f"{expected_workers} busy worker processes")
    all_children = children(proc.pid)                # the resource tracker too
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    assert set(pids) <= set(all_children)
    _assert_all_gone(all_children, f"workers {pids} to exit after their parent's kill -9")


# -- kill -9 of the parent ---------------------------------------------------------------

POOL_SLEEPS = """
import time
from studio.lifetime import spawn_pool
pool = spawn_pool(2)
results = [pool.apply_async(time.sleep, (600,)) for _ in range(2)]
results[0].get()
"""

def test_pool_workers_exit_after_kill_9_of_their_parent(tmp_path):
    """Workers of ``spawn_pool`` sleeping in a task; the prefix tree's workers (the local
    executor's) are killed under a running search in the next test."""
    proc = subprocess.Popen([sys.executable, "-c", POOL_SLEEPS], env=_env(tmp_path),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _kill_parent_and_check(proc, 2)
    finally:
        if proc.poll() is None:
            proc.kill()


def _optimize_exhaustive(tmp_path, **kw) -> tuple[subprocess.Popen, Stderr]:
    proc = subprocess.Popen([sys.executable, "-m", "studio", "optimize", "--method", "exhaustive"],
                            env=_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            **kw)
    return proc, Stderr(proc)


def _wait_until_evaluating(proc, err: Stderr) -> list[int]:
    """Workers exist and results arrive (the progress bar counts evaluations)."""
    wait_for(lambda: re.search(r"\b[1-9]\d*/4896\b", err.text) or proc.poll() is not None,
             300, "the exhaustive search to report evaluations")
    assert proc.poll() is None, err.text[-2000:]
    return workers_of(proc.pid)


def test_exhaustive_workers_exit_after_kill_9_of_the_cli(tmp_path):
    """The issue's case: `kill -9` of `python -m studio optimize --method exhaustive`."""
    proc, err = _optimize_exhaustive(tmp_path)
    try:
        _wait_until_evaluating(proc, err)
        _kill_parent_and_check(proc, 2)
    finally:
        if proc.poll() is None:
            proc.kill()


# -- SIGINT (Ctrl+C, to the process group) and SIGTERM (to the command only) -------------

def _one_line(stderr: str) -> str:
    """The one line a stopped command writes (after any erased progress bar)."""
    lines = [ln for ln in stderr.split("\n") if ln.strip()]
    assert len(lines) == 1, stderr[-2000:]
    return lines[0].rsplit("\r", 1)[-1].strip()


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_command_and_its_workers_with_one_line(sig, status, tmp_path):
    proc, err = _optimize_exhaustive(tmp_path, start_new_session=True)
    try:
        workers = _wait_until_evaluating(proc, err)
        assert workers
        if sig == signal.SIGINT:
            os.killpg(proc.pid, signal.SIGINT)         # what Ctrl+C in a terminal does
        else:
            os.kill(proc.pid, signal.SIGTERM)          # what `kill` or a supervisor does
        assert proc.wait(timeout=120) == status
        stderr = err.finish()
        assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr[-3000:]
        assert _one_line(stderr) == f"studio optimize: stopped by {signal.Signals(sig).name}"
        assert proc.stdout.read() == b""
        _assert_all_gone(workers, "the workers to stop with the command")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_ctrl_c_while_pool_workers_start_leaves_them_silent(tmp_path):
    """SIGINT to the whole group while the workers are still importing: no traceback."""
    script = ("import time\nfrom studio.lifetime import spawn_pool, stop_on_signals\n"
              "stop_on_signals()\npool = None\n"
              "try:\n    pool = spawn_pool(2)\n    pool.apply_async(time.sleep, (600,)).get()\n"
              "except KeyboardInterrupt:\n    if pool is not None:\n        pool.terminate()\n"
              "        pool.join()\n"
              "    print('stopped', flush=True)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], env=_env(tmp_path),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        wait_for(lambda: len(workers_of(proc.pid)) >= 2, 120, "two workers to start")
        os.killpg(proc.pid, signal.SIGINT)
        out, stderr = proc.communicate(timeout=120)
        assert b"Traceback" not in stderr and b"KeyboardInterrupt" not in stderr, stderr.decode()
        assert out == b"stopped\n"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_ctrl_c_while_an_executors_workers_start_leaves_them_running(tmp_path):
    """SIGINT to the whole group, again and again, while ``LocalExecutor`` starts its workers
    (a submit starts them): the workers never see it, so none dies mid-import and the map
    finishes with every result (the parent here catches SIGINT and goes on)."""
    script = ("import math, os, signal, threading\n"
              "from studio.evaluate.executors import LocalExecutor\n"
              "signal.signal(signal.SIGINT, lambda *a: None)\n"
              "done = threading.Event()\n"
              "def barrage():\n"
              "    while not done.wait(0.005):\n"
              "        os.killpg(0, signal.SIGINT)\n"
              "threading.Thread(target=barrage, daemon=True).start()\n"
              "with LocalExecutor(2) as ex:\n"
              "    out = sorted(r for _, r in ex.map(math.sqrt, [0.0, 1.0, 4.0, 9.0, 16.0, 25.0]))\n"
              "done.set()\n"
              "print(out, flush=True)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], env=_env(tmp_path),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        out, stderr = proc.communicate(timeout=180)
        assert b"Traceback" not in stderr and b"KeyboardInterrupt" not in stderr, stderr.decode()
        assert out == b"[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]\n", (out, stderr.decode())
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_raised_inside_a_weakref_callback_still_stops_the_command(tmp_path, sig):
    """Python drops an exception raised in a weakref callback ("Exception ignored in"):
    importlib's module locks have one, so a SIGTERM that landed there during an import
    was lost and ``serve`` waited forever (seen in CI). The stop must reach the code
    that runs next. The callback here sends the signal to its own process, so its handler
    raises inside the callback, every time."""
    script = ("import os, signal, time, weakref\n"
              "from studio.lifetime import stop_on_signals\n"
              "stop_on_signals()\n"
              "class Held: pass\n"
              f"def callback(ref):\n    os.kill(os.getpid(), {int(sig)})\n"
              "held = Held()\nref = weakref.ref(held, callback)\n"
              "try:\n    del held\n    time.sleep(60)\n    print('ran on', flush=True)\n"
              "except KeyboardInterrupt as exc:\n    print('stopped by', type(exc).__name__)\n")
    proc = subprocess.run([sys.executable, "-c", script], env=_env(tmp_path),
                          capture_output=True, text=True, timeout=120)
    expected = "Terminated" if sig == signal.SIGTERM else "KeyboardInterrupt"
    assert proc.stdout == f"stopped by {expected}\n", (proc.stdout, proc.stderr)
    assert proc.stderr == ""


def test_other_exceptions_dropped_by_a_callback_are_still_reported(tmp_path):
    """The hook that re-sends a dropped stop passes anything else on to Python's own:
    a bug in a callback is still printed, and the program goes on."""
    script = ("import weakref\nfrom studio.lifetime import stop_on_signals\n"
              "stop_on_signals()\nclass Held: pass\n"
              "def callback(ref):\n    raise ValueError('a bug in a callback')\n"
              "held = Held()\nref = weakref.ref(held, callback)\ndel held\n"
              "print('ran on', flush=True)\n")
    proc = subprocess.run([sys.executable, "-c", script], env=_env(tmp_path),
                          capture_output=True, text=True, timeout=120)
    assert proc.stdout == "ran on\n", (proc.stdout, proc.stderr)
    assert "Exception ignored" in proc.stderr and "ValueError: a bug in a callback" in proc.stderr
