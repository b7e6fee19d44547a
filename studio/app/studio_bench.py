"""Server-side studio latencies for `python -m studio bench` (no browser, no viser).

- ``drag_to_effort_latency``: from a layout change (a button moved to a cell beside
  its own) to its F and F_i ready to show: the same ``service.compute_people`` on the
  same kind of ``Worker`` the editor uses (one planner trial of the design's task per
  body, its summary and the replay data behind it), with the studio's ``BlockCache`` of
  the blocks earlier layouts simulated (a drag re-simulates the blocks that press the
  moved button); the method's three-button design by default. The drags cycle over the
  movable buttons, so the median mixes buttons pressed in every block with buttons
  pressed in one. ``drag_to_effort_latency_4x8``: the same on the 4 x 8 settings panel
  (``docs/designs/settings-panel.toml``: four buttons, nine presses and three rests per
  trial), back to back; ``drag_to_effort_latency_4x8_paused``: the same drags with the
  designer looking at each result for ``PAUSE_S`` while the worker simulates the likely
  next drags, as the studio does.
- ``replay_frame_time``: to pose one replay frame: ``mj_kinematics`` + tendon paths
  for the skeleton and muscles, the muscle colours of the chosen quantity, and the
  viser scene update (41 body poses and the muscle lines) on a real viser server on
  an ephemeral loopback port with no browser attached. ``compute_median`` is the
  part before viser.
"""

from __future__ import annotations

import statistics
import threading
import time
from pathlib import Path

import numpy as np

from studio.app.arm import get_drawing
from studio.app.editing import default_layout, nearby_layouts
from studio.app.service import BlockCache, Worker, compute_people, prefetch_jobs, quiet_stdout
from studio.app.trial_replay import QUANTITIES, Replay
from studio.design.design import Design, builtin_design, load_design
from studio.design.geometry import Layout
from studio.design.space import LayoutSpace
from studio.design.task import get_task
from studio.sim.scene import get_scene, scene_for
from studio.sim.simulate import run_rollout
from studio.users import get_user

PANEL = Path(__file__).resolve().parents[2] / "docs" / "designs" / "settings-panel.toml"


def _stats(values: list[float]) -> dict:
    q = statistics.quantiles(values, n=4) if len(values) >= 2 else [values[0]] * 3
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "p25": q[0], "p75": q[2], "repeats": len(values)}


#: How long the bench's designer looks at each result before the next drag (s).
PAUSE_S = 2.0


def drag_walk(design: Design, repeats: int, seed: int = 0) -> list[tuple[int, Layout]]:
    """The bench's drags: from the design's default layout, the movable buttons in turn,
    each moved to a cell next to its own (one of the four beside it, drawn with ``seed``;
    further only where none is free), never to a layout seen before (that would be a
    cache hit). (button, the layout after the drag) per drag."""
    space, rng = LayoutSpace(design), np.random.default_rng(seed)
    layout = default_layout(design)
    movable = [b for b in range(design.n_buttons) if len(space.options[b]) > 1]
    seen, out = {layout.cells}, []
    for k in range(repeats):
        b = movable[k % len(movable)]
        near = [x for x in nearby_layouts(layout, b, design, design.n_cells)
                if x.cells not in seen]
        beside = [x for x in near if _cells_apart(x, layout, b) == 1]
        layout = beside[rng.integers(len(beside))] if beside else near[0]
        seen.add(layout.cells)
        out.append((b, layout))
    return out


def _cells_apart(a: Layout, b: Layout, button: int) -> int:
    cols = a.canvas.cols
    (r1, c1), (r2, c2) = divmod(a.cells[button], cols), divmod(b.cells[button], cols)
    return abs(r1 - r2) + abs(c1 - c2)


