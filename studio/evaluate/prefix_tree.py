"""Many layouts at once: rollouts that share a prefix share its simulation.

Layouts (3, 7, 1) and (3, 7, 12) press the same first two buttons, and since
each segment's motor noise is seeded by (trial seed, segment index), the state
after "rest -> 3 -> 7" is identical in both. The prefix tree simulates every
distinct prefix once and resumes from a saved MjData copy, so every ordered
three-button layout (4,896) costs 18 + 306 + 4,896 segments instead of
3 x 4,896, and gives exactly the numbers of a full ``run_rollout``.
"""

from __future__ import annotations

import os
from collections import defaultdict
from typing import Callable, Iterable

from studio.design.geometry import Layout
from studio.design.task import CONTROL_DT, get_task
from studio.evaluate.trial import TrialResult, segment_efforts, trial_from_segments
from studio.lifetime import spawn_pool
from studio.sim.scene import Scene, scene_for
from studio.sim.simulate import SimState, copy_state, initial_state, rest_tip, run_segment
from studio.users import get_user


def path_of(layout: tuple[int, ...], plan) -> tuple[int, ...]:
    """The cell of each step of ``plan`` on ``layout`` (-1 for a rest): a trial's tree path."""
    return tuple(-1 if step.is_rest else layout[step.button] for step in plan)


def evaluate_tree(layouts: Iterable[tuple[int, ...]], task="three", user: str = "planner",
                  seed: int = 0, progress: Callable[[int, int], None] | None = None,
                  cancel=None, scene: Scene | None = None) -> dict[tuple[int, ...], TrialResult]:
    """One trial (trial seed ``seed``) of every layout, sharing simulated prefixes.

    For a seed the task's plan (which button, in what order, where the rests are) is
    the same for every layout, so two layouts whose first k steps ask for the same
    cells share those k segments. ``cancel`` (anything with ``is_set()``) stops between
    layouts. ``scene``: the task's scene (default ``scene_for(task)``; a person's body).
    """
    t = get_task(task)
    scene = scene or scene_for(t)
    controller = get_user(user, scene)
    layouts = [tuple(lay) for lay in layouts]
    for lay in layouts:
        t.check(Layout(lay, t.canvas))
    plan = t.plan(seed)
    home = rest_tip(scene, controller) if any(s.is_rest for s in plan) else None
    n_required = sum(1 for s in plan if not s.is_rest)
    dt = CONTROL_DT
    out: dict[tuple[int, ...], TrialResult] = {}
    # Simulated prefixes: path prefix -> (state after it, [(button, efforts, pressed, steps)])
    cache: dict[tuple[int, ...], tuple[SimState | None, list]] = {
        (): (initial_state(scene, controller), [])}

    def extend(prefix: tuple[int, ...], layout: Layout):
        if prefix in cache:
            return cache[prefix]
        parent_state, parent_segs = extend(prefix[:-1], layout)
        if parent_state is None:          # an earlier press failed: nothing more is simulated
            cache[prefix] = (None, parent_segs)
            return cache[prefix]
        state = copy_state(scene, parent_state)
        seg = run_segment(scene, controller, state, layout, t, plan[len(prefix) - 1], seed, home)
        segs = parent_segs + [(seg.button, segment_efforts(seg, dt), seg.pressed, seg.steps)]
        cache[prefix] = (state if seg.pressed else None, segs)
        return cache[prefix]

    # Visit layouts grouped by path so that finished subtrees can be dropped.
    paths = [path_of(lay, plan) for lay in layouts]
    order = sorted(range(len(layouts)), key=lambda i: paths[i])
    for done, i in enumerate(order, 1):
        if cancel is not None and cancel.is_set():
            break
        lay = layouts[i]
        _, segs = extend(paths[i], Layout(lay, t.canvas))
        out[lay] = trial_from_segments(lay, seed, controller.name, segs, n_required, dt)
        # Drop cached states of prefixes that no later layout needs.
        nxt = paths[order[done]] if done < len(order) else ()
        for k in [k for k in cache if k and nxt[:len(k)] != k]:
            del cache[k]
        if progress is not None:
            progress(done, len(layouts))
    return out


def _worker(args):
    layouts, task, user, seed = args
    return evaluate_tree(layouts, task, user, seed)


def evaluate_tree_parallel(layouts: Iterable[tuple[int, ...]], task: str = "three",
                           user: str = "planner", seed: int = 0, workers: int | None = None,
                           progress: Callable[[int, int], None] | None = None,
                           cancel=None) -> dict[tuple[int, ...], TrialResult]:
    """``evaluate_tree`` split by first button over worker processes (default: all cores).

    The workers end with this process, however it ends (``studio.lifetime``).
    """
    layouts = [tuple(lay) for lay in layouts]
    plan = get_task(task).plan(seed)
    groups: dict[int, list] = defaultdict(list)
    for lay in layouts:
        groups[path_of(lay, plan)[0]].append(lay)
    workers = workers or os.cpu_count() or 1
    if workers <= 1 or len(groups) <= 1:
        return evaluate_tree(layouts, task, user, seed, progress, cancel)
    out: dict[tuple[int, ...], TrialResult] = {}
    jobs = [(g, task, user, seed) for g in groups.values()]
    with spawn_pool(workers) as pool:      # workers die with this process, leave Ctrl+C to it
        for res in pool.imap_unordered(_worker, jobs):
            out.update(res)
            if progress is not None:
                progress(len(out), len(layouts))
            if cancel is not None and cancel.is_set():
                pool.terminate()
                break
    return out


def all_three_button_layouts(n_cells: int = 18) -> list[tuple[int, int, int]]:
    """Every ordered layout of three distinct cells (18 * 17 * 16 = 4,896)."""
    return [(a, b, c) for a in range(n_cells) for b in range(n_cells) for c in range(n_cells)
            if len({a, b, c}) == 3]
