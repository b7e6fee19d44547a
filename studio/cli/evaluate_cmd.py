"""``python -m studio evaluate`` (effort of one layout over seeded trials) and ``python -m
studio costmap`` (effort of one press from rest in each cell, or with ``--effort endurance|strength-left``
what a long task of presses there leaves), as (JSON payload, text)."""

from __future__ import annotations

import time
from dataclasses import replace

from studio.cli.args import design_of
from studio.cli.executor_args import executor_from_args
from studio.errors import StudioError


def _effort_label(model: str) -> str:
    """What the figure is, which way is better and what it compares with."""
    from studio.glossary import measure_words
    return measure_words(model)


def _population_lines(pop, objective: str, model: str = "3cc-r") -> list[str]:
    """One line per person (mean F, or the measure ``model`` names, SD, success) and the
    population figures."""
    from studio.evaluate.endurance_words import endurance_lines

    w = pop.worst
    f = "F" if model in ("3cc-r", "ce") else model.replace("-", " ")
    lines = []
    for p in pop.people:
        lines.append(f"  {p.person.name!r} (share {p.share:.2f}): {f} = {p.evaluation.mean:.3f} "
                     f"± {p.evaluation.std:.3f}, success {p.evaluation.success_rate:.0%}"
                     + (" <- worst-off" if p is w else ""))
        lines += endurance_lines(p.evaluation.endurance, "    ")
    lines.append(f"population: mean {f} {pop.mean:.3f} (share-weighted), worst-off person "
                 f"{w.person.name!r} {w.evaluation.mean:.3f}; --objective {objective} reports "
                 + ("the mean" if objective == "mean" else f"the worst-off person's {f}"))
    return lines


def cmd_evaluate(args):
    from studio.evaluate.comfort_measures import add_measures, button_line, measure_lines
    from studio.evaluate.endurance_words import endurance_lines
    from studio.evaluate.evaluation import check_request, get_user
    from studio.evaluate.population import distinct_bodies, evaluate_population
    from studio.glossary import placement_text
    from studio.progress import Progress
    from studio.sim.scene import scene_for
    from studio.store.saved import saved_cells

    design = design_of(args)
    layout, task, _ = check_request(saved_cells([args.layout], design)[0], design, args.trials,
                                    args.effort)
    get_user(args.user, scene_for(task, design.people[0]))   # a bad user fails before the bar
    with executor_from_args(args) as executor, \
            Progress("evaluate", total=args.trials * len(distinct_bodies(design)),
                     unit="trial") as bar:
        t0 = time.perf_counter()
        pop = evaluate_population(layout.cells, design, user=args.user, trials=args.trials,
                                  seed=args.seed, effort_model=args.effort,
                                  progress=bar.update_to, executor=executor)
        wall = time.perf_counter() - t0          # what the designer waited, people and all
    several = len(design.people) > 1
    r = replace(pop.reduced(args.objective), wall_s=wall)
    measure = {"endurance": "endurance (s)", "strength-left": "strength left (fraction)"}.get(
        r.effort_model, "effort F")
    what = (("population " if several else "") + measure
            + (f" ({args.objective} over {len(design.people)} people)" if several else ""))
    lines = [f"layout {layout} (design {design.name!r}, {r.user} user, {r.trials} "
             f"trial{'s' if r.trials != 1 else ''}, "
             f"seed {r.seed})",
             f"{what} = {r.mean:.3f} ± {r.std:.3f} ({_effort_label(r.effort_model)})"
             + (f", 95% CI of the mean {r.ci95[0]:.3f}-{r.ci95[1]:.3f}" if r.ci95 else "")]
    payload = pop.to_json(args.objective) if several else r.to_json()
    add_measures(payload, pop, layout.canvas)
    lines += [f"  button {b.button + 1} {b.name!r} in cell {b.cell:2d}: F_{b.button + 1} = "
              f"{b.mean:.3f}" + (f", {b.time_s:.2f} s per transition" if b.time_s else "")
              + (_ce_zero() if r.effort_model == "ce" and round(b.mean, 3) == 0 else "")
              + "; " + button_line(pb)
              for b, pb in zip(r.per_button, payload["per_button"])]
    if r.rest_effort:
        lines.append(f"  rests between sequences: {r.rest_effort:.3f}")
    lines.append(f"success {r.success_rate:.0%} of trials (higher is better), completion time "
                 f"{r.completion_time_s:.2f} s (lower is better), wall {r.wall_s:.2f} s")
    lines += measure_lines(payload["measures"])
    if several:
        lines += [f"  {p.person.name!r}: reach excess {m['reach_excess']:.3f} of arm length"
                  for p, m in zip(pop.people, (e["measures"] for e in payload["people"]))]
    if not several:
        lines += endurance_lines(r.endurance)
    if several:
        lines += _population_lines(pop, args.objective, r.effort_model)
    payload["wall_s"] = wall
    if design.placement:            # a design with [canvas] ranges: where the canvas was
        payload["placement"] = design.placement
        lines.insert(1, "placement " + placement_text(design.placement))
    return payload, "\n".join(lines)


