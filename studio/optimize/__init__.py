"""Layout optimizers: static, random, exhaustive, Ax BO and the PPO UI agent.

The studio runs any method as a background job through this API::

    from studio.optimize import OptimizeConfig, run_optimization
    result = run_optimization(OptimizeConfig("bo", design=design, budget=40),
                              progress=cb, cancel=event)
    result.best_layout, result.best_effort, result.history

Every method works on a design (``studio.design.design.Design``; ``buttons=3|5``
names the method's two) and proposes only its feasible layouts
(``studio.design.space.LayoutSpace``; BO may also propose a layout with a repeated
cell, told a penalty without a simulation). Every method is one ``Optimizer``
(``base.py``: configure, suggest, report, best) driven against one ``Objective``
(``objective.py``: mean F over seeded trials of the design's task, cached,
budgeted, cancellable). ``budget`` counts evaluations, i.e. distinct simulated
layouts, the same unit for every method (at most the design's feasible layouts).
Besides ``METHODS`` the baseline ``heuristic`` (``heuristic.py``) runs through the
same API.

A design whose ``[canvas]`` has ranges (not placed by ``--placement``) is searched over
placements x layouts together (``joint.py``: a ``JointSpace`` of candidates and a
``JointObjective`` with one ``Objective`` per placement); the result's ``best_layout``
then has its ``placement`` beside it in ``extra``. ``rl`` and fresh seeds refuse such a
design (``SINGLE_PLACEMENT_METHODS``): they need ``--placement``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from studio.design.design import Design
from studio.design.measures import HIGHER_IS_BETTER, check_effort_model, cost_sign
from studio.errors import OptimizeError
from studio.glossary import measure_words

METHODS = ("static", "random", "exhaustive", "bo", "rl")
EXTRA_METHODS = ("heuristic",)
#: Methods that only search for a Pareto front (``--objectives``): pymoo's NSGA-II.
FRONT_ONLY_METHODS = ("nsga2",)
BUTTONS = (3, 5)


@dataclass(frozen=True)
class OptimizeConfig:
    """What to optimize. design: a Design, a design file or a built-in name; None: the
    method's design with ``buttons`` (3, the default, or 5) buttons; with a design,
    ``buttons`` is None or its number of buttons. budget: evaluations (distinct
    simulated layouts); None = the method's default; never more than the design's
    feasible layouts (except with fresh seeds). trials: seeded trials per evaluation
    (trial k uses seed + k).
    seed: the trial seed and, unless ``method_seed`` is given, the method's own seed.
    fresh_seeds: every evaluation draws new trial seeds (from seed and the evaluation's
    number, so a run repeats); a layout proposed again is simulated again and counts
    again; the method sees each draw, the result reports the layout with the best mean
    over its draws (``objective.py`` explains). batch: layouts random and bo propose
    at once, evaluated together on the executor (random proposes the same layouts in
    the same order whatever the batch; bo asks Ax for a batch of trials, a different
    search for each batch size); the other methods propose one at a time, exhaustive
    everything at once."""

    method: str
    buttons: int | None = None
    user: str = "planner"
    budget: int | None = None
    trials: int = 1
    seed: int = 0
    method_seed: int | None = None
    fresh_seeds: bool = False
    batch: int = 1
    objective: str = "mean"    # over a design's people: mean | worst (population.OBJECTIVES)
    design: Design | str | None = None
    effort: str = "3cc-r"      # what is optimized (studio.evaluate.trial.MEASURES)
    #: Two or more of effort, time, neck, reach (``pareto.OBJECTIVES``): the run also
    #: returns the Pareto front of the layouts it scored (exhaustive: every one; bo: Ax's
    #: multi-objective BO). None: one objective, effort.
    objectives: tuple[str, ...] | None = None
    #: {measure: weight}: every method minimizes the weighted sum of those measures (each
    #: as minimized, ``pareto.py``) in place of effort. None: effort alone.
    weights: dict | None = None


@dataclass(frozen=True)
class OptimizeResult:
    """The outcome of one run. history: best effort after each evaluation."""

    method: str
    best_layout: tuple[int, ...]
    best_effort: float
    evaluations: int
    wall_s: float
    history: tuple[float, ...]
    cancelled: bool = False
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        out = {"method": self.method,
               "best_layout": list(self.best_layout) if self.best_layout is not None else None,
               "best_effort": self.best_effort if self.best_layout is not None else None,
               "evaluations": self.evaluations, "wall_s": self.wall_s,
               "history": list(self.history), "cancelled": self.cancelled}
        for k, v in self.extra.items():
            out.setdefault(k, v)
        return out


def get_optimizer(method: str):
    """A fresh optimizer for ``method`` (imports the heavy ones lazily)."""
    if method == "static":
        from studio.optimize.simple import StaticLayout
        return StaticLayout()
    if method == "random":
        from studio.optimize.simple import RandomSearch
        return RandomSearch()
    if method == "exhaustive":
        from studio.optimize.simple import Exhaustive
        return Exhaustive()
    if method == "bo":
        from studio.optimize.bo import AxBO
        return AxBO()
    if method == "rl":
        from studio.optimize.rl import UIAgent
        return UIAgent()
    if method == "heuristic":
        from studio.optimize.heuristic import FrequencyHeuristic
        return FrequencyHeuristic()
    raise OptimizeError(f"unknown method {method!r}; expected one of "
                        f"{', '.join(METHODS + EXTRA_METHODS)}")


def config_design(config: OptimizeConfig) -> Design:
    """The design a config optimizes (OptimizeError or DesignError naming a bad value)."""
    from studio.design.design import TASK_BUILTINS, builtin_design, load_design

    b = config.buttons
    if b is not None and (isinstance(b, bool) or not isinstance(b, int)):
        raise OptimizeError(f"{b!r} buttons is not a number of buttons; expected 3 or 5")
    if config.design is None:
        if b is not None and b not in BUTTONS:
            raise OptimizeError(f"{b!r} buttons is not supported; expected 3 or 5 (the "
                                "method's designs), or a design")
        return builtin_design(TASK_BUILTINS["five" if b == 5 else "three"])
    design = config.design if isinstance(config.design, Design) else load_design(config.design)
    if b is not None and b != design.n_buttons:
        raise OptimizeError(f"{b} buttons, but design {design.name!r} has {design.n_buttons}; "
                            "expected no buttons or the design's")
    return design


def check_config(config: OptimizeConfig) -> Design:
    """Refuse a bad config before any work (one clear message naming the value); returns
    the config's design."""
    if config.method not in METHODS + EXTRA_METHODS + FRONT_ONLY_METHODS:
        raise OptimizeError(f"unknown method {config.method!r}; expected one of "
                            f"{', '.join(METHODS + EXTRA_METHODS + FRONT_ONLY_METHODS)}")
    if config.method in FRONT_ONLY_METHODS and config.objectives is None:
        raise OptimizeError(f"--method {config.method} finds a Pareto front; expected "
                            "--objectives with two or more of effort,time,neck,reach")
    design = config_design(config)
    from studio.optimize.joint import has_ranges
    if has_ranges(design):
        _check_joint(config, design)
    if config.method == "exhaustive":
        from studio.optimize.joint import space_of
        refusal = space_of(design).exhaustive_refusal()
        if refusal is not None:
            raise OptimizeError(refusal)
    for name in ("budget", "trials", "batch"):
        v = getattr(config, name)
        if v is None and name == "budget":
            continue
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise OptimizeError(f"{name} {v!r} is not a positive integer; expected 1 or more")
    if not isinstance(config.fresh_seeds, bool):
        raise OptimizeError(f"fresh_seeds {config.fresh_seeds!r} is not True or False")
    from studio.evaluate.population import check_objective
    check_objective(config.objective)
    if check_effort_model(config.effort) in HIGHER_IS_BETTER and design.task.fatigue_model != \
            "acting":
        raise OptimizeError(f"--effort {config.effort} needs a long task (task.minutes in the "
                            "design) or --fatigue acting; the method's trial has no endurance")
    _check_tradeoffs(config)
    ms = config.method_seed
    if ms is not None and (isinstance(ms, bool) or not isinstance(ms, int)):
        raise OptimizeError(f"method_seed {ms!r} is not an integer")
    from studio.users import USERS, UserError
    if config.user not in USERS:
        raise UserError(f"unknown user {config.user!r}; expected one of {', '.join(USERS)}")
    return design


