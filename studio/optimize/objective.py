"""What every optimizer minimizes: a layout's mean effort F over seeded trials.

``Objective`` is the one place where layouts are simulated during an optimization.
It scores layouts of one design (``studio.design.design.Design``): through the
design's Task (``get_task(design)``), its scene (``scene_for(task)``) and its
feasible-layout space (``studio.design.space.LayoutSpace``). It never simulates an
infeasible layout: a layout with a repeated cell is told ``DUPLICATE_PENALTY``
without a simulation (BO may propose one); any other broken constraint is a bug of
the method that proposed it and raises ``InfeasibleLayout``.
It caches every score (an in-memory dict, plus the evaluation store when one is
given), so a layout proposed twice costs one simulation; it counts
``evaluations`` as distinct simulated layouts; it keeps ``history`` (the best
effort after each evaluation), calls ``progress`` after each evaluation, checks
``cancel`` before each simulation and refuses to simulate beyond ``budget``.

Common seeds (the default): trial k of an evaluation uses trial seed ``seed + k``
(as ``studio.evaluate``), so the objective is a deterministic function of the layout
for a given seed, and all methods of one run see the same noise draws (paired).

Fresh seeds (``fresh_seeds=True``, the method's noisy setting): every evaluation
draws its own trial seeds, ``fresh_trial_seeds(seed, i, trials)`` for evaluation
number i of the run, so a run is repeatable but a layout scored twice gets two
different draws, and each costs one evaluation of the budget (nothing is served
from the in-memory cache; the store still answers a draw it holds). The method is
told each evaluation's own draw (``score`` returns it: an independent noisy
observation, what BO's GP and PPO's returns are built for), while the objective
keeps every draw of a layout and judges layouts by the mean of the draws it has:
``cache``, ``peek``, ``best_layout``/``best_effort`` and ``history`` (the best such
mean after each evaluation, which may rise when a new draw raises the leader's
mean). No prefix tree is used then (no two evaluations share a seed).

Populations: on a design whose ``[[people]]`` are more than the default body, a
layout's score is the population figure under ``objective`` (``mean``: share-weighted
mean F over people; ``worst``: the worst-off person's F), each person on the same trial
seeds (the numbers of ``studio.evaluate.population.score_population``). A batch of
``TREE_MIN_BATCH`` or more new layouts goes through one prefix tree per distinct body
(``studio.evaluate.population_tree``: the same seeds, the numbers of full rollouts); a
smaller one is simulated as full rollouts, every person and layout in one batch on the
executor (``population.stream_populations``). Fresh seeds are refused.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from studio.design.design import TASK_BUILTINS, Design, Person, builtin_design, load_design
from studio.design.geometry import CANVAS, Layout, LayoutError
from studio.design.space import LayoutSpace
from studio.design.task import FAIL_PENALTY, Task, get_task
from studio.evaluate import cached
from studio.evaluate.batches import stream_tree, stream_trials
from studio.evaluate.evaluation import Evaluation, summarize_trials
from studio.evaluate.executors import LocalExecutor
from studio.evaluate.tasks import TrialSpec
from studio.evaluate.trial import TrialResult, cost_sign
from studio.users import USERS, UserError, get_user

#: Effort given to a layout that puts two buttons in one cell (never simulated).
#: As large as a failed press: the method's "large penalty" for ill-formed layouts.
DUPLICATE_PENALTY = FAIL_PENALTY

#: Below this many new layouts, a batch is simulated one layout at a time.
TREE_MIN_BATCH = 32

#: Mixed into the seed of fresh trial seeds, so they are not the common seeds' stream.
FRESH_SEEDS_STREAM = 0xF7E5


def fresh_trial_seeds(seed: int, evaluation: int, trials: int) -> list[int]:
    """The trial seeds of evaluation number ``evaluation`` (0-based) of a fresh-seeds run."""
    rng = np.random.default_rng([int(seed), FRESH_SEEDS_STREAM, int(evaluation)])
    return [int(s) for s in rng.integers(0, 2**31 - 1, size=trials)]


class Cancelled(Exception):
    """Raised by ``Objective`` when ``cancel`` is set before a simulation."""


class BudgetExhausted(Exception):
    """Raised by ``Objective`` when a new layout would exceed the evaluation budget."""


class InfeasibleLayout(LayoutError):
    """A method proposed a layout its design's constraints forbid (never simulated)."""


