"""A strong baseline for many buttons: frequency-to-cost assignment, then local search.

1. Cost map: one press from rest in each cell of the design's grid
   (``evaluation.costmap(design=...)``: its most pressed button's size, the same user,
   trials and seed as the objective). These single presses are not layout
   evaluations; they are reported as ``costmap_rollouts``.
2. Assignment: buttons with one usable cell (pinned) take it; then the most
   frequently pressed button goes to the cheapest cell it may use, the next to the
   next cheapest, and so on (frequencies of the task's sequences); a design whose
   constraints this greedy order cannot satisfy starts from ``LayoutSpace.repair``.
3. Local search on the real objective: from the current layout, try every swap of
   two buttons' cells and every move of one button to a free cell, among the cells
   each button may use (``LayoutSpace.usable``; a move that breaks a constraint is
   never proposed), most promising first by the cost map's estimate (sum over moved
   buttons of frequency x cell cost change); take the first that lowers F. At a local
   optimum, perturb the best layout by 2-4 random moves within the allowed cells and
   descend again (iterated local search), until the budget is spent.

On a design with [canvas] ranges (``joint.JointSpace``) the search starts at the default
placement, with the cost map of that placement, and moving the panel to another
placement (the same cells) is one more move of the neighbourhood (with no estimate from
the map, so it is tried among the moves the map rates neutral).
"""

from __future__ import annotations

import numpy as np

from studio.optimize.base import Optimizer
from studio.optimize.objective import LayoutScore
from studio.optimize.simple import DEFAULT_SEARCH_BUDGET


