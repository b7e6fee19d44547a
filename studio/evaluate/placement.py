"""`python -m studio placement`: one layout at every placement of a design's canvas ranges.

A design's ``[canvas]`` ``distance``, ``up``, ``right`` and ``tilt`` may be ranges
``{min, max, step}`` (``Design.placement_ranges``). The placement map evaluates one layout
at every combination (``Design.placements()``), for every person of the design on the same
trial seeds, in one batch on the executor (every placement x distinct body), through the
store (its task fingerprint holds the concrete canvas, so each placement is stored apart).

Per placement: each person's mean F and success, and the population's (share-weighted
mean over people). ``best``: the lowest-effort placement for each person and for the
population (for a measure where higher is better, the highest).

The PNG: heatmaps of F over the ranged keys. One key: a strip. Two keys: key1 (rows) x
key2 (columns). Three or four keys: one heatmap of the first two per combination of the
others (small multiples); with several people, one row of panels per person and one for
the population.
"""

from __future__ import annotations

import textwrap
import time
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from studio.design.design import Design, DesignError
from studio.evaluate.batches import run_trials
from studio.evaluate.evaluation import check_request, check_trials, summarize_trials
from studio.evaluate.population import Population, body_of, distinct_bodies
from studio.evaluate.tasks import TaskCancelled, TrialSpec
from studio.evaluate.trial import cost_sign
from studio.glossary import measure_note, placement_text
from studio.store import Store

AXIS_LABELS = {"distance": "distance in front of the eyes (m)",
               "up": "up: canvas centre above the eyes (m)",
               "right": "right: canvas centre to the user's right (m)",
               "tilt": "tilt: top edge away from the user (deg)"}


def no_ranges_error(design: Design) -> DesignError:
    return DesignError(f"design {design.name} has no placement ranges; expected [canvas] "
                       "distance/up/right/tilt as { min, max, step }")


@dataclass(frozen=True)
class PlacementMap:
    """One layout's Population at each placement (``placements[i]`` goes with ``pops[i]``)."""

    design: Design
    layout: tuple[int, ...]
    placements: tuple[dict, ...]
    pops: tuple[Population, ...]
    effort_model: str
    wall_s: float

    def _best(self, values: Sequence[float]) -> int:
        sign = cost_sign(self.effort_model)
        return int(np.argmin([sign * v for v in values]))

    def best(self) -> dict:
        """The lowest-effort placement of the population and of each person."""
        pop_i = self._best([p.mean for p in self.pops])
        out = {"population": {"placement": self.placements[pop_i],
                              "effort_mean": self.pops[pop_i].mean}}
        if len(self.design.people) > 1:
            out["people"] = []
            for k, person in enumerate(self.design.people):
                i = self._best([p.people[k].evaluation.mean for p in self.pops])
                out["people"].append({"name": person.name, "placement": self.placements[i],
                                      "effort_mean": self.pops[i].people[k].evaluation.mean})
        return out

    def to_json(self) -> dict:
        several = len(self.design.people) > 1
        rows = []
        for pl, pop in zip(self.placements, self.pops):
            row = {"placement": pl, "effort_mean": pop.mean, "success_rate": pop.success_rate}
            if several:
                row["people"] = [{"name": p.person.name, "effort_mean": p.evaluation.mean,
                                  "success_rate": p.evaluation.success_rate}
                                 for p in pop.people]
            rows.append(row)
        first = self.pops[0].people[0].evaluation
        return {"layout": list(self.layout), "design": self.design.ident(),
                "user": first.user, "trials": first.trials, "seed": first.seed,
                "effort_model": self.effort_model,
                "ranges": {k: list(v) for k, v in self.design.placement_ranges.items()},
                "placements": rows, "best": self.best(), "wall_s": self.wall_s}


def placement_map(layout, design: Design, user: str = "planner", trials: int = 1,
                  seed: int = 0, effort_model: str = "3cc-r", store: Store | None = None,
                  progress: Callable[[int, int], None] | None = None, *, executor=None,
                  cancel=None) -> PlacementMap:
    """``layout`` at every placement of ``design``'s ranges, every placement and distinct
    body in one batch on ``executor`` (None: this process). progress(done, total) counts
    trials."""
    if not design.ranges:
        raise no_ranges_error(design)
    trials = check_trials(trials)
    placements = design.placements()
    placed = [design.at(p) for p in placements]
    checked = [check_request(layout, d, trials, effort_model) for d in placed]
    bodies = distinct_bodies(design)
    seeds = [seed + k for k in range(trials)]
    requests = [(lay.cells, seeds, TrialSpec.of(task, user, d.people[i]))
                for d, (lay, task, _) in zip(placed, checked) for i in bodies]
    t0 = time.perf_counter()
    got = run_trials(None, requests, executor, store, progress, cancel)
    if got.cancelled:
        raise TaskCancelled()
    wall = time.perf_counter() - t0
    pops = []
    for j, (d, (lay, task, _)) in enumerate(zip(placed, checked)):
        evs = {}
        for k, i in enumerate(bodies):
            n = j * len(bodies) + k
            evs[body_of(d.people[i])] = replace(
                summarize_trials(lay, task, got.results[n], seed, effort_model, wall,
                                 d.ident(), d.button_names), store_hits=got.store_hits[n])
        pops.append(Population.of(d, [evs[body_of(p)] for p in d.people]))
    return PlacementMap(design, tuple(checked[0][0].cells), tuple(placements), tuple(pops),
                        effort_model, wall)