@dataclass(frozen=True)
class LayoutScore:
    """The objective's verdict on one layout.

    effort: mean F over the trials (FAIL_PENALTY per unpressed button; DUPLICATE_PENALTY
    for a layout with a repeated cell). per_button: mean F_i per button (effort of the
    transitions to button i). frequencies: mean usage frequency of each button over the
    trials' sequences. success_rate: fraction of trials that pressed every button.
    valid: False for a repeated cell (nothing was simulated).
    """

    layout: tuple[int, ...]
    effort: float
    per_button: tuple[float, ...]
    frequencies: tuple[float, ...]
    success_rate: float
    valid: bool = True
    time_s: float | None = None      # mean completion time over the same trials, seconds
    cost: float | None = None        # the effort measure as minimized, before any weights

    @classmethod
    def of(cls, evaluation: Evaluation, frequencies: tuple[float, ...]) -> "LayoutScore":
        """The optimizer's view of an Evaluation (mean F, mean F_i, success rate, mean
        completion time). For a measure where higher is better (endurance, strength left)
        ``effort`` is its negative (``trial.cost_sign``): every optimizer minimizes
        ``effort``."""
        cost = cost_sign(evaluation.effort_model) * evaluation.mean
        return cls(evaluation.layout, cost,
                   tuple(b.mean for b in evaluation.per_button), frequencies,
                   evaluation.success_rate, time_s=float(evaluation.completion_time_s),
                   cost=cost)


def is_valid(layout: Sequence[int], n_cells: int = CANVAS.n_cells) -> bool:
    return len(set(layout)) == len(layout) and all(0 <= int(c) < n_cells for c in layout)


def design_of(task: str | Task | Design) -> Design | None:
    """The design behind an objective's ``task``: a Design as is, 'three'/'five' the
    method's designs, a design file or built-in name loaded; a bare Task has none."""
    if isinstance(task, Design):
        return task
    if isinstance(task, Task):
        return None
    if task in TASK_BUILTINS:
        return builtin_design(TASK_BUILTINS[task])
    return load_design(task)


def _check_user(user: str) -> None:
    if user not in USERS:
        raise UserError(f"unknown user {user!r}; expected one of {', '.join(USERS)}")
    get_user(user)          # a missing RL policy fails here, before any work


