"""`python -m studio check` (fatigue budgets for CI) and `python -m studio report` (HTML).

``add_commands(subparsers)`` adds both subcommands; ``cmd_check`` and ``cmd_report`` run
them. Exit status: 0 when every budget holds, 1 when one does not, 2 on bad
input (one line on stderr, checked before any simulation). Trials come from the store
(``$STUDIO_SESSIONS/studio.sqlite``, else ``sessions/studio.sqlite``), so a repeated check or
report of the same layouts costs nothing.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Sequence

from studio.cli import args as arguments
from studio.cli.executor_args import add_executor_arguments, executor_from_args
from studio.errors import StudioError
from studio.glossary import measure_words, success_note


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _common(p: argparse.ArgumentParser, trials: int) -> None:
    from studio.design.design import FATIGUE_HELP, FATIGUE_MODELS

    p.add_argument("--design", default=None,
                   help="design file (.toml/.json) or built-in name (default: method-three)")
    arguments.task_argument(p)
    p.add_argument("--fatigue", default=None, choices=FATIGUE_MODELS, help=FATIGUE_HELP)
    arguments.placement_argument(p)
    arguments.user_argument(p)
    p.add_argument("--trials", type=arguments.trials, default=trials,
                   help=f"paired trials per layout (default {trials})")
    p.add_argument("--seed", type=arguments.seed, default=0,
                   help=f"first trial seed, 0-{arguments.SEED_MAX} (trial k: seed + k)")
    add_executor_arguments(p)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def add_commands(subparsers) -> None:
    """Add `check` and `report` to the CLI's subparsers."""
    c = subparsers.add_parser(
        "check", help="fail (exit 1) when a layout breaks a fatigue budget (for CI)",
        description="Evaluate a layout over seeded trials and check its budgets: exit 0 when "
        "every budget holds, 1 when one does not, 2 on bad input. F is the sum of C_eff "
        "(3CC-r) over a trial.")
    c.add_argument("--layout", required=True, help="comma-separated cells in button order, or "
                   "the name of a layout saved on the design")
    _common(c, trials=10)
    c.add_argument("--max-effort", type=_number, default=None, metavar="F",
                   help="largest allowed mean F (share-weighted over the design's people)")
    c.add_argument("--max-worst", type=_number, default=None, metavar="F",
                   help="largest allowed mean F of the worst-off person")
    c.add_argument("--min-success", type=_number, default=None, metavar="P",
                   help="smallest allowed fraction of trials with every button pressed (0-1)")
    c.add_argument("--min-endurance", type=_number, default=None, metavar="MIN",
                   help="shortest allowed endurance in minutes, of the person whose arm gives "
                   "out first (a long task, task.minutes, or --fatigue acting)")
    c.add_argument("--min-strength-left", type=_number, default=None, metavar="P",
                   help="smallest allowed strength left at the end (0-1, the weakest region "
                   "of the person with the least)")
    c.add_argument("--max-time", type=_number, default=None, metavar="S",
                   help="longest allowed task completion time in seconds (mean over trials, "
                   "share-weighted over the design's people)")
    c.add_argument("--max-neck-excess", type=_number, default=None, metavar="DEG",
                   help="largest allowed neck excess in degrees: how far the head pitch or yaw "
                   "needed to look at a button leaves the comfortable range (0: all inside)")
    c.add_argument("--baseline", default=None, metavar="L2",
                   help="fail when the layout is significantly more tiring than this layout "
                   "(cells or a saved layout's name; one-sided paired Wilcoxon over the same "
                   "seeds)")
    c.add_argument("--alpha", type=_number, default=None, metavar="A",
                   help="significance level of the baseline test (default 0.05)")
    c.add_argument("--junit", type=arguments.output_file(), default=None, metavar="FILE",
                   help="write a JUnit XML report here (one test case per budget)")

    r = subparsers.add_parser(
        "report", help="one self-contained HTML file comparing layouts",
        description="Evaluate the layouts on the same seeded trials and write one HTML file "
        "(no network needed to open it): the design, each layout on the canvas with F and "
        "F_i, the cost map, Friedman and Holm-corrected Wilcoxon, box plots, people, and how "
        "it was computed.")
    r.add_argument("--layout", action="append", required=True,
                   help="comma-separated cells, or a saved layout's name; repeat for each "
                   "layout")
    _common(r, trials=30)
    r.add_argument("--costmap-trials", type=arguments.trials, default=3,
                   help="trials per cell of the cost map (default 3)")
    r.add_argument("--out", type=arguments.output_file(".html"), required=True,
                   help="the HTML file to write, e.g. report.html")
    arguments.objective_argument(r)


def _design(args):
    """The --design (default: the method's three-button design)."""
    from studio.design.design import resolve_design

    return resolve_design(args.design, getattr(args, "task", None),
                          fatigue=getattr(args, "fatigue", None),
                          placement=getattr(args, "placement", None))


def baseline_verdict(result, names: tuple[str, str] | None = None):
    """The layout against its baseline in words (``studio.evaluate.verdict``; two-sided
    Wilcoxon over the paired values the baseline budget tests), or None without one."""
    from studio.evaluate.verdict import verdict

    if result.baseline is None:
        return None
    a, b = names or (",".join(map(str, result.layout.layout)),
                     ",".join(map(str, result.baseline.layout)))
    several = len(result.layout.people) > 1
    return verdict(result.layout.paired_sample, result.baseline.paired_sample, a, b,
                   p_note="two-sided", unit="person x seed block" if several else "trial",
                   alpha=result.budgets.alpha)


