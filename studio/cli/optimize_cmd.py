"""``python -m studio optimize``: one optimizer over the design's feasible layouts
(``studio.optimize.run_optimization``) with a progress bar on stderr, as (JSON payload, text)."""

from __future__ import annotations

from studio.cli.executor_args import executor_from_args
from studio.design.design import resolve_design
from studio.evaluate.population import evaluate_population
from studio.glossary import measure_note
from studio.optimize import OptimizeConfig, check_config, describe, open_store, run_optimization
from studio.progress import Progress
from studio.users import get_user


def cmd_optimize(args) -> tuple[dict, str]:
    """``python -m studio optimize``: run with a progress bar on stderr."""
    design = resolve_design(getattr(args, "design", None), None, args.buttons,
                            fatigue=getattr(args, "fatigue", None),
                            placement=getattr(args, "placement", None))
    config = OptimizeConfig(method=args.method, design=design, user=args.user,
                            budget=args.budget, trials=args.trials, seed=args.seed,
                            method_seed=getattr(args, "method_seed", None),
                            fresh_seeds=bool(getattr(args, "fresh_seeds", False)),
                            objective=getattr(args, "objective", "mean"),
                            batch=getattr(args, "batch", 1),
                            effort=getattr(args, "effort", "3cc-r"),
                            objectives=getattr(args, "objectives", None),
                            weights=getattr(args, "weights", None))
    check_config(config)
    get_user(config.user)          # a missing RL policy fails here, before any work
    store = open_store()
    try:
        with executor_from_args(args) as executor:
            with Progress(f"optimize {config.method}", unit="eval") as bar:
                def progress(done, total, best_effort, best_layout):
                    bar.update_to(done, total, best=f"{best_effort:.3f}",
                                  layout=",".join(map(str, best_layout)))
                result = run_optimization(config, progress=progress, store=store,
                                          executor=executor)
            payload = {**result.to_json(), "design": design.ident()}
            text = describe(result, design.button_names)
            if len(design.people) > 1 and result.best_layout is not None:
                # Every person on the best layout, on the run's trial seeds (stored: free),
                # at the best placement where the run searched placements.
                placed = design.at(result.extra["placement"]) if design.ranges else design
                pop = evaluate_population(result.best_layout, placed, config.user,
                                          config.trials, config.seed, store=store,
                                          executor=executor)
                payload.update(pop.summary_json(config.objective))
                w = pop.worst
                text += (f"\nbest layout for {len(design.people)} people (--objective "
                         f"{config.objective}; {measure_note(config.effort)}): population "
                         f"mean {pop.mean:.4f}, worst-off "
                         f"{w.person.name!r} {w.evaluation.mean:.4f}; "
                         + ", ".join(f"{p.person.name!r} {p.evaluation.mean:.4f}"
                                     for p in pop.people))
    finally:
        if store is not None:
            store.close()
    return payload, text