def _ce_zero() -> str:
    """Why a Consumed Endurance F_i prints as 0.000 (studio.sim.fatigue.CE_THRESHOLD)."""
    from studio.sim.fatigue import CE_THRESHOLD
    return (f"  (the shoulder's load stayed below Consumed Endurance's {CE_THRESHOLD * 100:g} % "
            "threshold: Rohmert's curve predicts no fatigue there, so CE counts nothing)")


def _grid_text(cells, canvas, forbidden=(), words=None) -> list[str]:
    """The map as text: a header of columns, then one line per row (top, middle and
    bottom for three rows, else row 0, 1, ...) of 'cell: value'; a forbidden cell's value
    in brackets. ``words(cell)``: its value (default F, or 'unreachable' where no trial
    pressed)."""
    def f_words(x) -> str:
        return "unreachable" if x.effort_mean is None else f"{x.effort_mean:.3f}"

    words = words or f_words
    bad = set(forbidden)
    width = len(str(canvas.n_cells - 1))
    entries = [f"{x.cell:>{width}}: " + (f"[{words(x)}]" if x.cell in bad else words(x))
               for x in cells]
    labels = (["top", "middle", "bottom"] if canvas.rows == 3
              else [f"row {r}" for r in range(canvas.rows)])
    w = max(len(e) for e in entries) + 2
    lw = max(len(t) for t in labels) + 2
    lines = [" " * lw + "".join(f"{'col ' + str(k):<{w}}" for k in range(canvas.cols)).rstrip()]
    for r in range(canvas.rows):
        row = entries[r * canvas.cols:(r + 1) * canvas.cols]
        lines.append(f"{labels[r]:<{lw}}" + "".join(f"{e:<{w}}" for e in row).rstrip())
    return lines


def _people_grids(people, canvas, forbidden=(), words=None) -> list[str]:
    """Each person's map under a line naming them, their share and the cells they cannot
    reach."""
    lines = []
    for pm in people:
        lines += [f"person {pm.person.name!r} (share {pm.share:.2f})"
                  + (f", cannot reach cells {','.join(map(str, pm.unreachable))}"
                     if pm.unreachable else ", reaches every cell") + ":",
                  *_grid_text(pm.cells, canvas, forbidden, words)]
    return lines


def cmd_costmap(args):
    from dataclasses import asdict

    from studio.evaluate.evaluation import costmap_png, costmap_task, get_user
    from studio.evaluate.population import DEFAULT_OBJECTIVE, costmap_population, distinct_bodies
    from studio.glossary import measure_words
    from studio.progress import Progress
    from studio.sim.scene import scene_for

    design = design_of(args)
    if args.effort in ("endurance", "strength-left"):      # over the design's long task
        if args.objective not in (None, "worst"):
            raise StudioError(f"--objective {args.objective} does not apply to costmap "
                              f"--effort {args.effort}: its population map is the person who "
                              "fares worst in each cell; expected --objective worst or none")
        return cmd_endurance_costmap(args, design)
    args.objective = args.objective or DEFAULT_OBJECTIVE
    task = costmap_task(design, args.button)
    get_user(args.user, scene_for(task, design.people[0]))  # a bad user fails before any work
    n = design.n_cells
    several = len(design.people) > 1
    with executor_from_args(args) as executor, \
            Progress("costmap", total=n * len(distinct_bodies(design))) as bar:
        t0 = time.perf_counter()
        maps = costmap_population(design, args.user, trials=args.trials, seed=args.seed,
                                  button=args.button, objective=args.objective,
                                  effort_model=args.effort, progress=bar.update_to,
                                  executor=executor)
        wall = time.perf_counter() - t0
    cells = maps.cells
    c = design.canvas
    forbidden = tuple(sorted(design.constraints.forbidden))
    size = task.button_sizes[0]
    if args.png:
        who = (f", population ({args.objective} over {len(design.people)} people; unreachable "
               "where anyone cannot reach)" if several else "")
        costmap_png(cells, args.png, title=f"Effort per cell, {args.user} user, "
                    f"{size:.2f} m button{who}", trials=args.trials, seed=args.seed, canvas=c,
                    forbidden=forbidden, label=None if args.effort == "3cc-r"
                    else f"F: {measure_words(args.effort)}")
    unreachable = [x.cell for x in cells if x.effort_mean is None]
    head = (f"effort F of one press from rest of a {size:.2f} m button, design "
            f"{design.name!r} (F: {measure_words(args.effort)}; rows top to bottom, the "
            "user's left first; 'cell: F')")
    if several:
        head += (f", population ({args.objective} over {len(design.people)} people; a cell "
                 "anyone cannot reach is unreachable)")
    lines = [head + ":", *_grid_text(cells, c, forbidden)]
    if several:
        lines += _people_grids(maps.people, c, forbidden)
    if forbidden:
        lines.append(f"[...]: forbidden cell (constraints.forbidden {','.join(map(str, forbidden))}"
                     "): no button may use it; the value is what a press there would cost")
    lines.append(f"mean success {sum(x.success_rate for x in cells) / n:.0%}"
                 + (f", unreachable cells {','.join(map(str, unreachable))}" if unreachable
                    else "") + f", wall {wall:.2f} s")
    payload = {"user": args.user, "trials": args.trials, "seed": args.seed,
               "design": design.ident(), "rows": c.rows, "cols": c.cols, "button_size": size,
               "cells": [asdict(x) for x in cells], "wall_s": wall}
    if several:
        payload.update(maps.summary_json())
    return payload, "\n".join(lines)