def check_text(result, names: tuple[str, str] | None = None) -> str:
    """What `check` prints: a header, one line per budget, the verdict against the baseline
    in words (names: the layout's and the baseline's, default their cells), and the outcome."""
    first, last = result.seeds
    lay = names[0] if names else ",".join(map(str, result.layout.layout))
    lines = [f"check layout {lay} (design {result.design.name}, {result.user} user, "
             f"{result.trials} trials, seeds {first}-{last})",
             f"F: {measure_words()}; {success_note()}"]
    pop = result.layout
    if len(pop.people) > 1:
        lines += [f"  person {q.person.name!r} (share {q.share:.2f}): mean F "
                  f"{q.evaluation.mean:.3f}, success {q.evaluation.success_rate:.0%}"
                  for q in pop.people]
        lines.append(f"  population: mean F {pop.mean:.3f} (share-weighted), worst-off "
                     f"{pop.worst.person.name!r} {pop.worst.evaluation.mean:.3f}")
    lines += [f"{'PASS' if r.passed else 'FAIL'} {r.name}: {r.message}" for r in result.results]
    v = baseline_verdict(result, names)
    if v is not None:
        lines.append(f"in words: {v.sentence()}")
    if result.passed:
        lines.append(f"ok: all {len(result.results)} budget(s) hold (wall {result.wall_s:.1f} s)")
    else:
        lines.append(f"FAILED: {len(result.failed)} of {len(result.results)} budget(s) "
                     f"({', '.join(r.name for r in result.failed)}) (wall {result.wall_s:.1f} s)")
    return "\n".join(lines)


def cmd_check(args) -> tuple[dict, str, int]:
    """(payload, text, exit status): 1 when a budget fails, after writing the JUnit file."""
    from studio.cli.junit import junit_xml
    from studio.evaluate.budget import ALPHA, Budgets, check_layout, check_request
    from studio.evaluate.population import distinct_bodies
    from studio.outputs import check_output
    from studio.progress import Progress
    from studio.store import Store
    from studio.store.saved import layout_names, saved_cells

    design = _design(args)
    if args.alpha is not None and args.baseline is None:
        raise StudioError(f"--alpha {args.alpha:g} is given without --baseline; expected "
                          "--baseline L2 for a significance test")
    budgets = Budgets(args.max_effort, args.max_worst, args.min_success,
                      ALPHA if args.alpha is None else args.alpha,
                      getattr(args, "min_endurance", None), getattr(args, "min_strength_left", None),
                      getattr(args, "max_time", None), getattr(args, "max_neck_excess", None))
    given = saved_cells([args.layout], design)[0]
    base = saved_cells([args.baseline], design, "--baseline")[0] if args.baseline else None
    design, layout, baseline, _ = check_request(given, base, budgets, args.user, args.trials,
                                                design)
    junit = check_output(args.junit, option="--junit") if args.junit else None
    store = Store()
    try:
        names = tuple(layout_names([layout] + ([baseline] if baseline is not None else []),
                                   design, store))
        n = args.trials * (2 if baseline is not None else 1) * len(distinct_bodies(design))
        with executor_from_args(args) as executor, \
                Progress("check", total=n, unit="trial") as bar:
            result = check_layout(layout, budgets, baseline, user=args.user, trials=args.trials,
                                  seed=args.seed, design=design, store=store,
                                  progress=bar.update_to, executor=executor)
    finally:
        store.close()
    text = check_text(result, names if baseline is not None else None)
    payload = result.to_json()
    v = baseline_verdict(result, names if baseline is not None else None)
    if v is not None:
        payload["verdict"] = {"a": v.a, "b": v.b, "percent": v.percent,
                              "ci95_percent": list(v.ci) if v.ci else None, "p": v.p,
                              "n": v.n, "sentence": v.sentence()}
    if junit is not None:
        junit.write_text(junit_xml(result, text), encoding="utf-8")
        payload["junit"] = str(junit)
        text += f"\nJUnit report written to {junit}"
    return payload, text, 0 if result.passed else 1


def cmd_report(args) -> tuple[dict, str]:
    from studio.evaluate.report import ReportError, check_request, write_report
    from studio.outputs import check_output
    from studio.progress import Progress
    from studio.store import Store
    from studio.store.saved import layout_names, saved_cells

    design = _design(args)
    check_output(args.out, ".html", "--out", ReportError)
    _, layouts, _ = check_request(saved_cells(args.layout, design), design, args.user,
                                  args.trials, None,
                                  args.objective)
    store = Store()
    try:
        names = layout_names(layouts, design, store)
        with executor_from_args(args) as executor, Progress("report", unit="step") as bar:
            rep, out, size = write_report(
                args.out, layouts, design=design, user=args.user, trials=args.trials,
                seed=args.seed, costmap_trials=args.costmap_trials, store=store,
                command=command_line(), progress=bar.update_to, objective=args.objective,
                executor=executor, names=names)
    finally:
        store.close()
    payload = {"out": str(out), "bytes": size, **rep.summary_json()}
    best = rep.evaluations[rep.best]
    what = ("lowest mean F" if rep.objective == "mean" or len(design.people) == 1
            else "lowest worst-off person's F")
    verdicts = rep.comparison.verdicts(rep.names) if rep.comparison is not None else []
    return payload, (f"report written to {out} ({size / 1e6:.1f} MB, {len(layouts)} "
                     f"layout(s), {rep.trials} trials each); {what}: "
                     f"{rep.names[rep.best]} ({best.mean:.3f}); wall {rep.wall_s:.1f} s"
                     f"\n  F: {measure_words()}"
                     + "".join(f"\n  {v.sentence()}" for v in verdicts))


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command that made the report, as the user typed it (for the provenance table)."""
    args = list(sys.argv[1:] if argv is None else argv)
    return "python -m studio " + " ".join(shlex.quote(a) for a in args)
