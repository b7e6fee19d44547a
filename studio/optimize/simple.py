"""The three methods without a model: static, random and exhaustive."""

from __future__ import annotations

import math

import numpy as np

from studio.errors import StudioError
from studio.evaluate.prefix_tree import all_three_button_layouts
from studio.optimize.base import Optimizer

#: Static baselines. Three buttons: the method's centred row (cells 8, 9, 10). Five
#: buttons: the same row plus the two cells under its first two (14, 15), i.e. the
#: canvas's centre filled in reading order (row-major), buttons numbered as read.
STATIC_LAYOUTS = {3: (8, 9, 10), 5: (8, 9, 10, 14, 15)}

#: Default budget of the search methods (the method's BO: 15 Sobol + 250 iterations).
DEFAULT_SEARCH_BUDGET = 265


class StaticLayout(Optimizer):
    """The hand-designed baseline: one evaluation of the static layout."""

    name = "static"
    default_budget = 1

    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        if self.reported:
            return []
        return [STATIC_LAYOUTS[self.space.n_buttons]]


class RandomSearch(Optimizer):
    """Uniform over valid layouts, without replacement (every evaluation is a new layout)."""

    name = "random"
    default_budget = DEFAULT_SEARCH_BUDGET

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        self.rng = np.random.default_rng([seed, 0x5EED])
        self.seen: set = set()
        n, k = space.n_cells, space.n_buttons
        self.total = math.perm(n, k)
        if k == 3:     # small enough to shuffle the whole space
            order = self.rng.permutation(self.total)
            layouts = all_three_button_layouts(n)
            self._queue = [layouts[i] for i in order]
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
                    lay = tuple(int(c) for c in self.rng.choice(
                        self.space.n_cells, self.space.n_buttons, replace=False))
                    if lay not in self.seen:
                        break
            self.seen.add(lay)
            out.append(lay)
        return out

    def extra(self) -> dict:
        return {"space_size": self.total}


class Exhaustive(Optimizer):
    """Every ordered three-button layout (18 * 17 * 16 = 4,896) in one batch.

    The objective simulates a batch this large through the shared-prefix tree
    (``studio.evaluate.prefix_tree.evaluate_tree``) split over the cores. A budget below 4,896 scores
    the first ``budget`` layouts in lexicographic order (for smoke tests).
    """

    name = "exhaustive"
    default_budget = 18 * 17 * 16

    def configure(self, space, budget, seed) -> None:
        if space.n_buttons != 3:
            raise StudioError(
                f"exhaustive search is for three buttons only: {space.n_buttons} buttons on "
                f"{space.n_cells} cells have {math.perm(space.n_cells, space.n_buttons):,} "
                "ordered layouts; use --method heuristic, bo, rl or random")
        super().configure(space, budget, seed)
        self._done = False

    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        if self._done:
            return []
        self._done = True
        return all_three_button_layouts(self.space.n_cells)[:min(self.budget, max_n)]