#: The methods that return a Pareto front with ``objectives`` (nsga2 only that).
FRONT_METHODS = ("exhaustive", "bo", "nsga2")


#: Methods that search one placement only: on a design with [canvas] ranges they need
#: --placement (the UI agent's PPO policy acts on cells; a placement is no cell).
SINGLE_PLACEMENT_METHODS = ("rl",)


def _check_joint(config: OptimizeConfig, design: Design) -> None:
    """A design with [canvas] ranges: every method searches placements x layouts, except
    those that cannot (``SINGLE_PLACEMENT_METHODS``), and never with fresh seeds."""
    n = len(design.placements())
    example = ",".join(f"{k}={v:g}" for k, v in design.default_placement.items())
    if config.method in SINGLE_PLACEMENT_METHODS:
        raise OptimizeError(f"--method {config.method} searches layouts at one placement, and "
                            f"design {design.name!r} leaves {n} placements open; give "
                            f"--placement (e.g. --placement {example})")
    if config.fresh_seeds:
        raise OptimizeError(f"--fresh-seeds over design {design.name!r}'s {n} placements is "
                            f"not supported; give --placement (e.g. --placement {example}) or "
                            "drop --fresh-seeds")


def _check_tradeoffs(config: OptimizeConfig) -> None:
    from studio.optimize.pareto import ObjectivesError, parse_objectives, parse_weights

    try:
        if config.objectives is not None:
            parse_objectives(config.objectives)
        if config.weights is not None:
            parse_weights(config.weights)
    except ObjectivesError as exc:
        raise OptimizeError(str(exc)) from None
    if config.objectives is not None:
        if config.weights is not None:
            raise OptimizeError("--objectives and --weights together; expected one: a front "
                                "of several measures, or one weighted objective")
        if config.method not in FRONT_METHODS:
            raise OptimizeError(f"--objectives with --method {config.method}; expected "
                                f"--method {', '.join(FRONT_METHODS[:-1])} or "
                                f"{FRONT_METHODS[-1]} (a front needs the exhaustive search, "
                                "multi-objective BO or NSGA-II)")
        if config.fresh_seeds:
            raise OptimizeError("--objectives with --fresh-seeds; expected common seeds (a "
                                "front compares every layout on the same trials)")


