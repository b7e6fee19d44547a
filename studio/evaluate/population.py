"""A layout for a whole population: every person of a design on the same seeds, reduced.

A design's ``[[people]]`` each press the buttons with their own body. Trial i of every
person uses trial seed ``seed + i`` (the same motor-noise draws and the same order of
sequences), so people are paired with each other as layouts are. Each person is one
batch of the executor layer (``studio.evaluate.batches``: the store read, the missing
trials of every person and layout run on one executor, written here); people with the
same body (everything but name and share) share one evaluation, since their trials are
the same trials. The numbers are those of ``evaluate`` / ``evaluate_cached`` /
``costmap`` with ``person=``, whichever executor ran them.

The population figure (DESIGN.md) is the objective over people:

========  ===================================================================
mean      share-weighted mean of each person's mean F (the default)
worst     the largest person's mean F (the worst-off person)
========  ===================================================================

``Population.reduced(objective)`` is the population as one ``Evaluation``: under
``mean`` every per-trial and per-button number is the share-weighted mean over people
(trial i: sum_p share_p F_p,i, so its mean is the figure); under ``worst`` it is the
worst-off person's evaluation. Success rates are always share-weighted.

Paired tests over layouts use the sample ``paired_sample``: one value per (body, seed)
block, person-major (the first body's trials, then the next body's), so block k of one
layout is the same person and seed as block k of another. People with the same body
contribute one block per seed, not one each (their trials are identical; counting them
twice would count the same observation twice). Rank tests weigh blocks equally, not by
share: they ask whether a layout is consistently more tiring across people and seeds.

Cost maps (``costmap_population``): each person's map, and the population's, whose cell
holds the objective over people only where every person reaches it; a cell anyone cannot
reach is unreachable for the population (``unreachable_for`` names who).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from typing import Callable, Iterator, Sequence

import numpy as np

from studio.design.design import Design, Person
from studio.design.geometry import Layout
from studio.design.objectives import OBJECTIVES
from studio.design.task import Task, get_task
from studio.errors import StudioError
from studio.evaluate.batches import run_trials, stream_trials
from studio.evaluate.evaluation import (
    ButtonEffort,
    CellCost,
    Evaluation,
    check_request,
    check_trials,
    costmap_people,
    design_ident,
    summarize_trials,
)
from studio.evaluate.tasks import TaskCancelled, TrialSpec
from studio.evaluate.trial import cost_sign
from studio.store import Store

DEFAULT_OBJECTIVE = OBJECTIVES[0]


class PopulationError(StudioError):
    """A population request that cannot run (an unknown objective)."""


def check_objective(objective: str) -> str:
    """``objective`` if it is one of OBJECTIVES, else PopulationError naming it."""
    if objective not in OBJECTIVES:
        raise PopulationError(f"--objective {objective!r} is not allowed; expected "
                              f"{' or '.join(OBJECTIVES)}")
    return objective


def body_of(person: Person) -> Person:
    """What makes a person's numbers: the person without name and share."""
    return replace(person, name="", share=1.0)


def distinct_bodies(design: Design) -> list[int]:
    """Indices of the first person of each distinct body, in the design's order."""
    seen: dict[Person, int] = {}
    for i, p in enumerate(design.people):
        seen.setdefault(body_of(p), i)
    return sorted(seen.values())


def _weighted(values: Sequence[float], weights: Sequence[float]) -> float:
    return float(np.dot(np.asarray(values, dtype=float), np.asarray(weights, dtype=float)))


@dataclass(frozen=True)
class PersonEvaluation:
    """One person's evaluation of one layout. share: normalized weight in the population."""

    person: Person
    share: float
    evaluation: Evaluation

    def to_json(self) -> dict:
        """``people`` entry of the JSON outputs (DESIGN.md: name, effort {mean, std}, success_rate)."""
        e = self.evaluation
        return {"name": self.person.name, "share": self.share,
                "effort": {"mean": e.mean, "std": e.std},
                "success_rate": e.success_rate, "completion_time_s": e.completion_time_s,
                "per_button": [{"button": b.button, "name": b.name, "cell": b.cell,
                                "mean": b.mean, "time_s": b.time_s} for b in e.per_button],
                **({"endurance": e.endurance} if e.endurance is not None else {})}


