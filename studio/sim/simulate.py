"""Forward simulation of a simulated user pressing a layout's buttons.

A rollout is a chain of segments, one per step of the task's plan: a button
transition (the button appears, the controller drives the 32 muscles every control
step, 50 ms, and the segment ends when the tip touches the button's square on the
canvas, see ``studio.sim.press``, or when the task's timeout runs out), or a rest
(the controller lowers the arm, then it is held still at the rest posture, at the
rest posture's static activations, for ``rest_s`` seconds while 3CC-r recovers).
Every segment draws its noise from its own generators, seeded by (trial seed,
segment index), so a rollout that shares a prefix with another can resume from a
saved state and give exactly the numbers a full rollout gives.

Physics first, fatigue after: 3CC-r never acts back on the muscles or the controller,
so segments are simulated without it and ``with_fatigue`` runs 3CC-r once over the
trial's activations. A rest's hold ends in the trial's start state (posture,
activations, controller), so what follows a rest depends only on the cells of its
block (the steps up to the next rest) and its segment indices: ``run_rollout`` can
reuse a block simulated for another layout (``blocks``) and the prefix tree shares
blocks as well as prefixes.

Long tasks and fatigue acting (``run_long``, reported as ``studio.sim.endurance``): the
sequences repeat for minutes and 3CC-r is stepped with the physics, bounding each
muscle's excitation by its residual capacity (``Acting``); nothing is shared then.
"""

from __future__ import annotations

import math
from collections.abc import Callable, MutableMapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, Sequence

import mujoco
import numpy as np

from studio.design.geometry import Layout
from studio.design.task import CONTROL_DT, FAIL_PENALTY, Step, Task
from studio.sim import fatigue
from studio.sim.endurance import (
    BOUND_TOL,
    COURSE_DT,
    REPLAYS,
    Endurance,
    fatigue_params,
    gave_out,
    strength_left,
)
from studio.sim.press import touches
from studio.sim.scene import CanvasFrame, Scene

AIM_STREAM = 7     # a segment's generator for where the user aims (its noise stream is 0)


@dataclass(frozen=True)
class Target:
    """What a segment asks the user to reach.

    position: world point to reach (metres): the point of the button the user aims at,
    or the controller tip at the rest posture for a rest. size: the button's side
    (metres; None for a rest). frame: the canvas plane. hold_s: a rest's seconds.
    """

    position: np.ndarray
    size: float | None = None
    frame: CanvasFrame | None = None
    hold_s: float = 0.0

    @property
    def is_rest(self) -> bool:
        return self.size is None


class Controller(Protocol):
    """What drives the muscles. State is passed explicitly so it can be saved and resumed."""

    name: str

    def identity(self) -> dict:
        """What makes this controller behave as it does: its parameters, policy file hash,
        flags (plain data or frozen dataclasses). Part of every stored trial's key."""

    def initial(self, scene: Scene, data: mujoco.MjData) -> tuple[Any, np.ndarray]:
        """Put ``data`` in the start posture; return (controller state, muscle activations)."""

    def start(self, scene: Scene, data: mujoco.MjData, state: Any, target: Target,
              rng: np.random.Generator) -> tuple[Any, np.ndarray]:
        """A new target appeared (a button, or a rest). Returns (state, the world point the
        user aims at); ``rng`` draws the aim (its own stream, not the motor noise's)."""

    def act(self, scene: Scene, data: mujoco.MjData, state: Any,
            rng: np.random.Generator, capacity: np.ndarray | None = None
            ) -> tuple[np.ndarray, Any]:
        """Excitations in [0, 1] for the 32 muscles, called after ``mj_step1``. ``capacity``:
        with fatigue acting, each muscle's residual capacity 1 - MF (fraction of MVC), which
        the simulation bounds the excitations by; None otherwise."""

    def rested(self, state: Any) -> bool:
        """During a rest: has the arm been lowered (the hold that follows is not the
        controller's: the simulation holds the arm still at the start posture)?"""

    def settled(self, state: Any) -> bool:
        """After a press: is the movement that made it over (the next may start)?"""