def run_optimization(config: OptimizeConfig, progress=None, cancel=None,
                     store=None, executor=None) -> OptimizeResult:
    """Run one method to its budget (or until ``cancel.is_set()``).

    progress(done, total, best_effort, best_layout) after each evaluation (total is
    the budget). store: a ``studio.store.Store`` for the evaluation cache, or None.
    executor: where layouts are simulated (``studio.evaluate.executors``; None: this
    process, and local worker processes for the exhaustive search's prefix tree); the
    result is the same on every executor.
    """
    from studio.optimize.base import SearchSpace, drive
    from studio.optimize.objective import Objective

    design = check_config(config)
    t0 = time.perf_counter()
    if config.objectives is not None and config.method == "bo":
        from studio.optimize.mobo import AxMOBO  # Ax's multi-objective BO
        opt = AxMOBO(tuple(config.objectives))
    elif config.method == "nsga2":
        from studio.optimize.nsga import NSGA2  # pymoo's NSGA-II
        opt = NSGA2(tuple(config.objectives))
    else:
        opt = get_optimizer(config.method)
    from studio.optimize.joint import JointObjective, has_ranges
    # A design with [canvas] ranges: placements x layouts, one Objective per placement.
    objective = (JointObjective if has_ranges(design) else Objective)(
        design, user=config.user, trials=config.trials, seed=config.seed,
        store=store, progress=progress, cancel=cancel,
        fresh_seeds=config.fresh_seeds, objective=config.objective,
        executor=executor, effort_model=config.effort,
        weights=_weights(config))
    if config.objectives is not None and config.method in ("bo", "nsga2"):
        opt.measures = objective.measures
    layouts = objective.space
    space = SearchSpace(design=design, layouts=layouts, task=objective.task.name,
                        user=config.user, trials=config.trials, seed=config.seed,
                        frequencies=objective.frequencies)
    budget = config.budget if config.budget is not None else opt.default_budget_for(space)
    if not config.fresh_seeds:         # no more evaluations than feasible layouts
        budget = min(budget, layouts.count())
    objective.budget = budget
    method_seed = config.seed if config.method_seed is None else config.method_seed
    opt.batch = config.batch
    opt.configure(space, budget, method_seed)
    cancelled = drive(opt, objective, max_proposals=_max_proposals(config.method, budget))
    extra = {"design": design.ident(), "buttons": design.n_buttons, "user": config.user,
             "task": objective.task.name, "trials": config.trials, "seed": config.seed,
             "method_seed": method_seed, "budget": budget, "fresh_seeds": config.fresh_seeds,
             "batch": config.batch,
             "feasible_layouts": layouts.count(),
             "simulation_s": objective.sim_seconds, "store_hits": objective.store_hits,
             "simulated_layouts": len(objective.simulated),
             "repeated_cell_proposals": objective.repeated_cells}
    for k, v in opt.extra().items():   # a method's facts never replace these (e.g. trials)
        extra.setdefault(k, v)
    if space.frequency_weighted and objective.best_layout is not None:
        s = objective.cache[objective.best_layout]
        extra["frequencies"] = list(objective.frequencies)
        extra["weighted_effort"] = float(sum(p * f for p, f in zip(objective.frequencies,
                                                                    s.per_button)))
    if config.method == "rl":           # the trained policy's own layout beside the best scored
        from studio.optimize.rl import score_policy_layouts
        after = None if cancelled else _mean_effort(config, design, store)
        if after is not None and config.weights is not None:
            # The policy's own layout scored by the same weighted sum as the run's (outside
            # its budget, through an objective of its own on the same store).
            side = Objective(design, user=config.user, trials=config.trials, seed=config.seed,
                             store=store, objective=config.objective,
                             effort_model=config.effort, weights=_weights(config))
            after = lambda layout: side.score(layout).effort  # noqa: E731
        extra.update(score_policy_layouts(extra, objective.peek, after))
    sign = cost_sign(config.effort)     # the objective minimizes sign * the measure
    extra["effort"] = config.effort
    if config.weights is not None:      # the weighted sum is minimized as it is
        sign = 1.0
        extra["weights"] = _weights(config)
    if config.objectives is not None:
        from studio.optimize.fronts import front_extra
        extra.update(front_extra(objective, tuple(config.objectives), config.effort, store))
    best_layout = objective.best_layout
    if isinstance(objective, JointObjective):
        # The best candidate's layout, and its placement beside it.
        extra["placements"] = objective.space.n_placements
        extra["layouts_per_placement"] = objective.space.layouts.count()
        extra["placements_searched"] = len({c[0] for c in objective.cache})
        if best_layout is not None:
            best_layout, extra["placement"] = objective.split(best_layout)
    elif design.placement:              # a design placed by --placement: where it stood
        extra["placement"] = design.placement
    return OptimizeResult(
        method=config.method, best_layout=best_layout,
        best_effort=sign * objective.best_effort,
        evaluations=objective.evaluations, wall_s=time.perf_counter() - t0,
        history=tuple(sign * h for h in objective.history), cancelled=bool(cancelled),
        extra=extra)