@dataclass(frozen=True)
class Population:
    """A layout evaluated for every person of a design, on the same trial seeds."""

    layout: tuple[int, ...]
    people: tuple[PersonEvaluation, ...]

    @classmethod
    def of(cls, design: Design, evaluations: Sequence[Evaluation]) -> "Population":
        """The population from one Evaluation per person (the design's order, same seeds)."""
        if len(evaluations) != len(design.people):
            raise PopulationError(f"{len(evaluations)} evaluations for {len(design.people)} "
                                  f"people of design {design.name!r}; expected one per person")
        return cls(evaluations[0].layout,
                   tuple(PersonEvaluation(p, s, e)
                         for p, s, e in zip(design.people, design.shares, evaluations)))

    @property
    def shares(self) -> tuple[float, ...]:
        return tuple(p.share for p in self.people)

    @property
    def per_trial(self) -> tuple[float, ...]:
        """Share-weighted F per trial (trial i of every person has the same seed)."""
        x = np.array([p.evaluation.per_trial for p in self.people])
        return tuple(float(v) for v in np.asarray(self.shares) @ x)

    @property
    def mean(self) -> float:
        """Share-weighted mean of each person's mean F."""
        return _weighted([p.evaluation.mean for p in self.people], self.shares)

    @property
    def worst(self) -> PersonEvaluation:
        """The worst-off person: the largest mean F (the first such person on a tie); for a
        measure where higher is better (endurance, strength left), the smallest."""
        return max(self.people,
                   key=lambda p: cost_sign(p.evaluation.effort_model) * p.evaluation.mean)

    @property
    def success_rate(self) -> float:
        """Share-weighted fraction of trials in which every button was pressed."""
        return _weighted([p.evaluation.success_rate for p in self.people], self.shares)

    def figure(self, objective: str = DEFAULT_OBJECTIVE) -> float:
        """The population figure: ``mean`` or ``worst`` (see the module docstring)."""
        check_objective(objective)
        return self.mean if objective == "mean" else self.worst.evaluation.mean

    @property
    def paired_sample(self) -> tuple[float, ...]:
        """F per (body, seed) block, person-major; people with the same body count once."""
        seen: set[Person] = set()
        out: list[float] = []
        for p in self.people:
            body = body_of(p.person)
            if body not in seen:
                seen.add(body)
                out.extend(p.evaluation.per_trial)
        return tuple(out)

    def _distinct(self) -> list[Evaluation]:
        seen: dict[int, Evaluation] = {}
        for p in self.people:
            seen.setdefault(id(p.evaluation), p.evaluation)
        return list(seen.values())

    def least_enduring(self) -> dict | None:
        """The endurance of the person whose arm gives out first (the one with the least
        shoulder strength left among those who last the task), with their name as
        ``person``; None when the trials have no endurance (not a long task)."""
        rows = [(p.person.name, p.evaluation.endurance) for p in self.people
                if p.evaluation.endurance is not None]
        if not rows:
            return None
        name, e = min(rows, key=lambda r: (np.inf if r[1]["endurance_s"] is None
                                           else r[1]["endurance_s"],
                                           r[1]["strength_left"]["shoulder"]))
        return {**e, "person": name}

    def reduced(self, objective: str = DEFAULT_OBJECTIVE) -> Evaluation:
        """The population as one Evaluation under ``objective`` (see the module docstring).

        store_hits counts every distinct evaluation behind it; wall_s is the longest of
        their wall times (they run in one batch, each carrying the batch's wall time, so
        their sum would count the batch once per distinct body)."""
        check_objective(objective)
        wall = max(e.wall_s for e in self._distinct())
        hits = sum(e.store_hits for e in self._distinct())
        evs = [p.evaluation for p in self.people]
        if len(evs) == 1 or objective == "worst":
            return replace(self.worst.evaluation if objective == "worst" else evs[0],
                           wall_s=wall, store_hits=hits)
        w = self.shares
        first = evs[0]
        buttons = []
        for i, b in enumerate(first.per_button):
            timed = [(e.per_button[i].time_s, s) for e, s in zip(evs, w)
                     if e.per_button[i].time_s is not None]
            time_s = (sum(t * s for t, s in timed) / sum(s for _, s in timed)) if timed else None
            buttons.append(ButtonEffort(b.button, b.cell,
                                        _weighted([e.per_button[i].mean for e in evs], w),
                                        time_s, b.name))
        return replace(first, per_trial=self.per_trial, per_button=tuple(buttons),
                       endurance=self.least_enduring(),
                       success_rate=self.success_rate,
                       press_rate=_weighted([e.press_rate for e in evs], w),
                       completion_time_s=_weighted([e.completion_time_s for e in evs], w),
                       rest_effort=_weighted([e.rest_effort for e in evs], w),
                       wall_s=wall, store_hits=hits)

    def summary_json(self, objective: str = DEFAULT_OBJECTIVE) -> dict:
        """What the JSON outputs carry beside the population figures: the objective, both
        figures, the worst-off person and ``people``."""
        w = self.worst
        return {"objective": check_objective(objective),
                "population": {"mean": self.mean, "worst": w.evaluation.mean,
                               "worst_person": w.person.name,
                               "success_rate": self.success_rate,
                               "figure": self.figure(objective)},
                "people": [p.to_json() for p in self.people]}

    def to_json(self, objective: str = DEFAULT_OBJECTIVE) -> dict:
        """``Evaluation.to_json`` of the population under ``objective``, plus ``summary_json``."""
        return {**self.reduced(objective).to_json(), **self.summary_json(objective)}


