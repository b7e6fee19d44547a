"""The report: one self-contained HTML file that shows why a layout won (``python -m studio
report``, ``studio.cli.check_report``; the studio's Compare tab offers it as a download).

``build_report`` evaluates the layouts of any design on the same seeded trials for every
person of the design (``compare_layouts`` over the population: Friedman over all,
two-sided Wilcoxon per pair with Holm's correction, pairing person x seed blocks; trials
come from the store when it holds them; one layout: ``population.evaluate_population``),
and every person's cost map (``population.costmap_population``); ``render_html`` turns
that into one page with these sections (element ids in brackets):

summary (``summary``), each layout drawn on the canvas with F, F_i and times (``layouts``),
the comparison table and tests (``comparison``), box plots (``boxplots``), the cost map
(``costmap``: the population's, and each person's with several people), the design: its
canvas drawn with the grid, forbidden and pinned cells, the buttons at their sizes, the
task's sequences, constraints and people (``design``), the population breakdown
(``people``) and how it was computed (``provenance``). ``objective`` ('mean' or 'worst')
is the population figure every F of the page reports with several people (one person:
both are that person's F).

The page needs no network: plotly's script is embedded once (``plotly.offline.get_plotlyjs``),
the layouts are inline SVG, nothing is loaded from a URL. Numbers and tests come from the
evaluation and compare modules; the figures from ``studio.evaluate.result_plots``.
"""

from __future__ import annotations

import html
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Sequence

from studio.design.comfort import NECK_SOURCE
from studio.design.describe import check_report
from studio.design.design import Design, builtin_design
from studio.design.geometry import Layout
from studio.errors import StudioError
from studio.evaluate.comfort_measures import button_measures, population_measures
from studio.evaluate.compare import (
    ALPHA,
    Comparison,
    _p,
    _p_eq,
    check_layouts,
    compare_layouts,
)
from studio.evaluate.endurance_words import endurance_lines
from studio.evaluate.evaluation import (
    CellCost,
    Evaluation,
    check_trials,
    costmap_task,
    get_user,
)
from studio.evaluate.evaluation import check_request as check_evaluation
from studio.evaluate.population import (
    DEFAULT_OBJECTIVE,
    Population,
    PopulationCostmap,
    check_objective,
    costmap_population,
    distinct_bodies,
    evaluate_population,
)
from studio.evaluate.result_plots import comparison_box_figure, costmap_figure
from studio.glossary import figure_note, measure_words, success_note
from studio.outputs import check_output
from studio.provenance import git_commit, machine, versions
from studio.sim.scene import scene_for
from studio.store import Store

SECTIONS = ("summary", "layouts", "comparison", "boxplots", "costmap", "design", "people",
            "provenance")


class ReportError(StudioError):
    """A report that cannot be written as asked (bad output path, names that do not fit)."""


@dataclass(frozen=True)
class Report:
    """Everything the page shows; ``render_html`` only formats it."""

    design: Design
    names: tuple[str, ...]
    user: str
    task: str
    trials: int
    seed: int
    costmap_trials: int
    evaluations: tuple[Evaluation, ...]
    comparison: Comparison | None           # None for a single layout
    populations: tuple[Population, ...]
    costmaps: PopulationCostmap
    created: str
    command: str
    wall_s: float
    objective: str = DEFAULT_OBJECTIVE

    @property
    def seeds(self) -> tuple[int, int]:
        return self.seed, self.seed + self.trials - 1

    @property
    def several_people(self) -> bool:
        return len(self.design.people) > 1

    @property
    def costmap(self) -> tuple[CellCost, ...]:
        """The population's cost map (a cell anyone cannot reach is unreachable)."""
        return self.costmaps.cells

    @property
    def best(self) -> int:
        """Index of the layout with the lowest F (the population figure)."""
        return min(range(len(self.evaluations)), key=lambda j: self.evaluations[j].mean)

    def tradeoffs(self) -> list[dict]:
        """Each layout's effort, time, neck and reach (as the cards show them) and whether
        it is on the Pareto front of effort, time and neck among the report's layouts."""
        from studio.evaluate.dominance import non_dominated

        rows = []
        for n, e, pop in zip(self.names, self.evaluations, self.populations):
            m = population_measures(pop, self.design.canvas)[0]
            rows.append({"name": n, "layout": list(e.layout), "effort": e.mean,
                         "time_s": m["time_s"], "neck_excess_deg": m["neck_excess_deg"],
                         "reach_excess": m["reach_excess"]})
        keep = set(non_dominated([(r["effort"], r["time_s"], r["neck_excess_deg"])
                                  for r in rows]))
        for j, r in enumerate(rows):
            r["on_front"] = j in keep
        return rows

    def summary_json(self) -> dict:
        """What `report --json` prints besides the output path."""
        layouts = []
        front = {r["name"]: r["on_front"] for r in self.tradeoffs()}
        for n, e, pop in zip(self.names, self.evaluations, self.populations):
            x = {"name": n, "layout": list(e.layout), "effort": {"mean": e.mean, "std": e.std},
                 "success_rate": e.success_rate,
                 "measures": population_measures(pop, self.design.canvas)[0],
                 "on_front": front[n]}
            if self.several_people:
                x.update(pop.summary_json(self.objective))
            layouts.append(x)
        return {"design": self.design.ident(), "user": self.user, "task": self.task,
                "trials": self.trials, "seed": self.seed, "costmap_trials": self.costmap_trials,
                "objective": self.objective, "people": [p.name for p in self.design.people],
                "layouts": layouts,
                "front": {"objectives": ["effort", "time", "neck"],
                          "names": [n for n, on in front.items() if on]},
                "comparison": self.comparison.to_json(self.names) if self.comparison else None,
                "costmap": {"cells": [asdict(c) for c in self.costmap],
                            **(self.costmaps.summary_json() if self.several_people else {})},
                "sections": list(SECTIONS), "wall_s": self.wall_s}


