"""The optimizer interface: configure, then suggest and report until done, then best.

Every method reads like Ax's ``Client`` workflow::

    opt = RandomSearch()
    opt.configure(space, budget=265, seed=0)
    while batch := opt.suggest(max_n=1):
        for layout in batch:
            opt.report(layout, objective.score(layout))
    layout, effort = opt.best()

``drive`` is that loop, with the objective's cache, budget and cancellation: the
objective simulates only layouts it has not scored yet, so a method may propose a
layout twice for free, and a layout with a repeated cell is given the duplicate
penalty without a simulation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

from studio.design.design import Design
from studio.design.geometry import Canvas
from studio.design.space import LayoutSpace
from studio.optimize.objective import BudgetExhausted, Cancelled, LayoutScore, Objective


@dataclass(frozen=True)
class SearchSpace:
    """What a method may know about the problem (never the objective's values).

    design: the Design; layouts: its feasible layouts (``LayoutSpace``: every method
    proposes only these, or, BO, a layout with a repeated cell), or for a design with
    [canvas] ranges its placements x layouts (``joint.JointSpace``, the same interface
    over candidates ``(slot, *cells)``: a method searches the slot as one more position). task, user, trials,
    seed: what an evaluation means (a heuristic may run its own cost map with them).
    frequencies: the share of a trial's presses that go to each button (pi_i).
    """

    design: Design
    layouts: LayoutSpace
    task: str
    user: str
    trials: int
    seed: int
    frequencies: tuple[float, ...]

    @property
    def n_buttons(self) -> int:
        return self.design.n_buttons

    @property
    def joint(self) -> bool:
        """The layouts are placements x layouts (``joint.JointSpace``: candidates
        ``(slot, *cells)``, the placement slot first)."""
        return hasattr(self.layouts, "n_placements")

    @property
    def n_positions(self) -> int:
        """Entries of a candidate: the buttons, plus the placement slot in a joint space."""
        return self.n_buttons + (1 if self.joint else 0)

    def position_name(self, position: int) -> str:
        """'button_1' ... (by layout position); 'placement' for a joint space's slot."""
        if self.joint:
            return "placement" if position == 0 else f"button_{position}"
        return f"button_{position + 1}"

    @property
    def n_cells(self) -> int:
        return self.design.n_cells

    @property
    def canvas(self) -> Canvas:
        return self.design.canvas

    def options(self, button: int) -> tuple[int, ...]:
        """The cells a method may choose for ``button`` (``LayoutSpace.usable``); in a
        joint space, for candidate position ``button`` (0: the placement slots)."""
        return self.layouts.usable(button)

    @property
    def frequency_weighted(self) -> bool:
        """Buttons are pressed at different rates (the five-button reward's case)."""
        f = self.frequencies
        return max(f) - min(f) > 1e-12


class Optimizer(ABC):
    """A layout search method. Subclasses set ``name`` and ``default_budget``."""

    name: ClassVar[str] = ""
    default_budget: ClassVar[int] = 1

    def __init__(self) -> None:
        self.space: SearchSpace | None = None
        self.budget = 0
        self.seed = 0
        self._best: tuple[tuple[int, ...] | None, float] = (None, float("inf"))
        self.reported = 0
        self.batch = 1          # layouts a method that can batch proposes at once

    @classmethod
    def default_budget_for(cls, space: SearchSpace) -> int:
        """The evaluation budget used when none is given (fits 10 minutes on 2 cores)."""
        return cls.default_budget

    def configure(self, space: SearchSpace, budget: int, seed: int) -> None:
        """Set the problem, the evaluation budget and the seed before the first suggest."""
        self.space, self.budget, self.seed = space, int(budget), int(seed)

    @abstractmethod
    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        """Up to ``max_n`` layouts to score next; an empty list when the method is done."""

    def report(self, layout: tuple[int, ...], score: LayoutScore) -> None:
        """The objective's score of a suggested layout."""
        self.reported += 1
        if score.valid and score.effort < self._best[1]:
            self._best = (tuple(layout), score.effort)

    def best(self) -> tuple[tuple[int, ...] | None, float]:
        """The best layout reported so far and its effort."""
        return self._best

    def extra(self) -> dict:
        """Method-specific facts for the result (JSON-serializable)."""
        return {}

    def close(self) -> None:
        """Release resources (threads, models); called once, also after cancellation."""


def drive(opt: Optimizer, objective: Objective, max_proposals: int | None = None) -> bool:
    """Run suggest/report until the method stops, the budget is spent or ``cancel`` is set.

    Returns True when the run was cancelled. ``max_proposals`` bounds the layouts a
    method may propose (cached ones included) so a method that only repeats itself ends.
    """
    proposals = 0
    try:
        while not objective.exhausted:
            if objective.cancelled():
                return True
            remaining = None if objective.budget is None else objective.budget - objective.evaluations
            batch = opt.suggest(max_n=remaining or 1)
            if not batch:
                return False
            proposals += len(batch)
            try:
                scores = objective.score_many(batch)
            except (Cancelled, BudgetExhausted) as stop:
                for lay in batch:              # report what was scored before the stop
                    s = objective.peek(lay)
                    if s is not None:
                        opt.report(tuple(lay), s)
                if isinstance(stop, Cancelled):
                    return True
                return False
            for lay, s in zip(batch, scores):
                opt.report(tuple(lay), s)
            if max_proposals is not None and proposals >= max_proposals:
                return False
        return objective.cancelled()
    finally:
        opt.close()
