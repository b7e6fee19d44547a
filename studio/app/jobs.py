"""Background jobs: optimizations, comparisons and reports in spawned processes, kept in the store.

(The Jobs tab that starts and shows them is ``studio/app/tabs/jobs_tab.py``; the Compare tab
starts comparisons and reports.) Every job works on a design: its config carries the
design's data (``design``, the keys of a design file) and ``design_hash``, and the design
is kept in the store's designs table when the job starts. A design with several people is
optimized, compared and reported on its population under the config's ``objective``
(mean | worst, default mean; the People folder's choice). Rows of older studios (an
optimization with ``buttons``, a comparison with ``task``) name the method's designs.
A report job writes ``studio.evaluate.report``'s HTML page (``build_report``, ``render_html``) to
``sessions/reports/report-<job>.html``.

Each job is a row in the store (``create_job``) and one ``multiprocessing`` 'spawn'
process that writes its own progress, best layout and result to that row, so the
page stays responsive and a reload or a restart shows every job again. The server
only reads the rows and holds a cancel Event per live process. A job whose process
dies without a final status is marked failed; jobs cut off by a server restart are
marked interrupted by ``Store.mark_interrupted()`` at start-up.

A job process dies with the server: its first act is ``lifetime.worker_init``, whose
watchdog ends it within half a second of the server's death (even ``kill -9``, even in
the middle of a long evaluation or of Ax), and which leaves Ctrl+C to the server (it
stops its jobs itself and marks them interrupted).
"""

from __future__ import annotations

import importlib
import multiprocessing as mp
import os
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from studio.design.design import TASK_BUILTINS, Design, builtin_design, design_from_data
from studio.design.geometry import Layout
from studio.errors import StudioError
from studio.lifetime import starting_workers
from studio.store import Job, Store

KINDS = ("optimize", "compare", "report")
REPORTS = "reports"           # sessions/reports/: the reports' HTML files
PROGRESS_EVERY_S = 0.2        # a job writes its progress at most this often
# What a job says while it starts, before its first evaluation (the Jobs tab shows it).
STAGE_START = "starting the job process"
METHOD_STAGES = {
    "bo": (("starting Ax: importing Ax, BoTorch and torch (several seconds)",
            ("torch", "botorch", "ax.api.client")),),
    "rl": (("starting the UI agent: importing torch and Stable-Baselines3 (several seconds)",
            ("torch", "stable_baselines3")),),
}
FIRST_EVALUATIONS = {
    "bo": "asking Ax for its first 15 Sobol layouts and simulating them",
    "rl": "building the UI agent's environment and PPO policy, then simulating its first "
          "layouts",
    "exhaustive": "listing the feasible layouts and simulating the first ones",
    "heuristic": "computing the cost map (one press per cell), then simulating layouts",
    None: "simulating the first layouts (one planner trial each)",
}
CANCEL_GRACE_S = 15.0         # after this, a cancelled job's process is terminated
FINAL = ("done", "cancelled", "failed", "interrupted")


class JobError(StudioError):
    """A job that cannot be started as asked."""


def design_config(design: Design) -> dict:
    """What a job's config says of its design."""
    return {"design": design.to_dict(), "design_hash": design.hash}


def config_design(config: dict) -> Design:
    """The design a job's config names: its ``design`` data, or (rows of older studios) the
    method's design of its ``buttons`` (3, 5) or ``task`` ('three', 'five')."""
    if "design" in config:
        return design_from_data(config["design"], source=f"the job's design "
                                                          f"{config['design'].get('name')!r}")
    if "buttons" in config:
        return builtin_design("method-five" if int(config["buttons"]) == 5 else "method-three")
    return builtin_design(TASK_BUILTINS.get(config.get("task", "three"), "method-three"))


def config_design_name(config: dict) -> str:
    """The name of a job config's design (without validating it)."""
    if isinstance(config.get("design"), dict):
        return str(config["design"].get("name", "design"))
    if "buttons" in config:
        return "method-five" if config.get("buttons") == 5 else "method-three"
    return TASK_BUILTINS.get(config.get("task", "three"), "method-three")


