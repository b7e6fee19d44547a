"""``python -m studio.cli.optimizer_plot RESULT.json ... [--png FILE] [--optimum F]``: the
history curves of saved ``python -m studio optimize --json`` outputs in one PNG
(``studio.optimize.plot``; default ``static/optimizer_curves.png``). Exit status 2 and one
line on bad input."""

from __future__ import annotations

import sys

from studio.cli.args import Parser, float_range, output_file
from studio.errors import StudioError
from studio.optimize.plot import history_png, load_results


def main(argv: list[str] | None = None) -> int:
    p = Parser(prog="python -m studio.cli.optimizer_plot",
               description="draw saved `python -m studio optimize --json` results: effort gap "
                           "to the optimum against evaluations, one panel per run")
    p.add_argument("results", nargs="+", metavar="RESULT.json")
    p.add_argument("--png", type=output_file(".png"), default="static/optimizer_curves.png")
    p.add_argument("--optimum", type=float_range(0.0, 1e12), default=None,
                   help="effort the gap is measured against (default: exhaustive's, if given)")
    args = p.parse_args(argv)
    try:
        history_png(load_results(args.results), args.png, optimum=args.optimum)
    except StudioError as exc:
        sys.stderr.write(f"{p.prog}: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{p.prog}: stopped by SIGINT\n")
        return 130
    sys.stdout.write(f"wrote {args.png}\n")
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