def check_request(layouts: Sequence[Layout | str | tuple], design: Design | None, user: str,
                  trials: int, names: Sequence[str] | None,
                  objective: str = DEFAULT_OBJECTIVE
                  ) -> tuple[Design, list[Layout], tuple[str, ...]]:
    """Validate a report before any simulation: (design, layouts, names) or a StudioError
    (layouts against the design's grid and constraints, its people, the user, the objective)."""
    design = design if design is not None else builtin_design("method-three")
    trials = check_trials(trials)
    check_objective(objective)
    if not layouts:
        raise ReportError("no layout given; expected --layout once per layout")
    if len(layouts) == 1:
        out = [check_evaluation(layouts[0], design, trials, "3cc-r")[0]]
    else:
        out = check_layouts(layouts, design)
    get_user(user, scene_for(costmap_task(design), design.people[0]))
    names = tuple(names) if names else tuple(str(lay) for lay in out)
    if len(names) != len(out) or len(set(names)) != len(names):
        raise ReportError(f"{len(names)} names for {len(out)} layouts; expected one distinct "
                          "name per layout")
    return design, out, names


def build_report(layouts: Sequence[Layout | str | tuple], design: Design | None = None,
                 user: str = "planner", trials: int = 30, seed: int = 0,
                 costmap_trials: int = 3, names: Sequence[str] | None = None,
                 store: Store | None = None, command: str = "",
                 progress: Callable[[int, int], None] | None = None,
                 objective: str = DEFAULT_OBJECTIVE, executor=None) -> Report:
    """Evaluate, compare and map every person of ``design`` (default: method-three).

    progress(done, total) counts trials, then cost-map cells, over the distinct bodies.
    executor: where the trials run (``studio.evaluate.executors``; None: this process).
    """
    design, layouts, names = check_request(layouts, design, user, trials, names, objective)
    costmap_trials = check_trials(costmap_trials)
    t0 = time.perf_counter()
    bodies = len(distinct_bodies(design))
    n_trials = len(layouts) * trials * bodies
    total = n_trials + design.n_cells * bodies
    tick = (lambda base: (lambda d, _n: progress(base + d, total))) if progress else None
    if len(layouts) > 1:
        comparison = compare_layouts(layouts, user=user, task=design, trials=trials, seed=seed,
                                     store=store, progress=tick(0) if tick else None,
                                     objective=objective, executor=executor)
        pops, evaluations = comparison.populations, comparison.evaluations
    else:
        comparison = None
        pops = (evaluate_population(layouts[0], design, user, trials, seed, store=store,
                                    progress=tick(0) if tick else None, executor=executor),)
        evaluations = (pops[0].reduced(objective),)
    maps = costmap_population(design, user, trials=costmap_trials, seed=seed,
                              objective=objective,
                              progress=tick(n_trials) if tick else None, executor=executor)
    return Report(design=design, names=names, user=evaluations[0].user,
                  task=evaluations[0].task, trials=trials, seed=seed,
                  costmap_trials=costmap_trials, evaluations=tuple(evaluations),
                  comparison=comparison, populations=tuple(pops), costmaps=maps,
                  created=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  command=command, wall_s=time.perf_counter() - t0, objective=objective)


# -- rendering ----------------------------------------------------------------------------

