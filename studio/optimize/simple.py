"""The three methods without a model: static, random and exhaustive, on a design's
feasible layouts (``studio.design.space.LayoutSpace``)."""

from __future__ import annotations

import numpy as np

from studio.design.space import EXHAUSTIVE_LIMIT, METHOD_LAYOUTS
from studio.optimize.base import Optimizer

#: Static baselines of the method's designs (``LayoutSpace.default_layout``): three
#: buttons the centred row (cells 8, 9, 10); five buttons the same row plus the two
#: cells under its first two (14, 15), i.e. the canvas's centre filled in reading order.
STATIC_LAYOUTS = {3: METHOD_LAYOUTS["method-three"], 5: METHOD_LAYOUTS["method-five"]}

#: Default budget of the search methods (the method's BO: 15 Sobol + 250 iterations).
DEFAULT_SEARCH_BUDGET = 265

#: Random search shuffles the whole feasible space up to this many layouts; above it,
#: it draws ``LayoutSpace.sample`` and skips repeats.
SHUFFLE_LIMIT = EXHAUSTIVE_LIMIT


class StaticLayout(Optimizer):
    """The hand-designed baseline: one evaluation of the design's default layout."""

    name = "static"
    default_budget = 1

    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        if self.reported:
            return []
        return [self.space.layouts.default_layout()]


class RandomSearch(Optimizer):
    """Uniform over the feasible layouts, without replacement (every evaluation is new).

    Up to ``SHUFFLE_LIMIT`` feasible layouts: a seeded permutation of all of them (in
    ``LayoutSpace.enumerate`` order). Above: uniform draws (``LayoutSpace.sample``),
    a layout drawn before is drawn again.
    """

    name = "random"
    default_budget = DEFAULT_SEARCH_BUDGET

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        self.rng = np.random.default_rng([seed, 0x5EED])
        self.seen: set = set()
        self.total = space.layouts.count()
        if self.total <= SHUFFLE_LIMIT:
            layouts = list(space.layouts.enumerate())
            self._queue = [layouts[i] for i in self.rng.permutation(self.total)]
        else:
            self._queue = None

    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        """The next ``min(max_n, batch)`` layouts of one fixed order (the same layouts in
        the same order whatever the batch)."""
        out = []
        while len(out) < min(max_n, self.batch) and len(self.seen) < min(self.budget, self.total):
            if self._queue is not None:
                lay = self._queue[len(self.seen)]
            else:
                while True:
                    lay = self.space.layouts.sample(self.rng)
                    if lay not in self.seen:
                        break
            self.seen.add(lay)
            out.append(lay)
        return out

    def extra(self) -> dict:
        return {"space_size": self.total}


class Exhaustive(Optimizer):
    """Every feasible layout (``LayoutSpace.enumerate``, lexicographic) in one batch.

    The objective simulates a batch this large through the shared-prefix tree
    (``studio.optimize.objective.tree_map``) split over the cores; a design's people
    through one tree per distinct body (``studio.evaluate.population_tree``). A design with more
    than ``EXHAUSTIVE_LIMIT`` feasible layouts is refused before any work
    (``LayoutSpace.exhaustive_refusal``). A budget below the count scores the first
    ``budget`` layouts in that order (for smoke tests).
    """

    name = "exhaustive"
    default_budget = 18 * 17 * 16

    @classmethod
    def default_budget_for(cls, space) -> int:
        """Every feasible layout."""
        return space.layouts.count()

    def configure(self, space, budget, seed) -> None:
        from studio.errors import OptimizeError
        refusal = space.layouts.exhaustive_refusal()
        if refusal is not None:
            raise OptimizeError(refusal)
        super().configure(space, budget, seed)
        self._done = False

    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        if self._done:
            return []
        self._done = True
        out = []
        for lay in self.space.layouts.enumerate():
            if len(out) >= min(self.budget, max_n):
                break
            out.append(lay)
        return out