@dataclass
class Objective:
    """Mean effort of a layout on ``task`` for ``user`` over ``trials`` seeded trials.

    task: a Design (its Task, scene and constraints), 'three'/'five' (the method's
    designs), a design file, or a bare Task (then only distinct cells are asked).
    progress(done, total, best_effort, best_layout) is called after each evaluation
    (total is ``budget``, or None). cancel: anything with ``is_set()``. fresh_seeds:
    new trial seeds for every evaluation (see the module docstring); ``draws`` then
    holds every layout's TrialResults. executor: where new layouts are simulated
    (``studio.evaluate.executors``; None: this process, and local worker processes for
    the prefix tree); a batch's results are recorded in a fixed order whichever
    executor ran it, so the history and the best layout do not depend on it.
    """

    task: Task | Design | str
    user: str = "planner"
    trials: int = 1
    seed: int = 0
    budget: int | None = None
    store: object | None = None
    effort_model: str = "3cc-r"
    progress: Callable | None = None
    cancel: object | None = None
    workers: int | None = None
    fresh_seeds: bool = False
    executor: object | None = None
    objective: str = "mean"
    cache: dict = field(default_factory=dict)
    draws: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    evaluations: int = 0
    best_layout: tuple[int, ...] | None = None
    best_effort: float = float("inf")
    sim_seconds: float = 0.0
    store_hits: int = 0
    simulated: list = field(default_factory=list)   # layouts simulated here, in order
    repeated_cells: int = 0                          # proposals told DUPLICATE_PENALTY
    weights: dict | None = None     # {measure: weight}: minimize their weighted sum (pareto.py)
    _comfort: dict = field(default_factory=dict, repr=False)
    _pending_store: list = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        self.design = design_of(self.task)
        self.task = get_task(self.design if self.design is not None else self.task)
        self.space = LayoutSpace(self.design) if self.design is not None else None
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or self.trials < 1:
            raise LayoutError(f"trials {self.trials!r} is not a positive integer; expected 1 or more")
        _check_user(self.user)
        if not isinstance(self.fresh_seeds, bool):
            raise LayoutError(f"fresh_seeds {self.fresh_seeds!r} is not True or False")
        self._frequencies = tuple(float(x) for x in self.task.frequencies())
        people = self.design.people if self.design is not None else ()
        self.population = len(people) > 1 or any(not p.is_default_body for p in people)
        if self.population and self.fresh_seeds:
            raise LayoutError(f"fresh seeds over a population ({len(people)} people of design "
                              f"{self.design.name!r}) are not supported; expected common seeds")
        self._spec = TrialSpec.of(self.task, self.user)

    @property
    def frequencies(self) -> tuple[float, ...]:
        """Share of a trial's presses that go to each button (``Task.frequencies``, pi_i)."""
        return self._frequencies

    def layout(self, cells: Sequence[int]) -> Layout:
        """A Layout of ``cells`` on the task's canvas."""
        return Layout(tuple(cells), self.task.canvas)

    @property
    def exhausted(self) -> bool:
        return self.budget is not None and self.evaluations >= self.budget

    def cancelled(self) -> bool:
        return self.cancel is not None and self.cancel.is_set()

    # -- scoring -------------------------------------------------------------------------
    def invalid_score(self, layout: tuple[int, ...]) -> LayoutScore:
        n = len(layout)
        return LayoutScore(layout, DUPLICATE_PENALTY, (DUPLICATE_PENALTY / n,) * n,
                           self._frequencies, 0.0, valid=False)

    def check(self, layout: Sequence[int]) -> tuple[int, ...]:
        """The layout as a tuple of cells; LayoutError for the wrong number of buttons or a
        cell off the grid, InfeasibleLayout for a broken constraint (a repeated cell passes:
        it is scored as ``invalid_score``)."""
        layout = tuple(int(c) for c in layout)
        if len(layout) != self.task.n_buttons:
            raise LayoutError(f"layout {','.join(map(str, layout))} has {len(layout)} buttons; "
                              f"the {self.task.name} task expects {self.task.n_buttons}")
        for c in layout:
            self.task.canvas.check_cell(c)
        if self.space is not None and len(set(layout)) == len(layout):
            why = self.space.why_infeasible(layout)
            if why is not None:
                raise InfeasibleLayout(f"an optimizer proposed an infeasible layout: {why}")
        return layout

    def is_valid(self, layout: tuple[int, ...]) -> bool:
        """Distinct cells (``check`` has already refused every other broken constraint)."""
        return len(set(layout)) == len(layout)

    def peek(self, layout: Sequence[int]) -> LayoutScore | None:
        """The score if it costs no simulation (cached or invalid), else None.

        Under fresh seeds: the mean over the layout's draws so far."""
        layout = self.check(layout)
        if not self.is_valid(layout):
            return self.invalid_score(layout)
        return self.cache.get(layout)

    def score(self, layout: Sequence[int]) -> LayoutScore:
        """Score one layout (simulating it if it is new; always, under fresh seeds)."""
        return self.score_many([layout])[0]

    def __call__(self, layout: Sequence[int]) -> float:
        return self.score(layout).effort

    def score_many(self, layouts: Iterable[Sequence[int]]) -> list[LayoutScore]:
        """Score layouts; new ones are simulated (as a shared-prefix tree when many).

        Raises Cancelled or BudgetExhausted before simulating a layout that it may not;
        everything scored until then stays in the cache and the history. Under fresh
        seeds every valid layout asked for is a new evaluation, and its score is that draw.
        """
        layouts = [self.check(lay) for lay in layouts]
        self.repeated_cells += sum(not self.is_valid(lay) for lay in layouts)
        if self.fresh_seeds:
            draws = iter(self._score_fresh([lay for lay in layouts if self.is_valid(lay)]))
            return [next(draws) if self.is_valid(lay) else self.invalid_score(lay)
                    for lay in layouts]
        new: list[tuple[int, ...]] = []
        seen: set = set()
        for lay in layouts:
            if self.is_valid(lay) and lay not in self.cache and lay not in seen:
                seen.add(lay)
                new.append(lay)
        if new:
            self._from_store(new)
            new = [lay for lay in new if lay not in self.cache]
        if new:
            if self.cancelled():
                raise Cancelled()
            if self.exhausted:
                raise BudgetExhausted()
            allowed = new if self.budget is None else new[:self.budget - self.evaluations]
            self._simulate(allowed)
            if len(allowed) < len(new):
                raise BudgetExhausted()
        return [self.peek(lay) for lay in layouts]

    def _record(self, score: LayoutScore) -> None:
        self.cache[score.layout] = score
        self.evaluations += 1
        if self.fresh_seeds:       # a layout's mean moves with each draw: the best is re-judged
            best = min(self.cache.values(), key=lambda s: (s.effort, s.layout))
            self.best_effort, self.best_layout = best.effort, best.layout
        elif (score.effort, score.layout) < (self.best_effort, self.best_layout or ()):
            self.best_effort, self.best_layout = score.effort, score.layout  # ties: lowest layout
        self.history.append(self.best_effort)
        if self.progress is not None:
            self.progress(self.evaluations, self.budget, self.best_effort, self.best_layout)

    # -- simulation backends -------------------------------------------------------------
    def _simulate(self, layouts: list[tuple[int, ...]]) -> None:
        t0 = time.perf_counter()
        try:
            if len(layouts) >= TREE_MIN_BATCH:
                self._simulate_tree(layouts)
            else:
                self._simulate_batch(layouts)
        finally:
            self._flush_store()
            self.sim_seconds += time.perf_counter() - t0

    def _simulate_batch(self, layouts: list[tuple[int, ...]]) -> None:
        """Every trial seed of each layout (the store's trials read, the rest on the
        executor), recorded in the order asked; a population's layouts are scored by
        ``score_population``'s numbers, every person and layout in one batch."""
        if self.population:
            from studio.evaluate.population import check_objective, stream_populations
            check_objective(self.objective)
            for j, pop in stream_populations(layouts, self.design, self.user, self.trials,
                                             self.seed, self.effort_model, self.store,
                                             executor=self.executor, cancel=self.cancel):
                self.simulated.append(layouts[j])
                self._record(self._scored(pop.reduced(self.objective)))
        else:
            seeds = [self.seed + k for k in range(self.trials)]
            for done in stream_trials(self._spec, [(lay, seeds) for lay in layouts],
                                      self.executor, self.store, cancel=self.cancel):
                self.simulated.append(layouts[done.index])
                self._record(self._score_of(done.results))
        if self.cancelled():
            raise Cancelled()

    def _simulate_tree(self, layouts: list[tuple[int, ...]]) -> None:
        """All trial seeds of many layouts through the prefix tree, in parallel.

        The tree shares the segments of plan steps that ask for the same cells; the
        buttons are drawn without collision, so a layout's trial does not depend on the
        cells of buttons it has not pressed yet, and every plan (sequences, counts,
        rests, all buttons shown) is exact through it. A population: one tree per
        distinct body (``_simulate_population_tree``).
        """
        if self.population:
            self._simulate_population_tree(layouts)
            return
        seeds = [self.seed + k for k in range(self.trials)]
        tree_map(layouts, self.task, self.user, seeds, self._tree_done,
                 cancel=self.cancel, workers=self.workers, executor=self.executor)
        if self.cancelled():
            raise Cancelled()

    def _simulate_population_tree(self, layouts: list[tuple[int, ...]]) -> None:
        """Every person's trials of many layouts through one prefix tree per distinct body
        (the store read and written there), each layout recorded by its population figure
        in the tree's order; on ``executor`` (None: local worker processes, as ``tree_map``)."""
        from studio.evaluate.population import check_objective
        from studio.evaluate.population_tree import stream_population_tree
        check_objective(self.objective)
        own = self.executor is None
        ex = LocalExecutor(self.workers) if own else self.executor
        try:
            for done in stream_population_tree(layouts, self.design, self.user, self.trials,
                                               self.seed, self.effort_model, self.store,
                                               executor=ex, cancel=self.cancel):
                if done.simulated:
                    self.simulated.append(done.layout)
                self._record(self._scored(done.population.reduced(self.objective)))
        finally:
            if own:
                ex.close()
        if self.cancelled():
            raise Cancelled()

    def _score_fresh(self, layouts: list[tuple[int, ...]]) -> list[LayoutScore]:
        """Fresh-seeds evaluations of valid ``layouts`` (each its own draw, in order; see the
        module docstring): the scores of the draws."""
        if not layouts:
            return []
        if self.cancelled():
            raise Cancelled()
        if self.exhausted:
            raise BudgetExhausted()
        allowed = layouts if self.budget is None else layouts[:self.budget - self.evaluations]
        first = self.evaluations
        requests = [(lay, fresh_trial_seeds(self.seed, first + j, self.trials))
                    for j, lay in enumerate(allowed)]
        t0, simulated, out = time.perf_counter(), False, []
        for done in stream_trials(self._spec, requests, self.executor, self.store,
                                  cancel=self.cancel):
            lay = allowed[done.index]
            if self.store is not None and done.store_hits == self.trials:
                self.store_hits += 1
            else:
                simulated = True
                self.simulated.append(lay)
            self.draws.setdefault(lay, []).extend(done.results)
            self._record(self._score_of(self.draws[lay]))
            out.append(self._score_of(done.results))
        if simulated or len(out) < len(allowed):
            self.sim_seconds += time.perf_counter() - t0
        if len(out) < len(allowed):
            raise Cancelled()
        if len(allowed) < len(layouts):
            raise BudgetExhausted()
        return out

    def _tree_done(self, results: list[TrialResult]) -> None:
        """One layout's TrialResults (one per trial seed) arrived from the tree."""
        self.simulated.append(tuple(results[0].layout))
        self._pending_store.extend(results)
        if len(self._pending_store) >= 64 * self.trials:
            self._flush_store()
        self._record(self._score_of(results))

    def _score_of(self, results: list[TrialResult]) -> LayoutScore:
        ev = summarize_trials(self.layout(results[0].layout), self.task, results,
                              results[0].seed, self.effort_model, 0.0)
        return self._scored(ev)

    def _scored(self, evaluation: Evaluation) -> LayoutScore:
        """``LayoutScore.of``; with ``weights``, ``effort`` is their weighted sum of the
        measures (``measures``; the effort measure as minimized)."""
        score = LayoutScore.of(evaluation, self._frequencies)
        if not self.weights:
            return score
        m = self.measures(score)
        from dataclasses import replace
        return replace(score, effort=float(sum(w * m[k] for k, w in self.weights.items())))

    # -- the measures beside effort (studio.optimize.pareto) -----------------------------
    def comfort(self, layout: Sequence[int]) -> tuple[float, float]:
        """(neck excess, degrees; reach excess, fraction of arm length) of a layout: the
        largest over its buttons and the design's people (pure geometry, as
        ``studio.evaluate.comfort_measures``)."""
        layout = tuple(int(c) for c in layout)
        if layout not in self._comfort:
            from studio.evaluate.comfort_measures import button_measures
            people = list(self.design.people) if self.design is not None else [None]
            rows = [b for p in people for b in button_measures(self.task.canvas, layout, p)]
            self._comfort[layout] = (max(b["neck_excess_deg"] for b in rows),
                                     max(b["reach_excess"] for b in rows))
        return self._comfort[layout]

    def measures(self, score: LayoutScore) -> dict[str, float]:
        """{effort, time, neck, reach} of a scored layout, each as minimized (effort: the
        measure's cost, ``cost_sign`` times it)."""
        neck, reach = self.comfort(score.layout)
        return {"effort": score.cost if score.cost is not None else score.effort,
                "time": score.time_s if score.time_s is not None else float("nan"),
                "neck": neck, "reach": reach}

    # -- the evaluation store (studio.store through studio.evaluate.cached) ------
    def _from_store(self, layouts: list[tuple[int, ...]]) -> None:
        """Scores of layouts whose every trial is already in the store (no simulation)."""
        if self.store is None or self.population:     # score_population reads the store
            return
        seeds = [self.seed + k for k in range(self.trials)]
        found = cached.lookup(self.store, layouts, self.task, self.user, seeds)
        for lay in layouts:                    # in the order asked, for a stable history
            if self.exhausted:
                return
            if lay in found:
                self.store_hits += 1
                self._record(self._score_of(found[lay]))

    def _flush_store(self) -> None:
        if self.store is not None and self._pending_store:
            cached.save(self.store, self._pending_store, self.task, self.user)
        self._pending_store = []


