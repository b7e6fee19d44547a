"""Fatigue budgets: does a layout stay within its effort limits, and is it no worse than a baseline?

``check_layout`` evaluates the layout (and the baseline, when given) over the same
``trials`` seeds (seed, seed + 1, ...; trial i of the layout is paired with trial i of
the baseline) through ``evaluate_cached``, so a repeated check costs nothing, and
returns a ``CheckResult`` with one ``BudgetResult`` per budget:

==============  =====================================================  ==================
budget          value                                                  holds when
==============  =====================================================  ==================
max_effort      the population's mean F (share-weighted over people)   value <= limit
max_worst       the worst-off person's mean F                          value <= limit
min_success     fraction of trials in which every button was pressed   value >= limit
baseline        one-sided Wilcoxon p, H1: layout more tiring than      value >= alpha
                the baseline (alternative 'greater' on layout - base)
min_endurance   minutes until the arm gives out, of the person whose   value >= limit
                arm gives out first (the task's length if it lasts)
min_strength_   strength left at the end, the weakest region of the    value >= limit
left            person with the least (fraction of maximum)
max_time        the task's completion time, seconds (share-weighted    value <= limit
                mean over people of the mean over trials)
max_neck_       the largest excess of the head pitch or yaw needed     value <= limit
excess          to look at a button over its comfortable range,
                degrees (``studio.evaluate.comfort_measures``)
==============  =====================================================  ==================

``margin`` is always value - limit. F is the sum of C_eff over a trial (3CC-r). Every
person of the design is evaluated on the same seeds (``studio.evaluate.population``);
the baseline test pairs (person, seed) blocks (``Population.paired_sample``: trials
times the distinct bodies), as ``compare`` does. No printing here: the command line is
``studio.cli.check_report``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

from studio.design.design import Design, builtin_design
from studio.design.geometry import Layout
from studio.errors import StudioError
from studio.evaluate.evaluation import check_request as check_evaluation
from studio.evaluate.evaluation import check_trials, get_user
from studio.evaluate.population import Population, distinct_bodies, evaluate_populations
from studio.evaluate.stats import OneSidedTest, smallest_one_sided_p, wilcoxon_greater
from studio.sim.scene import scene_for
from studio.store import Store

ALPHA = 0.05
BUDGETS = ("max_effort", "max_worst", "min_success", "baseline", "min_endurance",
           "min_strength_left", "max_time", "max_neck_excess")


class BudgetError(StudioError):
    """Budgets that cannot be checked (none given, a limit out of range, too few trials)."""


@dataclass(frozen=True)
class Budgets:
    """The limits a layout must hold. None: that budget is not checked.

    max_effort, max_worst: F (sum of C_eff). min_success: fraction in [0, 1].
    alpha: significance level of the baseline test, in (0, 1).
    """

    max_effort: float | None = None
    max_worst: float | None = None
    min_success: float | None = None
    alpha: float = ALPHA
    min_endurance: float | None = None      # minutes
    min_strength_left: float | None = None  # fraction of maximum, 0-1
    max_time: float | None = None           # seconds
    max_neck_excess: float | None = None    # degrees

    def check(self, with_baseline: bool, trials: int, blocks: int | None = None) -> "Budgets":
        """These budgets, or BudgetError naming the bad value.

        blocks: the baseline test's paired values (trials times the distinct bodies;
        default ``trials``)."""
        if self.max_effort is None and self.max_worst is None and self.min_success is None \
                and self.min_endurance is None and self.min_strength_left is None \
                and self.max_time is None and self.max_neck_excess is None \
                and not with_baseline:
            raise BudgetError("no budget given; expected at least one of --max-effort, "
                              "--max-worst, --min-success, --min-endurance, "
                              "--min-strength-left, --max-time, --max-neck-excess or "
                              "--baseline")
        if self.max_time is not None and not (math.isfinite(self.max_time)
                                              and self.max_time > 0):
            raise BudgetError(f"--max-time {self.max_time!r} is not allowed; expected a "
                              "positive number of seconds")
        if self.max_neck_excess is not None and not (math.isfinite(self.max_neck_excess)
                                                     and self.max_neck_excess >= 0):
            raise BudgetError(f"--max-neck-excess {self.max_neck_excess!r} is not allowed; "
                              "expected degrees, 0 or more (0: every button within the "
                              "comfortable neck range)")
        if self.min_endurance is not None and not (math.isfinite(self.min_endurance)
                                                   and self.min_endurance > 0):
            raise BudgetError(f"--min-endurance {self.min_endurance!r} is not allowed; expected "
                              "a positive number of minutes")
        if self.min_strength_left is not None and not 0.0 <= self.min_strength_left <= 1.0:
            raise BudgetError(f"--min-strength-left {self.min_strength_left!r} is not allowed; "
                              "expected a fraction of maximum strength from 0 to 1")
        for name in ("max_effort", "max_worst"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise BudgetError(f"--{name.replace('_', '-')} {v!r} is not allowed; expected "
                                  "a positive effort F (sum of C_eff)")
        if self.min_success is not None and not 0.0 <= self.min_success <= 1.0:
            raise BudgetError(f"--min-success {self.min_success!r} is not allowed; expected a "
                              "fraction of trials from 0 to 1")
        if not 0.0 < self.alpha < 1.0:
            raise BudgetError(f"--alpha {self.alpha!r} is not allowed; expected a significance "
                              "level between 0 and 1, e.g. 0.05")
        n = trials if blocks is None else blocks
        if with_baseline and smallest_one_sided_p(n) >= self.alpha:
            bodies = max(1, n // trials)
            need = math.ceil((math.floor(math.log2(1.0 / self.alpha)) + 1) / bodies)
            per = f" ({bodies} distinct bodies x {trials} trials)" if bodies > 1 else ""
            raise BudgetError(f"--trials {trials} is too few for --baseline at --alpha "
                              f"{self.alpha:g}: the smallest possible one-sided Wilcoxon p over "
                              f"{n} paired values{per} is {smallest_one_sided_p(n):.4g}, so the "
                              f"test could never fail; expected --trials {need} or more")
        return self


@dataclass(frozen=True)
class BudgetResult:
    """One budget: value against limit. margin = value - limit (its sign: see the module)."""

    name: str
    limit: float
    value: float
    passed: bool
    margin: float
    message: str                         # one line: what was checked and by how much
    test: OneSidedTest | None = None     # the baseline budget's test

    def to_json(self) -> dict:
        out = {"name": self.name, "limit": self.limit, "value": self.value,
               "passed": self.passed, "margin": self.margin, "message": self.message}
        if self.test is not None:
            t = self.test
            out["wilcoxon"] = {"alternative": "greater", "statistic": t.statistic, "p": t.p,
                               "n": t.n, "median_diff": t.median_diff, "mean_diff": t.mean_diff,
                               "rank_biserial": t.rank_biserial, "note": t.note}
        return out


@dataclass(frozen=True)
class CheckResult:
    """The outcome of ``check_layout``."""

    design: Design
    user: str
    task: str
    trials: int
    seed: int
    budgets: Budgets
    layout: Population
    baseline: Population | None
    results: tuple[BudgetResult, ...]
    wall_s: float

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    @property
    def failed(self) -> tuple[BudgetResult, ...]:
        return tuple(r for r in self.results if not r.passed)

    @property
    def seeds(self) -> tuple[int, int]:
        """First and last trial seed."""
        return self.seed, self.seed + self.trials - 1

    def to_json(self) -> dict:
        def pop(p: Population) -> dict:
            out = {"layout": list(p.layout),
                   "effort": {"mean": p.mean, "per_trial": list(p.per_trial)},
                   "success_rate": p.success_rate}
            if len(p.people) == 1:
                out["evaluation"] = p.people[0].evaluation.to_json()
            out["people"] = [{"name": q.person.name, "share": q.share,
                              "effort": {"mean": q.evaluation.mean, "std": q.evaluation.std},
                              "success_rate": q.evaluation.success_rate} for q in p.people]
            return out

        return {"layout": list(self.layout.layout), "design": self.design.ident(),
                "user": self.user, "task": self.task, "trials": self.trials, "seed": self.seed,
                "seeds": list(self.seeds), "alpha": self.budgets.alpha, "passed": self.passed,
                "budgets": [r.to_json() for r in self.results],
                "failed": [r.name for r in self.failed],
                "effort": {"mean": self.layout.mean, "per_trial": list(self.layout.per_trial)},
                "success_rate": self.layout.success_rate,
                "people": pop(self.layout)["people"],
                "evaluated": pop(self.layout),
                "baseline": pop(self.baseline) if self.baseline is not None else None,
                "measures": self.measures, "wall_s": self.wall_s}

    @property
    def measures(self) -> dict:
        """The layout's time, neck and reach (``studio.evaluate.comfort_measures``), the population's."""
        from studio.evaluate.comfort_measures import population_measures

        return population_measures(self.layout, self.design.canvas)[0]


def check_request(layout: Layout | str | tuple, baseline: Layout | str | tuple | None,
                  budgets: Budgets, user: str, trials: int, design: Design | None
                  ) -> tuple[Design, Layout, Layout | None, int]:
    """Validate a check before any simulation: (design, layout, baseline, trials) or a
    StudioError (layouts against the design's grid and constraints, its people, the user)."""
    design = design if design is not None else builtin_design("method-three")
    trials = check_trials(trials)
    layout, task, _ = check_evaluation(layout, design, trials, "3cc-r")
    if baseline is not None:
        baseline = check_evaluation(baseline, design, trials, "3cc-r")[0]
    budgets.check(baseline is not None, trials, trials * len(distinct_bodies(design)))
    if (budgets.min_endurance is not None or budgets.min_strength_left is not None) \
            and not (task.is_long or task.acting):
        raise BudgetError(f"--min-endurance and --min-strength-left need a long task; design "
                          f"{design.name!r} has no task.minutes: expected a design with "
                          "minutes, or --fatigue acting")
    if baseline is not None and baseline.cells == layout.cells:
        raise BudgetError(f"--baseline {baseline} is the layout itself; expected a different "
                          "layout to compare against")
    get_user(user, scene_for(task, design.people[0]))
    return design, layout, baseline, trials


def judge(layout: Population, baseline: Population | None, budgets: Budgets,
          baseline_layout: str = "", canvas=None) -> tuple[BudgetResult, ...]:
    """The budget results for evaluated populations (no simulation). canvas: the layout's
    (for max_neck_excess; default the method's)."""
    out = []
    lay = ",".join(map(str, layout.layout))
    if budgets.max_effort is not None:
        v, lim = layout.mean, budgets.max_effort
        ok = v <= lim
        out.append(BudgetResult("max_effort", lim, v, ok, v - lim,
                                f"mean F {v:.3f} {'<=' if ok else '>'} {lim:.3f} "
                                f"({'under' if ok else 'over'} by {abs(v - lim):.3f})"))
    if budgets.max_worst is not None:
        w = layout.worst
        v, lim = w.evaluation.mean, budgets.max_worst
        ok = v <= lim
        who = f"person {w.person.name!r}" if len(layout.people) > 1 else "the one person"
        out.append(BudgetResult("max_worst", lim, v, ok, v - lim,
                                f"worst-off person's mean F {v:.3f} ({who}) "
                                f"{'<=' if ok else '>'} {lim:.3f} "
                                f"({'under' if ok else 'over'} by {abs(v - lim):.3f})"))
    if budgets.min_success is not None:
        v, lim = layout.success_rate, budgets.min_success
        ok = v >= lim
        out.append(BudgetResult("min_success", lim, v, ok, v - lim,
                                f"success {v:.1%} {'>=' if ok else '<'} {lim:.1%} "
                                f"({'above' if ok else 'short'} by {abs(v - lim):.1%})"))
    if budgets.min_endurance is not None or budgets.min_strength_left is not None:
        out.extend(_endurance_budgets(layout, budgets))
    if budgets.max_time is not None or budgets.max_neck_excess is not None:
        out.extend(_measure_budgets(layout, budgets, canvas))
    if baseline is not None:
        t = wilcoxon_greater(layout.paired_sample, baseline.paired_sample)
        p, alpha = (t.p if t.p is not None else 1.0), budgets.alpha
        ok = p >= alpha
        base = baseline_layout or ",".join(map(str, baseline.layout))
        r = f"{t.rank_biserial:+.2f}" if t.rank_biserial is not None else "undefined"
        verdict = (f"layout {lay} is not significantly more tiring than baseline {base}"
                   if ok else f"layout {lay} is significantly more tiring than baseline {base}")
        out.append(BudgetResult(
            "baseline", alpha, p, ok, p - alpha,
            f"{verdict}: one-sided Wilcoxon p = {p:.4g} {'>=' if ok else '<'} alpha {alpha:g}; "
            f"median paired difference {t.median_diff:+.3f} (mean F {layout.mean:.3f} vs "
            f"{baseline.mean:.3f}), rank-biserial r = {r}"
            + (f" ({t.note})" if t.note else ""), t))
    return tuple(out)


def _measure_budgets(layout: Population, budgets: Budgets, canvas) -> list[BudgetResult]:
    """max_time (population's completion time) and max_neck_excess (the layout's)."""
    from studio.design.geometry import CANVAS
    from studio.evaluate.comfort_measures import population_measures

    m, _ = population_measures(layout, canvas if canvas is not None else CANVAS)
    out = []
    for name, key, what, unit, digits in (
            ("max_time", "time_s", "completion time", "s", 2),
            ("max_neck_excess", "neck_excess_deg", "neck excess", "degrees", 1)):
        lim = getattr(budgets, name)
        if lim is None:
            continue
        v = m[key]
        ok = v <= lim
        out.append(BudgetResult(name, lim, v, ok, v - lim,
                                f"{what} {v:.{digits}f} {unit} {'<=' if ok else '>'} {lim:g} "
                                f"{unit} ({'under' if ok else 'over'} by {abs(v - lim):.{digits}f}"
                                f"{' s' if unit == 's' else ''}; lower is better)"))
    return out


def _endurance_budgets(layout: Population, budgets: Budgets) -> list[BudgetResult]:
    """min_endurance and min_strength_left on the person who fares worst by each."""
    rows = [(p.person.name, p.evaluation.endurance) for p in layout.people]
    if any(e is None for _, e in rows):
        raise BudgetError("--min-endurance and --min-strength-left need a long task "
                          "(task.minutes in the design) or --fatigue acting")
    out = []
    who = (lambda name: f" ({name!r})") if len(rows) > 1 else (lambda name: "")
    if budgets.min_endurance is not None:
        lasted = {n: (e["duration_s"] if e["endurance_s"] is None else e["endurance_s"]) / 60.0
                  for n, e in rows}
        name = min(lasted, key=lasted.get)
        v, lim = lasted[name], budgets.min_endurance
        gave = dict(rows)[name]["endurance_s"] is not None
        ok = v >= lim
        out.append(BudgetResult("min_endurance", lim, v, ok, v - lim,
                                f"endurance {'gave out after ' if gave else 'more than '}"
                                f"{v:.2f} min{who(name)} {'>=' if ok else '<'} {lim:g} min "
                                f"({'above' if ok else 'short'} by {abs(v - lim):.2f} min; "
                                "higher is better)"))
    if budgets.min_strength_left is not None:
        left = {n: min(e["strength_left"][r] for r in ("shoulder", "elbow", "wrist"))
                for n, e in rows}
        name = min(left, key=left.get)
        v, lim = left[name], budgets.min_strength_left
        ok = v >= lim
        out.append(BudgetResult("min_strength_left", lim, v, ok, v - lim,
                                f"strength left {v:.1%}{who(name)} {'>=' if ok else '<'} "
                                f"{lim:.1%} ({'above' if ok else 'short'} by {abs(v - lim):.1%}; "
                                "higher is better)"))
    return out


def check_layout(layout: Layout | str | tuple, budgets: Budgets,
                 baseline: Layout | str | tuple | None = None,
                 user: str = "planner", trials: int = 10, seed: int = 0,
                 design: Design | None = None, store: Store | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 executor=None) -> CheckResult:
    """Evaluate ``layout`` (and ``baseline``) over ``trials`` paired seeds for every person of
    ``design`` (default: the method's three-button design) and judge the budgets.

    progress(done, total) counts trials over both layouts and every distinct body.
    executor: where the trials of both layouts and every body run, in one batch (``studio.evaluate.executors``; None: this process).
    """
    design, layout, baseline, trials = check_request(layout, baseline, budgets, user, trials,
                                                     design)
    t0 = time.perf_counter()
    layouts: Sequence[Layout] = [layout] + ([baseline] if baseline is not None else [])
    pops = evaluate_populations(layouts, design, user, trials, seed, store=store,
                                progress=progress, executor=executor)   # one batch
    results = judge(pops[0], pops[1] if baseline is not None else None, budgets,
                    str(baseline) if baseline is not None else "", layout.canvas)
    return CheckResult(design=design, user=pops[0].people[0].evaluation.user,
                       task=pops[0].people[0].evaluation.task,
                       trials=trials, seed=seed, budgets=budgets, layout=pops[0],
                       baseline=pops[1] if baseline is not None else None, results=results,
                       wall_s=time.perf_counter() - t0)
