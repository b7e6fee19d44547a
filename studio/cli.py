"""`python -m studio ...`: the command line that the tests and the studio share.

Output: ``--json`` prints one JSON object on stdout and nothing else there; progress
and anything a library prints go to stderr while a command runs (``serve`` aside).

Exit status:

- 0: done (``serve``: also when stopped by Ctrl+C or SIGTERM, a clean stop);
- 1: ``check``: a budget does not hold; ``bench``: a section could not be measured (its
  JSON still printed, the section named on stderr and in ``failed_sections``); any
  command on a Ray cluster whose head stopped answering (one line; the trials finished
  by then are kept in the store, so rerunning goes on from there);
- 2: bad input, with one line on stderr naming the value and what was expected;
  every option is checked before any work starts (output paths included);
- 130 (Ctrl+C, SIGINT) or 143 (SIGTERM): a command stopped by a signal, i.e. 128 + the
  signal number, as shells report it, with one line on stderr and no traceback; its
  worker processes are stopped with it, and what it had already stored is kept.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from studio import cliargs
from studio.budget_cli import COMMANDS as _BUDGET_COMMANDS
from studio.budget_cli import add_commands as _add_budget_commands
from studio.cliargs import BENCH_SECTIONS, command_of, stopped
from studio.cliargs import Parser as _Parser
from studio.errors import StudioError
from studio.evaluate.executors import add_executor_arguments, executor_from_args

EPILOG = ("exit status: 0 done (serve: also a stop by Ctrl+C or SIGTERM); 1 check: a budget "
          "fails, bench: a section could not be measured, any command: the Ray cluster was "
          "lost (finished trials kept); 2 bad input (one "
          "line on stderr); 130 stopped by Ctrl+C, 143 stopped by SIGTERM (one line on stderr, "
          "workers stopped, stored results kept)")



def _version() -> str:
    """'studio 0.1.0 (mujoco 3.17.0, myo-sim 0.2.4)': the package and the physics it needs."""
    from importlib import metadata

    def v(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"
    return (f"studio {v('fatigue-studio')} (mujoco {v('mujoco')}, myo-sim {v('myo-sim')})")


def _sub(sub, name: str, help_text: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=help_text, description=help_text, epilog=EPILOG)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="studio", description="Fatigue Studio: score and optimize VR button "
                "layouts with a simulated muscle-actuated arm.", epilog=EPILOG)
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    seed_help = f"trial seed, 0-{cliargs.SEED_MAX:,} (trial k uses seed + k)"
    trials_help = f"seeded trials per layout, 1-{cliargs.TRIALS_MAX:,}"

    s = _sub(sub, "serve", "the studio in the browser (the default command)")
    _serve_args(s)

    e = _sub(sub, "evaluate", "effort of one layout over seeded trials")
    e.add_argument("--layout", required=True, help="comma-separated cells in button order, e.g. "
                   "8,9,10, or the name of a layout saved on the design")
    e.add_argument("--user", default="planner", help="planner | rl")
    cliargs.task_argument(e)
    _design_arg(e)
    e.add_argument("--trials", type=cliargs.trials, default=3, help=trials_help)
    e.add_argument("--seed", type=cliargs.seed, default=0, help=seed_help)
    _effort_arg(e)
    cliargs.objective_argument(e)
    add_executor_arguments(e)
    e.add_argument("--json", action="store_true")

    from studio.optimize import EXTRA_METHODS, FRONT_ONLY_METHODS, METHODS
    o = _sub(sub, "optimize", "search the design's feasible layouts for the least effort")
    o.add_argument("--method", required=True,
                   help=" | ".join(METHODS + EXTRA_METHODS + FRONT_ONLY_METHODS)
                   + " (nsga2: with --objectives only)")
    cliargs.task_and_buttons_arguments(o)
    _design_arg(o, "a design file (.toml/.json) or built-in name: every method proposes only "
                   "layouts its constraints allow; default: the method's three-button design")
    o.add_argument("--user", default="planner", help="planner | rl")
    o.add_argument("--budget", type=cliargs.budget, default=None,
                   help=f"evaluations (distinct layouts), 1-{cliargs.BUDGET_MAX:,} "
                        "(default: the method's)")
    o.add_argument("--trials", type=cliargs.trials, default=1, help=trials_help)
    o.add_argument("--seed", type=cliargs.seed, default=0, help=seed_help + "; also the method's seed")
    o.add_argument("--method-seed", type=cliargs.seed, default=None,
                   help="the method's own seed, 0-" + f"{cliargs.SEED_MAX:,}"
                        " (default: --seed), so that runs of one method on different "
                        "seeds score layouts on the same trials")
    o.add_argument("--fresh-seeds", action="store_true",
                   help="new trial seeds for every evaluation (the method's noisy setting); "
                        "default: every layout on the same seeds")
    cliargs.objective_argument(o)
    _effort_arg(o, "what is optimized: ")
    o.add_argument("--objectives", type=_objectives_type, default=None,
                   help="two or more of effort,time,neck,reach (effort: the --effort "
                        "measure; time: completion time, s; neck: neck excess, degrees; "
                        "reach: reach excess, fraction of arm length; all lower is better): "
                        "also return the Pareto front of the layouts scored (--method "
                        "exhaustive: every feasible layout; bo: Ax's multi-objective BO; "
                        "nsga2: pymoo's NSGA-II) and its hypervolume")
    o.add_argument("--weights", type=_weights_type, default=None,
                   help="e.g. effort=1,time=0.5: every method minimizes this weighted sum of "
                        "the measures (as --objectives names them) in place of effort")
    o.add_argument("--batch", type=cliargs.int_range(1, cliargs.BATCH_MAX), default=1,
                   help="layouts random and bo propose at once, evaluated together on the "
                        f"executor, 1-{cliargs.BATCH_MAX:,} (default 1; random: the same "
                        "layouts whatever the batch; bo: Ax's batch of trials)")
    add_executor_arguments(o)
    o.add_argument("--json", action="store_true")

    c = _sub(sub, "compare", "paired statistics over several layouts")
    c.add_argument("--layout", action="append", required=True,
                   help="cells (8,9,10) or a saved layout's name; repeat for each layout")
    c.add_argument("--user", default="planner")
    cliargs.task_argument(c)
    _design_arg(c)
    c.add_argument("--trials", type=cliargs.trials, default=30, help=trials_help)
    c.add_argument("--seed", type=cliargs.seed, default=0, help=seed_help)
    _effort_arg(c)
    c.add_argument("--png", type=cliargs.output_file(".png"), default=None,
                   help="write a box plot here")
    cliargs.objective_argument(c)
    add_executor_arguments(c)
    c.add_argument("--json", action="store_true")

    m = _sub(sub, "costmap", "effort of one press from rest in each cell of the grid")
    m.add_argument("--user", default="planner")
    cliargs.task_argument(m)
    _design_arg(m)
    m.add_argument("--button", default=None,
                   help="the design's button whose size is pressed (default: the most pressed)")
    m.add_argument("--trials", type=cliargs.trials, default=3, help=trials_help)
    m.add_argument("--seed", type=cliargs.seed, default=0, help=seed_help)
    m.add_argument("--png", type=cliargs.output_file(".png"), default=None,
                   help="write a rows x cols heatmap here (the population's with several "
                        "people)")
    cliargs.objective_argument(m)
    _effort_arg(m, "the figure mapped (endurance, strength-left: pressing the button over "
                "and over for the design's long task, the person who fares worst per cell "
                "with several people): ")
    add_executor_arguments(m)
    m.add_argument("--json", action="store_true")

    pl = _sub(sub, "placement", "one layout at every placement of the design's [canvas] "
              "ranges (distance/up/right/tilt as {min, max, step}): where should the panel float?")
    pl.add_argument("--layout", required=True, help="comma-separated cells in button order")
    pl.add_argument("--design", default=None, metavar="FILE",
                    help="a design file whose [canvas] has ranges, e.g. "
                    "docs/designs/panel-placement.toml")
    from studio.design.design import FATIGUE_HELP, FATIGUE_MODELS
    pl.add_argument("--fatigue", default=None, choices=FATIGUE_MODELS, help=FATIGUE_HELP)
    pl.add_argument("--user", default="planner", help="planner | rl")
    pl.add_argument("--trials", type=cliargs.trials, default=1, help=trials_help + " (default 1)")
    pl.add_argument("--seed", type=cliargs.seed, default=0, help=seed_help)
    _effort_arg(pl)
    pl.add_argument("--png", type=cliargs.output_file(".png"), default=None,
                    help="write heatmap slices of F over the ranged keys here")
    add_executor_arguments(pl)
    pl.add_argument("--json", action="store_true")

    x = _sub(sub, "export", "write a layout for a game engine: glTF 2.0 binary (.glb: the "
             "canvas and each button as named meshes, metres, origin at the eye point, +X "
             "right, +Y up, -Z ahead) or the studio's layout JSON (.json)")
    x.add_argument("--layout", required=True, help="comma-separated cells in button order, or "
                   "the name of a layout saved on the design")
    _design_arg(x, fatigue=False)
    cliargs.placement_argument(x)
    cliargs.task_argument(x)
    x.add_argument("--name", default="layout", help="the layout's name in the file")
    x.add_argument("--out", type=_export_path, required=True, metavar="FILE",
                   help="panel.glb (glTF 2.0 binary) or layout.json (the Sessions tab's JSON)")
    x.add_argument("--json", action="store_true")

    t = _sub(sub, "train-motion", "train the RL motion agent (PPO)")
    steps = cliargs.int_range(1, cliargs.STEPS_MAX)
    t.add_argument("--steps", type=steps, default=None, help="PPO control steps")
    t.add_argument("--resume", action="store_true")
    t.add_argument("--seed", type=cliargs.seed, default=0)
    t.add_argument("--out", type=cliargs.output_dir, default=None,
                   help="model directory (default models/)")
    t.add_argument("--bc-steps", type=cliargs.int_range(0, cliargs.STEPS_MAX), default=None,
                   help="behaviour-cloning control steps before PPO (0: no warm start)")
    t.add_argument("--episode-s", type=cliargs.float_range(0.0, 600.0, "s"), default=None,
                   help="fine-tuning episode length (s), at most 600")
    t.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    _design_arg(t, "validate the policy on this design for each of its people (no "
                "training); writes nothing unless --out DIR is given, then records the bodies "
                "in DIR's card, and those it presses for at 95 %% or more are served from then "
                "on", fatigue=False)

    b = _sub(sub, "bench", "speed as ratios against raw MuJoCo stepping (progress on stderr)")
    b.add_argument("--repeats", type=cliargs.int_range(1, cliargs.REPEATS_MAX), default=5)
    b.add_argument("--only", type=_sections, default=None, metavar="SECTION[,SECTION]",
                   help="run only these sections: " + ", ".join(BENCH_SECTIONS)
                        + " (e.g. --only physics for a few seconds; soak runs only when named)")
    b.add_argument("--minutes", type=cliargs.float_range(0.1, cliargs.SOAK_MINUTES_MAX),
                   default=30.0, help="soak: minutes of moves in the studio (default 30)")
    b.add_argument("--json", action="store_true")
    _design_arg(b, "also time this design (default: the 4 x 8 example of docs/designs)",
                fatigue=False)

    v = _sub(sub, "validate", "check the fatigue models against published human data "
             "(endurance of sustained holds, Rohmert's curve, the method's Borg ratings)")
    v.add_argument("--quick", action="store_true",
                   help="3 loads (20, 50, 80 %%) and 1 planner trial per layout (default: "
                        "9 loads, 10 trials)")
    v.add_argument("--json", action="store_true")

    g = sub.add_parser("design", help="check a design file, or write a commented template")
    gs = g.add_subparsers(dest="design_command", parser_class=_Parser, required=True)
    gc = _sub(gs, "check", "validate a design file and say what it holds")
    gc.add_argument("file", help="a .toml or .json design file, or a built-in name")
    gc.add_argument("--json", action="store_true")
    gn = _sub(gs, "new", "write a commented template design file")
    gn.add_argument("file", type=cliargs.output_file(".toml"), help="the .toml file to write")
    gn.add_argument("--force", action="store_true", help="replace an existing file")
    _add_budget_commands(sub)   # check, report
    return p


def _sections(text: str) -> tuple[str, ...]:
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    bad = [s for s in names if s not in BENCH_SECTIONS]
    if bad or not names:
        raise argparse.ArgumentTypeError(
            f"{(bad or [text])[0]!r} is not a section; expected one or more of "
            + ", ".join(BENCH_SECTIONS))
    return names


EXPORT_SUFFIXES = (".glb", ".json")


def _export_path(text: str) -> str:
    """An argparse type: a writable .glb or .json file name."""
    problem = cliargs.output_problem(text)
    if problem is not None:
        raise argparse.ArgumentTypeError(problem)
    suffix = Path(text).suffix.lower()
    if suffix not in EXPORT_SUFFIXES:
        raise argparse.ArgumentTypeError(
            f"{text!r} " + (f"ends in {suffix}" if suffix else "has no suffix")
            + "; expected a .glb (glTF 2.0 binary) or .json (layout JSON) file name")
    return text


def _objectives_type(text: str) -> tuple[str, ...]:
    """--objectives effort,time[,neck,reach] (``studio.optimize.pareto.parse_objectives``)."""
    from studio.optimize.pareto import ObjectivesError, parse_objectives
    try:
        return parse_objectives(text)
    except ObjectivesError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--objectives").lstrip(": "))


def _weights_type(text: str) -> dict[str, float]:
    """--weights effort=1,time=0.5 (``studio.optimize.pareto.parse_weights``)."""
    from studio.optimize.pareto import ObjectivesError, parse_weights
    try:
        return parse_weights(text)
    except ObjectivesError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--weights").lstrip(": "))


def _effort_arg(p: argparse.ArgumentParser, lead: str = "") -> None:
    from studio.design.measures import EFFORT_MODELS, MEASURES

    p.add_argument("--effort", default="3cc-r", choices=EFFORT_MODELS,
                   help=lead + "; ".join(f"{k}: {v}" for k, v in MEASURES.items())
                   + " (endurance and strength-left: long tasks or --fatigue acting)")


def _design_arg(p: argparse.ArgumentParser, help_text: str | None = None,
                fatigue: bool = True) -> None:
    from studio.design.design import FATIGUE_HELP, FATIGUE_MODELS

    p.add_argument("--design", default=None, metavar="FILE",
                   help=help_text or "a design file (.toml/.json) or built-in name "
                   "(method-three, method-five); default: the method's three-button design")
    if fatigue:
        p.add_argument("--fatigue", default=None, choices=FATIGUE_MODELS, help=FATIGUE_HELP)
        cliargs.placement_argument(p)


def design_of(args, default: str = "three"):
    """The command's design: --design, or the method's design named by --task/--buttons."""
    from studio.design.design import resolve_design

    return resolve_design(getattr(args, "design", None), getattr(args, "task", None),
                          getattr(args, "buttons", None), default, getattr(args, "fatigue", None),
                          getattr(args, "placement", None))


def _serve_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=cliargs.port, default=8080, help="0-65535 (0: any free port)")
    s.add_argument("--no-browser", action="store_true")
    s.add_argument("--allow-remote", action="store_true",
                   help="required to bind to an address other than loopback")
    _design_arg(s, "open the studio with this design", fatigue=False)
    s.add_argument("--sessions", type=cliargs.output_dir, default=None,
                   help="sessions directory (default sessions/)")


def _emit(args, payload: dict, text: str) -> None:
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(payload) + "\n")
    else:
        sys.stdout.write(text.rstrip() + "\n")
    sys.stdout.flush()


@contextlib.contextmanager
def _stdout_to_stderr():
    """While a command works, whatever writes to stdout (a library's banner, a C
    library, a child process) writes to stderr, so stdout holds only the result."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        fd = None                       # e.g. pytest's capsys: Python-level redirect only
    saved = None
    if fd is not None:
        try:
            sys.stderr.flush()
            saved = os.dup(fd)
            os.dup2(sys.stderr.fileno(), fd)
        except (AttributeError, OSError, ValueError):
            saved = None
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stderr.flush()
        if saved is not None:
            os.dup2(saved, fd)
            os.close(saved)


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