@dataclass
class Segment:
    """One button transition or rest (button and cell -1), sampled every control step."""

    button: int
    cell: int
    pressed: bool             # the press happened (True for a rest, which asks none)
    activation: np.ndarray    # (n, 32) muscle activation after the step = 3CC-r target load
    excitation: np.ndarray    # (n, 32) controls sent to the muscles
    qpos: np.ndarray          # (n, nq) joint angles (radians)
    tip: np.ndarray           # (n, 3) controller tip (world, metres)
    shoulder_load: np.ndarray  # (n,) mean relative force of the 15 shoulder muscles
    c_eff: np.ndarray | None = None   # (n,) 3CC-r effort cost per step (``with_fatigue``)
    MF: np.ndarray | None = None      # (n, 32) fatigued fraction per muscle (``with_fatigue``)
    MA: np.ndarray | None = None      # (n, 32) active fraction per muscle (``with_fatigue``)

    @property
    def steps(self) -> int:
        return len(self.activation)

    @property
    def effort(self) -> float:
        if self.c_eff is None:
            raise ValueError("a physics-only segment has no effort yet: run with_fatigue")
        return float(self.c_eff.sum())

    @property
    def is_rest(self) -> bool:
        return self.button < 0

    @property
    def penalized_effort(self) -> float:
        """F_i of this transition: its effort, plus FAIL_PENALTY if the button was not pressed."""
        return self.effort + (0.0 if self.pressed else FAIL_PENALTY)


@dataclass
class SimState:
    """Everything physical needed to resume a rollout between segments (3CC-r is not:
    ``with_fatigue`` runs it afterwards)."""

    data: mujoco.MjData
    controller: Any
    segment: int


@dataclass
class Rollout:
    """A whole trial: the segments of one layout, task plan and seed (rests included)."""

    layout: Layout
    task: str
    sequence: tuple[int, ...]          # the presses asked for, in order
    seed: int
    user: str
    segments: list[Segment] = field(default_factory=list)
    dt: float = CONTROL_DT
    endurance: Any = None              # a long task's ``long_task.Endurance`` (None otherwise)

    @property
    def presses(self) -> list[Segment]:
        """The button transitions (rests left out)."""
        return [s for s in self.segments if not s.is_rest]

    @property
    def success(self) -> bool:
        p = self.presses
        return len(p) == len(self.sequence) and all(s.pressed for s in p)

    @property
    def transition_efforts(self) -> np.ndarray:
        """F_i per transition, with the failure penalty added to a failed transition."""
        return np.array([s.penalized_effort for s in self.presses])

    @property
    def rest_effort(self) -> float:
        """Effort of the rests between sequences (lowering the arm and holding it)."""
        return float(sum(s.effort for s in self.segments if s.is_rest))

    @property
    def effort(self) -> float:
        """F = sum of C_eff over the trial: the F_i (with FAIL_PENALTY) plus the rests."""
        return float(self.transition_efforts.sum()) + self.rest_effort

    @property
    def completion_time(self) -> float:
        """Seconds from the first button's appearance to the last press (or the failure)."""
        return sum(s.steps for s in self.segments) * self.dt

    def series(self, name: str) -> np.ndarray:
        """A per-step series concatenated over segments (e.g. 'c_eff', 'activation', 'tip')."""
        return np.concatenate([getattr(s, name) for s in self.segments])

    @property
    def press_steps(self) -> list[int]:
        """Index (into the concatenated series) of the step at which each press happened."""
        out, n = [], 0
        for s in self.segments:
            n += s.steps
            if s.pressed and not s.is_rest:
                out.append(n - 1)
        return out


def initial_state(scene: Scene, controller: Controller) -> SimState:
    """Rest posture, activations at the rest posture's static solution: a trial's start,
    and where a rest's hold leaves the arm."""
    data = scene.make_data()
    cstate, act = controller.initial(scene, data)
    data.act[scene.muscle_ids] = act
    mujoco.mj_forward(scene.model, data)
    return SimState(data, cstate, 0)


def initial_fatigue(scene: Scene, state: SimState) -> fatigue.FatigueState:
    """Fresh muscles holding ``state``'s activations (a trial starts with them)."""
    return fatigue.fresh_state(state.data.act[scene.muscle_ids])