def _weights(config: OptimizeConfig) -> dict | None:
    from studio.optimize.pareto import parse_weights
    return None if config.weights is None else parse_weights(config.weights)


def _mean_effort(config: OptimizeConfig, design: Design, store):
    """layout -> mean F over the run's trial seeds, as the objective scores it (not counted
    as an evaluation of the run; the design's constraints are checked)."""

    def mean_effort(layout: tuple[int, ...]) -> float:
        people = design.people
        if len(people) > 1 or any(not p.is_default_body for p in people):
            from studio.evaluate.population import score_population
            return score_population(tuple(layout), design, config.user, config.trials,
                                    config.seed, config.objective, store=store).mean
        if store is not None:
            from studio.evaluate.cached import evaluate_cached
            return evaluate_cached(tuple(layout), design, user=config.user, trials=config.trials,
                                   seed=config.seed, store=store).mean
        from studio.evaluate.evaluation import evaluate
        return evaluate(tuple(layout), design, user=config.user, trials=config.trials,
                        seed=config.seed).mean

    return mean_effort


def _max_proposals(method: str, budget: int) -> int | None:
    # RL repeats cached layouts by design (it ends by its timestep cap); BO by its
    # trial cap; the others never repeat themselves.
    return None


def open_store():
    """The default evaluation store, when the store module is present (else None)."""
    try:
        from studio.store import Store
    except ImportError:
        return None
    return Store()


def count(n: int, noun: str, plural: str | None = None) -> str:
    """'1 evaluation', '4,896 evaluations' (plural: when it is not noun + 's')."""
    return f"{n:,} {noun if n == 1 else plural or noun + 's'}"


