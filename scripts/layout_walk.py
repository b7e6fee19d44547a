"""The walk of one layout from the command line to the simulation: which studio modules
its call passes through, in order, until the first physics step.

    python scripts/layout_walk.py [-- evaluate args]   # default: evaluate --layout 8,9,10 --trials 1

Each studio function call is traced (``sys.setprofile``) from the command's own function
(``cmd_<command>``, in one of the ``studio/cli/`` modules) to the first call into
``studio.sim.simulate.run_rollout``; consecutive calls within one module are one visit, and
what runs inside an import (a module's top-level code, its class bodies) is not a visit.
Prints the visits in order and how often each module is visited (issue 20: a layout is
parsed and checked once, at the border).
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
STOP = ("studio/sim/simulate.py", "run_rollout")


class Done(Exception):
    pass


def _importing(frame) -> bool:
    """Whether this call runs inside an import (a module's or a class body's code)."""
    f = frame.f_back
    while f is not None:
        if f.f_code.co_filename.startswith("<frozen importlib"):
            return True
        f = f.f_back
    return False


def walk(argv: list[str]) -> list[str]:
    from studio.cli.main import main

    visits: list[str] = []
    start = "cmd_" + argv[0].replace("-", "_")
    started = False

    def profile(frame, event, arg):
        nonlocal started
        if event != "call":
            return
        path, name = frame.f_code.co_filename, frame.f_code.co_name
        if "/studio/" not in path or "/site-packages/" in path or name == "<module>":
            return
        rel = "studio/" + path.split("/studio/", 1)[1]
        if _importing(frame):
            return
        started = started or (rel.startswith("studio/cli/") and name == start)
        if not started:
            return
        if not visits or visits[-1] != rel:
            visits.append(rel)
        if (rel, name) == STOP:
            raise Done

    sys.setprofile(profile)
    try:
        main(argv)
    except Done:
        pass
    finally:
        sys.setprofile(None)
    return visits


def main() -> int:
    argv = sys.argv[1:] or ["evaluate", "--layout", "8,9,10", "--trials", "1"]
    visits = walk(argv)
    print(f"{len(visits)} module visits from `python -m studio {' '.join(argv)}` to the "
          "first rollout:")
    print(" -> ".join(v.removeprefix("studio/") for v in visits))
    counts = Counter(visits)
    print("visits per module: " + ", ".join(f"{m.removeprefix('studio/')} {n}"
                                            for m, n in counts.most_common()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