class FrequencyHeuristic(Optimizer):
    """Cheapest cells for the most used buttons, then first-improvement local search."""

    name = "heuristic"
    default_budget = DEFAULT_SEARCH_BUDGET

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        from studio.evaluate.evaluation import costmap
        self.rng = np.random.default_rng([seed, 0xC057])
        # A joint space (placements x layouts): the cost map at the default placement, and
        # the placement slot is one more position whose moves the map does not estimate.
        self.k = 1 if space.joint else 0
        design = space.layouts.default_design if space.joint else space.design
        cells = costmap(space.user, trials=space.trials, seed=space.seed, design=design)
        worst = max(c.effort_mean for c in cells if c.effort_mean is not None)
        # A cell no trial could press from rest costs more than any cell that was.
        self.cost = np.array([c.effort_mean if c.effort_mean is not None else 10 * worst
                              for c in cells])
        if self.k:                  # slots n_cells ... : no estimate (0) for a placement move
            self.cost = np.concatenate([self.cost, np.zeros(space.layouts.n_placements)])
        self.costmap_rollouts = len(cells) * space.trials
        freq = np.asarray(space.frequencies)
        self.freq = np.concatenate([np.zeros(self.k), freq])
        self.options = [space.options(b) for b in range(space.n_positions)]
        self.start = self._assign()
        self.current: tuple[int, ...] | None = None
        self.current_effort = float("inf")
        self.tried: set = set()
        self.phase: dict[tuple[int, ...], float] = {}   # scored in the current descent
        self.stale = 0
        self.queue: list[tuple[int, ...]] = [self.start]
        self.restarts = 0
        self.local_optima: list[list[int]] = []

    def _assign(self) -> tuple[int, ...]:
        """Pinned buttons first, then by use: each takes its cheapest free usable cell."""
        n, k = self.space.n_buttons, self.k
        layouts = self.space.layouts.layouts if k else self.space.layouts
        options = self.options[k:]
        by_use = np.argsort(-self.freq[k:], kind="stable")
        by_cost = [int(c) for c in np.argsort(self.cost[:self.space.n_cells], kind="stable")]
        order = [b for b in by_use if len(options[b]) == 1] + \
            [b for b in by_use if len(options[b]) > 1]
        start: list[int | None] = [None] * n
        for b in order:
            allowed = set(options[b])
            start[int(b)] = next((c for c in by_cost if c in allowed and c not in start), None)
        if None in start or not layouts.is_feasible(start):
            start = list(layouts.repair(start))
        if k:                       # at the default placement (the cost map's)
            return self.space.layouts.join(self.space.layouts.default_index, start)
        return tuple(start)

    # -- neighbourhood ------------------------------------------------------------------
    def _neighbours(self, layout: tuple[int, ...]) -> list[tuple[int, ...]]:
        n, cells = len(layout), set(layout)
        ok = [set(o) for o in self.options]
        out: list[tuple[float, tuple[int, ...]]] = []
        for i in range(n):
            for j in range(i + 1, n):           # swap two buttons (if each may use the other's)
                if layout[j] not in ok[i] or layout[i] not in ok[j]:
                    continue
                lay = list(layout)
                lay[i], lay[j] = lay[j], lay[i]
                est = (self.freq[i] - self.freq[j]) * (self.cost[layout[j]] - self.cost[layout[i]])
                out.append((est, tuple(lay)))
            for c in self.options[i]:           # move one button to a free cell it may use
                if c in cells:
                    continue
                lay = list(layout)
                lay[i] = c
                out.append((self.freq[i] * (self.cost[c] - self.cost[layout[i]]), tuple(lay)))
        out.sort(key=lambda t: t[0])
        return [lay for _, lay in out]

    def _perturb(self, layout: tuple[int, ...], moves: int) -> tuple[int, ...]:
        lay = list(layout)
        movable = [b for b in range(len(lay)) if len(self.options[b]) > 1]
        for _ in range(moves):
            if not movable:
                break
            i = movable[int(self.rng.integers(len(movable)))]
            free = [c for c in self.options[i] if c not in lay]
            if free:
                lay[i] = int(self.rng.choice(free))
        return tuple(lay)

    # -- the optimizer interface --------------------------------------------------------
    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        while not self.queue:
            base = self.current if self.current is not None else self.start
            nbrs = self._neighbours(base)
            # A neighbour scored earlier in this descent that beats this one: move there.
            better = [lay for lay in nbrs if self.phase.get(lay, np.inf) < self.current_effort]
            if better:
                self.current = min(better, key=self.phase.get)
                self.current_effort = self.phase[self.current]
                continue
            nbrs = [lay for lay in nbrs if lay not in self.tried]
            if nbrs:
                self.queue = nbrs
                break
            # A local optimum: every neighbour is scored and none is better. Iterated
            # local search: perturb the best layout by 2-4 random moves (more after each
            # descent that found nothing better) and descend again from there.
            self.local_optima.append([list(base), float(self.current_effort)])
            improved = self.current_effort <= self.best()[1]
            self.stale = 0 if improved else self.stale + 1
            self.restarts += 1
            anchor = self.best()[0] or base
            for _ in range(1000):
                cand = self._perturb(anchor, 2 + self.stale % 3)
                if cand not in self.tried:
                    break
            self.current, self.current_effort, self.phase = None, float("inf"), {}
            self.queue = [cand]
        lay = self.queue.pop(0)
        self.tried.add(lay)
        return [lay]

    def report(self, layout, score: LayoutScore) -> None:
        super().report(layout, score)
        self.phase[tuple(layout)] = score.effort
        if score.valid and score.effort < self.current_effort:
            self.current, self.current_effort = tuple(layout), score.effort
            self.queue = []                     # first improvement: move there

    def extra(self) -> dict:
        start = {"start_layout": list(self.start)}
        if self.k:                  # a joint candidate: its layout, and its placement apart
            p, layout = self.space.layouts.split(self.start)
            start = {"start_layout": list(layout),
                     "start_placement": self.space.layouts.placement(p)}
        optima = self.local_optima
        if self.k:                  # each local optimum's layout, and its placement beside it
            optima = []
            for cand, effort in self.local_optima:
                p, layout = self.space.layouts.split(cand)
                optima.append([list(layout), effort, self.space.layouts.placement(p)])
        return {**start, "costmap_rollouts": self.costmap_rollouts,
                "cell_costs": [float(c) for c in self.cost], "restarts": self.restarts,
                "local_optima": optima}