def placement_png(pmap: PlacementMap, path, title: str = "") -> None:
    """Heatmap slices of F over the ranged keys (see the module docstring)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ranges = pmap.design.placement_ranges
    keys = list(ranges)
    ykey = keys[0]
    xkey = keys[1] if len(keys) > 1 else None
    others = keys[2:]
    slices: list[dict] = [{}]
    for k in others:
        slices = [{**s, k: v} for s in slices for v in ranges[k]]
    several = len(pmap.design.people) > 1
    who = ([(p.name, k) for k, p in enumerate(pmap.design.people)] if several else []) + \
        [("population (share-weighted mean)" if several else pmap.design.people[0].name, None)]
    ys = ranges[ykey]
    xs = ranges[xkey] if xkey else (0.0,)

    def figure_of(pop: Population, k: int | None) -> tuple[float, float]:
        if k is None:
            return pop.mean, pop.success_rate
        e = pop.people[k].evaluation
        return e.mean, e.success_rate

    index = {tuple(sorted(pl.items())): pop for pl, pop in zip(pmap.placements, pmap.pops)}
    grids, oks = {}, {}
    for wi, (_, k) in enumerate(who):
        for si, s in enumerate(slices):
            g = np.full((len(ys), len(xs)), np.nan)
            ok = np.ones_like(g)
            for a, y in enumerate(ys):
                for b, x in enumerate(xs):
                    pl = {**s, ykey: y, **({xkey: x} if xkey else {})}
                    g[a, b], ok[a, b] = figure_of(index[tuple(sorted(pl.items()))], k)
            grids[wi, si], oks[wi, si] = g, ok
    # The colour scale spans the placements where every press was made (a failed press
    # costs far more and would wash the rest out); the others are grey, "n % ok".
    full = np.concatenate([g[oks[key] >= 1].ravel() for key, g in grids.items()])
    vals = full if full.size else np.concatenate([g.ravel() for g in grids.values()])
    vmin, vmax = float(np.nanmin(vals)), float(np.nanmax(vals))
    nr, nc = len(who), len(slices)
    size = (max(3.2, 0.95 * len(xs) + 1.9) * nc + 1.0, (0.42 * len(ys) + 1.3) * nr + 0.6)
    fig, axes = plt.subplots(nr, nc, figsize=size, dpi=110, squeeze=False)
    im = None
    for (wi, si), g in grids.items():
        ax = axes[wi][si]
        ok = oks[wi, si]
        cmap = matplotlib.colormaps["magma_r"].copy()
        cmap.set_bad("#bbbbbb")
        im = ax.imshow(np.where(ok >= 1, g, np.nan), cmap=cmap, vmin=vmin, vmax=vmax,
                       aspect="auto", origin="lower")
        best = np.unravel_index(np.nanargmin(cost_sign(pmap.effort_model) * g), g.shape)
        for a in range(len(ys)):
            for b in range(len(xs)):
                v = g[a, b]
                dark = ok[a, b] >= 1 and v > (vmin + vmax) / 2
                text = f"{v:.2f}" + (" *" if (a, b) == best else "")
                if ok[a, b] < 1:
                    text += f"\n{ok[a, b]:.0%} ok"
                ax.text(b, a, text, ha="center", va="center", fontsize=8,
                        color="white" if dark else "black",
                        fontweight="bold" if (a, b) == best else "normal")
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs] if xkey else [""])
        ax.set_ylabel(AXIS_LABELS[ykey], fontsize=8)
        if xkey:
            ax.set_xlabel(AXIS_LABELS[xkey], fontsize=8)
        head = who[wi][0]
        if slices[si]:
            head += "\n" + placement_text(slices[si])
        ax.set_title(head, fontsize=9)
    lay = ",".join(map(str, pmap.layout))
    fig.suptitle(title or f"Layout {lay} of {pmap.design.name!r} at each placement "
                 f"(* {'highest' if cost_sign(pmap.effort_model) < 0 else 'lowest'} F per "
                 "panel; grey: presses failed)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.85, 0.97))
    cax = fig.add_axes((0.87, 0.12, 0.018, 0.76))
    fig.colorbar(im, cax=cax, label="\n".join(textwrap.wrap(
        f"F ({measure_note(pmap.effort_model)})", 40)))
    fig.savefig(path, metadata={"Title": title or f"placement map of layout {lay}"})
    plt.close(fig)


