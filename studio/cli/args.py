"""Argument types and the parser that every command line of the package shares.

Every type checks its value completely at parse time, so bad input fails before any
work with one line naming the option, the value and what was expected.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from studio.design.objectives import OBJECTIVES
from studio.errors import StudioError
from studio.lifetime import exit_status, ignore_signals, signal_name
from studio.outputs import check_output

#: The sections of `bench`, in the order they run (its --only choices).
BENCH_SECTIONS = ("physics", "planner", "bodies", "population", "population-tree", "all-cores",
                  "costmap", "tree", "design-4x8", "rl-training", "exhaustive", "bo", "ui-agent",
                  "drag", "replay", "rl-trial", "cluster", "long-task", "placement", "front-step",
                  "soak")
#: Sections that run only when named in --only (``soak`` lasts --minutes, 30 by default).
OPT_IN_SECTIONS = ("soak",)
SOAK_MINUTES_MAX = 24 * 60
#: Trial seeds: numpy's generators take non-negative integers; 32 bits keep every
#: derived seed (SB3, numpy's legacy seeding) valid.
SEED_MAX = 2**32 - 1
TRIALS_MAX = 10_000          # trials per layout
BUDGET_MAX = 10_000_000      # evaluations (distinct layouts) of one optimization
STEPS_MAX = 1_000_000_000    # training control steps
REPEATS_MAX = 1_000          # bench repeats
BATCH_MAX = 10_000           # layouts an optimizer proposes at once


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: error: {' '.join(message.split())}\n")
        raise SystemExit(2)


def _parse_int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def integer(text: str) -> int:
    return _parse_int(text)


def int_range(lo: int, hi: int):
    """An argparse type: an integer from ``lo`` to ``hi`` (inclusive)."""

    def parse(text: str) -> int:
        value = _parse_int(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"{value} is out of range; expected an integer from {lo:,} to {hi:,}")
        return value

    parse.__name__ = f"integer {lo}-{hi}"
    return parse


def positive_int(text: str) -> int:
    value = _parse_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not a positive integer; expected 1 or more")
    return value


seed = int_range(0, SEED_MAX)
trials = int_range(1, TRIALS_MAX)
budget = int_range(1, BUDGET_MAX)
port = int_range(0, 65535)


def int_choice(*choices: int):
    """An argparse type: one of ``choices``."""

    def parse(text: str) -> int:
        value = _parse_int(text)
        if value not in choices:
            raise argparse.ArgumentTypeError(
                f"{value} is not supported; expected {' or '.join(map(str, choices))}")
        return value

    parse.__name__ = "integer"
    return parse


def objective(text: str) -> str:
    """An argparse type: one of OBJECTIVES."""
    if text not in OBJECTIVES:
        raise argparse.ArgumentTypeError(f"{text!r} is not an objective; expected "
                                         f"{' or '.join(OBJECTIVES)}")
    return text


def objective_argument(parser: argparse.ArgumentParser) -> None:
    """Add --objective mean|worst (the population figure with several people) to a command."""
    parser.add_argument("--objective", type=objective, default=OBJECTIVES[0],
                        metavar="|".join(OBJECTIVES),
                        help="with several people: mean (share-weighted mean of each "
                        "person's mean F, the default) or worst (the worst-off person's "
                        "mean F); one person: both are that person's F")


def user(text: str) -> str:
    """An argparse type: the name of a simulated user (``studio.users.USERS``)."""
    from studio.users import USERS  # (here, not at the top: it loads MuJoCo)

    if text not in USERS:
        raise argparse.ArgumentTypeError(f"{text!r} is not a simulated user; expected "
                                         f"{' or '.join(USERS)}")
    return text


def user_argument(parser: argparse.ArgumentParser) -> None:
    """Add --user planner|rl (who presses the buttons) to a command."""
    parser.add_argument("--user", type=user, default="planner", metavar="planner|rl",
                        help="the simulated user: planner (static optimization of the "
                        "muscles, any person; the default) or rl (the shipped PPO motion "
                        "policy, for the bodies its card names)")


#: --task: the one spelling of the method's two built-in designs on every command.
TASK_HELP = ("three | five: the method's three- or five-button design (the built-in "
             "method-three, method-five; default three; not with --design)")
#: optimize's older spelling, still accepted.
BUTTONS_TO_TASK = {3: "three", 5: "five"}


def task_argument(parser: argparse.ArgumentParser) -> None:
    """Add --task three|five (the method's built-in designs) to a command."""
    parser.add_argument("--task", default=None, metavar="three|five", help=TASK_HELP)


def task_and_buttons_arguments(parser: argparse.ArgumentParser) -> None:
    """--task three|five, and the deprecated --buttons 3|5 that means the same, for a
    command (optimize) that reads ``args.buttons``: either one sets it."""

    def task_buttons(text: str) -> int:
        for buttons, task in BUTTONS_TO_TASK.items():
            if text == task:
                return buttons
        raise argparse.ArgumentTypeError(
            f"unknown task {text!r}; expected three or five (or --design FILE)")

    task_buttons.__name__ = "task"
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--task", dest="buttons", type=task_buttons, default=None,
                   metavar="three|five", help=TASK_HELP)
    g.add_argument("--buttons", type=int_choice(*BUTTONS_TO_TASK), default=None,
                   metavar="3|5", help="deprecated, the same as --task three|five")