def _grid_text(cells, canvas, forbidden=()) -> list[str]:
    """The cost map as text: a header of columns, then one line per row (top, middle,
    bottom for three rows, else row 0, 1, ...) of 'cell: F'; a forbidden cell's F in
    brackets, a cell no trial pressed 'unreachable'."""
    bad = set(forbidden)

    def entry(x) -> str:
        v = "unreachable" if x.effort_mean is None else f"{x.effort_mean:.3f}"
        return f"{x.cell:>{len(str(canvas.n_cells - 1))}}: " + (f"[{v}]" if x.cell in bad else v)

    labels = (["top", "middle", "bottom"] if canvas.rows == 3
              else [f"row {r}" for r in range(canvas.rows)])
    entries = [entry(x) for x in cells]
    w = max(len(e) for e in entries) + 2
    lw = max(len(t) for t in labels) + 2
    lines = [" " * lw + "".join(f"{'col ' + str(k):<{w}}" for k in range(canvas.cols)).rstrip()]
    for r in range(canvas.rows):
        row = entries[r * canvas.cols:(r + 1) * canvas.cols]
        lines.append(f"{labels[r]:<{lw}}" + "".join(f"{e:<{w}}" for e in row).rstrip())
    return lines


def cmd_costmap(args):
    from dataclasses import asdict

    from studio.evaluate.evaluation import costmap_png, costmap_task, get_user
    from studio.evaluate.population import costmap_population, distinct_bodies
    from studio.glossary import measure_words
    from studio.progress import Progress
    from studio.sim.scene import scene_for

    design = design_of(args)
    if args.effort in ("endurance", "strength-left"):      # over the design's long task
        from studio.evaluate.endurance_map import cli_endurance_costmap
        return cli_endurance_costmap(args, design)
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
        for pm in maps.people:
            lines += [f"person {pm.person.name!r} (share {pm.share:.2f})"
                      + (f", cannot reach cells {','.join(map(str, pm.unreachable))}"
                         if pm.unreachable else ", reaches every cell") + ":",
                      *_grid_text(pm.cells, c, forbidden)]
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


