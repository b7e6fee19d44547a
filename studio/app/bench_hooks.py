"""Server-side studio latencies for `python -m studio bench` (no browser, no viser).

- ``drag_to_effort_latency``: from a layout change (a button moved to another cell
  its design allows) to its F and F_i ready to show: the same ``service.compute`` the
  editor's worker runs (one planner trial of the design's task, its summary and the
  replay data behind it), with the studio's ``BlockCache`` of the blocks earlier layouts
  simulated (a drag re-simulates the blocks that press the moved button); the method's
  three-button design by default. The drags cycle over the movable buttons, so the
  median mixes buttons pressed in every block with buttons pressed in one.
  ``drag_to_effort_latency_4x8``: the same on the 4 x 8 settings panel
  (``docs/designs/settings-panel.toml``: four buttons, nine presses and three rests per
  trial).
- ``replay_frame_time``: to pose one replay frame: ``mj_kinematics`` + tendon paths
  for the skeleton and muscles, the muscle colours of the chosen quantity, and the
  viser scene update (41 body poses and the muscle lines) on a real viser server on
  an ephemeral loopback port with no browser attached. ``compute_median`` is the
  part before viser.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from studio.app.arm import get_drawing
from studio.app.editing import default_layout, move_button
from studio.app.replay import QUANTITIES, Replay
from studio.app.service import BlockCache, compute, quiet_stdout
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


def drag_to_effort_latency(repeats: int = 20, design: Design | None = None) -> dict:
    """Seconds from a layout change to its effort (median and spread over ``repeats``) on
    ``design`` (default: the method's three-button design)."""
    design = design or builtin_design("method-three")
    scene = scene_for(get_task(design))
    space = LayoutSpace(design)
    layout = default_layout(design)
    blocks = BlockCache()
    compute(design, layout.cells, 0, scene=scene, blocks=blocks)   # warm caches (IK, rest)
    movable = [b for b in range(design.n_buttons) if len(space.options[b]) > 1]
    times, by_button = [], {design.button_names[b]: [] for b in movable}
    for k in range(repeats):
        b = movable[k % len(movable)]
        targets = [c for c in space.options[b] if c not in layout.cells]
        t0 = time.perf_counter()
        # a new layout every time (a repeated one would be a cache hit)
        moved = move_button(layout, b, targets[(k // len(movable)) % len(targets)], design)
        result = compute(design, moved.cells, 0, scene=scene, blocks=blocks)
        assert result.evaluation is not None
        times.append(time.perf_counter() - t0)
        by_button[design.button_names[b]].append(times[-1])
    out = _stats(times)
    out["median_by_button"] = {name: statistics.median(v) for name, v in by_button.items() if v}
    out["design"] = design.ident()
    return out


def drag_to_effort_latency_4x8(repeats: int = 20) -> dict:
    """``drag_to_effort_latency`` on the 4 x 8 settings panel (the bench's target: a
    median of at most 0.3 s)."""
    out = drag_to_effort_latency(repeats, load_design(PANEL))
    out["presses_per_trial"] = load_design(PANEL).task.presses_per_trial
    return out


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