def evaluate_bodies(layouts: Sequence[Layout], task: Task | Design, people: Sequence[Person | None],
                    user: str = "planner", trials: int = 3, seed: int = 0,
                    effort_model: str = "3cc-r", store: Store | None = None,
                    progress: Callable[[int, int], None] | None = None, *, executor=None,
                    cancel=None) -> list[list[Evaluation]]:
    """Evaluations [person][layout] of checked ``layouts`` for each of ``people`` (None: the
    model as built), on trial seeds seed, seed + 1, ..., in one batch on ``executor``.

    store: read and write trials there (None: simulate every trial, store nothing).
    progress(done, total) counts trials over people and layouts, person-major. Each
    evaluation's wall_s is the batch's. A cancel raises ``TaskCancelled`` (what was
    simulated is in the store).
    """
    design = task if isinstance(task, Design) else None
    t = get_task(task)
    seeds = [seed + k for k in range(trials)]
    specs = [TrialSpec.of(t, user, p) for p in people]
    t0 = time.perf_counter()
    got = run_trials(None, [(lay.cells, seeds, sp) for sp in specs for lay in layouts],
                     executor, store, progress, cancel)
    if got.cancelled:
        raise TaskCancelled()
    wall = time.perf_counter() - t0
    n = len(layouts)
    return [[replace(summarize_trials(lay, t, got.results[k * n + j], seed, effort_model, wall,
                                      design_ident(design),
                                      design.button_names if design else ()),
                     store_hits=got.store_hits[k * n + j])
             for j, lay in enumerate(layouts)] for k in range(len(people))]


