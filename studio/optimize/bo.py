"""Bayesian optimization with Ax (method section 3.5): 15 Sobol layouts, then BO.

A layout is encoded as one unordered integer choice parameter per button
(``button_1`` ... ``button_n``, values 0-17), so Ax models each button's cell as a
category; the objective is ``effort`` (mean F, minimized). A suggestion that puts
two buttons in one cell is told the duplicate penalty without a simulation, as
the method penalizes ill-formed layouts. Ax may suggest a layout it has already
seen; the objective's cache answers it for free. Every Ax trial counts as an
iteration; ``evaluations`` counts distinct simulated layouts.
"""

from __future__ import annotations

import logging
import time
import warnings

from .base import Optimizer
from .objective import LayoutScore
from .simple import DEFAULT_SEARCH_BUDGET

SOBOL_TRIALS = 15
#: Ax trials allowed per evaluation of budget: a method that keeps proposing layouts
#: already scored (or invalid ones) ends after this many trials.
MAX_TRIALS_PER_EVALUATION = 3


def _quiet_ax() -> None:
    for name in ("ax", "botorch", "gpytorch", "linear_operator"):
        logging.getLogger(name).setLevel(logging.ERROR)
    warnings.filterwarnings("ignore", module=r"(ax|botorch|gpytorch|linear_operator)(\.|$)")


class AxBO(Optimizer):
    """Ax ``Client``: configure_experiment, configure_optimization, then
    get_next_trials / complete_trial, and get_best_parameterization at the end."""

    name = "bo"
    default_budget = DEFAULT_SEARCH_BUDGET

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        import torch
        torch.set_num_threads(1)
        _quiet_ax()
        from ax.api.client import Client
        from ax.api.configs import ChoiceParameterConfig

        self.names = [f"button_{i + 1}" for i in range(space.n_buttons)]
        self.client = Client(random_seed=seed)
        self.client.configure_experiment(
            parameters=[ChoiceParameterConfig(name=n, values=list(range(space.n_cells)),
                                              parameter_type="int", is_ordered=False)
                        for n in self.names],
            name="fatigue_layout")
        self.client.configure_optimization(objective="-effort")
        self.client.configure_generation_strategy(
            method="fast", initialization_budget=min(SOBOL_TRIALS, budget),
            initialization_random_seed=seed, initialize_with_center=False)
        self.pending: dict[tuple[int, ...], list[int]] = {}
        self.trials = 0
        self.invalid = 0
        self.repeated = 0
        self.gen_seconds: list[float] = []
        self.max_trials = max(1, budget) * MAX_TRIALS_PER_EVALUATION
        self._seen: set = set()

    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        if self.trials >= self.max_trials:
            return []
        t0 = time.perf_counter()
        trials = self.client.get_next_trials(max_trials=1)
        self.gen_seconds.append(time.perf_counter() - t0)
        out = []
        for index, params in trials.items():
            lay = tuple(int(params[n]) for n in self.names)
            self.pending.setdefault(lay, []).append(index)
            self.trials += 1
            out.append(lay)
        return out

    def report(self, layout, score: LayoutScore) -> None:
        super().report(layout, score)
        if not score.valid:
            self.invalid += 1
        elif layout in self._seen:
            self.repeated += 1
        self._seen.add(layout)
        for index in self.pending.pop(tuple(layout), []):
            self.client.complete_trial(trial_index=index, raw_data={"effort": score.effort})

    def ax_best(self) -> tuple[tuple[int, ...], float] | None:
        """Ax's own answer (best observed arm) via ``get_best_parameterization``."""
        if not self.reported:
            return None
        params, outcome, _, _ = self.client.get_best_parameterization(use_model_predictions=False)
        value = outcome["effort"]
        value = value[0] if isinstance(value, tuple) else value
        return tuple(int(params[n]) for n in self.names), float(value)

    def extra(self) -> dict:
        sobol = self.gen_seconds[:SOBOL_TRIALS]
        bo = self.gen_seconds[SOBOL_TRIALS:]
        out = {"trials": self.trials, "sobol_trials": min(self.trials, SOBOL_TRIALS),
               "invalid_trials": self.invalid, "repeated_trials": self.repeated,
               "ax_seconds": sum(self.gen_seconds),
               "ax_seconds_per_bo_iteration": (sum(bo) / len(bo)) if bo else None,
               "ax_seconds_per_sobol_iteration": (sum(sobol) / len(sobol)) if sobol else None}
        try:
            best = self.ax_best()
        except Exception as exc:        # Ax's analysis is a report, not the result
            out["ax_best_error"] = f"{type(exc).__name__}: {exc}"
        else:
            if best is not None:
                out["ax_best_layout"], out["ax_best_effort"] = list(best[0]), best[1]
        return out