def cmd_design(args):
    from studio.design.describe import TEMPLATE, check_report
    from studio.design.design import load_design, parse_design

    if args.design_command == "check":
        return check_report(load_design(args.file))
    path = Path(args.file)
    if path.exists() and not args.force:
        raise StudioError(f"{args.file!r} exists; expected a new file name (or --force to "
                          "replace it)")
    parse_design(TEMPLATE, source="template")          # the template is itself valid
    path.write_text(TEMPLATE, encoding="utf-8")
    return ({"written": str(path)},
            f"wrote {path}; edit it, then: python -m studio design check {path}")


def cmd_export(args):
    """`export`: the layout as .glb (``studio.design.export_glb``) or the layout JSON."""
    from studio.design.export_glb import FRAME, layout_glb, panel_pose
    from studio.design.space import LayoutSpace
    from studio.store.saved import saved_cells

    design = design_of(args)
    cells = LayoutSpace(design).parse(saved_cells([args.layout], design)[0])
    out = Path(args.out)
    if out.suffix.lower() == ".glb":
        data = layout_glb(cells, design, args.name)
        kind = "glTF 2.0 binary"
    else:
        from studio.app.sessions import export_text
        from studio.design.geometry import Layout
        data = export_text(Layout.of(cells, design.canvas), design, args.name).encode("utf-8")
        kind = "layout JSON"
    try:
        out.write_bytes(data)
    except OSError as exc:
        raise StudioError(f"--out {args.out!r} cannot be written ({exc.strerror}); expected a "
                          "writable file") from None
    pose = panel_pose(cells, design)
    c = pose.canvas_centre
    lines = [f"wrote {out} ({kind}, {len(data):,} bytes): layout {','.join(map(str, cells))} "
             f"of design {design.name!r}"]
    if kind.startswith("glTF"):
        lines.append(f"frame: {FRAME}")
        lines.append(f"  canvas {pose.width:.3f} x {pose.height:.3f} m, centre ({c[0]:+.3f}, "
                     f"{c[1]:+.3f}, {c[2]:+.3f}) m, tilt {design.canvas.tilt:g} deg")
        lines += [f"  {b.name} (cell {b.cell}, {b.size:.3f} m): ({b.position[0]:+.3f}, "
                  f"{b.position[1]:+.3f}, {b.position[2]:+.3f}) m" for b in pose.buttons]
    payload = {"out": str(out), "format": "glb" if kind.startswith("glTF") else "json",
               "bytes": len(data), "layout": list(cells), "design": design.ident(),
               "frame": FRAME, "canvas": {"width_m": pose.width, "height_m": pose.height,
                                          "centre_m": list(c), "tilt_deg": design.canvas.tilt},
               "buttons": [{"name": b.name, "cell": b.cell, "size_m": b.size,
                            "position_m": list(b.position)} for b in pose.buttons]}
    return payload, "\n".join(lines)


