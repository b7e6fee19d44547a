"""Measures beside effort, per button, person and layout: completion time, neck and reach.

- ``time_s``: the layout's task completion time, seconds, the mean over trials of the
  simulated user's time to finish a trial (``Evaluation.completion_time_s``), with
  ``time_sd_s`` its standard deviation over trials; per button, ``time_s`` of
  ``per_button`` (the mean seconds of the transitions into it).
- ``neck_excess_deg``: the largest excess, over the layout's buttons, of the head pitch or
  yaw needed to look at a button from the eye point over its comfortable range, degrees
  (``studio.design.comfort``: RULA for pitch, NUREG-0700 for yaw; 0 inside).
- ``reach_excess``: the largest distance, over the buttons, by which a button lies beyond
  the person's straight-arm reach, as a fraction of their shoulder-to-grip length (0
  inside; ``studio.design.comfort``).

All three: lower is better. With several people, a person's reach follows their arm's side
and size; the population's figures are the share-weighted mean time (and SD) and the
largest neck and reach excess over the people (the eye point is every person's, so neck
is the same for all).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from studio.design.comfort import MODEL_ARM_LENGTH, NECK_SOURCE, REACH_SOURCE, layout_comfort
from studio.design.design import Person
from studio.design.geometry import Canvas

#: Units and direction of every measure (for JSON, text and the studio).
UNITS = {"time_s": "s", "time_sd_s": "s", "neck_excess_deg": "degrees",
         "reach_excess": "fraction of arm length"}
LABELS = {"time_s": "completion time", "neck_excess_deg": "neck excess",
          "reach_excess": "reach excess"}


def arm_length(person: Person | None) -> float:
    """The person's shoulder-to-grip length, metres (Pheasant by sex and percentile; the
    model's own without them)."""
    if person is None or person.sex is None:
        return MODEL_ARM_LENGTH
    from studio.sim.body import shoulder_grip_length
    return shoulder_grip_length(person.sex, float(person.percentile))


def button_measures(canvas: Canvas, cells: Sequence[int], person: Person | None = None
                    ) -> list[dict]:
    """Per button (layout order): neck pitch and yaw (degrees), neck excess (degrees) and
    reach excess (fraction of arm length)."""
    arm = person.arm if person is not None else "right"
    return [{"cell": b.cell, "neck_pitch_deg": b.neck_pitch_deg, "neck_yaw_deg": b.neck_yaw_deg,
             "neck_excess_deg": b.neck_excess_deg, "reach_excess": b.reach_excess}
            for b in layout_comfort(canvas, cells, arm, arm_length(person))]


def _time_sd(times: Sequence[float]) -> float:
    return float(np.std(times, ddof=1)) if len(times) > 1 else 0.0


def measures(evaluation, canvas: Canvas, person: Person | None = None) -> dict:
    """``measures`` of one person's Evaluation: time_s, time_sd_s, neck_excess_deg,
    reach_excess, with units, direction and sources."""
    per = button_measures(canvas, evaluation.layout, person)
    return {"time_s": evaluation.completion_time_s,
            "time_sd_s": _time_sd(evaluation.completion_times_s),
            "neck_excess_deg": max(b["neck_excess_deg"] for b in per),
            "reach_excess": max(b["reach_excess"] for b in per),
            "units": UNITS, "lower_is_better": True,
            "sources": {"neck": NECK_SOURCE, "reach": REACH_SOURCE}}


def population_measures(pop, canvas: Canvas) -> tuple[dict, list[dict]]:
    """(the population's ``measures``, each person's) of a ``Population``."""
    people = [measures(p.evaluation, canvas, p.person) for p in pop.people]
    w = np.asarray(pop.shares, dtype=float)
    w = w / w.sum()
    out = dict(people[0])
    out.update(time_s=float(w @ [m["time_s"] for m in people]),
               time_sd_s=float(w @ [m["time_sd_s"] for m in people]),
               neck_excess_deg=max(m["neck_excess_deg"] for m in people),
               reach_excess=max(m["reach_excess"] for m in people))
    return out, people


def add_measures(payload: dict, pop, canvas: Canvas) -> dict:
    """Put ``measures`` into an ``evaluate --json`` payload (and into each ``per_button``
    entry its neck and reach; with several people into each ``people`` entry too)."""
    if len(pop.people) == 1:
        p = pop.people[0]
        payload["measures"] = measures(p.evaluation, canvas, p.person)
        per = button_measures(canvas, p.evaluation.layout, p.person)
    else:
        payload["measures"], each = population_measures(pop, canvas)
        for entry, m, p in zip(payload.get("people", []), each, pop.people):
            entry["measures"] = m
            for b, extra in zip(entry.get("per_button", []),
                                button_measures(canvas, p.evaluation.layout, p.person)):
                b.update({k: v for k, v in extra.items() if k != "cell"})
        # the population's per button: neck is everyone's; reach the largest over people
        rows = [button_measures(canvas, p.evaluation.layout, p.person) for p in pop.people]
        per = [dict(r[0], reach_excess=max(x["reach_excess"] for x in r)) for r in zip(*rows)]
    for b, extra in zip(payload.get("per_button", []), per):
        b.update({k: v for k, v in extra.items() if k != "cell"})
    return payload


def measure_lines(m: dict, indent: str = "") -> list[str]:
    """The measures in words, each with its unit and direction."""
    return [f"{indent}completion time {m['time_s']:.2f} ± {m['time_sd_s']:.2f} s (mean ± SD "
            "over trials; lower is better)",
            f"{indent}neck excess {m['neck_excess_deg']:.1f} degrees (largest over the buttons "
            "of the head pitch or yaw beyond the comfortable range, 0 inside; lower is better)",
            f"{indent}reach excess {m['reach_excess']:.3f} of arm length (largest over the "
            "buttons beyond the straight-arm reach, 0 inside; lower is better)"]


def button_line(b: dict) -> str:
    """One button's neck and reach, for the evaluate text."""
    return (f"neck pitch {b['neck_pitch_deg']:+.1f}°, yaw {b['neck_yaw_deg']:+.1f}° "
            f"(excess {b['neck_excess_deg']:.1f}°), reach excess {b['reach_excess']:.3f}")