def named_layout(cells, button_names=None) -> str:
    """'21,28,22,23 (ok 21, cancel 28, menu 22, back 23)': the cells, then each button's
    name and cell (just the cells without names)."""
    text = ",".join(map(str, cells))
    if not button_names or len(button_names) != len(cells):
        return text
    return f"{text} (" + ", ".join(f"{n} {c}" for n, c in zip(button_names, cells)) + ")"


def describe(result: OptimizeResult, button_names=None) -> str:
    """A few readable lines about a result (button_names: the design's, in layout order)."""
    from studio.glossary import placement_text
    x = result.extra
    design = x.get("design") or {}
    head = (f"{result.method}: design {design.get('name', '?')!r} ({x.get('buttons', '?')} "
            f"buttons, {x.get('feasible_layouts', 0):,} feasible "
            + (f"placement and layout pairs: {x['placements']:,} placements x "
               f"{x['layouts_per_placement']:,} layouts" if "placements" in x else "layouts")
            + "), "
            f"{x.get('user', '?')} user, {count(x.get('trials', 1), 'trial')} per layout, "
            f"seed {x.get('seed', 0)}")
    if result.best_layout is None:
        return head + "\nno layout was evaluated" + (" (cancelled)" if result.cancelled else "")
    best = "best layout scored" if result.method == "rl" else "best layout"
    hits = int(x.get("store_hits", 0))
    lines = [head,
             f"{best} {named_layout(result.best_layout, button_names)}: "
             + (f"weighted sum {result.best_effort:.4f} (lower is better)" if "weights" in x
                else ("F" if x.get("effort", "3cc-r") in ("3cc-r", "ce") else "")
                + f" = {result.best_effort:.4f} ({measure_words(x.get('effort', '3cc-r'))})"),
             *([f"at placement {placement_text(x['placement'])}"
                + (f" (the best of {x['placements']:,} placements x "
                   f"{x['layouts_per_placement']:,} layouts searched together)"
                   if "placements" in x else " (--placement)")]
               if x.get("placement") else []),
             f"{count(result.evaluations, 'evaluation')} (distinct "
             + ("placement and layout pairs" if "placements" in x else "layouts") + "): "
             f"{result.evaluations - hits:,} simulated, {hits:,} read from the store; "
             f"{result.wall_s:.1f} s wall (simulation {x.get('simulation_s', 0.0):.1f} s)"]
    if "weights" in x:
        lines.append("minimized: " + " + ".join(f"{w:g} x {k}" for k, w in x["weights"].items())
                     + " (effort: the --effort measure; time s; neck degrees; reach fraction "
                     "of arm length)")
    if "front" in x:
        from studio.optimize.fronts import front_lines
        lines.extend(front_lines(x, button_names))
    if "weighted_effort" in x:
        lines.append(f"frequency-weighted effort sum(pi_i F_i) = {x['weighted_effort']:.4f}")
    if result.method == "bo":
        lines.append(f"Ax: {count(x.get('ax_trials') or 0, 'Ax trial')} ({x.get('invalid_trials')} with a repeated "
                     f"cell, {x.get('repeated_trials')} repeats), "
                     f"{x.get('ax_seconds', 0.0):.1f} s in Ax")
    if result.method == "rl":
        lines.append(f"PPO: {x.get('timesteps')} timesteps in {len(x.get('runs', []))} run(s) "
                     f"({x.get('restarts', 0)} restart(s) after convergence)")
        if "policy_layout" in x:
            pe = x.get("policy_effort")
            f = ("two buttons in one cell, not a valid layout" if not x.get("policy_valid", True)
                 else "not scored (cancelled)" if pe is None
                 else f"F = {pe:.4f}" + (", scored after the run" if x.get("policy_scored_after")
                                        else ""))
            lines.append(f"trained policy's layout (its greedy action) "
                         f"{named_layout(x['policy_layout'], button_names)}: {f}")
    if result.method == "heuristic":
        at = (f" at placement {placement_text(x['start_placement'])}"
              if x.get("start_placement") else "")
        lines.append(f"start {named_layout(x['start_layout'], button_names)}{at} from the cost "
                     f"map ({count(x['costmap_rollouts'], 'single press', 'single presses')}), "
                     f"{count(x['restarts'], 'restart')}")
    if result.cancelled:
        lines.append("cancelled: best so far")
    return "\n".join(lines)
