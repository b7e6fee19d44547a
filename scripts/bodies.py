"""Bodies of issue 10, measured: L_model, each person's scale, reach and the left-right mirror.

    PYTHONPATH=. python scripts/bodies.py [--trials 3] [--seed 0] [--bench] [--json]

Prints (or, with --json, one JSON object on stdout):

- ``L_model``: the model's shoulder-to-grip length (``Scene.shoulder_grip_length``: acromion
  marker to the controller's grip point, arm raised forward to horizontal, elbow and wrist
  straight), metres;
- ``people``: for the default body and each of ``EXAMPLE_PEOPLE`` (5th-percentile woman,
  left-handed; 50th- and 95th-percentile man), Pheasant's L, the scale s = L / L_model,
  and on the default canvas (0.10 m buttons): the cells whose centre the arm cannot
  reach (the best of the planner's IK seeds and ``--ik-seeds`` seeded random ones leaves
  more than the planner's reach_tol), how far beyond reach each such centre is, and the
  cells the planner fails to press in a cost map (``--trials`` trials per cell);
- ``mirror``: the left arm's cost map against the right arm's (cell (r, c) against
  (r, cols - 1 - c)), same seeds: max and mean relative difference of the per-cell F
  (fractions) and Spearman's rho;
- with ``--bench``: the planner's overhead ratio on every body (``bench`` section ``bodies``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from studio.design.design import Person  # noqa: E402
from studio.design.geometry import CANVAS  # noqa: E402
from studio.design.people import EXAMPLE_PEOPLE  # noqa: E402
from studio.design.task import SINGLE  # noqa: E402
from studio.evaluate.evaluation import costmap  # noqa: E402
from studio.evaluate.mirror import mirror_agreement  # noqa: E402
from studio.sim.body import shoulder_grip_length  # noqa: E402
from studio.sim.kinematics import solve_ik  # noqa: E402
from studio.sim.scene import model_shoulder_grip_length, person_scale, scene_for  # noqa: E402
from studio.users import get_user  # noqa: E402


def centre_reach(scene, ik_seeds: int) -> list[float]:
    """Metres between each cell's centre and the nearest the tip gets to it (best IK)."""
    user = get_user("planner", scene)
    d = scene.make_data()
    lo, hi = scene.joint_range.T
    seeds = np.random.default_rng(0).uniform(lo, hi, size=(ik_seeds, len(lo)))
    out = []
    for cell in range(scene.canvas.n_cells):
        p = scene.cell_world(cell)
        best = user.reach_error(scene, p)
        for z in seeds:
            if best <= user.config.reach_tol:
                break
            best = min(best, solve_ik(scene, p, z, None, data=d).error)
        out.append(float(best))
    return out


def person_report(person: Person | None, trials: int, seed: int, ik_seeds: int) -> dict:
    scene = scene_for(SINGLE, person)
    tol = get_user("planner", scene).config.reach_tol
    reach = centre_reach(scene, ik_seeds)
    cells = costmap("planner", trials=trials, seed=seed, scene=scene)
    return {
        "person": "default" if person is None else person.name,
        "arm": scene.body.arm,
        "L_m": None if person is None or person.sex is None
        else shoulder_grip_length(person.sex, person.percentile),
        "scale": person_scale(person),
        "centre_out_of_reach": {str(c): round(e, 4) for c, e in enumerate(reach) if e > tol},
        "not_pressed": [c.cell for c in cells if c.success_rate < 1.0],
        "cells": [{"cell": c.cell, "effort_mean": c.effort_mean, "success_rate": c.success_rate}
                  for c in cells],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=3, help="cost-map trials per cell (3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ik-seeds", type=int, default=40,
                    help="random IK seeds tried per cell whose centre the planner misses (40)")
    ap.add_argument("--bench", action="store_true", help="also the planner's ratio per body")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    out = {"L_model": model_shoulder_grip_length(), "trials": args.trials, "seed": args.seed}
    out["people"] = [person_report(p, args.trials, args.seed, args.ik_seeds)
                     for p in (None, *EXAMPLE_PEOPLE)]
    right = costmap("planner", trials=args.trials, seed=args.seed, scene=scene_for(SINGLE))
    left = costmap("planner", trials=args.trials, seed=args.seed,
                   scene=scene_for(SINGLE, Person(arm="left")))
    out["mirror"] = mirror_agreement(right, left, CANVAS)._asdict()
    if args.bench:
        from studio.cli.bench import planner_ratio_per_body
        out["bench"] = planner_ratio_per_body()

    if args.json:
        print(json.dumps(out))
        return 0
    print(f"L_model = {out['L_model'] * 1000:.1f} mm (acromion to the controller's grip, "
          "arm forward and straight)")
    for p in out["people"]:
        L = f"L = {p['L_m'] * 1000:.1f} mm, " if p["L_m"] else ""
        far = ", ".join(f"{c} ({e * 1000:.0f} mm)" for c, e in p["centre_out_of_reach"].items())
        print(f"{p['person']} ({p['arm']} arm): {L}s = {p['scale']:.4f}; centres out of reach: "
              f"{far or 'none'}; cells not pressed: "
              f"{', '.join(map(str, p['not_pressed'])) or 'none'}")
    m = out["mirror"]
    print(f"left vs mirrored right cost map ({args.trials} trial(s) per cell, seed {args.seed}): "
          f"max relative difference {m['max_rel']:.3g}, mean {m['mean_rel']:.3g}, "
          f"Spearman rho {m['spearman_rho']:.4f} over {m['cells']} cells")
    for r in out.get("bench", []):
        s = r["planner_overhead_ratio_spread"]
        print(f"planner overhead, {r['person']}: {r['planner_overhead_ratio']:.2f}x raw stepping "
              f"in thread CPU time (min {s['min']:.2f}, max {s['max']:.2f}, {s['repeats']} "
              f"repeats; wall {r['planner_overhead_ratio_wall']:.2f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
