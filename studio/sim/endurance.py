"""Endurance and strength left: how a long task, or one with fatigue acting, ends for the arm.

The simulation of such a task is ``studio.sim.simulate.run_long``; this module holds
what it reports.

A long task (``Task.minutes`` > 0) plays the trial's sequences over and over, in the
trial's seeded order, ``rest_s`` between any two, and a break of ``break_s`` seconds
after the sequence that passes each ``break_every_s`` (instead of that rest), until
``minutes`` have passed; the sequence running then is finished. 3CC-r runs with the
physics from fresh muscles and carries over the whole task (a rest's hold leaves the
arm in its start posture, not its muscles fresh).

With fatigue acting (``Task.fatigue == 'acting'``) each muscle's excitation is bounded
by its residual capacity 1 - MF at every control step (``simulate.Acting``) and the
rates are the joint-specific ones (``fatigue_sets.LONG_TASK_DEFAULT``); the planner's
static optimization is told the bounds, so its load moves to fresher muscles. When the
arm can no longer make the torques a press needs, the press is not made within the
task's timeout: the person has reached **endurance**, the task stops there, and
``Endurance`` records the time (seconds from the start to the beginning of the press
that failed) and the muscles that gave out (those held at their capacity bound for at
least half of that press's steps). Whether fatigue made the press fail is asked of the
simulation itself (``fatigue_failed``): the same press from the same state, unbounded;
a press that fails that way too (a button out of reach, a collision) is a failed
press, not endurance.
With ``--fatigue method`` (3CC-r as a cost only, the method's rates) nothing bounds
the muscles and the arm never gives out: endurance is None ("more than the task").

**Strength left** is each muscle's residual capacity 1 - MF (fraction of its maximum);
per region (shoulder, elbow, wrist: ``fatigue_sets.MUSCLE_REGION``) it is the mean over
the region's muscles weighted by their maximum forces, and the weakest muscle is the one
with the least. ``Endurance.course`` samples them every ``COURSE_DT`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from studio.design.task import Task
from studio.sim import fatigue
from studio.sim.body import MUSCLES
from studio.sim.fatigue_sets import LONG_TASK_DEFAULT, MUSCLE_REGION, REGIONS, params_for
from studio.sim.scene import Scene

COURSE_DT = 10.0          # seconds between samples of strength left over a long task
BOUND_TOL = 0.02          # a muscle within this of its capacity is held at its bound
GAVE_OUT_SHARE = 0.5      # ... for at least this share of the failed press: it gave out
#: The fast scheme plays a rest or sequence again while its bounds stay slack (every
#: activation more than BOUND_TOL below what is left of its muscle: ``simulate.run_long``)
#: ... at most this many times in a row: then it is simulated again, with the motor noise
#: of that point of the task. One noise draw's movement costs more or less than the average
#: one; played again too often, it carries its draw over minutes (``docs/endurance.md``).
REPLAYS = 2


@dataclass(frozen=True)
class StrengthLeft:
    """Residual capacity (fraction of maximum, 1 = fresh) per region and the weakest muscle."""

    shoulder: float
    elbow: float
    wrist: float
    weakest: float
    weakest_muscle: str

    def to_json(self) -> dict:
        return {"shoulder": self.shoulder, "elbow": self.elbow, "wrist": self.wrist,
                "weakest": self.weakest, "weakest_muscle": self.weakest_muscle}


@dataclass(frozen=True)
class Endurance:
    """How a long task ended for the arm.

    endurance_s: seconds from the start to the press that could not be made (None: the arm
    lasted the whole task). gave_out: the muscles that gave out then (bare names, e.g.
    'DELT1'). strength_left: at the end. course: (t seconds, shoulder, elbow, wrist) every
    COURSE_DT seconds and at the end. duration_s: seconds simulated.
    """

    endurance_s: float | None
    gave_out: tuple[str, ...]
    strength_left: StrengthLeft
    course: tuple[tuple[float, float, float, float], ...]
    duration_s: float


def acting_params() -> fatigue.ThreeCCrParams:
    """The joint-specific rates of fatigue acting (``LONG_TASK_DEFAULT``), per muscle in
    MUSCLES order: the same for either arm (a left arm's muscles are the right's, mirrored)."""
    return params_for(LONG_TASK_DEFAULT, MUSCLES)


def fatigue_params(scene: Scene, task: Task) -> fatigue.ThreeCCrParams:
    """The rates a task's trials use: the joint-specific set with fatigue acting, the
    method's otherwise."""
    return acting_params() if task.acting else params_for("method", MUSCLES)


def region_weights(scene: Scene) -> np.ndarray:
    """(32, 3): each muscle's share of its region's summed maximum force (columns: REGIONS),
    so ``capacity @ region_weights(scene)`` is the strength left per region (the studio's
    per-step curves; ``strength_left`` gives the same at one moment)."""
    region = np.array([MUSCLE_REGION[n] for n in MUSCLES])
    w = np.stack([np.where(region == r, scene.max_force, 0.0) for r in REGIONS], axis=1)
    return w / w.sum(axis=0, keepdims=True)


def strength_left(scene: Scene, capacity: np.ndarray) -> StrengthLeft:
    """``StrengthLeft`` of residual capacities (32,) on ``scene``'s arm."""
    f = scene.max_force
    region = np.array([MUSCLE_REGION[n] for n in MUSCLES])
    means = {r: float(np.sum(capacity[region == r] * f[region == r]) / np.sum(f[region == r]))
             for r in REGIONS}
    k = int(np.argmin(capacity))
    return StrengthLeft(means["shoulder"], means["elbow"], means["wrist"], float(capacity[k]),
                        MUSCLES[k])


def gave_out(scene: Scene, seg) -> tuple[str, ...]:
    """The muscles of a press that failed for fatigue held at their capacity bound for at
    least GAVE_OUT_SHARE of its steps, most held first (at least the three most held)."""
    capacity = 1.0 - seg.MF
    held = np.mean(seg.activation >= capacity - BOUND_TOL, axis=0)
    order = np.argsort(-held, kind="stable")
    return tuple(MUSCLES[k] for i, k in enumerate(order) if held[k] >= GAVE_OUT_SHARE or i < 3)
