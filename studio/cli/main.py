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
import importlib
import json
import os
import sys
from pathlib import Path

from studio.cli import args as arguments
from studio.cli.args import BENCH_SECTIONS, command_of, stopped
from studio.cli.args import Parser as _Parser
from studio.cli.check_report import add_commands as _add_budget_commands
from studio.cli.executor_args import add_executor_arguments
from studio.errors import StudioError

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
    seed_help = f"trial seed, 0-{arguments.SEED_MAX:,} (trial k uses seed + k)"
    trials_help = f"seeded trials per layout, 1-{arguments.TRIALS_MAX:,}"

    s = _sub(sub, "serve", "the studio in the browser (the default command)")
    _serve_args(s)

    e = _sub(sub, "evaluate", "effort of one layout over seeded trials")
    e.add_argument("--layout", required=True, help="comma-separated cells in button order, e.g. "
                   "8,9,10, or the name of a layout saved on the design")
    arguments.user_argument(e)
    arguments.task_argument(e)
    _design_arg(e)
    e.add_argument("--trials", type=arguments.trials, default=3, help=trials_help)
    e.add_argument("--seed", type=arguments.seed, default=0, help=seed_help)
    _effort_arg(e)
    arguments.objective_argument(e)
    add_executor_arguments(e)
    e.add_argument("--json", action="store_true")

    from studio.optimize import EXTRA_METHODS, FRONT_ONLY_METHODS, METHODS
    o = _sub(sub, "optimize", "search the design's feasible layouts for the least effort")
    o.add_argument("--method", required=True,
                   help=" | ".join(METHODS + EXTRA_METHODS + FRONT_ONLY_METHODS)
                   + " (nsga2: with --objectives only)")
    arguments.task_and_buttons_arguments(o)
    _design_arg(o, "a design file (.toml/.json) or built-in name: every method proposes only "
                   "layouts its constraints allow; default: the method's three-button design")
    arguments.user_argument(o)
    o.add_argument("--budget", type=arguments.budget, default=None,
                   help=f"evaluations (distinct layouts), 1-{arguments.BUDGET_MAX:,} "
                        "(default: the method's)")
    o.add_argument("--trials", type=arguments.trials, default=1, help=trials_help)
    o.add_argument("--seed", type=arguments.seed, default=0, help=seed_help + "; also the method's seed")
    o.add_argument("--method-seed", type=arguments.seed, default=None,
                   help="the method's own seed, 0-" + f"{arguments.SEED_MAX:,}"
                        " (default: --seed), so that runs of one method on different "
                        "seeds score layouts on the same trials")
    o.add_argument("--fresh-seeds", action="store_true",
                   help="new trial seeds for every evaluation (the method's noisy setting); "
                        "default: every layout on the same seeds")
    arguments.objective_argument(o)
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
    o.add_argument("--batch", type=arguments.int_range(1, arguments.BATCH_MAX), default=1,
                   help="layouts random and bo propose at once, evaluated together on the "
                        f"executor, 1-{arguments.BATCH_MAX:,} (default 1; random: the same "
                        "layouts whatever the batch; bo: Ax's batch of trials)")
    add_executor_arguments(o)
    o.add_argument("--json", action="store_true")

    c = _sub(sub, "compare", "paired statistics over several layouts")
    c.add_argument("--layout", action="append", required=True,
                   help="cells (8,9,10) or a saved layout's name; repeat for each layout")
    arguments.user_argument(c)
    arguments.task_argument(c)
    _design_arg(c)
    c.add_argument("--trials", type=arguments.trials, default=30, help=trials_help)
    c.add_argument("--seed", type=arguments.seed, default=0, help=seed_help)
    _effort_arg(c)
    c.add_argument("--png", type=arguments.output_file(".png"), default=None,
                   help="write a box plot here")
    arguments.objective_argument(c)
    add_executor_arguments(c)
    c.add_argument("--json", action="store_true")

    m = _sub(sub, "costmap", "effort of one press from rest in each cell of the grid")
    arguments.user_argument(m)
    arguments.task_argument(m)
    _design_arg(m)
    m.add_argument("--button", default=None,
                   help="the design's button whose size is pressed (default: the most pressed)")
    m.add_argument("--trials", type=arguments.trials, default=3, help=trials_help)
    m.add_argument("--seed", type=arguments.seed, default=0, help=seed_help)
    m.add_argument("--png", type=arguments.output_file(".png"), default=None,
                   help="write a rows x cols heatmap here (the population's with several "
                        "people)")
    arguments.objective_argument(m)
    m.set_defaults(objective=None)     # None: mean for F; the long map shows the worst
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
    arguments.user_argument(pl)
    pl.add_argument("--trials", type=arguments.trials, default=1, help=trials_help + " (default 1)")
    pl.add_argument("--seed", type=arguments.seed, default=0, help=seed_help)
    _effort_arg(pl)
    pl.add_argument("--png", type=arguments.output_file(".png"), default=None,
                    help="write heatmap slices of F over the ranged keys here")
    add_executor_arguments(pl)
    pl.add_argument("--json", action="store_true")

    x = _sub(sub, "export", "write a layout for a game engine: glTF 2.0 binary (.glb: the "
             "canvas and each button as named meshes, metres, origin at the eye point, +X "
             "right, +Y up, -Z ahead) or the studio's layout JSON (.json)")
    x.add_argument("--layout", required=True, help="comma-separated cells in button order, or "
                   "the name of a layout saved on the design")
    _design_arg(x, fatigue=False)
    arguments.placement_argument(x)
    arguments.task_argument(x)
    x.add_argument("--name", default="layout", help="the layout's name in the file")
    x.add_argument("--out", type=_export_path, required=True, metavar="FILE",
                   help="panel.glb (glTF 2.0 binary) or layout.json (the Sessions tab's JSON)")
    x.add_argument("--json", action="store_true")

    t = _sub(sub, "train-motion", "train the RL motion agent (PPO)")
    steps = arguments.int_range(1, arguments.STEPS_MAX)
    t.add_argument("--steps", type=steps, default=None, help="PPO control steps")
    t.add_argument("--resume", action="store_true")
    t.add_argument("--seed", type=arguments.seed, default=0)
    t.add_argument("--out", type=arguments.output_dir, default=None,
                   help="model directory (default models/)")
    t.add_argument("--bc-steps", type=arguments.int_range(0, arguments.STEPS_MAX), default=None,
                   help="behaviour-cloning control steps before PPO (0: no warm start)")
    t.add_argument("--episode-s", type=arguments.float_range(0.0, 600.0, "s"), default=None,
                   help="fine-tuning episode length (s), at most 600")
    t.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    _design_arg(t, "validate the policy on this design for each of its people (no "
                "training); writes nothing unless --out DIR is given, then records the bodies "
                "in DIR's card, and those it presses for at 95 %% or more are served from then "
                "on", fatigue=False)

    b = _sub(sub, "bench", "speed as ratios against raw MuJoCo stepping (progress on stderr)")
    b.add_argument("--repeats", type=arguments.int_range(1, arguments.REPEATS_MAX), default=5)
    b.add_argument("--only", type=_sections, default=None, metavar="SECTION[,SECTION]",
                   help="run only these sections: " + ", ".join(BENCH_SECTIONS)
                        + " (e.g. --only physics for a few seconds; soak runs only when named)")
    b.add_argument("--minutes", type=arguments.float_range(0.1, arguments.SOAK_MINUTES_MAX),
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
    gn.add_argument("file", type=arguments.output_file(".toml"), help="the .toml file to write")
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
    from studio.outputs import check_output
    try:
        check_output(text)
    except StudioError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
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
        arguments.placement_argument(p)


def _serve_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=arguments.port, default=8080, help="0-65535 (0: any free port)")
    s.add_argument("--no-browser", action="store_true")
    s.add_argument("--allow-remote", action="store_true",
                   help="required to bind to an address other than loopback")
    _design_arg(s, "open the studio with this design", fatigue=False)
    s.add_argument("--sessions", type=arguments.output_dir, default=None,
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


def cmd_serve(args) -> int:
    from studio.app.server import serve
    status = serve(host=args.host, port=args.port, open_browser=not args.no_browser,
                   allow_remote=args.allow_remote, sessions_dir=args.sessions,
                   design=args.design)
    return 0 if status is None else int(status)


#: Each command's function, as "module:function" under studio.cli, imported when it runs
#: (so that --help and a bad option answer without loading the stages).
COMMANDS = {"evaluate": "evaluate_cmd:cmd_evaluate", "costmap": "evaluate_cmd:cmd_costmap",
            "optimize": "optimize_cmd:cmd_optimize", "compare": "compare_cmd:cmd_compare",
            "placement": "placement_cmd:cmd_placement", "export": "design_cmd:cmd_export",
            "design": "design_cmd:cmd_design", "train-motion": "train_cmd:cmd_train_motion",
            "bench": "bench:cmd_bench", "validate": "validate_cmd:cmd_validate",
            "check": "check_report:cmd_check", "report": "check_report:cmd_report"}


def command_function(name: str):
    """The function that runs command ``name`` (``COMMANDS``)."""
    module, function = COMMANDS[name].split(":")
    return getattr(importlib.import_module(f"studio.cli.{module}"), function)


def _run(args) -> int:
    if args.command == "serve":
        return cmd_serve(args)
    with _stdout_to_stderr():
        payload, text, *status = command_function(args.command)(args)   # (payload, text[, status])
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