def takes_designs() -> bool:
    """Whether the optimizers take a design (``OptimizeConfig(method, design=...)``)."""
    import dataclasses

    from studio.optimize import OptimizeConfig
    return "design" in {f.name for f in dataclasses.fields(OptimizeConfig)}


def method_buttons(design: Design) -> int | None:
    """3 or 5 for the method's designs (by content), else None."""
    for short, n in (("three", 3), ("five", 5)):
        if design.hash == builtin_design(TASK_BUILTINS[short]).hash:
            return n
    return None


def optimize_config(config: dict):
    """The ``OptimizeConfig`` of a job's config (JobError if this build cannot optimize
    its design: the optimizers that take designs are not here yet)."""
    from studio.optimize import OptimizeConfig

    design = config_design(config)
    kw = dict(user=config.get("user", "planner"), budget=config.get("budget"),
              trials=config.get("trials", 1), seed=config.get("seed", 0),
              batch=config.get("batch", 1))
    if takes_designs():
        objectives, weights = config.get("objectives"), config.get("weights")
        return OptimizeConfig(config.get("method"), design=design,
                              objective=config.get("objective", "mean"),
                              objectives=tuple(objectives) if objectives else None,
                              weights=dict(weights) if weights else None, **kw)
    buttons = method_buttons(design)
    if buttons is None:
        raise JobError(f"optimizing design {design.name!r} needs optimizers that take designs "
                       "(OptimizeConfig(design=...)), which this build does not have yet; it "
                       "optimizes the method's designs (method-three, method-five)")
    return OptimizeConfig(config.get("method"), buttons=buttons, **kw)


def job_methods(design: Design) -> tuple[str, ...]:
    """The search methods a job can run on ``design`` (``optimize.check_config`` decides:
    e.g. exhaustive only where the feasible layouts are few enough). ``static`` is no
    search and not offered."""
    from studio.optimize import EXTRA_METHODS, METHODS, check_config

    out = []
    for method in METHODS + EXTRA_METHODS:
        if method == "static":
            continue
        try:
            check_config(optimize_config({"method": method, **design_config(design)}))
        except StudioError:
            continue
        out.append(method)
    return tuple(out)


class _Stop:
    """The cancel flag a job sees: set by the server, or by the server's death.

    A job that finds itself orphaned between two evaluations stops and marks itself
    interrupted; ``worker_init``'s watchdog ends it within half a second in any case
    (a row it leaves running is marked interrupted by the next server start).
    """

    def __init__(self, event, parent_pid: int):
        self.event, self.parent_pid = event, parent_pid

    def orphaned(self) -> bool:
        return os.getppid() != self.parent_pid

    def is_set(self) -> bool:
        return self.event.is_set() or self.orphaned()