def float_range(lo: float, hi: float, unit: str = ""):
    """An argparse type: a finite number in (``lo``, ``hi``]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value) or not lo < value <= hi:
            raise argparse.ArgumentTypeError(
                f"{text} is out of range; expected a number above {lo:g} and at most {hi:g}"
                + (f" {unit}" if unit else ""))
        return value

    parse.__name__ = "number"
    return parse


def output_file(suffix: str | None = None):
    """An argparse type: a file that can be written (checked before any work)."""

    def parse(text: str) -> str:
        try:
            check_output(text, suffix)
        except StudioError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    parse.__name__ = "file name"
    return parse


def output_dir(text: str) -> str:
    """An argparse type: a directory that exists or can be made, and can be written."""
    if not text:
        raise argparse.ArgumentTypeError("an empty path; expected a directory")
    p = Path(text)
    existing = p
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        what = "is a file" if existing == p else f"lies under the file {str(existing)!r}"
        raise argparse.ArgumentTypeError(f"{text!r} {what}; expected a directory")
    if existing.exists() and not os.access(existing, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text!r}: {str(existing)!r} is not writable")
    return text


def command_of(argv: list[str]) -> str:
    """The command an argument list runs ('serve' when none is named)."""
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        return "serve"
    return argv[0]


def stopped(command: str, exc: BaseException) -> int:
    """One line for a signal that stopped ``command``; its exit status (see the docstring)."""
    ignore_signals()                      # a second signal cannot interrupt the way out
    sys.stderr.write(f"studio {command}: stopped by {signal_name(exc)}\n")
    # serve stops cleanly on a signal, even one that came before it was up.
    return 0 if command == "serve" else exit_status(exc)


def placement_argument(p: argparse.ArgumentParser) -> None:
    """``--placement KEY=V,...``: the design at that placement of its [canvas] ranges."""
    p.add_argument("--placement", default=None, metavar="KEY=V,...",
                   help="where the canvas floats, for a design whose [canvas] distance/up/"
                   "right/tilt are ranges {min, max, step}: e.g. up=-0.20,distance=0.45 "
                   "(metres; tilt degrees; each value on its range's grid; keys left out "
                   "take the range's middle value)")


def design_of(args, default: str = "three"):
    """The command's design: --design, or the method's design named by --task/--buttons."""
    from studio.design.design import resolve_design

    return resolve_design(getattr(args, "design", None), getattr(args, "task", None),
                          getattr(args, "buttons", None), default, getattr(args, "fatigue", None),
                          getattr(args, "placement", None))
