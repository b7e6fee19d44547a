"""How reliable a method is: rerun it with several method seeds on one objective.

For a trial seed the objective is a deterministic function of the layout, so once the
exhaustive run has put every feasible layout's trials in the store, rerunning a
method costs store lookups instead of simulations (the same code path, every
evaluation a store hit). Only the method's own seed (``method_seed``) varies::

    python -m studio optimize --method exhaustive            # fills the store once
    python -m studio.optimize.method_seeds --method rl --seeds 12
    python -m studio.optimize.method_seeds --method bo --seeds 6 --budget 265
    python -m studio.optimize.method_seeds --design FILE --method random --seeds 5

Prints, per method seed, the evaluation at which the best layout first came within
``--gap`` of the optimum, and the gap after ``--at`` evaluations and at the end.
"""

from __future__ import annotations

import json
import sys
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


def main(argv: list[str] | None = None) -> int:
    from studio.cliargs import Parser as _Parser
    from studio.cliargs import integer as _int
    from studio.cliargs import positive_int as _positive_int
    from studio.errors import StudioError

    p = _Parser(prog="python -m studio.optimize.method_seeds", description=__doc__.splitlines()[0])
    p.add_argument("--method", required=True)
    p.add_argument("--design", default=None, metavar="FILE",
                   help="a design file or built-in name (default: method-three)")
    p.add_argument("--seeds", type=_positive_int, default=5, help="method seeds 0..N-1")
    p.add_argument("--budget", type=_positive_int, default=None)
    p.add_argument("--trials", type=_positive_int, default=1)
    p.add_argument("--seed", type=_int, default=0, help="trial seed (the objective)")
    p.add_argument("--at", type=_positive_int, default=265)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    try:
        from studio.design.design import load_design
        from studio.optimize import _open_store
        design = load_design(args.design)
        store = _open_store()
        out = replay(args.method, list(range(args.seeds)), args.budget, args.trials, args.seed,
                     at=args.at, store=store, design=design)
    except StudioError as exc:
        sys.stderr.write(f"studio.optimize.method_seeds: error: {exc}\n")
        return 2
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    lines = [f"{out['method']} on {out['design']['name']!r}: optimum F = {out['optimum']:.4f} "
             f"at {','.join(map(str, out['optimum_layout']))} ({out['optimum_store_hits']} of "
             f"{out['layouts']:,} layouts read from the store)"]
    for r in out["runs"]:
        lines.append(f"  method seed {r['method_seed']:2d}: within {100 * out['gap']:.0f} % at "
                     f"evaluation {r['first_within_gap'] or '-'}, gap {r['gap_at']:.2f} % after "
                     f"{out['at']}, {r['gap_end']:.2f} % after {r['evaluations']} "
                     f"({r['wall_s']:.1f} s)")
    lines.append(f"within {100 * out['gap']:.0f} %: {out['within_gap_at']} of {len(out['runs'])} "
                 f"after {out['at']}, {out['within_gap_end']} at the end; median gap "
                 f"{out['median_gap_at']:.2f} % after {out['at']}, {out['median_gap_end']:.2f} % "
                 "at the end")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
