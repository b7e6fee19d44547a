"""The fast long-task scheme against the fully coupled simulation, case by case.

Fully coupled: every press of the task simulated with 3CC-r stepped inline and the
capacity bounds applied at every step (``Task.scheme = 'coupled'``). Fast: a rest or a
sequence simulated once is played again with 3CC-r advanced over its activations until
capacities have moved (``'fast'``, the default; ``studio.sim.simulate.run_long``).
Pass bands, stated in the endurance issue before any run: endurance within 2 % or one
cycle (one pass of the sequences) where either gives out, strength left within 1
percentage point in every region and for the weakest muscle. Where the arm gives out,
the coupled simulation is run on three more seeds too: how far its own motor noise moves
endurance.

    python scripts/fast_vs_coupled.py [--quick] [--replays R] [--json]

``--replays R``: the fast scheme's plays of one simulated movement in a row (default
``studio.sim.endurance.REPLAYS``), to see what fewer simulations cost in accuracy.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from studio.design.design import load_design  # noqa: E402
from studio.design.geometry import Layout  # noqa: E402
from studio.design.task import get_task  # noqa: E402
from studio.sim.endurance import REPLAYS  # noqa: E402
from studio.sim.scene import scene_for  # noqa: E402
from studio.sim.simulate import run_long  # noqa: E402
from studio.users import get_user  # noqa: E402

DESIGN = ROOT / "docs" / "designs" / "ten-minutes.toml"
ENDURANCE_REL, STRENGTH_PP = 0.02, 0.01       # the issue's bands (fraction; 1 percentage point)
REGIONS = ("shoulder", "elbow", "wrist", "weakest")


def cases(quick: bool):
    layouts = [(8, 9, 10), (0, 1, 2)] if quick else [(15, 16, 17), (8, 9, 10), (0, 1, 2)]
    lengths = [1.0] if quick else [2.0, 5.0]
    rests = [1.0] if quick else [1.0, 0.0]
    design = load_design(DESIGN)
    people = design.people[1:2] if quick else design.people
    for person in people:
        for cells in layouts:
            for minutes in lengths:
                for rest in rests:
                    yield design, person, cells, minutes, rest


def compare(design, person, cells, minutes, rest, seed=0, replays=REPLAYS) -> dict:
    base = replace(get_task(design), minutes=minutes, rest_s=rest, break_every_s=0.0,
                   break_s=0.0)
    out = {"person": person.name, "layout": list(cells), "minutes": minutes, "rest_s": rest}
    for scheme in ("coupled", "fast"):
        task = replace(base, scheme=scheme)
        scene = scene_for(task, person)
        user = get_user("planner", scene)
        t0 = time.perf_counter()
        r = run_long(scene, user, Layout(cells, task.canvas), task, seed, replays=replays)
        e = r.endurance
        out[scheme] = {"wall_s": time.perf_counter() - t0, "presses": len(r.presses),
                       "duration_s": e.duration_s,
                       "endurance_s": e.endurance_s,
                       "strength_left": {k: getattr(e.strength_left, k) for k in REGIONS}}
    c, f = out["coupled"], out["fast"]
    cycle_s = c["duration_s"] * base.presses_per_trial / max(1, c["presses"])   # one pass
    ce, fe = c["endurance_s"], f["endurance_s"]
    if ce is None and fe is None:
        ok_e, diff_e = True, None
    elif ce is None or fe is None:
        ok_e, diff_e = False, None
    else:
        diff_e = abs(fe - ce)
        ok_e = diff_e <= max(ENDURANCE_REL * ce, cycle_s)
    diff_s = max(abs(f["strength_left"][k] - c["strength_left"][k]) for k in REGIONS)
    if ce is not None or fe is not None:
        # Where the arm gives out, how far the coupled simulation's own seeds move it (context
        # for the band, which stays as stated: against seed 0).
        task = replace(base, scheme="coupled")
        scene = scene_for(task, person)
        user = get_user("planner", scene)
        out["coupled_other_seeds"] = [
            run_long(scene, user, Layout(cells, task.canvas), task, seed + k).endurance.endurance_s
            for k in (1, 2, 3)]
    out.update(cycle_s=cycle_s, endurance_diff_s=diff_e, endurance_ok=ok_e,
               strength_diff=diff_s, strength_ok=diff_s <= STRENGTH_PP,
               speedup=c["wall_s"] / f["wall_s"])
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--replays", type=int, default=REPLAYS)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    rows = [compare(*c, replays=args.replays) for c in cases(args.quick)]
    if args.json:
        print(json.dumps({"bands": {"endurance": "within 2 % or one cycle",
                                    "strength_left": "within 1 percentage point"},
                          "replays": args.replays, "cases": rows}))
        return 0
    for r in rows:
        c, f = r["coupled"], r["fast"]
        print(f"{r['person'][:24]:24s} {','.join(map(str, r['layout'])):8s} {r['minutes']:g} min "
              f"rest {r['rest_s']:g}: endurance {c['endurance_s']} / {f['endurance_s']} "
              f"({'ok' if r['endurance_ok'] else 'OUT'}), strength left max diff "
              f"{r['strength_diff'] * 100:.2f} pp ({'ok' if r['strength_ok'] else 'OUT'}), "
              f"{r['speedup']:.1f}x faster")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
