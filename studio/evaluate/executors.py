"""Executors: run a batch of independent evaluation tasks on this machine or on a Ray cluster.

A task is ``fn(item)``. ``fn`` is a module-level function (pickled by reference: the
worker imports its module), ``item`` is plain data: the design as its dict or text, a
layout, a person's name, seeds; never MuJoCo objects. The worker builds what it needs
from the item and may cache it per process. Tasks are deterministic functions of their
item, so the numbers do not depend on the executor, and results come back to the
process that asked, which alone writes them to the store.

``executor.map(fn, items, progress=None, cancel=None)`` yields ``(index, result)`` as
tasks finish, in any order (``index`` is the item's position, so callers can reorder),
calls ``progress(done, total)`` once before the first task and after each result, and
ends early, without an error, once ``cancel.is_set()`` (anything with ``is_set()``):
pending tasks are dropped and running ones stopped (see each executor). Leaving the
loop early (``break``) stops the rest the same way. A task's exception is raised in the
caller after the remaining tasks are stopped. Executors are context managers.

- ``LocalExecutor(workers)``: spawned processes on this machine (the default).
- ``RayExecutor(address)``: an existing Ray cluster (``pip install -e '.[cluster]'``);
  importing studio never imports ray.
- ``make_executor(kind, address, workers)``: what ``--executor local|ray
  --ray-address HOST:PORT`` ask for (``studio.cli.executor_args`` adds both flags to a
  command's parser and builds the executor from its answer);
  ``job_executor(config)`` does the same for a studio job's ``executor`` and
  ``ray_address`` keys, in the job's process. ``studio.evaluate.cluster_probe`` asks
  a short-lived process what a cluster offers (the Jobs tab), so the studio server
  itself never joins a cluster.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import pickle
import signal
import socket
import sys
import tempfile
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Iterable, Iterator, Protocol, runtime_checkable

from studio.errors import StudioError
from studio.lifetime import set_torch_threads, starting_workers, worker_init

KINDS = ("local", "ray")
POLL_S = 0.2                 # how often a waiting map looks at ``cancel``, seconds
CONNECT_TIMEOUT_S = 3.0      # TCP probe of a Ray address, seconds
HEAD_CHECK_S = 1.0           # how often a running map probes the cluster's head, seconds
MAX_RETRIES = 3              # Ray retries of a task whose worker process died
GCS_WAIT_S = 3               # attempts (about one a second) of ray.init to reach the GCS
INSTALL_HINT = "pip install -e '.[cluster]'"

Progress = Callable[[int, int], None]
log = logging.getLogger(__name__)


class ExecutorError(StudioError):
    """An executor cannot be built or a batch cannot finish; one line says why."""


class ClusterUnreachable(ExecutorError):
    """No Ray cluster that this process can join answers at the given address."""


class ClusterLost(ExecutorError):
    """The Ray cluster's head stopped answering during a batch (exit status 1: the work
    failed, the command was right; what was finished is kept)."""

    exit_status = 1


@runtime_checkable
class Executor(Protocol):
    """Runs independent tasks ``fn(item)`` and streams ``(index, result)`` back."""

    kind: str

    @property
    def cpus(self) -> int:
        """How many tasks run at once (workers here, the cluster's CPUs on Ray)."""

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any],
            progress: Progress | None = None, cancel=None) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(items[index]))`` as tasks finish; see the module docstring."""

    def describe(self) -> str:
        """One line for people: what runs the tasks and how many at once."""

    def close(self) -> None:
        """Release the workers (or the cluster connection); idempotent."""

    def __enter__(self) -> "Executor": ...

    def __exit__(self, *exc) -> None: ...


# -- shared checks ---------------------------------------------------------------------

def check_task(fn: Callable) -> Callable:
    """``fn`` must be picklable by reference (a module-level function), on every executor."""
    try:
        pickle.dumps(fn)
    except Exception:
        name = getattr(fn, "__qualname__", repr(fn))
        raise ExecutorError(f"task function {name} cannot run in another process; "
                            "expected a module-level function") from None
    return fn


def check_workers(workers: int | None) -> int | None:
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ExecutorError(f"workers {workers!r} is not a positive integer; expected 1 or more")
    return workers


def _cancelled(cancel) -> bool:
    return cancel is not None and cancel.is_set()


def _report(progress: Progress | None, done: int, total: int) -> None:
    if progress is not None:
        progress(done, total)


# -- local processes -------------------------------------------------------------------

class LocalExecutor:
    """Worker processes on this machine: a 'spawn' ``ProcessPoolExecutor``.

    Workers start at the first ``map`` and are reused by later ones (their per-process
    caches stay warm); each runs ``studio.lifetime.worker_init``: it dies with this
    process, ignores SIGINT, uses one torch thread. At most ``2 * workers`` tasks are
    queued at once. Cancel (or leaving the loop, or a task's error) drops the queued
    tasks and terminates the workers at once, so a long task never delays a cancel; the
    next ``map`` starts fresh workers. In a daemonic process (which may not have
    children) tasks run one after another in this process and cancel is seen between
    tasks.
    """

    kind = "local"

    def __init__(self, workers: int | None = None):
        self.workers = check_workers(workers) or os.cpu_count() or 1
        self._pool: ProcessPoolExecutor | None = None

    @property
    def cpus(self) -> int:
        return self.workers

    @property
    def warm(self) -> bool:
        """Whether the workers are started (a map now costs no start-up)."""
        return self._pool is not None

    def describe(self) -> str:
        if mp.current_process().daemon:
            return "this process (a daemonic process may not start workers)"
        return f"local processes, {self.workers} worker{'s' if self.workers != 1 else ''}"

    def map(self, fn, items, progress=None, cancel=None):
        check_task(fn)
        items = list(items)
        if mp.current_process().daemon:
            return self._inline(fn, items, progress, cancel)
        return self._map(fn, items, progress, cancel)

    def _inline(self, fn, items, progress, cancel):
        _report(progress, 0, len(items))
        for i, item in enumerate(items):
            if _cancelled(cancel):
                return
            result = fn(item)
            _report(progress, i + 1, len(items))
            yield i, result

    def _map(self, fn, items, progress, cancel):
        total, done, nxt = len(items), 0, 0
        _report(progress, 0, total)
        pending: dict = {}
        finished = False
        try:
            while pending or nxt < total:
                if _cancelled(cancel):
                    return
                pool = self._ensure_pool()
                with starting_workers():        # a submit may start a worker process
                    while nxt < total and len(pending) < 2 * self.workers:
                        pending[pool.submit(fn, items[nxt])] = nxt
                        nxt += 1
                ready, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in sorted(ready, key=pending.__getitem__):
                    i = pending.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        raise ExecutorError(
                            f"a local worker process died while running task {i} of {total} "
                            "(killed, or out of memory); the batch was stopped") from None
                    if _cancelled(cancel):
                        return
                    done += 1
                    _report(progress, done, total)
                    yield i, result
            finished = True
        finally:
            if not finished:
                self._terminate()

    def _ensure_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=mp.get_context("spawn"),
                initializer=worker_init, initargs=(os.getpid(),))
        return self._pool

    def _terminate(self) -> None:
        """Drop queued tasks and end the workers now, whatever they are running."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=10)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "LocalExecutor":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None:
            self._terminate()
        self.close()


# -- Ray -------------------------------------------------------------------------------

def check_address(text: str | None) -> tuple[str, int]:
    """``HOST:PORT`` of a Ray cluster's head (its GCS), as ``ray start --head`` printed it."""
    hint = "expected HOST:PORT, the address `ray start --head --port PORT` printed"
    if not isinstance(text, str) or not text.strip():
        raise ExecutorError(f"Ray address {text!r} is empty; {hint}")
    text = text.strip()
    if "://" in text:
        raise ExecutorError(f"Ray address {text!r} names a protocol (Ray Client is not used); "
                            f"{hint}, and run on a machine of the cluster")
    host, sep, port = text.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ExecutorError(f"Ray address {text!r} is not HOST:PORT; {hint}")
    return host, int(port)


def ray_installed() -> bool:
    """Whether ``ray`` can be imported here (without importing it)."""
    import importlib.util
    try:
        return importlib.util.find_spec("ray") is not None
    except ValueError:          # sys.modules["ray"] is None: importing it is refused
        return False


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ExecutorError(f"--executor ray needs Ray, which is not installed: {INSTALL_HINT}") \
            from None
    return ray


def _same_endpoint(a: str, b: str) -> bool:
    """Whether two ``host:port`` strings name the same port of the same machine."""
    try:
        (ha, pa), (hb, pb) = check_address(a), check_address(b)
        if pa != pb:
            return False
        ips = lambda h: {ai[4][0] for ai in socket.getaddrinfo(h, pa, proto=socket.IPPROTO_TCP)}
        return bool(ips(ha) & ips(hb))
    except (OSError, ExecutorError):
        return False


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def _connect(address: str, timeout_s: float):
    """Join the Ray cluster at ``address`` from this process; returns (ray, owned).

    Everything that would make ``ray.init`` hang, print pages of retries or end this
    process (Ray's core worker aborts when its GCS stays unreachable) is checked first:
    something must accept TCP connections at the address within ``timeout_s``, and a
    node of that cluster must run on this machine (a driver joins through its local
    raylet: run the studio on the head, or on a machine started with ``ray start
    --address HOST:PORT``).
    """
    host, port = check_address(address)
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ClusterUnreachable(
            f"no Ray cluster answers at {address} ({reason}); start one with "
            f"`ray start --head --port {port}` or give --ray-address its HOST:PORT") from None
    ray = _import_ray()
    from ray._private import services

    _quiet_cluster_messages()

    if ray.is_initialized() and \
            _same_endpoint(ray.get_runtime_context().gcs_address, f"{host}:{port}"):
        return ray, False
    try:
        canonical = services.canonicalize_bootstrap_address(f"{host}:{port}")
        getattr(services.find_gcs_addresses, "cache_clear", lambda: None)()   # nodes come and go
        local = services.find_gcs_addresses()
    except Exception as exc:
        raise ClusterUnreachable(f"cannot use the Ray address {address}: {_first_line(exc)}") \
            from None
    if not any(_same_endpoint(canonical, a) for a in local):
        raise ClusterUnreachable(
            f"no node of a Ray cluster at {address} runs on this machine (found "
            f"{', '.join(sorted(local)) or 'none'}); run here on the head, or join first "
            f"with `ray start --address {host}:{port}`")
    if ray.is_initialized():         # one cluster per process: leave the other one
        ray.shutdown()
    logging.getLogger("ray").setLevel(logging.ERROR)
    main = threading.current_thread() is threading.main_thread()
    sigterm = signal.getsignal(signal.SIGTERM) if main else None
    # A GCS that refuses this driver (token authentication) is retried once a second,
    # 20 times by default, each with a warning from Ray's C++ core on stderr.
    wait_key = "RAY_gcs_server_port_wait_time_s"
    wait_before = os.environ.get(wait_key)
    os.environ.setdefault(wait_key, str(GCS_WAIT_S))
    try:
        with _stderr_to_log():
            ray.init(address=f"{host}:{port}", logging_level=logging.ERROR, log_to_driver=False,
                     namespace="fatigue-studio")
    except ConnectionError as exc:
        raise ClusterUnreachable(
            f"cannot join the Ray cluster at {address}: {_first_line(exc)} (if it uses token "
            "authentication, give this process its token: RAY_AUTH_MODE=token and "
            "RAY_AUTH_TOKEN)") from None
    except Exception as exc:
        raise ClusterUnreachable(f"cannot join the Ray cluster at {address}: {_first_line(exc)}") \
            from None
    finally:
        if wait_before is None:
            os.environ.pop(wait_key, None)
        if main and sigterm is not None:    # ray.init replaces the SIGTERM handler
            signal.signal(signal.SIGTERM, sigterm)
    return ray, True


@contextlib.contextmanager
def _stderr_to_log():
    """Send what is written to file descriptor 2 meanwhile (Ray's C++ warnings) to the log."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            for line in sink.read().decode(errors="replace").splitlines():
                if line.strip():
                    log.info("Ray: %s", line)


def _quiet_cluster_messages() -> None:
    """Send the cluster's notices (a worker died, a task is retried) to the log, not stdout.

    A Ray driver prints them on stdout from a background thread whatever
    ``log_to_driver`` says, which would break ``--json``; they go to this module's
    logger at INFO instead (the cluster's own log files keep them too).
    """
    from ray._private import worker as ray_worker

    original = ray_worker.print_to_stdstream
    if getattr(original, "studio_quiet", False):
        return

    def quiet(data, ignore_prefix):
        if data.get("pid") == "raylet":
            for line in data.get("lines", []):
                log.info("Ray cluster: %s", line)
            return
        original(data, ignore_prefix)

    quiet.studio_quiet = True
    ray_worker.print_to_stdstream = quiet


def _run_task(fn: Callable, item: Any) -> Any:
    """What a Ray worker runs: the task, with one torch thread (Ray ends its own workers)."""
    set_torch_threads(1)
    return fn(item)


class RayExecutor:
    """Tasks as ``ray.remote`` functions on an existing Ray cluster.

    Connects at construction (``ClusterUnreachable``, one line, within about
    ``timeout_s`` when nothing answers). Each task takes one CPU; at most four per
    cluster CPU are in flight, streamed back with ``ray.wait``. A task whose worker
    process dies (a killed worker, a lost node) is retried up to ``max_retries``
    times; an exception raised by the task itself is not retried and is raised here
    as it was raised there. Cancel calls ``ray.cancel(force=True)`` on every
    unfinished task: queued ones never start and running ones' workers are killed.
    Ray's own logs are kept off this process's terminal (``log_to_driver=False``,
    ``logging_level=ERROR``, the cluster's notices to this module's logger); they stay
    in the cluster's temp dir.
    """

    kind = "ray"

    def __init__(self, address: str, max_retries: int = MAX_RETRIES,
                 timeout_s: float = CONNECT_TIMEOUT_S):
        check_address(address)
        self.address = address.strip()
        self.max_retries = max_retries
        self._ray, self._owned = _connect(self.address, timeout_s)
        self._remote = self._ray.remote(max_retries=max_retries, retry_exceptions=False)(_run_task)
        self.lost = False          # the head stopped answering during a map (ClusterLost)

    @property
    def cpus(self) -> int:
        return int(self._ray.cluster_resources().get("CPU", 0))

    @property
    def nodes(self) -> int:
        return sum(1 for n in self._ray.nodes() if n.get("Alive"))

    def describe(self) -> str:
        return f"Ray cluster at {self.address}, {self.cpus} CPUs on {self.nodes} node(s)"

    def map(self, fn, items, progress=None, cancel=None):
        check_task(fn)
        if not self._ray.is_initialized():
            raise ExecutorError(f"the connection to the Ray cluster at {self.address} is closed")
        return self._map(fn, list(items), progress, cancel)

    def _map(self, fn, items, progress, cancel):
        ray = self._ray
        from ray import exceptions as rex

        total, done, nxt = len(items), 0, 0
        window = 4 * max(1, self.cpus)
        _report(progress, 0, total)
        pending: dict = {}
        finished = False
        checked = time.monotonic()
        try:
            while pending or nxt < total:
                if _cancelled(cancel):
                    return
                while nxt < total and len(pending) < window:
                    pending[self._remote.remote(fn, items[nxt])] = nxt
                    nxt += 1
                if time.monotonic() - checked >= HEAD_CHECK_S:
                    checked = time.monotonic()
                    self._check_head()
                refs = list(pending)
                ready, rest = ray.wait(refs, num_returns=1, timeout=POLL_S)
                if ready and rest:
                    ready += ray.wait(rest, num_returns=len(rest), timeout=0)[0]
                ready.sort(key=pending.__getitem__)
                try:
                    results = ray.get(ready)          # one call for the lot: the usual case
                except rex.RayError:
                    results = [self._get(ref, pending[ref], total) for ref in ready]
                for ref, result in zip(ready, results):
                    i = pending.pop(ref)
                    if _cancelled(cancel):
                        return
                    done += 1
                    _report(progress, done, total)
                    yield i, result
            finished = True
        except ClusterLost:
            self.lost = True           # nothing to cancel there; Ray's calls would hang
            raise
        finally:
            if not finished and not self.lost:
                self._cancel(pending)

    def _check_head(self) -> None:
        """``ClusterLost`` (one line) when the head's GCS no longer accepts connections.

        Without this check a driver whose head died waits in silence until Ray's core
        worker gives up on the GCS (60 s) and ends the process with exit status 1."""
        host, port = check_address(self.address)
        try:
            socket.create_connection((host, port), timeout=HEAD_CHECK_S).close()
        except OSError as exc:
            raise self._lost(f"its head does not answer ({exc.strerror or type(exc).__name__})") \
                from None

    def _lost(self, why: str) -> ClusterLost:
        return ClusterLost(f"lost the Ray cluster at {self.address}: {why}; every trial "
                           "finished so far is kept in the store: start the cluster again "
                           "and rerun the command to go on from there")

    def _get(self, ref, i: int, total: int):
        """The result of task ``i``, or its failure as raised there / one line."""
        from ray import exceptions as rex

        try:
            return self._ray.get(ref)
        except rex.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            if isinstance(cause, BaseException):
                cause.add_note(f"(raised by task {i} on the Ray cluster)")
                raise cause from None
            raise ExecutorError(f"task {i} failed on the Ray cluster: {_first_line(exc)}") \
                from None
        except rex.WorkerCrashedError:
            self._check_head()              # a lost cluster first: its own line
            raise ExecutorError(
                f"a Ray worker died running task {i} of {total}, also on its "
                f"{self.max_retries} retries; the batch was stopped") from None
        except rex.LocalRayletDiedError:
            raise self._lost("the Ray node on this machine stopped (its raylet died)") from None
        except rex.RayError as exc:         # the cluster's failure, not the task's
            self._check_head()
            raise ExecutorError(f"task {i} failed on the Ray cluster: {_first_line(exc)}") \
                from None

    def _cancel(self, refs) -> None:
        for ref in refs:
            try:
                self._ray.cancel(ref, force=True)
            except Exception:       # already finished or already gone
                pass

    def close(self) -> None:
        if self._owned and self._ray.is_initialized() and not self.lost:
            self._ray.shutdown()
        self._owned = False

    def __enter__(self) -> "RayExecutor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def make_executor(kind: str = "local", address: str | None = None,
                  workers: int | None = None) -> LocalExecutor | RayExecutor:
    """The executor that ``--executor KIND --ray-address HOST:PORT --workers N`` ask for."""
    if kind not in KINDS:
        raise ExecutorError(f"executor {kind!r} is not one of {', '.join(KINDS)}")
    if kind == "local":
        if address is not None:
            raise ExecutorError(f"--ray-address {address} needs --executor ray")
        return LocalExecutor(workers)
    if workers is not None:
        raise ExecutorError(f"--workers {workers} is for --executor local; "
                            "a Ray cluster runs one task per CPU")
    if address is None:
        raise ExecutorError("--executor ray needs --ray-address HOST:PORT "
                            "(the address `ray start --head` printed)")
    return RayExecutor(address)


def job_executor_settings(config: dict) -> tuple[str, str | None]:
    """(kind, address) of a studio job's config keys ``executor`` ('local', the default, or
    'ray') and ``ray_address`` (HOST:PORT), checked without connecting (ExecutorError,
    one line): the studio server checks them, the job process connects."""
    kind = config.get("executor") or "local"
    address = config.get("ray_address") or None
    if kind not in KINDS:
        raise ExecutorError(f"executor {kind!r} is not one of {', '.join(KINDS)}")
    if kind == "ray":
        if address is None:
            raise ExecutorError("a job on a Ray cluster needs its address, HOST:PORT "
                                "(the address `ray start --head` printed)")
        check_address(address)
        return kind, str(address).strip()
    return kind, None


def job_executor(config: dict) -> LocalExecutor | RayExecutor:
    """The executor a studio job's config asks for (``job_executor_settings``), built in
    the job's own process: only a job process joins a Ray cluster, never the server
    (a process joined to a cluster dies when the cluster's head goes away)."""
    kind, address = job_executor_settings(config)
    return make_executor(kind, address)