def cmd_endurance_costmap(args, design) -> tuple[dict, str]:
    """`python -m studio costmap --effort endurance|strength-left`: (JSON payload, text).
    Refuses a design without a long task or fatigue acting before any simulation."""
    from dataclasses import asdict

    from studio.evaluate.endurance_map import (
        FIGURE_WORDS,
        check_long_costmap,
        endurance_map,
        task_phrase,
    )
    from studio.evaluate.endurance_words import STRENGTH_UNIT, strength_phrase
    from studio.evaluate.evaluation import costmap_png, get_user
    from studio.evaluate.population import distinct_bodies
    from studio.progress import Progress
    from studio.sim.scene import scene_for

    model = args.effort
    task = check_long_costmap(design, model, args.button)
    get_user(args.user, scene_for(task, design.people[0]))   # a bad user fails before the bar
    n = design.n_cells
    several = len(design.people) > 1
    with executor_from_args(args) as executor, \
            Progress("costmap", total=n * len(distinct_bodies(design))) as bar:
        t0 = time.perf_counter()
        emap = endurance_map(design, model, args.user, args.trials, args.seed, args.button,
                             bar.update_to, executor=executor)
        wall = time.perf_counter() - t0
    cells = emap.cells
    c = design.canvas
    forbidden = tuple(sorted(design.constraints.forbidden))
    size = task.button_sizes[0]
    what = FIGURE_WORDS[model]
    if args.png:
        who = (f", population (the person who fares worst per cell of {len(design.people)} "
               "people)" if several else "")
        costmap_png(list(cells), args.png,
                    title=f"{model.replace('-', ' ').capitalize()} per cell, a "
                          f"{size:.2f} m button pressed {task_phrase(task)}, {args.user} "
                          f"user{who}",
                    trials=args.trials, seed=args.seed, canvas=c, forbidden=forbidden,
                    value=lambda x: x.value(model), text=lambda x: x.words(model, True),
                    label=what, higher_is_better=True)
    head = (f"{what} of a person who presses one {size:.2f} m button in each cell "
            f"{task_phrase(task)}, design {design.name!r}, {args.user} user, "
            f"{args.trials} trial{'s' if args.trials != 1 else ''}, seed {args.seed} "
            "(rows top to bottom, the user's left first; 'cell: value'"
            + ("; strength left: the weakest region, then the weakest muscle" if
               model == "strength-left" else "") + ")")
    if several:
        head += (f", population: the person who fares worst in each cell of "
                 f"{len(design.people)} people (a cell anyone cannot reach is unreachable)")
    lines = [head + ":", *_grid_text(cells, c, forbidden, lambda x: x.words(model))]
    if several:
        worst = [f"{x.cell}: {x.person}" for x in cells if x.person]
        lines.append("who fares worst: " + "; ".join(worst))
        lines += _people_grids(emap.people, c, forbidden, lambda x: x.words(model))
    if forbidden:
        lines.append(f"[...]: forbidden cell (constraints.forbidden "
                     f"{','.join(map(str, forbidden))}): no button may use it; the value is "
                     "what pressing there would leave")
    reached = [x for x in cells if x.reached]
    if reached:
        low = min(reached, key=lambda x: x.rank(model))
        lines.append(f"least {what.split(' (')[0]}: cell {low.cell}, {low.words(model)}"
                     + (f" ({low.person})" if several else "")
                     + (f"; strength left there ({STRENGTH_UNIT}): "
                        f"{strength_phrase(low.strength_left)}" if model == "endurance" else ""))
    unreachable = [x.cell for x in cells if not x.reached]
    lines.append(f"mean success {sum(x.success_rate for x in cells) / n:.0%} (higher is "
                 "better)" + (f", unreachable cells {','.join(map(str, unreachable))}"
                              if unreachable else "") + f", wall {wall:.2f} s")
    payload = {"user": args.user, "trials": args.trials, "seed": args.seed,
               "design": design.ident(), "rows": c.rows, "cols": c.cols, "button_size": size,
               "effort": model, "minutes": task.minutes, "fatigue": task.fatigue,
               "rest_s": task.rest_s, "cells": [asdict(x) for x in cells], "wall_s": wall}
    if several:
        payload.update(emap.summary_json())
    if args.png:
        payload["png"] = str(args.png)
    return payload, "\n".join(lines)
