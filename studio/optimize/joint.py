"""Placement and layout searched together, for a design whose ``[canvas]`` has ranges.

A design with ranges (``Design.placement_ranges``) leaves two decisions open: where the
panel floats (one of ``Design.placements()``) and where its buttons go. Without
``--placement`` every method searches both at once over one joint space, the product of
the placements and the feasible layouts (the same ``LayoutSpace`` at every placement: a
placement moves the canvas, never its grid or constraints).

A *candidate* of the joint space is a tuple ``(slot, c_1, ..., c_n)``: ``slot`` =
``n_cells + p`` names placement ``p`` (its index in ``Design.placements()``), then the
layout's cells. The slot is one more position of the candidate (``usable(0)`` is the
slots, ``usable(b + 1)`` button b's cells): random draws it, exhaustive enumerates it, the
heuristic moves it; BO and NSGA-II encode it as one integer per ranged key (``axes``: the
key's grid index, e.g. ``placement_up`` 0-2 and ``placement_distance`` 0-1), so nearby
placements are nearby values on each axis. A slot is never a cell number, so the
distinct-cells checks and repairs of the methods never confuse a placement with a cell.

``JointObjective`` scores candidates through one ``Objective`` per placement (made when
first needed, on ``design.at(placement)``: its own scene and task fingerprint, so the
store keeps placements apart), with the joint space's budget, history, progress and
cancellation: candidates are recorded in the order their placement's objective scored
them, each placement's batch through that objective (a batch of many layouts through its
prefix tree).
"""

from __future__ import annotations

import math
from typing import Iterator, Sequence

import numpy as np

from studio.design.design import Design
from studio.design.geometry import LayoutError
from studio.design.space import EXHAUSTIVE_LIMIT, LayoutSpace
from studio.optimize.objective import BudgetExhausted, Cancelled, InfeasibleLayout, LayoutScore


def has_ranges(design: Design | None) -> bool:
    """Whether ``design`` leaves its placement open (a [canvas] range, no --placement)."""
    return design is not None and bool(design.ranges)


def space_of(design: Design):
    """The space every method searches on ``design``: its ``LayoutSpace``, or the
    ``JointSpace`` of placements x layouts when its [canvas] has ranges."""
    return JointSpace(design) if has_ranges(design) else LayoutSpace(design)


