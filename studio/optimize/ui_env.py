"""The UI agent's environment: propose a layout, get its (negated) effort back.

Method sections 3.4.4 (three buttons) and 3.7.2 (five buttons), on any design. One
episode is one layout: the agent proposes every button's cell at once, the simulated
user presses the buttons, and the episode ends (gamma = 0, so each episode is a
one-step bandit whose observation is the layout proposed last).

=============  ==========================================================================
observation    Box([0, 1]): the current layout's buttons as normalized (x, y) on the
               design's canvas (x from its left edge, y from its top edge;
               ``Layout.normalized()``), button after button: shape (2 n,). Frequency-
               weighted variant: the usage frequency of each button in the previous
               episode first, then the positions: (n + 2 n,). The current layout is the
               one proposed last; the first reset starts from ``initial_layout``
               (default: the design's ``LayoutSpace.default_layout()``, the static one).
action         MultiDiscrete([k_1, ..., k_n]): button i takes the a_i-th of the k_i cells
               it may use (``LayoutSpace.usable``, ascending), so a forbidden cell, a cell
               outside its ``allowed`` list or another button's pinned cell is never
               proposed; on the method's designs k_i = 18 and a_i is the cell.
reward         r = -sum_i F_i (the episode's mean effort F, FAIL_PENALTY per button not
               pressed within the task's timeout, where the trial also ends early).
               Frequency-weighted (the default when the design's buttons are pressed at
               different rates, as method-five's): R = exp(-sum_i pi_i F_i) with pi_i the
               usage frequencies of the previous episode (uniform before the first) and
               F_i the effort of the transitions to button i.
               Two buttons in one cell: r = -duplicate_penalty, or R = -1 when frequency-
               weighted; the episode ends before anything is simulated.
termination    always after one step.
info           ``effort`` (mean F), ``per_button`` (F_i), ``frequencies`` (this episode's
               usage), ``valid``, ``success_rate``, ``layout``.
=============  ==========================================================================
"""

from __future__ import annotations

from typing import Callable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from studio.design.design import TASK_BUILTINS, Design, builtin_design
from studio.design.geometry import LayoutError
from studio.design.space import METHOD_LAYOUTS, LayoutSpace
from studio.design.task import get_task
from studio.optimize.objective import DUPLICATE_PENALTY, LayoutScore, Objective, design_of

STATIC_THREE = METHOD_LAYOUTS["method-three"]
STATIC_FIVE = METHOD_LAYOUTS["method-five"]
FIVE_INVALID_REWARD = -1.0     # below every valid reward exp(-x) in (0, 1]