def copy_state(scene: Scene, state: SimState, segment: int | None = None,
               into: SimState | None = None) -> SimState:
    """A copy of ``state`` (``into``: an existing one to overwrite, which saves allocating)."""
    if into is None:
        into = SimState(mujoco.MjData(scene.model), None, 0)
    mujoco.mj_copyData(into.data, scene.model, state.data)
    into.controller = state.controller
    into.segment = state.segment if segment is None else segment
    return into


def frame_skip(scene: Scene) -> int:
    """Physics steps per control step (25 at the 2 ms timestep)."""
    return int(round(CONTROL_DT / scene.model.opt.timestep))


def physics_step(scene: Scene, data: mujoco.MjData, excitation: np.ndarray,
                 nstep: int) -> None:
    """The rest of one 50 ms control step, after ``mj_step1`` and the controller's ``act``:
    sends ``excitation`` (32 values in [0, 1]) to the muscles, finishes the physics step
    and takes the other ``nstep - 1`` (``frame_skip``)."""
    m = scene.model
    data.ctrl[scene.muscle_ids] = excitation
    mujoco.mj_step2(m, data)
    mujoco.mj_step(m, data, nstep=nstep - 1)


def control_step(scene: Scene, data: mujoco.MjData, excitation: np.ndarray,
                 fstate: fatigue.FatigueState, nstep: int) -> tuple[fatigue.FatigueState, float]:
    """``physics_step``, then 3CC-r advanced with the activations as target load.

    Returns (fatigue state, C_eff of this step). The motion agent's env steps through
    here; the core's rollouts take the same ``physics_step`` and run 3CC-r over the
    same activations afterwards (``with_fatigue``), value for value the same.
    """
    physics_step(scene, data, excitation, nstep)
    return fatigue.step(fstate, data.act[scene.muscle_ids], CONTROL_DT)


@dataclass
class Acting:
    """3CC-r stepped with the physics, acting on the arm: each control step, every muscle's
    excitation is bounded by its residual capacity 1 - MF (the motor units not fatigued;
    fractions of MVC), which the controller is told, and 3CC-r advances with the
    activation after the step as its target load. state: the compartments (32,);
    params: the rates (per muscle where they differ)."""

    state: fatigue.FatigueState
    params: fatigue.ThreeCCrParams

    @property
    def capacity(self) -> np.ndarray:
        return 1.0 - self.state.MF

    def advance(self, TL: np.ndarray) -> float:
        """One control step of 3CC-r with target load ``TL``; returns its C_eff."""
        self.state, c = fatigue.step(self.state, TL, CONTROL_DT, self.params)
        return float(c)


def step_target(scene: Scene, layout: Layout, task: Task, step: Step,
                rest_tip: np.ndarray) -> tuple[Target, int]:
    """The Target of one step of the plan, and the cell it asks for (-1 for a rest)."""
    if step.is_rest:
        return Target(np.asarray(rest_tip, dtype=float), hold_s=step.rest_s), -1
    cell = layout.cells[step.button]
    return (Target(scene.cell_world(cell), float(task.button_sizes[step.button]), scene.frame),
            cell)


@dataclass(frozen=True)
class Home:
    """The rest posture a rest lowers the arm to, and the state its hold leaves.

    state: the trial's start state (never advanced; copied). tip: the controller tip
    there (world, metres). load: the shoulder load there (fraction of maximum force).
    """

    state: SimState
    tip: np.ndarray
    load: float


def home_of(scene: Scene, controller: Controller) -> Home:
    """The trial's start state (``initial_state``) with its tip and shoulder load."""
    state = initial_state(scene, controller)
    d, shoulder = state.data, scene.shoulder_muscle_ids
    load = float(np.mean(np.abs(d.actuator_force[shoulder]) / scene.max_force[shoulder]))
    return Home(state, d.site_xpos[scene.tip_site].copy(), load)


