"""``python -m studio compare``: paired statistics over several layouts
(``studio.evaluate.compare``), as (JSON payload, text table)."""

from __future__ import annotations

from studio.cli.executor_args import executor_from_args
from studio.design.design import resolve_design
from studio.design.measures import HIGHER_IS_BETTER
from studio.design.task import get_task
from studio.evaluate.compare import CompareError, check_layouts, compare_layouts
from studio.evaluate.evaluation import check_trials, get_user
from studio.evaluate.population import DEFAULT_OBJECTIVE, check_objective, distinct_bodies
from studio.evaluate.result_plots import comparison_box_png
from studio.outputs import check_output
from studio.progress import Progress
from studio.sim.scene import scene_for
from studio.store import Store
from studio.store.saved import layout_names, saved_cells


def cmd_compare(args) -> tuple[dict, str]:
    """`python -m studio compare`: returns (JSON payload, text table)."""
    design = resolve_design(args.design, args.task, fatigue=getattr(args, "fatigue", None),
                            placement=getattr(args, "placement", None))
    if args.effort in HIGHER_IS_BETTER and design.task.fatigue_model != "acting":
        raise CompareError(f"--effort {args.effort} needs a long task (task.minutes in the "
                           "design) or --fatigue acting; the method's trial has no endurance")
    layouts = check_layouts(saved_cells(args.layout, design), design)
    check_trials(args.trials)
    objective = check_objective(getattr(args, "objective", DEFAULT_OBJECTIVE))
    get_user(args.user, scene_for(get_task(design), design.people[0]))
    png = check_output(args.png, ".png", "--png", CompareError) if args.png else None
    store = Store()   # sessions/studio.sqlite, or $STUDIO_SESSIONS/studio.sqlite
    n = len(layouts) * args.trials * len(distinct_bodies(design))
    try:
        names = layout_names(layouts, design, store)
        with executor_from_args(args) as executor, \
                Progress("compare", total=n, unit="trial") as bar:
            result = compare_layouts(layouts, user=args.user, task=design, trials=args.trials,
                                     seed=args.seed, store=store, progress=bar.update_to,
                                     effort_model=getattr(args, "effort", "3cc-r"),
                                     objective=objective, executor=executor)
    finally:
        store.close()
    text, payload = result.table(names), result.to_json(names)
    if png is not None:
        comparison_box_png(payload, png, names)
        text += f"\n\nbox plot written to {png}"
        payload["png"] = str(png)
    total = n
    return payload, text + (f"\n{total} trials: {result.store_hits} read from the store, "
                            f"{total - result.store_hits} simulated; wall {result.wall_s:.2f} s")