class JointSpace:
    """Placements x feasible layouts of a design with [canvas] ranges, as candidates
    ``(slot, *cells)`` (the module docstring); the ``LayoutSpace`` methods the optimizers
    use, over candidates."""

    def __init__(self, design: Design):
        if not design.ranges:
            raise ValueError(f"design {design.name!r} has no [canvas] ranges")
        self.design = design
        self.placements: list[dict[str, float]] = design.placements()
        self.n_placements = len(self.placements)
        self.default_design = design.at({})
        self.layouts = LayoutSpace(self.default_design)
        self.n_cells = design.n_cells
        self.n_buttons = design.n_buttons
        self.n_positions = self.n_buttons + 1
        self.slots = tuple(range(self.n_cells, self.n_cells + self.n_placements))
        default = design.default_placement
        self.default_index = next(i for i, p in enumerate(self.placements)
                                  if all(math.isclose(p[k], default[k]) for k in p))

    # -- candidates ----------------------------------------------------------------------
    def join(self, placement: int, layout: Sequence[int]) -> tuple[int, ...]:
        return (self.n_cells + int(placement), *(int(c) for c in layout))

    def split(self, candidate: Sequence[int]) -> tuple[int, tuple[int, ...]]:
        """(placement index, layout) of a candidate (LayoutError for a bad slot or length)."""
        cand = tuple(int(c) for c in candidate)
        if len(cand) != self.n_positions:
            raise LayoutError(f"candidate {','.join(map(str, cand))} has {len(cand)} entries; "
                              f"expected a placement slot and {self.n_buttons} cells")
        p = cand[0] - self.n_cells
        if not 0 <= p < self.n_placements:
            raise LayoutError(f"candidate {','.join(map(str, cand))}: {cand[0]} is not a "
                              f"placement slot ({self.slots[0]} to {self.slots[-1]})")
        return p, cand[1:]

    def placement(self, index: int) -> dict[str, float]:
        return dict(self.placements[index])

    # -- the placement as one index per ranged key (BO's parameters, NSGA-II's genes) ----
    @property
    def axes(self) -> tuple[tuple[str, int], ...]:
        """(ranged key, number of grid values), in ``Design.placements()`` order (the last
        key varies fastest there)."""
        return tuple((k, len(v)) for k, v in self.design.placement_ranges.items())

    def slot_of_axes(self, indices: Sequence[int]) -> int:
        """The slot of the placement with grid index ``indices[i]`` on axis i."""
        p = 0
        for (_, n), i in zip(self.axes, indices):
            p = p * n + min(max(int(i), 0), n - 1)
        return self.n_cells + p

    def axes_of_slot(self, slot: int) -> tuple[int, ...]:
        """Each axis's grid index of the placement in ``slot`` (``slot_of_axes`` inverted)."""
        p, out = int(slot) - self.n_cells, []
        for _, n in reversed(self.axes):
            p, i = divmod(p, n)
            out.append(i)
        return tuple(reversed(out))

    # -- the LayoutSpace interface, over candidates --------------------------------------
    def count(self) -> int:
        return self.n_placements * self.layouts.count()

    def usable(self, position: int) -> tuple[int, ...]:
        """Position 0: the placement slots; position b + 1: button b's usable cells."""
        return self.slots if position == 0 else self.layouts.usable(position - 1)

    def enumerate(self) -> Iterator[tuple[int, ...]]:
        """Every candidate: placements in ``Design.placements()`` order, each with every
        feasible layout in ``LayoutSpace.enumerate`` order."""
        for p in range(self.n_placements):
            for lay in self.layouts.enumerate():
                yield self.join(p, lay)

    def sample(self, rng: np.random.Generator) -> tuple[int, ...]:
        """One candidate uniformly: a placement, then a layout (``LayoutSpace.sample``)."""
        p = int(rng.integers(self.n_placements))
        return self.join(p, self.layouts.sample(rng))

    def why_infeasible(self, candidate: Sequence[int]) -> str | None:
        try:
            _, layout = self.split(candidate)
        except LayoutError as exc:
            return str(exc)
        return self.layouts.why_infeasible(layout)

    def is_feasible(self, candidate: Sequence[int]) -> bool:
        return self.why_infeasible(candidate) is None

    def repair(self, candidate: Sequence[int]) -> tuple[int, ...]:
        """The candidate's placement (the default one where its slot is missing or bad)
        with the nearest feasible layout (``LayoutSpace.repair``)."""
        cand = list(candidate)
        slot = cand[0] if cand else None
        p = (slot - self.n_cells if slot is not None and slot in self.slots
             else self.default_index)
        return self.join(p, self.layouts.repair(cand[1:]))

    def default_layout(self) -> tuple[int, ...]:
        """The default placement with the design's default layout (the static baseline)."""
        return self.join(self.default_index, self.layouts.default_layout())

    def exhaustive_refusal(self, limit: int = EXHAUSTIVE_LIMIT) -> str | None:
        """None when the product fits the exhaustive limit, else the line that says why not."""
        n = self.count()
        if n <= limit:
            return None
        return (f"design {self.design.name!r} has {self.n_placements:,} placements x "
                f"{self.layouts.count():,} feasible layouts = {n:,} candidates, more than "
                f"exhaustive search's limit of {limit:,}; use --method bo, random, heuristic "
                "or nsga2, or give --placement to search one placement's layouts")