def run_segment(scene: Scene, controller: Controller, state: SimState, layout: Layout,
                task: Task, step: Step | int, seed: int, home: Home | None = None,
                acting: Acting | None = None) -> Segment:
    """Advance ``state`` in place through one step of the plan (a button, or a rest).

    A press segment ends at the press or after ``task.timeout_s``. A rest lasts until
    the controller has lowered the arm (at most 60 s), then holds it still at ``home``
    (default ``home_of``) for ``rest_s`` seconds: the state becomes ``home.state``'s.
    Without ``acting`` the segment is physics only (``with_fatigue`` adds 3CC-r); with
    it, 3CC-r advances every step and bounds the excitations (``Acting``), and the
    segment carries its C_eff and MF.
    """
    step = Step(step) if isinstance(step, (int, np.integer)) else step
    if step.is_rest and home is None:
        home = home_of(scene, controller)
    m, d = scene.model, state.data
    nstep = frame_skip(scene)
    target, cell = step_target(scene, layout, task, step,
                               home.tip if step.is_rest else scene.tip(d))
    scene.show_buttons(d, layout, only=None if task.show_all or step.is_rest else step.button)
    scene.show_target(d, target.position if task.show_all and not step.is_rest else None)
    rng = np.random.default_rng([seed, state.segment])
    aim_rng = np.random.default_rng([seed, state.segment, AIM_STREAM])
    cstate, _aim = controller.start(scene, d, state.controller, target, aim_rng)
    seconds = task.timeout_s if not step.is_rest else 60.0
    max_steps = int(round(seconds / CONTROL_DT))
    n_hold = int(round(step.rest_s / CONTROL_DT)) if step.is_rest else 0
    n_mus = len(scene.muscle_ids)
    act = np.empty((max_steps + n_hold, n_mus))
    exc = np.empty((max_steps + n_hold, n_mus))
    qpos = np.empty((max_steps + n_hold, m.nq))
    tip = np.empty((max_steps + n_hold, 3))
    load = np.empty(max_steps + n_hold)
    shoulder = scene.shoulder_muscle_ids
    f0 = scene.max_force[shoulder]
    uv = task.canvas.cell_uv(cell) if not step.is_rest else None
    previous = scene.tip(d)
    pressed = False     # a press ends the segment once the movement that made it is over
    c_eff = np.empty(max_steps + n_hold) if acting is not None else None
    mf = np.empty((max_steps + n_hold, n_mus)) if acting is not None else None
    ma = np.empty((max_steps + n_hold, n_mus)) if acting is not None else None
    n = 0
    while n < max_steps:
        mujoco.mj_step1(m, d)
        if acting is None:
            u, cstate = controller.act(scene, d, cstate, rng)
        else:
            cap = acting.capacity
            u, cstate = controller.act(scene, d, cstate, rng, capacity=cap)
            u = np.minimum(u, cap)
        physics_step(scene, d, u, nstep)
        act[n], exc[n], qpos[n] = d.act[scene.muscle_ids], u, d.qpos
        if acting is not None:
            c_eff[n] = acting.advance(act[n])
            mf[n], ma[n] = acting.state.MF, acting.state.MA
        tip[n] = d.site_xpos[scene.tip_site]
        load[n] = np.mean(np.abs(d.actuator_force[shoulder]) / f0)
        n += 1
        if step.is_rest:
            if controller.rested(cstate):
                break
        elif pressed or touches(scene.frame, uv, target.size, task.press_depth,
                                task.press_behind, tip[n - 1], previous):
            pressed = True
            if controller.settled(cstate):
                break
        previous = tip[n - 1]
    if step.is_rest:           # the hold: still at the start posture, 3CC-r recovers
        mujoco.mj_copyData(d, m, home.state.data)
        cstate = home.state.controller
        hold = slice(n, n + n_hold)
        act[hold] = exc[hold] = d.act[scene.muscle_ids]
        qpos[hold], tip[hold], load[hold] = d.qpos, home.tip, home.load
        if acting is not None:
            rest_load = d.act[scene.muscle_ids].copy()
            for k in range(n, n + n_hold):
                act[k] = np.minimum(rest_load, acting.capacity)
                c_eff[k] = acting.advance(act[k])
                mf[k], ma[k] = acting.state.MF, acting.state.MA
        n += n_hold
    state.controller = cstate
    state.segment += 1
    return Segment(-1 if step.is_rest else step.button, cell, pressed or step.is_rest,
                   act[:n].copy(), exc[:n].copy(), qpos[:n].copy(), tip[:n].copy(),
                   load[:n].copy(), None if c_eff is None else c_eff[:n].copy(),
                   None if mf is None else mf[:n].copy(), None if ma is None else ma[:n].copy())


