"""The cost map over a long task: what pressing one button in a cell, over and over for the
design's task length, leaves a person with (``costmap --effort endurance|strength-left``).

Each cell is a long task of its own (``long_costmap_task``): one button of the chosen size
in that cell, pressed again and again for the design's ``minutes`` with the task's
``rest_s`` between presses and its breaks, under fatigue acting (the design's fatigue
model, ``--fatigue``), in the fast scheme as every long task, with the design task's
press time limit. What the cell holds is that task's endurance summary
(``evaluation.summarize_endurance``): endurance (null when the arm lasts the task) and
strength left at the end per region with the weakest muscle, beside the keys of the
one-press map (``effort_mean``: F over the whole task, ``success_rate``: trials that made
every press, ``time_s``: mean seconds per press).

With several people, every distinct body's map on the same seeds, and the population's,
whose cell is the person who fares worst there by the chosen figure, as ``check`` budgets
it (the least endurance, a lasted task counting as its length; the least strength left in
the weakest region). A cell anyone cannot reach is unreachable for the population.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Callable

import numpy as np

from studio.design.design import Design
from studio.design.task import Task, costmap_task
from studio.evaluate.batches import stream_trials
from studio.evaluate.endurance_words import (
    ENDURANCE_UNIT,
    STRENGTH_UNIT,
    minutes_text,
    task_words,
)
from studio.evaluate.evaluation import (
    CellCost,
    check_long_effort,
    check_trials,
    summarize_endurance,
)
from studio.evaluate.population import PersonCostmap, body_of, distinct_bodies
from studio.evaluate.tasks import TaskCancelled, TrialSpec
from studio.evaluate.trial import TrialResult

REGIONS = ("shoulder", "elbow", "wrist")
#: What each figure is, with its unit and which way is better (text, PNG title, colour bar).
FIGURE_WORDS = {"endurance": f"endurance ({ENDURANCE_UNIT})",
                "strength-left": f"strength left at the end, the weakest region "
                                 f"({STRENGTH_UNIT})"}


def long_costmap_task(design: Design, button: str | int | None = None) -> Task:
    """The cost map's task over the design's long task: ``costmap_task``'s button (its size;
    default the most pressed), pressed over and over for the task's minutes with its rest
    between presses, its breaks, fatigue model and press time limit."""
    long = Task.of(design)
    return replace(costmap_task(design, button), rest_s=long.rest_s,
                   timeout_s=long.timeout_s, minutes=long.minutes,
                   break_every_s=long.break_every_s, break_s=long.break_s,
                   fatigue=long.fatigue, scheme=long.scheme)


def check_long_costmap(design: Design, effort_model: str,
                       button: str | int | None = None) -> Task:
    """The long cost map's task, or LayoutError in one line (``evaluate``'s check) where the
    design has no long task and fatigue does not act."""
    task = long_costmap_task(design, button)
    check_long_effort(task, effort_model)
    return task


@dataclass(frozen=True)
class EnduranceCell(CellCost):
    """A cell of the long cost map (``CellCost``'s keys first). endurance_s: median seconds
    until the arm gave out (None: lasted the task, or unreachable); lasted: at least half
    the trials lasted (None: unreachable); strength_left: {shoulder, elbow, wrist, weakest,
    weakest_muscle} fractions of maximum at the end (None: unreachable); duration_s: the
    task's simulated length; presses: mean presses made; person: whose cell it is (the
    population's: the person who fares worst there)."""

    endurance_s: float | None = None
    lasted: bool | None = None
    strength_left: dict | None = None
    duration_s: float | None = None
    presses: float = 0.0
    person: str = ""
    task_minutes: float = 0.0

    @property
    def reached(self) -> bool:
        return self.strength_left is not None

    def minutes(self) -> float | None:
        """Minutes the arm lasted (the task's length when it lasted)."""
        if not self.reached:
            return None
        return self.task_minutes if self.endurance_s is None else self.endurance_s / 60.0

    def weakest_region(self) -> tuple[str, float] | None:
        if not self.reached:
            return None
        r = min(REGIONS, key=lambda k: self.strength_left[k])
        return r, float(self.strength_left[r])

    def value(self, effort_model: str) -> float | None:
        """The figure mapped: endurance in minutes, or strength left in percent of maximum
        (the weakest region); None where no press was made."""
        if not self.reached:
            return None
        if effort_model == "endurance":
            return self.minutes()
        return 100.0 * self.weakest_region()[1]

    def rank(self, effort_model: str) -> tuple[float, float]:
        """Lower fares worse: the figure (an arm that lasts outlasts any that gave out),
        then strength left in the weakest region."""
        if effort_model == "endurance":
            return (np.inf if self.endurance_s is None else self.endurance_s,
                    self.weakest_region()[1])
        return (self.value(effort_model), self.weakest_region()[1])

    def words(self, effort_model: str, lines: bool = False) -> str:
        """'more than the task', '0.42 min = 25.2 s', or '84% shoulder (SUBSC 51%)';
        ``lines``: short lines for a figure's cell."""
        if not self.reached:
            return "unreachable"
        if effort_model == "endurance":
            if self.endurance_s is None:
                return "more than\nthe task" if lines else "more than the task"
            return f"{self.endurance_s / 60:.2f} min" if lines else minutes_text(self.endurance_s)
        region, left = self.weakest_region()
        muscle = f"{self.strength_left['weakest_muscle']} {self.strength_left['weakest']:.0%}"
        return (f"{left:.0%} {region}\n{muscle}" if lines
                else f"{left:.0%} {region} ({muscle})")


def endurance_cell(cell: int, task: Task, results: list[TrialResult],
                   person: str = "") -> EnduranceCell:
    """A long cost-map cell from its trials; unreachable where no trial made a press."""
    pressed = [r for r in results if any(r.pressed)]
    success = float(np.mean([r.success for r in results]))
    if not pressed:
        return EnduranceCell(cell, None, success, None, person=person)
    e = summarize_endurance(task, results)
    times = [t for r in pressed for t, ok in zip(r.times, r.pressed) if ok]
    return EnduranceCell(
        cell, float(np.mean([r.effort_of("3cc-r") for r in pressed])), success,
        float(np.mean(times)) if times else None, endurance_s=e["endurance_s"],
        lasted=e["endurance_s"] is None, strength_left=e["strength_left"],
        duration_s=e["duration_s"], presses=e["presses"], person=person,
        task_minutes=task.minutes)


@dataclass(frozen=True)
class PersonEnduranceMap(PersonCostmap):
    """One person's long cost map (its cells are ``EnduranceCell``; an unreachable one has
    no effort, as in ``PersonCostmap``)."""

    def to_json(self) -> dict:
        return {"name": self.person.name, "share": self.share,
                "unreachable": list(self.unreachable),
                "cells": [asdict(c) for c in self.cells]}


@dataclass(frozen=True)
class EnduranceMap:
    """Every person's long cost map and the population's (the person who fares worst per
    cell by ``effort_model``)."""

    task: Task
    effort_model: str
    people: tuple[PersonEnduranceMap, ...]

    @property
    def cells(self) -> tuple[EnduranceCell, ...]:
        if len(self.people) == 1:
            return self.people[0].cells
        out = []
        for k in range(len(self.people[0].cells)):
            cs = [p.cells[k] for p in self.people]
            if not all(c.reached for c in cs):
                out.append(EnduranceCell(k, None, min(c.success_rate for c in cs), None,
                                         person=next(c.person for c in cs if not c.reached)))
                continue
            out.append(min(cs, key=lambda c: c.rank(self.effort_model)))
        return tuple(out)

    def summary_json(self) -> dict:
        """``population`` (what its cells are) and ``people`` for ``costmap --json``."""
        return {"population": "the person who fares worst in each cell",
                "people": [p.to_json() for p in self.people]}


def endurance_map(design: Design, effort_model: str = "endurance", user: str = "planner",
                  trials: int = 1, seed: int = 0, button: str | int | None = None,
                  progress: Callable[[int, int], None] | None = None, *, executor=None,
                  cancel=None) -> EnduranceMap:
    """The long cost map of every distinct body of ``design`` (same seeds for each), every
    cell of every body in one batch on ``executor`` (None: this process). progress(done,
    total) counts cells over the distinct bodies. A cancel raises ``TaskCancelled``."""
    trials = check_trials(trials)
    task = check_long_costmap(design, effort_model, button)
    bodies = distinct_bodies(design)
    n = task.canvas.n_cells
    seeds = [seed + k for k in range(trials)]
    specs = [TrialSpec.of(task, user, design.people[i]) for i in bodies]
    requests = [((cell,), seeds, sp) for sp in specs for cell in range(n)]
    maps: list[list[EnduranceCell]] = [[] for _ in bodies]
    for done in stream_trials(None, requests, executor, cancel=cancel):
        who, cell = divmod(done.index, n)
        maps[who].append(endurance_cell(cell, task, done.results))
        if progress:
            progress(done.index + 1, len(requests))
    if any(len(m) < n for m in maps):
        raise TaskCancelled()
    by_body = {body_of(design.people[i]): m for i, m in zip(bodies, maps)}
    return EnduranceMap(task, effort_model, tuple(
        PersonEnduranceMap(p, s, tuple(replace(c, person=p.name) for c in by_body[body_of(p)]))
        for p, s in zip(design.people, design.shares)))


def task_phrase(task: Task) -> str:
    """'over and over for the 0.5-minute task (0.3 s rest between presses, a 30 s break
    every 3 min; acting fatigue, fast scheme)', or 'once from rest (acting fatigue)'."""
    if not task.is_long:
        return f"once from rest ({task.fatigue} fatigue)"
    rest = f"{task.rest_s:g} s rest between presses"
    if task.break_every_s > 0 and task.break_s > 0:
        rest += f", a {task.break_s:g} s break every {task.break_every_s / 60:g} min"
    return (f"over and over for {task_words({'minutes': task.minutes})} ({rest}; "
            f"{task.fatigue} fatigue, {task.scheme} scheme)")