def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _table(head: Sequence[str], rows: Sequence[Sequence], cls: str = "") -> str:
    th = "".join(f"<th>{_e(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _f(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _colour(value: float, top: float) -> str:
    """Viridis colour of value / top (plotly's colour scale)."""
    from plotly.colors import sample_colorscale

    return sample_colorscale("Viridis", [min(max(value / top, 0.0), 1.0) if top > 0 else 0.0])[0]


def layout_svg(design: Design, evaluation: Evaluation, top: float, width_px: int = 440) -> str:
    """The canvas as the user sees it (left = user's left): grid, cell numbers, and each button
    at its cell with its size, name and F_i; buttons coloured by F_i / top (viridis)."""
    c = design.canvas
    s = width_px / c.width
    w, h = width_px, c.height * s
    cw, ch = c.cell_width * s, c.cell_height * s
    parts = [f'<svg class="canvas" viewBox="-1 -1 {w + 2:.1f} {h + 2:.1f}" width="{w + 2:.0f}" '
             f'height="{h + 2:.0f}" role="img">',
             f"<title>{_e(design.name)}: layout {_e(','.join(map(str, evaluation.layout)))}</title>",
             f'<rect x="0" y="0" width="{w:.1f}" height="{h:.1f}" class="board"/>']
    for k in range(1, c.cols):
        parts.append(f'<line x1="{k * cw:.1f}" y1="0" x2="{k * cw:.1f}" y2="{h:.1f}" class="grid"/>')
    for r in range(1, c.rows):
        parts.append(f'<line x1="0" y1="{r * ch:.1f}" x2="{w:.1f}" y2="{r * ch:.1f}" class="grid"/>')
    for b in evaluation.per_button:
        button = design.buttons[b.button]
        r, k = divmod(b.cell, c.cols)
        cx, cy, side = (k + 0.5) * cw, (r + 0.5) * ch, button.size * s
        parts.append(f'<rect x="{cx - side / 2:.1f}" y="{cy - side / 2:.1f}" width="{side:.1f}" '
                     f'height="{side:.1f}" rx="3" class="button" '
                     f'fill="{_colour(b.mean, top)}"/>')
        for dy, text, cls in ((-9, button.name, "bname"), (4, f"{button.size:.2f} m", "bsize"),
                              (16, f"F {b.mean:.2f}", "bf")):
            parts.append(f'<text x="{cx:.1f}" y="{cy + dy:.1f}" class="{cls}">{_e(text)}</text>')
    for cell in range(c.n_cells):      # on top, so a button never hides its cell's number
        r, k = divmod(cell, c.cols)
        parts.append(f'<text x="{k * cw + 3:.1f}" y="{r * ch + 11:.1f}" class="cellno">{cell}</text>')
    parts.append("</svg>")
    return "".join(parts)


def _figure_html(fig, div_id: str) -> str:
    import plotly.io as pio

    return pio.to_html(fig, full_html=False, include_plotlyjs=False, div_id=div_id,
                       config={"displaylogo": False, "responsive": True})


def _sequences(design: Design) -> list[str]:
    names = design.button_names
    return [" &rarr; ".join(_e(names[b]) for b in s.presses) + f" &times; {s.count}"
            for s in design.task.sequences]


def _figure_name(rep: Report) -> str:
    """What F means on this page: one person's, or the population figure under the objective."""
    if not rep.several_people:
        return "mean effort F"
    return ("population F (share-weighted mean of each person's mean F)"
            if rep.objective == "mean" else "population F (the worst-off person's mean F)")


def _figures_note(rep: Report) -> str:
    """What every figure of the page is, its unit and which way is better (the words the
    command line prints: ``studio.glossary.measure_words``)."""
    return (f'<p class="units">F: {_e(measure_words())}; F_i: {_e(figure_note("F_i"))}; '
            f'{_e(success_note())}; completion: {_e(figure_note("time"))}.</p>')


def _section_summary(rep: Report) -> str:
    evs = rep.evaluations
    people = ""
    if rep.several_people:
        people = (f"<p>{len(rep.design.people)} people, each pressing on the same trial seeds; "
                  f"F below is the {_e(_figure_name(rep))} (<code>--objective "
                  f"{_e(rep.objective)}</code>). The People section has each person's "
                  "F.</p>")
    if len(evs) == 1:
        e = evs[0]
        return people + (f"<p><b>{_e(rep.names[0])}</b>: {_e(_figure_name(rep))} = "
                         f"{e.mean:.3f} (SD {e.std:.3f}) over {rep.trials} trials, success "
                         f"{e.success_rate:.0%}.</p>") + _figures_note(rep)
    best = rep.best
    lines = [people, f"<p><b>{_e(rep.names[best])}</b> has the lowest {_e(_figure_name(rep))}: "
             f"F = {evs[best].mean:.3f} (SD {evs[best].std:.3f}) over {rep.trials} trials, against "
             + ", ".join(f"{_e(n)} {e.mean:.3f}" for j, (n, e) in enumerate(zip(rep.names, evs))
                         if j != best) + ".</p>"]
    lines.append(_figures_note(rep))
    if rep.comparison is not None:
        lines.append('<p class="verdict">In words: ' + "; ".join(
            _e(v.sentence()) for v in rep.comparison.verdicts(rep.names)) + ".</p>")
    return "".join(lines)


def design_svg(design: Design, width_px: int = 520) -> str:
    """The design's canvas as the user sees it (left = user's left): the grid with cell
    numbers, forbidden cells hatched, each pinned button drawn in its cell at its size, and
    below the canvas every button at the same scale with its name and size."""
    c = design.canvas
    s = width_px / c.width
    w, h = width_px, c.height * s
    cw, ch = c.cell_width * s, c.cell_height * s
    k = design.constraints
    names = design.button_names
    legend_h = max(b.size for b in design.buttons) * s + 34
    parts = [f'<svg class="canvas design" viewBox="-1 -1 {w + 2:.1f} {h + legend_h + 2:.1f}" '
             f'width="{w + 2:.0f}" height="{h + legend_h + 2:.0f}" role="img">',
             f"<title>{_e(design.name)}: canvas {c.width:.2f} x {c.height:.2f} m, "
             f"{c.rows} x {c.cols} grid</title>",
             '<defs><pattern id="hatch" width="6" height="6" patternUnits="userSpaceOnUse" '
             'patternTransform="rotate(45)"><line x1="0" y1="0" x2="0" y2="6" '
             'class="hatch"/></pattern></defs>',
             f'<rect x="0" y="0" width="{w:.1f}" height="{h:.1f}" class="board"/>']
    for cell in k.forbidden:
        r, q = divmod(cell, c.cols)
        parts.append(f'<rect x="{q * cw:.1f}" y="{r * ch:.1f}" width="{cw:.1f}" height="{ch:.1f}" '
                     f'class="forbidden" fill="url(#hatch)"><title>cell {cell}: forbidden'
                     f'</title></rect>')
    for q in range(1, c.cols):
        parts.append(f'<line x1="{q * cw:.1f}" y1="0" x2="{q * cw:.1f}" y2="{h:.1f}" class="grid"/>')
    for r in range(1, c.rows):
        parts.append(f'<line x1="0" y1="{r * ch:.1f}" x2="{w:.1f}" y2="{r * ch:.1f}" class="grid"/>')
    for b, cell in k.pinned:
        r, q = divmod(cell, c.cols)
        cx, cy, side = (q + 0.5) * cw, (r + 0.5) * ch, design.buttons[b].size * s
        parts.append(f'<rect x="{cx - side / 2:.1f}" y="{cy - side / 2:.1f}" width="{side:.1f}" '
                     f'height="{side:.1f}" rx="3" class="pinned"/>')
        parts.append(f'<text x="{cx:.1f}" y="{cy + 4:.1f}" class="bname">{_e(names[b])} '
                     f"(pinned)</text>")
    for cell in range(c.n_cells):
        r, q = divmod(cell, c.cols)
        parts.append(f'<text x="{q * cw + 3:.1f}" y="{r * ch + 11:.1f}" class="cellno">{cell}</text>')
    x = 4.0
    top = h + 10
    for b in design.buttons:
        side = b.size * s
        if x + side > w:
            break
        parts.append(f'<rect x="{x:.1f}" y="{top:.1f}" width="{side:.1f}" height="{side:.1f}" '
                     f'rx="3" class="legend"/>')
        parts.append(f'<text x="{x + side / 2:.1f}" y="{top + side + 11:.1f}" class="bname">'
                     f"{_e(b.name)}</text>")
        parts.append(f'<text x="{x + side / 2:.1f}" y="{top + side + 22:.1f}" class="bsize">'
                     f"{b.size:.2f} m</text>")
        x += max(side, 7.0 * len(b.name) + 6) + 14
    parts.append("</svg>")
    return "".join(parts)


def _section_design(rep: Report) -> str:
    d = rep.design
    payload, _text = check_report(d)
    c = payload["canvas"]
    canvas = _table(["width", "height", "distance", "right", "up", "tilt", "grid", "cell"],
                    [[f"{c['width']:.2f} m", f"{c['height']:.2f} m", f"{c['distance']:.2f} m",
                      f"{c['right']:+.2f} m", f"{c['up']:+.2f} m", f"{c['tilt']:g}&deg;",
                      f"{c['rows']} &times; {c['cols']}",
                      f"{c['cell_width']:.3f} &times; {c['cell_height']:.3f} m"]])
    buttons = _table(["#", "button", "size", "presses per trial", "cells allowed"],
                     [[i + 1, _e(b["name"]), f"{b['size']:.3f} m", b["presses_per_trial"],
                       b["cells_allowed"]] for i, b in enumerate(payload["buttons"])])
    k = d.constraints
    names = d.button_names
    cons = ([f"{_e(names[b])} pinned to cell {cell}" for b, cell in k.pinned]
            + ([f"cells {', '.join(map(str, k.forbidden))} forbidden"] if k.forbidden else [])
            + [f"{_e(names[b])} only in cells {', '.join(map(str, cells))}"
               for b, cells in k.allowed]) or ["none"]
    people = _table(["person", "arm", "body", "strength", "share"],
                    [[_e(p["name"]), _e(p["arm"]),
                      (f"{_e(p['sex'])}, percentile {p['percentile']:g}" if p["sex"]
                       else "the model as built"), f"&times;{p['strength']:g}",
                      f"{p['share']:.2f}"] for p in payload["people"]])
    return (f"<p>Design <b>{_e(d.name)}</b>, hash <code>{_e(d.hash)}</code>; "
            f"{payload['feasible_layouts']:,} layouts satisfy its constraints.</p>"
            f"<h3>Canvas</h3>{design_svg(d)}"
            "<p>The canvas as the user sees it (left is the user's left), cells numbered row "
            "by row from the top left; hatched cells are forbidden, pinned buttons are drawn "
            "in their cells; below it every button at the same scale.</p>"
            f"{canvas}<h3>Buttons</h3>{buttons}"
            f"<h3>Task</h3><ul>" + "".join(f"<li>{s}</li>" for s in _sequences(d)) + "</ul>"
            f"<p>{d.task.presses_per_trial} presses per trial, sequences in an order drawn from "
            f"the trial seed, from rest with fresh muscles"
            + (f", {d.task.rest_s:g} s of rest between sequences" if d.task.rest_s else "")
            + ".</p>"
            "<h3>Constraints</h3><ul>" + "".join(f"<li>{x}</li>" for x in cons) + "</ul>"
            f"<h3>People</h3>{people}")


def _section_layouts(rep: Report) -> str:
    d = rep.design
    top = max(b.mean for e in rep.evaluations for b in e.per_button)
    cards = []
    for j, (name, e) in enumerate(zip(rep.names, rep.evaluations)):
        ci = f", 95% CI {e.ci95[0]:.3f}-{e.ci95[1]:.3f}" if e.ci95 else ""
        # Seconds per button: shown when the evaluation reports them (per_button[].time_s).
        times = [getattr(b, "time_s", None) for b in e.per_button]
        timed = any(t is not None for t in times)
        pop = rep.populations[j]
        m, _ = population_measures(pop, d.canvas)
        comfort = [dict(r[0], reach_excess=max(x["reach_excess"] for x in r)) for r in zip(
            *[button_measures(d.canvas, e.layout, p.person) for p in pop.people])]
        rows = []
        for b, t, c in zip(e.per_button, times, comfort):
            rows.append([_e(d.buttons[b.button].name), b.cell, f"{d.buttons[b.button].size:.3f} m",
                         f"{b.mean:.3f}", f"{b.mean / e.mean:.0%}" if e.mean else "-"]
                        + ([_f(t, 2)] if timed else [])
                        + [f"{c['neck_pitch_deg']:+.1f} / {c['neck_yaw_deg']:+.1f}",
                           f"{c['neck_excess_deg']:.1f}", f"{c['reach_excess']:.3f}"])
        table = _table(["button", "cell", "size", "F_i", "share of F"]
                       + (["time (s)"] if timed else [])
                       + ["neck pitch / yaw (degrees)", "neck excess (degrees)",
                          "reach excess (of arm length)"], rows)
        measures_html = (f'<p class="measures">completion time <b>{m["time_s"]:.2f}</b> '
                         f'&plusmn; {m["time_sd_s"]:.2f} s (SD over trials) &middot; neck excess '
                         f'<b>{m["neck_excess_deg"]:.1f}</b> degrees &middot; reach excess '
                         f'<b>{m["reach_excess"]:.3f}</b> of arm length (all three: lower is '
                         "better, 0 inside the comfortable range)</p>")
        people = ""
        if rep.several_people:
            w = pop.worst
            people = (f"<br>population mean F {pop.mean:.3f}; worst-off person "
                      f"{_e(w.person.name)}: {w.evaluation.mean:.3f}")
        cards.append(
            f'<div class="card" id="layout-{j}"><h3>{_e(name)}</h3>'
            f'<p class="cells">cells {_e(",".join(map(str, e.layout)))} (button order)</p>'
            f"{layout_svg(d, e, top)}"
            f'<p class="f">F = <b>{e.mean:.3f}</b> &plusmn; {e.std:.3f} (SD){ci}<br>'
            f"success {e.success_rate:.0%} of trials, completion {e.completion_time_s:.2f} s "
            f"per trial{people}</p>{measures_html}{_endurance_html(e)}{table}</div>")
    return ("<p>Each canvas as the user sees it (left is the user's left), cells numbered "
            "row by row from the top left. Buttons are drawn at their size and coloured by "
            "their F_i (viridis, the same scale for every layout). F sums C_eff (3CC-r) over "
            "a trial; F_i sums the transition into button i; completion is the mean seconds "
            "to press every button. Beside effort: the completion time (mean and SD over trials, "
            "seconds), the neck excess (how far the head pitch or yaw needed to look at a "
            f"button from the eye point leaves the comfortable range, degrees; {_e(NECK_SOURCE)}) "
            "and the reach excess (how far a button lies beyond the straight-arm reach from "
            "the shoulder, as a fraction of the arm's shoulder-to-grip length; with several "
            "people, the largest over them); lower is better for all three."
            + (f" With several people every F here is the {_e(_figure_name(rep))}."
               if rep.several_people else "") + "</p>" + _figures_note(rep)
            + f'<div class="cards">{"".join(cards)}</div>{_tradeoffs_html(rep)}')


def _tradeoffs_html(rep: Report) -> str:
    """The report's layouts by effort, time and neck, the non-dominated ones marked."""
    rows = rep.tradeoffs()
    table = _table(["layout", "cells", "F", "time (s)", "neck excess (degrees)",
                    "reach excess (of arm length)", "on the front"],
                   [[_e(r["name"]), _e(",".join(map(str, r["layout"]))), f"{r['effort']:.3f}",
                     f"{r['time_s']:.2f}", f"{r['neck_excess_deg']:.1f}",
                     f"{r['reach_excess']:.3f}", "&#9733; yes" if r["on_front"] else "no"]
                    for r in rows], cls="tradeoffs")
    return ('<h3 id="tradeoffs">Trade-offs</h3><p>A layout is on the front when no other '
            "layout of this report is no worse in F, completion time and neck excess and "
            "better in one (all lower is better); <code>python -m studio optimize --method "
            "exhaustive --objectives effort,time,neck</code> finds the front over every "
            f"feasible layout.</p>{table}")


def _section_costmap(rep: Report) -> str:
    size = rep.design.buttons[_costmap_button(rep.design)].size
    head = (f"<p>One {size:.2f} m button (the design's most pressed button's size) pressed "
            f"from rest in each cell, {rep.costmap_trials} trial(s) per cell, {rep.user} user. "
            "Low F marks cells that are cheap to reach; a cell no trial pressed is "
            "unreachable.")
    if not rep.several_people:
        ok = sum(c.success_rate for c in rep.costmap) / len(rep.costmap)
        return (head + f" Mean success {ok:.0%}.</p>"
                + _figure_html(costmap_figure(rep.costmap, rep.design.canvas), "costmap-figure"))
    maps = rep.costmaps
    blocked = {k: maps.unreachable_for(k) for k in range(rep.design.n_cells)}
    rows = [[f"cell {k}", _e(", ".join(who))] for k, who in blocked.items() if who]
    parts = [head + f" The population's map holds the {_e(_figure_name(rep))} in a cell only "
             "where every person reaches it; a cell anyone cannot reach is unreachable "
             "for the population.</p>",
             _figure_html(costmap_figure(rep.costmap, rep.design.canvas,
                                         title="Population: effort of one press from rest"),
                          "costmap-figure"),
             (_table(["cell", "unreachable for"], rows) if rows else
              "<p>Every person reaches every cell.</p>")]
    for i, pm in enumerate(maps.people):
        parts.append(_figure_html(costmap_figure(pm.cells, rep.design.canvas, height=260,
                                                 title=f"{pm.person.name} (share "
                                                 f"{pm.share:.2f})"),
                                  f"costmap-person-{i}"))
    return "".join(parts)


def _costmap_button(design: Design) -> int:
    """The button whose size the cost map presses (``evaluation.costmap_task``'s default)."""
    counts = design.task.press_counts(design.n_buttons)
    return max(range(design.n_buttons), key=lambda b: (counts[b], -b))


def _section_comparison(rep: Report) -> str:
    cmp = rep.comparison
    if cmp is None:
        return "<p>One layout: nothing to compare. Give two or more layouts for the tests.</p>"
    j = cmp.to_json()
    name_of = {tuple(x["layout"]): n for n, x in zip(rep.names, j["layouts"])}
    rows = [[_e(n), _e(",".join(map(str, x["layout"]))), f"{x['effort']['mean']:.3f}",
             f"{x['effort']['std']:.3f}", f"{x['success_rate']:.0%}",
             f"{x['completion_time_s']:.2f}"] for n, x in zip(rep.names, j["layouts"])]
    table = _table(["layout", "cells", "mean F", "SD", "success", "completion (s)"], rows)
    f = j["friedman"]
    friedman = (f"Friedman &chi;&sup2;({f['df']}) = {f['chi2']:.3f}, p {_e(_p_eq(f['p']))}"
                + (f" ({_e(f['note'])})" if f["note"] else "")
                if f["chi2"] is not None else f"Friedman: not defined ({_e(f['note'])})")
    pairs = _table(["A", "B", "mean A - B", "W", "p", "p (Holm)", f"significant ({j['alpha']:g})"],
                   [[_e(name_of[tuple(w["a"])]), _e(name_of[tuple(w["b"])]),
                     f"{w['mean_diff']:+.3f}", _f(w["statistic"], 1), _e(_p(w["p"])),
                     _e(_p(w["p_holm"])), ("yes" if w["significant"] else "no")
                     + (f" ({_e(w['note'])})" if w["note"] else "")]
                    for w in j["wilcoxon"]], cls="pairs")
    return (f"<p>{rep.trials} paired trials per layout (trial seeds {rep.seeds[0]}-"
            f"{rep.seeds[1]}: trial i of every layout sees the same noise draws).</p>{table}"
            f"{_figures_note(rep)}"
            f"<p>{friedman}</p><h3>Wilcoxon signed-rank, two-sided, Holm-corrected over "
            f"{len(j['wilcoxon'])} pair(s)</h3>{pairs}"
            "<details><summary>As <code>python -m studio compare</code> prints it</summary>"
            f"<pre>{_e(cmp.table())}</pre></details>")


def _section_boxplots(rep: Report) -> str:
    payload = (rep.comparison.to_json() if rep.comparison is not None else
               {"layouts": [{"layout": list(e.layout),
                             "effort": {"per_trial": list(e.per_trial)}} for e in rep.evaluations],
                "trials": rep.trials, "user": rep.user, "friedman": {}})
    return _figure_html(comparison_box_figure(payload, rep.names), "boxplot-figure")


def _endurance_html(e: Evaluation) -> str:
    """A long task's endurance and strength left, in words (``endurance_lines``); with
    several people, those of the person whose arm gives out first."""
    if e.endurance is None:
        return ""
    who = f" ({_e(e.endurance['person'])}, whose arm tires first)" if "person" in e.endurance \
        else ""
    return (f'<p class="f">{"<br>".join(_e(x) for x in endurance_lines(e.endurance))}{who}'
            "</p>")


def _person_endurance(p) -> str:
    e = p.evaluation.endurance
    if e is None:
        return "-"
    s = e["strength_left"]
    gave = ("more than the task" if e["endurance_s"] is None
            else f"gave out after {e['endurance_s'] / 60:.1f} min")
    return f"{gave}; shoulder {s['shoulder']:.0%} left"


def _section_people(rep: Report) -> str:
    n_people = len(rep.design.people)
    long = any(p.evaluation.endurance is not None for pop in rep.populations
               for p in pop.people)
    head = (["person", "share"] + [f"{n}: mean F" for n in rep.names]
            + [f"{n}: success" for n in rep.names]
            + ([f"{n}: endurance (higher is better)" for n in rep.names] if long else []))
    rows = []
    for i, person in enumerate(rep.design.people):
        per = [rep.populations[j].people[i] for j in range(len(rep.names))]
        rows.append([_e(person.name), f"{per[0].share:.2f}"]
                    + [(f"<b>{p.evaluation.mean:.3f}</b> (worst)" if n_people > 1 and
                        p is rep.populations[j].worst else f"{p.evaluation.mean:.3f}")
                       for j, p in enumerate(per)]
                    + [f"{p.evaluation.success_rate:.0%}" for p in per]
                    + ([_e(_person_endurance(p)) for p in per] if long else []))
    extra = [""] * len(rep.names) if long else []
    rows.append(["<b>population</b> (share-weighted mean)", "1.00"]
                + [f"<b>{p.mean:.3f}</b>" for p in rep.populations]
                + [f"{p.success_rate:.0%}" for p in rep.populations] + extra)
    rows.append(["<b>worst-off person</b>", ""]
                + [f"{p.worst.evaluation.mean:.3f} ({_e(p.worst.person.name)})"
                   for p in rep.populations] + [""] * len(rep.names) + extra)
    if n_people == 1:
        note = ("<p>One person, the model as built (a right arm, default size and strength): "
                "the population figures are this person's. A design's <code>[[people]]</code> "
                "adds a row per person here.</p>")
    else:
        note = (f"<p>{n_people} people, each evaluated on the same trial seeds (trial i of "
                f"every person uses seed {rep.seed} + i). The objective is "
                f"<code>{_e(rep.objective)}</code>: the {_e(_figure_name(rep))}; the paired "
                "tests pair person x seed blocks (people with the same body share "
                "their blocks).</p>")
        unreachable = [[_e(pm.person.name), _e(", ".join(map(str, pm.unreachable)) or "none")]
                       for pm in rep.costmaps.people]
        note_tail = ("<h3>Cells each person cannot reach (cost map)</h3>"
                     + _table(["person", "unreachable cells"], unreachable))
        return note + _table(head, rows) + note_tail
    return note + _table(head, rows)


def _section_provenance(rep: Report) -> str:
    v = versions()
    m = machine()
    rows = [["user", _e(rep.user)], ["task", _e(rep.task)],
            ["trials per layout", f"{rep.trials} (trial seeds {rep.seeds[0]}-{rep.seeds[1]})"],
            ["cost map", f"{rep.costmap_trials} trial(s) per cell, seeds {rep.seed}-"
                         f"{rep.seed + rep.costmap_trials - 1}"],
            ["effort", "F = sum of C_eff (3CC-r) over a trial; failed presses add a penalty"],
            ["statistics", f"Friedman; Wilcoxon signed-rank (two-sided) per pair, Holm at {ALPHA:g}"],
            ["design", f"{_e(rep.design.name)} (hash <code>{_e(rep.design.hash)}</code>)"],
            ["people", _e(f"{len(rep.design.people)} ("
                          + ", ".join(f"{p.name}: share {s:.2f}" for p, s in
                                      zip(rep.design.people, rep.design.shares))
                          + f"); {len(distinct_bodies(rep.design))} distinct body(ies)")],
            ["objective", _e(f"{rep.objective}: {_figure_name(rep)}")],
            ["paired sample", _e(f"{len(rep.comparison.samples[0])} person x seed blocks per "
                                 "layout" if rep.comparison is not None else "one layout")],
            ["package", _e(f"fatigue-studio {v.get('fatigue-studio') or '?'}")],
            ["git commit", _e(git_commit() or "not a git checkout")],
            ["libraries", _e(", ".join(f"{k} {x}" for k, x in v.items()
                                       if k != "fatigue-studio" and x))],
            ["machine", _e(f"{m['cpu']}, {m['cores']} cores, {m['system']}")],
            ["created", _e(rep.created)], ["wall time", f"{rep.wall_s:.1f} s (trials already "
                                                        "in the store are not re-simulated)"]]
    if rep.command:
        rows.append(["command", f"<code>{_e(rep.command)}</code>"])
    return _table(["", ""], rows, cls="kv")


TITLES = {"summary": "Summary", "design": "Design", "layouts": "Layouts",
          "costmap": "Cost map", "comparison": "Comparison", "boxplots": "Box plots",
          "people": "People", "provenance": "How it was computed"}

STYLE = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#23395b;color:#fff;padding:18px 28px}header h1{margin:0;font-size:22px}
header p{margin:4px 0 0;opacity:.85}nav{padding:6px 28px;background:#e9edf3;font-size:13px}
nav a{margin-right:14px;color:#23395b}main{padding:4px 28px 40px;max-width:1200px}
section{background:#fff;border:1px solid #ddd;border-radius:6px;padding:6px 18px 14px;margin:16px 0}
h2{font-size:18px;border-bottom:1px solid #eee;padding-bottom:4px}h3{font-size:15px;margin:14px 0 6px}
table{border-collapse:collapse;margin:6px 0 10px;font-size:13px}
th,td{border:1px solid #ddd;padding:3px 8px;text-align:right}th{background:#f1f3f6}
td:first-child,th:first-child{text-align:left}table.kv td{text-align:left}
.cards{display:flex;flex-wrap:wrap;gap:16px}.card{border:1px solid #e3e3e3;border-radius:6px;padding:8px 12px}
.card h3{margin:4px 0}.cells{margin:0 0 6px;color:#666}
svg.canvas .board{fill:#f4f6f8;stroke:#555;stroke-width:1.5}svg.canvas .grid{stroke:#c9ced6;stroke-width:1}
svg.canvas .cellno{font-size:9px;fill:#8a93a0}svg.canvas .button{stroke:#222;stroke-width:1}
svg.canvas text.bname,svg.canvas text.bsize,svg.canvas text.bf{text-anchor:middle;paint-order:stroke;
stroke:#fff;stroke-width:3px;fill:#111}svg.canvas .bname{font-size:11px;font-weight:600}
svg.canvas .bsize,svg.canvas .bf{font-size:9.5px}svg.canvas .hatch{stroke:#b9bec7;stroke-width:3}
svg.canvas .forbidden{stroke:none}svg.canvas .pinned{fill:#dfe8f5;stroke:#23395b;stroke-dasharray:4 2}
svg.canvas .legend{fill:#dfe8f5;stroke:#222}pre{background:#f6f8fa;padding:8px;overflow:auto;font-size:12px}
"""


def render_html(rep: Report) -> str:
    """The self-contained page (plotly's script embedded once, no URL loaded)."""
    import plotly.offline

    bodies = {"summary": _section_summary(rep), "design": _section_design(rep),
              "layouts": _section_layouts(rep), "costmap": _section_costmap(rep),
              "comparison": _section_comparison(rep), "boxplots": _section_boxplots(rep),
              "people": _section_people(rep), "provenance": _section_provenance(rep)}
    nav = "".join(f'<a href="#{s}">{TITLES[s]}</a>' for s in SECTIONS)
    sections = "".join(f'<section id="{s}"><h2>{TITLES[s]}</h2>{bodies[s]}</section>'
                       for s in SECTIONS)
    title = f"Fatigue report: {rep.design.name}"
    sub = (f"design {rep.design.name} ({rep.design.n_buttons} buttons, "
           f"{rep.design.canvas.rows} x {rep.design.canvas.cols} grid); {len(rep.names)} "
           f"layout(s), {rep.trials} paired trials each, {rep.user} user; {rep.created}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(title)}</title><style>{STYLE}</style>"
            f"<script>{plotly.offline.get_plotlyjs()}</script></head><body>"
            f"<header><h1>{_e(title)}</h1><p>{_e(sub)}</p></header><nav>{nav}</nav>"
            f"<main>{sections}</main></body></html>\n")


def write_report(out: str | Path, layouts: Sequence[Layout], **kw) -> tuple[Report, Path, int]:
    """Build and write the report; (report, path, bytes written). kw: see ``build_report``."""
    path = check_output(str(out), ".html", "--out", ReportError)
    rep = build_report(layouts, **kw)
    text = render_html(rep)
    path.write_text(text, encoding="utf-8")
    return rep, path, len(text.encode("utf-8"))