def with_fatigue(trials: Sequence[list[Segment]], state0: fatigue.FatigueState) -> list[list[Segment]]:
    """Each trial's segments with 3CC-r run over their activations from ``state0``: new
    Segments with ``c_eff``, ``MF`` and ``MA`` (the given ones are left as they are). All
    trials go through one 3CC-r run (``fatigue.step`` broadcasts over them, a shorter
    trial padded with zero load after its end); one trial is a batch of one."""
    lengths = [sum(s.steps for s in segs) for segs in trials]
    n_mus = state0.MA.shape[-1]
    TL = np.zeros((max(lengths, default=0), len(trials), n_mus))
    for i, segs in enumerate(trials):
        if segs:
            TL[:lengths[i], i] = np.concatenate([s.activation for s in segs])
    start = fatigue.FatigueState(*(np.repeat(x[None], len(trials), axis=0) for x in state0))
    trace = fatigue.run(TL, CONTROL_DT, start)
    out = []
    for i, segs in enumerate(trials):
        rows, k = [], 0
        for s in segs:
            rows.append(replace(s, c_eff=trace.c_eff[k:k + s.steps, i].copy(),
                                MF=trace.MF[k:k + s.steps, i].copy(),
                                MA=trace.MA[k:k + s.steps, i].copy()))
            k += s.steps
        out.append(rows)
    return out


def blocks_of(plan: tuple[Step, ...]) -> list[tuple[int, int]]:
    """(first, end) step indices of each block of ``plan``: the steps up to and including
    a rest, or to the plan's end. A block after a rest starts from the start state."""
    out, first = [], 0
    for j, step in enumerate(plan):
        if step.is_rest:
            out.append((first, j + 1))
            first = j + 1
    if first < len(plan):
        out.append((first, len(plan)))
    return out


def path_of(cells: tuple[int, ...], plan: tuple[Step, ...]) -> tuple[int, ...]:
    """The cell of each step of ``plan`` on a layout's ``cells`` (-1 for a rest)."""
    return tuple(-1 if step.is_rest else cells[step.button] for step in plan)


#: Simulated blocks by (first step index, cells of the block's steps): see ``run_rollout``.
Blocks = MutableMapping[tuple[int, tuple[int, ...]], list[Segment]]


class Stopped(Exception):
    """``run_rollout`` was asked to stop (its ``should_stop``) before the trial's end."""


def run_rollout(scene: Scene, controller: Controller, layout: Layout, task: Task,
                seed: int, blocks: Blocks | None = None,
                should_stop: Callable[[], bool] | None = None) -> Rollout:
    """One trial from rest with fresh muscles; stops at the first failed press.

    ``blocks``: simulated blocks of earlier trials of this scene, controller, task and
    seed; a block found there is not simulated again, one simulated here is added (the
    numbers are exactly those without it). ``should_stop``: asked before each simulated
    segment; True raises ``Stopped`` (blocks finished by then stay in ``blocks``).
    """
    if task.is_long or task.acting:
        return run_long(scene, controller, layout, task, seed)
    task.check(layout)
    plan = task.plan(seed)
    rollout = Rollout(layout, task.name, tuple(s.button for s in plan if not s.is_rest), seed,
                      controller.name)
    home = home_of(scene, controller)
    path = path_of(layout.cells, plan)
    segments: list[Segment] = []
    for first, end in blocks_of(plan):
        key = (first, path[first:end])
        block = blocks.get(key) if blocks is not None else None
        if block is None:
            state = copy_state(scene, home.state, segment=first)
            block = []
            for step in plan[first:end]:
                if should_stop is not None and should_stop():
                    raise Stopped(f"stopped before step {len(segments) + len(block)} of "
                                  f"{len(plan)}")
                block.append(run_segment(scene, controller, state, layout, task, step, seed,
                                         home))
                if not block[-1].pressed:
                    break
            if blocks is not None:
                blocks[key] = block
        segments.extend(block)
        if not block[-1].pressed:
            break
    rollout.segments = with_fatigue([segments], initial_fatigue(scene, home.state))[0]
    return rollout