def _job_main(store_path: str, job_id: int, kind: str, config: dict, event,
              parent_pid: int) -> None:
    """Entry point of a job process (spawned: imports only what it needs)."""
    from studio.lifetime import worker_init

    worker_init(parent_pid)            # dies with the server; one torch thread
    cancel = _Stop(event, parent_pid)
    store = Store(store_path)
    stages: list[list] = []            # [what, seconds] of each start-up stage, in order

    def stage(text: str, **fields) -> None:
        """Say what the job is doing before its first evaluation (``result['stage']``; the
        stages and their seconds stay in ``result['stages']``)."""
        now = time.monotonic()
        if stages:
            stages[-1][1] = round(now - stages[-1][1], 2)
        stages.append([text, now])
        store.update_job(job_id, result={"stage": text, "stages": [
            [t, sec] for t, sec in stages[:-1]]}, **fields)

    stage(STAGE_START, status="running", progress=0.0)
    last = [0.0]

    def write(progress: float, best_effort=None, best_layout=None, force=False) -> None:
        now = time.monotonic()
        if not force and now - last[0] < PROGRESS_EVERY_S:
            return
        last[0] = now
        store.update_job(job_id, progress=min(max(progress, 0.0), 1.0),
                         best_effort=best_effort, best_layout=best_layout)

    executor = None
    try:
        from studio.evaluate.executors import job_executor
        executor = job_executor(config)      # this process joins a cluster, never the server
        if kind == "optimize":
            method = config.get("method")
            for text, modules in METHOD_STAGES.get(method, ()):
                stage(text)
                for module in modules:     # the import is what takes the time
                    importlib.import_module(module)
            from studio.optimize import run_optimization

            cfg = optimize_config(config)
            stage(FIRST_EVALUATIONS.get(method, FIRST_EVALUATIONS[None]))

            def progress(done, total, best_effort, best_layout):
                write(done / total if total else 0.0, best_effort, best_layout)

            res = run_optimization(cfg, progress=progress, cancel=cancel, store=store,
                                   executor=executor)
            out = res.to_json()
            stage("done")
            out["stages"] = [[t, sec] for t, sec in stages[:-1]]
            status = "done"
            if res.cancelled:
                status = "interrupted" if cancel.orphaned() else "cancelled"
            store.update_job(job_id, status=status,
                             progress=1.0 if not res.cancelled else None,
                             best_effort=res.best_effort, best_layout=res.best_layout,
                             result=out)
        elif kind == "compare":
            from studio.evaluate.compare import compare_layouts

            def progress(done, total):
                if cancel.is_set():
                    raise _Cancelled()
                write(done / total if total else 0.0)

            design = config_design(config)
            try:
                cmp = compare_layouts([Layout(tuple(x), design.canvas) for x in config["layouts"]],
                                      user=config.get("user", "planner"), task=design,
                                      trials=int(config.get("trials", 10)),
                                      seed=int(config.get("seed", 0)), store=store,
                                      progress=progress, executor=executor,
                                      objective=config.get("objective", "mean"))
            except _Cancelled:
                store.update_job(job_id, status="interrupted" if cancel.orphaned() else "cancelled")
                store.close()
                return
            out = cmp.to_json(config.get("names"))        # verdicts name the saved layouts
            out["table"] = cmp.table()
            out["names"] = config.get("names")
            best = min(cmp.evaluations, key=lambda e: e.mean)
            store.update_job(job_id, status="done", progress=1.0, best_effort=best.mean,
                             best_layout=best.layout, result=out)
        elif kind == "report":
            if not _report(store, job_id, config, cancel, write, executor):
                store.update_job(job_id, status="interrupted" if cancel.orphaned() else "cancelled")
        else:
            raise JobError(f"unknown job kind {kind!r}; expected one of {', '.join(KINDS)}")
    except BaseException as exc:  # the row says why; the server shows it
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if not isinstance(exc, StudioError):
            traceback.print_exc()
            msg = f"{type(exc).__name__}: {msg}"
        try:
            store.update_job(job_id, status="failed", error=msg)
        finally:
            store.close()
        return
    finally:
        if executor is not None:
            executor.close()
    store.close()


class _Cancelled(Exception):
    pass


def report_path(store_file: str | os.PathLike, job_id: int) -> Path:
    """Where a report job writes its page."""
    return Path(store_file).parent / REPORTS / f"report-{job_id}.html"


def _report(store: Store, job_id: int, config: dict, cancel, write, executor=None) -> bool:
    """The report job: ``build_report`` then ``render_html``, written next to the store.
    False if cancelled."""
    from studio.evaluate.report import build_report, render_html

    design = config_design(config)

    def progress(done, total):
        if cancel.is_set():
            raise _Cancelled()
        write(done / total if total else 0.0)

    try:
        rep = build_report([Layout(tuple(x), design.canvas) for x in config["layouts"]],
                           design=design, user=config.get("user", "planner"),
                           trials=int(config.get("trials", 10)), seed=int(config.get("seed", 0)),
                           costmap_trials=int(config.get("costmap_trials", 3)),
                           names=config.get("names"), store=store,
                           objective=config.get("objective", "mean"),
                           command="the studio's Compare tab", progress=progress,
                           executor=executor)
    except _Cancelled:
        return False
    text = render_html(rep)
    path = report_path(store.path, job_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".html.part")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)                 # a reader never sees half a page
    best = min(rep.evaluations, key=lambda e: e.mean)
    store.update_job(job_id, status="done", progress=1.0, best_effort=best.mean,
                     best_layout=best.layout,
                     result={"path": str(path), "bytes": len(text.encode("utf-8")),
                             "summary": rep.summary_json()})
    return True


@dataclass
class _Live:
    process: mp.process.BaseProcess
    cancel: object
    cancelled_at: float | None = None