# -- prefix-tree evaluation through an executor, streamed layout by layout --------------

def tree_map(layouts: list[tuple[int, ...]], task: str | Task, user: str, seeds: list[int] | int,
             on_result: Callable, cancel=None, workers: int | None = None, executor=None,
             person: Person | None = None) -> None:
    """Trials ``seeds`` of each distinct layout through the prefix tree, one chunk per task.

    Layouts are cut into chunks that share a simulated prefix
    (``studio.evaluate.batches.tree_chunks``) and run on ``executor`` (None: local worker
    processes, ``workers`` of them, default all cores; this process for one worker or
    in a daemonic process such as a studio job). ``on_result([TrialResult per seed])``
    runs in this process for each layout, in chunk order whatever order the chunks
    finish in, so the same inputs give the same sequence of results on every executor.
    ``cancel`` stops the tasks; results after it are dropped. ``person``: whose body
    (None: the model as built).
    """
    seeds = [seeds] if isinstance(seeds, int) else list(seeds)
    spec = TrialSpec.of(task, user, person)
    own = executor is None
    ex = LocalExecutor(workers) if own else executor
    try:
        for _, results in stream_tree(spec, layouts, seeds, ex, cancel):
            if cancel is not None and cancel.is_set():
                return
            on_result(results)
    finally:
        if own:
            ex.close()