# -- long tasks and fatigue acting (see studio.sim.endurance) ------------------------------

def fatigue_failed(scene: Scene, controller: Controller, before, layout: Layout, task: Task,
                   step: Step, seed: int, home) -> bool:
    """Did fatigue make this press fail? The same press from the same state (``before``,
    a copy: the same segment index, so the same noise) with no capacity bound: if it is
    made then, the bounds were what stopped the arm (endurance); if it fails too, the
    movement failed for another reason (a button out of reach, a collision)."""
    return run_segment(scene, controller, before, layout, task, step, seed, home).pressed


@dataclass
class _Unit:
    """A simulated rest or sequence of a long task, kept for the fast scheme: its segments
    and the physical state after it (never changed: copied from)."""

    segments: list[Segment]
    end: SimState
    plays: int = 0


def _replayed(unit: _Unit, acting: Acting) -> list[Segment] | None:
    """``unit``'s movement again, with 3CC-r advanced over its activations from ``acting``'s
    state (which it advances): the segments, or None (``acting`` untouched) where an
    activation would come within BOUND_TOL of what is left of its muscle. Capacities act
    on the planner only through the bounds, so while no bound binds the movement is the one
    the physics would make again (its noise draw played again); where one binds, the
    movement changes and the press may fail: it is simulated again."""
    state, out = acting.state, []
    for seg in unit.segments:
        trace = fatigue.run(seg.activation, CONTROL_DT, state, acting.params)
        if np.any(seg.activation > 1.0 - trace.MF - BOUND_TOL):
            return None
        out.append(replace(seg, c_eff=trace.c_eff, MF=trace.MF, MA=trace.MA))
        state = trace.final
    acting.state = state
    return out


@dataclass(frozen=True)
class _Place:
    """Where a long task stands between two of its units (a rest or a sequence): all that
    going back there takes. k: sequences begun; rest_s: the rest before sequence k (0:
    none); state: the physical state (a copy, never changed); n_segments, n_course: how
    many segments and samples of strength left were recorded by then."""

    k: int
    rest_s: float
    elapsed: float
    next_break: float
    next_sample: float
    fatigue: fatigue.FatigueState
    state: SimState
    n_segments: int
    n_course: int