class JobManager:
    """Starts job processes and watches them; the store holds everything shown."""

    def __init__(self, store: Store):
        self.store = store
        self._ctx = mp.get_context("spawn")
        self._live: dict[int, _Live] = {}
        self._lock = threading.Lock()

    def start(self, kind: str, config: dict) -> int:
        """Start a job (its design, ``config['design']``, is kept in the store); its id.
        JobError or another StudioError, before any process starts, when it cannot run."""
        if kind not in KINDS:
            raise JobError(f"unknown job kind {kind!r}; expected one of {', '.join(KINDS)}")
        from studio.evaluate.executors import job_executor_settings
        job_executor_settings(config)       # checked here, joined by the job process only
        design = config_design(config)
        if kind == "optimize":
            from studio.optimize import check_config
            check_config(optimize_config(config))
            if config["method"] == "static":
                raise JobError("method 'static' is no search; expected one of "
                               f"{', '.join(job_methods(design))}")
        if kind == "report":
            from studio.evaluate.report import check_request
            check_request([Layout(tuple(x), design.canvas) for x in config["layouts"]], design,
                          config.get("user", "planner"), int(config.get("trials", 10)),
                          config.get("names"))
        self.store.save_design(design)
        job_id = self.store.create_job(kind, config)
        cancel = self._ctx.Event()
        proc = self._ctx.Process(target=_job_main, name=f"studio-job-{job_id}",
                                 args=(str(self.store.path), job_id, kind, config, cancel,
                                       os.getpid()),
                                 daemon=True)
        with starting_workers():        # a Ctrl+C now is the server's, never the job's
            proc.start()
        with self._lock:
            self._live[job_id] = _Live(proc, cancel)
        return job_id

    def is_live(self, job_id: int) -> bool:
        with self._lock:
            live = self._live.get(job_id)
        return live is not None and live.process.is_alive()

    def has_live(self) -> bool:
        """Whether a job process started here is still running."""
        with self._lock:
            lives = list(self._live.values())
        return any(live.process.is_alive() for live in lives)

    def cancel(self, job_id: int) -> bool:
        """Ask a live job to stop (it stops within one evaluation). False if not live here."""
        with self._lock:
            live = self._live.get(job_id)
        if live is None or not live.process.is_alive():
            return False
        live.cancel.set()
        live.cancelled_at = time.monotonic()
        return True

    def reap(self) -> None:
        """Mark jobs whose process ended without a final status; enforce the cancel grace."""
        with self._lock:
            items = list(self._live.items())
        for job_id, live in items:
            p = live.process
            if p.is_alive():
                if live.cancelled_at is not None and time.monotonic() - live.cancelled_at > CANCEL_GRACE_S:
                    p.terminate()
                continue
            p.join(timeout=0)
            try:
                job = self.store.get_job(job_id)
            except StudioError:
                job = None
            if job is not None and job.status not in FINAL:
                if live.cancelled_at is not None:
                    self.store.update_job(job_id, status="cancelled")
                else:
                    self.store.update_job(job_id, status="failed",
                                          error=f"the job process ended with exit code {p.exitcode}")
            with self._lock:
                self._live.pop(job_id, None)

    def jobs(self) -> list[Job]:
        return self.store.list_jobs()

    def shutdown(self) -> None:
        """Stop every live job process; a job cut off this way is marked interrupted."""
        with self._lock:
            items = list(self._live.items())
        for _, live in items:
            if live.process.is_alive():
                live.process.terminate()
        for job_id, live in items:
            live.process.join(timeout=5.0)
            if live.process.is_alive():
                live.process.kill()
                live.process.join(timeout=2.0)
            try:
                if self.store.get_job(job_id).status not in FINAL:
                    self.store.update_job(job_id, status="interrupted",
                                          error="the server stopped while the job ran")
            except StudioError:
                pass
        with self._lock:
            self._live.clear()


def elapsed_s(job: Job, now: float | None = None) -> float:
    now = time.time() if now is None else now
    end = job.updated if job.status in FINAL else now
    return max(0.0, end - job.created)


def store_path(sessions_dir: str | os.PathLike | None) -> Path:
    from studio.store import DEFAULT_FILE, default_path
    return default_path() if sessions_dir is None else Path(sessions_dir) / DEFAULT_FILE
