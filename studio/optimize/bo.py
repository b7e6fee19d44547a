"""Bayesian optimization with Ax (method section 3.5): 15 Sobol layouts, then BO.

BO searches only the design's feasible layouts. A layout is encoded as one integer
parameter per button (``button_1`` ... ``button_n``, named by layout position) that
indexes the cells the button may use (``LayoutSpace.usable``, ascending): on the
method's designs every cell, so the parameter is the row-major cell number 0-17; a
forbidden cell, a cell outside a button's ``allowed`` list or another button's pinned
cell is never a value, and a pinned button is no parameter at all. The objective is
``effort`` (mean F, minimized). A suggestion that puts two buttons in one cell is told
the duplicate penalty (100, as a failed press) without a simulation, as the method
penalizes ill-formed layouts. Ax may suggest a layout it has already seen; the
objective's cache answers it for free. Every Ax trial counts as an iteration;
``evaluations`` counts distinct simulated layouts.

Ax's ``Client`` runs the workflow (configure_experiment, configure_optimization,
get_next_trials / complete_trial, get_best_parameterization). Measured here for
three buttons (planner user, the exhaustive table replayed, 265 trials, one core
shared with other work):

=====================================  ===========  ==========  =========
generation strategy                    s / trial    total       gap
=====================================  ===========  ==========  =========
Ax "fast" default (qLogNEI), integers  0.4 -> 7.2   1,021 s     6.4 %
same, analytic LogEI (the default)     0.1 -> 0.3   58 s        5.5 %
same, qLogEI                           0.1 -> 0.7   135 s       5.5 %
LogEI, unordered choice parameters     2 -> 9       > 1,500 s   14 %
=====================================  ===========  ==========  =========

so the default keeps Ax's dispatcher ("fast": Sobol, then MBM with Ax's default
GP) and swaps only the acquisition function for analytic LogEI, which lets the
method's 265 trials finish in about a minute of Ax time; the objective is
deterministic for a seed, so the noisy variant buys nothing here.
``AxBO(acquisition="default")`` and ``AxBO(encoding="choice")`` keep the others.
"""

from __future__ import annotations

import logging
import time
import warnings

from studio.optimize.base import Optimizer
from studio.optimize.objective import LayoutScore
from studio.optimize.simple import DEFAULT_SEARCH_BUDGET

SOBOL_TRIALS = 15
#: Ax trials allowed per evaluation of budget: a method that keeps proposing layouts
#: already scored (or invalid ones) ends after this many trials.
MAX_TRIALS_PER_EVALUATION = 3


def _quiet_ax() -> None:
    """Ax logs every trial at INFO through a handler on the 'ax' logger: keep stderr for
    the progress bar (errors still show)."""
    import ax  # noqa: F401  (installs the handler)
    for handler in logging.getLogger("ax").handlers:
        handler.setLevel(logging.ERROR)
    for name in ("botorch", "gpytorch", "linear_operator"):
        logging.getLogger(name).setLevel(logging.ERROR)
    warnings.filterwarnings("ignore", module=r"(ax|botorch|gpytorch|linear_operator)(\.|$)")