def drag_to_effort_latency(repeats: int = 20, design: Design | None = None,
                           pause_s: float = 0.0, seed: int = 0) -> dict:
    """Seconds from a layout change to its effort (median and spread over ``repeats``
    drags of ``drag_walk``) on ``design`` (default: the method's three-button design), as
    the studio's evaluation worker serves them (``Worker``, ``compute_people``, one
    ``BlockCache``). ``pause_s`` > 0: the designer looks at each result that long, while
    the worker simulates the likely next drags (``prefetch_jobs``, as the studio does);
    0: the drags come back to back, so nothing is simulated ahead."""
    design = design or builtin_design("method-three")
    task = get_task(design)
    scenes: dict = {}

    def scene_of(person):
        return scenes.setdefault(person, scene_for(task, person))

    blocks, worker, done = BlockCache(), Worker("bench-drag"), threading.Event()
    result: list = []

    def finished(out) -> None:
        result.append(out)
        done.set()

    def drop(layout: Layout, moved: int | None) -> float:
        done.clear()
        t0 = time.perf_counter()
        worker.submit(lambda: compute_people(design, layout.cells, seed, scene_of=scene_of,
                                             blocks=blocks), finished)
        done.wait()
        elapsed = time.perf_counter() - t0
        if isinstance(result[-1], Exception):
            raise result[-1]
        if pause_s > 0:
            worker.submit_idle(prefetch_jobs(design, layout, moved, seed, blocks, scene_of))
            time.sleep(pause_s)
        return elapsed

    try:
        drop(default_layout(design), None)          # warm caches (IK, rest), not timed
        times, by_button = [], {}
        for b, layout in drag_walk(design, repeats, seed):
            times.append(drop(layout, b))
            by_button.setdefault(design.button_names[b], []).append(times[-1])
        prefetched = worker.background_done
    finally:
        worker.stop()
    out = _stats(times)
    out["median_by_button"] = {name: statistics.median(v) for name, v in by_button.items()}
    out["design"] = design.ident()
    out["pause_s"] = pause_s
    out["prefetched_layouts"] = prefetched
    return out


def drag_to_effort_latency_4x8(repeats: int = 20, pause_s: float = 0.0) -> dict:
    """``drag_to_effort_latency`` on the 4 x 8 settings panel (the bench's target: every
    dragged button's median at most 0.3 s)."""
    out = drag_to_effort_latency(repeats, load_design(PANEL), pause_s)
    out["presses_per_trial"] = load_design(PANEL).task.presses_per_trial
    return out


def drag_to_effort_latency_4x8_paused(repeats: int = 20) -> dict:
    """The same drags on the 4 x 8 panel with the designer pausing ``PAUSE_S`` after each
    result (the likely next drags simulated meanwhile)."""
    return drag_to_effort_latency_4x8(repeats, PAUSE_S)


def replay_frame_time(repeats: int = 50) -> dict:
    """Seconds to pose one replay frame (median and spread over ``repeats`` frames)."""
    scene = get_scene()
    user = get_user("planner", scene)
    rollout = run_rollout(scene, user, Layout((8, 9, 10)), get_task("three"), 0)
    replay = Replay.from_rollout(scene, user, rollout)
    drawing = get_drawing(scene)
    names = list(QUANTITIES)
    import viser

    from studio.app.view import SceneView

    with quiet_stdout():     # viser prints a banner; bench --json owns stdout
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        view = SceneView(server, scene, drawing, builtin_design("method-three"))
        view.build()
        times, compute_times = [], []
        for k in range(repeats):
            frame = (k * 7) % replay.n
            t0 = time.perf_counter()
            pose = drawing.pose(replay.qpos[frame])
            colors = replay.muscle_colors(frame, names[k % len(names)])
            t1 = time.perf_counter()
            view.pose(pose, colors)
            times.append(time.perf_counter() - t0)
            compute_times.append(t1 - t0)
    finally:
        with quiet_stdout():
            server.stop()
    out = _stats(times)
    out["compute_median"] = statistics.median(compute_times)
    return out
