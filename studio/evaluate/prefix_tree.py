"""Many layouts at once: rollouts that share a prefix share its simulation.

Layouts (3, 7, 1) and (3, 7, 12) press the same first two buttons, and since
each segment's motor noise is seeded by (trial seed, segment index), the state
after "rest -> 3 -> 7" is identical in both. The prefix tree simulates every
distinct prefix once and resumes from a saved MjData copy, so every ordered
three-button layout (4,896) costs 18 + 306 + 4,896 segments instead of
3 x 4,896, and gives exactly the numbers of a full ``run_rollout``.

A rest's hold leaves the arm in the trial's start state, so a block (the steps
after a rest, up to the next one) is shared by every layout that puts its buttons
in the same cells, whatever came before: a prefix is keyed within its block
(``simulate.blocks_of``). The physics is simulated once per key; 3CC-r, which
carries fatigue over the whole trial, then runs over each layout's activations,
many layouts per call (``simulate.with_fatigue``, as for one rollout).
"""

from __future__ import annotations

from collections import Counter
from typing import Callable, Iterable

from studio.design.geometry import Layout
from studio.design.task import CONTROL_DT, get_task
from studio.evaluate.trial import TrialResult, segment_efforts, trial_from_segments, trial_of
from studio.sim import fatigue
from studio.sim.scene import Scene, scene_for
from studio.sim.simulate import (
    Segment,
    SimState,
    blocks_of,
    copy_state,
    home_of,
    initial_fatigue,
    path_of,
    run_rollout,
    run_segment,
    with_fatigue,
)
from studio.users import get_user

#: Layouts whose 3CC-r runs in one broadcast call.
FATIGUE_BATCH = 64


def _with_efforts(batch: list[tuple[tuple[int, ...], list[Segment]]],
                  state0: fatigue.FatigueState, dt: float) -> list[list]:
    """3CC-r over each layout's segments, all layouts in one run (``with_fatigue``): per
    layout, the (button, segment_efforts, pressed, steps) of each segment."""
    return [[(s.button, segment_efforts(s, dt), s.pressed, s.steps) for s in segs]
            for segs in with_fatigue([segs for _, segs in batch], state0)]


def evaluate_tree(layouts: Iterable[tuple[int, ...]], task="three", user: str = "planner",
                  seed: int = 0, progress: Callable[[int, int], None] | None = None,
                  cancel=None, scene: Scene | None = None) -> dict[tuple[int, ...], TrialResult]:
    """One trial (trial seed ``seed``) of every layout, sharing simulated prefixes.

    For a seed the task's plan (which button, in what order, where the rests are) is
    the same for every layout, so two layouts whose steps of a block ask for the same
    cells share those segments. ``cancel`` (anything with ``is_set()``) stops between
    layouts. ``scene``: the task's scene (default ``scene_for(task)``; a person's body).
    """
    t = get_task(task)
    scene = scene or scene_for(t)
    controller = get_user(user, scene)
    layouts = [tuple(lay) for lay in layouts]
    for lay in layouts:
        t.check(Layout(lay, t.canvas))
    if t.is_long or t.acting:       # fatigue carries over the task and acts: nothing to share
        out = {}
        for i, lay in enumerate(layouts):
            if cancel is not None and cancel.is_set():
                break
            out[lay] = trial_of(run_rollout(scene, controller, Layout(lay, t.canvas), t, seed))
            if progress is not None:
                progress(i + 1, len(layouts))
        return out
    plan = t.plan(seed)
    home = home_of(scene, controller)
    state0 = initial_fatigue(scene, home.state)
    first_of = [first for first, end in blocks_of(plan) for _ in range(first, end)]
    n_required = sum(1 for s in plan if not s.is_rest)
    dt = CONTROL_DT

    def keys_of(path: tuple[int, ...]) -> list[tuple[int, tuple[int, ...]]]:
        return [(first_of[j], path[first_of[j]:j + 1]) for j in range(len(plan))]

    # Visit layouts grouped by path; a key's segment (and the state after it) is kept
    # while a layout still to come needs it.
    paths = [path_of(lay, plan) for lay in layouts]
    order = sorted(range(len(layouts)), key=lambda i: paths[i])
    needed = Counter(k for p in paths for k in keys_of(p))
    segments: dict[tuple, Segment] = {}
    states: dict[tuple, SimState] = {}
    out: dict[tuple[int, ...], TrialResult] = {}
    pending: list[tuple[tuple[int, ...], list[Segment]]] = []

    def flush() -> None:
        for (lay, _), rows in zip(pending, _with_efforts(pending, state0, dt)):
            out[lay] = trial_from_segments(lay, seed, controller.name, rows, n_required, dt)
        pending.clear()
        if progress is not None:
            progress(len(out), len(layouts))

    for i in order:
        if cancel is not None and cancel.is_set():
            break
        lay, keys = layouts[i], keys_of(paths[i])
        layout = Layout(lay, t.canvas)
        segs: list[Segment] = []
        for j, key in enumerate(keys):
            if key not in segments:
                first = key[0]
                state = (copy_state(scene, home.state, segment=j) if j == first
                         else copy_state(scene, states[keys[j - 1]]))
                segments[key] = run_segment(scene, controller, state, layout, t, plan[j],
                                            seed, home)
                if j + 1 < len(plan) and first_of[j + 1] == first:   # a next step resumes it
                    states[key] = state
            segs.append(segments[key])
            if not segs[-1].pressed:      # a failed press: nothing more is simulated
                break
        pending.append((lay, segs))
        for key in keys:
            needed[key] -= 1
            if not needed[key]:
                segments.pop(key, None)
                states.pop(key, None)
        if len(pending) >= FATIGUE_BATCH:
            flush()
    if pending:
        flush()
    return out


def all_three_button_layouts(n_cells: int = 18) -> list[tuple[int, int, int]]:
    """Every ordered layout of three distinct cells (18 * 17 * 16 = 4,896)."""
    return [(a, b, c) for a in range(n_cells) for b in range(n_cells) for c in range(n_cells)
            if len({a, b, c}) == 3]
