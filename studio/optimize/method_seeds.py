"""How reliable a method is: rerun it with several method seeds on one objective.

For a trial seed the objective is a deterministic function of the layout, so once the
exhaustive run has put every feasible layout's trials in the store, rerunning a
method costs store lookups instead of simulations (the same code path, every
evaluation a store hit). Only the method's own seed (``method_seed``) varies::

    python -m studio optimize --method exhaustive            # fills the store once
    python -m studio.cli.method_seeds_cmd --method rl --seeds 12
    python -m studio.cli.method_seeds_cmd --method bo --seeds 6 --budget 265
    python -m studio.cli.method_seeds_cmd --design FILE --method random --seeds 5

Prints, per method seed, the evaluation at which the best layout first came within
``--gap`` of the optimum, and the gap after ``--at`` evaluations and at the end.
"""

from __future__ import annotations

import time

import numpy as np


def replay(method: str, seeds: list[int], budget: int | None = None, trials: int = 1,
           seed: int = 0, gap: float = 0.02, at: int = 265, store=None, design=None) -> dict:
    """design: a Design (None: the method's three-button design)."""
    from studio.design.design import builtin_design
    from studio.optimize import OptimizeConfig, run_optimization
    from studio.optimize.objective import Objective

    design = design if design is not None else builtin_design("method-three")
    table = Objective(design, trials=trials, seed=seed, store=store)
    refusal = table.space.exhaustive_refusal()
    if refusal is not None:              # the optimum needs every layout scored
        from studio.errors import OptimizeError
        raise OptimizeError(refusal)
    table.score_many(list(table.space.enumerate()))
    optimum = table.best_effort
    rows = []
    for s in seeds:
        t0 = time.perf_counter()
        res = run_optimization(OptimizeConfig(method, design=design, budget=budget,
                                              trials=trials, seed=seed, method_seed=s),
                               store=store)
        h = res.history
        first = next((i + 1 for i, b in enumerate(h) if b <= optimum * (1 + gap)), None)
        rows.append({"method_seed": s, "first_within_gap": first, "evaluations": res.evaluations,
                     "gap_at": 100 * (h[min(at, len(h)) - 1] / optimum - 1),
                     "gap_end": 100 * (h[-1] / optimum - 1), "best_layout": list(res.best_layout),
                     "store_hits": res.extra["store_hits"], "wall_s": time.perf_counter() - t0})
    return {"method": method, "design": design.ident(), "optimum": optimum,
            "optimum_layout": list(table.best_layout), "layouts": table.evaluations,
            "optimum_store_hits": table.store_hits,
            "gap": gap, "at": at, "runs": rows,
            "within_gap_at": sum(1 for r in rows if r["first_within_gap"] and
                                 r["first_within_gap"] <= at),
            "within_gap_end": sum(1 for r in rows if r["first_within_gap"]),
            "median_gap_at": float(np.median([r["gap_at"] for r in rows])),
            "median_gap_end": float(np.median([r["gap_end"] for r in rows]))}
