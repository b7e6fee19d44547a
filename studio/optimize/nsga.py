"""NSGA-II (pymoo) for fronts of spaces too big for exhaustive search
(``optimize --method nsga2 --objectives effort,time``).

Why beside Ax's multi-objective BO (``mobo.py``): measured here on two shared cores,
Ax's MOO acquisition (qLogNEHVI over one GP per measure) took minutes for its first BO
step on a 36-layout design with every trial read from the store, so a front over the
method's 4,896 layouts at a budget of a few hundred layouts cost far more Ax time than
simulation; NSGA-II's step costs milliseconds.

The encoding is ``bo``'s: one integer per button with a choice, indexing the cells it may
use (``LayoutSpace.usable``, ascending), and on a design with [canvas] ranges first one
integer per ranged key, its grid index (``joint.JointSpace.axes``). Offspring come from pymoo's integer operators
(SBX crossover and polynomial mutation, rounded) and a repair that moves a button whose
cell another button already took to the nearest free cell it may use, so (on designs
without pinned or allowed lists that can clash) no layout with a repeated cell is
proposed; one that is is told, per objective, the worst value seen so far (effort: the
duplicate penalty). Each generation is one batch (``suggest`` asks pymoo, ``report``
collects, the next ``suggest`` tells pymoo); layouts seen before cost nothing (the
objective's cache) and do not count against the budget, and ``MAX_GENERATIONS_PER_POP``
generations per population's worth of budget end a run that only revisits.
"""

from __future__ import annotations

import math

import numpy as np

from studio.optimize.base import Optimizer
from studio.optimize.mobo import FIRST_PENALTY
from studio.optimize.objective import DUPLICATE_PENALTY, LayoutScore
from studio.optimize.simple import DEFAULT_SEARCH_BUDGET

#: Individuals per generation.
POP_SIZE = 24
#: At most this many generations per ``POP_SIZE`` evaluations of budget.
MAX_GENERATIONS_PER_POP = 3


class NSGA2(Optimizer):
    """pymoo's NSGA-II through its ask-and-tell interface; ``measures(score)`` gives each
    objective's value of a scored layout (as minimized)."""

    name = "nsga2"
    default_budget = DEFAULT_SEARCH_BUDGET

    def __init__(self, objectives: tuple[str, ...] = ("effort", "time"), measures=None,
                 pop_size: int | None = None):
        super().__init__()
        self.objectives = tuple(objectives)
        self.measures = measures
        self.pop_size = int(POP_SIZE if pop_size is None else pop_size)
        self._worst: dict[str, float] = {}

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        from pymoo.algorithms.moo.nsga2 import NSGA2 as PymooNSGA2
        from pymoo.core.problem import Problem
        from pymoo.core.repair import Repair
        from pymoo.operators.crossover.sbx import SBX
        from pymoo.operators.mutation.pm import PM
        from pymoo.operators.repair.rounding import RoundingRepair
        from pymoo.operators.sampling.rnd import IntegerRandomSampling

        # One gene per button with a choice; a joint space's placement: one gene per ranged
        # key, its grid index (``JointSpace.axes``), before the buttons' genes.
        self.options = [space.options(b) for b in range(space.n_positions)]
        self.joint = space.joint
        self.axes = [n for _, n in space.layouts.axes] if space.joint else []
        self.free = [b for b in range(space.n_positions) if len(self.options[b]) > 1
                     and not (space.joint and b == 0)]
        if not self.free and not any(n > 1 for n in self.axes):
            from studio.errors import OptimizeError
            raise OptimizeError(f"design {space.design.name!r} has one feasible layout; "
                                "nothing for nsga2 to search (use --method static)")
        owner = self

        class DistinctCells(Repair):
            def _do(self, problem, X, **kwargs):
                return np.array([owner.encode(owner.repair(owner.decode(x))) for x in
                                 np.round(np.asarray(X, dtype=float)).astype(int)])

        xu = np.array([n - 1 for n in self.axes] + [len(self.options[b]) - 1 for b in self.free])
        problem = Problem(n_var=len(xu), n_obj=len(self.objectives), xl=0, xu=xu,
                          vtype=int)
        self.algorithm = PymooNSGA2(
            pop_size=self.pop_size, sampling=IntegerRandomSampling(),
            crossover=SBX(prob=0.9, eta=15, vtype=float, repair=RoundingRepair()),
            mutation=PM(eta=20, vtype=float, repair=RoundingRepair()),
            repair=DistinctCells(), eliminate_duplicates=True)
        self.algorithm.setup(problem, termination=("n_gen", 10**9), seed=int(seed) % 2**32,
                             verbose=False)
        self.max_generations = MAX_GENERATIONS_PER_POP * max(1, math.ceil(budget / self.pop_size))
        self.generations = 0
        self._pop = None
        self._layouts: list[tuple[int, ...]] = []
        self._values: dict[tuple[int, ...], list[float]] = {}
        self.invalid = 0

    # -- encoding ------------------------------------------------------------------------
    def decode(self, x) -> tuple[int, ...]:
        values = [int(v) for v in x]
        k = len(self.axes)
        cells, it = [], iter(values[k:])
        for b, opts in enumerate(self.options):
            if b == 0 and self.joint:
                cells.append(self.space.layouts.slot_of_axes(values[:k]))
            else:
                cells.append(opts[next(it)] if b in self.free else opts[0])
        return tuple(cells)

    def encode(self, layout) -> list[int]:
        head = list(self.space.layouts.axes_of_slot(layout[0])) if self.joint else []
        return head + [self.options[b].index(layout[b]) for b in self.free]

    def repair(self, layout) -> tuple[int, ...]:
        """A button whose cell is taken (by a fixed button, or an earlier one) moves to the
        nearest cell of its options that is free (by index; unchanged when none is)."""
        fixed = {layout[b] for b in range(len(layout)) if b not in self.free}
        used, out = set(fixed), list(layout)
        for b in self.free:
            opts = self.options[b]
            i = opts.index(out[b])
            if out[b] in used:
                for d in range(1, len(opts)):
                    hit = next((j for j in (i - d, i + d) if 0 <= j < len(opts)
                                and opts[j] not in used), None)
                    if hit is not None:
                        out[b] = opts[hit]
                        break
            used.add(out[b])
        return tuple(out)

    # -- ask and tell --------------------------------------------------------------------
    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        if self._pop is not None:
            F = np.array([self._values[lay] for lay in self._layouts], dtype=float)
            self._pop.set("F", F)
            self.algorithm.tell(infills=self._pop)
            self._pop = None
        if self.generations >= self.max_generations:
            return []
        self._pop = self.algorithm.ask()
        self.generations += 1
        self._layouts = [self.decode(x) for x in np.asarray(self._pop.get("X")).astype(int)]
        return list(self._layouts)

    def report(self, layout, score: LayoutScore) -> None:
        super().report(layout, score)
        layout = tuple(layout)
        if score.valid:
            m = self.measures(score)
            vals = [float(m[k]) for k in self.objectives]
            for k, v in zip(self.objectives, vals):
                self._worst[k] = max(self._worst.get(k, v), v)
        else:
            self.invalid += 1
            vals = [DUPLICATE_PENALTY if k == "effort" else self._worst.get(k, FIRST_PENALTY[k])
                    for k in self.objectives]
        self._values[layout] = vals

    def extra(self) -> dict:
        return {"pop_size": self.pop_size, "generations": self.generations,
                "invalid_trials": self.invalid}
