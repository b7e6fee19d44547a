"""The feasible layouts of a design: enumerate, count, sample uniformly, check, repair.

A layout puts button i in cell ``cells[i]``; it is feasible when the cells are distinct
and every button sits in one of the cells its constraints allow (``pinned``: that cell
only; ``allowed``: those cells; ``forbidden``: never). Every optimizer, the editor, jobs
and compare go through ``LayoutSpace``, so no infeasible layout is ever simulated.

Counting and uniform sampling are exact. Buttons split into *free* ones (allowed every
cell that is not forbidden) and *restricted* ones (pinned or with an ``allowed`` list):
the restricted ones are enumerated, and for each of their placements the free buttons
fill the remaining cells in P(k, m) = k! / (k - m)! ways.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Iterator, Sequence

import numpy as np

from studio.design.design import Design, builtin_design
from studio.design.geometry import LayoutError

EXHAUSTIVE_LIMIT = 250_000     # layouts an exhaustive search may enumerate

#: The method's static baselines, the default layouts of its two designs: the centred
#: row (8, 9, 10), and for five buttons the same row plus the two cells under its first
#: two (14, 15), i.e. the canvas's centre filled in reading order.
METHOD_LAYOUTS = {"method-three": (8, 9, 10), "method-five": (8, 9, 10, 14, 15)}


def falling(k: int, m: int) -> int:
    """k (k-1) ... (k-m+1): ways to seat m distinct buttons in k cells (0 when m > k)."""
    return math.perm(k, m) if 0 <= m <= k else 0


class LayoutSpace:
    """The layouts a design allows. ``options[i]``: the cells button i may use."""

    def __init__(self, design: Design):
        self.design = design
        self.n_cells = design.n_cells
        self.n_buttons = design.n_buttons
        self.options: tuple[tuple[int, ...], ...] = tuple(design.cells_for(b)
                                                          for b in range(self.n_buttons))
        self.free_cells = frozenset(c for c in range(self.n_cells)
                                    if c not in set(design.constraints.forbidden))
        self._free = tuple(b for b in range(self.n_buttons)
                           if set(self.options[b]) == self.free_cells)
        self._restricted = tuple(b for b in range(self.n_buttons) if b not in self._free)
        self._count = lru_cache(maxsize=1 << 16)(self._completions)
        self._usable: tuple[tuple[int, ...], ...] | None = None

    # -- checking ------------------------------------------------------------------------
    def why_infeasible(self, cells: Sequence[int]) -> str | None:
        """None for a feasible layout, else one line naming the cell, button and constraint."""
        d = self.design
        names = d.button_names
        if len(cells) != self.n_buttons:
            return (f"layout {_text(cells)} has {len(cells)} buttons; expected {self.n_buttons}, "
                    f"one cell for each button of design {d.name!r} ({', '.join(names)})")
        seen: dict[int, int] = {}
        for b, c in enumerate(cells):
            if isinstance(c, bool) or not isinstance(c, (int, np.integer)):
                return f"cell {c!r} is not an integer; expected 0-{self.n_cells - 1}"
            c = int(c)
            if not 0 <= c < self.n_cells:
                return f"cell {c} is outside the grid; expected 0-{self.n_cells - 1}"
            if c in seen:
                return (f"cell {c} is used twice in layout {_text(cells)} (buttons "
                        f"{names[seen[c]]!r} and {names[b]!r}); expected distinct cells")
            seen[c] = b
            if c in self.options[b]:
                continue
            pinned = dict(d.constraints.pinned)
            if b in pinned:
                return (f"button {names[b]!r} is pinned to cell {pinned[b]} "
                        f"(constraints.pinned); cell {c} is not allowed")
            if c in d.constraints.forbidden:
                return f"cell {c} is forbidden (constraints.forbidden); button {names[b]!r} cannot use it"
            return (f"button {names[b]!r} may use only cells {_text(self.options[b])} "
                    f"(constraints.allowed.{names[b]}); cell {c} is not among them")
        return None

    def is_feasible(self, cells: Sequence[int]) -> bool:
        return self.why_infeasible(cells) is None

    def check(self, cells: Sequence[int]) -> tuple[int, ...]:
        """The layout as a tuple, or LayoutError naming the violated constraint."""
        why = self.why_infeasible(cells)
        if why is not None:
            raise LayoutError(why)
        return tuple(int(c) for c in cells)

    def parse(self, text: str) -> tuple[int, ...]:
        """'12,3,5' -> a checked layout (LayoutError naming the bad value)."""
        parts = [p.strip() for p in str(text).split(",")]
        cells = []
        for p in parts:
            try:
                cells.append(int(p))
            except ValueError:
                raise LayoutError(f"layout {text!r}: {p!r} is not a cell number; expected "
                                  f"comma-separated integers 0-{self.n_cells - 1}") from None
        return self.check(cells)

    # -- counting ------------------------------------------------------------------------
    def _completions(self, restricted: tuple[int, ...], used: frozenset, free_left: int) -> int:
        """Ways to place ``restricted`` buttons (enumerated) and then ``free_left`` free ones."""
        if not restricted:
            return falling(len(self.free_cells - used), free_left)
        head, rest = restricted[0], restricted[1:]
        return sum(self._count(rest, used | {c}, free_left)
                   for c in self.options[head] if c not in used)

    def count(self) -> int:
        """How many layouts the constraints allow (exact)."""
        return self._count_given({})

    def _count_given(self, fixed: dict[int, int]) -> int:
        """Feasible layouts that agree with ``fixed`` (button -> cell)."""
        if len(set(fixed.values())) < len(fixed):
            return 0
        if any(c not in self.options[b] for b, c in fixed.items()):
            return 0
        restricted = tuple(b for b in self._restricted if b not in fixed)
        free_left = sum(1 for b in self._free if b not in fixed)
        return self._count(restricted, frozenset(fixed.values()), free_left)

    def usable(self, button: int) -> tuple[int, ...]:
        """The cells ``button`` holds in at least one feasible layout, ascending: its
        allowed cells less those the others' constraints take (a cell pinned to another
        button, for example). What a search method chooses from for that button."""
        if self._usable is None:
            self._usable = tuple(tuple(c for c in self.options[b] if self._count_given({b: c}))
                                 for b in range(self.n_buttons))
        return self._usable[button]

    @property
    def unconstrained(self) -> bool:
        """Every button may use every cell (only distinctness is asked)."""
        return not self._restricted and len(self.free_cells) == self.n_cells

    # -- enumerating and sampling --------------------------------------------------------
    def enumerate(self) -> Iterator[tuple[int, ...]]:
        """Every feasible layout, in lexicographic order of the cells."""
        n = self.n_buttons
        cells: list[int] = []
        used: set[int] = set()

        def rec(b: int):
            if b == n:
                yield tuple(cells)
                return
            for c in self.options[b]:
                if c in used:
                    continue
                cells.append(c)
                used.add(c)
                yield from rec(b + 1)
                used.discard(c)
                cells.pop()

        yield from rec(0)

    def sample(self, rng: np.random.Generator) -> tuple[int, ...]:
        """One layout drawn uniformly from the feasible ones (exact conditional counts).

        Without pinned or allowed buttons every ordered choice of distinct free cells is
        feasible: one ``rng.choice`` of them without replacement (the same draw as before
        designs had constraints, so the method's random searches repeat).
        """
        if not self._restricted:
            if len(self.free_cells) < self.n_buttons:
                raise LayoutError(f"design {self.design.name!r} has no feasible layout")
            cells = np.array(sorted(self.free_cells))
            return tuple(int(c) for c in rng.choice(cells, self.n_buttons, replace=False))
        fixed: dict[int, int] = {}
        for b in range(self.n_buttons):
            choices = [c for c in self.options[b] if c not in fixed.values()]
            weights = np.array([self._count_given({**fixed, b: c}) for c in choices], dtype=float)
            if weights.sum() <= 0:
                raise LayoutError(f"design {self.design.name!r} has no feasible layout")
            fixed[b] = int(choices[int(rng.choice(len(choices), p=weights / weights.sum()))])
        return tuple(fixed[b] for b in range(self.n_buttons))

    # -- repairing -----------------------------------------------------------------------
    def repair(self, cells: Sequence[int]) -> tuple[int, ...]:
        """The feasible layout nearest to ``cells`` (least total squared grid distance moved).

        A feasible layout comes back unchanged; entries may be None (place anywhere).
        """
        from scipy.optimize import linear_sum_assignment

        cols = self.design.canvas.cols
        big = 1e9
        cost = np.full((self.n_buttons, self.n_cells), big)
        for b in range(self.n_buttons):
            want = cells[b] if b < len(cells) else None
            for c in self.options[b]:
                if want is None or not 0 <= int(want) < self.n_cells:
                    cost[b, c] = 0.0
                else:
                    (r0, c0), (r1, c1) = divmod(int(want), cols), divmod(c, cols)
                    cost[b, c] = (r0 - r1) ** 2 + (c0 - c1) ** 2
        rows, picked = linear_sum_assignment(cost)
        if np.any(cost[rows, picked] >= big):
            raise LayoutError(f"design {self.design.name!r} has no feasible layout")
        return tuple(int(c) for c in picked[np.argsort(rows)])

    def default_layout(self) -> tuple[int, ...]:
        """A feasible starting layout (the static baseline): buttons in a row from the grid's
        centre, then repaired; the method's designs keep their static layouts
        (``METHOD_LAYOUTS``), with any people (people do not change the task,
        ``Design.task_hash``)."""
        for name, cells in METHOD_LAYOUTS.items():
            if self.design.task_hash == builtin_design(name).hash:
                return cells
        canvas = self.design.canvas
        mid_row = (canvas.rows - 1) // 2
        start = mid_row * canvas.cols + max(0, (canvas.cols - self.n_buttons) // 2)
        wanted = [min(start + i, self.n_cells - 1) for i in range(self.n_buttons)]
        return self.repair(wanted)

    def exhaustive_refusal(self, limit: int = EXHAUSTIVE_LIMIT) -> str | None:
        """None when exhaustive search fits, else the line that says why not and what fits."""
        n = self.count()
        if n <= limit:
            return None
        return (f"design {self.design.name!r} has {n:,} feasible layouts, more than exhaustive "
                f"search's limit of {limit:,}; use --method bo, rl, random or heuristic")


def _text(cells: Sequence) -> str:
    return ",".join(str(c) for c in cells)