class JointObjective:
    """The ``Objective`` interface over a ``JointSpace``'s candidates: one ``Objective``
    per placement (``objective_at``), this object's budget, history and progress."""

    def __init__(self, design: Design, progress=None, cancel=None, **kwargs):
        self.design = design
        self.space = JointSpace(design)
        self.progress = progress
        self.cancel = cancel
        self.fresh_seeds = bool(kwargs.get("fresh_seeds", False))
        if self.fresh_seeds:
            raise LayoutError(f"fresh seeds over design {design.name!r}'s "
                              f"{self.space.n_placements} placements are not supported; "
                              "expected common seeds, or --placement")
        self._kwargs = kwargs
        self._objectives: dict = {}
        self.budget: int | None = kwargs.pop("budget", None)
        self.cache: dict[tuple[int, ...], LayoutScore] = {}
        self.history: list[float] = []
        self.evaluations = 0
        self.best_layout: tuple[int, ...] | None = None     # the best candidate
        self.best_effort = float("inf")
        self.repeated_cells = 0
        first = self.objective_at(self.space.default_index)
        self.task, self.user = first.task, first.user
        self.trials, self.seed = first.trials, first.seed
        self.population = first.population

    def objective_at(self, index: int):
        """The ``Objective`` of placement ``index`` (made on first use)."""
        if index not in self._objectives:
            from studio.optimize.objective import Objective
            obj = Objective(self.design.at(self.space.placements[index]), progress=None,
                            cancel=self.cancel, **self._kwargs)
            obj.progress = lambda *_a, _i=index: self._inner_recorded(_i)
            self._objectives[index] = obj
        return self._objectives[index]

    @property
    def objectives(self) -> dict:
        """{placement index: its Objective}, those made so far."""
        return dict(self._objectives)

    @property
    def frequencies(self) -> tuple[float, ...]:
        return self.objective_at(self.space.default_index).frequencies

    @property
    def sim_seconds(self) -> float:
        return sum(o.sim_seconds for o in self._objectives.values())

    @property
    def store_hits(self) -> int:
        return sum(o.store_hits for o in self._objectives.values())

    @property
    def simulated(self) -> list:
        return [self.space.join(p, lay) for p, o in self._objectives.items()
                for lay in o.simulated]

    @property
    def exhausted(self) -> bool:
        return self.budget is not None and self.evaluations >= self.budget

    def cancelled(self) -> bool:
        return self.cancel is not None and self.cancel.is_set()

    def split(self, candidate) -> tuple[tuple[int, ...], dict[str, float]]:
        """(layout, placement {key: value}) of a candidate."""
        p, layout = self.space.split(candidate)
        return layout, self.space.placement(p)

    # -- scoring -------------------------------------------------------------------------
    def check(self, candidate: Sequence[int]) -> tuple[int, ...]:
        cand = tuple(int(c) for c in candidate)
        p, layout = self.space.split(cand)
        self.objective_at(p).check(layout)      # cells on the grid, constraints
        return cand

    def is_valid(self, candidate: tuple[int, ...]) -> bool:
        layout = candidate[1:]
        return len(set(layout)) == len(layout)

    def _as_candidate(self, p: int, score: LayoutScore) -> LayoutScore:
        from dataclasses import replace
        return replace(score, layout=self.space.join(p, score.layout))

    def peek(self, candidate: Sequence[int]) -> LayoutScore | None:
        cand = self.check(candidate)
        if cand in self.cache:
            return self.cache[cand]
        p, layout = self.space.split(cand)
        s = self.objective_at(p).peek(layout)        # an invalid layout's penalty
        return None if s is None else self._as_candidate(p, s)

    def score(self, candidate: Sequence[int]) -> LayoutScore:
        return self.score_many([candidate])[0]

    def __call__(self, candidate: Sequence[int]) -> float:
        return self.score(candidate).effort

    def score_many(self, candidates) -> list[LayoutScore]:
        """Score candidates; new ones through their placement's objective, one batch per
        placement (in the order the placements first appear). Raises Cancelled or
        BudgetExhausted as ``Objective.score_many``; what was scored stays recorded."""
        cands = [self.check(c) for c in candidates]
        self.repeated_cells += sum(not self.is_valid(c) for c in cands)
        new, seen = [], set()
        for c in cands:
            if self.is_valid(c) and c not in self.cache and c not in seen:
                seen.add(c)
                new.append(c)
        if new:
            if self.cancelled():
                raise Cancelled()
            if self.exhausted:
                raise BudgetExhausted()
            allowed = new if self.budget is None else new[:self.budget - self.evaluations]
            groups: dict[int, list[tuple[int, ...]]] = {}
            for c in allowed:
                p, layout = self.space.split(c)
                groups.setdefault(p, []).append(layout)
            for p, layouts in groups.items():
                obj = self.objective_at(p)
                obj.score_many(layouts)       # each new score is recorded here as it lands
                for lay in layouts:           # (and any the objective already held)
                    cand = self.space.join(p, lay)
                    if cand not in self.cache and lay in obj.cache:
                        self._record(self._as_candidate(p, obj.cache[lay]))
            if len(allowed) < len(new):
                raise BudgetExhausted()
        return [self.peek(c) for c in cands]

    def _inner_recorded(self, index: int) -> None:
        """Placement ``index``'s objective recorded a score (its last cache entry)."""
        obj = self._objectives[index]
        score = next(reversed(obj.cache.values()))
        cand = self.space.join(index, score.layout)
        if cand not in self.cache:
            self._record(self._as_candidate(index, score))

    def _record(self, score: LayoutScore) -> None:
        self.cache[score.layout] = score
        self.evaluations += 1
        if (score.effort, score.layout) < (self.best_effort, self.best_layout or ()):
            self.best_effort, self.best_layout = score.effort, score.layout
        self.history.append(self.best_effort)
        if self.progress is not None:
            best_layout, _ = self.split(self.best_layout)
            self.progress(self.evaluations, self.budget, self.best_effort, best_layout)

    # -- the measures beside effort --------------------------------------------------------
    def measures(self, score: LayoutScore) -> dict[str, float]:
        """{effort, time, neck, reach} of a scored candidate (its placement's geometry)."""
        from dataclasses import replace
        p, layout = self.space.split(score.layout)
        return self.objective_at(p).measures(replace(score, layout=layout))

    def stored_exhaustive(self, store) -> list[LayoutScore] | None:
        """Every candidate's score read from the store, or None when any is missing (as
        ``fronts.exhaustive_scores_from_store``, placement by placement)."""
        from studio.optimize.fronts import exhaustive_scores_from_store
        if self.space.exhaustive_refusal() is not None:
            return None
        out = []
        for p in range(self.space.n_placements):
            scores = exhaustive_scores_from_store(self.objective_at(p), store)
            if scores is None:
                return None
            out.extend(self._as_candidate(p, s) for s in scores)
        return out


__all__ = ["JointSpace", "JointObjective", "space_of", "has_ranges", "InfeasibleLayout"]
