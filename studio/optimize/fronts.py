"""The Pareto front of an optimization run (``optimize --objectives``), from its objective.

A run with ``objectives`` scores layouts as any run does (the objective's cache and the
store: effort and completion time from the same trials, neck and reach from geometry);
its front is the non-dominated set of every valid layout it scored (the exhaustive
search: every feasible layout, the ground truth; multi-objective BO: the layouts it
asked for). The front's hypervolume is measured against a reference point
(``pareto.REFERENCE_RULE``) taken from the exhaustive front where one is at hand: the
run's own when it is the exhaustive search, else the exhaustive front read from the
store when every feasible layout's trials are there (nothing is simulated for it);
otherwise from the run's own front, and the result says which. On a design whose
[canvas] has ranges the front is over placements x layouts (``joint.py``): each entry
carries its own placement.
"""

from __future__ import annotations

from studio.design.measures import cost_sign
from studio.evaluate.dominance import non_dominated
from studio.optimize.pareto import (
    OBJECTIVES,
    REFERENCE_RULE,
    hypervolume,
    reference_point,
)


def front_rows(objective, scores, objectives: tuple[str, ...]) -> list[tuple[tuple, dict]]:
    """(objective vector as minimized, measures) of each valid score."""
    rows = []
    for s in scores:
        if not s.valid:
            continue
        m = objective.measures(s)
        rows.append((tuple(m[k] for k in objectives), m, s.layout))
    return rows


def front_of(objective, scores, objectives: tuple[str, ...], effort_model: str) -> list[dict]:
    """The non-dominated layouts of ``scores`` (ties broken by layout), each with its
    ``layout``, ``placement`` and ``measures`` (effort as its measure, time_s,
    neck_excess_deg, reach_excess) and ``objectives`` (the vector minimized)."""
    rows = sorted(front_rows(objective, scores, objectives), key=lambda r: (r[0], r[2]))
    keep = non_dominated([r[0] for r in rows])
    sign = cost_sign(effort_model)
    fixed = objective.design.placement if objective.design is not None else {}
    split = getattr(objective, "split", None)       # a joint objective's (layout, placement)
    out = []
    for i in keep:
        vec, m, layout = rows[i]
        layout, placement = split(layout) if split is not None else (layout, fixed)
        out.append({"layout": list(layout), "placement": dict(placement),
                    "measures": {"effort": sign * m["effort"], "time_s": m["time"],
                                 "neck_excess_deg": m["neck"], "reach_excess": m["reach"]},
                    "objectives": dict(zip(objectives, vec))})
    return out


def exhaustive_scores_from_store(objective, store):
    """Every feasible layout's score read from the store, or None when any is missing (or
    the space is too large, or a population: those are not read here)."""
    if hasattr(objective, "stored_exhaustive"):     # placements x layouts (joint.py)
        return objective.stored_exhaustive(store)
    space = objective.space
    if store is None or space is None or objective.population or objective.fresh_seeds:
        return None
    if space.exhaustive_refusal() is not None:
        return None
    from studio.evaluate import cached
    layouts = list(space.enumerate())
    seeds = [objective.seed + k for k in range(objective.trials)]
    found = cached.lookup(store, layouts, objective.task, objective.user, seeds)
    if len(found) < len(layouts):
        return None
    return [objective._score_of(found[lay]) for lay in layouts]


def front_extra(objective, objectives: tuple[str, ...], effort_model: str, store,
                exhaustive: bool | None = None) -> dict:
    """What ``optimize --objectives`` adds to the result: ``objectives``, ``front``,
    ``hypervolume`` {value, reference_point, reference, rule} and, beside a run that is
    not the exhaustive search, the exhaustive front's (``exhaustive_front``,
    ``exhaustive_hypervolume``, ``hypervolume_ratio``) where it could be read."""
    scores = list(objective.cache.values())
    front = front_of(objective, scores, objectives, effort_model)
    out = {"objectives": list(objectives), "front": front,
           "objective_units": {k: ("the --effort measure" if k == "effort" else
                                   {"time": "s", "neck": "degrees",
                                    "reach": "fraction of arm length"}[k])
                               for k in objectives},
           "front_size": len(front)}
    if not front:
        out["hypervolume"] = None
        return out
    if exhaustive is None:
        space = objective.space
        exhaustive = space is not None and len(objective.cache) >= space.count()
    ref_front, which = None, "this front (no exhaustive front at hand)"
    if exhaustive:
        ref_front, which = front, "this run's front, the exhaustive one"
    else:
        full = exhaustive_scores_from_store(objective, store)
        if full is not None:
            ref_front = front_of(objective, full, objectives, effort_model)
            which = "the exhaustive front, read from the store"
    vectors = [tuple(p["objectives"][k] for k in objectives) for p in front]
    ref = reference_point([tuple(p["objectives"][k] for k in objectives)
                           for p in (ref_front or front)])
    hv = hypervolume(vectors, ref)
    out["hypervolume"] = {"value": hv, "reference_point": dict(zip(objectives, ref)),
                          "reference": which, "rule": REFERENCE_RULE,
                          "as_minimized": True}
    if ref_front is not None and not exhaustive:
        full_hv = hypervolume([tuple(p["objectives"][k] for k in objectives)
                               for p in ref_front], ref)
        out["exhaustive_front"] = ref_front
        out["exhaustive_hypervolume"] = full_hv
        out["hypervolume_ratio"] = hv / full_hv if full_hv > 0 else None
    return out


def front_lines(extra: dict, button_names=None) -> list[str]:
    """The front in words (for the optimize text)."""
    objectives = extra["objectives"]
    front = extra["front"]
    lines = [f"Pareto front of {', '.join(objectives)} (all lower is better): "
             f"{len(front)} non-dominated layout{'s' if len(front) != 1 else ''}"]
    joint = extra.get("placements") is not None
    for p in front:
        m = p["measures"]
        at = ""
        if joint:
            at = " at " + ", ".join(f"{k} {v:g}" for k, v in p["placement"].items())
        lines.append(f"  {_named(p['layout'], button_names)}{at}: effort {m['effort']:.4f}, "
                     f"time {m['time_s']:.2f} s, neck excess {m['neck_excess_deg']:.1f} "
                     f"degrees, reach excess {m['reach_excess']:.3f} of arm length")
    hv = extra.get("hypervolume")
    if hv:
        ref = ", ".join(f"{k} {v:.4g}" for k, v in hv["reference_point"].items())
        line = f"hypervolume {hv['value']:.4g} against the reference point ({ref}), from {hv['reference']}"
        if extra.get("hypervolume_ratio") is not None:
            line += (f"; the exhaustive front's {extra['exhaustive_hypervolume']:.4g}, so "
                     f"{100 * extra['hypervolume_ratio']:.1f} % of it")
        lines.append(line)
    return lines


def _named(cells, button_names=None) -> str:
    """'0,2,7 (1 0, 2 2, 3 7)' (as ``studio.optimize.named_layout``, without importing it)."""
    text = ",".join(map(str, cells))
    if not button_names or len(button_names) != len(cells):
        return text
    return f"{text} (" + ", ".join(f"{n} {c}" for n, c in zip(button_names, cells)) + ")"


__all__ = ["OBJECTIVES", "front_of", "front_extra", "front_lines"]
