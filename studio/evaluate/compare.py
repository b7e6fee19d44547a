"""Compare layouts: N paired trials each, Friedman over all, Wilcoxon per pair (Holm).

Every layout is evaluated with the same trial seeds (seed, seed + 1, ...), so trial i
of one layout is paired with trial i of every other (the same motor-noise draws).
Trials come from the store when it holds them, so repeating a comparison is free.

A design with several people is compared over its population
(``studio.evaluate.population``): every person evaluates every layout on the same seeds,
the tests pair (person, seed) blocks (``Population.paired_sample``: N trials times the
distinct bodies), and each layout's ``effort`` is the population figure under
``objective`` (mean: share-weighted; worst: the worst-off person), with each person's
figures beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

from studio.design.design import Design, Person
from studio.design.geometry import Layout, LayoutError
from studio.design.measures import HIGHER_IS_BETTER
from studio.design.task import Task, get_task
from studio.errors import StudioError
from studio.evaluate.cached import default_store
from studio.evaluate.endurance_words import endurance_lines
from studio.evaluate.evaluation import (
    Evaluation,
    check_request,
    check_trials,
    get_user,
)
from studio.evaluate.population import (
    DEFAULT_OBJECTIVE,
    Population,
    body_of,
    check_objective,
    distinct_bodies,
    evaluate_bodies,
)
from studio.evaluate.stats import FriedmanResult, PairTest, friedman, wilcoxon_pairs
from studio.evaluate.verdict import Verdict, verdict
from studio.glossary import measure_words, success_note
from studio.sim.scene import scene_for
from studio.store import Store

ALPHA = 0.05


class CompareError(StudioError):
    """A comparison that cannot be run as asked (too few layouts, bad output path)."""


@dataclass(frozen=True)
class Comparison:
    """Per-layout evaluations (same seeds) and the paired tests between them."""

    user: str
    task: str
    trials: int
    seed: int
    effort_model: str
    evaluations: tuple[Evaluation, ...]
    friedman: FriedmanResult
    pairs: tuple[PairTest, ...]
    wall_s: float
    alpha: float = ALPHA
    populations: tuple[Population, ...] = ()   # per layout, when compared over a design's people
    objective: str = DEFAULT_OBJECTIVE

    @property
    def several_people(self) -> bool:
        return bool(self.populations) and len(self.populations[0].people) > 1

    @property
    def samples(self) -> tuple[tuple[float, ...], ...]:
        """What the tests pair, per layout: F per trial, or per (body, seed) block with people."""
        if self.several_people:
            return tuple(p.paired_sample for p in self.populations)
        return tuple(e.per_trial for e in self.evaluations)

    @property
    def store_hits(self) -> int:
        """Trials read from the evaluation store instead of simulated (over all layouts)."""
        return sum(e.store_hits for e in self.evaluations)

    @property
    def layouts(self) -> tuple[tuple[int, ...], ...]:
        return tuple(e.layout for e in self.evaluations)

    @property
    def best(self) -> int:
        """Index of the best layout: the lowest F (the highest where higher is better)."""
        sign = -1.0 if self.effort_model in HIGHER_IS_BETTER else 1.0
        return min(range(len(self.evaluations)), key=lambda j: sign * self.evaluations[j].mean)

    def verdicts(self, names: Sequence[str] | None = None) -> list[Verdict]:
        """The best layout against each other layout in words (``studio.evaluate.verdict``):
        the percentage and its bootstrap CI over the paired values the tests use, and the
        pair's Wilcoxon p, Holm-corrected when there are several pairs. names: one per
        layout (default: the cells)."""
        names = list(names) if names else [",".join(map(str, e.layout)) for e in self.evaluations]
        best, samples = self.best, self.samples
        unit = "person x seed block" if self.several_people else "trial"
        out = []
        for t in self.pairs:
            if best not in (t.a, t.b):
                continue
            other = t.b if t.a == best else t.a
            holm = len(self.pairs) > 1
            out.append(verdict(samples[best], samples[other], names[best], names[other],
                               self.effort_model, p=t.p_holm if holm else t.p,
                               p_note="Holm-corrected" if holm else "", unit=unit,
                               alpha=self.alpha))
        return out

    def to_json(self, names: Sequence[str] | None = None) -> dict:
        lay = [list(e.layout) for e in self.evaluations]
        layouts = [{"layout": list(e.layout),
                    "effort": {"mean": e.mean, "std": e.std, "per_trial": list(e.per_trial)},
                    "success_rate": e.success_rate,
                    "completion_time_s": e.completion_time_s,
                    **({"endurance": e.endurance} if e.endurance is not None else {})}
                   for e in self.evaluations]
        people = {}
        if self.several_people:
            for x, pop, sample in zip(layouts, self.populations, self.samples):
                x.update(pop.summary_json(self.objective), sample=list(sample))
            people = {"objective": self.objective,
                      "sample": {"blocks": "person x seed", "n": len(self.samples[0]),
                                 "people": [p.person.name for p in self.populations[0].people],
                                 "order": "person-major; people with the same body share "
                                          "their blocks"}}
        return {
            "user": self.user, "task": self.task, "trials": self.trials, "seed": self.seed,
            "effort_model": self.effort_model, "alpha": self.alpha, **people,
            "layouts": layouts,
            "friedman": {"chi2": self.friedman.chi2, "p": self.friedman.p,
                         "df": self.friedman.df, "note": self.friedman.note},
            "wilcoxon": [{"a": lay[t.a], "b": lay[t.b], "statistic": t.statistic, "p": t.p,
                          "p_holm": t.p_holm, "mean_diff": t.mean_diff,
                          "significant": t.p_holm is not None and t.p_holm < self.alpha,
                          "note": t.note} for t in self.pairs],
            "verdicts": [{"a": v.a, "b": v.b, "percent": v.percent,
                          "ci95_percent": list(v.ci) if v.ci else None, "p": v.p, "n": v.n,
                          "sentence": v.sentence()} for v in self.verdicts(names)],
            "store_hits": self.store_hits, "wall_s": self.wall_s,
        }

    def table(self, names: Sequence[str] | None = None) -> str:
        """A plain-text table in the manner of the method's Table 3.1 (simulated part), then
        the verdict in words. names: one per layout (default: the cells)."""
        given = list(names) if names else None
        names = given or [",".join(map(str, e.layout)) for e in self.evaluations]
        w = max(8, *(len(n) for n in names))
        last = self.seed + self.trials - 1
        lines = [f"Effort F over {self.trials} paired trials (seeds {self.seed}-{last}), "
                 f"{self.user} user, {self.task}-button task",
                 f"F: {measure_words(self.effort_model)}; {success_note()}"]
        if self.several_people:
            pops = self.populations
            lines.append(f"{len(pops[0].people)} people; F is the population's "
                         + ("share-weighted mean" if self.objective == "mean"
                            else "worst-off person's mean")
                         + f" (--objective {self.objective}); the tests pair "
                         f"{len(self.samples[0])} person x seed blocks")
        lines.append("")
        lines += [
                 f"{'Layout':<{w}}  {'Mean':>8}  {'SD':>8}  {'Success':>7}",
                 f"{'-' * w}  {'-' * 8}  {'-' * 8}  {'-' * 7}"]
        for n, e in zip(names, self.evaluations):
            lines.append(f"{n:<{w}}  {e.mean:8.3f}  {e.std:8.3f}  {e.success_rate:7.0%}")
        lines.append("")
        if any(e.endurance is not None for e in self.evaluations):
            for n, e in zip(names, self.evaluations):
                lines += [f"{n}:"] + endurance_lines(e.endurance, "  ")
            lines.append("")
        if self.several_people:
            lines += self._people_lines(names, w) + [""]
        f = self.friedman
        if f.chi2 is None:
            lines.append(f"Friedman: not defined ({f.note})")
        else:
            lines.append(f"Friedman chi2({f.df}) = {f.chi2:.3f}, p {_p_eq(f.p)}"
                         + (f"  ({f.note})" if f.note else ""))
        lines += ["",
                  f"Wilcoxon signed-rank post-hoc (two-sided), Holm-corrected over "
                  f"{len(self.pairs)} pair{'s' if len(self.pairs) != 1 else ''}",
                  f"{'A':<{w}}  {'B':<{w}}  {'mean A-B':>9}  {'W':>8}  {'p':>8}  {'p Holm':>8}  "
                  f"sig. ({self.alpha:g})",
                  f"{'-' * w}  {'-' * w}  {'-' * 9}  {'-' * 8}  {'-' * 8}  {'-' * 8}  {'-' * 10}"]
        for t in self.pairs:
            sig = "yes" if t.p_holm is not None and t.p_holm < self.alpha else "no"
            stat = f"{t.statistic:8.1f}" if t.statistic is not None else f"{'-':>8}"
            lines.append(f"{names[t.a]:<{w}}  {names[t.b]:<{w}}  {t.mean_diff:9.3f}  {stat}  "
                         f"{_p(t.p):>8}  {_p(t.p_holm):>8}  {sig}"
                         + (f"  ({t.note})" if t.note else ""))
        n = len(self.samples[0])
        floor = 2.0 / 2 ** n     # smallest exact two-sided p without ties
        if floor >= self.alpha:
            lines.append(f"(with {n} paired values the smallest possible Wilcoxon p is "
                         f"{floor:.4f}; run more trials for a pair to reach {self.alpha:g})")
        lines += ["", "Verdict (the best layout against each other one):"]
        lines += [f"  {v.sentence()}" for v in self.verdicts(given)]
        return "\n".join(lines)


    def _people_lines(self, names: list[str], w: int) -> list[str]:
        """Mean F of each person per layout, the worst-off person marked with *."""
        people = self.populations[0].people
        pw = max(6, *(len(p.person.name) for p in people))
        out = [f"{'Person':<{pw}}  {'share':>5}  " + "  ".join(f"{n:>{max(8, len(n))}}"
                                                           for n in names)]
        for i, p in enumerate(people):
            cells = []
            for n, pop in zip(names, self.populations):
                q = pop.people[i]
                mark = "*" if q is pop.worst else " "
                cells.append(f"{q.evaluation.mean:>{max(8, len(n)) - 1}.3f}{mark}")
            out.append(f"{p.person.name:<{pw}}  {p.share:5.2f}  " + "  ".join(cells))
        out.append("(* the worst-off person of that layout)")
        return out


def _p(p: float | None) -> str:
    if p is None:
        return "-"
    return "< 0.0001" if p < 1e-4 else f"{p:.4f}"


def check_layouts(layouts: Sequence[Layout | Sequence[int] | str],
                  task: str | Task | Design = "three") -> list[Layout]:
    """Two or more distinct layouts, each valid for ``task`` (a Design: its constraints too);
    LayoutError/CompareError otherwise."""
    out = [check_request(lay, task, 1, "3cc-r")[0] for lay in layouts]
    if len(out) < 2:
        raise CompareError(f"{len(out)} layout given; expected 2 or more to compare")
    seen: set[tuple[int, ...]] = set()
    for lay in out:
        if lay.cells in seen:
            raise LayoutError(f"layout {lay} is given twice; expected distinct layouts")
        seen.add(lay.cells)
    return out


def _p_eq(p: float | None) -> str:
    text = _p(p)
    return text if text.startswith("<") else f"= {text}"


def compare_layouts(layouts: Sequence[Layout], user: str = "planner",
                    task: str | Task | Design = "three",
                    trials: int = 30, seed: int = 0, store: Store | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    effort_model: str = "3cc-r",
                    objective: str = DEFAULT_OBJECTIVE, *, executor=None,
                    person: Person | None = None) -> Comparison:
    """Evaluate each layout on the same ``trials`` seeds and test the differences.

    ``task`` a Design: every person of it (see the module docstring); ``objective``
    ('mean' or 'worst') picks the population figure. progress(done, total) counts trials
    over all layouts and distinct bodies (cached trials count at once); an exception it
    raises stops the comparison (what was simulated is stored). executor: where the
    missing trials of every layout and person run, all at once
    (``studio.evaluate.executors``; None: this process); person: whose body when ``task``
    is not a design (None: the model as built). Each evaluation's wall_s is the
    comparison's.
    """
    trials = check_trials(trials)
    check_objective(objective)
    layouts = check_layouts(layouts, task)
    design = task if isinstance(task, Design) else None
    t = get_task(task)
    first = design.people[0] if design is not None else person
    get_user(user, scene_for(t, first))   # fail on a bad user before any work
    store = store if store is not None else default_store()
    t0 = time.perf_counter()
    people = [design.people[i] for i in distinct_bodies(design)] if design else [person]
    evs = evaluate_bodies(layouts, design if design is not None else t, people, user, trials,
                          seed, effort_model, store, progress, executor=executor)
    if design is None:
        return comparison_of(evs[0], time.perf_counter() - t0)
    by_body = {body_of(p): e for p, e in zip(people, evs)}
    pops = [Population.of(design, [by_body[body_of(p)][j] for p in design.people])
            for j in range(len(layouts))]
    return comparison_of(pops, time.perf_counter() - t0, objective)


def comparison_of(results: Sequence[Evaluation] | Sequence[Population], wall_s: float = 0.0,
                  objective: str = DEFAULT_OBJECTIVE) -> Comparison:
    """The tests over evaluated layouts (no simulation): one Evaluation per layout (paired
    by trial), or one Population per layout (paired by person x seed block; each layout's
    evaluation is ``reduced(objective)``)."""
    check_objective(objective)
    if results and isinstance(results[0], Population):
        pops = tuple(results)
        evals = [p.reduced(objective) for p in pops]
        samples = [p.paired_sample for p in pops]
    else:
        pops, evals = (), list(results)
        samples = [e.per_trial for e in evals]
    e = evals[0]
    return Comparison(user=e.user, task=e.task, trials=e.trials, seed=e.seed,
                      effort_model=e.effort_model, evaluations=tuple(evals),
                      friedman=friedman(samples), pairs=tuple(wilcoxon_pairs(samples)),
                      wall_s=wall_s, populations=pops, objective=objective)