def evaluate_populations(layouts: Sequence[Layout | str | tuple], design: Design,
                         user: str = "planner", trials: int = 3, seed: int = 0,
                         effort_model: str = "3cc-r", store: Store | None = None,
                         progress: Callable[[int, int], None] | None = None, *, executor=None,
                         cancel=None) -> list[Population]:
    """``evaluate_population`` of each layout, every distinct body and layout in one batch
    on ``executor`` (None: this process). progress(done, total) counts trials."""
    trials = check_trials(trials)
    checked = [check_request(lay, design, trials, effort_model)[0] for lay in layouts]
    bodies = distinct_bodies(design)
    evs = evaluate_bodies(checked, design, [design.people[i] for i in bodies], user, trials,
                          seed, effort_model, store, progress, executor=executor, cancel=cancel)
    by_body = {body_of(design.people[i]): evs[k] for k, i in enumerate(bodies)}
    return [Population.of(design, [by_body[body_of(p)][j] for p in design.people])
            for j in range(len(checked))]


def stream_populations(layouts: Sequence[Sequence[int]], design: Design, user: str = "planner",
                       trials: int = 1, seed: int = 0, effort_model: str = "3cc-r",
                       store: Store | None = None, *, executor=None,
                       cancel=None) -> Iterator[tuple[int, Population]]:
    """(index, Population) of each of ``layouts`` (cells, already checked against the
    design), in the order asked, as soon as every distinct body's trials of it are back:
    every body and layout in one batch on ``executor`` (None: this process). A cancel ends
    the stream early (no error; what was simulated is in the store)."""
    t = get_task(design)
    seeds = [seed + k for k in range(trials)]
    bodies = distinct_bodies(design)
    specs = [TrialSpec.of(t, user, design.people[i]) for i in bodies]
    requests = [(tuple(lay), seeds, sp) for lay in layouts for sp in specs]
    ident, names = design_ident(design), design.button_names
    t0 = time.perf_counter()
    evs: list[Evaluation] = []
    for done in stream_trials(None, requests, executor, store, cancel=cancel):
        j = done.index // len(specs)
        evs.append(replace(summarize_trials(Layout.of(layouts[j], t.canvas), t, done.results,
                                            seed, effort_model, time.perf_counter() - t0,
                                            ident, names), store_hits=done.store_hits))
        if len(evs) == len(specs):
            by_body = {body_of(design.people[i]): e for i, e in zip(bodies, evs)}
            yield j, Population.of(design, [by_body[body_of(p)] for p in design.people])
            evs, t0 = [], time.perf_counter()


def evaluate_population(layout: Layout | str | tuple, design: Design, user: str = "planner",
                        trials: int = 3, seed: int = 0, effort_model: str = "3cc-r",
                        store: Store | None = None,
                        progress: Callable[[int, int], None] | None = None, *,
                        executor=None) -> Population:
    """Every person of ``design`` on ``layout`` over the same trial seeds seed, seed + 1, ...

    store: read and write trials there; None simulates every trial and stores nothing.
    progress(done, total) counts trials over the distinct bodies. executor: where the
    missing trials run (``studio.evaluate.executors``; None: this process).
    """
    return evaluate_populations([layout], design, user, trials, seed, effort_model, store,
                                progress, executor=executor)[0]


def score_population(layout: Sequence[int], design: Design, user: str = "planner",
                     trials: int = 1, seed: int = 0, objective: str = DEFAULT_OBJECTIVE,
                     effort_model: str = "3cc-r", store: Store | None = None, *,
                     executor=None) -> Evaluation:
    """What an optimizer minimizes for a population: ``evaluate_population(...).reduced(objective)``.

    Its ``mean`` is the population figure; ``per_button`` and ``success_rate`` follow the
    objective as ``reduced`` says, so ``LayoutScore.of(score_population(...), f)`` works as
    for one person."""
    check_objective(objective)
    return evaluate_population(tuple(layout), design, user, trials, seed, effort_model,
                               store, executor=executor).reduced(objective)


# -- cost maps -------------------------------------------------------------------------------