class UILayoutEnv(gym.Env):
    """Layout proposals scored by a simulated user (see the module docstring for the table).

    score: a callable layout -> LayoutScore (an ``Objective``, or anything with its
    contract). Without one, an ``Objective`` for the design and ``user``/``trials``/
    ``seed`` is built, so the env runs real simulations on its own. design: a Design,
    'three'/'five' or a design file; n_buttons 3 or 5 names the method's designs.
    """

    metadata = {"render_modes": []}

    def __init__(self, score: Callable[[tuple[int, ...]], LayoutScore] | None = None,
                 n_buttons: int | None = None, frequency_weighted: bool | None = None,
                 initial_layout: Sequence[int] | None = None,
                 duplicate_penalty: float = DUPLICATE_PENALTY, user: str = "planner",
                 trials: int = 1, seed: int = 0, design: Design | str | None = None):
        super().__init__()
        if design is None:
            if n_buttons not in (None, 3, 5):
                raise LayoutError(f"{n_buttons} buttons; the method's designs have 3 or 5 "
                                  "(pass design= for another)")
            design = builtin_design(TASK_BUILTINS["five" if n_buttons == 5 else "three"])
        design = design_of(design)
        if n_buttons is not None and n_buttons != design.n_buttons:
            raise LayoutError(f"{n_buttons} buttons; design {design.name!r} has "
                              f"{design.n_buttons}")
        self.design = design
        self.layouts = LayoutSpace(design)
        self.n = design.n_buttons
        self.canvas = design.canvas
        self.options = tuple(self.layouts.usable(b) for b in range(self.n))
        freq = get_task(design).frequencies()
        self.frequency_weighted = bool(np.ptp(freq) > 1e-12) if frequency_weighted is None \
            else frequency_weighted
        if score is None:
            score = Objective(design, user=user, trials=trials, seed=seed).score
        self.score = score
        self.duplicate_penalty = float(duplicate_penalty)
        self.initial_layout = tuple(int(c) for c in initial_layout) \
            if initial_layout is not None else self.layouts.default_layout()
        self.action_space = spaces.MultiDiscrete([len(o) for o in self.options])
        dim = 2 * self.n + (self.n if self.frequency_weighted else 0)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(dim,), dtype=np.float32)
        self._layout = self.initial_layout
        self._freq = np.full(self.n, 1.0 / self.n)

    # -- helpers -------------------------------------------------------------------------
    def layout_of(self, action) -> tuple[int, ...]:
        """The layout an action proposes (button i in its a_i-th usable cell)."""
        a = np.asarray(action).reshape(-1)
        if len(a) != self.n or not all(0 <= int(x) < len(o) for x, o in zip(a, self.options)):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        return tuple(o[int(x)] for x, o in zip(a, self.options))

    def action_of(self, layout: Sequence[int]) -> np.ndarray:
        """The action that proposes ``layout`` (ValueError for a cell a button may not use)."""
        try:
            return np.array([o.index(int(c)) for c, o in zip(layout, self.options)])
        except ValueError:
            raise ValueError(f"layout {tuple(layout)} uses a cell outside the allowed ones") from None

    def positions(self, layout: Sequence[int]) -> np.ndarray:
        """Normalized (x, y) of each button, flattened (works for repeated cells too)."""
        return np.array([self.canvas.cell_normalized(int(c)) for c in layout]).reshape(-1)
    def _obs(self, layout=None, freq=None) -> np.ndarray:
        parts = [self.positions(self._layout if layout is None else layout)]
        if self.frequency_weighted:
            parts.insert(0, self._freq if freq is None else freq)
        return np.clip(np.concatenate(parts), 0.0, 1.0).astype(np.float32)

    def initial_observation(self) -> np.ndarray:
        """What a seeded reset observes: the initial layout, uniform frequencies."""
        return self._obs(self.initial_layout, np.full(self.n, 1.0 / self.n))

    def reward_of(self, score: LayoutScore, frequencies: np.ndarray) -> float:
        """The episode reward of a score, given the previous episode's frequencies."""
        if not score.valid:
            return FIVE_INVALID_REWARD if self.frequency_weighted else -self.duplicate_penalty
        if self.frequency_weighted:
            return float(np.exp(-float(np.dot(frequencies, score.per_button))))
        return -float(score.effort)

    # -- gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:      # a seeded reset starts over from the initial layout
            self._layout = self.initial_layout
            self._freq = np.full(self.n, 1.0 / self.n)
        if options and "layout" in options:
            self._layout = tuple(int(c) for c in options["layout"])
        return self._obs(), {"layout": self._layout}

    def step(self, action):
        layout = self.layout_of(action)
        if len(set(layout)) == len(layout):
            score = self.score(layout)
        else:
            score = LayoutScore(layout, self.duplicate_penalty,
                                (self.duplicate_penalty / self.n,) * self.n,
                                tuple(self._freq), 0.0, valid=False)
        previous = self._freq.copy()
        reward = self.reward_of(score, previous)
        if score.valid:
            self._freq = np.asarray(score.frequencies, dtype=float)
        self._layout = layout
        info = {"layout": layout, "effort": float(score.effort),
                "per_button": tuple(score.per_button), "frequencies": tuple(score.frequencies),
                "valid": bool(score.valid), "success_rate": float(score.success_rate)}
        return self._obs(), reward, True, False, info
