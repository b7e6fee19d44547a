"""Evaluate a layout: N seeded trials of a simulated user, reduced to effort statistics.

F (sequence effort) = sum over the trial's control steps of C_eff from 3CC-r; F_i
sums the steps of the transitions into button i (from rest for the first press, from
the previous button after), and the rests between sequences (lowering the arm,
holding it) are in F as ``rest_effort``. A button not pressed within the task's
timeout fails the trial and adds FAIL_PENALTY to that transition. Trial k of ``evaluate(seed=S)`` uses
trial seed S + k, so two layouts evaluated with the same seed see the same noise
draws (paired comparisons).

Each trial is reduced to a ``trial.TrialResult``; an ``Evaluation`` summarizes
several trials of one layout (``summarize_trials``), whichever path simulated them.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

import numpy as np

from studio.design.design import Design, Person
from studio.design.geometry import CANVAS, Canvas, Layout, LayoutError
from studio.design.space import LayoutSpace
from studio.design.task import SINGLE, Task, costmap_task, get_task, single_task  # noqa: F401
from studio.evaluate.batches import run_trials, stream_trials
from studio.evaluate.tasks import TrialSpec
from studio.evaluate.trial import (  # noqa: F401  (EFFORT_MODELS re-exported)
    EFFORT_MODELS,
    HIGHER_IS_BETTER,
    TrialResult,
    check_effort_model,
    trial_of,
)
from studio.sim.scene import Scene
from studio.sim.simulate import Rollout, run_rollout
from studio.users import USERS, UserError, get_user  # noqa: F401  (re-exported)


def effort_label(model: str) -> str:
    """What F is under ``model``, in its unit (``studio.glossary.MEASURE_WHAT``), e.g. for
    an axis or a table."""
    from studio.glossary import MEASURE_WHAT
    return MEASURE_WHAT.get(model, model)


@dataclass(frozen=True)
class ButtonEffort:
    """button: index in layout order; name: the design's; mean: F_i per trial (all the
    button's transitions); time_s: mean seconds of the transitions into it (None: never
    reached)."""

    button: int
    cell: int
    mean: float
    time_s: float | None = None
    name: str = ""


@dataclass(frozen=True)
class Evaluation:
    """The result of ``evaluate``: per-trial efforts and their summary."""

    layout: tuple[int, ...]
    user: str
    task: str
    trials: int
    seed: int
    effort_model: str
    per_trial: tuple[float, ...]
    per_button: tuple[ButtonEffort, ...]
    success_rate: float          # fraction of trials in which every button was pressed
    press_rate: float            # fraction of all required presses that happened
    completion_time_s: float     # mean seconds to finish a trial
    wall_s: float
    rest_effort: float = 0.0     # mean effort of the rests between sequences, part of F
    design: dict | None = None   # the design's name and hash
    endurance: dict | None = None  # a long task's ``summarize_endurance`` (None otherwise)
    # Trials read from the evaluation store instead of simulated (bookkeeping, like
    # wall_s; not part of what makes two evaluations equal).
    store_hits: int = field(default=0, compare=False)
    # Each trial's seconds to finish (for the SD of the completion time; derived from the
    # trials, so not part of what makes two evaluations equal either).
    completion_times_s: tuple[float, ...] = field(default=(), compare=False)

    @property
    def mean(self) -> float:
        return float(np.mean(self.per_trial))

    @property
    def std(self) -> float:
        return float(np.std(self.per_trial, ddof=1)) if len(self.per_trial) > 1 else 0.0

    @property
    def ci95(self) -> tuple[float, float] | None:
        """95 % confidence interval of the mean effort (Student t), None for one trial."""
        n = len(self.per_trial)
        if n < 2:
            return None
        from scipy import stats
        half = float(stats.t.ppf(0.975, n - 1)) * self.std / np.sqrt(n)
        return self.mean - half, self.mean + half

    def to_json(self) -> dict:
        return {
            "layout": list(self.layout), "user": self.user, "task": self.task,
            "trials": self.trials, "seed": self.seed, "effort_model": self.effort_model,
            "effort": {"mean": self.mean, "std": self.std, "per_trial": list(self.per_trial),
                       "ci95": list(self.ci95) if self.ci95 else None},
            "per_button": [asdict(b) for b in self.per_button],
            "rest_effort": self.rest_effort,
            "success_rate": self.success_rate, "press_rate": self.press_rate,
            "completion_time_s": self.completion_time_s, "wall_s": self.wall_s,
            "store_hits": self.store_hits,
            **({"design": self.design} if self.design is not None else {}),
            **({"endurance": self.endurance} if self.endurance is not None else {}),
        }


def summarize_endurance(task: Task, results: list[TrialResult]) -> dict | None:
    """How long the arm lasted and how much strength it kept, over trials of a long task (or
    of one with fatigue acting); None for a trial of the method's kind.

    endurance_s: the median over trials of the seconds until the arm gave out (a trial that
    lasted the whole task counts as lasting longer than any that gave out), null when at
    least half the trials lasted: "more than the task". per_trial: each trial's (null:
    lasted). gave_out: muscles that gave out, most often first. strength_left: the mean
    over trials at the end, per region (fraction of maximum, higher is better); weakest:
    the mean of each trial's weakest muscle, weakest_muscle the most frequent one. presses:
    the mean number of presses made. course:
    [t s, shoulder, elbow, wrist] every 10 s, the mean over the trials still going.
    """
    rows = [r.endurance for r in results if r.endurance is not None]
    if not rows:
        return None
    per_trial = [e["endurance_s"] for e in rows]
    ranked = sorted(per_trial, key=lambda x: np.inf if x is None else x)
    median = ranked[(len(ranked) - 1) // 2] if len(ranked) % 2 else None
    if len(ranked) % 2 == 0:
        a, b = ranked[len(ranked) // 2 - 1], ranked[len(ranked) // 2]
        median = None if a is None or b is None else (a + b) / 2
    counts: dict[str, int] = {}
    for e in rows:
        for m in e["gave_out"]:
            counts[m] = counts.get(m, 0) + 1
    left = [e["strength_left"] for e in rows]
    weakest = max({x["weakest_muscle"] for x in left},
                  key=lambda m: (sum(x["weakest_muscle"] == m for x in left), m))
    n = max(len(e["course"]) for e in rows)
    course = []
    for k in range(n):
        pts = [e["course"][k] for e in rows if k < len(e["course"])]
        course.append([float(np.mean([p[j] for p in pts])) for j in range(4)])
    return {"minutes": task.minutes, "fatigue": task.fatigue, "endurance_s": median,
            "per_trial": per_trial, "lasted": sum(x is None for x in per_trial),
            "gave_out": sorted(counts, key=lambda m: (-counts[m], m)),
            "strength_left": {**{k: float(np.mean([x[k] for x in left]))
                                 for k in ("shoulder", "elbow", "wrist", "weakest")},
                              "weakest_muscle": weakest},
            "duration_s": float(np.mean([e["duration_s"] for e in rows])),
            "presses": float(np.mean([sum(r.pressed) for r in results])), "course": course}


def summarize_trials(layout: Layout, task: Task, results: list[TrialResult], seed: int,
                     effort_model: str, wall_s: float, design: dict | None = None,
                     names: tuple[str, ...] = ()) -> Evaluation:
    """Reduce TrialResults of one layout to an Evaluation (F and F_i under ``effort_model``)."""
    n = len(layout)
    per_trial, per_button, presses, required = [], np.zeros(n), 0, 0
    times: list[list[float]] = [[] for _ in range(n)]
    for r in results:
        f = np.asarray(r.efforts_of(effort_model), dtype=float)
        per_trial.append(r.effort_of(effort_model))
        for k, (button, fi) in enumerate(zip(r.buttons, f)):
            per_button[button] += fi
            if k < len(r.times) and r.pressed[k]:
                times[button].append(r.times[k])
        presses += sum(r.pressed)
        required += r.n_required
    per_button /= len(results)
    names = names or tuple(str(i + 1) for i in range(n))
    return Evaluation(
        layout=layout.cells, user=results[0].user, task=task.name, trials=len(results),
        seed=seed, effort_model=effort_model, per_trial=tuple(per_trial),
        per_button=tuple(ButtonEffort(i, layout.cells[i], float(per_button[i]),
                                      float(np.mean(times[i])) if times[i] else None,
                                      names[i] if i < len(names) else str(i + 1))
                         for i in range(n)),
        success_rate=float(np.mean([r.success for r in results])),
        press_rate=presses / required,
        completion_time_s=float(np.mean([r.completion_time_s for r in results])),
        completion_times_s=tuple(float(r.completion_time_s) for r in results),
        wall_s=wall_s,
        rest_effort=float(np.mean([r.rest_of(effort_model) for r in results])),
        design=design, endurance=summarize_endurance(task, results))


def summarize(layout: Layout, task: Task, rollouts: list[Rollout], seed: int,
              effort_model: str, wall_s: float) -> Evaluation:
    """Reduce rollouts of one layout to an Evaluation."""
    return summarize_trials(layout, task, [trial_of(r) for r in rollouts], seed, effort_model,
                            wall_s)


def check_trials(trials: int) -> int:
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise LayoutError(f"trials {trials!r} is not a positive integer; expected 1 or more")
    return int(trials)


def check_request(layout: Layout | str | tuple, task: str | Task | Design, trials: int,
                  effort_model: str) -> tuple[Layout, Task, int]:
    """Validate an evaluation request; raises LayoutError naming the bad value.

    ``task``: 'three', 'five', a Task, or a Design (its constraints and people are checked too).
    """
    if isinstance(task, Design):
        space = LayoutSpace(task)
        cells = space.parse(layout) if isinstance(layout, str) else space.check(
            layout.cells if isinstance(layout, Layout) else tuple(layout))
        task = get_task(task)
        layout = Layout.of(cells, task.canvas)
    else:
        task = get_task(task)
        layout = task.layout(layout)
    check_long_effort(task, effort_model)
    return layout, task, check_trials(trials)


def check_long_effort(task: Task, effort_model: str) -> str:
    """``effort_model`` if ``task`` can be scored by it; LayoutError naming it otherwise
    (endurance and strength left need a long task or fatigue acting)."""
    check_effort_model(effort_model)
    if effort_model in HIGHER_IS_BETTER and not (task.is_long or task.acting):
        raise LayoutError(f"--effort {effort_model} needs a long task (task.minutes in the "
                          "design) or --fatigue acting; the method's trial has no endurance")
    return effort_model


def design_ident(design: Design | None) -> dict | None:
    return None if design is None else design.ident()


def evaluate(layout: Layout | str | tuple, task: str | Task | Design = "three",
             user: str = "planner", trials: int = 3, seed: int = 0,
             effort_model: str = "3cc-r", scene: Scene | None = None, *,
             executor=None, person: Person | None = None) -> Evaluation:
    """Run ``trials`` seeded trials of ``user`` on ``layout`` and summarize their effort.

    ``task`` is 'three' or 'five' (the method's designs), a Task, or a Design.
    Every person of a design at once: ``studio.evaluate.population``.
    executor: where the trials run (``studio.evaluate.executors``; None: this process);
    person: whose body (None: the model as built). ``scene``: a scene of your own
    (this process only).
    """
    design = task if isinstance(task, Design) else None
    layout, task, trials = check_request(layout, task, trials, effort_model)
    seeds = [seed + k for k in range(trials)]
    t0 = time.perf_counter()
    if scene is not None:
        controller = get_user(user, scene)
        results = [trial_of(run_rollout(scene, controller, layout, task, s)) for s in seeds]
    else:
        results = run_trials(TrialSpec.of(task, user, person), [(layout.cells, seeds)],
                             executor).results[0]
    return summarize_trials(layout, task, results, seed, effort_model,
                            time.perf_counter() - t0, design_ident(design),
                            design.button_names if design else ())


@dataclass(frozen=True)
class CellCost:
    cell: int
    effort_mean: float | None    # mean F over the trials that pressed (None if none did)
    success_rate: float
    time_s: float | None         # mean seconds to the press over the trials that pressed


def cell_cost(cell: int, results: list[TrialResult], effort_model: str = "3cc-r") -> CellCost:
    """A cost-map cell from its trials (one press from rest each)."""
    ok = [r for r in results if r.success]
    return CellCost(
        cell=cell,
        effort_mean=float(np.mean([r.effort_of(effort_model) for r in ok])) if ok else None,
        success_rate=len(ok) / len(results),
        time_s=float(np.mean([r.completion_time_s for r in ok])) if ok else None)


def costmap(user: str = "planner", trials: int = 3, seed: int = 0, effort_model: str = "3cc-r",
            scene: Scene | None = None,
            progress: Callable[[int, int], None] | None = None,
            design: Design | None = None, button: str | int | None = None, *,
            executor=None, person: Person | None = None, cancel=None) -> list[CellCost]:
    """One button pressed from rest in each cell of the design's grid (press within 4 s).

    progress(done, total) counts cells. executor: where the cells' trials run (None: this
    process); person: whose body (None: the model as built); ``scene``: a scene of your
    own (this process only), already the person's. A cell that person cannot reach has
    ``effort_mean`` None. Every person at once: ``population.costmap_population``. A cancel
    returns the cells done so far.
    """
    if scene is None:
        return costmap_people([person], user, trials, seed, effort_model, progress, design,
                              button, executor=executor, cancel=cancel)[0]
    trials = check_trials(trials)
    check_effort_model(effort_model)
    task = costmap_task(design, button)
    controller = get_user(user, scene)
    out: list[CellCost] = []
    for cell in range(task.canvas.n_cells):
        if cancel is not None and cancel.is_set():
            break
        layout = Layout((cell,), task.canvas)
        out.append(cell_cost(cell, [trial_of(run_rollout(scene, controller, layout, task,
                                                         seed + k)) for k in range(trials)],
                             effort_model))
        if progress:
            progress(cell + 1, task.canvas.n_cells)
    return out


def costmap_people(people: Sequence[Person | None], user: str = "planner", trials: int = 3,
                   seed: int = 0, effort_model: str = "3cc-r",
                   progress: Callable[[int, int], None] | None = None,
                   design: Design | None = None, button: str | int | None = None, *,
                   executor=None, cancel=None) -> list[list[CellCost]]:
    """``costmap`` of each person (None: the model as built), every cell of every person
    in one batch on ``executor``: one cost map per person, in order, on the same trial
    seeds. progress(done, total) counts cells over the people. A cancel returns the
    cells done so far (complete people first, in order)."""
    trials = check_trials(trials)
    check_effort_model(effort_model)
    task = costmap_task(design, button)
    n_cells = task.canvas.n_cells
    seeds = [seed + k for k in range(trials)]
    specs = [TrialSpec.of(task, user, p) for p in people]
    requests = [((cell,), seeds, sp) for sp in specs for cell in range(n_cells)]
    out: list[list[CellCost]] = [[] for _ in people]
    for done in stream_trials(None, requests, executor, cancel=cancel):
        who, cell = divmod(done.index, n_cells)
        out[who].append(cell_cost(cell, done.results, effort_model))
        if progress:
            progress(done.index + 1, len(requests))
    return out


def costmap_png(cells: list[CellCost], path: str, title: str = "Effort per cell",
                trials: int | None = None, seed: int | None = None,
                canvas: Canvas = CANVAS, forbidden: Sequence[int] = (), **figure) -> None:
    """``costmap_figure`` written to ``path`` (its title also in the PNG's Title metadata);
    ``figure``: its keyword arguments (another figure than F)."""
    import matplotlib.pyplot as plt

    fig = costmap_figure(cells, title, trials, seed, canvas, forbidden, **figure)
    fig.savefig(path, metadata={"Title": costmap_title(title, trials, seed)})
    plt.close(fig)


def costmap_title(title: str, trials: int | None = None, seed: int | None = None) -> str:
    """'Effort per cell, planner user, 3 trials per cell, seed 0'."""
    if trials is not None:
        title += f", {trials} trial{'s' if trials != 1 else ''} per cell"
    if seed is not None:
        title += f", seed {seed}"
    return title


def costmap_figure(cells: list[CellCost], title: str = "Effort per cell",
                   trials: int | None = None, seed: int | None = None,
                   canvas: Canvas = CANVAS, forbidden: Sequence[int] = (), *,
                   value: Callable[[CellCost], float | None] | None = None,
                   text: Callable[[CellCost], str] | None = None, label: str | None = None,
                   higher_is_better: bool = False):
    """A rows x cols heatmap (a matplotlib Figure) with each cell's number and mean effort
    (and success when below 1); a cell no trial pressed says "unreachable", a ``forbidden``
    cell is hatched and says so (its value is kept: what it would cost).

    Another figure than F (``studio.evaluate.endurance_map``): ``value`` of a cell (None:
    unreachable), ``text`` its words in the cell, ``label`` what it is with its unit and
    direction (title and colour bar); ``higher_is_better`` turns the colours round, so
    dark is always the worse end.

    ``trials`` and ``seed`` (those of ``costmap``) are named in the title, which is wrapped
    to the figure's width above the map and its colour bar (constrained layout), so it is
    never cut at the edges nor drawn into the colour bar."""
    import textwrap

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from studio.glossary import measure_note, measure_words

    value = value or (lambda c: c.effort_mean)
    words = text or (lambda c: f"{c.effort_mean:.2f}")
    title = (costmap_title(title, trials, seed) + " (user's view: left is the user's left; "
             + (label if label else f"F: {measure_words()}") + ")")
    rows, cols = canvas.rows, canvas.cols
    grid = np.full((rows, cols), np.nan)
    for c in cells:
        if value(c) is not None:
            grid[c.cell // cols, c.cell % cols] = value(c)
    width_in = 1.25 * cols + 1.5
    fig, ax = plt.subplots(figsize=(width_in, 1.2 * rows + 1.1), dpi=120, layout="constrained")
    im = ax.imshow(grid, cmap="magma" if higher_is_better else "magma_r")
    small = cols > 6
    bad = set(forbidden)
    for c in cells:
        r, k = divmod(c.cell, cols)
        text = words(c) if value(c) is not None else "unreachable"
        if c.success_rate < 1:
            text += f"\n{c.success_rate:.0%} ok"
        if c.cell in bad:
            text += "\nforbidden"
            ax.add_patch(Rectangle((k - 0.5, r - 0.5), 1, 1, fill=False, hatch="///",
                                   edgecolor="0.5", linewidth=0))
        v = grid[r, k]
        dark = np.isfinite(v) and ((v < np.nanmean(grid)) if higher_is_better
                                   else (v > np.nanmean(grid)))
        ax.text(k, r, f"{c.cell}\n{text}", ha="center", va="center",
                fontsize=8 if small else 10, color="white" if dark else "black")
    ax.set_xticks(range(cols), [f"col {k}" for k in range(cols)])
    ax.set_yticks(range(rows), ["top", "middle", "bottom"] if rows == 3 else
                  [f"row {r}" for r in range(rows)])
    fontsize = 10
    chars = int(width_in * 72 / (0.55 * fontsize))      # characters that fit the width
    fig.suptitle("\n".join(textwrap.wrap(title, chars)), fontsize=fontsize)
    fig.colorbar(im, ax=ax, label="\n".join(textwrap.wrap(label or f"F ({measure_note()})",
                                                          34)))
    return fig
