"""The evaluation behind the editor: a layout change -> F, F_i and a replayable rollout.

One planner trial (seed ``state.seed``) of the design's task is run with ``run_rollout``
on ``scene_for`` that task and reduced with the same ``summarize_trials`` that
``evaluate(design, ..., trials=1)`` uses, so the shown F is exactly the CLI's
``evaluate --design FILE --trials 1`` number, and the rollout behind it is kept for the
replay.
A worker thread serves the newest request only: dragging quickly never queues stale work.
A ``BlockCache`` keeps the blocks (the steps up to and after each rest) simulated for
earlier layouts, so a drag re-simulates only the blocks that press the moved button; the
numbers are exactly those of a fresh trial.

``compute_people`` does this for every person of the design (people with the same body
share one trial, as ``evaluate_population`` does), so the population on screen is
``evaluate_population(layout, design, trials=1, seed=seed)``: a layout change for three
people costs three trials.

While the designer looks at a result, the worker's idle time simulates the layouts of
their likely next drags (``prefetch_jobs``: each button in its nearest cells, the last
moved one first, then the most pressed), so that a drop there is a cache hit; the next
edit stops it within one segment.
"""

from __future__ import annotations

import contextlib
import ctypes
import sys
import threading
import time
import traceback
from collections import Counter, OrderedDict, deque
from collections.abc import MutableMapping
from dataclasses import dataclass
from typing import Callable

from studio.app.editing import nearby_layouts
from studio.app.trial_replay import Replay
from studio.design.design import Design, Person
from studio.design.geometry import Layout
from studio.design.task import Task, get_task
from studio.errors import StudioError
from studio.evaluate.evaluation import Evaluation, get_user, summarize_trials
from studio.evaluate.population import Population, body_of
from studio.evaluate.trial import trial_of
from studio.sim.scene import Scene, scene_for
from studio.sim.simulate import Blocks, Controller, Segment, Stopped, run_rollout


class BlockCache:
    """Blocks simulated for earlier trials (``run_rollout``'s ``blocks``), by scene, user,
    task and seed; the ``max_blocks`` most recently used are kept. Thread-safe."""

    def __init__(self, max_blocks: int = 256):
        self.max_blocks = max_blocks
        self._lru: OrderedDict[tuple, list[Segment]] = OrderedDict()
        self._lock = threading.Lock()

    def view(self, scene: Scene, controller: Controller, task: Task, seed: int) -> Blocks:
        """The blocks of trials of ``controller`` on ``scene`` for ``task`` and ``seed``."""
        return _BlockView(self, (scene.hash, controller.name, repr(controller.identity()),
                                 repr(task), int(seed)))

    def __len__(self) -> int:
        return len(self._lru)


class _BlockView(MutableMapping):
    def __init__(self, cache: BlockCache, prefix: tuple):
        self._cache, self._prefix = cache, prefix

    def __getitem__(self, key):
        c = self._cache
        with c._lock:
            value = c._lru[(self._prefix, key)]
            c._lru.move_to_end((self._prefix, key))
            return value

    def __setitem__(self, key, value) -> None:
        c = self._cache
        with c._lock:
            c._lru[(self._prefix, key)] = value
            c._lru.move_to_end((self._prefix, key))
            while len(c._lru) > c.max_blocks:
                c._lru.popitem(last=False)

    def __delitem__(self, key) -> None:
        with self._cache._lock:
            del self._cache._lru[(self._prefix, key)]

    def __iter__(self):
        with self._cache._lock:
            keys = [k for p, k in self._cache._lru if p == self._prefix]
        return iter(keys)

    def __len__(self) -> int:
        return sum(1 for _ in self)


@dataclass(frozen=True)
class Result:
    key: tuple
    user: str
    evaluation: Evaluation | None
    replay: Replay | None
    error: str
    wall_s: float