class AxBO(Optimizer):
    """Ax ``Client``: configure_experiment, configure_optimization, then
    get_next_trials / complete_trial, and get_best_parameterization at the end."""

    name = "bo"
    default_budget = DEFAULT_SEARCH_BUDGET
    experiment = "fatigue_layout"        # the Ax experiment's name

    def __init__(self, encoding: str = "int", acquisition: str = "logei"):
        super().__init__()
        if encoding not in ("int", "choice"):
            raise ValueError(f"encoding {encoding!r}; expected 'int' or 'choice'")
        if acquisition not in ("logei", "default"):
            raise ValueError(f"acquisition {acquisition!r}; expected 'logei' or 'default'")
        self.encoding, self.acquisition = encoding, acquisition

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        import torch
        torch.set_num_threads(1)
        _quiet_ax()
        from ax.api.client import Client
        from ax.api.configs import ChoiceParameterConfig, RangeParameterConfig

        self.options = [space.options(b) for b in range(space.n_positions)]
        # One parameter per button with a choice; a button with one usable cell is fixed.
        # A joint space's placement: one integer parameter per ranged key, its grid index
        # (``placement_up``, ...: ``JointSpace.axes``), in place of the slot position 0.
        self.axes = [(f"placement_{k}", n) for k, n in space.layouts.axes] if space.joint \
            else []
        self.names = {b: space.position_name(b) for b in range(space.n_positions)
                      if len(self.options[b]) > 1 and not (space.joint and b == 0)}
        if not self.names and not any(n > 1 for _, n in self.axes):
            from studio.errors import OptimizeError
            raise OptimizeError(f"design {space.design.name!r} has one feasible layout; "
                                "nothing for bo to search (use --method static)")
        params = [RangeParameterConfig(name=n, bounds=(0, size - 1), parameter_type="int")
                  for n, size in self.axes if size > 1]
        if self.encoding == "int":
            params += [RangeParameterConfig(name=n, bounds=(0, len(self.options[b]) - 1),
                                            parameter_type="int") for b, n in self.names.items()]
        else:
            params += [ChoiceParameterConfig(name=n, values=list(self.options[b]),
                                             parameter_type="int", is_ordered=False)
                       for b, n in self.names.items()]
        self.client = Client(random_seed=seed)
        self.client.configure_experiment(parameters=params, name=self.experiment)
        self.client.configure_optimization(objective=self.ax_objective())
        if self.acquisition == "default":
            self.client.configure_generation_strategy(
                method="fast", initialization_budget=min(SOBOL_TRIALS, budget),
                initialization_random_seed=seed, initialize_with_center=False)
        else:
            # Ax's own dispatcher ("fast": Sobol, then MBM with Ax's default GP), with
            # analytic LogEI in place of the default qLogNEI (see the module docstring).
            from ax.api.utils.generation_strategy_dispatch import (
                choose_generation_strategy,
            )
            from ax.api.utils.structs import GenerationStrategyDispatchStruct
            from botorch.acquisition.analytic import LogExpectedImprovement
            self.client.set_generation_strategy(choose_generation_strategy(
                GenerationStrategyDispatchStruct(
                    method="fast", initialization_budget=min(SOBOL_TRIALS, budget),
                    initialization_random_seed=seed, initialize_with_center=False),
                botorch_acqf_class=LogExpectedImprovement))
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
        trials = self.client.get_next_trials(max_trials=max(1, min(max_n, self.batch)))
        self.gen_seconds.append(time.perf_counter() - t0)
        out = []
        for index, params in trials.items():
            lay = self.layout_of(params)
            self.pending.setdefault(lay, []).append(index)
            self.trials += 1
            out.append(lay)
        return out

    def layout_of(self, params: dict) -> tuple[int, ...]:
        """The layout of one Ax parameterization (a fixed button keeps its one cell)."""
        cells = []
        for b, opts in enumerate(self.options):
            if b == 0 and self.axes:             # a joint space's placement, key by key
                cells.append(self.space.layouts.slot_of_axes(
                    [int(params.get(n, 0)) for n, _ in self.axes]))
            elif b not in self.names:
                cells.append(opts[0])
            elif self.encoding == "int":
                cells.append(opts[int(params[self.names[b]])])
            else:
                cells.append(int(params[self.names[b]]))
        return tuple(cells)

    def report(self, layout, score: LayoutScore) -> None:
        super().report(layout, score)
        if not score.valid:
            self.invalid += 1
        elif layout in self._seen:
            self.repeated += 1
        self._seen.add(layout)
        indices = self.pending.pop(tuple(layout), [])
        if indices:
            data = self.raw_data(score)
            for index in indices:
                self.client.complete_trial(trial_index=index, raw_data=dict(data))

    def ax_objective(self) -> str:
        """What Ax minimizes (``Client.configure_optimization``)."""
        return "-effort"

    def raw_data(self, score: LayoutScore) -> dict[str, float]:
        """The values a scored layout's trials are completed with."""
        return {"effort": score.effort}

    def ax_best(self) -> tuple[tuple[int, ...], float] | None:
        """Ax's own answer (best observed arm) via ``get_best_parameterization``."""
        if not self.reported:
            return None
        params, outcome, _, _ = self.client.get_best_parameterization(use_model_predictions=False)
        value = outcome["effort"]
        value = value[0] if isinstance(value, tuple) else value
        return self.layout_of(params), float(value)

    def extra(self) -> dict:
        sobol = self.gen_seconds[:SOBOL_TRIALS]
        bo = self.gen_seconds[SOBOL_TRIALS:]
        # ``ax_trials``: Ax's trials (suggestions); ``trials`` means trials per layout everywhere.
        out = {"encoding": self.encoding, "acquisition": self.acquisition,
               "ax_trials": self.trials, "sobol_trials": min(self.trials, SOBOL_TRIALS),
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
                if self.space.joint:        # a candidate: its placement, then its layout
                    p, layout = self.space.layouts.split(best[0])
                    out["ax_best_layout"] = list(layout)
                    out["ax_best_placement"] = self.space.layouts.placement(p)
        return out
