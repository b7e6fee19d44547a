"""``python -m studio.cli.method_seeds_cmd --method M [--seeds N] [--budget B] [--design FILE]``:
how reliable a method is, over several method seeds on one objective
(``studio.optimize.method_seeds.replay``). Exit status 2 and one line on bad input."""

from __future__ import annotations

import json
import sys

from studio.cli.args import Parser as _Parser
from studio.cli.args import integer as _int
from studio.cli.args import positive_int as _positive_int
from studio.errors import StudioError
from studio.optimize import method_seeds


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m studio.cli.method_seeds_cmd", description=method_seeds.__doc__.splitlines()[0])
    p.add_argument("--method", required=True)
    p.add_argument("--design", default=None, metavar="FILE",
                   help="a design file or built-in name (default: method-three)")
    p.add_argument("--seeds", type=_positive_int, default=5, help="method seeds 0..N-1")
    p.add_argument("--budget", type=_positive_int, default=None)
    p.add_argument("--trials", type=_positive_int, default=1)
    p.add_argument("--seed", type=_int, default=0, help="trial seed (the objective)")
    p.add_argument("--at", type=_positive_int, default=265)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    try:
        from studio.design.design import load_design
        from studio.optimize import open_store
        design = load_design(args.design)
        store = open_store()
        out = method_seeds.replay(args.method, list(range(args.seeds)), args.budget, args.trials, args.seed,
                     at=args.at, store=store, design=design)
    except StudioError as exc:
        sys.stderr.write(f"studio.cli.method_seeds_cmd: error: {exc}\n")
        return 2
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    lines = [f"{out['method']} on {out['design']['name']!r}: optimum F = {out['optimum']:.4f} "
             f"at {','.join(map(str, out['optimum_layout']))} ({out['optimum_store_hits']} of "
             f"{out['layouts']:,} layouts read from the store)"]
    for r in out["runs"]:
        lines.append(f"  method seed {r['method_seed']:2d}: within {100 * out['gap']:.0f} % at "
                     f"evaluation {r['first_within_gap'] or '-'}, gap {r['gap_at']:.2f} % after "
                     f"{out['at']}, {r['gap_end']:.2f} % after {r['evaluations']} "
                     f"({r['wall_s']:.1f} s)")
    lines.append(f"within {100 * out['gap']:.0f} %: {out['within_gap_at']} of {len(out['runs'])} "
                 f"after {out['at']}, {out['within_gap_end']} at the end; median gap "
                 f"{out['median_gap_at']:.2f} % after {out['at']}, {out['median_gap_end']:.2f} % "
                 "at the end")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
