"""A throwaway one-machine Ray cluster on loopback, for the tests and ``bench``.

``with LocalCluster(num_cpus=2) as cluster: RayExecutor(cluster.address)`` runs
``ray start --head --num-cpus N --port P --node-ip-address 127.0.0.1 --temp-dir DIR
--block`` with P a free port outside Ray's worker ports (10002-19999), waits until the
head is up, and stops it by SIGTERM to that process (which stops every process of the
cluster), checking that none is left. Two settings keep it private to this process,
both applied to the head and to this process (before ``ray`` is imported here):

- ``RAY_AUTH_MODE=disabled``: no token is needed or written to ``~/.ray`` (``token=``
  turns token authentication on for the head alone, to test a driver without it).
- ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``: Ray otherwise replaces 127.0.0.1 by the
  machine's network address, for the head and for the driver alike; with it every
  address stays on loopback (and the cluster cannot take other machines).

A real cluster (README, "Run on a cluster") sets neither. The head dies with this
process (PR_SET_PDEATHSIG), so even a ``kill -9`` of it leaves no cluster behind.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from studio.errors import StudioError

PRIVATE_ENV = {"RAY_AUTH_MODE": "disabled", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
               "RAY_USAGE_STATS_ENABLED": "0"}
WORKER_PORTS = range(10002, 20000)     # Ray's default min/max worker ports
STARTUP_TIMEOUT_S = 90.0
STOP_TIMEOUT_S = 30.0


class ClusterError(StudioError):
    """The throwaway cluster did not start or did not stop."""


def free_port() -> int:
    """A free loopback TCP port outside Ray's worker port range."""
    for _ in range(200):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if port not in WORKER_PORTS:
            return port
    raise ClusterError("no free port outside 10002-19999 on 127.0.0.1")


def ray_command() -> str:
    """The ``ray`` script of this interpreter's environment."""
    exe = Path(sys.executable).with_name("ray")
    found = str(exe) if exe.exists() else shutil.which("ray")
    if not found:
        raise ClusterError("the `ray` command is not installed: pip install -e '.[cluster]'")
    return found


def _die_with_parent() -> None:        # runs in the child between fork and exec
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, signal.SIGTERM)       # PR_SET_PDEATHSIG


def _processes() -> dict[int, tuple[int, bytes]]:
    """pid -> (parent pid, command line) of every live process (zombies left out)."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            cmd = (entry / "cmdline").read_bytes()
        except (OSError, IndexError):
            continue
        if stat[0] not in ("Z", "X"):
            out[int(entry.name)] = (int(stat[1]), cmd)
    return out


def _cluster_pids(temp_dir: str, root: int | None = None, known: set[int] = frozenset()) -> set[int]:
    """Live processes of the cluster: those naming ``temp_dir`` on their command line (gcs,
    raylet, agents), the descendants of ``root`` (workers rename themselves ``ray::...``),
    and any of ``known`` still running."""
    procs = _processes()
    me = os.getpid()
    out = {pid for pid, (_, cmd) in procs.items() if pid != me and temp_dir.encode() in cmd}
    out |= {pid for pid in known if pid in procs}
    if root is not None:           # every descendant, also below members found by name
        seen = frontier = {root}
        while frontier:
            frontier = {pid for pid, (ppid, _) in procs.items() if ppid in frontier} - seen
            seen = seen | frontier
        out |= seen - {me}
    return out


class LocalCluster:
    """One head node with ``num_cpus`` CPUs in a temporary directory (see the module)."""

    def __init__(self, num_cpus: int = 2, startup_timeout_s: float = STARTUP_TIMEOUT_S,
                 extra_pythonpath: list[str] | None = None, token: str | None = None):
        self.num_cpus = num_cpus
        self.token = token          # token authentication on the head with this token
        self.startup_timeout_s = startup_timeout_s
        self.extra_pythonpath = list(extra_pythonpath or [])
        self.port: int | None = None
        self.temp_dir: str | None = None
        self.proc: subprocess.Popen | None = None
        self._members: set[int] = set()

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    @property
    def log(self) -> Path:
        return Path(self.temp_dir) / "ray_start.log"

    def start(self) -> "LocalCluster":
        if "ray" in sys.modules:
            from ray._private import ray_constants
            if ray_constants.ENABLE_RAY_CLUSTER:
                raise ClusterError("ray was imported before LocalCluster set "
                                   "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0; start the cluster first")
        os.environ.update(PRIVATE_ENV)
        env = dict(os.environ)
        path = [p for p in [*self.extra_pythonpath, env.get("PYTHONPATH", "")] if p]
        env["PYTHONPATH"] = os.pathsep.join(path)
        if self.token is not None:
            env.update(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=self.token)
        # Short: a Unix socket path (DIR/session_.../sockets/plasma_store) must fit 107 bytes.
        self.temp_dir = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
        self.port = free_port()
        cmd = [ray_command(), "start", "--head", "--num-cpus", str(self.num_cpus),
               "--port", str(self.port), "--node-ip-address", "127.0.0.1",
               "--temp-dir", self.temp_dir, "--include-dashboard=false",
               "--disable-usage-stats", "--block"]
        with open(self.log, "wb") as log:
            self.proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=log,
                                         stderr=subprocess.STDOUT, preexec_fn=_die_with_parent)
        deadline = time.monotonic() + self.startup_timeout_s
        while b"Ray runtime started" not in self.log.read_bytes():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                tail = self.log.read_text(errors="replace").strip().splitlines()[-1:]
                self.stop()
                raise ClusterError(f"`ray start --head` did not come up: {' '.join(tail)}")
            time.sleep(0.2)
        return self

    def stop(self) -> None:
        """SIGTERM to the ``--block`` process; wait until no process of the cluster is left."""
        if self.proc is None:
            return
        proc, self.proc = self.proc, None
        members = _cluster_pids(self.temp_dir, proc.pid)
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while (left := _cluster_pids(self.temp_dir, known=members)) and \
                time.monotonic() < deadline:
            time.sleep(0.2)
        for pid in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        shutil.rmtree(self.temp_dir, ignore_errors=True)
        if left:
            raise ClusterError(f"processes of the Ray cluster outlived its stop: {sorted(left)}")
        self._members = members

    def pids(self) -> set[int]:
        """Every live process of this cluster (empty once stopped)."""
        if self.proc is not None:
            return _cluster_pids(self.temp_dir, self.proc.pid)
        return _cluster_pids(self.temp_dir, known=self._members) if self.temp_dir else set()

    def __enter__(self) -> "LocalCluster":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