def run_long(scene: Scene, controller: Controller, layout: Layout, task: Task,
             seed: int, scheme: str | None = None, replays: int = REPLAYS) -> Rollout:
    """One trial of a long task (or of a trial with fatigue acting): every rest and sequence
    simulated with 3CC-r stepped inline (see ``studio.sim.endurance``), or, with the
    ``fast`` scheme (``Task.scheme``, the default for long tasks), a rest or sequence already
    simulated is played again with 3CC-r advanced over its activations (``_replayed``), at
    most ``replays`` times in a row and while no activation comes within ``BOUND_TOL`` of
    what is left of its muscle: then it is simulated again, from the state, the capacities
    and with the noise of that point of the task. A press that fails for fatigue in the fast scheme, after
    its sequence was played again, sends the task back to where it was first played
    again since it was last simulated, and from there every unit is simulated until past
    the failed press, so endurance is found with the coupled simulation's resolution.
    ``Rollout.endurance`` says how it ended; ``Rollout.sequence`` lists the presses asked
    for up to the end."""
    task.check(layout)
    fast = task.is_long and (scheme or task.scheme) == "fast"
    home = home_of(scene, controller)
    acting = Acting(initial_fatigue(scene, home.state), fatigue_params(scene, task))
    state = copy_state(scene, home.state, segment=0)
    spare = copy_state(scene, home.state)      # the state before a press, for fatigue_failed
    sequences = task.ordered(seed)
    duration = task.duration_s
    segments: list[Segment] = []
    course: list[tuple[float, float, float, float]] = []
    units: dict[tuple, _Unit] = {}
    first_replay: dict[tuple, _Place] = {}     # where a unit was first played again
    coupled_until = -math.inf                   # no replays before this time (seconds)
    failed_at: float | None = None

    def sample(t: float, capacity: np.ndarray) -> None:
        s = strength_left(scene, capacity)
        course.append((t, s.shoulder, s.elbow, s.wrist))

    def simulated(steps: list[Step], start: float) -> tuple[list[Segment], float | None]:
        """``steps`` simulated from ``state``; stops at a failed press and says when it
        began if fatigue made it fail (seconds from the start of the task)."""
        out = []
        for step in steps:
            probe = task.acting and not step.is_rest
            if probe:
                copy_state(scene, state, into=spare)
            out.append(run_segment(scene, controller, state, layout, task, step, seed, home,
                                   acting))
            if not out[-1].pressed:
                if probe and fatigue_failed(scene, controller, spare, layout, task, step, seed,
                                            home):
                    return out, start + sum(x.steps for x in out[:-1]) * CONTROL_DT
                break
        return out, None

    sample(0.0, acting.capacity)
    place = _Place(0, 0.0, 0.0, task.break_every_s if task.break_every_s > 0 else math.inf,
                   COURSE_DT, acting.state, copy_state(scene, home.state), 0, 1)
    while True:
        if place.rest_s > 0:
            key = ("rest", (place.k - 1) % len(sequences), place.rest_s)
            steps = [Step(-1, place.rest_s)]
        else:
            key = ("sequence", place.k % len(sequences))
            steps = [Step(b) for b in sequences[place.k % len(sequences)]]
        segs = None
        if (fast and key in units and place.elapsed >= coupled_until
                and units[key].plays < replays):
            segs = _replayed(units[key], acting)
            if segs is not None:
                units[key].plays += 1
                first_replay.setdefault(key, place)
                end = units[key].end
        if segs is None:
            copy_state(scene, place.state, segment=len(segments), into=state)
            segs, fatigue_at = simulated(steps, place.elapsed)
            back = first_replay.get(key) if fatigue_at is not None else None
            if back is not None and place.elapsed >= coupled_until:
                # Fatigue stopped a press that was played again before: go back to where
                # it was first played again and simulate every unit until past this press.
                coupled_until = fatigue_at + CONTROL_DT * sum(s.steps for s in segs)
                acting.state = back.fatigue
                del segments[back.n_segments:], course[back.n_course:]
                first_replay.clear()
                place = back
                continue
            failed_at = fatigue_at
            end = copy_state(scene, state)
            if fast and all(x.pressed for x in segs):
                units[key] = _Unit(segs, end)
                first_replay.pop(key, None)
        elapsed, next_sample = place.elapsed, place.next_sample
        for seg in segs:
            segments.append(seg)
            start, elapsed = elapsed, elapsed + seg.steps * CONTROL_DT
            while elapsed >= next_sample:   # the capacities at that step of the segment
                at = int(round((next_sample - start) / CONTROL_DT)) - 1
                sample(next_sample, 1.0 - seg.MF[min(seg.steps - 1, max(0, at))])
                next_sample += COURSE_DT
        if not segs[-1].pressed:
            break
        k, rest, next_break = place.k, 0.0, place.next_break
        if key[0] == "sequence":
            k += 1
            if not task.is_long and k % len(sequences) == 0:
                break                                   # one pass of the sequences
            if task.is_long and elapsed >= duration:
                break
            rest = task.rest_s
            if elapsed >= next_break:
                rest = task.break_s
                while next_break <= elapsed:
                    next_break += task.break_every_s
        place = _Place(k, rest, elapsed, next_break, next_sample, acting.state, end,
                       len(segments), len(course))
    if course[-1][0] < elapsed:
        sample(elapsed, acting.capacity)
    failed = segments[-1] if not segments[-1].pressed else None
    out = gave_out(scene, failed) if failed_at is not None else ()
    endurance = Endurance(endurance_s=failed_at, gave_out=out,
                          strength_left=strength_left(scene, acting.capacity),
                          course=tuple(course), duration_s=elapsed)
    asked = tuple(s.button for s in segments if not s.is_rest)
    rollout = Rollout(layout, task.name, asked, seed, controller.name, segments)
    rollout.endurance = endurance
    return rollout