def compute(design: Design, cells: tuple[int, ...], seed: int, user: str = "planner",
            scene: Scene | None = None, person: Person | None = None,
            blocks: BlockCache | None = None,
            should_stop: Callable[[], bool] | None = None) -> Result:
    """One trial of ``user`` on the layout of ``design``: its Evaluation and its Replay.

    ``scene``: the design's scene for ``person`` (default ``scene_for`` its task and
    ``person``; None: the model as built). ``blocks``: blocks of earlier trials to reuse.
    ``should_stop``: ``run_rollout``'s (``Stopped`` when it says so)."""
    t0 = time.perf_counter()
    key = (design.hash, tuple(cells), seed)
    task = get_task(design)
    scene = scene or scene_for(task, person)
    layout = Layout(tuple(cells), task.canvas)
    controller = get_user(user, scene)      # UserError for a missing RL policy
    rollout = run_rollout(scene, controller, layout, task, seed,
                          blocks.view(scene, controller, task, seed) if blocks is not None
                          else None, should_stop)
    ev = summarize_trials(layout, task, [trial_of(rollout)], seed, "3cc-r",
                          time.perf_counter() - t0, design.ident(), design.button_names)
    replay = Replay.from_rollout(scene, controller, rollout, design.button_names,
                                 endurance=ev.endurance)
    return Result(key, user, ev, replay, "", time.perf_counter() - t0)


@dataclass(frozen=True)
class PeopleResult:
    """One planner trial of every person of the design on one layout (design order)."""

    key: tuple
    results: tuple[Result, ...]          # per person (the same Result for the same body)
    population: Population
    wall_s: float


def compute_people(design: Design, cells: tuple[int, ...], seed: int,
                   scene_of: Callable[[Person], Scene] | None = None,
                   blocks: BlockCache | None = None,
                   should_stop: Callable[[], bool] | None = None) -> PeopleResult:
    """``compute`` (planner, one trial, ``seed``) for each distinct body of the design's
    people; ``scene_of(person)`` gives their scene (default ``scene_for``)."""
    t0 = time.perf_counter()
    by_body: dict[Person, Result] = {}
    for person in design.people:
        body = body_of(person)
        if body not in by_body:
            scene = scene_of(person) if scene_of is not None else None
            by_body[body] = compute(design, cells, seed, "planner", scene=scene, person=person,
                                    blocks=blocks, should_stop=should_stop)
    results = tuple(by_body[body_of(p)] for p in design.people)
    population = Population.of(design, [r.evaluation for r in results])
    return PeopleResult(results[0].key, results, population, time.perf_counter() - t0)


#: Layouts simulated ahead while the designer is idle (``prefetch_jobs``).
PREFETCH_LAYOUTS = 12


def by_presses(design: Design, seed: int) -> list[int]:
    """The unpinned buttons, the one the task's plan presses most often first (its drag
    re-simulates the most blocks)."""
    counts = Counter(s.button for s in get_task(design).plan(seed) if not s.is_rest)
    pinned = dict(design.constraints.pinned)
    return sorted((b for b in range(design.n_buttons) if b not in pinned),
                  key=lambda b: (-counts[b], b))


def prefetch_layouts(design: Design, layout: Layout, moved: int | None, seed: int,
                     limit: int = PREFETCH_LAYOUTS) -> list[Layout]:
    """Where the designer's next drag most likely ends: ``layout`` with one button moved
    to a cell it may take near its own (``editing.nearby_layouts``): the four nearest
    cells of the last moved button, then of each other button, most pressed first (the
    dearest drags), then further cells in the same order; at most ``limit``."""
    buttons = list(dict.fromkeys(b for b in (moved, *by_presses(design, seed))
                                 if b is not None and b < design.n_buttons))
    near = [nearby_layouts(layout, b, design, limit) for b in buttons]
    ordered = [x for n in near for x in n[:4]] + [x for n in near for x in n[4:]]
    return list(dict.fromkeys(ordered))[:limit]


def prefetch_jobs(design: Design, layout: Layout, moved: int | None, seed: int,
                  blocks: BlockCache, scene_of: Callable[[Person], Scene] | None = None,
                  busy: Callable[[], bool] | None = None) -> list[Callable]:
    """Background jobs (``Worker.submit_idle``), one per ``prefetch_layouts`` layout, that
    run ``compute_people`` on it and keep its blocks in ``blocks``: a drop there then costs
    a cache hit (the numbers are those of a fresh trial). Each stops before its next
    segment when the worker says so or ``busy()`` (other work that must not be slowed)."""
    def job(cells: tuple[int, ...]):
        def run(worker_stop: Callable[[], bool]) -> None:
            def stop() -> bool:
                return worker_stop() or (busy is not None and busy())
            compute_people(design, cells, seed, scene_of=scene_of, blocks=blocks,
                           should_stop=stop)
        return run
    return [job(x.cells) for x in prefetch_layouts(design, layout, moved, seed)]


