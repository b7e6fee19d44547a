"""Multi-objective Bayesian optimization with Ax (``optimize --method bo --objectives ...``).

The layout encoding, the Sobol start and the handling of repeated cells are those of
``bo.AxBO``; what changes is the goal: Ax's ``Client`` is configured with several
objectives (``configure_optimization(objective="-effort, -time")``, every measure
minimized) and each trial is completed with every objective's value (effort and time
from the same trials; neck and reach from geometry, ``Objective.measures``). Ax's
dispatcher ("fast": Sobol, then MBM with Ax's default GP per metric) then chooses its
multi-objective acquisition (qLogNEHVI) with objective thresholds it infers. A layout
with a repeated cell is told, for each objective, the worst value any valid layout has
shown so far (effort: the duplicate penalty), so the models see it as a poor layout
without a simulation.

The front this method returns is the non-dominated set of the layouts it scored
(``fronts.front_extra``), with Ax's own in-sample Pareto frontier
(``get_pareto_frontier(use_model_predictions=False)``) in ``extra`` beside it.
"""

from __future__ import annotations

import time

from studio.optimize.bo import SOBOL_TRIALS, AxBO
from studio.optimize.objective import DUPLICATE_PENALTY, LayoutScore

#: Default evaluations of multi-objective BO (the Sobol start included). Not measured at
#: this size: on a 36-layout design on two loaded cores, 25 evaluations took about 5
#: minutes of Ax time (most of it the first BO step), so this default is slow here.
DEFAULT_MOBO_BUDGET = 100

#: What a repeated-cell layout is told before any valid layout has been seen.
FIRST_PENALTY = {"effort": DUPLICATE_PENALTY, "time": 60.0, "neck": 90.0, "reach": 1.0}


class AxMOBO(AxBO):
    """Ax ``Client`` with several objectives; ``measures(score) -> {name: value}`` gives
    each objective's value of a scored layout (as minimized)."""

    name = "bo"
    default_budget = DEFAULT_MOBO_BUDGET
    experiment = "fatigue_layout_front"

    def __init__(self, objectives: tuple[str, ...], measures=None):
        # AxBO's int encoding and Ax's own dispatcher, which picks the MOO acquisition.
        super().__init__(encoding="int", acquisition="default")
        self.objectives = tuple(objectives)
        self.measures = measures
        self._worst: dict[str, float] = {}

    def ax_objective(self) -> str:
        return ", ".join(f"-{k}" for k in self.objectives)

    def raw_data(self, score: LayoutScore) -> dict[str, float]:
        """Each objective's value told to Ax for a scored layout."""
        if score.valid:
            m = self.measures(score)
            out = {k: float(m[k]) for k in self.objectives}
            for k, v in out.items():
                self._worst[k] = max(self._worst.get(k, v), v)
            return out
        return {k: (DUPLICATE_PENALTY if k == "effort" else
                    self._worst.get(k, FIRST_PENALTY[k])) for k in self.objectives}

    def extra(self) -> dict:
        sobol = self.gen_seconds[:SOBOL_TRIALS]
        bo = self.gen_seconds[SOBOL_TRIALS:]
        out = {"encoding": "int", "acquisition": "ax-default-moo",
               "ax_trials": self.trials, "sobol_trials": min(self.trials, SOBOL_TRIALS),
               "invalid_trials": self.invalid, "repeated_trials": self.repeated,
               "ax_seconds": sum(self.gen_seconds),
               "ax_seconds_per_bo_iteration": (sum(bo) / len(bo)) if bo else None,
               "ax_seconds_per_sobol_iteration": (sum(sobol) / len(sobol)) if sobol else None}
        if self.reported:
            t0 = time.perf_counter()
            try:
                frontier = self.client.get_pareto_frontier(use_model_predictions=False)
            except Exception as exc:       # Ax's analysis is a report, not the result
                out["ax_front_error"] = f"{type(exc).__name__}: {exc}"
            else:
                out["ax_front"] = sorted({tuple(self.layout_of(p)) for p, *_ in frontier})
                out["ax_front"] = [list(lay) for lay in out["ax_front"]]
                if self.space.joint:        # candidates: their layouts, placements apart
                    split = [self.space.layouts.split(c) for c in out["ax_front"]]
                    out["ax_front"] = [list(lay) for _, lay in split]
                    out["ax_front_placements"] = [self.space.layouts.placement(p)
                                                  for p, _ in split]
            out["ax_front_seconds"] = time.perf_counter() - t0
        return out