def cmd_optimize(args):
    from studio.optimize import cli_optimize
    return cli_optimize(args)


def cmd_compare(args):
    from studio.evaluate.compare import cli_compare
    return cli_compare(args)


def cmd_placement(args):
    from studio.evaluate.placement import cli_placement
    return cli_placement(args)


def cmd_train_motion(args):
    from studio.users.train_motion import cli_train
    return cli_train(args)


def cmd_bench(args):
    from studio.bench import run_bench
    return run_bench(repeats=args.repeats, only=args.only, design=args.design,
                     minutes=args.minutes)


def cmd_validate(args):
    from studio.evaluate.validation import cli_validate
    return cli_validate(args)


def cmd_serve(args) -> int:
    from studio.app.server import serve
    status = serve(host=args.host, port=args.port, open_browser=not args.no_browser,
                   allow_remote=args.allow_remote, sessions_dir=args.sessions,
                   design=args.design)
    return 0 if status is None else int(status)


COMMANDS = {"serve": cmd_serve, "evaluate": cmd_evaluate, "optimize": cmd_optimize,
            "compare": cmd_compare, "costmap": cmd_costmap, "placement": cmd_placement, "export": cmd_export, "train-motion": cmd_train_motion,
            "bench": cmd_bench, "design": cmd_design, "validate": cmd_validate,
            **_BUDGET_COMMANDS}


def _run(args) -> int:
    if args.command == "serve":
        return cmd_serve(args)
    with _stdout_to_stderr():
        payload, text, *status = COMMANDS[args.command](args)   # (payload, text[, status])
    _emit(args, payload, text)
    return status[0] if status else 0


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit status (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else argv
    command = command_of(argv)
    try:
        parser = build_parser()
        if command == "serve" and (not argv or argv[0] not in ("serve", "--version")):
            argv = ["serve", *argv]
        args = parser.parse_args(argv)
        command = args.command or command
        return _run(args)
    except SystemExit as exc:             # argparse: --help (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except StudioError as exc:     # 2: what was asked cannot be done; 1 where it says so
        sys.stderr.write(f"studio {command}: error: {' '.join(str(exc).split())}\n")
        return getattr(exc, "exit_status", 2)
    except KeyboardInterrupt as exc:      # Ctrl+C, or SIGTERM (studio.lifetime.Terminated)
        return stopped(command, exc)