#: Seconds between two returns of freed heap memory to the system (``trim_heap``).
TRIM_EVERY_S = 5.0
_trimmed = [0.0]
_trim_lock = threading.Lock()


def trim_heap() -> None:
    """Give the heap's freed pages back to the system (glibc ``malloc_trim``), at most once
    every ``TRIM_EVERY_S``; a no-op elsewhere. Trials allocate and free arrays and MuJoCo
    data from several threads; glibc keeps what they free in per-thread arenas, so the
    studio's resident memory grew by about a fifth over half an hour of moves although
    what it holds is bounded (``bench --only soak``)."""
    now = time.monotonic()
    with _trim_lock:
        if now - _trimmed[0] < TRIM_EVERY_S:
            return
        _trimmed[0] = now
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):       # not glibc: nothing to do
        pass


class Worker:
    """Runs the newest submitted job on one thread; older pending ones are dropped.

    While nothing is submitted it runs background jobs (``submit_idle``: each is called
    with a ``should_stop``); the next ``submit`` drops those not begun and stops the one
    running before its next segment (``Stopped``), so it waits for at most one segment."""

    def __init__(self, name: str):
        self._cv = threading.Condition()
        self._pending: tuple[Callable[[], object], Callable[[object], None]] | None = None
        self._background: deque[Callable[[Callable[[], bool]], object]] = deque()
        self._interrupt = threading.Event()
        self._stop = False
        self.busy = False
        self.background_busy = False
        self.background_done = 0            # background jobs run to their end
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, job: Callable[[], object], done: Callable[[object], None]) -> None:
        with self._cv:
            self._pending = (job, done)
            self._drop_background()
            self._cv.notify()

    def submit_idle(self, jobs: list[Callable[[Callable[[], bool]], object]]) -> None:
        """Background ``jobs`` (each called with ``should_stop``), run in order while nothing
        is submitted; they replace background jobs not begun yet."""
        with self._cv:
            if self._stop:
                return
            self._background = deque(jobs)
            self._cv.notify()

    def _drop_background(self) -> None:
        self._background.clear()
        self._interrupt.set()

    def idle(self) -> bool:
        """No submitted job pending or running (background jobs do not count)."""
        with self._cv:
            return self._pending is None and not self.busy

    def background_idle(self) -> bool:
        with self._cv:
            return not self._background and not self.background_busy

    def stop(self, timeout: float = 30.0) -> None:
        """Drop pending work, let the running job finish (up to ``timeout`` s)."""
        with self._cv:
            self._stop = True
            self._pending = None
            self._drop_background()
            self._cv.notify()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cv:
                while self._pending is None and not self._background and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                if self._pending is None:
                    background = self._background.popleft()
                    self._interrupt.clear()
                    self.background_busy = True
                else:
                    background = None
                    job, done = self._pending
                    self._pending = None
                    self.busy = True
            if background is not None:
                self._run_background(background)
                continue
            try:
                try:
                    out = job()
                except StudioError as exc:     # a refusal (one line): shown to the designer
                    sys.stderr.write(f"studio: {exc}\n")
                    out = exc
                except Exception as exc:   # shown to the designer, never kills the worker
                    traceback.print_exc()
                    out = exc
                done(out)
            except Exception:
                traceback.print_exc()
            finally:
                job = done = out = None        # a long replay is not kept here as well
                with self._cv:
                    self.busy = False
                trim_heap()

    def _run_background(self, job: Callable[[Callable[[], bool]], object]) -> None:
        finished = False
        try:
            job(self._interrupt.is_set)
            finished = True
        except (Stopped, StudioError):   # stopped by an edit, or a layout that is refused
            pass
        except Exception:
            traceback.print_exc()
        finally:
            with self._cv:
                self.background_busy = False
                self.background_done += finished


def quiet_stdout():
    """Send stdout to stderr for a while (viser prints a banner and 'Server stopped')."""
    return contextlib.redirect_stdout(sys.stderr)
