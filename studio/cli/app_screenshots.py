"""``python -m studio.cli.app_screenshots [--out DIR] [--job-budget N] [--only KIND]``: the
README's screenshots of the studio in Debian's chromium (``studio.app.screenshots``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from studio.app.screenshots import OUT, take, take_export, take_eyes, take_people


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studio.cli.app_screenshots",
                                description="write the studio's README screenshots")
    p.add_argument("--out", default=str(OUT))
    p.add_argument("--job-budget", type=int, default=30)
    p.add_argument("--only", choices=("people", "eyes", "export"),
                   help="take just this screenshot")
    args = p.parse_args(argv)
    if args.only == "people":
        take_people(Path(args.out))
        return 0
    if args.only == "eyes":
        take_eyes(Path(args.out))
        return 0
    if args.only == "export":
        take_export(Path(args.out))
        return 0
    take(Path(args.out), args.job_budget)
    take_people(Path(args.out))
    take_eyes(Path(args.out))
    take_export(Path(args.out))
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
