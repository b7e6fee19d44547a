"""``python -m studio placement``: one layout at every placement of a design's [canvas]
ranges (``studio.evaluate.placement``), as (JSON payload, text)."""

from __future__ import annotations

from studio.cli.executor_args import executor_from_args
from studio.design.design import resolve_design
from studio.design.task import get_task
from studio.evaluate.evaluation import check_request, check_trials, get_user
from studio.evaluate.placement import no_ranges_error, placement_map, placement_png
from studio.evaluate.population import distinct_bodies
from studio.glossary import measure_words, placement_text
from studio.progress import Progress
from studio.sim.scene import scene_for
from studio.store import Store


def cmd_placement(args) -> tuple[dict, str]:
    """`python -m studio placement`: (JSON payload, text)."""
    design = resolve_design(args.design, fatigue=getattr(args, "fatigue", None))
    if not design.ranges:
        raise no_ranges_error(design)
    check_trials(args.trials)
    check_request(args.layout, design, args.trials, args.effort)
    get_user(args.user, scene_for(get_task(design), design.people[0]))   # a bad user fails first
    n = len(design.placements()) * len(distinct_bodies(design)) * args.trials
    store = Store()
    try:
        with executor_from_args(args) as executor, \
                Progress("placement", total=n, unit="trial") as bar:
            pmap = placement_map(args.layout, design, args.user, args.trials, args.seed,
                                 args.effort, store, bar.update_to, executor=executor)
    finally:
        store.close()
    payload = pmap.to_json()
    best = payload["best"]
    several = len(design.people) > 1
    lines = [f"layout {','.join(map(str, pmap.layout))} (design {design.name!r}, {args.user} "
             f"user, {args.trials} trial(s), seed {args.seed}) at {len(pmap.placements)} "
             f"placements; F: {measure_words(args.effort)}"
             + (", population: share-weighted mean" if several else "") + ":"]
    for row in payload["placements"]:
        line = f"  {placement_text(row['placement'])}: F {row['effort_mean']:.3f}, " \
               f"success {row['success_rate']:.0%}"
        if several:
            line += " (" + "; ".join(f"{p['name']} {p['effort_mean']:.3f}"
                                     for p in row["people"]) + ")"
        lines.append(line)
    lines.append(f"lowest F{' for the population' if several else ''}: "
                 f"{placement_text(best['population']['placement'])} "
                 f"(F {best['population']['effort_mean']:.3f})")
    for p in best.get("people", []):
        lines.append(f"  {p['name']!r}: {placement_text(p['placement'])} "
                     f"(F {p['effort_mean']:.3f})")
    if args.png:
        placement_png(pmap, args.png)
        payload["png"] = str(args.png)
        lines.append(f"placement map written to {args.png}")
    lines.append(f"wall {pmap.wall_s:.1f} s")
    return payload, "\n".join(lines)