@dataclass(frozen=True)
class PersonCostmap:
    """One person's cost map (``evaluation.costmap`` for their body)."""

    person: Person
    share: float
    cells: tuple[CellCost, ...]

    @property
    def unreachable(self) -> tuple[int, ...]:
        """Cells no trial of this person pressed."""
        return tuple(c.cell for c in self.cells if c.effort_mean is None)

    def to_json(self) -> dict:
        """``people`` entry of ``costmap --json``: effort over the cells this person reaches."""
        reached = [c.effort_mean for c in self.cells if c.effort_mean is not None]
        return {"name": self.person.name, "share": self.share,
                "effort": {"mean": float(np.mean(reached)) if reached else None,
                           "std": float(np.std(reached, ddof=1)) if len(reached) > 1 else
                           (0.0 if reached else None)},
                "success_rate": float(np.mean([c.success_rate for c in self.cells])),
                "unreachable": list(self.unreachable),
                "cells": [asdict(c) for c in self.cells]}


@dataclass(frozen=True)
class PopulationCostmap:
    """Every person's cost map and the population's (see the module docstring)."""

    people: tuple[PersonCostmap, ...]
    objective: str = DEFAULT_OBJECTIVE

    def unreachable_for(self, cell: int) -> tuple[str, ...]:
        """Names of the people who cannot reach ``cell``."""
        return tuple(p.person.name for p in self.people if p.cells[cell].effort_mean is None)

    @property
    def cells(self) -> tuple[CellCost, ...]:
        """The population's cells: the objective over people where every person reaches the
        cell (else effort_mean and time_s None); success share-weighted."""
        if len(self.people) == 1:
            return self.people[0].cells
        shares = [p.share for p in self.people]
        out = []
        for k in range(len(self.people[0].cells)):
            cs = [p.cells[k] for p in self.people]
            success = _weighted([c.success_rate for c in cs], shares)
            if any(c.effort_mean is None for c in cs):
                out.append(CellCost(k, None, success, None))
                continue
            if self.objective == "worst":
                top = max(cs, key=lambda c: c.effort_mean)
                effort, time_s = top.effort_mean, top.time_s
            else:
                effort = _weighted([c.effort_mean for c in cs], shares)
                time_s = _weighted([c.time_s for c in cs], shares)
            out.append(CellCost(k, effort, success, time_s))
        return tuple(out)

    def summary_json(self) -> dict:
        """``objective``, ``people`` and ``unreachable_for`` (cell -> names) for ``costmap --json``."""
        return {"objective": self.objective,
                "people": [p.to_json() for p in self.people],
                "unreachable_for": {str(k): list(self.unreachable_for(k))
                                    for k in range(len(self.people[0].cells))
                                    if self.unreachable_for(k)}}


def costmap_population(design: Design, user: str = "planner", trials: int = 3, seed: int = 0,
                       effort_model: str = "3cc-r", button: str | int | None = None,
                       objective: str = DEFAULT_OBJECTIVE,
                       progress: Callable[[int, int], None] | None = None, *, executor=None,
                       cancel=None) -> PopulationCostmap:
    """``evaluation.costmap`` for every distinct body of ``design`` (same seeds for each),
    every cell of every body in one batch on ``executor`` (None: this process).

    progress(done, total) counts cells over the distinct bodies. A cancel raises
    ``TaskCancelled``."""
    check_objective(objective)
    bodies = distinct_bodies(design)
    maps = costmap_people([design.people[i] for i in bodies], user, trials, seed,
                          effort_model, progress, design, button, executor=executor,
                          cancel=cancel)
    if any(len(m) < design.n_cells for m in maps):
        raise TaskCancelled()
    by_body = {body_of(design.people[i]): tuple(m) for i, m in zip(bodies, maps)}
    return PopulationCostmap(tuple(PersonCostmap(p, s, by_body[body_of(p)])
                                   for p, s in zip(design.people, design.shares)), objective)
